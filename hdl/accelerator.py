"""The FireFly-P accelerator: forward and plasticity engines per layer, the
scheduler, the memory system and the host stream port, as one convertible top.

Per weight layer ``l`` (``n_in -> n_out``, ``tiles = ceil(n_out / P)``):

* weight memory ``W_l``: ``tiles*n_in`` words of ``16*P`` bits (word ``(tile, j)``
  at ``tile*n_in + j``, lane ``p`` = synapse ``(tile*P + p, j)``), read by the psum
  unit, read and written by the plasticity engine, never both at once (the
  schedule keeps ``F_l`` and ``U_l`` in different phases), except that with an early
  update of layer 0 (``HardwareConfig.early_update``) the psum unit reads a copy of
  ``W_0`` that the plasticity engine writes beside it;
* coefficient memory ``C_l``: the same words, ``64*P`` bits (``{δ,γ,β,α}`` per lane),
  or ``coeff_beats`` rows of ``64*P/coeff_beats`` bits per word;
* psum results ``R_l``, the event list of its inputs ``E_l``, membrane ``V_l``;
* the forward engine (``psum_unit`` then ``neuron_unit``) and the plasticity
  engine (``plasticity_unit``).

Per neuron group ``g`` (0 = the input, then each layer's outputs), two trace
memories, each in two banks chosen by timestep parity: one fp16 per word (the
producer's old/new traces and host reads) and the lane-packed copy (one ``16*P``
word per tile, one memory per lane written as the traces stream out) that the plasticity
engines read, ``P`` post-synaptic traces at once or the word holding ``S_pre[j]``.

The input vector passes through an input stage, a ``linear`` neuron unit over the
``n0`` inputs, which updates the input trace and writes layer 0's event list.
"""

from __future__ import annotations

import dataclasses

from myhdl import ConcatSignal, Signal, always, always_comb, block, concat, intbv

from fireflyp import config, cycles

from .glue import (
    _busy,
    _concat2,
    _first_start,
    _invert,
    _layer_done,
    _layer_write,
    _low_bits,
    _mask,
    _pick_by_start,
    _widened,
    _zero_extend,
)
from .host_port import host_port
from .lanes import connect, select_by
from .memory import READ_LATENCIES, address_bits, sdp_ram
from .neuron import NeuronGeometry, neuron_unit
from .plasticity import PlasticityGeometry, plasticity_unit
from .ports import ConfigWrite, EngineControl, HostMemory, RamPort, ReadPort, RunControl, Stream, WritePort
from .protocol import COUNT_BITS, MAX_LAYERS, ReadKind, Reg, WriteKind
from .psum import PsumGeometry, psum_unit
from .scheduler import scheduler
from .design import Design, Port, hdl_source_key
from .fp16 import _delay_line


