"""The psum unit of the forward engine: P lanes, psum-stationary, event-driven.

Output neurons are grouped into tiles of ``P`` (tile ``t`` holds neurons
``t*P .. t*P+P-1``, one per lane). Each psum is a sequential chain of FP16 adds over
the non-zero inputs in ascending order (the numeric contract forbids reordering), so
a lane can only add into a given neuron once per adder latency ``k``. The unit
therefore interleaves a group of ``m >= k`` tiles (``PsumGeometry.widths``, per layer;
``k`` unless ``HardwareConfig.wide_groups``): cycle ``c`` serves tile ``c mod m`` with
event ``c div m``, and each adder's output feeds back into its own input ``m`` cycles
after it went in, straight from the adder where ``m = k``, else through ``m - k``
registers behind it (``_circulation``). Events whose value is exactly 1.0 (spikes)
bypass the multiplier (the weight itself is the product, delayed to match).

Pipeline (one issue per cycle; ``R`` = ``mem_latency``, the block RAMs' read latency)::

    A  sequencer (group, event, slot) -> event-list read address
    B  event (j, a) arrives          -> weight read address tile*n_in + j   R after A
    C  weight word (P lanes) arrives -> P multipliers (or bypass)           R after B
    D  product + running sum         -> P adders                            mul_latency after C
    E  final sum of a tile           -> result write; ``done`` with the last add_latency after D

From ``start`` (sampled at a rising edge) to ``done`` takes
``groups * m * max(events, 1) + 2 * R + mul_latency + add_latency`` cycles, which is
:func:`fireflyp.cycles.psum_cycles`. With no events each group still issues one
slot, of +0 products, so every neuron's sum is +0.

Memories live outside the unit: the weight RAM (``tiles * n_in`` words of ``16*P``
bits, address ``tile*n_in + j``), the event list (``j`` above the 16-bit value)
and the result RAM (``tiles`` words of ``16*P`` bits).
"""

from __future__ import annotations

import dataclasses

from myhdl import ConcatSignal, Signal, always, always_comb, block, concat, intbv

from fireflyp import config

from .fp16 import _delay_line, stage
from .operators import fp_add, fp_mul
from .lanes import lane_slice, select_by
from .geometry import EngineGeometry
from .memory import address_bits
from .ports import ReadPort, WritePort
from .hierarchy import component

ONE = 0x3C00


@dataclasses.dataclass(frozen=True)
class PsumGeometry(EngineGeometry):
    """Elaboration constants of the psum unit, for every layer it computes. ``dense``:
    whether layer 0's event list holds every input, zero or not (``NetworkConfig.dense_input``):
    its count is then ``n_in``, not the producer's, and an event of value ±0 adds +0.
    ``widths``: each layer's tiles per group, ``>= add_latency`` (``fireflyp.cycles.group_width``);
    empty: the adder's latency for every layer."""

    dense: bool = False
    widths: tuple = ()

    def __post_init__(self):
        super().__post_init__()
        if self.widths and (len(self.widths) != self.layers or min(self.widths) < self.add_latency):
            raise ValueError(
                f"widths={list(self.widths)}: one per layer ({self.layers}), none below add_latency={self.add_latency}"
            )

    @classmethod
    def layer(
        cls,
        n_in: int,
        n_out: int,
        lanes: int,
        add_latency: int = 2,
        mul_latency: int = 2,
        mem_latency: int = 1,
        width: int | None = None,
    ) -> "PsumGeometry":
        """A unit for one layer (the unit tests' geometry); ``width``: its tiles per group."""
        widths = () if width is None else (width,)
        return cls(((n_in, n_out),), lanes, add_latency, mul_latency, mem_latency, widths=widths)

    def width_of(self, layer: int) -> int:
        """Tiles per group: the slots each event takes in a group, and how many cycles a
        tile's running sum circulates before its next event's slot (the adder's latency,
        then ``width - add_latency`` registers)."""
        return self.widths[layer] if self.widths else self.add_latency

    @property
    def circulates(self) -> bool:
        """Whether some layer's sums circulate through registers behind the adder."""
        return any(self.width_of(l) > self.add_latency for l in range(self.layers))

    def groups_of(self, layer: int) -> int:
        return config.tiles(self.tiles_of(layer), self.width_of(layer))

    @property
    def event_bits(self) -> int:
        return address_bits(self.largest(self.n_in_of))

    @property
    def count_bits(self) -> int:
        return self.largest(self.n_in_of).bit_length()

    @property
    def group_bits(self) -> int:
        return address_bits(self.largest(self.groups_of))

    @property
    def tile_bits(self) -> int:
        """Wide enough for ``base + width`` after the last group."""
        return self.largest(lambda l: self.groups_of(l) * self.width_of(l)).bit_length()

    @property
    def row_bits(self) -> int:
        """Width of a weight-word address as the unit computes it (tile*n_in + j)."""
        rows = self.largest(lambda l: self.groups_of(l) * self.width_of(l) * self.n_in_of(l))
        return max(rows.bit_length(), self.event_bits + 1)

    @property
    def width(self) -> int:
        self._only()
        return self.width_of(0)

    # the one layer of a unit-test geometry
    def _only(self):
        if self.layers != 1:
            raise ValueError(f"{self}: a property of a one-layer unit")
        return self.shapes[0]

    @property
    def n_in(self) -> int:
        return self._only()[0]

    @property
    def n_out(self) -> int:
        return self._only()[1]

    @property
    def tiles(self) -> int:
        self._only()
        return self.tiles_of(0)

    @property
    def groups(self) -> int:
        self._only()
        return self.groups_of(0)

    @property
    def weight_depth(self) -> int:
        return self.tiles * self.n_in


