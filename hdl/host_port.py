"""The host stream port: 32-bit command and response streams with valid/ready
handshakes (a word moves in a cycle where both are high), decoded into memory
writes and reads, config register writes, runs and drains (docs/protocol.md).

Only commands that must see the state after a pending last-layer update (reading
weights, writing coefficients or config) first ask the scheduler to drain it.
"""

from __future__ import annotations

from myhdl import Signal, always, always_comb, block, concat, enum, intbv

from .protocol import (COUNT_BITS, KIND_FIELD, LAYER_FIELD, OP_FIELD, VALUE_BITS, Op, ReadKind, WriteKind,
                       words_per_item)

STATE = enum("IDLE", "ADDR", "WDATA", "CFG", "RISSUE", "RWAIT", "RSEND", "RUNWAIT", "DRAINWAIT", "SEND1")


@block
def host_port(clk, cmd_valid, cmd_ready, cmd_data, rsp_valid, rsp_ready, rsp_data,
              h_we, h_wkind, h_layer, h_waddr, h_wdata, h_reading, h_rkind, h_raddr, h_rdata,
              cfg_we, cfg_reg, cfg_val, reset_req, run_req, drain_req, run_steps, sched_done, pending, cycles,
              lanes: int, coeff_beats: int = 1):
    """``h_*``: the host's side of the memories (``h_wdata`` holds ``2*lanes`` words,
    written one cycle after its last payload word; ``h_reading`` switches the read
    ports to ``h_raddr``, whose data ``h_rdata`` comes one cycle later);
    ``cfg_*``: a register write; ``reset_req``, ``run_req`` (with ``run_steps``),
    ``drain_req``: pulses to the scheduler, which answers ``sched_done``;
    ``coeff_beats``: a coefficient item is ``ceil(2*lanes / coeff_beats)`` stream words."""
    slots = 2 * lanes
    COEFF_WORDS, LANE_WORDS = words_per_item("coeff", lanes, coeff_beats), words_per_item("input", lanes)
    # header fields (protocol.py), as constants the converter inlines
    OP_HI, OP_LO = OP_FIELD
    KIND_HI, KIND_LO = KIND_FIELD
    LAYER_HI, LAYER_LO = LAYER_FIELD
    WKIND_HI = KIND_LO + len(h_wkind)          # the write kinds need fewer bits than the field
    state, after = Signal(STATE.IDLE), Signal(STATE.IDLE)
    op = Signal(intbv(0)[4:])
    count, addr = Signal(intbv(0)[COUNT_BITS:]), Signal(intbv(0)[COUNT_BITS:])
    per_word, word = Signal(intbv(0)[8:]), Signal(intbv(0)[8:])   # stream words per memory word, and which
    rbuf = Signal(intbv(0)[32 * slots:])
    wide_in = [Signal(intbv(0)[32:]) for _ in range(slots)]

    @always_comb
    def handshake():
        cmd_ready.next = state == STATE.IDLE or state == STATE.ADDR or state == STATE.WDATA
        rsp_valid.next = state == STATE.RSEND or state == STATE.SEND1
        if state == STATE.SEND1:
            rsp_data.next = cycles
        else:
            rsp_data.next = rbuf[32:0]
        h_reading.next = state == STATE.RISSUE or state == STATE.RWAIT or state == STATE.RSEND
        h_raddr.next = addr
        cfg_we.next = state == STATE.CFG

    @always(clk.posedge)
    def fsm():
        reset_req.next = 0
        run_req.next = 0
        drain_req.next = 0
        h_we.next = 0
        if state == STATE.IDLE:
            if cmd_valid:
                op.next = cmd_data[OP_HI:OP_LO]
                h_wkind.next = cmd_data[WKIND_HI:KIND_LO]
                h_rkind.next = cmd_data[KIND_HI:KIND_LO]
                h_layer.next = cmd_data[LAYER_HI:LAYER_LO]
                count.next = cmd_data[COUNT_BITS:]
                run_steps.next = cmd_data[COUNT_BITS:]
                cfg_reg.next = cmd_data[KIND_HI:KIND_LO]
                cfg_val.next = cmd_data[VALUE_BITS:]
                word.next = 0
                if cmd_data[OP_HI:OP_LO] == int(Op.RESET):
                    reset_req.next = 1
                elif cmd_data[OP_HI:OP_LO] == int(Op.CONFIG):
                    if pending:
                        drain_req.next = 1
                        after.next = STATE.CFG
                        state.next = STATE.DRAINWAIT
                    else:
                        state.next = STATE.CFG
                elif cmd_data[OP_HI:OP_LO] == int(Op.WRITE) or cmd_data[OP_HI:OP_LO] == int(Op.READ):
                    state.next = STATE.ADDR
                elif cmd_data[OP_HI:OP_LO] == int(Op.RUN):
                    if cmd_data[COUNT_BITS:] == 0:
                        state.next = STATE.SEND1
                    else:
                        run_req.next = 1
                        state.next = STATE.RUNWAIT
                elif cmd_data[OP_HI:OP_LO] == int(Op.DRAIN):
                    if pending:
                        drain_req.next = 1
                        state.next = STATE.RUNWAIT
                    else:
                        state.next = STATE.SEND1
        elif state == STATE.ADDR:
            if cmd_valid:
                addr.next = cmd_data[COUNT_BITS:]
                if op == int(Op.WRITE):
                    if h_wkind == int(WriteKind.COEFF):
                        per_word.next = COEFF_WORDS
                    else:
                        per_word.next = LANE_WORDS
                    if count == 0:
                        state.next = STATE.IDLE
                    elif h_wkind == int(WriteKind.COEFF) and pending:
                        drain_req.next = 1
                        after.next = STATE.WDATA
                        state.next = STATE.DRAINWAIT
                    else:
                        state.next = STATE.WDATA
                else:
                    if h_rkind == int(ReadKind.WEIGHT):
                        per_word.next = LANE_WORDS
                    else:
                        per_word.next = 1
                    if count == 0:
                        state.next = STATE.IDLE
                    elif h_rkind == int(ReadKind.WEIGHT) and pending:
                        drain_req.next = 1
                        after.next = STATE.RISSUE
                        state.next = STATE.DRAINWAIT
                    else:
                        state.next = STATE.RISSUE
        elif state == STATE.WDATA:
            if cmd_valid:
                if word == per_word - 1:
                    word.next = 0
                    h_we.next = 1
                    h_waddr.next = addr
                    addr.next = addr + 1
                    count.next = count - 1
                    if count == 1:
                        state.next = STATE.IDLE
                else:
                    word.next = word + 1
        elif state == STATE.CFG:
            state.next = STATE.IDLE
        elif state == STATE.RISSUE:
            state.next = STATE.RWAIT
        elif state == STATE.RWAIT:
            rbuf.next = concat(intbv(0)[len(rbuf) - len(h_rdata):], h_rdata)
            word.next = 0
            state.next = STATE.RSEND
        elif state == STATE.RSEND:
            if rsp_ready:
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
            if sched_done:
                state.next = STATE.SEND1
        elif state == STATE.DRAINWAIT:
            if sched_done:
                state.next = after
        elif state == STATE.SEND1:
            if rsp_ready:
                state.next = STATE.IDLE

    # payload word k of a memory word lands in slot k
    parts = [handshake, fsm]
    for k in range(slots):  # plain loop: MyHDL wants sub-blocks created in the block's own frame
        parts.append(_slot(clk, cmd_valid, state, word, k, cmd_data, wide_in[k]))
    parts.append(_join(wide_in, h_wdata))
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