@dataclasses.dataclass(frozen=True)
class AcceleratorGeometry:
    """Elaboration constants of the whole accelerator."""

    sizes: tuple
    neurons: tuple
    lanes: int = 16
    add_latency: int = 2
    mul_latency: int = 2
    plasticity_pairs: int = 4
    trace_halving: bool = False
    coeff_beats: int = 1
    mem_latency: int = 1  # the memories the engines read (weights, coefficients, events, traces, psums, V, inputs)
    start_register: bool = False  # the scheduler's start lines from a register (one cycle more per phase)
    add_on_dsp: bool = False  # every FP16 adder's alignment and sum on a DSP48E1
    dense_input: bool = False  # layer 0's psum visits every input, from the input stage's first (NetworkConfig)
    wide_groups: bool = False  # the psum unit's groups as wide as shortens each pass (HardwareConfig)
    early_update: bool = False  # layer 0's update starts in phase 0; the psum unit reads a copy of its weights

    @classmethod
    def from_configs(cls, net, hw) -> "AcceleratorGeometry":
        if hw.mem_latency not in READ_LATENCIES:
            raise ValueError(
                f"mem_latency={hw.mem_latency}: the RTL's block RAMs read in one of {READ_LATENCIES} "
                "cycles (2: with their output registers)"
            )
        if hw.trace_halving and net.lam != 0.5:
            raise ValueError(f"lam={net.lam}: hardware built with trace_halving runs only networks with lam = 0.5")
        return cls(
            tuple(net.sizes),
            tuple(net.neurons),
            hw.lanes,
            hw.add_latency,
            hw.mul_latency,
            hw.plasticity_pairs,
            hw.trace_halving,
            hw.coeff_beats,
            hw.mem_latency,
            hw.start_register,
            hw.add_on_dsp,
            net.dense_input,
            hw.wide_groups,
            cycles.early_update_applies(net, hw),
        )

    def __post_init__(self):
        unknown = sorted(set(self.neurons) - set(config.NEURON_KINDS))
        if unknown:
            raise ValueError(
                f"neurons={list(self.neurons)}: the accelerator builds {sorted(config.NEURON_KINDS)}, not {unknown}"
            )
        if not 1 <= self.layers <= MAX_LAYERS:
            raise ValueError(f"sizes={list(self.sizes)}: the accelerator supports 1 to {MAX_LAYERS} layers")
        rows = max(self.words(l) for l in range(self.layers)) * self.coeff_beats  # the largest write: coefficients
        if max(self.sizes) > 1 << COUNT_BITS or rows > 1 << COUNT_BITS:
            raise ValueError(f"sizes={list(self.sizes)}: a memory would exceed the protocol's 2^{COUNT_BITS} words")

    @property
    def layers(self) -> int:
        return len(self.sizes) - 1

    @property
    def producer_kinds(self) -> tuple:
        """The neuron kind of each group's producer: the input stage's linear walk over
        the inputs, then each layer's neurons."""
        return ("linear", *self.neurons)

    def tiles(self, n: int) -> int:
        return config.tiles(n, self.lanes)

    def words(self, layer: int) -> int:
        return self.tiles(self.sizes[layer + 1]) * self.sizes[layer]

    @property
    def shapes(self) -> tuple:
        return tuple((self.sizes[l], self.sizes[l + 1]) for l in range(self.layers))

    @property
    def psum(self) -> PsumGeometry:
        """The one psum unit, for every layer."""
        return PsumGeometry(
            self.shapes,
            self.lanes,
            self.add_latency,
            self.mul_latency,
            self.mem_latency,
            add_on_dsp=self.add_on_dsp,
            dense=self.dense_input,
            widths=self.group_widths,
        )

    @property
    def group_widths(self) -> tuple:
        """Each layer's psum group width (``fireflyp.cycles.group_width``); empty: the adder's latency."""
        if not self.wide_groups:
            return ()
        return tuple(cycles.wide_group_width(n_in, n_out, self.lanes, self.add_latency) for n_in, n_out in self.shapes)

    @property
    def plasticity(self) -> PlasticityGeometry:
        """The one plasticity engine, for every layer."""
        return PlasticityGeometry(
            self.shapes,
            self.lanes,
            self.add_latency,
            self.mul_latency,
            self.mem_latency,
            pairs=self.plasticity_pairs,
            beats=self.coeff_beats,
            add_on_dsp=self.add_on_dsp,
        )

    @property
    def name(self) -> str:
        kinds = "".join(config.NEURON_KINDS[k].letter for k in self.neurons)
        return (
            f"fireflyp_{'_'.join(map(str, self.sizes))}_{kinds}_p{self.lanes}"
            f"_a{self.add_latency}_m{self.mul_latency}_r{self.plasticity_pairs}{'_h' if self.trace_halving else ''}"
            f"{f'_c{self.coeff_beats}' if self.coeff_beats > 1 else ''}"
            f"{f'_d{self.mem_latency}' if self.mem_latency > 1 else ''}{'_s' if self.start_register else ''}"
            f"{'_dspadd' if self.add_on_dsp else ''}{'_dense' if self.dense_input else ''}"
            f"{'_wide' if self.wide_groups else ''}{'_early' if self.early_update else ''}"
        )


HOST_PORTS = (
    Port("clk", 1, "in"),
    Port("cmd_valid", 1, "in"),
    Port("cmd_ready", 1, "out"),
    Port("cmd_data", 32, "in"),
    Port("rsp_valid", 1, "out"),
    Port("rsp_ready", 1, "in"),
    Port("rsp_data", 32, "out"),
)


def accelerator_design(geo: AcceleratorGeometry) -> Design:
    """The top as a :class:`~fireflyp.hdl.design.Design` (convertible, simulatable)."""
    return Design(
        geo.name, lambda **sig: accelerator(**sig, geo=geo), HOST_PORTS, source_key=hdl_source_key("accelerator", geo)
    )


def lint_waived(warning: str) -> bool:
    """Verilator ``-Wall`` warnings the converted top is allowed to raise, each a
    consequence of building it from general units or of its layout, none a logic problem:

    * ``UNUSEDSIGNAL``: outputs a unit drives that this top does not consume (the
      input stage's V and activation ports, the last layer's event list), address
      bits above a memory's depth on shared address buses, carry bits.
    * ``CASEINCOMPLETE``: MyHDL writes the host port's state machine (the only
      ``case`` in the top) without a ``default``; every state is covered.
    * ``DECLFILENAME``: the hierarchical Verilog (:mod:`.hierarchy`) keeps the modules
      its top instantiates in the top's file, after it.
    """
    return warning.startswith(("%Warning-UNUSEDSIGNAL", "%Warning-CASEINCOMPLETE", "%Warning-DECLFILENAME"))


def _sig(bits: int):
    return Signal(intbv(0)[bits:])


def _flag():
    return Signal(bool(0))


VECTOR_BITS = 16  # per-layer flag vectors, indexed by the scheduler's 4-bit phase


def _vector(bits: list):
    """A 16-bit signal whose bit ``k`` follows ``bits[k]`` (the rest 0)."""
    return ConcatSignal(intbv(0)[VECTOR_BITS - len(bits) :], *reversed(bits))


