"""When each FP16 operation of the plasticity rule runs, on which operator.

A plasticity lane updates one synapse per word (docs/design.md §2):

    p  = S_pre * S_post
    Δ  = ((α * p) + (β * S_pre)) + ((γ * S_post) + δ)
    W' = W + Δ

four products and four sums, in this order of operations and with these operand
orders (a NaN's payload depends on which operand it came from). A lane owns
``pairs`` multipliers and ``pairs`` adders; with fewer than four of each, the
operations of one word take turns on them and a new word enters every
``interval = 4 / pairs`` cycles. The schedule is modulo: operation ``o`` of word
``n`` issues at ``n * interval + t_o`` on its operator, and no two operations
share an operator slot ``t mod interval``. Every value is then in a known cycle,
so an operand reaches its operation through a delay line, and the hardware is
operators, delay lines and one multiplexer per operator input.

A lane needs a synapse's four coefficients only as its operations use them, so
the coefficient memory may hold them in ``beats`` narrower words read on
consecutive cycles (``64*P/beats`` bits each; ``HardwareConfig.coeff_beats``): the
coefficients the rule uses first come in the first beat (:func:`coefficient_beats`)
and each arrives in the cycle of its beat. The interval stays ``4 / pairs``; at the
operator latencies of the shipped configurations (2 and 2) every coefficient's beat
comes before its first use and the schedule is the one of a single wide word, while
with a combinational multiplier and four beats an operation waits for its
coefficient and the write comes a cycle later (the cycle model reads the same
schedule, so it follows).

This module is plain Python because two readers need the same numbers: the RTL
lane (``fireflyp.hdl.plasticity``) is built from it, and the cycle model
(``fireflyp.cycles.update_cycles``) takes its latency from it.
"""

from __future__ import annotations

import dataclasses
import functools

from .config import check_operator_sharing

PRODUCTS_AND_SUMS = 4

# Values every operation can read in the cycle the lane's memories answer (t = 0);
# with coefficients in several beats, a coefficient in the cycle of its beat.
TRACES = ("s_pre", "s_post")
COEFFICIENTS = ("alpha", "beta", "gamma", "delta")  # the order of a one-beat word, lane 0 lowest
INPUTS = TRACES + COEFFICIENTS
# The old weight is read from memory just in time for the last sum.
WEIGHT = "w"


@dataclasses.dataclass(frozen=True)
class Operation:
    result: str
    kind: str  # "mul" or "add"
    operands: tuple  # (a, b) as the operator sees them


RULE = (
    Operation("p", "mul", ("s_pre", "s_post")),
    Operation("beta_s", "mul", ("beta", "s_pre")),
    Operation("gamma_s", "mul", ("gamma", "s_post")),
    Operation("alpha_p", "mul", ("alpha", "p")),
    Operation("post_term", "add", ("gamma_s", "delta")),
    Operation("pre_terms", "add", ("alpha_p", "beta_s")),
    Operation("delta_w", "add", ("pre_terms", "post_term")),
    Operation("w_new", "add", (WEIGHT, "delta_w")),
)


@dataclasses.dataclass(frozen=True)
class Slot:
    """Where one operation runs: operator ``unit`` of its kind, issue cycle ``t``
    (counted from the cycle the lane's memories answer for its word)."""

    operation: Operation
    unit: int
    t: int


@dataclasses.dataclass(frozen=True)
class RuleSchedule:
    pairs: int
    add_latency: int
    mul_latency: int
    slots: tuple  # one Slot per operation of RULE, in RULE's order
    beats: int = 1  # words the coefficient memory holds a synapse's four coefficients in

    @property
    def interval(self) -> int:
        """Cycles between two words entering a lane."""
        return PRODUCTS_AND_SUMS // self.pairs

    def latency(self, kind: str) -> int:
        return self.mul_latency if kind == "mul" else self.add_latency

    def ready(self, value: str) -> int:
        """Cycle in which ``value`` is on its producer's output."""
        if value in COEFFICIENTS:
            return next(b for b, names in enumerate(coefficient_beats(self.beats)) if value in names)
        if value in TRACES:
            return 0
        if value == WEIGHT:
            return self.weight_read
        slot = self.slot_of(value)
        return slot.t + self.latency(slot.operation.kind)

    def slot_of(self, result: str) -> Slot:
        return next(s for s in self.slots if s.operation.result == result)

    @property
    def weight_read(self) -> int:
        """Cycle the old weight must arrive in: the issue of ``W + Δ``."""
        return self.slot_of("w_new").t

    @property
    def write(self) -> int:
        """Cycle the new weight leaves the last adder (the clip is combinational)."""
        return self.ready("w_new")

    def on_unit(self, kind: str, unit: int) -> list:
        return [s for s in self.slots if s.operation.kind == kind and s.unit == unit]


# The coefficients in the order the rule's operations first read them (RULE's order)
FIRST_USE = tuple(dict.fromkeys(v for op in RULE for v in op.operands if v in COEFFICIENTS))


def coefficient_beats(beats: int) -> tuple:
    """The coefficient names in each beat of a synapse's coefficients: one beat is
    the word ``{δ, γ, β, α}`` (α lowest); with more, the first-used come first, in
    :data:`FIRST_USE` order, ``4 / beats`` per beat."""
    if beats == 1:
        return (COEFFICIENTS,)
    per = len(COEFFICIENTS) // beats
    return tuple(FIRST_USE[b * per : (b + 1) * per] for b in range(beats))


@functools.lru_cache(maxsize=None)
def rule_schedule(pairs: int, add_latency: int, mul_latency: int, beats: int = 1) -> RuleSchedule:
    """The schedule: each operation in RULE's order takes the earliest cycle its
    operands are ready in that has a free slot on one of its ``pairs`` operators
    (the lowest-numbered free one). With ``pairs = 4`` every operation has an
    operator of its own and this is the fully parallel lane. ``beats``: the
    coefficients come in that many cycles, one beat per cycle of a word's interval."""
    check_operator_sharing(pairs, beats)
    interval = PRODUCTS_AND_SUMS // pairs
    taken: set = set()  # (kind, unit, t mod interval)
    slots = []
    partial = RuleSchedule(pairs, add_latency, mul_latency, (), beats)
    for op in RULE:
        earliest = max(partial.ready(v) for v in op.operands if v != WEIGHT)
        t = earliest
        while True:
            free = [u for u in range(pairs) if (op.kind, u, t % interval) not in taken]
            if free:
                break
            t += 1
        taken.add((op.kind, free[0], t % interval))
        slots.append(Slot(op, free[0], t))
        partial = RuleSchedule(pairs, add_latency, mul_latency, tuple(slots), beats)
    return partial
