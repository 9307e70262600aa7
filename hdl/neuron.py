"""The neuron dynamics and trace update units of the forward engine.

After the psum unit has written one layer's currents (one ``16*P``-bit word per
tile), this unit walks the neurons one per cycle, in ascending order:

* ``lif``: ``V <- (V + I) * 0.5`` (an add, then the exact halving), spike where
  ``V >= v_th`` (never on NaN), spiking neurons reset to ``v_reset``; the output
  ``a`` is 1.0 or 0.0. ``linear``: ``a = I``. The compare does not wait for the
  halving: ``(V + I) * 0.5 >= v_th`` exactly when ``V + I >= t``, where ``t`` is the
  least binary16 value whose half reaches ``v_th`` (:func:`fire_threshold`, kept in a
  register as an integer key, :func:`order_key`, so the compare is one integer compare:
  :func:`at_least`), so halving and compare run side by side.
* trace: ``S <- λ*S + a`` (a multiply issued as soon as the old trace is read,
  then an add once ``a`` is known; built with ``trace_halving``, for λ = 0.5
  only, the multiply is an exact halving with the multiplier's latency), read from the previous timestep's trace memory
  and written to this timestep's (the two swap every timestep, so the plasticity
  engine of the next layer can still read the old one).
* every non-zero ``a`` is appended to the next layer's event list ``{i, a}``; the
  ascending walk keeps the list in the order the next psum needs. Every ``a`` is
  also written to the activation memory (the host reads the last layer's outputs
  there).

Timing: neuron ``i`` is issued ``i + 1`` cycles after ``start``; its memories (psum
word, V, old trace) answer ``R = mem_latency`` cycles later; its ``a`` is known ``A``
cycles after issue (``A = R + add_latency`` for ``lif``, one more where the halving and
compare have a register of their own because ``mul_latency > add_latency`` leaves the
cycle free: :meth:`fireflyp.config.NeuronKind.output_latency`; ``R`` for ``linear``), the
trace add starts at ``D = max(A, R + mul_latency)`` and its result is written
``add_latency`` cycles after that. ``done`` comes with the last trace write:
``n_out + D + add_latency`` cycles after ``start`` (:func:`fireflyp.cycles.neuron_cycles`).
"""

from __future__ import annotations

import dataclasses

from myhdl import ConcatSignal, Signal, always, always_comb, block, concat, intbv

from fireflyp import config

from .fp16 import CANONICAL_NAN, EXP_MAX, INF, _delay_line, fp16_half, stage
from .operators import fp_add, fp_mul
from .delays import flop_ended_line, kept_stage
from .lanes import connect, lane_select
from .memory import address_bits
from .ports import RamPort, ReadPort, WritePort
from .tags import tag_line
from .hierarchy import component

ONE = 0x3C00
MOST_NEGATIVE_FINITE = 0xFBFF
LEAST_NEGATIVE_SUBNORMAL = 0x8001  # -2^-24, whose half rounds to -0


