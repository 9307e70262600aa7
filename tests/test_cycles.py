"""The analytic cycle model: pinned small cases worked by hand, and its structure."""

import dataclasses

import pytest

from fireflyp import config, cycles
from fireflyp.config import HardwareConfig, NetworkConfig

HW = HardwareConfig(lanes=4, add_latency=2, mul_latency=2, mem_latency=1)
IN6 = 6 + 3 + 2  # the input stage over 6 inputs: a linear neuron walk (input trace, event list)


def test_latencies_by_hand():
    # psum: event read 1 + weight read 1 + mul 2 + last add 2
    assert cycles.psum_latency(HW) == 6
    # neuron walk: n_out, then a known after 1 + add (lif) or 1 (linear), the trace add
    # waits for λ·S (1 + mul), then add: 7 + max(3, 3) + 2 and 7 + max(1, 3) + 2
    assert cycles.neuron_cycles(7, HW, "lif") == 12
    assert cycles.neuron_cycles(7, HW, "linear") == 12
    slow_mul = HardwareConfig(lanes=4, add_latency=3, mul_latency=1)
    assert cycles.neuron_cycles(7, slow_mul, "lif") == 7 + 4 + 3
    assert cycles.neuron_cycles(7, slow_mul, "linear") == 7 + 2 + 3
    assert cycles.input_cycles(6, HW) == IN6
    # read 1 + two muls 4 + three adds 6 (the clip is combinational, in the write cycle)
    assert cycles.update_latency(HW) == 11


def test_forward_interleaves_tiles_by_adder_latency():
    # 10 outputs on 4 lanes: 3 tiles, groups of 2 -> 2 groups x 2 slots per event; the
    # pass's last write at 2*2*5 + 6 = 26. Group 0's tiles are written after its last
    # event, at 26 - 2*5 - 1 = 15 and 16, group 1's tile 2 at 25: the walk, started with
    # the pass, issues neurons 0-7 at 16-23 and 8-9 at 26-27, done 5 later (trace add
    # and its write): 32, where a walk after the pass ends at 26 + 15 = 41.
    assert cycles.forward_cycles(n_in=6, n_out=10, active=5, hw=HW) == 32 == (2 * 2 * 5 + 6) + (10 + 5) - (1 + 2 * 4)
    assert cycles.walk_overlap(6, 10, 5, HW) == 9
    # two events, fewer than the lanes: group 0 written at 9-10, the walk free after it
    # (neurons at 10-19, group 1 written at 13 long before): done at 24 against 14 + 15.
    assert cycles.forward_cycles(n_in=6, n_out=10, active=2, hw=HW) == 24 == (2 * 2 * 2 + 6) + (10 + 5) - (1 + 2 * 2)
    # one tile still waits the adder latency between events (bubbles); the walk starts
    # in the cycle after its write, k - 1 = 1 before the pass's last (empty) slot.
    assert cycles.forward_cycles(n_in=6, n_out=3, active=5, hw=HW) == (2 * 5 + 6) + (3 + 5) - 1
    # no event: one slot per group to emit the zero currents.
    assert cycles.forward_cycles(n_in=6, n_out=3, active=0, hw=HW) == (2 + 6) + (3 + 5) - 1
    with pytest.raises(ValueError, match="active=7"):
        cycles.forward_cycles(n_in=6, n_out=3, active=7, hw=HW)


def test_update_is_dense():
    assert cycles.update_cycles(n_in=6, n_out=10, hw=HW) == 3 * 6 + 11


def test_two_layer_schedule_overlaps_update_with_next_forward():
    net = NetworkConfig(sizes=[6, 10, 3], neurons=["lif", "linear"])
    # worst case, every input active; each walk trails its pass (test above)
    f1, f2 = IN6 + (2 * 2 * 6 + 6) + (10 + 5) - (1 + 2 * 4), (2 * 10 + 6) + (3 + 5) - 1
    u1, u2 = 3 * 6 + 11, 1 * 10 + 11
    first = cycles.timestep_phases(net, HW, first=True)
    assert [(p.forward_layer, p.update_layer) for p in first] == [(0, None), (1, 0)]
    assert cycles.timestep_cycles(net, HW, first=True) == f1 + max(f2, u1)
    steady = cycles.timestep_phases(net, HW)
    assert [(p.forward_layer, p.update_layer) for p in steady] == [(0, 1), (1, 0)]
    assert cycles.timestep_cycles(net, HW) == max(f1, u2) + max(f2, u1)
    assert cycles.run_cycles(net, HW, 3) == (f1 + max(f2, u1)) + 2 * (max(f1, u2) + max(f2, u1)) + u2
    assert cycles.control_step_cycles(net, HW) == f1 + max(f2, u1) + u2


