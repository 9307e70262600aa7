"""The forward engine's psum unit against the golden model's psum: bit for bit,
and cycle for cycle against ``fireflyp.cycles.psum_cycles``."""

import numpy as np
import pytest

from fireflyp import cycles
from fireflyp.config import HardwareConfig
from fireflyp.cosim.psum_check import psum_design, run_psum
from fireflyp.hdl.psum import PsumGeometry
from fireflyp.hdl.design import convert, lint

F16 = np.float16


def inputs(rng, n_in, kind):
    if kind == "zeros":
        return np.zeros(n_in, F16)
    if kind == "dense":
        return (rng.standard_normal(n_in) * 2).astype(F16)
    choice = rng.integers(0, 4, n_in)  # zero, -0, spike, value
    values = rng.standard_normal(n_in).astype(F16)
    return np.select([choice == 0, choice == 1, choice == 2], [0.0, -0.0, 1.0], values).astype(F16)


def check(geo, rng, backend, kind="mixed", weights=None):
    w = weights if weights is not None else (rng.standard_normal((geo.n_out, geo.n_in)) * 3).astype(F16)
    a = inputs(rng, geo.n_in, kind)
    run = run_psum(geo, w, a, backend)
    same = (run.sums.view(np.uint16) == run.expected.view(np.uint16)) | (np.isnan(run.sums) & np.isnan(run.expected))
    assert same.all(), (
        f"{geo}: neuron {np.flatnonzero(~same)[0]}: RTL {run.sums[~same][0]} golden {run.expected[~same][0]}"
    )
    hw = HardwareConfig(
        lanes=geo.lanes, add_latency=geo.add_latency, mul_latency=geo.mul_latency, mem_latency=geo.mem_latency
    )
    assert run.cycles == cycles.psum_cycles(geo.n_in, geo.n_out, run.events, hw, geo.width), geo
    return run


@pytest.mark.parametrize(
    "geo",
    [
        PsumGeometry.layer(5, 3, 2, 2, 2),
        PsumGeometry.layer(4, 7, 2, 1, 0),
        PsumGeometry.layer(5, 3, 2, 2, 2, mem_latency=2),
    ],
    ids=str,
)
def test_small_units_on_every_backend(geo, backend):
    rng = np.random.default_rng(geo.n_in * 7 + geo.n_out)
    check(geo, rng, backend)


@pytest.mark.parametrize(
    "geo",
    [
        PsumGeometry.layer(6, 7, 2, 2, 2, width=3),  # two groups of 3 tiles, the second with one
        PsumGeometry.layer(4, 9, 1, 2, 0, width=4),  # two waits behind the adder; no multiplier register
        PsumGeometry.layer(5, 3, 2, 2, 2, mem_latency=2, width=3),  # one group, an empty slot
    ],
    ids=str,
)
def test_groups_wider_than_the_adder_on_every_backend(geo, backend):
    """Groups of more tiles than the adder's latency: each running sum circulates through
    registers behind the adder until its tile's next slot; the sums stay the golden
    model's and the pass takes ``width`` slots an event per group."""
    rng = np.random.default_rng(geo.n_in * 11 + geo.width)
    for kind in ("mixed", "dense", "zeros"):
        check(geo, rng, backend, kind)


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
@pytest.mark.parametrize(
    "geo",
    [
        PsumGeometry.layer(28, 16, 4, 3, 2),
        PsumGeometry.layer(28, 16, 4, 3, 2, mem_latency=2),
        PsumGeometry.layer(28, 40, 4, 3, 2, mem_latency=2, width=4),
        pytest.param(PsumGeometry.layer(9, 11, 4, 2, 2), marks=pytest.mark.slow),
        pytest.param(PsumGeometry.layer(8, 1, 1, 2, 3), marks=pytest.mark.slow),
        pytest.param(PsumGeometry.layer(3, 9, 3, 3, 1), marks=pytest.mark.slow),
    ],
    ids=str,
)
def test_seeded_sweep_on_verilator(geo, backend):
    rng = np.random.default_rng(len(str(geo)))
    for kind in ("mixed", "dense", "zeros", "mixed", "mixed"):
        check(geo, rng, backend, kind)


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_zero_inputs_are_skipped_even_against_infinite_weights(backend):
    geo = PsumGeometry.layer(6, 5, 2, 2, 2)
    rng = np.random.default_rng(5)
    w = (rng.standard_normal((5, 6))).astype(F16)
    w[:, ::2] = np.inf  # inf * 0 would be NaN
    a = np.zeros(6, F16)
    a[1::2] = [0.5, 1.0, -3.0]
    run = run_psum(geo, w, a, backend)
    assert np.isfinite(run.sums).all() and np.array_equal(run.sums.view(np.uint16), run.expected.view(np.uint16))


@pytest.mark.parametrize(
    "geo",
    [
        PsumGeometry.layer(6, 7, 2, 2, 2),
        PsumGeometry.layer(8, 3, 4, 2, 2),
        PsumGeometry.layer(6, 7, 2, 2, 2, mem_latency=2),
        PsumGeometry.layer(6, 7, 2, 2, 2, mem_latency=2, width=4),
    ],
    ids=["general", "single-group", "registered-reads", "wide-groups"],
)
def test_converted_psum_unit_passes_lint(tmp_path, geo):
    # The single group (its group-advance branch never runs) used to overflow a
    # 1-bit counter; counters are now sized for their last value.
    warnings = lint(convert(psum_design(geo), tmp_path))
    assert [w for w in warnings if "WIDTH" in w] == [], warnings