@block
def accelerator(
    clk, cmd_valid, cmd_ready, cmd_data, rsp_valid, rsp_ready, rsp_data, geo: AcceleratorGeometry, link_reset=None
):
    L, P = geo.layers, geo.lanes
    WIDE = 16 * P
    parts = []

    # --- host port and config registers -------------------------------------------
    h = HostMemory(field_bits=4, addr_bits=COUNT_BITS, wdata_bits=64 * P, rdata_bits=max(WIDE, 32))
    cfg, ctl = ConfigWrite(4, 16), RunControl(COUNT_BITS, 32)
    parts.append(
        host_port(
            clk,
            Stream.of(valid=cmd_valid, ready=cmd_ready, data=cmd_data),
            Stream.of(valid=rsp_valid, ready=rsp_ready, data=rsp_data),
            h,
            cfg,
            ctl,
            P,
            geo.coeff_beats,
            geo.mem_latency,
            link_reset,
        )
    )

    lam, v_th, v_reset, w_max, flags = (_sig(16) for _ in range(5))

    @always(clk.posedge)
    def config_registers():
        if cfg.we:
            if cfg.reg == int(Reg.LAM):
                lam.next = cfg.value
            elif cfg.reg == int(Reg.V_TH):
                v_th.next = cfg.value
            elif cfg.reg == int(Reg.V_RESET):
                v_reset.next = cfg.value
            elif cfg.reg == int(Reg.W_MAX):
                w_max.next = cfg.value
            elif cfg.reg == int(Reg.FLAGS):
                flags.next = cfg.value

    upd_en = Signal(intbv(0)[VECTOR_BITS:])

    @always_comb
    def enables():
        for l in range(L):
            upd_en.next[l] = flags[1] and flags[2 + l]

    clip_en = flags(0)
    parts += [config_registers, enables]

    # --- scheduler ------------------------------------------------------------------
    fresh, fresh_soon = Signal(intbv(0)[VECTOR_BITS:]), Signal(intbv(0)[VECTOR_BITS:])
    input_done, par, first = _flag(), _flag(), _flag()
    neuron_done = [_flag() for _ in range(L)]
    plast_done = [_flag() for _ in range(L)]
    engines = EngineControl(L, fwd_done=_vector(neuron_done), upd_done=_vector(plast_done))
    input_start, psum_start, upd_start = engines.input_start, engines.psum_start, engines.upd_start
    npar = _flag()
    parts.append(_invert(par, npar))
    traces_ready = _flag() if geo.early_update else None  # layer 0's first tile of traces written
    parts.append(
        scheduler(clk, ctl, engines, upd_en, par, first, fresh, fresh_soon, L, geo.start_register, traces_ready)
    )

    # --- neuron groups: producers' ports and the trace memories ------------------------
    sizes = geo.sizes
    prod = [_NeuronPorts(n, geo.tiles(n), P) for n in sizes]  # group g's producer
    packed = []  # group g: (read address, read data) of its packed trace memory
    # group g: the (address, busy, old bank) of each engine reading it
    packed_readers: list[list] = [[] for _ in sizes]
    host_trace = []
    for g, n in enumerate(sizes):
        pr = prod[g]
        nb, tb = address_bits(n), address_bits(geo.tiles(n))
        s_wa, s_ra, s_raw = _sig(nb + 1), _sig(nb + 1), _sig(16)
        parts += [
            _concat2(par, pr.s.waddr, s_wa),
            _bank_read(npar, h.reading, h.raddr, pr.s.raddr, s_ra),
            sdp_ram(
                clk, pr.s.we, s_wa, pr.s.wdata, s_ra, s_raw, 2 << nb, contents=f"traces {g}", latency=geo.mem_latency
            ),
            _mask(first, s_raw, pr.s.rdata),
        ]
        host_trace.append(pr.s.rdata)
        q_ra, q_rdata = _sig(tb + 1), _sig(WIDE)
        produced = input_done if g == 0 else neuron_done[g - 1]  # with the producer's last trace write
        first_tile = traces_ready if g == 1 else None
        parts.append(
            _packed_traces(
                clk, pr.s.we, produced, pr.s.wdata, par, q_ra, q_rdata, g, tb, P, geo.mem_latency, first_tile
            )
        )
        packed.append((q_ra, q_rdata))

    # the input stage: the input memory; its linear walk over the inputs is a neuron unit's
    t0 = geo.tiles(sizes[0])
    in_we = _flag()
    in_waddr = _sig(address_bits(t0))
    pr = prod[0]  # the input stage has no V: pr.v.rdata stays an undriven +0
    parts += [
        _host_write(h.we, h.wkind, h.layer, int(WriteKind.INPUT), 0, h.waddr, in_we, in_waddr),
        sdp_ram(
            clk,
            in_we,
            in_waddr,
            h.wdata(WIDE, 0),
            pr.p.raddr,
            pr.p.rdata,
            t0,
            contents="input",
            latency=geo.mem_latency,
        ),
    ]
    # every producer's neuron walk, in producer order: neuron_units walks them. The input
    # stage reads the input memory, written before the run; a dense input lists every input.
    walks = [_Walk(input_start, input_done, pr, None, geo.producer_kinds[0], geo.dense_input)]

    # --- the plasticity engine, shared by the layers (the schedule runs one update at a time)
    ug = geo.plasticity
    uab = ug.word_bits
    u_start, u_done, u_current = _flag(), _flag(), _sig(4)
    u_layer_bits = [_flag() for _ in range(4)]
    u_layer = ConcatSignal(*reversed(u_layer_bits))
    u_w = RamPort(uab, WIDE)  # the weight word of the layer it updates (routed by u_current)
    c = ReadPort(ug.coeff_addr_bits, ug.coeff_bits)
    c_we, c_waddr = _flag(), _sig(ug.coeff_addr_bits)
    c_wdata = h.wdata if ug.beats == 1 else h.wdata(ug.coeff_bits, 0)  # a row is the payload's low slots
    pre, post = ReadPort(ug.bits(ug.pre_words), WIDE), ReadPort(ug.bits(ug.tiles_of), WIDE)
    upd_busy = [_flag() for _ in range(L)]
    parts += [
        _first_start(upd_start, u_start, u_layer_bits),
        _coeff_write(clk, h.we, h.wkind, h.layer, h.waddr, c_we, c_waddr, ug),
        sdp_ram(
            clk,
            c_we,
            c_waddr,
            c_wdata,
            c.raddr,
            c.rdata,
            ug.coeff_rows,
            contents="coefficients",
            latency=geo.mem_latency,
        ),
        plasticity_unit(clk, u_start, u_layer, u_done, u_current, clip_en, w_max, c, pre, post, u_w, ug),
        select_by(u_current, [packed[g][1] for g in range(L)], pre.rdata),
        select_by(u_current, [packed[g + 1][1] for g in range(L)], post.rdata),
    ]

    # --- the psum unit, shared by the layers (forward passes run one at a time) -------------
    pg = geo.psum
    p_start, p_done, p_current = _flag(), _flag(), _sig(4)
    p_layer_bits = [_flag() for _ in range(4)]
    p_layer = ConcatSignal(*reversed(p_layer_bits))
    p_ev, p_events = ReadPort(pg.event_bits, pg.event_bits + 16), _sig(pg.count_bits)
    p_w, res = ReadPort(pg.row_bits, WIDE), WritePort(pg.tile_bits, WIDE)
    p_written = _sig(pg.tile_bits)  # the pass's tiles written so far: the neuron walk trails them
    forward_start = [input_done] + psum_start[1:]  # a layer's psum pass and its neuron walk start together
    psum_go = forward_start
    if geo.dense_input:
        # ... but for a dense input the pass starts the cycle after the input stage lists its
        # first input, at its trace start: entry e is listed e cycles later, and read e*k later
        # (fireflyp.cycles.dense_pass_delay)
        [input_unit] = [ng for ng, producers in neuron_units(geo) if 0 in producers]
        psum_go = [_flag()] + forward_start[1:]
        parts.append(_delay_line(clk, input_start, psum_go[0], 1 + input_unit.trace_start))
    parts += [
        _first_start(psum_go, p_start, p_layer_bits),
        psum_unit(clk, p_start, p_layer, p_current, p_events, p_ev, p_w, res, p_done, pg, p_written),
    ]
    ev_lists, event_counts = [], []  # per layer, widened to the unit's ports

    # --- the layers -----------------------------------------------------------------------
    host_weights, host_v, pass_weights = [], [], []  # per layer: what the host and update read, the pass
    for l in range(L):
        n_in, n_out = sizes[l], sizes[l + 1]
        src, out = prod[l], prod[l + 1]
        words, ab = geo.words(l), address_bits(geo.words(l))
        tiles, tbits = geo.tiles(n_out), address_bits(geo.tiles(n_out))

        # the event list of this layer's inputs, written by their producer
        ev_raddr, ev_rdata = _sig(len(src.ev.waddr)), _sig(len(src.ev.wdata))
        parts += [
            _low_bits(p_ev.raddr, ev_raddr),
            sdp_ram(
                clk,
                src.ev.we,
                src.ev.waddr,
                src.ev.wdata,
                ev_raddr,
                ev_rdata,
                n_in,
                contents=f"events {l}",
                latency=geo.mem_latency,
            ),
        ]
        ev_lists.append(_widened(ev_rdata, len(p_ev.rdata)))
        event_counts.append(_widened(src.n_events, len(p_events)))

        # weights: one reader at a time (host, plasticity engine or psum unit), or with an
        # early update of layer 0 (which runs while its pass reads) a copy for the pass
        pass_copy = geo.early_update and l == 0
        w_we, w_wa = _flag(), _sig(ab)
        parts += [
            _layer_done(u_done, u_current, l, plast_done[l]),
            _busy(clk, upd_start[l], plast_done[l], upd_busy[l]),
            _layer_write(u_w.we, u_w.waddr, u_current, l, w_we, w_wa),
        ]
        # (name, whether the host and the update read it, whether the psum unit does)
        memories = [(f"weights {l}", True, not pass_copy)] + (
            [(f"weights {l} pass copy", False, True)] if pass_copy else []
        )
        # a fresh layer reads +0: behind an output register that register loads it (no
        # gate between the memory and the readers' selects), else a mask behind the read
        registered = geo.mem_latency == 2
        for contents, engine_reads, pass_reads in memories:
            w_ra, w_raw = _sig(ab), _sig(WIDE)
            w_ok = _flag() if (1 << ab) > words else None  # an address that cannot pass the words needs no guard
            w_eff = w_raw if registered else _sig(WIDE)
            if engine_reads:
                read = _weight_read(
                    h.reading, h.raddr, upd_busy[l], u_w.raddr, p_current, l, p_w.raddr, w_ra, w_ok, words, pass_reads
                )
            else:
                read = _pass_read(p_current, l, p_w.raddr, w_ra, w_ok)
            parts += [
                read,
                sdp_ram(
                    clk,
                    w_we,
                    w_wa,
                    u_w.wdata,
                    w_ra,
                    w_raw,
                    words,
                    contents=contents,
                    latency=geo.mem_latency,
                    read_ok=w_ok,
                    clear=fresh_soon(l) if registered else None,
                ),
            ]
            if not registered:
                parts.append(_mask(fresh(l), w_raw, w_eff))
            if engine_reads:
                host_weights.append(w_eff)
            if pass_reads:
                pass_weights.append(w_eff)

        # the forward engine: the shared psum unit's results, and this layer's neuron walk
        # beside the pass, each tile walked once its sums are written
        r_we, r_wa = _flag(), _sig(tbits)
        parts += [
            _layer_write(res.we, res.waddr, p_current, l, r_we, r_wa),
            sdp_ram(
                clk,
                r_we,
                r_wa,
                res.wdata,
                out.p.raddr,
                out.p.rdata,
                tiles,
                contents=f"psums {l}",
                latency=geo.mem_latency,
            ),
        ]
        if config.NEURON_KINDS[geo.neurons[l]].thresholded:
            v_ra, v_raw = _sig(out.nb), _sig(16)
            parts += [
                _host_or(h.reading, h.raddr, out.v.raddr, v_ra),
                sdp_ram(
                    clk,
                    out.v.we,
                    out.v.waddr,
                    out.v.wdata,
                    v_ra,
                    v_raw,
                    n_out,
                    contents=f"V {l}",
                    latency=geo.mem_latency,
                ),
                _mask(first, v_raw, out.v.rdata),
            ]
        # a linear layer has no V memory: out.v.rdata stays an undriven +0 (a constant wire)
        host_v.append(out.v.rdata)
        walks.append(_Walk(forward_start[l], neuron_done[l], out, p_written, geo.producer_kinds[l + 1]))

        # the plasticity engine reads this layer's traces while it updates it;
        # U_{L-1} (L >= 2) runs in the next timestep: old bank
        old_bank = L >= 2 and l == L - 1
        packed_readers[l].append((pre.raddr, upd_busy[l], old_bank))
        packed_readers[l + 1].append((post.raddr, upd_busy[l], old_bank))

    for ng, producers in neuron_units(geo):
        parts.append(_neuron_walks(clk, [walks[g] for g in producers], lam, v_th, v_reset, ng))
    parts += [
        select_by(u_current, host_weights, u_w.rdata),
        select_by(p_current, pass_weights, p_w.rdata),
        select_by(p_current, ev_lists, p_ev.rdata),
        _pick_by_start(psum_go, event_counts, p_events),
    ]  # sampled with the start

    # packed trace read ports: the layer the plasticity engine updates now
    for g in range(L + 1):
        parts.append(_packed_read(par, npar, packed_readers[g], packed[g][0]))

    # the last layer's outputs, for the host
    out = prod[L]
    act_rdata = _sig(16)
    parts.append(
        sdp_ram(
            clk, out.act.we, out.act.waddr, out.act.wdata, h.raddr(out.nb, 0), act_rdata, sizes[L], contents="outputs"
        )
    )

    # --- host reads ---------------------------------------------------------------------------
    candidates = [(int(ReadKind.WEIGHT), l, host_weights[l]) for l in range(L)]
    candidates += [(int(ReadKind.V), l, host_v[l]) for l in range(L)]
    candidates += [(int(ReadKind.TRACE), g, host_trace[g]) for g in range(L + 1)]
    candidates += [(int(ReadKind.OUTPUT), -1, act_rdata), (int(ReadKind.CYCLES), -1, ctl.cycles)]
    parts.append(_read_mux(h.rkind, h.layer, candidates, h.rdata))
    return parts


