"""The whole accelerator against the golden model: bit for bit (outputs, weights,
V, traces after every timestep) and cycle for cycle (the device's own counter
against fireflyp.cycles), on the three backends, through the host stream port."""

import dataclasses

import numpy as np
import pytest

from fireflyp.config import HardwareConfig, NetworkConfig, ant_net, board_hardware, board_shape
from fireflyp.cosim.accelerator import Accelerator
from fireflyp.cosim.accelerator_check import compare, random_inputs
from fireflyp.cosim.lockstep import first_difference
from fireflyp import cycles
from fireflyp.golden import F16, Golden, random_coeffs
from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design, lint_waived
from fireflyp.hdl.neuron import NeuronGeometry
from fireflyp.hdl.design import convert, lint


def _net(sizes, seed=0, **kw):
    rng = np.random.default_rng(seed)
    neurons = kw.pop("neurons", ["lif"] * (len(sizes) - 2) + ["linear"] if len(sizes) > 2 else ["lif"])
    net = NetworkConfig(sizes=sizes, neurons=neurons, **kw)
    return net, random_coeffs(net, rng, scale=(0.5, 0.5, 0.5, 0.3)), rng


def _check(net, coeffs, rng, hw, backend, steps=4, kind="mixed", **kw):
    result = compare(net, coeffs, hw, backend, random_inputs(rng, steps, net.sizes[0], kind), **kw)
    assert result.ok, str(result.divergence)
    assert result.rtl_cycles == result.model_cycles
    return result


@pytest.mark.smoke
@pytest.mark.parametrize("backend", ["myhdl"], indirect=True)
def test_tiny_two_layers(backend):
    net, coeffs, rng = _net([3, 5, 2], w_max=1.0)
    _check(net, coeffs, rng, HardwareConfig(lanes=2), backend)


@pytest.mark.parametrize("backend", ["myhdl"], indirect=True)
def test_power_of_two_tile_count(backend):
    # 5 outputs on 3 lanes = 2 tiles: MyHDL's bounds checks catch a counter that
    # steps past its last value (Verilog would wrap silently)
    net, coeffs, rng = _net([4, 7, 5, 3], seed=2)
    _check(net, coeffs, rng, HardwareConfig(lanes=3), backend, steps=2)


@pytest.mark.smoke
@pytest.mark.parametrize("backend", ["icarus"], indirect=True)
def test_single_layer_and_overlap(backend):
    # L = 1: forward and update share the weight memory and run one after the other
    net, coeffs, rng = _net([4, 3], seed=1, neurons=["lif"], lam=0.75, v_th=0.25)
    _check(net, coeffs, rng, HardwareConfig(lanes=2), backend, steps=3)


@pytest.mark.parametrize("backend", ["icarus"], indirect=True)
def test_three_layers_overlapped(backend):
    # state read only at the end: the last layer's update overlaps the next step
    net, coeffs, rng = _net([4, 7, 5, 3], seed=2, w_max=2.0)
    _check(net, coeffs, rng, HardwareConfig(lanes=3), backend, steps=4, state_every_step=False)


SWEEP = [  # sizes, lanes, add/mul latency, options
    ([5, 9, 4], 4, 2, 2, dict()),
    ([6, 17, 3], 5, 3, 1, dict(w_max=0.5)),
    ([7, 4, 6, 2], 1, 1, 0, dict(neurons=["lif", "linear", "lif"], plastic=[True, False, True])),
    ([9, 12, 5], 8, 2, 2, dict(neurons=["linear", "lif"], v_reset=-0.25)),
]


@pytest.mark.parametrize("case", [pytest.param(0, marks=pytest.mark.smoke), *range(1, len(SWEEP))])
@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_seeded_sweep(case, backend):
    sizes, lanes, add, mul, options = SWEEP[case]
    net, coeffs, rng = _net(sizes, seed=10 + case, **options)
    hw = HardwareConfig(lanes=lanes, add_latency=add, mul_latency=mul)
    for state_every_step in (True, False):
        _check(net, coeffs, rng, hw, backend, steps=5, state_every_step=state_every_step)


# Plasticity lanes with fewer operators than the rule has operations (the rule's
# four products and four sums take turns): every simulator, every sharing choice.
@pytest.mark.smoke
@pytest.mark.parametrize("backend", ["myhdl"], indirect=True)
def test_fully_shared_plasticity_lanes(backend):
    net, coeffs, rng = _net([3, 5, 2], seed=20, w_max=1.0)
    _check(net, coeffs, rng, HardwareConfig(lanes=2, plasticity_pairs=1), backend, steps=3)


