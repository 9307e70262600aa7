"""The host stream port: 32-bit command and response streams with valid/ready
handshakes (a word moves in a cycle where both are high), decoded into memory
writes and reads, config register writes, runs and drains (docs/protocol.md).

A run is answered when its outputs exist, while the update beside its last forward
pass still runs (the scheduler's ``busy``). Writing the input and reading the outputs
go ahead meanwhile (no engine touches those memories then); every other command
waits until the engines are done, so the host never sees or changes state an engine
is working on, and the cycle counter it reads is a run's whole. Commands that must
see the state after a pending last-layer update (reading weights, writing
coefficients or config) then ask the scheduler to drain it.

``link_reset`` (the board's: the MMCM not locked, or a BREAK on the UART line) puts
the port into a protocol ``RESET`` whatever it was doing: a command cut short by a
framing slip no longer waits for payload that will never come. The reset is issued
once the line is released and the engines are done, like any ``RESET``.
"""

from __future__ import annotations

from myhdl import Signal, always, always_comb, block, concat, enum, intbv

from .ports import ConfigWrite, HostMemory, RunControl, Stream
from .protocol import COUNT_BITS, KIND_FIELD, LAYER_FIELD, OP_FIELD, VALUE_BITS, Op, ReadKind, WriteKind, words_per_item
from .hierarchy import component

STATE = enum(
    "IDLE",
    "DECODE",
    "ADDR",
    "MEMWAIT",
    "WDATA",
    "CFG",
    "RISSUE",
    "RWAIT",
    "RSEND",
    "RUNWAIT",
    "DRAINWAIT",
    "LATCH",
    "SEND1",
)


