"""The plasticity engine, one for every layer (the layer a start names, one at a time):
every synapse, every timestep, P lanes.

The weight words of the forward engine (one ``16*P``-bit word per ``(tile, j)``,
address ``tile*n_in + j``) are visited in address order, one every ``interval``
cycles. For word ``(tile, j)`` lane ``p`` updates synapse ``i = tile*P + p``, ``j``:

    p  = S_pre[j] * S_post[i]
    Δ  = ((α * p) + (β * S_pre[j])) + ((γ * S_post[i]) + δ)
    W  <- clip(W + Δ)        (clip only where enabled)

Memories read per word: the packed coefficient word (``64*P`` bits, lane ``p`` =
``{δ, γ, β, α}`` from the top; or, with ``beats`` > 1, that many rows of
``64*P/beats`` bits read on the word's first cycles, the first-used coefficients
first: :func:`fireflyp.rule_schedule.coefficient_beats`), the post-synaptic trace word of the tile (``16*P``
bits from the lane-packed trace memory), the pre-synaptic trace word holding ``j``
(lane ``j mod P`` picked by a mux) and, later, the weight word. A word's addresses
stay on the memories for ``interval`` cycles.

Each lane has ``plasticity_pairs`` FP16 multipliers and adders; the rule's four
products and four sums run on them as :mod:`fireflyp.rule_schedule` says, so
``interval = 4 / pairs``. With four pairs (one operator per operation) the lane's
timing, from the cycle the memories answer (``D0``), is::

    D0        p = S_pre*S_post, βS = β*S_pre, γS = γ*S_post   (mul_latency M)
    D0+M      α*p,  γS + δ                                   (mul M, add K)
    D0+2M     αp + βS                                        (add K)
    D0+2M+K   (αp + βS) + (γS + δ)                           (add K)
    D0+2M+2K  W + Δ; the weight word is read just in time    (add K)
    D0+2M+3K  clip, write back

The weight is read just in time for ``W + Δ`` (its address comes down the tag
pipeline) instead of being carried in registers. Each word is read once before it
is written, so there is no hazard. From ``start`` to ``done`` (with the last
write) takes ``words*interval + 1 + write - (interval - 1)`` cycles, ``write`` the
schedule's write cycle (:func:`fireflyp.cycles.update_cycles`).
"""

from __future__ import annotations

import dataclasses

from myhdl import ConcatSignal, Signal, always, always_comb, block, concat, intbv

from fireflyp import config

from ..rule_schedule import COEFFICIENTS, RuleSchedule, coefficient_beats, rule_schedule
from .fp16 import INF, _delay_line, fp16_clip, stage
from .operators import fp_add, fp_mul
from .geometry import EngineGeometry
from .delays import kept_stage
from .lanes import connect, lane_select, lane_slice, select_by
from .memory import address_bits
from .ports import RamPort, ReadPort
from .tags import tag_line
from .hierarchy import component


@dataclasses.dataclass(frozen=True)
class PlasticityGeometry(EngineGeometry):
    """The engine's constants, for every layer it updates; ``pairs``: FP16
    multipliers and adders per lane."""

    pairs: int = 4
    beats: int = 1

    def __post_init__(self):
        super().__post_init__()
        schedule = rule_schedule(self.pairs, self.add_latency, self.mul_latency, self.beats)  # validates pairs, beats
        if schedule.weight_read < self.mem_latency:
            raise ValueError(
                f"mem_latency={self.mem_latency}: the weight word is needed {schedule.weight_read} "
                "cycle(s) after the coefficients arrive, too soon to read it"
            )

    @property
    def schedule(self) -> RuleSchedule:
        return rule_schedule(self.pairs, self.add_latency, self.mul_latency, self.beats)

    def words(self, layer: int) -> int:
        return self.tiles_of(layer) * self.n_in_of(layer)

    def pre_words(self, layer: int) -> int:
        """Words of the packed input traces of ``layer`` (P per word)."""
        return config.tiles(self.n_in_of(layer), self.lanes)

    def coeff_base(self, layer: int) -> int:
        """First word of ``layer``'s coefficients in the one coefficient memory."""
        return sum(self.words(l) for l in range(layer))

    @property
    def coeff_words(self) -> int:
        return self.coeff_base(self.layers)

    @property
    def coeff_rows(self) -> int:
        """Depth of the coefficient memory: ``beats`` rows per weight word."""
        return self.coeff_words * self.beats

    @property
    def coeff_bits(self) -> int:
        """Width of a coefficient row: ``4 / beats`` fp16 values per lane."""
        return 64 * self.lanes // self.beats

    @property
    def coeff_addr_bits(self) -> int:
        return address_bits(self.coeff_rows)

    @property
    def word_bits(self) -> int:
        """Bits of the engine's word addresses: wide enough for the coefficient
        memory, which holds every layer's words (a layer's weight memory takes the
        low bits)."""
        return address_bits(self.coeff_words)

    @property
    def weight_delay(self) -> int:
        """Cycles between the coefficient read and the weight read."""
        return self.schedule.weight_read

    @property
    def latency(self) -> int:
        """From a word's first issue cycle to its write: memory, then the lane."""
        return self.mem_latency + self.schedule.write


