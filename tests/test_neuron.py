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
    hw = HardwareConfig(
        lanes=geo.lanes, add_latency=geo.add_latency, mul_latency=geo.mul_latency, mem_latency=geo.mem_latency
    )
    assert run.cycles == cycles.neuron_cycles(n, hw, geo.kind)


def _nan_events_equal(run):
    """Events equal with any NaN equal to any NaN (the RTL emits 0x7E00)."""
    if len(run.events) != len(run.expected_events):
        return False
    nan = lambda b: (b & 0x7C00) == 0x7C00 and (b & 0x3FF) != 0  # noqa: E731
    return all(i == j and (a == b or (nan(a) and nan(b))) for (i, a), (j, b) in zip(run.events, run.expected_events))


@pytest.mark.parametrize(
    "geo",
    [
        NeuronGeometry(5, 2, "lif"),
        NeuronGeometry(6, 3, "linear", 1, 0),
        NeuronGeometry(7, 2, "lif", 2, 3),  # a registered output
        NeuronGeometry(6, 4, "lif", 2, 3, mem_latency=2),  # memories read through DO_REG
        NeuronGeometry(5, 2, "linear", 2, 2, mem_latency=2),
    ],
    ids=str,
)
def test_small_units_on_every_backend(geo, backend):
    check(geo, np.random.default_rng(geo.n_out), backend)


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
@pytest.mark.parametrize(
    "geo",
    [NeuronGeometry(5, 2, "lif", trace_halving=True), NeuronGeometry(9, 4, "linear", 1, 3, trace_halving=True)],
    ids=str,
)
def test_trace_halving_units_match_the_multiplier(geo, backend):
    # λ = 0.5 built in: the halving has the multiplier's latency, so the cycles are the same
    rng = np.random.default_rng(geo.n_out + 100)
    for _ in range(2):
        check(geo, rng, backend)
    with pytest.raises(ValueError, match="lam=0.75"):
        run_neuron(geo, *(np.zeros(geo.n_out, F16) for _ in range(3)), lam=0.75, backend=backend)


@pytest.mark.parametrize(
    "geo",
    [
        NeuronGeometry(37, 4, "lif", 3, 2),
        NeuronGeometry(10, 4, "linear", 2, 3),
        pytest.param(NeuronGeometry(16, 1, "lif", 1, 4), marks=pytest.mark.slow),
    ],
    ids=str,
)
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


@pytest.mark.parametrize("lanes", [2, 16])
def test_lif_converts_lint_clean(tmp_path, lanes):
    assert lint(convert(neuron_design(NeuronGeometry(7, lanes, "lif")), tmp_path)) == []


def test_the_lanes_are_shifted_only_above_eight():
    # (the shifted walk is held exact at P = 16 by tests/test_accelerator.py: this bench's
    # host port carries at most 64 bits, four lanes)
    assert [NeuronGeometry(4, p).shifted_lanes for p in (1, 8, 9, 16)] == [False, False, True, True]


def test_bad_geometry_is_rejected():
    with pytest.raises(ValueError, match="kind='relu'"):
        NeuronGeometry(4, 2, "relu")
    with pytest.raises(ValueError, match="add_latency must be >= 1"):
        NeuronGeometry(4, 2, "lif", add_latency=0)


def _fire_thresholds(backend: str, workdir) -> np.ndarray:
    """``fire_threshold`` of every binary16 ``v_th``, from the unit on ``backend``."""
    from myhdl import Signal, StopSimulation, block, delay, instance, intbv

    from fireflyp.hdl.neuron import fire_threshold
    from myhdl_benches import simulate, unit_under_test

    v_th, t = Signal(intbv(0)[16:]), Signal(intbv(0)[16:])
    got = np.zeros(1 << 16, np.uint16)

    @block
    def bench():
        @instance
        def sweep():
            for bits in [*range(1, 1 << 16), 0]:  # 0 last: a first value equal to the reset fires no event
                v_th.next = bits
                yield delay(1)
                got[bits] = int(t)
            raise StopSimulation

        return sweep

    simulate(
        bench(), unit_under_test(backend, workdir, "fire_threshold", fire_threshold, {"v_th": v_th, "t": t}, {"t"})
    )
    return got


@pytest.mark.parametrize("backend", ["icarus", pytest.param("myhdl", marks=pytest.mark.slow)], indirect=True)
def test_the_lif_compares_v_plus_i_with_a_threshold_that_fires_exactly_like_the_halved_v(backend, tmp_path):
    # the LIF fires where (V + I) * 0.5 >= v_th; the RTL compares V + I with fire_threshold(v_th)
    # in parallel with the halving. Every v_th against every x, i.e. all 2^32 pairs.
    thresholds = _fire_thresholds(backend, tmp_path)
    x = np.arange(1 << 16, dtype=np.uint32).astype(np.uint16)
    with np.errstate(invalid="ignore"):
        halved = (x.view(F16) * F16(0.5)).astype(np.float32)  # numpy rounds to nearest even, as fp16_half
    as_float = lambda bits: np.asarray(bits, np.uint16).view(F16).astype(np.float32)  # noqa: E731  (exact)
    x_values, chunk = as_float(x), 512
    for first in range(0, 1 << 16, chunk):
        v_th = as_float(np.arange(first, first + chunk, dtype=np.uint32).astype(np.uint16))[:, None]
        expected = halved[None, :] >= v_th
        got = x_values[None, :] >= as_float(thresholds[first : first + chunk])[:, None]
        wrong = np.argwhere(expected != got)
        assert not len(wrong), (
            f"v_th=0x{first + wrong[0][0]:04x}, x=0x{wrong[0][1]:04x}: fires "
            f"{bool(got[tuple(wrong[0])])}, the halved V {bool(expected[tuple(wrong[0])])}"
        )


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_the_lif_threshold_key_compares_like_the_binary16_values(backend):
    # at_least(x, order_key(t)) == (x >= t) for every x and a threshold of every kind
    from myhdl import Signal, block, intbv

    from fireflyp.cosim.backends import get_backend
    from fireflyp.hdl.design import Design, Port
    from fireflyp.hdl.neuron import at_least, order_key

    thresholds = np.asarray(
        [
            0x0001,
            0x8001,
            0x0002,
            0x03FF,
            0x0400,
            0x07FF,
            0x3C00,
            0xBC00,
            0x7BFF,
            0xFBFF,
            0x7C00,
            0xFC00,
            0x7E00,
            0xFE01,
            0x1234,
            0x9234,
        ],
        np.uint16,
    )

    @block
    def chain(clk, x, t, y):  # order_key feeding at_least, as the LIF has them (less the register)
        key, never = Signal(intbv(0)[16:]), Signal(bool(0))
        return order_key(t, key, never), at_least(x, key, never, y)

    design = Design(
        "lif_compare", chain, (Port("clk", 1, "in"), Port("x", 16, "in"), Port("t", 16, "in"), Port("y", 1, "out"))
    )
    x = np.tile(np.arange(1 << 16, dtype=np.uint64), len(thresholds))
    t = np.repeat(thresholds.astype(np.uint64), 1 << 16)
    got = get_backend(backend).stream(design, {"x": x, "t": t})["y"].astype(bool)
    as_float = lambda bits: np.asarray(bits, np.uint16).view(F16).astype(np.float32)  # noqa: E731
    expected = as_float(x) >= as_float(t)
    wrong = np.flatnonzero(expected != got)
    assert not len(wrong), f"t=0x{int(t[wrong[0]]):04x}, x=0x{int(x[wrong[0]]):04x}: {got[wrong[0]]}"