class _NeuronPorts:
    """The memories one neuron unit (the producer of a neuron group) reads and writes."""

    def __init__(self, n: int, tiles: int, lanes: int):
        self.n = n
        self.nb = nb = address_bits(n)
        self.p = ReadPort(address_bits(tiles), 16 * lanes)
        self.v, self.s = RamPort(nb, 16), RamPort(nb, 16)
        self.ev, self.act = WritePort(nb, nb + 16), WritePort(nb, 16)
        self.n_events = _sig(n.bit_length())


@dataclasses.dataclass(frozen=True)
class _Walk:
    """One producer's neuron walk, as a neuron unit serves it: its start and done lines,
    its memories, the psum unit's tiles written (``ready``; None where the producer's
    psum words are all there at its start: the input stage), its neuron kind, and whether
    every neuron goes into the event list (a dense input, ``NetworkConfig.dense_input``)."""

    start: object  # each a myhdl Signal (Signal is a factory function, not a type)
    done: object
    ports: _NeuronPorts
    ready: object  # or None
    kind: str
    every_event: bool = False


@block
def _neuron(clk, walk: _Walk, lam, v_th, v_reset, geo: NeuronGeometry):
    pr = walk.ports
    return neuron_unit(
        clk,
        walk.start,
        walk.done,
        lam,
        v_th,
        v_reset,
        pr.p,
        pr.v,
        pr.s,
        pr.ev,
        pr.act,
        pr.n_events,
        geo,
        ready=walk.ready,
        every_event=True if walk.every_event else None,
    )


