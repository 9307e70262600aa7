"""Delay lines that end in a flip-flop.

Synthesis folds a chain of plain registers into a shift register (an SRL16E on the
Artix-7), whose clock-to-out is about three times a flip-flop's (1.47 against 0.46
ns). Where the chain's last value feeds an operator's first stage, that difference
sits on the critical path. A register whose input is logic cannot be folded into
the shift register, so the lines here end in one: a register that loads the value
only where it will be used and +0 elsewhere (a flip-flop with a synchronous reset,
FDRE, the word a don't-care there). The psum unit's weight line and the tag lines
end the same way for the same reason (``hdl/psum.py``, ``hdl/tags.py``).
"""

from __future__ import annotations

from myhdl import Signal, always, block, intbv

from .fp16 import _delay_line


@block
def kept_stage(clk, d, keep, q):
    """``q`` is ``d`` one clock later where ``keep`` was high, +0 where it was low.

    Ports: ``clk`` (in), ``d`` (in), ``keep`` (in, one bit), ``q`` (out)."""

    @always(clk.posedge)
    def load():
        if keep:
            q.next = d
        else:
            q.next = 0

    return load


@block
def flop_ended_line(clk, d, keep_soon, q, cycles: int):
    """``q`` is ``d`` delayed by ``cycles`` registers (``cycles >= 1``) wherever
    ``keep_soon`` was high one cycle before, +0 where it was low: the first
    ``cycles - 1`` registers may become a shift register, the last stays a
    flip-flop (:func:`kept_stage`). ``keep_soon`` says, a cycle early, whether the
    value will be used.

    Ports: ``clk`` (in), ``d`` (in), ``keep_soon`` (in, one bit), ``q`` (out)."""
    if cycles < 1:
        raise ValueError(f"cycles={cycles}: a line that ends in a flip-flop has at least one register")
    before = Signal(intbv(0)[len(d) :])
    return _delay_line(clk, d, before, cycles - 1), kept_stage(clk, before, keep_soon, q)