@component("update")
def plasticity_unit(
    clk,
    start,
    layer,
    done,
    current,
    clip_en,
    w_max,
    c: ReadPort,
    pre: ReadPort,
    post: ReadPort,
    w: RamPort,
    geo: PlasticityGeometry,
):
    """Ports: ``clk``; ``start`` (in) with ``layer`` (in: which layer to update),
    ``done`` (out pulse with the last write), ``current`` (out: the layer of the run
    in progress, held until the next start: the top routes the memories by it);
    ``clip_en``, ``w_max`` (in); read ports of the coefficient memory ``c`` (every
    layer's, layer after layer from :meth:`PlasticityGeometry.coeff_base`) and of the
    current layer's pre-trace and post-trace memories ``pre``, ``post``; its weight
    memory ``w`` (read the old word, write the new)."""
    # the side of each interface this unit drives (no locals: MyHDL names signals after the block's locals)
    c.take("reader", "plasticity_unit")
    pre.take("reader", "plasticity_unit")
    post.take("reader", "plasticity_unit")
    w.take("user", "plasticity_unit")
    P, R = geo.lanes, geo.mem_latency
    II = geo.schedule.interval
    ab, jb = geo.word_bits, geo.bits(lambda l: geo.shapes[l][0])
    tb, lb, pb = geo.bits(geo.tiles_of), address_bits(P), geo.bits(geo.pre_words)
    LAST_WORD = tuple(geo.words(l) - 1 for l in range(geo.layers))
    LAST_J = tuple(geo.shapes[l][0] - 1 for l in range(geo.layers))
    BASE = tuple(geo.coeff_base(l) for l in range(geo.layers))
    BEAT_BITS = address_bits(geo.beats)  # with beats > 1: the row = the low bits of the issue cycle

    # the sequencer: word address, (tile, j) with j split as (j div P, j mod P), and
    # the issue cycle within a word (free-running, so the lanes' phase runs on
    # through the drain); the last word and j of the layer, latched at start; the
    # word's coefficients at the layer's base plus the word address, a counter of its
    # own beside ``addr`` (no adder between the base and the memory's address)
    busy = Signal(bool(0))
    addr, j = Signal(intbv(0)[ab:]), Signal(intbv(0)[jb:])
    tile, jt, jl = Signal(intbv(0)[tb:]), Signal(intbv(0)[pb:]), Signal(intbv(0)[lb:])
    sub, phase = Signal(intbv(0)[address_bits(II) :]), Signal(intbv(0)[address_bits(II) :])
    phase_soon = Signal(intbv(0)[address_bits(II) :])  # the value phase takes at the next edge
    last_word, last_j = Signal(intbv(0)[ab:]), Signal(intbv(0)[jb:])
    c_word = c.raddr if geo.beats == 1 else Signal(intbv(0)[ab:])  # the word; its rows follow the issue cycle

    @always(clk.posedge)
    def sequencer():
        if start and not busy:
            sub.next = 0
            current.next = layer
            last_word.next = LAST_WORD[layer]
            last_j.next = LAST_J[layer]
        elif sub == II - 1:
            sub.next = 0
        else:
            sub.next = sub + 1
        if not busy:
            if start:
                busy.next = 1
                addr.next = 0
                c_word.next = BASE[layer]
                j.next = 0
                tile.next = 0
                jt.next = 0
                jl.next = 0
        elif sub == II - 1:
            if addr == last_word:  # the last word: stop (advancing would run tile past its last value)
                busy.next = 0
            else:
                addr.next = addr + 1
                c_word.next = c_word + 1
                if j == last_j:
                    j.next = 0
                    jt.next = 0
                    jl.next = 0
                    tile.next = tile + 1
                else:
                    j.next = j + 1
                    if jl == P - 1:
                        jl.next = 0
                        jt.next = jt + 1
                    else:
                        jl.next = jl + 1

    tag0 = Signal(intbv(0)[2 + ab + lb :])  # issued, last, address, lane of j
    tag1 = Signal(intbv(0)[len(tag0) :])

    @always_comb
    def issue():
        first = bool(0)
        last = bool(0)
        first = busy and sub == 0
        last = busy and sub == 0 and addr == last_word
        tag0.next = concat(first, last, addr, jl)
        post.raddr.next = tile
        pre.raddr.next = jt

    @always_comb
    def coeff_row():
        c.raddr.next = concat(c_word, sub[BEAT_BITS:])

    # D0, R cycles after issue: the memories answer; pick S_pre[j] from its lane
    s_pre = Signal(intbv(0)[16:])
    wide_tag = Signal(intbv(0)[2 + ab :])  # issued, last, address
    tag_w, tag_out = Signal(intbv(0)[ab:]), Signal(intbv(0)[1 + ab :])  # the weight address; issued, address

    @always_comb
    def narrow():
        wide_tag.next = tag1[len(tag1) : lb]

    parts = [
        sequencer,
        issue,
        narrow,
        _delay_line(clk, tag0, tag1, R),
        _delay_line(clk, sub, phase_soon, R - 1),
        stage(clk, phase_soon, phase, True),
        lane_select(pre.rdata, tag1, s_pre, P),
        _delay_line(clk, tag1(lb + ab, lb), tag_w, geo.weight_delay - R),  # weight read issued here
        tag_line(clk, wide_tag, tag_out, done, geo.schedule.write),
    ]

    @always_comb
    def weight_read():
        w.raddr.next = tag_w

    # a coefficient's place in its row: the rows of a word are its beats, and a
    # coefficient arrives in the cycle of its beat (rule_schedule.RuleSchedule.ready)
    ROWS = coefficient_beats(geo.beats)
    PER_ROW = len(ROWS[0])
    PLACE = {name: i for row in ROWS for i, name in enumerate(row)}
    # clipping off is a clip to +inf: every FP16 value but NaN lies inside it, and the
    # sum's NaN is already the canonical one the clip passes, so no lane needs a bypass
    limit = Signal(intbv(0)[16:])

    @always_comb
    def clip_limit():
        if clip_en:
            limit.next = w_max
        else:
            limit.next = INF

    parts.append(clip_limit)
    lanes = []
    for p in range(P):  # plain loops: MyHDL wants sub-blocks created in the block's own frame
        s_post, w_old, w_new = (Signal(intbv(0)[16:]) for _ in range(3))
        row = {i: Signal(intbv(0)[16:]) for i in range(PER_ROW)}  # a dict: MyHDL would take a list for a RAM
        alpha, beta, gamma, delta = (row[PLACE[name]] for name in COEFFICIENTS)
        parts.append(lane_slice(post.rdata, p, s_post))
        for i in range(PER_ROW):
            parts.append(lane_slice(c.rdata, PER_ROW * p + i, row[i]))
        parts.append(lane_slice(w.rdata, p, w_old))
        operands = (s_pre, s_post, alpha, beta, gamma, delta, w_old, limit)
        parts.append(plasticity_lane(clk, phase, phase_soon, *operands, w_new, geo.schedule, geo.add_on_dsp))
        lanes.append(w_new)
    gathered = ConcatSignal(*reversed(lanes)) if P > 1 else lanes[0]

    @always_comb
    def write_back():
        w.we.next = tag_out[ab]
        w.waddr.next = tag_out[ab:]
        w.wdata.next = gathered

    parts += [weight_read, write_back] + ([] if geo.beats == 1 else [coeff_row])
    return parts


