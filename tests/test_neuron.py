"""The neuron and trace unit against the golden model's LIF/linear and trace steps:
bit for bit, cycle for cycle against ``fireflyp.cycles.neuron_cycles``."""

import numpy as np
import pytest

from fireflyp import cycles
from fireflyp.config import HardwareConfig
from fireflyp.golden import bits_equal as same
from fireflyp.cosim.neuron_check import neuron_design, run_neuron
from fireflyp.hdl.neuron import NeuronGeometry
from fireflyp.hdl.design import convert, lint

F16 = np.float16


def check(geo, rng, backend, **constants):
    n = geo.n_out
    current = (rng.standard_normal(n) * 1.5).astype(F16)
    current[rng.integers(0, n)] = rng.choice([0.0, -0.0, np.nan])
    v_old = (rng.standard_normal(n) * 0.5).astype(F16)
    s_old = (rng.random(n) * 2).astype(F16)
    run = run_neuron(geo, current, v_old, s_old, backend=backend, **constants)
    assert same(run.a, run.expected_a), f"a: {run.a} != {run.expected_a}"
    assert same(run.trace, run.expected_trace), f"trace: {run.trace} != {run.expected_trace}"
    assert [(i, b) for i, b in run.events] == run.expected_events or _nan_events_equal(run)
    if geo.kind == "lif":
        assert same(run.v, run.expected_v), f"V: {run.v} != {run.expected_v}"
    hw = HardwareConfig(lanes=geo.lanes, add_latency=geo.add_latency, mul_latency=geo.mul_latency)
    assert run.cycles == cycles.neuron_cycles(n, hw, geo.kind)


def _nan_events_equal(run):
    """Events equal with any NaN equal to any NaN (the RTL emits 0x7E00)."""
    if len(run.events) != len(run.expected_events):
        return False
    nan = lambda b: (b & 0x7C00) == 0x7C00 and (b & 0x3FF) != 0  # noqa: E731
    return all(i == j and (a == b or (nan(a) and nan(b))) for (i, a), (j, b) in zip(run.events, run.expected_events))


@pytest.mark.parametrize("geo", [NeuronGeometry(5, 2, "lif"), NeuronGeometry(6, 3, "linear", 1, 0),
                                 NeuronGeometry(7, 2, "lif", 2, 3)], ids=str)   # the last: a registered output
def test_small_units_on_every_backend(geo, backend):
    check(geo, np.random.default_rng(geo.n_out), backend)


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
@pytest.mark.parametrize("geo", [NeuronGeometry(5, 2, "lif", trace_halving=True),
                                 NeuronGeometry(9, 4, "linear", 1, 3, trace_halving=True)], ids=str)
def test_trace_halving_units_match_the_multiplier(geo, backend):
    # λ = 0.5 built in: the halving has the multiplier's latency, so the cycles are the same
    rng = np.random.default_rng(geo.n_out + 100)
    for _ in range(2):
        check(geo, rng, backend)
    with pytest.raises(ValueError, match="lam=0.75"):
        run_neuron(geo, *(np.zeros(geo.n_out, F16) for _ in range(3)), lam=0.75, backend=backend)


@pytest.mark.parametrize("geo", [NeuronGeometry(37, 4, "lif", 3, 2), NeuronGeometry(10, 4, "linear", 2, 3),
                                 pytest.param(NeuronGeometry(16, 1, "lif", 1, 4), marks=pytest.mark.slow)], ids=str)
def test_seeded_sweep_on_verilator(geo, backend):
    rng = np.random.default_rng(geo.n_out)
    for v_th, v_reset in ((0.5, 0.0), (0.25, -0.125), (1.0, 0.5)):
        check(geo, rng, backend, lam=0.75, v_th=v_th, v_reset=v_reset)


def test_the_lif_output_register_costs_no_cycle():
    """Where λ·S comes later than V + I (mul > add), a's register fills the wait."""
    registered, plain = NeuronGeometry(7, 2, "lif", 2, 3), NeuronGeometry(7, 2, "lif", 3, 3)
    assert registered.output_registered and not plain.output_registered
    assert registered.a_ready == 4 and registered.trace_start == 4 == 1 + registered.mul_latency
    hw = HardwareConfig(lanes=2, add_latency=2, mul_latency=3)
    assert cycles.neuron_cycles(7, hw) == 7 + 4 + 2


def test_lif_converts_lint_clean(tmp_path):
    assert lint(convert(neuron_design(NeuronGeometry(7, 2, "lif")), tmp_path)) == []


def test_bad_geometry_is_rejected():
    with pytest.raises(ValueError, match="kind='relu'"):
        NeuronGeometry(4, 2, "relu")
    with pytest.raises(ValueError, match="add_latency must be >= 1"):
        NeuronGeometry(4, 2, "lif", add_latency=0)
