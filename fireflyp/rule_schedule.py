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

This module is plain Python because two readers need the same numbers: the RTL
lane (``fireflyp.hdl.plasticity``) is built from it, and the cycle model
(``fireflyp.cycles.update_cycles``) takes its latency from it.
"""

from __future__ import annotations

import dataclasses
import functools

from .config import PLASTICITY_PAIRS

PRODUCTS_AND_SUMS = 4

# Values every operation can read in the cycle the lane's memories answer (t = 0).
INPUTS = ("s_pre", "s_post", "alpha", "beta", "gamma", "delta")
# The old weight is read from memory just in time for the last sum.
WEIGHT = "w"


@dataclasses.dataclass(frozen=True)
class Operation:
    result: str
    kind: str               # "mul" or "add"
    operands: tuple         # (a, b) as the operator sees them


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
    slots: tuple            # one Slot per operation of RULE, in RULE's order

    @property
    def interval(self) -> int:
        """Cycles between two words entering a lane."""
        return PRODUCTS_AND_SUMS // self.pairs

    def latency(self, kind: str) -> int:
        return self.mul_latency if kind == "mul" else self.add_latency

    def ready(self, value: str) -> int:
        """Cycle in which ``value`` is on its producer's output."""
        if value in INPUTS:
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


@functools.lru_cache(maxsize=None)
def rule_schedule(pairs: int, add_latency: int, mul_latency: int) -> RuleSchedule:
    """The schedule: each operation in RULE's order takes the earliest cycle its
    operands are ready in that has a free slot on one of its ``pairs`` operators
    (the lowest-numbered free one). With ``pairs = 4`` every operation has an
    operator of its own and this is the fully parallel lane."""
    if pairs not in PLASTICITY_PAIRS:
        raise ValueError(f"plasticity_pairs={pairs}: choose one of {list(PLASTICITY_PAIRS)}")
    interval = PRODUCTS_AND_SUMS // pairs
    taken: set = set()            # (kind, unit, t mod interval)
    slots = []
    partial = RuleSchedule(pairs, add_latency, mul_latency, ())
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
        partial = RuleSchedule(pairs, add_latency, mul_latency, tuple(slots))
    return partial
