"""The plasticity engine of one layer: every synapse, every timestep, P per cycle.

The weight words of the forward engine (one ``16*P``-bit word per ``(tile, j)``,
address ``tile*n_in + j``) are visited in address order, one per cycle. For word
``(tile, j)`` lane ``p`` updates synapse ``i = tile*P + p``, ``j``:

    p  = S_pre[j] * S_post[i]
    Δ  = ((α * p) + (β * S_pre[j])) + ((γ * S_post[i]) + δ)
    W  <- clip(W + Δ)        (clip only where enabled)

Memories read per word: the packed coefficient word (``64*P`` bits, lane ``p`` =
``{δ, γ, β, α}`` from the top), the post-synaptic trace word of the tile (``16*P``
bits from the lane-packed trace memory), the pre-synaptic trace word holding ``j``
(lane ``j mod P`` picked by a mux) and, later, the weight word. Timing per lane,
from the cycle the memories answer (``D0``)::

    D0        p = S_pre*S_post, βS = β*S_pre, γS = γ*S_post   (mul_latency M)
    D0+M      α*p,  γS + δ                                   (mul M, add K)
    D0+2M     αp + βS                                        (add K)
    D0+2M+K   (αp + βS) + (γS + δ)                           (add K)
    D0+2M+2K  W + Δ; the weight word is read just in time    (add K)
    D0+2M+3K  clip, write back

The weight is read ``2M + 2K`` cycles after the coefficients (its address comes
down the tag pipeline) instead of being carried in registers. Each word is read
once before it is written, so there is no hazard. From ``start`` to ``done`` (with
the last write) takes ``tiles*n_in + 1 + 2M + 3K`` cycles
(:func:`fireflyp.cycles.update_cycles`).
"""

from __future__ import annotations

import dataclasses
import math

from myhdl import ConcatSignal, Signal, always, always_comb, block, concat, intbv

from .fp16 import _delay_line, fp16_add, fp16_clip, fp16_mul, stage
from .lanes import lane_select, lane_slice
from .memory import address_bits


@dataclasses.dataclass(frozen=True)
class PlasticityGeometry:
    n_in: int
    n_out: int
    lanes: int
    add_latency: int = 2
    mul_latency: int = 2

    def __post_init__(self):
        if min(self.n_in, self.n_out, self.lanes, self.add_latency) < 1 or self.mul_latency < 0:
            raise ValueError(f"{self}: sizes, lanes and add_latency must be >= 1, mul_latency >= 0")

    @property
    def tiles(self) -> int:
        return math.ceil(self.n_out / self.lanes)

    @property
    def words(self) -> int:
        return self.tiles * self.n_in

    @property
    def pre_words(self) -> int:
        return math.ceil(self.n_in / self.lanes)

    @property
    def weight_delay(self) -> int:
        """Cycles between the coefficient read and the weight read."""
        return 2 * self.mul_latency + 2 * self.add_latency

    @property
    def latency(self) -> int:
        """From the last word issued to its write: memory, then the lane pipeline."""
        return 1 + 2 * self.mul_latency + 3 * self.add_latency