@pytest.mark.parametrize("backend", ["icarus"], indirect=True)
def test_two_pair_plasticity_lanes_three_layers(backend):
    net, coeffs, rng = _net([4, 7, 5, 3], seed=21, w_max=2.0)
    _check(net, coeffs, rng, HardwareConfig(lanes=3, plasticity_pairs=2), backend, steps=3)


@pytest.mark.parametrize("pairs, add, mul", [(1, 2, 2), (2, 3, 1), (1, 1, 0)])
@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_shared_plasticity_lanes(pairs, add, mul, backend):
    net, coeffs, rng = _net([7, 4, 6, 2], seed=22, neurons=["lif", "linear", "lif"], w_max=0.5)
    hw = HardwareConfig(lanes=3, add_latency=add, mul_latency=mul, plasticity_pairs=pairs)
    for state_every_step in (True, False):
        _check(net, coeffs, rng, hw, backend, steps=4, state_every_step=state_every_step)


@pytest.mark.parametrize("pairs", [1, 2])
@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_ant_control_config_shared_lanes(pairs, backend):
    net, coeffs, rng = _net(ant_net().sizes, seed=23)
    hw = HardwareConfig(lanes=16, plasticity_pairs=pairs)
    _check(net, coeffs, rng, hw, backend, steps=3, kind="spikes")
    _check(net, coeffs, rng, hw, backend, steps=4, kind="values", state_every_step=False)


# Coefficients in several narrower rows (HardwareConfig.coeff_beats), read on a
# word's first cycles: the same results and the same cycles, on every simulator.
@pytest.mark.parametrize("pairs, beats", [(2, 2), (1, 4)])
@pytest.mark.parametrize("backend", ["myhdl"], indirect=True)
def test_coefficients_in_beats(pairs, beats, backend):
    net, coeffs, rng = _net([3, 5, 2], seed=25, w_max=1.0)
    _check(net, coeffs, rng, HardwareConfig(lanes=2, plasticity_pairs=pairs, coeff_beats=beats), backend, steps=3)


@pytest.mark.parametrize("backend", ["icarus"], indirect=True)
def test_coefficients_in_two_beats_three_layers(backend):
    net, coeffs, rng = _net([4, 7, 5, 3], seed=26, w_max=2.0)
    _check(net, coeffs, rng, HardwareConfig(lanes=3, plasticity_pairs=1, coeff_beats=2), backend, steps=3)


# Block-RAM output registers (mem_latency = 2) on the engines' memories, registered
# start lines, and the deeper units the timing rework uses (docs/timing.md): every simulator.
@pytest.mark.parametrize("backend", ["myhdl", "icarus"], indirect=True)
def test_registered_memory_reads_and_starts(backend):
    net, coeffs, rng = _net([4, 7, 5, 3], seed=28, w_max=2.0)
    _check(
        net,
        coeffs,
        rng,
        HardwareConfig(lanes=3, plasticity_pairs=2, mem_latency=2, start_register=True),
        backend,
        steps=3,
    )


@pytest.mark.parametrize(
    "pairs, beats, add, mul, halving, starts",
    [(2, 1, 6, 7, True, True), (1, 4, 2, 3, False, False), (4, 1, 1, 1, False, True)],
)
@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_registered_memory_reads_across_latencies(pairs, beats, add, mul, halving, starts, backend):
    net, coeffs, rng = _net([7, 4, 6, 2], seed=29, neurons=["lif", "linear", "lif"], lam=0.5, w_max=0.5)
    hw = HardwareConfig(
        lanes=3,
        add_latency=add,
        mul_latency=mul,
        plasticity_pairs=pairs,
        coeff_beats=beats,
        trace_halving=halving,
        mem_latency=2,
        start_register=starts,
    )
    for state_every_step in (True, False):
        _check(net, coeffs, rng, hw, backend, steps=4, state_every_step=state_every_step)