def neuron_units(geo: AcceleratorGeometry) -> list[tuple[NeuronGeometry, tuple[int, ...]]]:
    """The neuron units the accelerator builds: each one's geometry and the producers it
    walks (0: the input stage, a linear walk over the inputs; ``g``: layer ``g - 1``'s
    neurons). The producers walk one at a time (a layer's walk starts with its psum pass
    and ends after it, and one forward pass runs at a time), so one unit walks them all
    where a LIF unit's trace add starts in the cycle a linear one's would — its output
    then comes no later than the trace's λ·S, as on the board default — and every cycle
    count stays the cycle model's; else one unit per kind."""
    R, K, M, P = geo.mem_latency, geo.add_latency, geo.mul_latency, geo.lanes
    kinds = geo.producer_kinds

    def unit(kind, producers, walks_linear=False):
        n = max(geo.sizes[g] for g in producers)
        return NeuronGeometry(n, P, kind, K, M, geo.trace_halving, R, geo.add_on_dsp, walks_linear), producers

    every = tuple(range(len(kinds)))
    lif = NeuronGeometry(1, P, "lif", K, M, geo.trace_halving, R, geo.add_on_dsp)
    if set(kinds) == {"lif", "linear"} and lif.same_trace_start_as("linear"):
        return [unit("lif", every, walks_linear=True)]
    by_kind = [(kind, tuple(g for g in every if kinds[g] == kind)) for kind in config.NEURON_KINDS]
    return [unit(kind, producers) for kind, producers in by_kind if producers]


