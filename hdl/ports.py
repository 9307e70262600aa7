"""The interfaces the units connect through: memory ports, the host stream, the
host's side of the memories, register writes and the run control.

Each is a MyHDL interface (an object whose attributes are signals): a unit takes
one argument per memory it reads or writes instead of three to five positional
signals, and the converter names each attribute ``<argument>_<attribute>`` after
the instance that holds it, so ``v: RamPort`` in a unit appears in the Verilog as
``<instance>_v_raddr``, ``..._v_rdata``, ``..._v_we``, ``..._v_waddr``,
``..._v_wdata``: the names of :func:`~fireflyp.hdl.memory.sdp_ram`'s own ports.
Every block takes its clock first.

Each interface names its sides and the fields each side drives (``DRIVES``): a read
port's reader drives ``raddr`` and the memory ``rdata`` (one cycle later for a block
RAM); a stream's source drives ``valid`` and ``data``, its sink ``ready``. A unit
takes its side when it is elaborated (:meth:`_Interface.take`), so two units that would
drive the same fields — two sinks on one stream, two schedulers on one run control —
are refused there, naming both, before MyHDL's converter or a simulation meets two
drivers of one signal.
"""

from __future__ import annotations

from myhdl import Signal, intbv


def _sig(bits: int):
    return Signal(intbv(0)[bits:])


class PortConflict(ValueError):
    """Two units took the same side of one interface: both would drive its fields."""


class _Interface:
    FIELDS: tuple[str, ...] = ()
    DRIVES: dict[str, tuple[str, ...]] = {}  # side -> the fields that side drives (the other sides read them)

    def take(self, side: str, unit: str) -> None:
        """``unit`` (a unit's name, for the message) drives the fields of ``side``; a second
        unit taking the same side is a :class:`PortConflict`."""
        if side not in self.DRIVES:
            raise ValueError(f"{type(self).__name__}: no side {side!r}; its sides are {list(self.DRIVES)}")
        taken = self.__dict__.setdefault("_taken", {})
        if side in taken:
            raise PortConflict(
                f"{type(self).__name__}: {taken[side]} and {unit} both take its {side} side, so both would "
                f"drive {', '.join(self.DRIVES[side])}"
            )
        taken[side] = unit

    @classmethod
    def of(cls, **signals):
        """The interface over signals that exist already (a memory's output, a
        test top's flat ports), one per name of ``FIELDS``."""
        if set(signals) != set(cls.FIELDS):
            raise TypeError(f"{cls.__name__}.of: takes {', '.join(cls.FIELDS)}; got {', '.join(signals)}")
        port = cls.__new__(cls)
        vars(port).update(signals)
        return port


class ReadPort(_Interface):
    """``raddr`` (driven by the reader) and ``rdata`` (the memory's answer)."""

    FIELDS = ("raddr", "rdata")
    DRIVES = {"reader": ("raddr",), "memory": ("rdata",)}

    def __init__(self, addr_bits: int, data_bits: int):
        self.raddr, self.rdata = _sig(addr_bits), _sig(data_bits)


class WritePort(_Interface):
    """``we``, ``waddr``, ``wdata``, all driven by the writer."""

    FIELDS = ("we", "waddr", "wdata")
    DRIVES = {"writer": ("we", "waddr", "wdata")}

    def __init__(self, addr_bits: int, data_bits: int):
        self.we, self.waddr, self.wdata = Signal(bool(0)), _sig(addr_bits), _sig(data_bits)


class RamPort(_Interface):
    """Both sides of one memory, for a unit that reads and writes it."""

    FIELDS = ReadPort.FIELDS + WritePort.FIELDS
    DRIVES = {"user": ("raddr", "we", "waddr", "wdata"), "memory": ("rdata",)}

    def __init__(self, addr_bits: int, data_bits: int):
        self.raddr, self.rdata = _sig(addr_bits), _sig(data_bits)
        self.we, self.waddr, self.wdata = Signal(bool(0)), _sig(addr_bits), _sig(data_bits)