@pytest.mark.parametrize("pairs, beats, add, mul", [(2, 2, 2, 2), (1, 2, 3, 1), (1, 4, 1, 0)])
@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_coefficients_in_beats_across_latencies(pairs, beats, add, mul, backend):
    net, coeffs, rng = _net([7, 4, 6, 2], seed=27, neurons=["lif", "linear", "lif"], w_max=0.5)
    hw = HardwareConfig(lanes=3, add_latency=add, mul_latency=mul, plasticity_pairs=pairs, coeff_beats=beats)
    for state_every_step in (True, False):
        _check(net, coeffs, rng, hw, backend, steps=4, state_every_step=state_every_step)


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_ant_on_the_board_default_with_coefficients_in_two_beats(backend):
    import dataclasses

    net, coeffs, rng = _net(ant_net().sizes, seed=28)
    hw = dataclasses.replace(board_hardware(), coeff_beats=2)
    _check(net, coeffs, rng, hw, backend, steps=3, kind="spikes")
    _check(net, coeffs, rng, hw, backend, steps=4, kind="values", state_every_step=False)


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_global_gate_off(backend):
    net, coeffs, rng = _net([5, 9, 4], seed=3)
    result = _check(net, coeffs, rng, HardwareConfig(lanes=4), backend, steps=3, plasticity=False)
    assert result.model_cycles > 0


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_ant_control_config(backend):
    net, coeffs, rng = _net(ant_net().sizes, seed=4)
    hw = HardwareConfig(lanes=16)
    _check(net, coeffs, rng, hw, backend, steps=4, kind="spikes")
    _check(net, coeffs, rng, hw, backend, steps=6, kind="values", state_every_step=False)


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_ant_on_the_board_default(backend):
    # P = 8, 2 operator pairs per plasticity lane, the trace decay built as a halving
    net, coeffs, rng = _net(ant_net().sizes, seed=24)
    _check(net, coeffs, rng, board_hardware(), backend, steps=3, kind="spikes")
    _check(net, coeffs, rng, board_hardware(), backend, steps=4, kind="values", state_every_step=False)


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_ant_on_the_board_default_with_its_adders_on_dsps(backend):
    # every FP16 adder's alignment and sum on a DSP48E1: the same numbers, the same cycles
    net, coeffs, rng = _net(ant_net().sizes, seed=26)
    hw = dataclasses.replace(board_hardware(), add_on_dsp=True)
    _check(net, coeffs, rng, hw, backend, steps=3, kind="spikes")
    _check(net, coeffs, rng, hw, backend, steps=3, kind="values", state_every_step=False)


@pytest.mark.parametrize("backend", ["myhdl"], indirect=True)
def test_dsp_adders_at_the_default_latencies(backend):
    net, coeffs, rng = _net([7, 9, 3], seed=27)
    _check(net, coeffs, rng, HardwareConfig(lanes=4, plasticity_pairs=2, add_on_dsp=True), backend, steps=3)


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_ant_at_sixteen_lanes_with_the_board_registers(backend):
    # above 8 lanes the neuron units walk the psum word's lanes with a shift register
    net, coeffs, rng = _net(ant_net().sizes, seed=25)
    hw = board_shape(16, 2)
    _check(net, coeffs, rng, hw, backend, steps=3, kind="spikes")
    _check(net, coeffs, rng, hw, backend, steps=3, kind="values", state_every_step=False)


@pytest.mark.slow
@pytest.mark.parametrize("hw", [HardwareConfig(lanes=16), board_hardware()], ids=["p16", "board"])
@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_mnist_config(hw, backend):
    net, coeffs, rng = _net([784, 1024, 10], seed=5)
    _check(net, coeffs, rng, hw, backend, steps=3, kind="values", state_every_step=False)


def test_divergence_names_step_layer_index_and_values():
    net, coeffs, rng = _net([3, 5, 2], seed=6)
    hw = HardwareConfig(lanes=2)
    xs = random_inputs(rng, 3, 3, "spikes")
    wrong = [dict(c) for c in coeffs]
    wrong[1] = {k: v.copy() for k, v in coeffs[1].items()}
    wrong[1]["delta"][1, 2] = F16(0.125) + wrong[1]["delta"][1, 2]
    with Accelerator(net, wrong, hw, "verilator") as acc:  # the device holds other coefficients
        result = compare(net, coeffs, hw, "verilator", xs, accelerator=acc)
    assert not result.ok
    assert (result.divergence.step, result.divergence.quantity, result.divergence.layer) == (0, "weights", 1)
    assert result.divergence.index == (1, 2)
    assert "timestep 0: weights[1][1, 2]: RTL" in str(result.divergence)