@dataclasses.dataclass(frozen=True)
class NeuronGeometry:
    n_out: int
    lanes: int
    kind: str = "lif"
    add_latency: int = 2
    mul_latency: int = 2
    trace_halving: bool = False  # λ = 0.5 only: λ*S is an exact halving, no multiplier
    mem_latency: int = 1  # read latency of the memories it reads (psum words, V, old traces)
    add_on_dsp: bool = False  # the adders' alignment and sum on DSP48E1s (HardwareConfig.add_on_dsp)
    walks_linear: bool = False  # a LIF unit that also walks linear groups (``linear_now`` says which)

    def __post_init__(self):
        if self.kind not in config.NEURON_KINDS:
            raise ValueError(f"kind={self.kind!r}: choose from {list(config.NEURON_KINDS)}")
        if self.n_out < 1 or self.lanes < 1 or self.add_latency < 1 or self.mul_latency < 0:
            raise ValueError(f"{self}: sizes and add_latency must be >= 1, mul_latency >= 0")
        if self.mem_latency < 1:
            raise ValueError(f"mem_latency={self.mem_latency}: a memory answers at least one cycle after its address")
        if self.walks_linear and not (self.kind == "lif" and self.same_trace_start_as("linear")):
            raise ValueError(
                f"{self}: a unit walks linear groups too only as a LIF unit whose output comes no later "
                "than the trace's λ·S (the trace add then starts at the same cycle for both kinds)"
            )

    def same_trace_start_as(self, kind: str) -> bool:
        """Whether a ``kind`` unit of these latencies starts its trace add in the same
        cycle, so one unit can walk both kinds with either's schedule."""
        return dataclasses.replace(self, kind=kind, walks_linear=False).trace_start == self.trace_start

    @property
    def tiles(self) -> int:
        return config.tiles(self.n_out, self.lanes)

    @property
    def neuron_bits(self) -> int:
        return address_bits(self.n_out)

    @property
    def count_bits(self) -> int:
        return self.n_out.bit_length()

    @property
    def a_ready(self) -> int:
        """Cycles from issuing a neuron to knowing its output ``a``."""
        return config.NEURON_KINDS[self.kind].output_latency(self.add_latency, self.mul_latency) + self.mem_latency - 1

    @property
    def output_registered(self) -> bool:
        """A register behind the LIF's halve → compare → select (off the trace adder's path)."""
        return config.NEURON_KINDS[self.kind].output_registered(self.add_latency, self.mul_latency)

    @property
    def shifted_lanes(self) -> bool:
        """Above 8 lanes the psum word's lanes reach the adder through a shift register
        instead of a ``P``-way select (:func:`_lane_walk`): a 16-way select is four LUT
        levels in front of the adder's first stage, past a 200 MHz cycle's budget; up to
        8 the select is cheaper than the shift register's flip-flops. A unit that walks
        every group (``walks_linear``) reads its psum word through a select by group
        (the groups' words sit in memories of their own), and that select in front of an
        8-way lane select measured past the budget too (5.51 ns on the board default), so
        it walks the lanes (one lane needs no pick)."""
        return self.lanes > 8 or (self.walks_linear and self.lanes > 1)

    @property
    def trace_start(self) -> int:
        return max(self.a_ready, self.mem_latency + self.mul_latency)


