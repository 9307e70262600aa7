"""On-chip memories, in the shape Vivado and Yosys infer block RAM from."""

from __future__ import annotations

import contextlib
import dataclasses
import re

from myhdl import Signal, always, block, intbv

from .hierarchy import component


@dataclasses.dataclass(frozen=True)
class MemoryShape:
    """One memory of a design: what it holds, its words and their width."""

    name: str
    depth: int
    width: int

    @property
    def bits(self) -> int:
        return self.depth * self.width


_recorded: list | None = None


@contextlib.contextmanager
def recorded_memories():
    """Collect a :class:`MemoryShape` for every :func:`sdp_ram` elaborated inside
    the ``with`` block (the list is filled as the design is built)."""
    global _recorded
    outer, _recorded = _recorded, []
    try:
        yield _recorded
    finally:
        _recorded = outer


def address_bits(depth: int) -> int:
    """Bits of an address into ``depth`` words (at least 1)."""
    return max(1, (depth - 1).bit_length())


def memories_of(design) -> list:
    """Every memory of ``design`` (a :class:`~fireflyp.hdl.design.Design`), as
    :class:`MemoryShape`, in the order the design builds them: it is elaborated
    once inside :func:`recorded_memories`."""
    with recorded_memories() as shapes:
        design.factory(**design.signals())
    return shapes


READ_LATENCIES = (1, 2)


def _memory_instance(arguments: dict) -> str:
    """A memory's Verilog instance is named after what it holds (``ram_weights_0``)."""
    return "ram_" + re.sub(r"\W+", "_", arguments["contents"]).strip("_")


@component("others", instance_name=_memory_instance)
def sdp_ram(
    clk, we, waddr, wdata, raddr, rdata, depth: int, contents: str = "ram", latency: int = 1, read_ok=None, clear=None
):
    """Simple dual-port RAM: one write port, one read port with ``latency`` cycles of
    latency (the Xilinx simple-dual-port template; ``latency = 2`` adds the output
    register a block RAM has inside, DO_REG, which takes the RAM's 2.5 ns clock-to-out
    off the path behind it). Reads during a write to the same address return the old word.

    Ports: ``we``, ``waddr``, ``wdata``, ``raddr`` (in), ``rdata`` (out), ``clk`` (in).

    Where the read address can name a word past ``depth`` (shared read addresses
    such as the host's), such a read keeps the old ``rdata`` instead of reading
    outside the array. ``read_ok`` (in, optional) is that guard decided by the caller
    instead, who knows which of its readers' addresses can be out of range: the RAM
    reads only while it is high (a read enable), and its own address compare, which
    would sit behind the caller's address select, is left out. ``contents`` names what
    it holds (for :func:`recorded_memories`; not ``name``, which MyHDL's ``@block`` takes
    for itself).

    ``clear`` (in, optional, ``latency = 2`` only): while it is high the output
    register loads +0 instead of the word read (the block RAM's synchronous
    output-register reset, RSTREG), so a caller that would mask ``rdata`` to +0 in the
    next cycle needs no gate of its own behind the memory.
    """
    if latency not in READ_LATENCIES:
        raise ValueError(f"latency={latency}: a block RAM reads in one of {READ_LATENCIES} cycles")
    if clear is not None and latency != 2:
        raise ValueError(f"clear needs the output register of latency=2, not latency={latency}")
    if _recorded is not None:
        _recorded.append(MemoryShape(contents, depth, len(wdata)))
    mem = [Signal(intbv(0)[len(wdata) :]) for _ in range(depth)]
    word = rdata if latency == 1 else Signal(intbv(0)[len(rdata) :])  # the array's own read register

    @always(clk.posedge)
    def write():
        if we:
            mem[waddr].next = wdata

    if read_ok is not None:

        @always(clk.posedge)
        def enabled_read():
            if read_ok:
                word.next = mem[raddr]

        reads = [enabled_read]
    elif (1 << len(raddr)) > depth:

        @always(clk.posedge)
        def guarded_read():
            if raddr < depth:
                word.next = mem[raddr]

        reads = [guarded_read]
    else:

        @always(clk.posedge)
        def read():
            word.next = mem[raddr]

        reads = [read]
    if latency == 2 and clear is not None:

        @always(clk.posedge)
        def cleared_output_register():
            if clear:
                rdata.next = 0
            else:
                rdata.next = word

        reads.append(cleared_output_register)
    elif latency == 2:

        @always(clk.posedge)
        def output_register():
            rdata.next = word

        reads.append(output_register)
    return write, reads


@block
def _ram_top(clk, we, waddr, wdata, raddr, rdata, depth, latency):
    return sdp_ram(clk, we, waddr, wdata, raddr, rdata, depth, latency=latency)


def memory_design(depth: int, width: int, latency: int = 1):
    """One memory of this shape as a convertible design (to synthesise it alone)."""
    from .design import Design, Port

    bits = address_bits(depth)
    ports = (
        Port("clk", 1, "in"),
        Port("we", 1, "in"),
        Port("waddr", bits, "in"),
        Port("wdata", width, "in"),
        Port("raddr", bits, "in"),
        Port("rdata", width, "out"),
    )
    name = f"ram_{depth}x{width}" + ("" if latency == 1 else f"_d{latency}")
    return Design(name, lambda **sig: _ram_top(**sig, depth=depth, latency=latency), ports)