def test_config_write_drains_the_pending_update_first():
    net, coeffs, rng = _net([3, 5, 2], seed=7)
    hw = HardwareConfig(lanes=2)
    xs = random_inputs(rng, 4, 3, "spikes")
    golden = Golden(net, coeffs)
    with Accelerator(net, coeffs, hw, "verilator") as acc:
        for x in xs[:2]:
            acc.step(x[None])
            golden.step(x[None])
        before = acc.cycles
        acc.set_plasticity(False)  # a CONFIG write: the last layer's pending update runs first
        assert acc.cycles == before + cycles.epilogue_cycles(net, hw)
        golden.plasticity = False
        for x in xs[2:]:
            assert first_difference(acc.step(x[None]), golden.step(x[None])) is None
        for l in range(net.n_layers):
            assert first_difference(acc.weights[l], golden.weights[l]) is None


def test_first_difference_treats_nan_as_equal():
    a = np.array([1.0, np.nan, 2.0], F16)
    assert first_difference(a, a.copy()) is None
    assert first_difference(a, np.array([1.0, np.nan, 3.0], F16)) == (2,)


def test_driver_rejects_bad_input():
    net, coeffs, _ = _net([3, 5, 2])
    with Accelerator(net, coeffs, HardwareConfig(lanes=2), "verilator") as acc:
        with pytest.raises(ValueError, match="one episode"):
            acc.reset(batch=2)
        with pytest.raises(ValueError, match="x"):
            acc.step(np.zeros((1, 4), F16))
    with pytest.raises(ValueError, match="backend"):
        Accelerator(net, coeffs, HardwareConfig(lanes=2), "modelsim")
    acc.close()  # twice is harmless
    with pytest.raises(RuntimeError, match="already closed"):
        acc.step(np.zeros((1, 3), F16))


# a dense input (NetworkConfig.dense_input): layer 0's pass visits every input, ±0, inf and
# NaN among them ("mixed"), from the input stage's first listing; the same numbers, and the
# cycles of fireflyp.cycles. Cases: a shared neuron unit, add 1 / mul 0 (the listing's
# tightest margin), a unit per kind with the input stage alone on the linear one, L = 1
DENSE = [
    ([3, 5, 2], ["lif", "linear"], HardwareConfig(lanes=2)),
    ([6, 9, 4], ["lif", "linear"], HardwareConfig(lanes=2, add_latency=1, mul_latency=0)),
    ([5, 7, 3], ["lif", "lif"], HardwareConfig(lanes=3, add_latency=3, mul_latency=1)),
    ([4, 3], ["lif"], HardwareConfig(lanes=2)),
]


@pytest.mark.parametrize("case", range(len(DENSE)))
@pytest.mark.parametrize("backend", ["myhdl", "icarus"], indirect=True)
def test_a_dense_input(case, backend):
    sizes, neurons, hw = DENSE[case]
    net, coeffs, rng = _net(sizes, seed=40 + case, neurons=neurons, dense_input=True)
    _check(net, coeffs, rng, hw, backend, steps=3, kind="mixed")


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_ant_on_the_board_default_with_a_dense_input(backend):
    net, coeffs, rng = _net(ant_net().sizes, seed=41, dense_input=True)
    hw = board_hardware()
    _check(net, coeffs, rng, hw, backend, steps=3, kind="values")
    _check(net, coeffs, rng, hw, backend, steps=4, kind="mixed", state_every_step=False)
    for sizes, neurons, small in DENSE:
        net, coeffs, rng = _net(sizes, seed=42, neurons=neurons, dense_input=True)
        _check(net, coeffs, rng, dataclasses.replace(small, mem_latency=2, start_register=True), backend, steps=3)


# wide psum groups (HardwareConfig.wide_groups): per layer, the group widths the shapes get
WIDE = [
    # three widths (17, 3, 2 = the adder's): two different waits behind the adder, one layer with none
    ([5, 17, 9, 4], ["lif", "lif", "linear"], False, HardwareConfig(lanes=1, plasticity_pairs=1), (17, 3, 2)),
    # a dense input; registered reads and start lines
    (
        [6, 20, 3],
        ["lif", "linear"],
        True,
        HardwareConfig(lanes=2, add_latency=3, plasticity_pairs=2, mem_latency=2, start_register=True),
        (5, 3),
    ),
    # no multiplier register (the operand choice is a wire); one layer, every group wide
    ([4, 9], ["lif"], False, HardwareConfig(lanes=1, add_latency=2, mul_latency=0, plasticity_pairs=2), (3,)),
]