@block
def _neuron_walks(clk, served: list, lam, v_th, v_reset, geo: NeuronGeometry):
    """One neuron unit for the walks ``served`` (:class:`_Walk`, see :func:`neuron_units`):
    it latches, with a start, which producer the start came from, that producer's last
    neuron, whether it is linear and whether it lists every neuron, reads that producer's
    memories through a select by that index (its psum word, V and old trace), and writes
    to every served producer's memories with only that one's write enables. A unit with
    one producer sits on that producer's ports, as before the units were shared."""
    if len(served) == 1:
        return _neuron(clk, served[0], lam, v_th, v_reset, geo)
    P = geo.lanes
    shared = _NeuronPorts(geo.n_out, geo.tiles, P)
    start, finished = _flag(), _flag()
    which_bits = [_flag() for _ in range(address_bits(len(served)))]
    which, last, linear_now, every_now = _sig(len(which_bits)), _sig(geo.neuron_bits), _flag(), _flag()
    chosen = which_bits[0] if len(which_bits) == 1 else ConcatSignal(*reversed(which_bits))
    lasts = tuple(w.ports.n - 1 for w in served)
    linear = tuple(int(w.kind == "linear") for w in served)
    every = tuple(int(w.every_event) for w in served)
    readies = [w.ready for w in served]
    ready = _sig(max(len(r) for r in readies if r is not None)) if any(r is not None for r in readies) else None
    parts = [
        select_by(which, [w.ports.p.rdata for w in served], shared.p.rdata),
        _first_start([w.start for w in served], start, which_bits),
        _serving(clk, start, chosen, lasts, linear, every, which, last, linear_now, every_now),
        neuron_unit(
            clk,
            start,
            finished,
            lam,
            v_th,
            v_reset,
            shared.p,
            shared.v,
            shared.s,
            shared.ev,
            shared.act,
            shared.n_events,
            geo,
            last,
            linear_now if geo.walks_linear else None,
            ready,
            every_now if any(every) else None,
        ),
        select_by(which, [w.ports.s.rdata for w in served], shared.s.rdata),
    ]
    if ready is not None:
        parts.append(_ready_of(which, readies, ready))
    with_v = [w.ports.v.rdata for w in served if config.NEURON_KINDS[w.kind].thresholded]
    if len(with_v) == 1:  # a linear producer has no V memory, and its walk ignores V
        parts.append(connect(with_v[0], shared.v.rdata))
    elif with_v:
        parts.append(select_by(which, [w.ports.v.rdata for w in served], shared.v.rdata))
    for k, w in enumerate(served):
        parts += [_layer_done(finished, which, k, w.done), _routed(which, k, shared, w.ports, w.kind)]
    return parts


@block
def _ready_of(which, readies: list, ready):
    """The ready tiles of the producer a shared unit serves: the psum unit's tiles written
    (every producer with a ``ready`` has that one), or all ones for the producer with none,
    the input stage (its inputs are all there when it starts)."""
    [written] = {id(r): r for r in readies if r is not None}.values()
    free = [k for k, r in enumerate(readies) if r is None]
    if not free:
        return connect(written, ready)
    [FREE] = free  # only the input stage reads no psum unit
    ALL = (1 << len(ready)) - 1

    @always_comb
    def pick():
        if which == FREE:
            ready.next = ALL
        else:
            ready.next = written

    return pick