@component("forward")
def psum_unit(
    clk,
    start,
    layer,
    current,
    n_events,
    ev: ReadPort,
    w: ReadPort,
    res: WritePort,
    done,
    geo: PsumGeometry,
    written=None,
):
    """Ports: ``clk``; ``start`` (in, pulse) with ``layer`` (in: which layer),
    ``current`` (out: the layer of the run in progress, held until the next start),
    ``n_events`` (in: events in the list, sampled with ``start``; a ``dense`` layer 0
    has ``n_in``, and its list may still be being written: event ``e`` must be there
    ``e * m`` cycles after the first slot (m: the group width), which a walk that writes one per cycle
    keeps); ``ev``: the event list's read port (``rdata`` = ``{j, a}``); ``w``: the
    weights' read port (one ``16*P``-bit word);
    ``res``: the results' write port (one tile's sums); ``done`` (out, pulse with
    the last result); ``written`` (out, optional): the tiles whose sums are written since
    the last start, a register (the tiles are written in ascending order, each once, so
    a reader may take tile ``t`` in any cycle where ``t < written``: the neuron walk
    that trails the pass, ``hdl/neuron.py``)."""
    # the side of each interface this unit drives (no locals: MyHDL names signals after the block's locals)
    ev.take("reader", "psum_unit")
    w.take("reader", "psum_unit")
    res.take("writer", "psum_unit")
    K, P, R = geo.add_latency, geo.lanes, geo.mem_latency
    tb, eb, cb = geo.tile_bits, geo.event_bits, geo.count_bits
    rb, gb = geo.row_bits, geo.group_bits
    # per layer, latched at start: last tile, last group, n_in, the row step of a group,
    # and where the layers' group widths differ, the width and its last slot
    LAST_TILE = tuple(geo.tiles_of(l) - 1 for l in range(geo.layers))
    LAST_GROUP = tuple(geo.groups_of(l) - 1 for l in range(geo.layers))
    N_IN = tuple(geo.n_in_of(l) for l in range(geo.layers))
    DENSE, N_IN0 = int(geo.dense), geo.n_in_of(0)  # a dense layer 0 lists every input
    WIDTHS = tuple(geo.width_of(l) for l in range(geo.layers))
    GROUP_ROWS = tuple(WIDTHS[l] * geo.n_in_of(l) for l in range(geo.layers))
    W = max(WIDTHS)
    one_width = len(set(WIDTHS)) == 1
    LAST_SLOTS = tuple(w - 1 for w in WIDTHS)
    # how long each layer's sums circulate behind the adder before their next slot; a
    # layer with more than one delay picks it by ``delay_pick`` (0: straight from the adder)
    DELAYS = tuple(w - K for w in WIDTHS)
    DELAY_PICKS = tuple(sorted(set(d for d in DELAYS if d)))
    PICK = tuple(DELAY_PICKS.index(d) if d else 0 for d in DELAYS)
    CIRCULATES = tuple(int(d > 0) for d in DELAYS)

    # A: the sequencer. tile = group*width + slot and row = tile*n_in are kept as
    # counters, so no multiplier is needed to address the weights.
    busy = Signal(bool(0))
    g = Signal(intbv(0)[gb:])
    e = Signal(intbv(0)[cb:])  # event index, as wide as the event count
    s = Signal(intbv(0)[address_bits(W) :])
    last_slot, width = W - 1, W  # the pass's group width and its last slot: constants where all agree
    if not one_width:
        last_slot, width = Signal(intbv(W - 1)[address_bits(W) :]), Signal(intbv(W)[tb:])
    base, tile = Signal(intbv(0)[tb:]), Signal(intbv(0)[tb:])
    group_row, row = Signal(intbv(0)[rb:]), Signal(intbv(0)[rb:])
    last_tile, last_group = Signal(intbv(0)[tb:]), Signal(intbv(0)[gb:])
    n_in, group_rows = Signal(intbv(0)[rb:]), Signal(intbv(0)[rb:])
    # the event count and whether the list is empty, latched at start (n_events is read
    # once, so its layer select stays off the sequencer's paths); ``e1`` counts one ahead
    # of ``e``, so "the last event" is a compare of two registers, with no subtraction
    events, empty = Signal(intbv(0)[cb:]), Signal(bool(0))
    e1 = Signal(intbv(1)[cb:])  # at most the count (e1 = e + 1, e < count)
    at_last = Signal(bool(0))
    valid_a, first_a, last_a, final_a, dummy_a = (Signal(bool(0)) for _ in range(5))

    @always_comb
    def event_count():
        at_last.next = empty or e1 == events

    @always_comb
    def stage_a():
        ev.raddr.next = e[eb:]
        valid_a.next = busy and tile <= last_tile
        first_a.next = e == 0
        last_a.next = at_last
        final_a.next = busy and s == last_slot and at_last and g == last_group
        dummy_a.next = empty

    @always(clk.posedge)
    def sequencer():
        if not busy:
            if start:
                busy.next = 1
                g.next = 0
                e.next = 0
                e1.next = 1
                s.next = 0
                base.next = 0
                tile.next = 0
                group_row.next = 0
                row.next = 0
                current.next = layer
                last_tile.next = LAST_TILE[layer]
                last_group.next = LAST_GROUP[layer]
                n_in.next = N_IN[layer]
                group_rows.next = GROUP_ROWS[layer]
                if DENSE == 1 and layer == 0:
                    events.next = N_IN0
                    empty.next = 0
                else:
                    events.next = n_events
                    empty.next = n_events == 0
        elif s != last_slot:
            s.next = s + 1
            tile.next = tile + 1
            row.next = row + n_in
        else:
            s.next = 0
            if not at_last:
                e.next = e1
                e1.next = e1 + 1
                tile.next = base
                row.next = group_row
            else:
                e.next = 0
                e1.next = 1
                if g != last_group:
                    g.next = g + 1
                    base.next = base + width
                    tile.next = base + width
                    group_row.next = group_row + group_rows
                    row.next = group_row + group_rows
                else:
                    busy.next = 0

    # A -> B -> C: the control flags travel as one tag word per stage
    tag_a = ConcatSignal(final_a, valid_a, first_a, last_a, dummy_a, tile, row)
    tag_b = Signal(intbv(0)[len(tag_a) :])
    flags_c = Signal(intbv(0)[5 + tb :])  # final, valid, first, last, dummy, tile
    a_c, spike_c = Signal(intbv(0)[16:]), Signal(bool(0))
    flags_b1, a_b1, spike_b1 = Signal(intbv(0)[5 + tb :]), Signal(intbv(0)[16:]), Signal(bool(0))  # B + 1
    VALID_B, DUMMY_B = rb + tb + 3, rb + tb

    # B: the event arrives; address the weight word
    @always_comb
    def stage_b():
        # the address is formed only for a valid slot: after a pass the tag keeps its last
        # row, and the next layer's event beside it may overflow what a valid slot needs
        j = intbv(0)[rb:]
        j[:] = concat(intbv(0)[rb - eb :], ev.rdata[eb + 16 : 16])
        if tag_b[VALID_B] and not tag_b[DUMMY_B]:
            w.raddr.next = tag_b[rb:0] + j
        else:
            w.raddr.next = 0

    # C: the weight word arrives, R cycles after B; multiply (or bypass spikes)
    @always(clk.posedge)
    def to_c():
        slot_flags = intbv(0)[5 + tb :]  # (a name no signal of the top has: Verilog would hide it)
        slot_flags[:] = tag_b[len(tag_b) : rb]
        if DENSE == 1 and ev.rdata[15:0] == 0:  # an input of ±0 (dense lists hold them): +0, the dummy's term
            slot_flags[tb] = 1
        flags_b1.next = slot_flags
        a_b1.next = ev.rdata[16:0]
        spike_b1.next = ev.rdata[16:0] == ONE

    # ... then beside the data: C -> D (multiplier latency) -> E (adder latency)
    tag_c = ConcatSignal(flags_c, spike_c)
    tag_before_d, tag_d = Signal(intbv(0)[len(tag_c) :]), Signal(intbv(0)[len(tag_c) :])
    top = len(tag_c) - 1
    # the adders' operand choice, decoded a cycle before D into a register of its own:
    # the register is fed by logic, so synthesis cannot fold it into the tag's shift
    # register (an SRL's clock-to-out is three times a flip-flop's) and the choice
    # reaches the adders' inputs from a flip-flop
    choice_before_d, choice_d = Signal(intbv(0)[3:]), Signal(intbv(0)[3:])
    take_acc, take_product = choice_d(2), choice_d(0)  # choice_d(1), the spike's: see _spike_term

    @always_comb
    def choose():
        first = bool(tag_before_d[top - 2])
        dummy = bool(tag_before_d[top - 4])
        spike = bool(tag_before_d[0])
        choice_before_d.next = concat(not first, spike and not dummy, not spike and not dummy)

    tag_de = Signal(intbv(0)[3 + tb :])  # what E still needs: final, valid, last, tile
    tag_e = Signal(intbv(0)[3 + tb :])
    top_e = 2 + tb

    @always_comb
    def narrow_tag():
        tag_de.next = concat(tag_d[top], tag_d[top - 1], tag_d[top - 3], tag_d[tb + 1 : 1])

    late = int(geo.mul_latency >= 1)  # the last of the multiplier's cycles holds the choice's register
    parts = [
        _delay_line(clk, tag_a, tag_b, R),
        _delay_line(clk, tag_c, tag_before_d, geo.mul_latency - late),
        stage(clk, tag_before_d, tag_d, bool(late)),
        choose,
        stage(clk, choice_before_d, choice_d, bool(late)),
        _delay_line(clk, tag_de, tag_e, K),
        _delay_line(clk, flags_b1, flags_c, R - 1),
        _delay_line(clk, a_b1, a_c, R - 1),
        _delay_line(clk, spike_b1, spike_c, R - 1),
    ]
    spike_before_d = choice_before_d(1)
    circulating = delay_pick = None
    per_pass = []  # (register, its value per layer): latched at start like the layer's other constants
    if geo.circulates:  # the pass's circulation
        circulating = Signal(bool(0))
        delay_pick = Signal(intbv(0)[address_bits(len(DELAY_PICKS)) :])
        per_pass += [(circulating, CIRCULATES), (delay_pick, PICK)]
    if not one_width:
        per_pass += [(last_slot, LAST_SLOTS), (width, WIDTHS)]
    for register, by_layer in per_pass:  # a plain loop, as for the lanes below
        parts.append(_per_pass(clk, start, busy, layer, register, by_layer))
    sums = []
    for p in range(P):  # a plain loop: MyHDL wants sub-blocks created in the block's own frame
        weight, product, weight_d, term, acc_in, acc = (Signal(intbv(0)[16:]) for _ in range(6))
        weight_before_d, spike_term = Signal(intbv(0)[16:]), Signal(intbv(0)[16:])
        parts.append(lane_slice(w.rdata, p, weight))
        parts.append(fp_mul(clk, weight, a_c, product, latency=geo.mul_latency))
        # the weight waits beside the multiplier; its last register holds the spike's
        # term (the weight, or +0), chosen a cycle early like the adders' operand choice,
        # so it is fed by logic and stays a flip-flop: the adder's alignment starts from a
        # flip-flop's clock-to-out, not a shift register's
        parts.append(_delay_line(clk, weight, weight_before_d, geo.mul_latency - late))
        parts.append(_spike_term(weight_before_d, spike_before_d, spike_term))
        parts.append(stage(clk, spike_term, weight_d, bool(late)))
        back = None
        if geo.circulates:
            back = Signal(intbv(0)[16:])
            parts.append(_circulation(clk, acc, circulating, delay_pick, DELAY_PICKS, back))
        parts.append(_lane_accumulate(product, weight_d, take_product, take_acc, acc, term, acc_in, back, circulating))
        parts.append(fp_add(clk, term, acc_in, acc, latency=K, dsp=geo.add_on_dsp))
        sums.append(acc)
    TILE_BITS = len(res.waddr)
    gathered = ConcatSignal(*reversed(sums)) if P > 1 else sums[0]

    @always_comb
    def stage_e():
        res.we.next = tag_e[top_e - 1] and tag_e[top_e - 2]  # valid and last event of the tile
        res.waddr.next = tag_e[TILE_BITS:0]
        res.wdata.next = gathered
        done.next = tag_e[top_e]

    if written is None:
        return (event_count, stage_a, sequencer, stage_b, to_c, narrow_tag, parts, stage_e)

    @always(clk.posedge)
    def count_written():
        if start and not busy:
            written.next = 0
        elif tag_e[top_e - 1] and tag_e[top_e - 2]:  # a tile's sums written (res.we)
            written.next = written + 1

    return (event_count, stage_a, sequencer, stage_b, to_c, narrow_tag, parts, stage_e, count_written)