@pytest.mark.parametrize("case", range(len(WIDE)))
@pytest.mark.parametrize("backend", ["myhdl", "icarus"], indirect=True)
def test_wide_psum_groups(case, backend):
    sizes, neurons, dense, hw, widths = WIDE[case]
    hw = dataclasses.replace(hw, wide_groups=True)
    net, coeffs, rng = _net(sizes, seed=50 + case, neurons=neurons, dense_input=dense)
    assert AcceleratorGeometry.from_configs(net, hw).group_widths == widths
    _check(net, coeffs, rng, hw, backend, steps=3, kind="mixed")


@pytest.mark.slow  # a cold Verilator build of the whole board top; the default tier runs the shapes above
@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_ant_on_the_board_default_with_and_without_wide_psum_groups(backend):
    """The board default's wide groups (layer 0's 16 tiles in two groups of 8, its sums two
    cycles behind the adder; the readout's one tile in a group of 6) and, with the knob
    off, groups of the adder's latency (three of 6, two slots empty): exact, and the
    cycles the model counts."""
    net, coeffs, rng = _net(ant_net().sizes, seed=51, dense_input=True)
    narrow = dataclasses.replace(board_hardware(), wide_groups=False)  # group_widths (): the adder's latency
    for hw, widths in ((board_hardware(), (8, 6)), (narrow, ())):
        assert AcceleratorGeometry.from_configs(net, hw).group_widths == widths
        _check(net, coeffs, rng, hw, backend, steps=3, kind="values")
        _check(net, coeffs, rng, hw, backend, steps=4, kind="mixed", state_every_step=False)
    for sizes, neurons, dense, small, _ in WIDE:
        net, coeffs, rng = _net(sizes, seed=52, neurons=neurons, dense_input=dense)
        _check(net, coeffs, rng, dataclasses.replace(small, wide_groups=True), backend, steps=3)


@pytest.mark.parametrize(
    "sizes, neurons, lanes, dsp, dense, wide, early",
    [
        ([6, 10, 3], ["lif", "linear"], 4, False, False, False, False),
        ([5, 3], ["lif"], 1, False, False, False, False),
        ([4, 8, 6, 2], ["linear", "lif", "lif"], 3, False, False, False, False),
        ([6, 10, 3], ["lif", "linear"], 4, True, False, False, False),
        ([6, 10, 3], ["lif", "linear"], 4, False, True, False, False),
        ([5, 17, 9, 4], ["lif", "lif", "linear"], 1, False, False, True, False),
        ([8, 10, 3], ["lif", "linear"], 3, False, True, True, True),
    ],
)
def test_top_lints_clean(tmp_path, sizes, neurons, lanes, dsp, dense, wide, early):
    net = NetworkConfig(sizes=sizes, neurons=neurons, dense_input=dense)
    hw = HardwareConfig(lanes=lanes, add_on_dsp=dsp, wide_groups=wide, early_update=early)
    design = accelerator_design(AcceleratorGeometry.from_configs(net, hw))
    warnings = lint(convert(design, tmp_path))
    serious = [w for w in warnings if not lint_waived(w)]
    assert sum("CASEINCOMPLETE" in w for w in warnings) <= 1  # the host port's FSM only
    assert serious == [], "\n".join(serious[:20])


def test_one_neuron_unit_walks_every_group_where_both_kinds_keep_their_schedule():
    from fireflyp.hdl.accelerator import neuron_units

    def plan(hw, neurons=("lif", "linear")):
        geo = AcceleratorGeometry.from_configs(NetworkConfig(sizes=[6, 10, 3], neurons=list(neurons)), hw)
        return [(ng.kind, ng.walks_linear, producers, ng.n_out) for ng, producers in neuron_units(geo)]

    # the board default and the defaults: one unit, sized for the largest group
    assert plan(board_hardware()) == [("lif", True, (0, 1, 2), 10)]
    assert plan(HardwareConfig(lanes=4)) == [("lif", True, (0, 1, 2), 10)]
    # add 3 / mul 1: the LIF output comes after λ·S, a linear one before: a unit per kind
    assert plan(HardwareConfig(lanes=4, add_latency=3, mul_latency=1)) == [
        ("lif", False, (1,), 10),
        ("linear", False, (0, 2), 6),
    ]
    # only linear layers: the input stage and both layers on the linear unit
    assert plan(HardwareConfig(lanes=4), ("linear", "linear")) == [("linear", False, (0, 1, 2), 10)]
    with pytest.raises(ValueError, match="walks linear groups too only as a LIF unit"):
        NeuronGeometry(4, 2, "lif", add_latency=3, mul_latency=1, walks_linear=True)


