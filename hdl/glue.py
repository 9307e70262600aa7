"""The accelerator's glue: small combinational and bookkeeping blocks that connect
its units (an inverter, a zeroing mask, bit joins and slices, one-hot picks, a layer's
decode of a shared engine's done and write lines, a busy flag), kept apart from the
top (:mod:`.accelerator`) so that it reads as its structure: units, memories and the
wiring between them. They carry no state a host can see, and none is a component of
the hierarchical Verilog (:mod:`.hierarchy`): they stay in the top's module. Their
names keep the leading underscore they had in the top, which names the converted
Verilog's instances, so moving them here changed no line of it.
"""

from __future__ import annotations

from myhdl import ConcatSignal, Signal, always, always_comb, block, concat, intbv

from .lanes import connect


@block
def _invert(d, q):
    @always_comb
    def wire():
        q.next = not d

    return wire


@block
def _mask(zero, d, q):
    """``q = +0 if zero else d``: state that a reset made zero reads as zero."""

    @always_comb
    def pick():
        if zero:
            q.next = 0
        else:
            q.next = d

    return pick


@block
def _concat2(high, low, q):
    @always_comb
    def join():
        q.next = concat(high, low)

    return join


@block
def _first_start(starts: list, start, layer_bits: list):
    """``start`` when any layer's update start line is high, ``layer_bits`` the bits
    of its index (the scheduler raises at most one line at a time)."""
    lines = ConcatSignal(*reversed(starts)) if len(starts) > 1 else starts[0]
    parts = [_any_of(lines, (1 << len(starts)) - 1, start)]
    for k, bit in enumerate(layer_bits):  # bit k is set for the layers whose index has bit k
        mask = sum(1 << l for l in range(len(starts)) if l >> k & 1)
        if mask:  # else the bit stays an undriven 0
            parts.append(_any_of(lines, mask, bit))
    return parts


@block
def _pick_by_start(starts: list, values: list, out):
    """``out`` = the value of the layer whose start line is high (at most one is), +0
    when none: an AND-OR of the lines themselves, so no layer index is encoded first."""
    parts, previous = [], Signal(intbv(0)[len(out) :])  # undriven: the +0 the chain starts from
    for line, value in zip(starts, values):  # plain loop: MyHDL wants sub-blocks created in the block's own frame
        either = Signal(intbv(0)[len(out) :])
        parts.append(_or_if(line, value, previous, either))
        previous = either
    parts.append(connect(previous, out))
    return parts


@block
def _or_if(line, value, previous, out):
    """``out = previous | (value if line else 0)``."""

    @always_comb
    def pick():
        if line:
            out.next = previous | value
        else:
            out.next = previous

    return pick


@block
def _any_of(lines, mask: int, q):
    """``q = (lines & mask) != 0``."""

    @always_comb
    def test():
        q.next = (lines & mask) != 0

    return test


@block
def _low_bits(d, q):
    """``q`` = the low bits of ``d`` (a shared unit's address, as a smaller memory sees it)."""
    bits = len(q)

    @always_comb
    def take():
        q.next = d[bits:]

    return take


def _widened(sig, width: int):
    """``sig`` zero-extended to ``width`` bits (a shared unit's port)."""
    return sig if len(sig) == width else ConcatSignal(intbv(0)[width - len(sig) :], sig)


@block
def _layer_done(done, current, layer: int, q):
    @always_comb
    def decode():
        q.next = done and current == layer

    return decode


@block
def _layer_write(we, waddr, current, layer: int, q_we, q_waddr):
    """The shared engine's weight write port, as layer ``layer``'s memory sees it."""
    ab = len(q_waddr)

    @always_comb
    def decode():
        q_we.next = we and current == layer
        q_waddr.next = waddr[ab:]

    return decode


@block
def _busy(clk, start, done, busy):
    @always(clk.posedge)
    def track():
        if start:
            busy.next = 1
        elif done:
            busy.next = 0

    return track


@block
def _zero_extend(d, q):
    pad = len(q) - len(d)

    @always_comb
    def extend():
        q.next = concat(intbv(0)[pad:], d)

    return extend
