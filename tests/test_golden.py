"""Hand-worked trajectories for each step of the numeric contract (docs/design.md §3)."""

import numpy as np
import pytest

from fireflyp.config import NetworkConfig
from fireflyp.golden import COEFF_NAMES, Golden, bits_equal, random_coeffs

pytestmark = pytest.mark.smoke  # part of `make smoke`

F16 = np.float16
NAN, INF = float("nan"), float("inf")


def f16(*values):
    return np.array(values, F16)


def coeffs_for(net, **values):
    """Uniform coefficients per layer, e.g. ``alpha=1.0``; missing terms are 0."""
    return [{n: np.full(net.layer_shape(l), values.get(n, 0.0), F16) for n in COEFF_NAMES} for l in range(net.n_layers)]


def single(sizes, neurons, **kw):
    net = NetworkConfig(sizes=sizes, neurons=neurons, **kw)
    return net, Golden(net, coeffs_for(net), plasticity=False)


def test_zero_inputs_are_skipped_not_multiplied():
    net, g = single([3, 1], ["linear"])
    g.weights[0][0, 0] = [INF, 2.0, INF]
    # inf * 0 would be NaN: skipping ±0 inputs is part of the definition.
    y = g.step(f16(0.0, 1.0, -0.0)[None])
    assert y.tolist() == [[2.0]]
    assert g.active_inputs[0].tolist() == [1]


def test_psum_accumulates_sequentially_in_ascending_j():
    net, g = single([3, 1], ["linear"])
    g.weights[0][0, 0] = [2048.0, 1.0, 1.0]
    # (2048 + 1) rounds to 2048 (tie to even), twice; 1 + 1 first would give 2050.
    assert g.step(f16(1, 1, 1)[None]).tolist() == [[2048.0]]


def test_all_inputs_zero_gives_positive_zero_current():
    net, g = single([2, 1], ["linear"])
    g.weights[0][0, 0] = [-1.0, -1.0]
    y = g.step(f16(0, 0)[None])
    assert y[0, 0] == 0 and not np.signbit(y[0, 0])


def test_lif_halving_threshold_and_reset():
    net, g = single([1, 1], ["lif"], v_th=0.5, v_reset=0.125)
    g.weights[0][0, 0, 0] = 1.0
    assert g.step(f16(1.5)[None]).tolist() == [[1.0]]  # V = 0.75 >= 0.5: spike
    assert g.v[0].tolist() == [[0.125]]  # reset to v_reset
    assert g.step(f16(0.5)[None]).tolist() == [[0.0]]  # V = (0.125 + 0.5) * 0.5
    assert g.v[0].tolist() == [[0.3125]]
    assert g.step(f16(0.6875)[None]).tolist() == [[1.0]]  # exactly v_th spikes: (0.3125 + 0.6875) / 2


def test_nan_input_does_not_spike():
    net, g = single([1, 1], ["lif"])
    g.weights[0][0, 0, 0] = 1.0
    assert g.step(f16(NAN)[None]).tolist() == [[0.0]]
    assert np.isnan(g.v[0][0, 0])
    assert np.isnan(g.traces[0][0, 0])


def test_traces_decay_through_subnormals_to_zero():
    net, g = single([1, 1], ["linear"], lam=0.5)
    g.step(f16(1.0)[None])
    seen = [float(g.traces[0][0, 0])]
    for _ in range(25):
        g.step(f16(0.0)[None])
        seen.append(float(g.traces[0][0, 0]))
    assert seen[14] == 2.0**-14  # smallest normal
    assert seen[15] == 2.0**-15  # subnormal, kept (no flush to zero)
    assert seen[24] == 2.0**-24  # smallest subnormal
    assert seen[25] == 0.0  # 2^-25 ties to even: 0


def test_linear_layer_outputs_psum_and_keeps_v_zero():
    net, g = single([2, 2], ["linear"])
    g.weights[0][0] = [[0.5, 0.25], [-3.0, 1.0]]
    assert g.step(f16(2.0, 4.0)[None]).tolist() == [[2.0, -2.0]]
    assert g.v[0].tolist() == [[0.0, 0.0]]


def test_plasticity_rule_by_hand():
    net = NetworkConfig(sizes=[1, 1], neurons=["linear"], lam=0.5)
    g = Golden(net, coeffs_for(net, alpha=1.0, beta=2.0, gamma=3.0, delta=0.5))
    g.step(f16(1.0)[None])
    # S0 = 1, I = 0, S1 = 0: Δ = 0 + 2·1 + 0 + 0.5
    assert g.weights[0].item() == 2.5
    g.step(f16(1.0)[None])
    # S0 = 1.5, I = 2.5, S1 = 2.5, p = 3.75: Δ = (3.75 + 3) + (7.5 + 0.5) = 14.75
    assert g.traces[0].item() == 1.5 and g.traces[1].item() == 2.5
    assert g.weights[0].item() == 17.25