@block
def _per_pass(clk, start, busy, layer, register, by_layer: tuple):
    """A constant of the pass's layer, latched when a pass starts (so the layer's
    select stays off the sequencer's paths)."""

    @always(clk.posedge)
    def latch():
        if start and not busy:
            register.next = by_layer[layer]

    return latch


@block
def _spike_term(weight, take_weight, term):
    """A spike's term: the weight itself, or +0 where the slot takes none (the dummy
    slot of an empty event list, or a graded event, which takes the product)."""

    @always_comb
    def select():
        if take_weight:
            term.next = weight
        else:
            term.next = 0

    return select


@block
def _lane_accumulate(product, spike_term, take_product, take_acc, acc, term, acc_in, back=None, circulating=None):
    """The adder's operands: the product, else the spike's term (the weight, or +0 for
    the dummy slot of an empty event list); and the running sum, or +0 to start: the
    adder's output, or where the pass's sums circulate (``circulating``) the sum that
    comes ``back`` from the registers behind it (:func:`_circulation`)."""
    if back is None:

        @always_comb
        def select():
            if take_product:
                term.next = product
            else:
                term.next = spike_term
            if take_acc:
                acc_in.next = acc
            else:
                acc_in.next = 0

        return select

    @always_comb
    def select_circulating():
        if take_product:
            term.next = product
        else:
            term.next = spike_term
        if not take_acc:
            acc_in.next = 0
        elif circulating:
            acc_in.next = back
        else:
            acc_in.next = acc

    return select_circulating


@block
def _circulation(clk, acc, circulating, delay_pick, delays: tuple, back):
    """A lane's running sums in a group wider than the adder's latency: each comes out
    of the adder ``width - k`` cycles before its tile's next slot and waits that long
    (``delays``: the layers' waits above 0, picked by ``delay_pick``) in registers whose
    last one is fed by logic (the pick, gated by ``circulating``), so that it stays a
    flip-flop: the adder's operand comes from a flip-flop's clock-to-out, not from a
    shift register's."""
    taps = [acc]
    for _ in range(max(delays) - 1):  # a plain loop: MyHDL wants sub-blocks created in the block's own frame
        taps.append(Signal(intbv(0)[16:]))
    parts = []
    for i in range(len(taps) - 1):
        parts.append(stage(clk, taps[i], taps[i + 1], True))
    picked = Signal(intbv(0)[16:])
    parts.append(select_by(delay_pick, [taps[d - 1] for d in delays], picked))

    @always(clk.posedge)
    def hold():
        if circulating:
            back.next = picked
        else:
            back.next = 0

    parts.append(hold)
    return parts