@block
def plasticity_lane(
    clk,
    phase,
    phase_soon,
    s_pre,
    s_post,
    alpha,
    beta,
    gamma,
    delta,
    w_old,
    limit,
    w_new,
    schedule: RuleSchedule,
    add_on_dsp: bool = False,
):
    """One synapse per ``schedule.interval`` cycles on ``schedule.pairs``
    multipliers and adders (``add_on_dsp``: the adders' alignment and sum on
    DSP48E1s). ``phase`` counts ``0 .. interval-1`` and is 0 in the cycle the operands
    of a word arrive (``t = 0``); ``phase_soon`` is the value ``phase`` takes at the
    next edge; ``w_old`` must arrive at
    ``schedule.weight_read``, and ``w_new`` leaves at ``schedule.write``.

    Every operand reaches its operator through a tap of a delay line on the value's
    producer (an input or an operator's output), ``t - ready`` cycles long; an
    operator with several operations picks its operands by ``phase``
    (:func:`_phase_operand`)."""
    sig = lambda: Signal(intbv(0)[16:])  # noqa: E731
    interval = schedule.interval
    producers = dict(s_pre=s_pre, s_post=s_post, alpha=alpha, beta=beta, gamma=gamma, delta=delta, w=w_old)
    outputs: dict = {}
    for slot in schedule.slots:
        key = (slot.operation.kind, slot.unit)
        outputs.setdefault(key, sig())
        producers[slot.operation.result] = outputs[key]

    taps = {}  # (producer signal's id, delay) -> the delayed signal
    ready = schedule.ready

    def tap(value: str, t: int):
        source, delay = producers[value], t - schedule.ready(value)
        key = (id(source), delay)
        if key not in taps:
            taps[key] = (source, delay, sig())
        return taps[key][2]

    parts = []
    for (kind, unit), y in outputs.items():  # plain loops: MyHDL wants sub-blocks created in the block's own frame
        on_unit = schedule.on_unit(kind, unit)
        by_phase = {s.t % interval: s for s in on_unit}
        # a slot no operation uses repeats one that does (its operands are don't-cares)
        per_phase = [by_phase.get(ph, on_unit[0]) for ph in range(interval)]
        operands = []
        for side in range(2):
            uses = [(slot.operation.operands[side], slot.t) for slot in per_phase]
            operand = sig()
            if len(on_unit) == 1:
                parts.append(connect(tap(*uses[0]), operand))
            else:
                parts.append(_phase_operand(clk, phase, phase_soon, uses, tap, ready, operand))
            operands.append(operand)
        if kind == "mul":
            parts.append(fp_mul(clk, operands[0], operands[1], y, latency=schedule.latency(kind)))
        else:
            parts.append(fp_add(clk, operands[0], operands[1], y, latency=schedule.latency(kind), dsp=add_on_dsp))

    by_source: dict = {}
    for source, delay, delayed in taps.values():
        by_source.setdefault(id(source), (source, []))[1].append((delay, delayed))
    for source, chain_taps in by_source.values():
        parts.append(_delay_taps(clk, source, chain_taps))

    parts.append(fp16_clip(producers["w_new"], limit, w_new))
    return parts


