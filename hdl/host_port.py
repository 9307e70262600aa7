"""The host stream port: 32-bit command and response streams with valid/ready
handshakes (a word moves in a cycle where both are high), decoded into memory
writes and reads, config register writes, runs and drains (docs/protocol.md).

Only commands that must see the state after a pending last-layer update (reading
weights, writing coefficients or config) first ask the scheduler to drain it.
"""

from __future__ import annotations

from myhdl import Signal, always, always_comb, block, concat, enum, intbv

from .ports import ConfigWrite, HostMemory, RunControl, Stream
from .protocol import (COUNT_BITS, KIND_FIELD, LAYER_FIELD, OP_FIELD, VALUE_BITS, Op, ReadKind, WriteKind,
                       words_per_item)

STATE = enum("IDLE", "ADDR", "WDATA", "CFG", "RISSUE", "RWAIT", "RSEND", "RUNWAIT", "DRAINWAIT", "SEND1")


@block
def host_port(clk, cmd: Stream, rsp: Stream, h: HostMemory, cfg: ConfigWrite, ctl: RunControl, lanes: int,
              coeff_beats: int = 1, read_latency: int = 1):
    """``cmd``, ``rsp``: the 32-bit command and response streams; ``h``: the host's
    side of the memories (``h.wdata`` holds ``2*lanes`` words, written one cycle
    after its last payload word; ``h.reading`` switches the read ports to
    ``h.raddr``, whose data ``h.rdata`` comes ``read_latency`` cycles later: the
    slowest memory's, the others hold their word meanwhile); ``cfg``: a register
    write; ``ctl``: ``reset_req``, ``run_req`` (with ``run_steps``) and ``drain_req``
    pulses to the scheduler, which answers ``done``; ``coeff_beats``: a coefficient
    item is ``ceil(2*lanes / coeff_beats)`` stream words."""
    slots = 2 * lanes
    COEFF_WORDS, LANE_WORDS = words_per_item("coeff", lanes, coeff_beats), words_per_item("input", lanes)
    # header fields (protocol.py), as constants the converter inlines
    OP_HI, OP_LO = OP_FIELD
    KIND_HI, KIND_LO = KIND_FIELD
    LAYER_HI, LAYER_LO = LAYER_FIELD
    WKIND_HI = KIND_LO + len(h.wkind)          # the write kinds need fewer bits than the field
    state, after = Signal(STATE.IDLE), Signal(STATE.IDLE)
    op = Signal(intbv(0)[4:])
    count, addr = Signal(intbv(0)[COUNT_BITS:]), Signal(intbv(0)[COUNT_BITS:])
    per_word, word = Signal(intbv(0)[8:]), Signal(intbv(0)[8:])   # stream words per memory word, and which
    rbuf = Signal(intbv(0)[32 * slots:])
    wide_in = [Signal(intbv(0)[32:]) for _ in range(slots)]
    RBUF_PAD = len(rbuf) - len(h.rdata)
    waited = Signal(intbv(0, min=0, max=max(read_latency, 2)))   # cycles in RISSUE

    @always_comb
    def handshake():
        cmd.ready.next = state == STATE.IDLE or state == STATE.ADDR or state == STATE.WDATA
        rsp.valid.next = state == STATE.RSEND or state == STATE.SEND1
        if state == STATE.SEND1:
            rsp.data.next = ctl.cycles
        else:
            rsp.data.next = rbuf[32:0]
        h.reading.next = state == STATE.RISSUE or state == STATE.RWAIT or state == STATE.RSEND
        h.raddr.next = addr
        cfg.we.next = state == STATE.CFG

    @always(clk.posedge)
    def fsm():
        ctl.reset_req.next = 0
        ctl.run_req.next = 0
        ctl.drain_req.next = 0
        h.we.next = 0
        if state == STATE.IDLE:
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
                if cmd.data[OP_HI:OP_LO] == int(Op.RESET):
                    ctl.reset_req.next = 1
                elif cmd.data[OP_HI:OP_LO] == int(Op.CONFIG):
                    if ctl.pending:
                        ctl.drain_req.next = 1
                        after.next = STATE.CFG
                        state.next = STATE.DRAINWAIT
                    else:
                        state.next = STATE.CFG
                elif cmd.data[OP_HI:OP_LO] == int(Op.WRITE) or cmd.data[OP_HI:OP_LO] == int(Op.READ):
                    state.next = STATE.ADDR
                elif cmd.data[OP_HI:OP_LO] == int(Op.RUN):
                    if cmd.data[COUNT_BITS:] == 0:
                        state.next = STATE.SEND1
                    else:
                        ctl.run_req.next = 1
                        state.next = STATE.RUNWAIT
                elif cmd.data[OP_HI:OP_LO] == int(Op.DRAIN):
                    if ctl.pending:
                        ctl.drain_req.next = 1
                        state.next = STATE.RUNWAIT
                    else:
                        state.next = STATE.SEND1
        elif state == STATE.ADDR:
            if cmd.valid:
                addr.next = cmd.data[COUNT_BITS:]
                if op == int(Op.WRITE):
                    if h.wkind == int(WriteKind.COEFF):
                        per_word.next = COEFF_WORDS
                    else:
                        per_word.next = LANE_WORDS
                    if count == 0:
                        state.next = STATE.IDLE
                    elif h.wkind == int(WriteKind.COEFF) and ctl.pending:
                        ctl.drain_req.next = 1
                        after.next = STATE.WDATA
                        state.next = STATE.DRAINWAIT
                    else:
                        state.next = STATE.WDATA
                else:
                    if h.rkind == int(ReadKind.WEIGHT):
                        per_word.next = LANE_WORDS
                    else:
                        per_word.next = 1
                    if count == 0:
                        state.next = STATE.IDLE
                    elif h.rkind == int(ReadKind.WEIGHT) and ctl.pending:
                        ctl.drain_req.next = 1
                        after.next = STATE.RISSUE
                        state.next = STATE.DRAINWAIT
                    else:
                        state.next = STATE.RISSUE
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
                rbuf.next = concat(intbv(0)[32:], rbuf[len(rbuf):32])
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
                state.next = STATE.SEND1
        elif state == STATE.DRAINWAIT:
            if ctl.done:
                state.next = after
        elif state == STATE.SEND1:
            if rsp.ready:
                state.next = STATE.IDLE

    # payload word k of a memory word lands in slot k
    parts = [handshake, fsm]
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
        wide.next = joined[len(wide):]

    return cut
