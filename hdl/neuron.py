"""The neuron dynamics and trace update units of the forward engine.

After the psum unit has written one layer's currents (one ``16*P``-bit word per
tile), this unit walks the neurons one per cycle, in ascending order:

* ``lif``: ``V <- (V + I) * 0.5`` (an add, then the exact halving), spike where
  ``V >= v_th`` (never on NaN), spiking neurons reset to ``v_reset``; the output
  ``a`` is 1.0 or 0.0. ``linear``: ``a = I``.
* trace: ``S <- λ*S + a`` (a multiply issued as soon as the old trace is read,
  then an add once ``a`` is known; built with ``trace_halving``, for λ = 0.5
  only, the multiply is an exact halving with the multiplier's latency), read from the previous timestep's trace memory
  and written to this timestep's (the two swap every timestep, so the plasticity
  engine of the next layer can still read the old one).
* every non-zero ``a`` is appended to the next layer's event list ``{i, a}``; the
  ascending walk keeps the list in the order the next psum needs. Every ``a`` is
  also written to the activation memory (the host reads the last layer's outputs
  there).

Timing: neuron ``i`` is issued ``i + 1`` cycles after ``start``; its ``a`` is known
``A`` cycles later (``A = 1 + add_latency`` for ``lif``, one more where the halving and
compare have a register of their own because ``mul_latency > add_latency`` leaves the
cycle free: :meth:`fireflyp.config.NeuronKind.output_latency`; 1 for ``linear``), the trace
add starts at ``D = max(A, 1 + mul_latency)`` and its result is written ``add_latency``
cycles after that. ``done`` comes with the last trace write:
``n_out + D + add_latency`` cycles after ``start`` (:func:`fireflyp.cycles.neuron_cycles`).
"""

from __future__ import annotations

import dataclasses

from myhdl import Signal, always, always_comb, block, concat, intbv

from fireflyp import config

from .fp16 import _delay_line, fp16_ge, fp16_half, stage
from .operators import fp_add, fp_mul
from .lanes import lane_select
from .memory import address_bits
from .ports import RamPort, ReadPort, WritePort

ONE = 0x3C00


@dataclasses.dataclass(frozen=True)
class NeuronGeometry:
    n_out: int
    lanes: int
    kind: str = "lif"
    add_latency: int = 2
    mul_latency: int = 2
    trace_halving: bool = False    # λ = 0.5 only: λ*S is an exact halving, no multiplier

    def __post_init__(self):
        if self.kind not in config.NEURON_KINDS:
            raise ValueError(f"kind={self.kind!r}: choose from {list(config.NEURON_KINDS)}")
        if self.n_out < 1 or self.lanes < 1 or self.add_latency < 1 or self.mul_latency < 0:
            raise ValueError(f"{self}: sizes and add_latency must be >= 1, mul_latency >= 0")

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
        return config.NEURON_KINDS[self.kind].output_latency(self.add_latency, self.mul_latency)

    @property
    def output_registered(self) -> bool:
        """A register behind the LIF's halve → compare → select (off the trace adder's path)."""
        return config.NEURON_KINDS[self.kind].output_registered(self.add_latency, self.mul_latency)

    @property
    def trace_start(self) -> int:
        return max(self.a_ready, 1 + self.mul_latency)


