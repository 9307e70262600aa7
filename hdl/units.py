"""The FP16 units as stand-alone designs: one uniform vector harness per operation
(converted and linted by :mod:`.design`).

Every harness has the ports ``a``, ``b`` (in, 16 bits), ``y`` (out, 16 bits) and
``clk`` (in), so one testbench, one C shim and one vector source serve all units.
Unary units ignore ``b``; ``ge`` returns 0 or 1 in ``y``. Combinational units get
``latency`` output registers so that every unit can be pipelined the same way.
"""

from __future__ import annotations

from myhdl import Signal, always_comb, block, concat, intbv

from .design import Design, Port
from .fp16 import _delay_line, fp16_add, fp16_clip, fp16_ge, fp16_half, fp16_mul


VECTOR_PORTS = (Port("clk", 1, "in"), Port("a", 16, "in"), Port("b", 16, "in"), Port("y", 16, "out"))


@block
def _add_harness(clk, a, b, y, latency):
    return fp16_add(clk, a, b, y, latency=latency)


@block
def _add_dsp_harness(clk, a, b, y, latency):
    return fp16_add(clk, a, b, y, latency=latency, dsp=True)


@block
def _mul_harness(clk, a, b, y, latency):
    return fp16_mul(clk, a, b, y, latency=latency)


@block
def _ge_harness(clk, a, b, y, latency):
    flag = Signal(bool(0))
    wide = Signal(intbv(0)[16:])

    @always_comb
    def widen():
        wide.next = concat(intbv(0)[15:], flag)

    return fp16_ge(a, b, flag), widen, _delay_line(clk, wide, y, latency)


@block
def _half_harness(clk, a, b, y, latency):
    half = Signal(intbv(0)[16:])
    return fp16_half(a, half), _delay_line(clk, half, y, latency)


@block
def _clip_harness(clk, a, b, y, latency):
    clipped = Signal(intbv(0)[16:])
    return fp16_clip(a, b, clipped), _delay_line(clk, clipped, y, latency)


HARNESSES = {
    "add": _add_harness,
    "add_dsp": _add_dsp_harness,
    "mul": _mul_harness,
    "ge": _ge_harness,
    "half": _half_harness,
    "clip": _clip_harness,
}
DEFAULT_LATENCY = {"add": 2, "add_dsp": 2, "mul": 2, "ge": 0, "half": 0, "clip": 0}
UNITS = tuple(HARNESSES)


def harness_only_ports(op: str, latency: int) -> set[str]:
    """Ports of the uniform harness that unit ``op`` does not use, which Verilator's
    lint reports as UNUSEDSIGNAL: ``b`` of the unary ``half`` and the clock of a
    combinational (latency 0) instance."""
    unused = {"b"} if op == "half" else set()
    return unused | ({"clk"} if latency == 0 else set())


# the DSP adder's sum below 2^14 (the bits its alignment drops: the sticky bit is found
# from the operands instead) and its sign bits, which a sum of magnitudes never sets
DROPPED_SUM_BITS = "_dsp_p"


def unexpected_warnings(warnings: list[str], op: str, latency: int) -> list[str]:
    """The lint warnings of unit ``op`` other than its :func:`harness_only_ports` (and,
    for ``add_dsp``, :data:`DROPPED_SUM_BITS`)."""
    unused = harness_only_ports(op, latency)
    return [
        w
        for w in warnings
        if not ("UNUSEDSIGNAL" in w and any(f"'{p}'" in w for p in unused))
        and not (op == "add_dsp" and "Bits of signal are not used" in w and DROPPED_SUM_BITS in w)
    ]


def unit_design(op: str, latency: int | None = None) -> Design:
    """The vector harness of unit ``op`` (one of :data:`UNITS`)."""
    if op not in HARNESSES:
        raise ValueError(f"unit {op!r}: unknown; choose from {list(UNITS)}")
    latency = DEFAULT_LATENCY[op] if latency is None else latency
    if isinstance(latency, bool) or not isinstance(latency, int) or latency < 0:
        raise ValueError(f"latency={latency!r}: must be an integer >= 0")
    harness = HARNESSES[op]
    return Design(
        name=f"fp16_{op}_l{latency}", factory=lambda **sig: harness(**sig, latency=latency), ports=VECTOR_PORTS
    )