def test_plasticity_adder_tree_order():
    net = NetworkConfig(sizes=[1, 1], neurons=["linear"], lam=0.5)
    g = Golden(net, coeffs_for(net, alpha=1024.0, beta=1.0, gamma=0.5, delta=1.0))
    g.weights[0][:] = 2.0
    g.step(f16(1.0)[None])  # S0 = 1, S1 = 2, p = 2
    # ((2048 + 1) + (1 + 1)) = 2048 + 2 = 2050; a left-to-right sum would give 2048.
    assert g.weights[0].item() == 2.0 + 2050.0


def test_w_max_clips_both_ways():
    net = NetworkConfig(sizes=[1, 2], neurons=["linear"], w_max=2.0)
    c = coeffs_for(net)
    c[0]["delta"][:] = [[0.75], [-0.75]]
    g = Golden(net, c)
    history = []
    for _ in range(4):
        g.step(f16(0.0)[None])
        history.append(g.weights[0][0, :, 0].tolist())
    assert history == [[0.75, -0.75], [1.5, -1.5], [2.0, -2.0], [2.0, -2.0]]


def test_plasticity_gate_global_and_per_layer():
    net = NetworkConfig(sizes=[2, 3, 2], neurons=["lif", "linear"], plastic=[False, True])
    c = coeffs_for(net, delta=0.25)
    g = Golden(net, c)
    g.step(f16(1, 1)[None])
    assert not g.weights[0].any() and (g.weights[1] == 0.25).all()
    off = Golden(net, c, plasticity=False)
    off.step(f16(1, 1)[None])
    assert not off.weights[0].any() and not off.weights[1].any()


def test_reset_starts_a_fresh_episode():
    net = NetworkConfig(sizes=[4, 6, 3], neurons=["lif", "linear"])
    rng = np.random.default_rng(1)
    coeffs = random_coeffs(net, rng)
    xs = rng.uniform(0, 1, (5, 2, 4)).astype(F16)
    g = Golden(net, coeffs)
    g.reset(batch=2)
    first = g.run(xs)
    g.reset(batch=2)
    for state in (*g.weights, *g.v, *g.traces):
        assert not state.any() and not np.signbit(state).any()
    np.testing.assert_array_equal(g.run(xs), first)


def test_batch_entries_are_independent():
    net = NetworkConfig(sizes=[5, 8, 3], neurons=["lif", "lif"], w_max=4.0)
    rng = np.random.default_rng(2)
    coeffs = random_coeffs(net, rng)
    xs = (rng.uniform(0, 1, (6, 3, 5)) * (rng.uniform(0, 1, (6, 3, 5)) > 0.4)).astype(F16)
    g = Golden(net, coeffs)
    g.reset(batch=3)
    together = g.run(xs)
    for b in range(3):
        alone = Golden(net, coeffs)
        np.testing.assert_array_equal(alone.run(xs[:, b : b + 1]), together[:, b : b + 1])
        np.testing.assert_array_equal(alone.weights[1][0], g.weights[1][b])


@pytest.mark.parametrize(
    "field, bad, match",
    [
        ("x", np.zeros((1, 3), np.float32), "dtype is float32"),
        ("x", np.zeros((2, 3), F16), r"shape is \(2, 3\), expected \(1, 3\)"),
        ("x", [[0.0, 0.0, 0.0]], "expected a numpy.float16 array"),
    ],
)
def test_bad_step_input_names_the_field(field, bad, match):
    net, g = single([3, 1], ["linear"])
    with pytest.raises(ValueError, match=f"^{field}: .*{match}"):
        g.step(bad)


def test_bad_coefficients_name_layer_and_term():
    net = NetworkConfig(sizes=[3, 2, 1], neurons=["lif", "linear"])
    good = coeffs_for(net)
    bad_shape = [good[0], {**good[1], "gamma": np.zeros((2, 1), F16)}]
    with pytest.raises(ValueError, match=r"coeffs\[1\]\['gamma'\]: shape is \(2, 1\), expected \(1, 2\)"):
        Golden(net, bad_shape)
    with pytest.raises(ValueError, match=r"coeffs\[0\]: expected keys"):
        Golden(net, [{"alpha": good[0]["alpha"]}, good[1]])
    with pytest.raises(ValueError, match=r"coeffs\[0\]\['delta'\]: dtype is float64"):
        Golden(net, [{**good[0], "delta": np.zeros((2, 3))}, good[1]])
    with pytest.raises(ValueError, match=r"coeffs\[0\]\['beta'\]: contains NaN"):
        Golden(net, [{**good[0], "beta": np.full((2, 3), NAN, F16)}, good[1]])
    with pytest.raises(ValueError, match="coeffs: expected a list of 2"):
        Golden(net, good[:1])
    with pytest.raises(ValueError, match="batch=0"):
        Golden(net, good).reset(batch=0)


def test_one_bitwise_comparison_for_float16_and_bit_patterns():
    from fireflyp.golden import bit_differences

    a = np.float16([1.0, -0.0, np.nan, 2.0])
    b = np.float16([1.0, 0.0, -np.nan, 3.0])
    assert bit_differences(a, b).tolist() == [False, True, False, True]  # -0 is not +0; NaN is NaN
    assert bit_differences(a.view(np.uint16), b.view(np.uint16)).tolist() == [False, True, False, True]
    assert not bits_equal(a, b) and bits_equal(a, a.copy()) and not bits_equal(a, a[:2])