@block
def _phase_operand(clk, phase, phase_soon, uses: list, tap, ready, operand):
    """``operand`` = the tap ``uses[phase]`` names, ``(value, t)``: ``value``
    delayed ``t - ready(value)``.

    The delayed ones are picked a cycle early, by ``phase_soon`` from taps a cycle
    shorter, into a register (:func:`~hdl.delays.kept_stage`, +0 in the phases that
    take a producer itself): fed by a mux, it stays a flip-flop, so the operator's
    first stage starts from a flip-flop's clock-to-out, not a shift register's. A
    phase whose operand is a producer itself (an operator's output register or an
    input) takes it straight."""
    delays = [t - ready(value) for value, t in uses]
    if max(delays) == 0:
        return select_by(phase, [tap(value, t) for value, t in uses], operand)
    sig = lambda: Signal(intbv(0)[16:])  # noqa: E731
    picked_early, held, keep = sig(), sig(), Signal(bool(0))
    # a phase that takes a producer straight repeats a delayed phase's early tap (loaded as +0)
    delayed_use = next(use for use, d in zip(uses, delays) if d > 0)
    early_uses = [use if d > 0 else delayed_use for use, d in zip(uses, delays)]
    early_taps = [tap(value, t - 1) for value, t in early_uses]
    KEEP = tuple(int(d > 0) for d in delays)

    @always_comb
    def keep_delayed():
        keep.next = KEEP[phase_soon]

    parts = [select_by(phase_soon, early_taps, picked_early), keep_delayed, kept_stage(clk, picked_early, keep, held)]
    if min(delays) > 0:
        parts.append(connect(held, operand))
    else:
        straight_or_held = [held if d > 0 else tap(value, t) for (value, t), d in zip(uses, delays)]
        parts.append(select_by(phase, straight_or_held, operand))
    return parts


@block
def _delay_taps(clk, d, taps: list):
    """One register chain on ``d``; each ``(delay, q)`` of ``taps`` is ``d``
    delayed by ``delay`` cycles (0: a wire)."""
    depth = max(delay for delay, _ in taps)
    chain = [d]
    for _ in range(depth):
        chain.append(Signal(intbv(0)[len(d) :]))
    parts = []
    for k in range(depth):  # plain loops: MyHDL wants sub-blocks created in the block's own frame
        parts.append(stage(clk, chain[k], chain[k + 1], True))
    for delay, q in taps:
        parts.append(connect(chain[delay], q))
    return parts
