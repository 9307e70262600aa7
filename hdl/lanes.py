"""Lanes of a wide word: one ``16*P``-bit memory word holds ``P`` binary16 values,
lane ``p`` in bits ``16p .. 16p+15``."""

from __future__ import annotations

from myhdl import Signal, always_comb, block, intbv


@block
def lane_slice(bus, lane: int, out, width: int = 16):
    """``out`` is lane ``lane`` of ``bus``. A real signal rather than a shadow
    slice, so that the units' own bit selects convert to plain Verilog-2001
    (Icarus rejects a select of a select)."""
    lo, hi = width * lane, width * lane + width

    @always_comb
    def pick():
        out.next = bus[hi:lo]

    return pick


@block
def lane_select(bus, select, out, lanes: int):
    """``out`` is lane ``select`` of ``bus`` (combinational), using the low
    ``ceil(log2 P)`` bits of ``select``."""
    parts, values = [], []
    for p in range(lanes):  # plain loops: MyHDL wants sub-blocks created in the block's own frame
        value = Signal(intbv(0)[16:])
        parts.append(lane_slice(bus, p, value))
        values.append(value)
    parts.append(select_by(select, values, out))
    return parts


@block
def select_by(select, values: list, out):
    """``out = values[select]`` (combinational): a tree of 2-way muxes on the bits
    of ``select``, low bit first; an index past the list picks the last value of
    its subtree."""
    parts, level, bit = [], list(values), 0
    while len(level) > 1:
        merged = []
        for k in range(0, len(level), 2):
            if k + 1 == len(level):
                merged.append(level[k])
                continue
            chosen = Signal(intbv(0)[len(out) :])
            parts.append(_mux2(select(bit), level[k], level[k + 1], chosen))
            merged.append(chosen)
        level, bit = merged, bit + 1
    parts.append(connect(level[0], out))
    return parts


@block
def _mux2(select, low, high, y):
    """``y = high if select else low``."""

    @always_comb
    def mux():
        if select:
            y.next = high
        else:
            y.next = low

    return mux


@block
def connect(d, q):
    """``q`` follows ``d`` (a named wire between two signals)."""

    @always_comb
    def follow():
        q.next = d

    return follow