def test_single_layer_runs_update_after_forward():
    net = NetworkConfig(sizes=[6, 10], neurons=["lif"])
    f1, u1 = IN6 + (2 * 2 * 6 + 6) + (10 + 5) - (1 + 2 * 4), 3 * 6 + 11
    assert cycles.timestep_cycles(net, HW) == f1 + u1
    assert cycles.epilogue_cycles(net, HW) == 0
    assert cycles.run_cycles(net, HW, 2) == 2 * (f1 + u1)


def test_registered_reads_and_start_lines_by_hand():
    """mem_latency 2: the psum's two reads and the update's one a cycle longer each;
    start_register: one cycle at the head of every phase (the drain's too); a LIF
    output register where mul > add costs nothing."""

    registered = dataclasses.replace(HW, mem_latency=2, start_register=True)
    assert cycles.psum_latency(registered) == cycles.psum_latency(HW) + 2
    assert cycles.update_latency(registered) == cycles.update_latency(HW) + 1
    net = NetworkConfig(sizes=[6, 10, 3], neurons=["lif", "linear"])
    plain_reads = dataclasses.replace(registered, mem_latency=1)
    assert cycles.timestep_cycles(net, plain_reads) == cycles.timestep_cycles(net, HW) + 2  # two phases
    assert cycles.epilogue_cycles(net, plain_reads) == cycles.epilogue_cycles(net, HW) + 1
    assert cycles.epilogue_cycles(net, plain_reads, plasticity=False) == 0  # no drain to run
    single = NetworkConfig(sizes=[6, 10], neurons=["lif"])
    assert cycles.timestep_cycles(single, plain_reads) == cycles.timestep_cycles(single, HW) + 2
    assert cycles.timestep_cycles(single, plain_reads, plasticity=False) == (
        cycles.timestep_cycles(single, HW, plasticity=False) + 1
    )  # no update phase
    later_mul = dataclasses.replace(HW, mul_latency=3)
    assert cycles.neuron_cycles(7, later_mul, "lif") == 7 + 4 + 2 == cycles.neuron_cycles(7, later_mul, "linear")


def test_gates_remove_updates():
    net = NetworkConfig(sizes=[6, 10, 3], plastic=[False, True])
    f1 = IN6 + (2 * 2 * 6 + 6) + (10 + 5) - (1 + 2 * 4)
    u2 = 10 + 11
    assert cycles.timestep_phases(net, HW, first=True)[1].update == 0
    # global gate off: the forward passes alone
    assert cycles.timestep_cycles(net, HW, plasticity=False) == f1 + ((2 * 10 + 6) + (3 + 5) - 1)
    assert cycles.epilogue_cycles(net, HW, plasticity=False) == 0
    assert cycles.timestep_cycles(net, HW, [6, 10]) == max(f1, u2) + ((2 * 10 + 6) + (3 + 5) - 1)


def test_activity_only_shrinks_the_forward_pass():
    net = NetworkConfig(sizes=[784, 1024, 10])
    hw = HardwareConfig()
    busy = cycles.timestep_cycles(net, hw, [784, 1024])
    quiet = cycles.timestep_cycles(net, hw, [100, 50])
    assert quiet < busy
    assert quiet >= cycles.lower_bound_cycles(net, hw)  # the dense update dominates
    with pytest.raises(ValueError, match="expected 2 counts"):
        cycles.timestep_cycles(net, hw, [1, 2, 3])


def test_the_lower_bound_is_the_update_or_the_serial_forward_passes():
    ant, hw = NetworkConfig(sizes=[29, 128, 8]), config.board_hardware()
    # 4 multiply-adds per synapse on 2 pairs a lane: 2 cycles per word of 8 synapses
    assert cycles.update_bound_cycles(ant, hw) == (16 * 29 + 1 * 128) * 2 == 4 * ant.synapses // (8 * 2)
    assert cycles.lower_bound_cycles(ant, hw) == cycles.update_bound_cycles(ant, hw)
    frozen = NetworkConfig(sizes=[29, 128, 8], plastic=[True, False])  # a layer that does not learn costs no update
    assert cycles.update_bound_cycles(frozen, hw) == 16 * 29 * 2
    # a net too small to keep the engine busy is bound by its forward passes, no input beats it
    tiny = NetworkConfig(sizes=[3, 5, 2], neurons=["lif", "linear"])
    quietest = cycles.forward_bound_cycles(tiny, hw, [0, 0])
    assert cycles.lower_bound_cycles(tiny, hw) == quietest > cycles.update_bound_cycles(tiny, hw)
    for net in (ant, frozen, tiny):
        for active in (None, [0, 0], [1, 3]):
            assert cycles.timestep_cycles(net, hw, active) >= cycles.lower_bound_cycles(net, hw)


