"""The plasticity lane's operator schedule (fireflyp.rule_schedule): legal for every
sharing choice and latency, the fully parallel lane when nothing is shared, and the
cycle model's update counts that the RTL is held to (tests/test_accelerator.py)."""

import dataclasses
import itertools

import pytest

from fireflyp import cycles
from fireflyp.config import HardwareConfig
from fireflyp.rule_schedule import COEFFICIENTS, INPUTS, RULE, WEIGHT, coefficient_beats, rule_schedule

LATENCIES = list(itertools.product([1, 2, 3, 5], [0, 1, 2, 4]))  # (add, mul)


@pytest.mark.parametrize("pairs", [1, 2, 4])
@pytest.mark.parametrize("add, mul", LATENCIES)
def test_every_operation_waits_for_its_operands_and_owns_its_slot(pairs, add, mul):
    s = rule_schedule(pairs, add, mul)
    assert s.interval == 4 // pairs
    assert [slot.operation for slot in s.slots] == list(RULE)  # the contract's operations and operand orders
    slots = set()
    for slot in s.slots:
        assert 0 <= slot.unit < pairs
        for operand in slot.operation.operands:
            if operand == WEIGHT:
                assert s.weight_read == slot.t
            elif operand not in INPUTS:
                assert s.ready(operand) <= slot.t, (slot, operand)
        key = (slot.operation.kind, slot.unit, slot.t % s.interval)
        assert key not in slots, f"two operations on {key}"
        slots.add(key)


@pytest.mark.parametrize("add, mul", LATENCIES)
def test_four_pairs_is_the_fully_parallel_lane(add, mul):
    s = rule_schedule(4, add, mul)
    assert (s.weight_read, s.write) == (2 * mul + 2 * add, 2 * mul + 3 * add)
    assert len({(slot.operation.kind, slot.unit) for slot in s.slots}) == 8  # one operator per operation


def test_one_pair_takes_four_cycles_per_word():
    # 1 multiplier and 1 adder per lane, add 2 / mul 2: products at t = 0, 1, 2, 3, sums at
    # 4 (γS + δ), 5 (αp + βS), 7 (the tree) and 10 (W + Δ: 9 would collide with 5)
    s = rule_schedule(1, 2, 2)
    assert [slot.t for slot in s.slots] == [0, 1, 2, 3, 4, 5, 7, 10]
    assert s.write == 12
    hw = HardwareConfig(lanes=4, plasticity_pairs=1)
    assert cycles.update_latency(hw) == 1 + 12 - 3
    assert cycles.update_cycles(n_in=6, n_out=10, hw=hw) == 3 * 6 * 4 + 10


def test_update_cycles_scale_with_the_interval():
    base = cycles.update_cycles(29, 128, HardwareConfig(lanes=16))
    two = cycles.update_cycles(29, 128, HardwareConfig(lanes=16, plasticity_pairs=2))
    assert base == 8 * 29 + 11
    assert two == 2 * 8 * 29 + cycles.update_latency(HardwareConfig(lanes=16, plasticity_pairs=2))


@pytest.mark.parametrize("pairs", [0, 3, 8])
def test_pairs_that_do_not_divide_the_rule_are_refused(pairs):
    with pytest.raises(ValueError, match="plasticity_pairs"):
        HardwareConfig(plasticity_pairs=pairs)
    with pytest.raises(ValueError, match="plasticity_pairs"):
        rule_schedule(pairs, 2, 2)


VALID_BEATS = [(pairs, beats) for pairs in (1, 2, 4) for beats in (1, 2, 4) if beats <= 4 // pairs]


@pytest.mark.parametrize("pairs, beats", VALID_BEATS)
@pytest.mark.parametrize("add, mul", LATENCIES)
def test_coefficients_in_beats_are_read_no_earlier_than_they_arrive(pairs, beats, add, mul):
    s = rule_schedule(pairs, add, mul, beats)
    rows = coefficient_beats(beats)
    assert sorted(name for row in rows for name in row) == sorted(COEFFICIENTS) and len(rows) == beats
    for slot in s.slots:
        for operand in slot.operation.operands:
            if operand in COEFFICIENTS:
                assert s.ready(operand) <= slot.t, (slot, operand)
    assert s.interval == rule_schedule(pairs, add, mul).interval  # throughput never changes
    assert s.write >= rule_schedule(pairs, add, mul).write


@pytest.mark.parametrize("pairs, beats", VALID_BEATS)
def test_at_the_default_latencies_beats_cost_no_cycle(pairs, beats):
    assert rule_schedule(pairs, 2, 2, beats) == dataclasses.replace(rule_schedule(pairs, 2, 2), beats=beats)
    hw = HardwareConfig(lanes=8, plasticity_pairs=pairs, coeff_beats=beats)
    assert cycles.update_cycles(29, 128, hw) == cycles.update_cycles(29, 128, dataclasses.replace(hw, coeff_beats=1))


def test_a_combinational_multiplier_waits_for_the_last_beat():
    # one pair, mul 0, add 1: γS + δ could issue at t = 2, but δ comes in the fourth beat (t = 3)
    assert rule_schedule(1, 1, 0).slot_of("post_term").t == 2
    four = rule_schedule(1, 1, 0, 4)
    assert four.slot_of("post_term").t == 3 and four.write == rule_schedule(1, 1, 0).write + 1
    assert coefficient_beats(4) == (("beta",), ("gamma",), ("alpha",), ("delta",))
    assert coefficient_beats(2) == (("beta", "gamma"), ("alpha", "delta"))


@pytest.mark.parametrize("pairs, beats", [(4, 2), (2, 4), (1, 3), (1, 8)])
def test_more_beats_than_cycles_per_word_are_refused(pairs, beats):
    with pytest.raises(ValueError, match="coeff_beats"):
        HardwareConfig(plasticity_pairs=pairs, coeff_beats=beats)
    with pytest.raises(ValueError, match="coeff_beats"):
        rule_schedule(pairs, 2, 2, beats)