@component("others")
def host_port(
    clk,
    cmd: Stream,
    rsp: Stream,
    h: HostMemory,
    cfg: ConfigWrite,
    ctl: RunControl,
    lanes: int,
    coeff_beats: int = 1,
    read_latency: int = 1,
    link_reset=None,
):
    """``cmd``, ``rsp``: the 32-bit command and response streams; ``h``: the host's
    side of the memories (``h.wdata`` holds ``2*lanes`` words, written one cycle
    after its last payload word; ``h.reading`` switches the read ports to
    ``h.raddr``, whose data ``h.rdata`` comes ``read_latency`` cycles later: the
    slowest memory's, the others hold their word meanwhile); ``cfg``: a register
    write; ``ctl``: ``reset_req``, ``run_req`` (with ``run_steps``) and ``drain_req``
    pulses to the scheduler, which answers ``done``; ``coeff_beats``: a coefficient
    item is ``ceil(2*lanes / coeff_beats)`` stream words; ``link_reset`` (in, synchronous;
    None: never) restarts the port with a ``RESET``."""
    # the side of each interface this unit drives (no locals: MyHDL names signals after the block's locals)
    cmd.take("sink", "host_port")
    rsp.take("source", "host_port")
    h.take("host", "host_port")
    cfg.take("writer", "host_port")
    ctl.take("host", "host_port")
    if link_reset is None:
        link_reset = Signal(bool(0))  # undriven: a constant
    slots = 2 * lanes
    COEFF_WORDS, LANE_WORDS = words_per_item("coeff", lanes, coeff_beats), words_per_item("input", lanes)
    # header fields (protocol.py), as constants the converter inlines
    OP_HI, OP_LO = OP_FIELD
    KIND_HI, KIND_LO = KIND_FIELD
    LAYER_HI, LAYER_LO = LAYER_FIELD
    WKIND_HI = KIND_LO + len(h.wkind)  # the write kinds need fewer bits than the field
    state, after = Signal(STATE.IDLE), Signal(STATE.IDLE)
    op = Signal(intbv(0)[4:])
    count, addr = Signal(intbv(0)[COUNT_BITS:]), Signal(intbv(0)[COUNT_BITS:])
    per_word, word = Signal(intbv(0)[8:]), Signal(intbv(0)[8:])  # stream words per memory word, and which
    rbuf = Signal(intbv(0)[32 * slots :])
    wide_in = [Signal(intbv(0)[32:]) for _ in range(slots)]
    RBUF_PAD = len(rbuf) - len(h.rdata)
    waited = Signal(intbv(0, min=0, max=max(read_latency, 2)))  # cycles in RISSUE
    reply = Signal(intbv(0)[len(ctl.cycles) :])  # a run's or drain's answer: the counter, latched
    # memory commands that need the engines done first (all but the input's write and
    # the outputs' read), and those of them that need a pending update drained as well
    waits, drains = Signal(bool(0)), Signal(bool(0))

    @always_comb
    def memory_command():
        if op == int(Op.WRITE):
            waits.next = h.wkind == int(WriteKind.COEFF)
            drains.next = h.wkind == int(WriteKind.COEFF)
        else:
            waits.next = h.rkind != int(ReadKind.OUTPUT)
            drains.next = h.rkind == int(ReadKind.WEIGHT)

    @always_comb
    def handshake():
        cmd.ready.next = state == STATE.IDLE or state == STATE.ADDR or state == STATE.WDATA
        rsp.valid.next = state == STATE.RSEND or state == STATE.SEND1
        if state == STATE.SEND1:
            rsp.data.next = reply
        else:
            rsp.data.next = rbuf[32:0]
        # the read ports switch to the host only for state reads: the outputs' memory is the
        # host's alone, and an output read may overlap the engines' last update
        h.reading.next = (state == STATE.RISSUE or state == STATE.RWAIT or state == STATE.RSEND) and h.rkind != int(
            ReadKind.OUTPUT
        )
        h.raddr.next = addr
        cfg.we.next = state == STATE.CFG

    @always(clk.posedge)
    def fsm():
        ctl.reset_req.next = 0
        ctl.run_req.next = 0
        ctl.drain_req.next = 0
        h.we.next = 0
        if link_reset:  # DECODE answers it when released: a RESET, once the engines are done
            op.next = int(Op.RESET)
            word.next = 0
            waited.next = 0
            state.next = STATE.DECODE
        elif state == STATE.IDLE:
            if cmd.valid:
                op.next = cmd.data[OP_HI:OP_LO]
                h.wkind.next = cmd.data[WKIND_HI:KIND_LO]
                h.rkind.next = cmd.data[KIND_HI:KIND_LO]
                h.layer.next = cmd.data[LAYER_HI:LAYER_LO]
                count.next = cmd.data[COUNT_BITS:]
                ctl.run_steps.next = cmd.data[COUNT_BITS:]
                cfg.reg.next = cmd.data[KIND_HI:KIND_LO]
                cfg.value.next = cmd.data[VALUE_BITS:]
                word.next = 0
                state.next = STATE.DECODE
        elif state == STATE.DECODE:  # the header, from its registers; control commands wait for the engines
            if op == int(Op.WRITE) or op == int(Op.READ):
                state.next = STATE.ADDR
            elif ctl.busy:
                state.next = STATE.DECODE
            elif op == int(Op.RESET):
                ctl.reset_req.next = 1
                state.next = STATE.IDLE
            elif op == int(Op.CONFIG):
                if ctl.pending:
                    ctl.drain_req.next = 1
                    after.next = STATE.CFG
                    state.next = STATE.DRAINWAIT
                else:
                    state.next = STATE.CFG
            elif op == int(Op.RUN):
                if count == 0:
                    state.next = STATE.LATCH
                else:
                    ctl.run_req.next = 1
                    state.next = STATE.RUNWAIT
            elif op == int(Op.DRAIN):
                if ctl.pending:
                    ctl.drain_req.next = 1
                    state.next = STATE.RUNWAIT
                else:
                    state.next = STATE.LATCH
            else:
                state.next = STATE.IDLE
        elif state == STATE.ADDR:
            if cmd.valid:
                addr.next = cmd.data[COUNT_BITS:]
                if op == int(Op.WRITE):
                    if h.wkind == int(WriteKind.COEFF):
                        per_word.next = COEFF_WORDS
                    else:
                        per_word.next = LANE_WORDS
                    after.next = STATE.WDATA
                    if count == 0:
                        state.next = STATE.IDLE
                    elif waits:
                        state.next = STATE.MEMWAIT
                    else:
                        state.next = STATE.WDATA
                else:
                    if h.rkind == int(ReadKind.WEIGHT):
                        per_word.next = LANE_WORDS
                    else:
                        per_word.next = 1
                    after.next = STATE.RISSUE
                    if count == 0:
                        state.next = STATE.IDLE
                    elif waits:
                        state.next = STATE.MEMWAIT
                    else:
                        state.next = STATE.RISSUE
        elif state == STATE.MEMWAIT:  # until the engines are done, then drain if the command needs it
            if not ctl.busy:
                if drains and ctl.pending:
                    ctl.drain_req.next = 1
                    state.next = STATE.DRAINWAIT
                else:
                    state.next = after
        elif state == STATE.WDATA:
            if cmd.valid:
                if word == per_word - 1:
                    word.next = 0
                    h.we.next = 1
                    h.waddr.next = addr
                    addr.next = addr + 1
                    count.next = count - 1
                    if count == 1:
                        state.next = STATE.IDLE
                else:
                    word.next = word + 1
        elif state == STATE.CFG:
            state.next = STATE.IDLE
        elif state == STATE.RISSUE:
            if waited == read_latency - 1:
                waited.next = 0
                state.next = STATE.RWAIT
            else:
                waited.next = waited + 1
        elif state == STATE.RWAIT:
            rbuf.next = concat(intbv(0)[RBUF_PAD:], h.rdata)
            word.next = 0
            state.next = STATE.RSEND
        elif state == STATE.RSEND:
            if rsp.ready:
                rbuf.next = concat(intbv(0)[32:], rbuf[len(rbuf) : 32])
                if word == per_word - 1:
                    addr.next = addr + 1
                    count.next = count - 1
                    if count == 1:
                        state.next = STATE.IDLE
                    else:
                        state.next = STATE.RISSUE
                else:
                    word.next = word + 1
        elif state == STATE.RUNWAIT:
            if ctl.done:
                state.next = STATE.LATCH
        elif state == STATE.LATCH:  # the counter as the answer left it: it may count on behind it
            reply.next = ctl.cycles
            state.next = STATE.SEND1
        elif state == STATE.DRAINWAIT:
            if ctl.done:
                state.next = after
        elif state == STATE.SEND1:
            if rsp.ready:
                state.next = STATE.IDLE

    # payload word k of a memory word lands in slot k
    parts = [handshake, memory_command, fsm]
    for k in range(slots):  # plain loop: MyHDL wants sub-blocks created in the block's own frame
        parts.append(_slot(clk, cmd.valid, state, word, k, cmd.data, wide_in[k]))
    parts.append(_join(wide_in, h.wdata))
    return parts


@block
def _slot(clk, cmd_valid, state, word, k: int, cmd_data, q):
    @always(clk.posedge)
    def load():
        if state == STATE.WDATA and cmd_valid and word == k:
            q.next = cmd_data

    return load


@block
def _join(words, wide):
    """``wide`` = the slots side by side, slot 0 in the low bits (truncated)."""
    from myhdl import ConcatSignal

    joined = ConcatSignal(*reversed(words)) if len(words) > 1 else words[0]

    @always_comb
    def cut():
        wide.next = joined[len(wide) :]

    return cut
