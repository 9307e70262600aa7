r"""The bit-exact FP16 golden model: the executable specification of FireFly-P.

Every ``+`` and ``*`` below acts on ``numpy.float16`` arrays, so each is exactly one
IEEE binary16 operation rounded to nearest even with subnormals kept (numpy computes
in float32 and rounds once; float32 has 24 significand bits, at least the ``2*11 + 2``
that make double rounding exact for ``+`` and ``*``). No fused multiply-add anywhere.

One timestep, for input :math:`a_0 = x(t)` (docs/design.md §3):

1. input trace :math:`S_0 \leftarrow \lambda S_0 + a_0`
2. for each weight layer :math:`l = 1 \dots L`:

   * psum: :math:`I_i \leftarrow +0`, then for ascending :math:`j` with
     :math:`a_{l-1,j} \ne 0`: :math:`I_i \leftarrow I_i + W_{ij} a_{l-1,j}`
   * neuron: ``lif``: :math:`V_i \leftarrow (V_i + I_i) \cdot 0.5`,
     :math:`s_i = [V_i \ge v_{th}]`, :math:`V_i \leftarrow v_{reset}` where
     :math:`s_i`; ``linear``: :math:`a_{l,i} = I_i`
   * post trace :math:`S_{l,i} \leftarrow \lambda S_{l,i} + a_{l,i}`
   * plasticity: :math:`p = S_{l-1,j} S_{l,i}`,
     :math:`\Delta = ((\alpha p) + (\beta S_{l-1,j})) + ((\gamma S_{l,i}) + \delta)`,
     :math:`W_{ij} \leftarrow \mathrm{clip}(W_{ij} + \Delta, \pm w_{max})`

The step functions take the state and return the new one (``plasticity_update``
writes the weights it is given in place, and returns them); :class:`Golden` holds
the state of ``B`` independent episodes and applies them in order.

Indexing: ``weights``, ``v`` and ``coeffs`` are 0-based lists over the ``L`` weight
layers (``weights[0]`` is the design's ``W[1]``); ``traces`` has ``L + 1`` entries and
``traces[0]`` is the input trace, so ``traces[l]`` is the pre-synaptic trace of
``weights[l]`` and ``traces[l + 1]`` its post-synaptic trace.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .config import NetworkConfig

F16 = np.float16
COEFF_NAMES = ("alpha", "beta", "gamma", "delta")


# --- pure step functions ----------------------------------------------------------


def trace_update(trace: np.ndarray, a: np.ndarray, lam: np.float16) -> np.ndarray:
    """:math:`S \\leftarrow \\lambda S + a` (a multiply, then an add)."""
    updated: np.ndarray = lam * trace + a
    return updated


def psum(w: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Event-driven, sequential psum of one layer for a batch.

    ``w``: ``(B, n_out, n_in)``; ``a``: ``(B, n_in)``. Returns ``I``: ``(B, n_out)``.
    Each output accumulates its terms one at a time for ascending ``j``, skipping
    ``j`` where the input is ``±0`` (a NaN input is not zero and is accumulated).
    """
    batch, n_out, _ = w.shape
    acc = np.zeros((batch, n_out), F16)
    active = a != 0
    for j in np.flatnonzero(active.any(axis=0)):  # columns silent in every episode add nothing
        term = w[:, :, j] * a[:, j, None]
        rows = active[:, j]
        if rows.all():
            acc += term
        else:
            acc[rows] += term[rows]
    return acc


def lif_neuron(
    v: np.ndarray, current: np.ndarray, v_th: np.float16, v_reset: np.float16
) -> tuple[np.ndarray, np.ndarray]:
    """Leaky integrate-and-fire with τ_m = 2. Returns ``(spikes, v_new)``.

    ``V ← (V + I) · 0.5``; spike where ``V >= v_th`` (NaN never spikes); spiking
    neurons are set to ``v_reset``. Spikes are float16 ``0.0``/``1.0``.
    """
    v = (v + current) * F16(0.5)
    fired = v >= v_th
    return fired.astype(F16), np.where(fired, v_reset, v)


