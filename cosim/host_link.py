"""Links to a simulated accelerator's host stream port, one per backend.

A link keeps the simulation alive between calls (the device keeps its state) and
moves 32-bit words with the port's valid/ready handshake: :meth:`HostLink.transact`
offers the command words one per cycle while ``cmd_ready`` takes them, keeps
``rsp_ready`` high, and returns once every command is taken and the expected
number of response words has come back.

Each backend's :meth:`~fireflyp.cosim.backends.Backend.link` makes its link:

* ``verilator``: the cycle loop runs in the generated C shim (``ff_transact``).
* ``myhdl`` / ``icarus``: one persistent :class:`myhdl.Simulation` (the Icarus
  one through ``Cosimulation``), resumed in chunks. MyHDL keeps its simulator
  state in module globals, so only one such link can be open per process; close
  it (or use ``with``) before running another MyHDL simulation.
"""

from __future__ import annotations

import abc
import collections
import tempfile

import numpy as np

from fireflyp.config import BOARD_BAUD
from fireflyp.hdl.design import Design

from .backends import VerilatorBackend, VerilatorModel, get_backend

_open_myhdl_link = None


class DeviceTimeout(RuntimeError):
    """The device did not take every command or give every response in time."""


class HostLink(abc.ABC):
    cycles_run = 0  # clock cycles simulated by this link so far (host transfers included)
    # stream words moved so far, each way: what a step costs on the link (docs/protocol.md)
    words_sent = 0
    words_received = 0

    def transact(self, words, n_responses: int, max_cycles: int = 50_000_000) -> np.ndarray:
        words = np.ascontiguousarray(words, np.uint32).reshape(-1)
        responses = self._transact(words, int(n_responses), int(max_cycles))
        self.words_sent += len(words)
        self.words_received += len(responses)
        return responses

    @abc.abstractmethod
    def _transact(self, words: np.ndarray, n_responses: int, max_cycles: int) -> np.ndarray: ...

    def resynchronise(self) -> None:
        """Restart the device's side of the link after a framing slip (serial links only:
        a word-level link cannot slip)."""
        raise NotImplementedError(
            f"{type(self).__name__} moves whole words and cannot lose framing; only a SerialLink resynchronises"
        )

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _verilator_model(design: Design) -> VerilatorModel:
    backend = get_backend("verilator")
    assert isinstance(backend, VerilatorBackend)  # the registry's entry of that name
    return backend.build(design)


class VerilatorLink(HostLink):
    def __init__(self, design: Design):
        self._model = _verilator_model(design)

    def _transact(self, words, n_responses, max_cycles):
        rsp, cycles, taken, received = self._model.transact(words, n_responses, max_cycles)
        self.cycles_run += cycles
        _check(len(words), n_responses, received, cycles, max_cycles, taken)
        return rsp

    def close(self):
        self._model.close()


class MyHDLLink(HostLink):
    """``icarus=False``: MyHDL's simulator on the source; ``True``: the converted
    Verilog under Icarus through MyHDL's Cosimulation."""

    CHUNK = 64  # cycles per resume

    def __init__(self, design: Design, icarus: bool = False, vcd: str | None = None):
        global _open_myhdl_link
        from myhdl import Simulation, delay, instance

        if _open_myhdl_link is not None:
            raise RuntimeError(
                "a myhdl/icarus accelerator link is already open in this process; close it first "
                "(MyHDL keeps one simulator per process)"
            )
        backend = get_backend("icarus" if icarus else "myhdl")
        backend.check()
        signals = design.signals()
        self._tmp = tempfile.TemporaryDirectory(prefix="fireflyp-icarus-") if icarus else None
        dut = backend.instance(design, signals, self._tmp.name if self._tmp else None)
        if vcd and not icarus:  # MyHDL writes <vcd>.vcd into the working directory
            dut.config_sim(trace=True, name=vcd, tracebackup=False)
        self._commands: collections.deque[int] = collections.deque()
        self._responses: list[int] = []
        s = signals

        @instance
        def host():
            s["cmd_valid"].next = 1  # an event before cycle 0 (see backends._MyHDLDriven)
            yield delay(1)
            while True:
                s["cmd_valid"].next = 1 if self._commands else 0
                s["cmd_data"].next = self._commands[0] if self._commands else 0
                s["rsp_ready"].next = 1
                s["clk"].next = 0
                yield delay(5)
                if s["cmd_valid"].val and s["cmd_ready"].val:
                    self._commands.popleft()
                if s["rsp_valid"].val:
                    self._responses.append(int(s["rsp_data"].val))
                s["clk"].next = 1
                yield delay(5)

        self._sim = Simulation(dut, host)
        self._sim.run(1, quiet=1)
        _open_myhdl_link = self

    def _transact(self, words, n_responses, max_cycles):
        self._commands.extend(int(w) for w in words)
        self._responses.clear()
        cycles = 0
        while (self._commands or len(self._responses) < n_responses) and cycles < max_cycles:
            self._sim.run(10 * self.CHUNK, quiet=1)
            cycles += self.CHUNK
        self.cycles_run += cycles
        taken = len(words) - len(self._commands)
        self._commands.clear()
        _check(len(words), n_responses, len(self._responses), cycles, max_cycles, taken)
        return np.array(self._responses, np.uint32)

    def close(self):
        global _open_myhdl_link
        if _open_myhdl_link is self:
            self._sim.quit()
            _open_myhdl_link = None
            if self._tmp is not None:
                self._tmp.cleanup()

    def __del__(self):
        self.close()