@component("forward")
def neuron_unit(
    clk,
    start,
    done,
    lam,
    v_th,
    v_reset,
    p: ReadPort,
    v: RamPort,
    s: RamPort,
    ev: WritePort,
    act: WritePort,
    n_events,
    geo: NeuronGeometry,
    last_index=None,
    linear_now=None,
    ready=None,
    every_event=None,
):
    """Ports: ``clk``; ``start`` (in), ``done`` (out pulse); the constants ``lam``,
    ``v_th``, ``v_reset`` (in, 16 bits); ``p``: the psum results' read port (one
    ``16*P``-bit word per tile); ``v``: the membrane memory (read the old V, write
    the new); ``s``: the traces (read the previous timestep's bank, write this
    one's); ``ev``, ``act``: the next layer's event list and the activation memory
    (written); ``n_events`` (out: events written so far since ``start``); ``last_index``
    (in, optional): the index of the walk's last neuron, for a unit that serves
    groups of several sizes (held from the cycle after ``start``); without it the
    walk ends at ``geo.n_out - 1``; ``linear_now`` (in, with ``geo.walks_linear``): the
    walked group is linear (``a = I``, no V written); ``ready`` (in, optional): how many
    of the walk's tiles have their psum word written (the psum unit's ``written``): the
    walk holds, issuing nothing, while its next neuron's tile is not among them, so it
    can start with the psum pass and trail it; without it every tile is ready;
    ``every_event`` (optional): ``True``, or an input that says so for the walked group:
    every neuron is written to the event list, ±0 too (a dense input list, whose psum
    pass starts before the walk ends and reads entry ``e`` as the ``e``-th neuron);
    without it only the non-zero ones are."""
    # the side of each interface this unit drives (no locals: MyHDL names signals after the block's locals)
    p.take("reader", "neuron_unit")
    v.take("user", "neuron_unit")
    s.take("user", "neuron_unit")
    ev.take("writer", "neuron_unit")
    act.take("writer", "neuron_unit")
    N, P, K, M, R = geo.n_out, geo.lanes, geo.add_latency, geo.mul_latency, geo.mem_latency
    nb, lb, tbits = geo.neuron_bits, address_bits(P), address_bits(geo.tiles)
    A, D = geo.a_ready, geo.trace_start
    end = N - 1 if last_index is None else last_index  # a constant, or the served group's last index

    busy = Signal(bool(0))
    issuing = Signal(bool(0))  # busy, and the next neuron's tile is ready: it is issued this cycle
    i, tile, lane = Signal(intbv(0)[nb:]), Signal(intbv(0)[tbits:]), Signal(intbv(0)[lb:])

    if ready is None:

        @always_comb
        def gate():
            issuing.next = busy

    else:
        if len(ready) < tbits:
            raise ValueError(f"ready: {len(ready)} bits cannot count this walk's {geo.tiles} tiles")
        # the tile number at the count's width (Verilog compares widths alike without a warning)
        tile_at = tile if len(ready) == tbits else ConcatSignal(intbv(0)[len(ready) - tbits :], tile)

        @always_comb
        def gate():
            issuing.next = busy and tile_at < ready

    @always(clk.posedge)
    def walk():
        if not busy:
            if start:
                busy.next = 1
                i.next = 0
                tile.next = 0
                lane.next = 0
        elif not issuing:
            pass  # the tile's psum word is not written yet: hold
        elif i == end:
            busy.next = 0
        else:
            i.next = i + 1
            if lane == P - 1:
                lane.next = 0
                tile.next = tile + 1
            else:
                lane.next = lane + 1

    @always_comb
    def issue():
        p.raddr.next = tile
        v.raddr.next = i
        s.raddr.next = i

    # cycle R after issue: the memories answer; pick this neuron's lane
    tag_lane = 0 if geo.shifted_lanes else lb  # the shifted walk needs no lane number
    tag0 = Signal(intbv(0)[2 + nb + tag_lane :])  # issued, last, i[, lane]
    tag1 = Signal(intbv(0)[2 + nb + tag_lane :])
    current = Signal(intbv(0)[16:])
    if geo.shifted_lanes:
        lane_zero, first_lane = Signal(bool(0)), Signal(bool(0))  # the neuron issued (R cycles ago) takes lane 0

        @always_comb
        def make_tag():
            last = bool(0)
            last = issuing and i == end
            tag0.next = concat(issuing, last, i)

        @always_comb
        def at_lane_zero():
            lane_zero.next = lane == 0

        parts = [gate, walk, issue, make_tag, _delay_line(clk, tag0, tag1, R), at_lane_zero]
        parts += [_delay_line(clk, lane_zero, first_lane, R), _lane_walk(clk, p.rdata, first_lane, current, P)]
    else:

        @always_comb
        def make_tag():
            last = bool(0)
            last = issuing and i == end
            tag0.next = concat(issuing, last, i, lane)

        picked = Signal(intbv(0)[16:])
        parts = [gate, walk, issue, make_tag, _delay_line(clk, tag0, tag1, R)]
        parts.append(lane_select(p.rdata, tag1, picked, P))  # this neuron's lane of the psum word
        parts.append(stage(clk, picked, current, False))

    # the neuron's output a, A cycles after issue
    a_out = Signal(intbv(0)[16:])
    tag_a = Signal(intbv(0)[2 + nb :])  # issued, last, i (the lane is used up by the pick)
    tag_i = Signal(intbv(0)[2 + nb :])

    @always_comb
    def narrow_tag():
        tag_i.next = tag1[len(tag1) : tag_lane]

    parts.append(narrow_tag)
    if geo.kind == "lif":
        total, halved, fired = Signal(intbv(0)[16:]), Signal(intbv(0)[16:]), Signal(bool(0))
        a_now, v_now = Signal(intbv(0)[16:]), Signal(intbv(0)[16:])  # before the optional register
        fire_now, key_now, key_at = Signal(intbv(0)[16:]), Signal(intbv(0)[16:]), Signal(intbv(0)[16:])
        never_now, never = Signal(bool(0)), Signal(bool(0))
        extra = int(geo.output_registered)
        # v_th is written by the host between runs, so its derived threshold can sit behind
        # a register: a run's first compare comes dozens of cycles after RUN.
        parts += [
            fire_threshold(v_th, fire_now),
            order_key(fire_now, key_now, never_now),
            stage(clk, key_now, key_at, True),
            stage(clk, never_now, never, True),
            fp_add(clk, v.rdata, current, total, latency=K, dsp=geo.add_on_dsp),
            fp16_half(total, halved),
            at_least(total, key_at, never, fired),
            _delay_line(clk, tag_i, tag_a, K + extra),
            stage(clk, a_now, a_out, bool(extra)),
        ]
        v_new = Signal(intbv(0)[16:])
        parts.append(stage(clk, v_now, v_new, bool(extra)))

        if geo.walks_linear:
            parts.append(_lif_or_linear(clk, linear_now, current, fired, halved, v_reset, a_now, v_now, K))
        else:

            @always_comb
            def dynamics():
                if fired:
                    a_now.next = ONE
                    v_now.next = v_reset
                else:
                    a_now.next = 0
                    v_now.next = halved

            parts.append(dynamics)
        if geo.walks_linear:  # a linear group has no V memory: nothing is written

            @always_comb
            def write_v():
                v.we.next = tag_a[len(tag_a) - 1] and not linear_now
                v.waddr.next = tag_a[nb:]
                v.wdata.next = v_new

        else:

            @always_comb
            def write_v():
                v.we.next = tag_a[len(tag_a) - 1]
                v.waddr.next = tag_a[nb:]
                v.wdata.next = v_new

        parts.append(write_v)
    else:

        @always_comb
        def passthrough():
            a_out.next = current
            tag_a.next = tag_i
            v.we.next = 0
            v.waddr.next = 0
            v.wdata.next = 0

        parts.append(passthrough)

    # trace: λ*S issued at cycle R, added to a at cycle D, written K cycles later.
    # The adder's operands that wait in a delay line reach it from a flip-flop of their
    # own (hdl/delays.py), loaded only for an issued neuron (+0, a don't-care, else).
    decayed_d, a_d, a_add, s_new = (Signal(intbv(0)[16:]) for _ in range(4))
    tag_d = Signal(intbv(0)[2 + nb :])  # issued, last, i
    tag_s = Signal(intbv(0)[1 + nb :])  # issued, i
    issued_soon = Signal(bool(0))  # a neuron was issued D - 1 cycles ago: its operands come next cycle
    decayed_wait = D - R if geo.trace_halving else D - R - M  # from the halving, or from the multiplier
    if D > A or decayed_wait > 0:
        parts.append(_delay_line(clk, issuing, issued_soon, D - 1))
    if geo.trace_halving:  # S * 0.5, with the multiplier's latency (the same schedule)
        s_half = Signal(intbv(0)[16:])  # (a name of its own: MyHDL names signals by their variable)
        parts += [fp16_half(s.rdata, s_half), _waiting_operand(clk, s_half, issued_soon, decayed_d, decayed_wait)]
    else:
        decayed = Signal(intbv(0)[16:])
        parts.append(fp_mul(clk, lam, s.rdata, decayed, latency=M))
        parts.append(_waiting_operand(clk, decayed, issued_soon, decayed_d, decayed_wait))
    if D > A:
        a_before = Signal(intbv(0)[16:])  # a, a cycle before the add
        parts += [
            _delay_line(clk, a_out, a_before, D - A - 1),
            stage(clk, a_before, a_d, True),
            kept_stage(clk, a_before, issued_soon, a_add),
        ]
    else:
        parts += [connect(a_out, a_d), connect(a_out, a_add)]
    parts += [
        _delay_line(clk, tag_a, tag_d, D - A),
        fp_add(clk, decayed_d, a_add, s_new, latency=K, dsp=geo.add_on_dsp),
    ]
    done_s = Signal(bool(0))  # a flip-flop of its own: the scheduler decides behind it
    parts.append(tag_line(clk, tag_d, tag_s, done_s, K))

    count = Signal(intbv(0)[geo.count_bits :])
    event = Signal(bool(0))  # the neuron at D goes into the event list
    if every_event is None:

        @always_comb
        def is_event():
            event.next = tag_d[nb + 1] and a_d[15:0] != 0  # ±0 is no event

    elif every_event is True:

        @always_comb
        def is_event():
            event.next = tag_d[nb + 1]

    else:

        @always_comb
        def is_event():
            event.next = tag_d[nb + 1] and (every_event or a_d[15:0] != 0)

    @always_comb
    def outputs():
        ev.we.next = event
        ev.waddr.next = count[nb:]
        ev.wdata.next = concat(tag_d[nb:0], a_d)
        act.we.next = tag_d[nb + 1]
        act.waddr.next = tag_d[nb:0]
        act.wdata.next = a_d
        s.we.next = tag_s[nb]
        s.waddr.next = tag_s[nb:0]
        s.wdata.next = s_new
        done.next = done_s
        n_events.next = count

    @always(clk.posedge)
    def events():
        if start and not busy:
            count.next = 0
        elif event:
            count.next = count + 1

    parts += [is_event, outputs, events]
    return parts