def plasticity_update(
    w: np.ndarray, pre: np.ndarray, post: np.ndarray, coeffs: Mapping[str, np.ndarray], w_max: np.float16 | None
) -> np.ndarray:
    """Apply ``Δw_ij = α·S_j·S_i + β·S_j + γ·S_i + δ`` to a batch of weights.

    ``w``: ``(B, n_out, n_in)``; ``pre``: ``(B, n_in)`` (pre-synaptic trace, this
    timestep's value); ``post``: ``(B, n_out)``. The sum is the fixed adder tree
    ``((α·p) + (β·S_j)) + ((γ·S_i) + δ)``. Returns the new weights (``w`` is
    updated in place). The clip keeps NaN as NaN.
    """
    pre = pre[:, None, :]
    post = post[:, :, None]
    left = post * pre  # p = S_i · S_j (an IEEE product commutes: the contract's S_j · S_i)
    np.multiply(coeffs["alpha"], left, out=left)
    left += coeffs["beta"] * pre  # (α·p) + (β·S_j)
    right = coeffs["gamma"] * post
    right = right + coeffs["delta"]  # (γ·S_i) + δ, broadcast to (B, n_out, n_in)
    left += right
    w += left
    if w_max is not None:
        np.clip(w, -w_max, w_max, out=w)
    return w


