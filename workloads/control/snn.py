"""The SNN controller in JAX (float32): docs/design.md §3 step for step, for training.

The same network the golden model and the RTL run — obs → LIF hidden → linear
readout — with every FP16 operation replaced by its float32 counterpart and the
same order of operations, so the only difference between this model and
:class:`fireflyp.golden.Golden` is rounding (``tests/test_control_snn.py`` holds
the two equal where float16 rounding cannot intervene).

Two controllers share the step:

* ``plastic``: the parameters are the coefficients θ = {α, β, γ, δ} per layer;
  W starts at zero at every episode and evolves by the rule.
* ``weights``: the parameters are the weights themselves; plasticity is off
  (the paper's weight-trained baseline of the same architecture).

The psum is a dense product: a zero input contributes ``W·0 = 0`` exactly,
which is the golden model's skip for finite weights.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax.numpy as jnp

from fireflyp.config import NetworkConfig
from fireflyp.golden import COEFF_NAMES

from . import CONTROLLERS


class SnnState(NamedTuple):
    weights: tuple  # per layer (n_out, n_in)
    v: tuple  # per layer (n_out,)
    traces: tuple  # L + 1 entries; traces[0] is the input trace


def param_shapes(net: NetworkConfig, controller: str) -> list[tuple[str, int, tuple[int, int]]]:
    """``(name, layer, shape)`` of every parameter block, in flat-vector order."""
    if controller not in CONTROLLERS:
        raise ValueError(f"controller={controller!r}: expected one of {CONTROLLERS}")
    names = COEFF_NAMES if controller == "plastic" else ("weight",)
    return [(name, l, net.layer_shape(l)) for l in range(net.n_layers) for name in names]


def n_params(net: NetworkConfig, controller: str) -> int:
    return sum(r * c for _, _, (r, c) in param_shapes(net, controller))


def unflatten(net: NetworkConfig, controller: str, flat):
    """Flat parameter vector → per layer ``{alpha, beta, gamma, delta}`` or ``{weight}``."""
    layers: list[dict[str, Any]] = [dict() for _ in range(net.n_layers)]
    offset = 0
    for name, l, (r, c) in param_shapes(net, controller):
        layers[l][name] = flat[offset : offset + r * c].reshape(r, c)
        offset += r * c
    return layers


def initial_state(net: NetworkConfig, controller: str, params) -> SnnState:
    """Episode start: V and traces +0; W +0 (plastic) or the trained weights."""
    if controller == "plastic":
        weights = tuple(jnp.zeros(net.layer_shape(l), jnp.float32) for l in range(net.n_layers))
    else:
        weights = tuple(params[l]["weight"] for l in range(net.n_layers))
    return SnnState(
        weights=weights,
        v=tuple(jnp.zeros(n, jnp.float32) for n in net.sizes[1:]),
        traces=tuple(jnp.zeros(n, jnp.float32) for n in net.sizes),
    )


def step(net: NetworkConfig, controller: str, params, state: SnnState, x):
    """One timestep for input ``x`` ``(n0,)``; returns ``(state, outputs (nL,))``."""
    lam, v_th, v_reset = net.lam, net.v_th, net.v_reset
    traces = [lam * state.traces[0] + x]
    weights, vs = [], []
    a = x
    for l in range(net.n_layers):
        w = state.weights[l]
        current = w @ a
        if net.neurons[l] == "lif":
            v = (state.v[l] + current) * 0.5
            fired = v >= v_th
            a = fired.astype(jnp.float32)
            v = jnp.where(fired, v_reset, v)
        else:
            a, v = current, state.v[l]
        post = lam * state.traces[l + 1] + a
        traces.append(post)
        if controller == "plastic" and net.plastic[l]:
            c = params[l]
            pre = traces[l][None, :]
            post_col = post[:, None]
            delta = (c["alpha"] * (post_col * pre) + c["beta"] * pre) + (c["gamma"] * post_col + c["delta"])
            w = w + delta
            if net.w_max is not None:
                w = jnp.clip(w, -net.w_max, net.w_max)
        weights.append(w)
        vs.append(v)
    return SnnState(tuple(weights), tuple(vs), tuple(traces)), a


def injure(state: SnnState, masks) -> SnnState:
    """Zero the synapses where ``masks[l]`` is 0 (the neural-injury perturbation)."""
    return state._replace(weights=tuple(w * m for w, m in zip(state.weights, masks)))