@block
def plasticity_unit(clk, start, done, clip_en, w_max, c_addr, c_data, pre_addr, pre_data, post_addr, post_data,
                    w_raddr, w_rdata, w_we, w_waddr, w_wdata, geo: PlasticityGeometry):
    """Ports: ``start`` (in), ``done`` (out pulse with the last write); ``clip_en``,
    ``w_max`` (in); read ports (``*_addr`` out, ``*_data`` in) of the coefficient,
    pre-trace and post-trace memories; the weight memory's read port
    (``w_raddr`` out, ``w_rdata`` in) and write port (``w_we``, ``w_waddr``,
    ``w_wdata`` out); ``clk`` (in)."""
    P, K, M, N_IN, N = geo.lanes, geo.add_latency, geo.mul_latency, geo.n_in, geo.words
    ab, jb, tb, lb = address_bits(N), address_bits(N_IN), address_bits(geo.tiles), address_bits(P)
    pb = address_bits(geo.pre_words)

    # the sequencer: word address, and (tile, j) with j split as (j div P, j mod P)
    busy = Signal(bool(0))
    addr, j = Signal(intbv(0)[ab:]), Signal(intbv(0)[jb:])
    tile, jt, jl = Signal(intbv(0)[tb:]), Signal(intbv(0)[pb:]), Signal(intbv(0)[lb:])

    @always(clk.posedge)
    def sequencer():
        if not busy:
            if start:
                busy.next = 1
                addr.next = 0
                j.next = 0
                tile.next = 0
                jt.next = 0
                jl.next = 0
        elif addr == N - 1:       # the last word: stop (advancing would run tile past its last value)
            busy.next = 0
        else:
            addr.next = addr + 1
            if j == N_IN - 1:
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

    tag0 = Signal(intbv(0)[2 + ab + lb:])       # issued, last, address, lane of j
    tag1 = Signal(intbv(0)[len(tag0):])

    @always_comb
    def issue():
        last = bool(0)
        last = busy and addr == N - 1
        tag0.next = concat(busy, last, addr, jl)
        c_addr.next = addr
        post_addr.next = tile
        pre_addr.next = jt

    # D0: the memories answer; pick S_pre[j] from its lane
    s_pre = Signal(intbv(0)[16:])
    wide_tag = Signal(intbv(0)[2 + ab:])         # issued, last, address
    tag_w, tag_out = Signal(intbv(0)[ab:]), Signal(intbv(0)[2 + ab:])   # the weight address; all

    @always_comb
    def narrow():
        wide_tag.next = tag1[len(tag1):lb]

    parts = [sequencer, issue, narrow, stage(tag0, tag1, clk, True), lane_select(pre_data, tag1, s_pre, P),
             _delay_line(tag1(lb + ab, lb), tag_w, clk, geo.weight_delay - 1),   # weight read issued here
             _delay_line(wide_tag, tag_out, clk, geo.latency - 1)]

    @always_comb
    def weight_read():
        w_raddr.next = tag_w

    lanes = []
    for p in range(P):  # plain loops: MyHDL wants sub-blocks created in the block's own frame
        post, alpha, beta, gamma, delta, w_old, w_new = (Signal(intbv(0)[16:]) for _ in range(7))
        parts += [lane_slice(post_data, p, post), lane_slice(c_data, 4 * p, alpha), lane_slice(c_data, 4 * p + 1, beta),
                  lane_slice(c_data, 4 * p + 2, gamma), lane_slice(c_data, 4 * p + 3, delta),
                  lane_slice(w_rdata, p, w_old),
                  plasticity_lane(clk, s_pre, post, alpha, beta, gamma, delta, w_old, clip_en, w_max, w_new, K, M)]
        lanes.append(w_new)
    gathered = ConcatSignal(*reversed(lanes)) if P > 1 else lanes[0]

    @always_comb
    def write_back():
        w_we.next = tag_out[ab + 1]
        w_waddr.next = tag_out[ab:]
        w_wdata.next = gathered
        done.next = tag_out[ab]

    parts += [weight_read, write_back]
    return parts


@block
def plasticity_lane(clk, s_pre, s_post, alpha, beta, gamma, delta, w_old, clip_en, w_max, w_new, K: int, M: int):
    """One synapse per cycle; ``w_old`` must arrive ``2M + 2K`` cycles after the
    other operands, ``w_new`` leaves ``K`` cycles after that."""
    sig = lambda: Signal(intbv(0)[16:])  # noqa: E731
    prod, beta_s, gamma_s, alpha_d, delta_d, alpha_p, beta_s_d = (sig() for _ in range(7))
    post_term, post_term_d, pre_terms, delta_w, summed, clipped = (sig() for _ in range(6))

    @always_comb
    def choose():
        if clip_en:
            w_new.next = clipped
        else:
            w_new.next = summed

    return (fp16_mul(s_pre, s_post, prod, clk, latency=M),
            fp16_mul(beta, s_pre, beta_s, clk, latency=M),
            fp16_mul(gamma, s_post, gamma_s, clk, latency=M),
            _delay_line(alpha, alpha_d, clk, M), _delay_line(delta, delta_d, clk, M),
            fp16_mul(alpha_d, prod, alpha_p, clk, latency=M),
            _delay_line(beta_s, beta_s_d, clk, M),
            fp16_add(gamma_s, delta_d, post_term, clk, latency=K),
            _delay_line(post_term, post_term_d, clk, M),
            fp16_add(alpha_p, beta_s_d, pre_terms, clk, latency=K),
            fp16_add(pre_terms, post_term_d, delta_w, clk, latency=K),
            fp16_add(w_old, delta_w, summed, clk, latency=K),
            fp16_clip(summed, w_max, clipped), choose)