def test_a_neuron_kind_without_a_design_letter_is_refused_by_name():
    # every kind has its own letter in the design's name, so two kinds never share
    # a name (and with it a cached Verilator build)
    assert AcceleratorGeometry((3, 5, 2), ("lif", "linear"), 2).name.startswith("fireflyp_3_5_2_ln_")
    with pytest.raises(ValueError, match=r"builds \['lif', 'linear'\], not \['izh'\]"):
        AcceleratorGeometry((3, 5, 2), ("lif", "izh"), 2)


# (sizes, neurons, dense input, hardware): early updates of layer 0 whose lead the cycle
# count pins (the update, not the readout's pass, ends phase 1) in a first or steady step
EARLY = [
    ([9, 6, 5], ["lif", "linear"], False, HardwareConfig(lanes=2, plasticity_pairs=2)),
    (
        [8, 10, 3],
        ["lif", "linear"],
        True,
        HardwareConfig(lanes=3, plasticity_pairs=2, mem_latency=2, start_register=True, wide_groups=True),
    ),
    (
        [7, 12, 4],
        ["lif", "linear"],
        True,
        HardwareConfig(
            lanes=2, plasticity_pairs=2, add_latency=3, mem_latency=2, start_register=True, wide_groups=True
        ),
    ),
    (
        [5, 9, 6, 4],
        ["lif", "lif", "linear"],
        False,
        HardwareConfig(lanes=2, add_latency=3, mul_latency=1, plasticity_pairs=1),
    ),
    ([4, 9, 3], ["lif", "lif"], False, HardwareConfig(lanes=1, plasticity_pairs=2, mul_latency=0, add_latency=1)),
]


def _lead_pinned(phases) -> bool:
    follow = phases[1]
    return follow.ahead > 0 and follow.update - follow.ahead > follow.forward


@pytest.mark.parametrize("case", range(len(EARLY)))
@pytest.mark.parametrize("backend", ["myhdl", "icarus"], indirect=True)
def test_an_early_update_of_layer_0(case, backend):
    """Layer 0's update started inside phase 0, while its pass still reads (a copy of) its
    weights: bit-exact, and the count the model gives with the lead, on shapes where the
    update and not the next pass ends phase 1, so that a start a cycle off would show."""
    sizes, neurons, dense, hw = EARLY[case]
    hw = dataclasses.replace(hw, early_update=True)
    net, coeffs, rng = _net(sizes, seed=60 + case, neurons=neurons, dense_input=dense)
    assert AcceleratorGeometry.from_configs(net, hw).early_update
    assert _lead_pinned(cycles.timestep_phases(net, hw, first=True)) or _lead_pinned(cycles.timestep_phases(net, hw))
    _check(net, coeffs, rng, hw, backend, steps=3, kind="values")
    _check(net, coeffs, rng, hw, backend, steps=3, kind="mixed", state_every_step=False)


def test_an_early_update_is_built_only_where_it_is_exact():
    hw = HardwareConfig(lanes=4, plasticity_pairs=4, early_update=True)
    two = NetworkConfig(sizes=[4, 10, 3], neurons=["lif", "linear"])
    assert AcceleratorGeometry.from_configs(two, hw).early_update  # 4 inputs x 1 cycle >= 4 lanes
    # an update of layer 0 faster per tile than its walk would overtake it: built without
    narrow = NetworkConfig(sizes=[3, 10, 3], neurons=["lif", "linear"])
    assert not AcceleratorGeometry.from_configs(narrow, hw).early_update
    # one layer: forward and update share one memory and run one after the other
    assert not AcceleratorGeometry.from_configs(NetworkConfig(sizes=[4, 10], neurons=["lif"]), hw).early_update
    assert not AcceleratorGeometry.from_configs(two, dataclasses.replace(hw, early_update=False)).early_update