def bit_differences(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Where two float16 arrays (or their uint16 bit patterns) differ as binary16 bit
    patterns, any NaN counting equal to any NaN (docs/design.md §3: the RTL may emit one
    canonical NaN). The one comparison every RTL-against-golden check uses."""
    x, y = np.asarray(a), np.asarray(b)
    x = x.view(F16) if x.dtype == np.uint16 else x.astype(F16, copy=False)
    y = y.view(F16) if y.dtype == np.uint16 else y.astype(F16, copy=False)
    differ: np.ndarray = (x.view(np.uint16) != y.view(np.uint16)) & ~(np.isnan(x) & np.isnan(y))
    return differ


def bits_equal(a: ArrayLike, b: ArrayLike) -> bool:
    """Equal shapes and no :func:`bit_differences`."""
    x, y = np.asarray(a), np.asarray(b)
    return x.shape == y.shape and not bit_differences(x, y).any()


# --- the stateful wrapper ------------------------------------------------------------


def check_array(field: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` itself, once it is a float16 array of ``shape``; else ``ValueError`` naming ``field``."""
    if not isinstance(value, np.ndarray):
        raise ValueError(f"{field}: expected a numpy.float16 array of shape {shape}, got {type(value).__name__}")
    if value.dtype != F16:
        raise ValueError(f"{field}: dtype is {value.dtype}, expected float16 (nothing is cast silently)")
    if value.shape != shape:
        raise ValueError(f"{field}: shape is {value.shape}, expected {shape}")
    return value


def check_coeffs(net: NetworkConfig, coeffs: Sequence[Mapping[str, np.ndarray]]) -> list[dict[str, np.ndarray]]:
    """Validate per-layer ``{alpha, beta, gamma, delta}`` float16 arrays; return copies."""
    if isinstance(coeffs, Mapping) or not isinstance(coeffs, Sequence) or len(coeffs) != net.n_layers:
        raise ValueError(f"coeffs: expected a list of {net.n_layers} dicts (one per layer)")
    checked = []
    for layer, c in enumerate(coeffs):
        if not isinstance(c, Mapping) or set(c) != set(COEFF_NAMES):
            keys = sorted(c) if isinstance(c, Mapping) else type(c).__name__
            raise ValueError(f"coeffs[{layer}]: expected keys {list(COEFF_NAMES)}, got {keys}")
        arrays = {}
        for name in COEFF_NAMES:
            field = f"coeffs[{layer}][{name!r}]"
            arr = check_array(field, c[name], net.layer_shape(layer))
            if not np.isfinite(arr).all():
                raise ValueError(f"{field}: contains NaN or infinity")
            arrays[name] = arr.copy()
        checked.append(arrays)
    return checked


class Golden:
    """Batched FP16 reference of the accelerator (docs/design.md §4).

    Parameters
    ----------
    net : NetworkConfig
    coeffs : list of dict
        Per layer ``{"alpha", "beta", "gamma", "delta"}``, float16 arrays of shape
        ``(n_out, n_in)``, frozen during online learning.
    plasticity : bool
        The global plasticity gate (per-layer enables are ``net.plastic``).

    Attributes
    ----------
    weights, v : list of ndarray
        ``(B, n_out, n_in)`` and ``(B, n_out)`` float16 per layer.
    traces : list of ndarray
        ``L + 1`` arrays ``(B, n)``; ``traces[0]`` is the input trace.
    active_inputs : list of ndarray
        After a step: per layer, the number of non-zero inputs each episode's
        psum consumed, ``(B,)`` ints (what the cycle model needs).
    """

    def __init__(self, net: NetworkConfig, coeffs: Sequence[Mapping[str, np.ndarray]], *, plasticity: bool = True):
        if not isinstance(net, NetworkConfig):
            raise ValueError(f"net: expected a NetworkConfig, got {type(net).__name__}")
        self.net = net
        self.coeffs = check_coeffs(net, coeffs)
        self.plasticity = bool(plasticity)
        self._lam, self._v_th, self._v_reset = F16(net.lam), F16(net.v_th), F16(net.v_reset)
        self._w_max = None if net.w_max is None else F16(net.w_max)
        self.reset(batch=1)

    @property
    def batch(self) -> int:
        return self.traces[0].shape[0]

    def reset(self, batch: int = 1) -> None:
        """Start ``batch`` new episodes: W, V and all traces become +0."""
        if isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch < 1:
            raise ValueError(f"batch={batch!r}: must be an integer >= 1")
        sizes = self.net.sizes
        self.weights = [np.zeros((batch, *self.net.layer_shape(l)), F16) for l in range(self.net.n_layers)]
        self.v = [np.zeros((batch, n), F16) for n in sizes[1:]]
        self.traces = [np.zeros((batch, n), F16) for n in sizes]
        self.active_inputs = [np.zeros(batch, np.int64) for _ in range(self.net.n_layers)]

    def step(self, x: np.ndarray) -> np.ndarray:
        """Advance every episode by one timestep; return the last layer's outputs ``(B, nL)``."""
        net = self.net
        a = check_array("x", x, (self.batch, net.sizes[0]))
        with np.errstate(all="ignore"):  # overflow to inf and NaN are IEEE results, not errors
            out: np.ndarray = self._step(a)
        return out

    # The step functions a timestep applies, in the order of _step: the one writing of
    # that order, which a model on another array library shares by giving its own
    # functions, state and constants (fireflyp.golden_torch.TorchGolden)
    _trace_update = staticmethod(trace_update)
    _psum = staticmethod(psum)
    _lif_neuron = staticmethod(lif_neuron)
    _plasticity_update = staticmethod(plasticity_update)

    def _state(self) -> tuple[list[Any], list[Any], list[Any]]:
        """The lists ``_step`` reads and writes: weights, V and traces."""
        return self.weights, self.v, self.traces

    def _constants(self) -> tuple[Any, Any, Any, Any]:
        """λ, v_th, v_reset and w_max as the step functions take them."""
        return self._lam, self._v_th, self._v_reset, self._w_max

    def _layer_coeffs(self, layer: int) -> Mapping[str, Any]:
        return self.coeffs[layer]

    @staticmethod
    def _count_active(a: Any) -> np.ndarray:
        """Per episode, the non-zero inputs a psum consumes (``(B,)`` ints)."""
        return np.asarray(np.count_nonzero(a, axis=1))

    def _step(self, a: Any) -> Any:
        """One timestep on the state of :meth:`_state` (arrays of the model's library)."""
        net = self.net
        weights, v, traces = self._state()
        lam, v_th, v_reset, w_max = self._constants()
        traces[0] = self._trace_update(traces[0], a, lam)
        for l in range(net.n_layers):
            self.active_inputs[l] = self._count_active(a)
            current = self._psum(weights[l], a)
            if net.neurons[l] == "lif":
                a, v[l] = self._lif_neuron(v[l], current, v_th, v_reset)
            else:
                a = current
            traces[l + 1] = self._trace_update(traces[l + 1], a, lam)
            if self.plasticity and net.plastic[l]:
                self._plasticity_update(weights[l], traces[l], traces[l + 1], self._layer_coeffs(l), w_max)
        return a

    def run(self, xs: np.ndarray) -> np.ndarray:
        """Step through ``xs`` of shape ``(T, B, n0)``; return outputs ``(T, B, nL)``."""
        if not isinstance(xs, np.ndarray) or xs.ndim != 3:
            raise ValueError("xs: expected a float16 array of shape (T, B, n0)")
        return np.stack([self.step(x) for x in xs])


def random_coeffs(
    net: NetworkConfig, rng: np.random.Generator, scale: Sequence[float] = (0.05, 0.05, 0.05, 0.01)
) -> list[dict[str, np.ndarray]]:
    """Random float16 coefficients, ``N(0, scale)`` per term: for demos and tests."""
    return [
        {name: (rng.standard_normal(net.layer_shape(l)) * s).astype(F16) for name, s in zip(COEFF_NAMES, scale)}
        for l in range(net.n_layers)
    ]
