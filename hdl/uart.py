"""UART (8N1) and the bridge from its bytes to the host stream port's words.

Bytes are little-endian parts of the 32-bit protocol words (docs/protocol.md):
four received bytes make one command word, each response word leaves as four
bytes. UART has no flow control here (the Cmod A7's USB UART wires RX and TX
only): one complete command word waits in a holding register while the next
four bytes arrive, which covers every command that does not answer; a host sends
the next command only after the answer of a ``RUN``, ``DRAIN`` or ``READ``. A
word completed while the previous one still waits sets the sticky ``overrun``.

A lost or extra byte shifts every later word (a framing slip) and a command cut
short leaves the host port waiting for payload, so no command can repair either. A
BREAK can: the line held low for :data:`BREAK_BITS` bit times or more, which no 8N1
frame does (a 0x00 byte is low for 9). While the line is in a break, and while the
board holds ``reset`` (the MMCM not locked), the bridge and its receiver are cleared
and ``link_reset`` is high, which the host port takes as a protocol ``RESET``
(``hdl/host_port.py``); bytes resume after the line has gone back high.
"""

from __future__ import annotations

from myhdl import Signal, always, always_comb, block, concat, enum, intbv

from .ports import Stream

BREAK_BITS = 20  # two frames' time: a break, never a byte (pyserial's send_break gives 0.25 s)


@block
def uart_rx(clk, rx, data, valid, line_break, clear, clks_per_bit: int):
    """``valid`` pulses for one cycle with each received byte in ``data``; ``line_break``
    (out) is high from the :data:`BREAK_BITS`-th bit time the line has been low until it
    is high again; ``clear`` (in) returns the receiver to waiting for a start bit."""
    RX = enum("IDLE", "START", "BITS", "STOP")
    state = Signal(RX.IDLE)
    meta, sync = Signal(bool(1)), Signal(bool(1))  # two-flop synchroniser of the pin
    count = Signal(intbv(0, min=0, max=clks_per_bit + 1))
    index = Signal(intbv(0)[3:])
    shift = Signal(intbv(0)[8:])
    HALF = clks_per_bit // 2
    BREAK_CYCLES = BREAK_BITS * clks_per_bit
    low = Signal(intbv(0, min=0, max=BREAK_CYCLES + 1))  # cycles the line has been low, up to a break

    @always(clk.posedge)
    def detect_break():
        if sync:
            low.next = 0
            line_break.next = 0
        elif low == BREAK_CYCLES - 1:
            low.next = BREAK_CYCLES
            line_break.next = 1
        elif low != BREAK_CYCLES:
            low.next = low + 1

    @always(clk.posedge)
    def receive():
        meta.next = rx
        sync.next = meta
        valid.next = 0
        if clear or line_break:  # a frame begun in a break is none: wait for the line to rise
            state.next = RX.IDLE
        elif state == RX.IDLE:
            if not sync:
                count.next = 0
                state.next = RX.START
        elif state == RX.START:  # to the middle of the start bit
            if count == HALF - 1:
                count.next = 0
                if sync:
                    state.next = RX.IDLE  # a glitch, not a start bit
                else:
                    index.next = 0
                    state.next = RX.BITS
            else:
                count.next = count + 1
        elif state == RX.BITS:  # one bit period later: the middle of each data bit
            if count == clks_per_bit - 1:
                count.next = 0
                shift.next = concat(sync, shift[8:1])
                if index == 7:
                    state.next = RX.STOP
                else:
                    index.next = index + 1
            else:
                count.next = count + 1
        else:
            if count == clks_per_bit - 1:
                count.next = 0
                state.next = RX.IDLE
                if sync:  # a valid stop bit
                    data.next = shift
                    valid.next = 1
            else:
                count.next = count + 1

    return detect_break, receive


@block
def uart_tx(clk, data, send, busy, tx, clks_per_bit: int):
    """A pulse on ``send`` while not ``busy`` transmits ``data``."""
    frame = Signal(intbv(0x3FF)[10:])  # stop, 8 data bits LSB first, start; shifted out from bit 0
    bits = Signal(intbv(0, min=0, max=11))
    count = Signal(intbv(0, min=0, max=clks_per_bit + 1))

    @always_comb
    def outputs():
        tx.next = frame[0]
        busy.next = bits != 0

    @always(clk.posedge)
    def transmit():
        if bits == 0:
            if send:
                frame.next = concat(True, data, False)
                bits.next = 10
                count.next = 0
        elif count == clks_per_bit - 1:
            count.next = 0
            frame.next = concat(True, frame[10:1])
            bits.next = bits - 1
        else:
            count.next = count + 1

    return outputs, transmit


@block
def uart_bridge(clk, rx, tx, cmd: Stream, rsp: Stream, overrun, reset, link_reset, clks_per_bit: int):
    """Bytes on ``rx`` -> words on ``cmd`` (the bridge drives ``valid`` and ``data``);
    words from ``rsp`` -> bytes on ``tx``; ``overrun`` (out) latches a lost word.
    ``reset`` (in, synchronous) holds the bridge cleared; ``link_reset`` (out, registered)
    is high while ``reset`` is or the line is in a break: the bridge drops the partial word,
    the waiting word and the rest of a response being sent (a byte on the wire finishes),
    clears ``overrun``, and the host port restarts with a protocol ``RESET``."""
    cmd.take("source", "uart_bridge")
    rsp.take("sink", "uart_bridge")
    byte, byte_valid, line_break = Signal(intbv(0)[8:]), Signal(bool(0)), Signal(bool(0))
    gathered = Signal(intbv(0)[24:])
    received = Signal(intbv(0)[2:])
    holding, held = Signal(bool(0)), Signal(intbv(0)[32:])
    out_word, out_index, sending = Signal(intbv(0)[32:]), Signal(intbv(0)[2:]), Signal(bool(0))
    tx_data, tx_send, tx_busy = Signal(intbv(0)[8:]), Signal(bool(0)), Signal(bool(0))

    @always_comb
    def ports():
        cmd.valid.next = holding
        cmd.data.next = held
        rsp.ready.next = not sending
        tx_data.next = out_word[8:0]

    @always(clk.posedge)
    def restart():
        link_reset.next = reset or line_break

    @always(clk.posedge)
    def commands():
        if link_reset:
            received.next = 0
            holding.next = 0
            overrun.next = 0
        elif holding and cmd.ready:
            holding.next = 0
        if byte_valid and not link_reset:
            if received == 3:
                held.next = concat(byte, gathered)
                if holding and not cmd.ready:
                    overrun.next = 1
                holding.next = 1
                received.next = 0
            else:
                gathered.next = concat(byte, gathered[24:8])
                received.next = received + 1

    @always(clk.posedge)
    def responses():
        tx_send.next = 0
        if link_reset:
            sending.next = 0
        elif tx_send:  # the transmitter takes this byte now: on to the next
            out_word.next = concat(intbv(0)[8:], out_word[32:8])
            if out_index == 3:
                out_index.next = 0
                sending.next = 0
            else:
                out_index.next = out_index + 1
        elif not sending:
            if rsp.valid:
                out_word.next = rsp.data
                out_index.next = 0
                sending.next = 1
        elif not tx_busy:
            tx_send.next = 1

    return (
        uart_rx(clk, rx, byte, byte_valid, line_break, link_reset, clks_per_bit),
        uart_tx(clk, tx_data, tx_send, tx_busy, tx, clks_per_bit),
        ports,
        restart,
        commands,
        responses,
    )