def _check(n_words, n_responses, received, cycles, max_cycles, taken):
    if received > n_responses:
        raise RuntimeError(
            f"the device sent {received} response words, {n_responses} expected: "
            "the command stream and the device disagree on the protocol"
        )
    if received < n_responses or (taken is not None and taken < n_words):
        raise DeviceTimeout(
            f"after {cycles} cycles (limit {max_cycles}) the device took "
            f"{taken} of {n_words} command words and sent "
            f"{received} of {n_responses} response words"
        )


# How each simulator of the backends' registry holds a live link (this module knows the
# backends, the backends do not know links: building a model is theirs, talking to it ours).
LINKS = {
    "myhdl": lambda design, vcd: MyHDLLink(design, icarus=False, vcd=vcd),
    "icarus": lambda design, vcd: MyHDLLink(design, icarus=True),
    "verilator": lambda design, vcd: VerilatorLink(design),
}


def open_link(design: Design, backend: str, vcd: str | None = None) -> HostLink:
    """A live link to ``design``'s host stream port on ``backend`` (a name of the registry,
    ``BACKENDS``): the simulation stays up between transactions (``vcd``: myhdl only)."""
    get_backend(backend).check()  # an unknown name or a missing simulator: named here
    if vcd and backend != "myhdl":
        raise ValueError(f"vcd: waveform dumps are written by the myhdl backend, not {backend!r}")
    return LINKS[backend](design, vcd)


class SerialLink(HostLink):
    """The host stream protocol over a serial port: each 32-bit word as four
    bytes, little-endian (the board top's UART bridge, ``hdl/uart.py``).

    ``port`` is anything with pyserial's ``write(bytes)``, ``read(n)``, ``flush()``,
    ``send_break()`` and ``reset_input_buffer()``: a ``serial.Serial`` for the board
    (:func:`open_serial`), or a :class:`SimulatedBoard` for the Verilator model of the
    board top.
    """

    def __init__(self, port):
        self._port = port

    def _transact(self, words, n_responses, max_cycles):
        self._port.write(words.astype("<u4").tobytes())
        if n_responses == 0:
            self._port.flush()
            return np.zeros(0, np.uint32)
        data = self._port.read(4 * n_responses)
        if len(data) < 4 * n_responses:
            raise DeviceTimeout(f"serial: {len(data)} of {4 * n_responses} response bytes arrived")
        return np.frombuffer(data, "<u4").astype(np.uint32)

    def resynchronise(self) -> None:
        """A BREAK on the line: the board's UART bridge drops any partial word and its host
        port restarts with a protocol ``RESET`` (config and coefficients are kept, though a
        command cut short may have written part of them); bytes of an answer cut short are
        dropped here. The way out of a lost or extra byte, without reconfiguring the FPGA."""
        self._port.flush()
        self._port.send_break(BREAK_SECONDS)
        self._port.reset_input_buffer()

    def close(self):
        close = getattr(self._port, "close", None)
        if close:
            close()


BREAK_SECONDS = 0.01  # 10 000 bit times at 1 Mbaud; the board needs hdl.uart.BREAK_BITS
LINE_BITS_PER_WORD = 4 * 10  # a word on the UART: four 8N1 frames (start, 8 data, stop)


def line_us(words: float, baud: int) -> float:
    """The time ``words`` stream words spend on a UART at ``baud``: the bytes on the wire
    alone, without the USB bridge's round trips (which only add to it)."""
    return words * LINE_BITS_PER_WORD / baud * 1e6


def open_serial(device: str, baud: int = BOARD_BAUD, timeout: float = 5.0) -> SerialLink:
    """A :class:`SerialLink` on a real serial port (needs ``pip install pyserial``)."""
    try:
        import serial
    except ImportError:
        raise RuntimeError("the serial driver needs pyserial: pip install pyserial") from None
    return SerialLink(serial.Serial(device, baudrate=baud, timeout=timeout))


class SimulatedBoard:
    """The Verilator model of the board top behind pyserial's port interface,
    with the UART simulated bit by bit (``clks_per_bit`` core cycles per bit)."""

    def __init__(self, design: Design, clks_per_bit: int, max_cycles: int = 2_000_000_000):
        self._model = _verilator_model(design)
        self.clks_per_bit, self.max_cycles = clks_per_bit, max_cycles
        self._pending = b""
        self.cycles_run = 0
        self.framing_errors = 0

    def write(self, data: bytes) -> int:
        self._pending += bytes(data)
        return len(data)

    def _exchange(self, n_rx: int) -> bytes:
        rx = self._uart(self._pending, n_rx, self.clks_per_bit)
        self._pending = b""
        return rx

    def _uart(self, data: bytes, n_rx: int, clks_per_bit: int) -> bytes:
        """``data`` sent at ``clks_per_bit`` core cycles per bit, ``n_rx`` bytes received."""
        # after the last byte, a few bit times for the bridge to hand the word on
        rx, cycles, sent, errors = self._model.uart(
            data, n_rx, clks_per_bit, self.max_cycles, idle_after=4 * self.clks_per_bit
        )
        self.cycles_run += cycles
        self.framing_errors += errors
        if sent < len(data):
            raise DeviceTimeout(f"simulated UART: sent {sent} of {len(data)} bytes in {cycles} cycles")
        return rx

    def flush(self) -> None:
        self._exchange(0)

    def send_break(self, duration: float = 0.25) -> None:
        """The line low for 27 bit times (``duration`` is not simulated): a 0x00 byte at a
        third of the baud rate, the way a UART without a break control makes one; then
        three bit times high, its stop bit."""
        self.flush()
        self._uart(b"\0", 0, 3 * self.clks_per_bit)

    def reset_input_buffer(self) -> None:
        """Nothing is buffered: each exchange returns only the bytes asked for."""

    def read(self, n: int) -> bytes:
        return self._exchange(n)

    def close(self) -> None:
        self._model.close()