@block
def _lif_or_linear(clk, linear_now, current, fired, halved, v_reset, a_now, v_now, K: int):
    """The LIF's output and new V, or for a linear group walked by the same unit its
    current itself, delayed ``K`` cycles to arrive beside the LIF's (the ``V + I`` add)."""
    late = Signal(intbv(0)[16:])

    @always_comb
    def dynamics():
        if linear_now:
            a_now.next = late
            v_now.next = halved  # not written: a linear group has no V
        elif fired:
            a_now.next = ONE
            v_now.next = v_reset
        else:
            a_now.next = 0
            v_now.next = halved

    return _delay_line(clk, current, late, K), dynamics


@block
def fire_threshold(v_th, t):
    """``t``: the least binary16 value ``x`` with ``x * 0.5 >= v_th`` (combinational), so
    that ``fp16_ge(x, t) == fp16_ge(fp16_half(x), v_th)`` for every ``x``: the halving is
    monotone, so the ``x`` that fire form the values from ``t`` up. Mostly ``t = 2 * v_th``;
    the exceptions come from the halving's rounding below 2^-13 and from overflow:

    * ``v_th`` NaN: NaN (nothing fires); ``+inf``: ``+inf``; ``-inf``: ``-inf``;
    * ``|v_th| >= 2^15`` (beyond half the largest finite value): ``+inf``, or for a
      negative ``v_th`` the most negative finite value;
    * ``v_th = +2^-14`` (the least normal): the largest subnormal, whose half rounds up to it;
    * ``v_th`` subnormal or zero, ``k`` units of 2^-24: ``t`` is ``m`` units, the least
      (positive ``v_th``) or the most negative (negative) ``m`` with ``round_even(m / 2)``
      on the right side of ``k``: ``2k - 1`` or ``2k`` for ``+k`` (``k`` even or odd),
      ``-(2k + 1)`` or ``-2k`` for ``-k``; ``±0`` gives ``-1`` unit (its half is ``-0``).

    Ports: ``v_th`` (in, 16 bits), ``t`` (out, 16 bits). Checked for every ``v_th`` against
    every ``x`` by ``tests/test_neuron.py``.
    """

    @always_comb
    def derive():
        exp = intbv(0)[5:]
        units = intbv(0)[11:]
        negative = bool(v_th[15])
        if v_th[15:10] == EXP_MAX:
            if v_th[10:0] != 0:
                t.next = CANONICAL_NAN
            else:
                t.next = v_th
        elif v_th[15:10] == EXP_MAX - 1:
            if negative:
                t.next = MOST_NEGATIVE_FINITE
            else:
                t.next = INF
        elif v_th[15:10] >= 2 or negative and v_th[15:10] == 1 or v_th[10:0] != 0 and v_th[15:10] == 1:
            exp[:] = v_th[15:10] + 1
            t.next = concat(v_th[15], exp, v_th[10:0])
        elif v_th[15:10] == 1:
            t.next = 0x07FF  # +2^-14: the largest subnormal
        elif v_th[10:0] == 0:
            t.next = LEAST_NEGATIVE_SUBNORMAL
        else:
            units[:] = concat(v_th[10:0], intbv(0)[1:])  # 2k
            if negative and not v_th[0]:
                units[:] = units + 1
            elif not negative and not v_th[0]:
                units[:] = units - 1
            t.next = concat(v_th[15], intbv(0)[4:], units)

    return derive