@block
def _serving(clk, start, chosen, lasts: tuple, linear: tuple, every: tuple, which, last, linear_now, every_now):
    """``which``: the producer a shared neuron unit's walk serves, latched with its start
    (``chosen``: the index the start lines encode); ``last``: that producer's last neuron;
    ``linear_now``: whether it is linear; ``every_now``: whether it lists every neuron."""

    @always(clk.posedge)
    def latch():
        if start:
            which.next = chosen
            last.next = lasts[chosen]
            linear_now.next = linear[chosen]
            every_now.next = every[chosen]

    return latch


@block
def _routed(which, k: int, shared: _NeuronPorts, pr: _NeuronPorts, kind: str):
    """Producer ``k``'s memories as the shared unit drives them: the addresses and data
    (the low bits, as the smaller memory sees them), each write enable only while the
    unit serves ``k``, the event count."""
    pb, sb, eb, cb = len(pr.p.raddr), pr.nb, pr.nb + 16, len(pr.n_events)
    with_v = config.NEURON_KINDS[kind].thresholded

    @always_comb
    def route():
        mine = which == k
        pr.p.raddr.next = shared.p.raddr[pb:]
        pr.s.raddr.next = shared.s.raddr[sb:]
        pr.s.we.next = shared.s.we and mine
        pr.s.waddr.next = shared.s.waddr[sb:]
        pr.s.wdata.next = shared.s.wdata
        pr.ev.we.next = shared.ev.we and mine
        pr.ev.waddr.next = shared.ev.waddr[sb:]
        pr.ev.wdata.next = shared.ev.wdata[eb:]
        pr.act.we.next = shared.act.we and mine
        pr.act.waddr.next = shared.act.waddr[sb:]
        pr.act.wdata.next = shared.act.wdata
        pr.n_events.next = shared.n_events[cb:]

    if not with_v:
        return route

    @always_comb
    def route_v():
        pr.v.raddr.next = shared.v.raddr[sb:]
        pr.v.we.next = shared.v.we and which == k
        pr.v.waddr.next = shared.v.waddr[sb:]
        pr.v.wdata.next = shared.v.wdata

    return route, route_v


@block
def _bank_read(npar, h_reading, h_raddr, raddr, q):
    """The old-trace bank (``not par``, which is also the newest for the host)."""
    nb = len(raddr)

    @always_comb
    def select():
        if h_reading:
            q.next = concat(npar, h_raddr[nb:])
        else:
            q.next = concat(npar, raddr)

    return select


@block
def _host_or(h_reading, h_raddr, raddr, q):
    nb = len(q)

    @always_comb
    def select():
        if h_reading:
            q.next = h_raddr[nb:]
        else:
            q.next = raddr

    return select


@block
def _weight_read(
    h_reading, h_raddr, upd_busy, u_raddr, psum_layer, layer: int, psum_raddr, q, ok, words: int, pass_reads: bool
):
    """Layer ``layer``'s weight read address ``q`` (the host's, the update engine's, else
    the psum unit's where ``pass_reads``; without, the pass reads a copy: :func:`_pass_read`)
    and its read enable ``ok``: no read where the address is past the
    layer's words (the host's shared address, the update engine's in the first cycles of
    a run), so the memory keeps its last word. The psum unit's address is in range while
    it runs this layer (``psum_layer``), so ``ok`` needs no compare behind its address
    adder. ``ok`` is None where the address cannot pass the words: the RAM reads always."""
    ab = len(q)
    host, engine = Signal(intbv(0)[ab:]), Signal(intbv(0)[ab:])  # the shared addresses, cut to this layer's

    @always_comb
    def cut():
        host.next = h_raddr[ab:]
        engine.next = u_raddr[ab:]  # the shared engine's address is as wide as its largest layer's

    @always_comb
    def select():
        if h_reading:
            q.next = host
        elif upd_busy:
            q.next = engine
        else:
            q.next = psum_raddr[ab:]

    @always_comb
    def select_two():
        if h_reading:
            q.next = host
        else:
            q.next = engine

    parts = [cut, select if pass_reads else select_two]
    if ok is not None:

        @always_comb
        def enable():
            if h_reading:
                ok.next = host < words
            elif upd_busy:
                ok.next = engine < words  # early in a run the engine's delayed address is the last run's
            else:
                ok.next = psum_layer == layer

        @always_comb
        def enable_two():
            if h_reading:
                ok.next = host < words
            else:
                ok.next = upd_busy and engine < words

        parts.append(enable if pass_reads else enable_two)
    return parts


@block
def _pass_read(psum_layer, layer: int, psum_raddr, q, ok):
    """The read address of the copy of layer ``layer``'s weights that only the psum unit
    reads (``HardwareConfig.early_update``), and its read enable: while the pass runs
    this layer."""
    ab = len(q)

    @always_comb
    def select():
        q.next = psum_raddr[ab:]

    if ok is None:
        return select

    @always_comb
    def enable():
        ok.next = psum_layer == layer

    return select, enable


@block
def _host_write(h_we, h_wkind, h_layer, kind: int, layer: int, h_waddr, we, waddr):
    ab = len(waddr)

    @always_comb
    def decode():
        we.next = h_we and h_wkind == kind and h_layer == layer
        waddr.next = h_waddr[ab:]

    return decode


