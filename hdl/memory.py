"""On-chip memories, in the shape Vivado and Yosys infer block RAM from."""

from __future__ import annotations

from myhdl import Signal, always, block, intbv


def address_bits(depth: int) -> int:
    """Bits of an address into ``depth`` words (at least 1)."""
    return max(1, (depth - 1).bit_length())


@block
def sdp_ram(clk, we, waddr, wdata, raddr, rdata, depth: int):
    """Simple dual-port RAM: one write port, one read port with one cycle of latency
    (the Xilinx simple-dual-port template). Reads during a write to the same address
    return the old word.

    Ports: ``we``, ``waddr``, ``wdata``, ``raddr`` (in), ``rdata`` (out), ``clk`` (in).
    """
    mem = [Signal(intbv(0)[len(wdata):]) for _ in range(depth)]

    @always(clk.posedge)
    def write():
        if we:
            mem[waddr].next = wdata

    @always(clk.posedge)
    def read():
        rdata.next = mem[raddr]

    return write, read