@block
def order_key(t, key, never):
    """``key``: ``t``'s place in the order of binary16 values as an unsigned integer
    (negative values with all bits inverted, the others with the sign bit set), so
    that for every non-NaN ``x`` and every ``t`` other than ±0, ``x >= t`` exactly when
    ``key(x) >= key(t)`` (the two zeros get adjacent keys; :func:`fire_threshold` never
    gives a zero). ``never``: ``t`` is NaN, so nothing is at least ``t``. Combinational.
    Ports: ``t`` (in, 16 bits), ``key`` (out, 16 bits), ``never`` (out)."""

    @always_comb
    def encode():
        never.next = t[15:10] == EXP_MAX and t[10:0] != 0
        if t[15]:
            key.next = ~t
        else:
            key.next = concat(True, t[15:0])

    return encode


@block
def at_least(x, key, never, y):
    """``y``: ``x >= t`` for the ``t`` whose :func:`order_key` is ``key``/``never``
    (combinational; false for a NaN ``x``): ``x``'s own key, and one 16-bit compare.
    Ports: ``x``, ``key`` (in, 16 bits), ``never`` (in), ``y`` (out)."""
    mine, x_nan = Signal(intbv(0)[16:]), Signal(bool(0))

    @always_comb
    def compare():
        y.next = not never and not x_nan and mine >= key

    return order_key(x, mine, x_nan), compare