def test_a_dense_input_hides_the_input_stage_under_layer_0s_pass():
    # the stage lists input 0 at its trace start, max(1, 1 + 2) = 3 cycles after its issue
    # (the cycle after its start); the pass starts the cycle after: 1 + 3
    assert cycles.dense_pass_delay(HW) == 4
    dense = NetworkConfig(sizes=[6, 10, 3], neurons=["lif", "linear"], dense_input=True)
    sparse = dataclasses.replace(dense, dense_input=False)
    layer_0 = (2 * 2 * 6 + 6) + (10 + 5) - (1 + 2 * 4)  # every input visited, as in the worst case
    for active in (None, [6, 10], [0, 10], [2, 4]):  # whatever is non-zero
        assert cycles.timestep_phases(dense, HW, active, first=True)[0].forward == 4 + layer_0
    assert cycles.timestep_phases(sparse, HW, first=True)[0].forward == IN6 + layer_0  # 11 - 4 cycles more
    assert cycles.timestep_phases(sparse, HW, [2, 4], first=True)[0].forward == IN6 + cycles.forward_cycles(
        6, 10, 2, HW
    )  # fewer events than inputs: the sparse pass is the shorter one
    # the walk starts when the stage ends, yet never before the pass has written tile 0
    # (after the last input's round and the pipeline): the model's "as if started with the pass"
    for k in (1, 2, 3, 6):
        for mul in (0, 1, 2, 7):
            for reads in (1, 2):
                for lanes, wide in ((1, False), (3, False), (8, False), (1, True), (8, True)):
                    hw = HardwareConfig(
                        lanes=lanes, add_latency=k, mul_latency=mul, mem_latency=reads, wide_groups=wide
                    )
                    for n0 in (1, 2, 5, 29, 64):
                        for n_out in (1, 4, 9, 128):
                            m = cycles.group_width(n0, n_out, hw)
                            groups = config.tiles(config.tiles(n_out, lanes), m)
                            first_write = cycles.psum_cycles(n0, n_out, n0, hw) - (groups - 1) * m * n0 - (m - 1)
                            walk_start = cycles.input_cycles(n0, hw) - cycles.dense_pass_delay(hw)
                            assert first_write >= walk_start, (hw, n0, n_out)


def test_wide_groups_take_the_width_that_shortens_the_pass():
    """The ant's layer 0 on the board default (wide groups) and with groups of the adder's
    latency: 16 tiles at adder latency 6 in three groups of 6 (18 slots an event, 2 empty)
    or, wide, two of 8 (16 slots): 29 inputs cost 464 slots against 522, and the walk
    trailing the pass is left a group of 8 tiles (64 neurons) where it was left one of 4
    (32): 28 cycles less; the shipped 36 inputs, 72 slots less and the same 30 cycles of
    walk: 42. One tile (the readout) keeps the adder's latency: a wider group only adds
    empty slots."""
    wide = config.board_hardware()
    narrow = dataclasses.replace(wide, wide_groups=False)  # groups of the adder's latency
    assert wide.wide_groups
    assert [cycles.group_width(29, n, narrow) for n in (128, 8)] == [6, 6]
    assert [cycles.group_width(29, n, wide) for n in (128, 8)] == [8, 6]
    assert cycles.psum_cycles(29, 128, 29, narrow) - cycles.psum_cycles(29, 128, 29, wide) == 522 - 464
    assert cycles.walk_overlap(29, 128, 29, narrow) == 5 + 2 * 6 * 8
    assert cycles.walk_overlap(29, 128, 29, wide) == 7 + 1 * 8 * 8
    assert cycles.forward_cycles(29, 128, 29, narrow) - cycles.forward_cycles(29, 128, 29, wide) == 28
    ant = config.ant_net()
    assert ant.sizes[0] == 36 and cycles.answer_cycles(ant, narrow) - cycles.answer_cycles(ant, wide) == 2 * 36 - 30
    # the width is the shortest pass's over every candidate (the smallest where two tie)
    for n_in, n_out, lanes, k in ((5, 17, 1, 2), (784, 1024, 8, 6), (29, 128, 16, 2), (3, 40, 2, 3)):
        hw = HardwareConfig(lanes=lanes, add_latency=k, wide_groups=True)
        narrow = dataclasses.replace(hw, wide_groups=False)  # groups of the adder's latency
        assert cycles.group_width(n_in, n_out, hw) >= k == cycles.group_width(n_in, n_out, narrow)
        assert cycles.forward_cycles(n_in, n_out, n_in, hw) <= cycles.forward_cycles(n_in, n_out, n_in, narrow)
        for width in range(k, config.tiles(n_out, lanes) + 1):
            assert cycles.psum_cycles(n_in, n_out, n_in, hw) - cycles.walk_overlap(n_in, n_out, n_in, hw) <= (
                cycles.psum_cycles(n_in, n_out, n_in, hw, width) - _hidden(n_in, n_out, width, hw)
            )


