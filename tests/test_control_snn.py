"""The JAX controller used for training computes what the golden model specifies."""

import jax.numpy as jnp
import numpy as np
import pytest

from fireflyp.config import NetworkConfig
from fireflyp.golden import COEFF_NAMES, Golden, lif_neuron, plasticity_update, trace_update
from fireflyp.workloads.control import snn

NET = NetworkConfig(
    sizes=[5, 7, 3], neurons=["lif", "linear"], lam=0.5, v_th=0.5, v_reset=0.0, w_max=2.0, plastic=[True, True]
)


def _jax_run(net, controller, theta, xs):
    params = snn.unflatten(net, controller, jnp.asarray(theta, jnp.float32))
    state = snn.initial_state(net, controller, params)
    outputs = []
    for x in xs:
        state, y = snn.step(net, controller, params, state, jnp.asarray(x, jnp.float32))
        outputs.append(np.asarray(y))
    return state, np.stack(outputs)


def _psum_float32(w, a):
    """docs/design.md §3's psum (ascending j, zero inputs skipped) accumulated in float32
    (``golden.psum`` accumulates in float16)."""
    acc = np.zeros(w.shape[:2], np.float32)
    for j in np.flatnonzero(a[0]):
        acc += w[:, :, j] * a[:, j, None]
    return acc


def _golden_float32(net, coeffs, xs):
    """The golden model's own step functions applied to float32 arrays (rounding aside,
    the specification)."""
    f = np.float32
    w = [np.zeros((1, *net.layer_shape(l)), f) for l in range(net.n_layers)]
    v = [np.zeros((1, n), f) for n in net.sizes[1:]]
    s = [np.zeros((1, n), f) for n in net.sizes]
    outputs = []
    for x in xs:
        a = x[None].astype(f)
        s[0] = trace_update(s[0], a, f(net.lam))
        for l in range(net.n_layers):
            current = _psum_float32(w[l], a)
            if net.neurons[l] == "lif":
                a, v[l] = lif_neuron(v[l], current, f(net.v_th), f(net.v_reset))
                a = a.astype(f)
            else:
                a = current
            s[l + 1] = trace_update(s[l + 1], a, f(net.lam))
            plasticity_update(w[l], s[l], s[l + 1], coeffs[l], f(net.w_max))
        outputs.append(a[0])
    return w, v, s, np.stack(outputs)


def _flat(coeffs, net):
    return np.concatenate([coeffs[l][name].ravel() for name, l, _ in snn.param_shapes(net, "plastic")])


def test_plastic_controller_follows_the_golden_step_functions():
    rng = np.random.default_rng(3)
    coeffs = [
        {
            name: rng.normal(0, s, NET.layer_shape(l)).astype(np.float32)
            for name, s in zip(COEFF_NAMES, (0.3, 0.2, 0.2, 0.05))
        }
        for l in range(NET.n_layers)
    ]
    xs = rng.normal(0, 1, (30, NET.sizes[0])).astype(np.float32)
    xs[rng.random(xs.shape) < 0.3] = 0.0  # skipped inputs
    state, ys = _jax_run(NET, "plastic", _flat(coeffs, NET), xs)
    w, v, s, ref = _golden_float32(NET, coeffs, xs)
    assert np.abs(ref).max() > 0.1  # the network did something
    np.testing.assert_allclose(ys, ref, rtol=1e-5, atol=1e-6)
    for l in range(NET.n_layers):
        np.testing.assert_allclose(state.weights[l], w[l][0], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(state.v[l], v[l][0], rtol=1e-5, atol=1e-6)
    for l in range(NET.n_layers + 1):
        np.testing.assert_allclose(state.traces[l], s[l][0], rtol=1e-5, atol=1e-6)


def test_equal_to_fp16_golden_where_no_rounding_happens():
    """Dyadic coefficients and spike inputs: every float16 operation is exact, so the
    float32 controller must give the golden model's bits (spikes, resets, clip included)."""
    rng = np.random.default_rng(0)
    coeffs16 = [
        {name: (rng.integers(-4, 5, NET.layer_shape(l)) / 8).astype(np.float16) for name in COEFF_NAMES}
        for l in range(NET.n_layers)
    ]
    xs = (rng.random((3, NET.sizes[0])) < 0.6).astype(np.float16)
    golden = Golden(NET, coeffs16)
    ref = golden.run(xs[:, None])[:, 0]
    flat = _flat([{k: c[k].astype(np.float32) for k in COEFF_NAMES} for c in coeffs16], NET)
    state, ys = _jax_run(NET, "plastic", flat, xs.astype(np.float32))
    assert np.count_nonzero(ref) > 0
    np.testing.assert_array_equal(ys, ref.astype(np.float32))
    for l in range(NET.n_layers):
        np.testing.assert_array_equal(state.weights[l], golden.weights[l][0].astype(np.float32))
        np.testing.assert_array_equal(state.v[l], golden.v[l][0].astype(np.float32))


def test_weights_controller_keeps_its_weights_and_has_no_plasticity():
    net = NetworkConfig(sizes=[5, 7, 3], neurons=["lif", "linear"], plastic=[False, False])
    rng = np.random.default_rng(1)
    theta = rng.normal(0, 0.5, snn.n_params(net, "weights")).astype(np.float32)
    xs = rng.normal(0, 1, (6, 5)).astype(np.float32)
    state, ys = _jax_run(net, "weights", theta, xs)
    params = snn.unflatten(net, "weights", theta)
    for l in range(net.n_layers):
        np.testing.assert_array_equal(state.weights[l], params[l]["weight"])
    # first step: the hidden layer sees W1·x, V = I/2, spikes where I/2 >= 0.5
    current = params[0]["weight"] @ xs[0]
    spikes = (current * 0.5 >= 0.5).astype(np.float32)
    np.testing.assert_allclose(ys[0], params[1]["weight"] @ spikes, rtol=1e-6)


def test_param_layout_round_trips():
    theta = np.arange(snn.n_params(NET, "plastic"), dtype=np.float32)
    layers = snn.unflatten(NET, "plastic", theta)
    assert [sorted(layer) for layer in layers] == [sorted(COEFF_NAMES)] * 2
    np.testing.assert_array_equal(_flat(layers, NET), theta)
    assert snn.n_params(NET, "weights") == 5 * 7 + 7 * 3
    with pytest.raises(ValueError, match="controller='hebbian'"):
        snn.param_shapes(NET, "hebbian")