class Stream(_Interface):
    """A valid/ready word stream (the host port's ``cmd`` and ``rsp``): ``data``
    moves on a cycle where ``valid`` and ``ready`` are both high."""

    FIELDS = ("valid", "ready", "data")
    DRIVES = {"source": ("valid", "data"), "sink": ("ready",)}
    valid: Signal
    ready: Signal
    data: Signal


class HostMemory(_Interface):
    """The host's side of every memory, driven by the host port: a write of
    ``wdata`` (``2*lanes`` words) to memory kind ``wkind`` of ``layer`` at
    ``waddr``; while ``reading``, the read ports follow ``raddr`` of kind ``rkind``
    and ``rdata`` answers a cycle later."""

    FIELDS = ("we", "wkind", "layer", "waddr", "wdata", "reading", "rkind", "raddr", "rdata")
    DRIVES = {"host": ("we", "wkind", "layer", "waddr", "wdata", "reading", "rkind", "raddr"), "memories": ("rdata",)}

    def __init__(self, *, field_bits: int, addr_bits: int, wdata_bits: int, rdata_bits: int):
        # wkind: one bit (two write kinds reach the memories); layer, rkind: header fields
        self.we, self.wkind, self.layer = Signal(bool(0)), Signal(bool(0)), _sig(field_bits)
        self.waddr, self.wdata = _sig(addr_bits), _sig(wdata_bits)
        self.reading, self.rkind = Signal(bool(0)), _sig(field_bits)
        self.raddr, self.rdata = _sig(addr_bits), _sig(rdata_bits)


class ConfigWrite(_Interface):
    """A register write: ``value`` into register ``reg`` on a cycle with ``we``
    (not ``val``: MyHDL reads that attribute name as a signal's value)."""

    FIELDS = ("we", "reg", "value")
    DRIVES = {"writer": ("we", "reg", "value")}

    def __init__(self, reg_bits: int, value_bits: int):
        self.we, self.reg, self.value = Signal(bool(0)), _sig(reg_bits), _sig(value_bits)


class RunControl(_Interface):
    """Between the host port and the scheduler: pulses ``reset_req``, ``run_req``
    (for ``run_steps`` timesteps) and ``drain_req`` from the host; ``done`` (pulse:
    the request is answered: a run's outputs exist), ``busy`` (the engines still run:
    after a run's answer, the update beside its last forward pass), ``pending`` (an
    update still to drain) and ``cycles`` (the device's cycle counter) back."""

    FIELDS = ("reset_req", "run_req", "drain_req", "run_steps", "done", "busy", "pending", "cycles")
    DRIVES = {
        "host": ("reset_req", "run_req", "drain_req", "run_steps"),
        "scheduler": ("done", "busy", "pending", "cycles"),
    }

    def __init__(self, count_bits: int, cycle_bits: int):
        self.reset_req, self.run_req, self.drain_req = (Signal(bool(0)) for _ in range(3))
        self.run_steps = _sig(count_bits)
        self.done, self.busy, self.pending, self.cycles = (
            Signal(bool(0)),
            Signal(bool(0)),
            Signal(bool(0)),
            _sig(cycle_bits),
        )


class EngineControl(_Interface):
    """Between the scheduler and the engines it runs. The scheduler drives the start
    lines, a one-cycle pulse each: ``input_start`` (the input stage), ``psum_start`` and
    ``upd_start`` (lists, one line per layer: its forward pass and its update;
    ``psum_start[0]`` stays low, the input stage's done starts layer 0's psum). The
    engines drive the done lines back, one bit per layer in 16-bit vectors:
    ``fwd_done`` (layer ``l``'s neuron unit ended its pass), ``upd_done`` (its update
    ended)."""

    FIELDS = ("input_start", "psum_start", "upd_start", "fwd_done", "upd_done")
    DRIVES = {"scheduler": ("input_start", "psum_start", "upd_start"), "engines": ("fwd_done", "upd_done")}

    def __init__(self, layers: int, fwd_done, upd_done):
        """Fresh start lines for ``layers`` layers; the done vectors are the engines'
        (built from their per-layer done flags)."""
        self.input_start = Signal(bool(0))
        self.psum_start = [Signal(bool(0)) for _ in range(layers)]
        self.upd_start = [Signal(bool(0)) for _ in range(layers)]
        self.fwd_done, self.upd_done = fwd_done, upd_done