def _hidden(n_in, n_out, width, hw):
    """walk_overlap's formula at a given width (the docstring's), for the comparison above."""
    groups = config.tiles(config.tiles(n_out, hw.lanes), width)
    return width - 1 + (groups - 1) * width * min(n_in, hw.lanes)


def test_an_early_update_of_layer_0_starts_once_its_first_tile_is_walked():
    hw = dataclasses.replace(HW, plasticity_pairs=2, early_update=True)
    net = NetworkConfig(sizes=[6, 10, 3], neurons=["lif", "linear"])
    # every input active: layer 0's pass starts after the input stage (11 cycles) and
    # writes tile 0 at 11 + (2*2*6 + 6) - 2*6 - 1 = 28; the walk issues its neurons 0-3
    # at 29-32 and writes neuron 3's trace 3 + 2 cycles after its issue: 37
    assert cycles.first_tile_traces(net, hw, 6) == 37
    # the scheduler sees it in the next cycle, 38, when the pending update (32) is done
    # already: layer 0's update (48) starts 47 - 38 = 9 cycles before phase 1 would have
    f1, f2, u1, u2 = IN6 + (2 * 2 * 6 + 6) + (10 + 5) - (1 + 2 * 4), (2 * 10 + 6) + (3 + 5) - 1, 48, 32
    assert cycles.update_cycles(6, 10, hw) == u1 and cycles.update_cycles(10, 3, hw) == u2
    steady = cycles.timestep_phases(net, hw)
    assert steady[1].ahead == 9
    assert cycles.timestep_cycles(net, hw) == max(f1, u2) + max(f2, u1 - 9) == 86
    off = dataclasses.replace(hw, early_update=False)
    assert cycles.timestep_cycles(net, off) == max(f1, u2) + max(f2, u1) == 95
    assert cycles.answer_cycles(net, hw) == cycles.answer_cycles(net, off)  # the answer does not move
    # a pending update longer than layer 0's pass (one operator pair: 50 > 47) ends phase 0
    # itself, and phase 1 starts layer 0's update as without the knob ...
    slow = dataclasses.replace(hw, plasticity_pairs=1)
    assert cycles.update_cycles(10, 3, slow) == 50 and cycles.timestep_phases(net, slow)[1].ahead == 0
    # ... but in the first timestep nothing is pending: 9 ahead again, phase 1 = 82 - 9
    assert cycles.timestep_cycles(net, slow, first=True) == f1 + (cycles.update_cycles(6, 10, slow) - 9) == 47 + 73
    # built only where it is exact: two or more layers, and no faster per tile than the walk
    assert not cycles.early_update_applies(NetworkConfig(sizes=[6, 10], neurons=["lif"]), hw)
    fast = dataclasses.replace(hw, plasticity_pairs=4)  # a word a cycle
    assert cycles.early_update_applies(NetworkConfig(sizes=[4, 10, 3], neurons=["lif", "linear"]), fast)
    assert not cycles.early_update_applies(NetworkConfig(sizes=[3, 10, 3], neurons=["lif", "linear"]), fast)
    assert not cycles.early_update_applies(net, off)


def test_time_and_rate_conversions():
    hw = HardwareConfig(clock_mhz=200)
    assert cycles.microseconds(1600, hw) == 8.0
    assert cycles.frames_per_second(200_000, hw) == 1000.0