@block
def _waiting_operand(clk, d, keep_soon, q, cycles: int):
    """``q`` is ``d`` delayed ``cycles``, its last register a flip-flop
    (:func:`~hdl.delays.flop_ended_line`); no delay is a wire."""
    if cycles == 0:
        return connect(d, q)
    return flop_ended_line(clk, d, keep_soon, q, cycles)


@block
def _lane_walk(clk, word, first, out, lanes: int):
    """``out`` = lane ``k`` of the word that came ``k`` cycles ago with ``first`` high:
    the neurons of a tile are issued one a cycle, lane after lane, so lane ``k`` is
    needed ``k`` cycles after the word arrives for lane 0. Lane 0 comes straight from
    ``word``; lanes ``1 .. P-1`` are caught in a register then, shifted down a lane a
    cycle, so the adder behind sees a 2-way select of flip-flops instead of a
    ``P``-way select of the word.

    Ports: ``clk`` (in), ``word`` (in, ``16*lanes`` bits), ``first`` (in), ``out`` (out, 16 bits)."""
    rest = Signal(intbv(0)[16 * (lanes - 1) :])  # lanes 1 .. P-1, the next at the bottom

    @always(clk.posedge)
    def shift():
        if first:
            rest.next = word[16 * lanes : 16]
        else:
            rest.next = rest >> 16

    @always_comb
    def pick():
        if first:
            out.next = word[16:0]
        else:
            out.next = rest[16:0]

    return shift, pick