@block
def neuron_unit(clk, start, done, lam, v_th, v_reset, p: ReadPort, v: RamPort, s: RamPort, ev: WritePort,
                act: WritePort, n_events, geo: NeuronGeometry):
    """Ports: ``clk``; ``start`` (in), ``done`` (out pulse); the constants ``lam``,
    ``v_th``, ``v_reset`` (in, 16 bits); ``p``: the psum results' read port (one
    ``16*P``-bit word per tile); ``v``: the membrane memory (read the old V, write
    the new); ``s``: the traces (read the previous timestep's bank, write this
    one's); ``ev``, ``act``: the next layer's event list and the activation memory
    (written); ``n_events`` (out: events written so far since ``start``)."""
    N, P, K, M = geo.n_out, geo.lanes, geo.add_latency, geo.mul_latency
    nb, lb, tbits = geo.neuron_bits, address_bits(P), address_bits(geo.tiles)
    A, D = geo.a_ready, geo.trace_start

    busy = Signal(bool(0))
    i, tile, lane = Signal(intbv(0)[nb:]), Signal(intbv(0)[tbits:]), Signal(intbv(0)[lb:])

    @always(clk.posedge)
    def walk():
        if not busy:
            if start:
                busy.next = 1
                i.next = 0
                tile.next = 0
                lane.next = 0
        elif i == N - 1:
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

    # cycle 1 after issue: the memories answer; pick this neuron's lane
    tag0 = Signal(intbv(0)[2 + nb + lb:])    # issued, last, i, lane
    tag1 = Signal(intbv(0)[2 + nb + lb:])
    current = Signal(intbv(0)[16:])

    @always_comb
    def make_tag():
        last = bool(0)
        last = busy and i == N - 1
        tag0.next = concat(busy, last, i, lane)

    picked = Signal(intbv(0)[16:])
    parts = [walk, issue, make_tag, stage(clk, tag0, tag1, True),
             lane_select(p.rdata, tag1, picked, P),   # this neuron's lane of the psum word
             stage(clk, picked, current, False)]

    # the neuron's output a, A cycles after issue
    a_out = Signal(intbv(0)[16:])
    tag_a = Signal(intbv(0)[2 + nb:])       # issued, last, i (the lane is used up by the pick)
    tag_i = Signal(intbv(0)[2 + nb:])

    @always_comb
    def narrow_tag():
        tag_i.next = tag1[len(tag1):lb]

    parts.append(narrow_tag)
    if geo.kind == "lif":
        total, halved, fired = Signal(intbv(0)[16:]), Signal(intbv(0)[16:]), Signal(bool(0))
        a_now, v_now = Signal(intbv(0)[16:]), Signal(intbv(0)[16:])   # before the optional register
        extra = int(geo.output_registered)
        parts += [fp_add(clk, v.rdata, current, total, latency=K), fp16_half(total, halved),
                  fp16_ge(halved, v_th, fired), _delay_line(clk, tag_i, tag_a, K + extra),
                  stage(clk, a_now, a_out, bool(extra))]
        v_new = Signal(intbv(0)[16:])
        parts.append(stage(clk, v_now, v_new, bool(extra)))

        @always_comb
        def dynamics():
            if fired:
                a_now.next = ONE
                v_now.next = v_reset
            else:
                a_now.next = 0
                v_now.next = halved

        @always_comb
        def write_v():
            v.we.next = tag_a[len(tag_a) - 1]
            v.waddr.next = tag_a[nb:]
            v.wdata.next = v_new

        parts += [dynamics, write_v]
    else:
        @always_comb
        def passthrough():
            a_out.next = current
            tag_a.next = tag_i
            v.we.next = 0
            v.waddr.next = 0
            v.wdata.next = 0

        parts.append(passthrough)

    # trace: λ*S issued at cycle 1, added to a at cycle D, written K cycles later
    decayed, decayed_d, a_d, s_new = (Signal(intbv(0)[16:]) for _ in range(4))
    tag_d, tag_s = (Signal(intbv(0)[2 + nb:]) for _ in range(2))   # issued, last, i
    if geo.trace_halving:   # S * 0.5, with the multiplier's latency (the same schedule)
        s_half = Signal(intbv(0)[16:])     # (a name of its own: MyHDL names signals by their variable)
        parts += [fp16_half(s.rdata, s_half), _delay_line(clk, s_half, decayed, M)]
    else:
        parts.append(fp_mul(clk, lam, s.rdata, decayed, latency=M))
    parts += [
              _delay_line(clk, decayed, decayed_d, D - 1 - M),
              _delay_line(clk, a_out, a_d, D - A), _delay_line(clk, tag_a, tag_d, D - A),
              fp_add(clk, decayed_d, a_d, s_new, latency=K), _delay_line(clk, tag_d, tag_s, K)]

    count = Signal(intbv(0)[geo.count_bits:])

    @always_comb
    def outputs():
        ev.we.next = tag_d[nb + 1] and a_d[15:0] != 0       # ±0 is no event
        ev.waddr.next = count[nb:]
        ev.wdata.next = concat(tag_d[nb:0], a_d)
        act.we.next = tag_d[nb + 1]
        act.waddr.next = tag_d[nb:0]
        act.wdata.next = a_d
        s.we.next = tag_s[nb + 1]
        s.waddr.next = tag_s[nb:0]
        s.wdata.next = s_new
        done.next = tag_s[nb]
        n_events.next = count

    @always(clk.posedge)
    def events():
        if start and not busy:
            count.next = 0
        elif tag_d[nb + 1] and a_d[15:0] != 0:
            count.next = count + 1

    parts += [outputs, events]
    return parts
