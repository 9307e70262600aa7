"""Control tags that travel beside the data: ``(issued, last, index)`` words delayed
as long as the datapath they describe, then split into a write and a done line."""

from __future__ import annotations

from myhdl import Signal, always_comb, block, concat, intbv

from .fp16 import _delay_line, stage


@block
def tag_line(clk, tag, write, done, cycles: int):
    """``tag`` = ``(issued, last, index)`` (the top two bits, then the index) delayed by
    ``cycles`` registers and split at the end: ``write`` = ``(issued, index)``,
    ``done`` = the last element (an issued one).

    Synthesis folds a delay line into a shift register (SRL16E), whose clock-to-out is
    several times a flip-flop's. ``done`` feeds decisions (the scheduler's phase, the
    host port's state), so its last register is fed by logic of its own (issued and
    last) and stays a flip-flop; the write's may stay in the shift register.

    Ports: ``clk``, ``tag`` (in), ``write`` (out, one bit narrower), ``done`` (out).
    """
    ib = len(tag) - 2
    late = cycles >= 1
    before = Signal(intbv(0)[len(tag) :])
    write_before, done_before = Signal(intbv(0)[ib + 1 :]), Signal(bool(0))

    @always_comb
    def split():
        write_before.next = concat(before[ib + 1], before[ib:0])
        done_before.next = before[ib + 1] and before[ib]

    return (
        _delay_line(clk, tag, before, cycles - int(late)),
        split,
        stage(clk, write_before, write, late),
        stage(clk, done_before, done, late),
    )