@block
def _coeff_write(clk, h_we, h_wkind, h_layer, h_waddr, we, waddr, geo: PlasticityGeometry):
    """Host writes of layer ``h_layer``'s coefficient row ``h_waddr`` into the one
    coefficient memory, at the layer's base (``beats`` rows per weight word). The base is registered from
    ``h_layer``, which the host port sets at a command's header, cycles before the
    first word is written."""
    BASE = tuple(geo.coeff_base(l) * geo.beats if l < geo.layers else 0 for l in range(1 << 4))
    base = Signal(intbv(0)[len(waddr) :])
    cb = len(waddr)

    @always(clk.posedge)
    def layer_base():
        base.next = BASE[h_layer]

    @always_comb
    def decode():
        total = intbv(0)[cb + 1 :]
        total[:] = base + h_waddr[cb:]
        we.next = h_we and h_wkind == int(WriteKind.COEFF) and h_layer < geo.layers
        waddr.next = total[cb:]

    return layer_base, decode


@block
def _packed_read(par, npar, readers, q):
    """Read address of a packed trace memory: ``readers`` is one or two
    ``(addr, busy, old_bank)``; the first busy one wins."""
    tb = len(q) - 1
    (a0, b0, old0), (a1, _, old1) = readers[0], readers[-1]  # the second one's busy: implied
    bank0, bank1 = (npar if old0 else par), (npar if old1 else par)

    @always_comb
    def select():
        if b0:
            q.next = concat(bank0, a0[tb:])
        else:
            q.next = concat(bank1, a1[tb:])

    return select


@block
def _packed_traces(
    clk, we, last, wdata, par, raddr, rdata, group: int, tile_bits: int, lanes: int, latency: int, first_tile=None
):
    """The lane-packed copy of group ``group``'s traces, written as they stream out
    (one per cycle, ascending from index 0; ``last`` with the stream's last write, the
    producer's ``done``) into bank ``par``: one memory per lane, each written in the
    cycle its lane's trace comes (a lane-granular write enable), read together as one
    ``16*P``-bit word (``raddr`` = bank, tile). No word is assembled in holding
    registers first, and a lane past the group's last neuron keeps +0. The lane and
    tile come from counters the last write resets, not from the write address, so no
    address compare sits between the producer's delay line and the write enables.
    ``first_tile`` (out, optional): high in the cycle the first tile's last trace is
    written (its lane ``P - 1``, or the group's last neuron where it has fewer)."""
    P, lb = lanes, address_bits(lanes)
    lane, tile = Signal(intbv(0)[lb:]), Signal(intbv(0)[tile_bits:])
    waddr = Signal(intbv(0)[tile_bits + 1 :])
    words = [Signal(intbv(0)[16:]) for _ in range(P)]

    @always(clk.posedge)
    def advance():
        if we:
            if last:
                lane.next = 0
                tile.next = 0
            elif lane == P - 1:
                lane.next = 0
                tile.next = tile + 1
            else:
                lane.next = lane + 1

    parts = [_concat2(par, tile, waddr), advance]
    if first_tile is not None:

        @always_comb
        def first_written():
            first_tile.next = we and tile == 0 and (lane == P - 1 or last)

        parts.append(first_written)
    for p in range(P):  # plain loop: MyHDL wants sub-blocks created in the block's own frame
        lane_we = Signal(bool(0))
        parts += [
            _lane_write(we, lane, lane_we, p),
            sdp_ram(
                clk,
                lane_we,
                waddr,
                wdata,
                raddr,
                words[p],
                2 << tile_bits,
                contents=f"packed traces {group} lane {p}",
                latency=latency,
            ),
        ]
    parts.append(connect(ConcatSignal(*reversed(words)), rdata) if P > 1 else connect(words[0], rdata))
    return parts


@block
def _lane_write(we, lane, lane_we, p: int):
    @always_comb
    def enable():
        lane_we.next = we and lane == p

    return enable


@block
def _read_mux(kind, layer, candidates, out):
    """``out`` = the candidate ``(kind, layer, signal)`` that matches (``layer`` -1:
    any), zero-extended; +0 when none does."""
    previous = Signal(intbv(0)[len(out) :])  # undriven: the constant +0 that ends the chain
    links = []
    for k, (want_kind, want_layer, value) in enumerate(candidates):  # a chain of 2-way muxes
        link = Signal(intbv(0)[len(out) :])
        links.append(_read_link(kind, layer, want_kind, want_layer, value, previous, link))
        previous = link
    links.append(connect(previous, out))
    return links


@block
def _read_link(kind, layer, want_kind: int, want_layer: int, value, previous, out):
    any_layer = want_layer < 0
    wanted = max(want_layer, 0)
    pad = len(out) - len(value)
    wide = value
    parts = []
    if pad > 0:
        wide = Signal(intbv(0)[len(out) :])
        parts.append(_zero_extend(value, wide))

    @always_comb
    def pick():
        if kind == want_kind and (any_layer or layer == wanted):
            out.next = wide
        else:
            out.next = previous

    return parts + [pick]
