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

    Where the read address can name a word past ``depth`` (shared read addresses
    such as the host's), such a read keeps the old ``rdata`` instead of reading
    outside the array.
    """
    mem = [Signal(intbv(0)[len(wdata):]) for _ in range(depth)]

    @always(clk.posedge)
    def write():
        if we:
            mem[waddr].next = wdata

    if (1 << len(raddr)) > depth:
        @always(clk.posedge)
        def guarded_read():
            if raddr < depth:
                rdata.next = mem[raddr]

        return write, guarded_read

    @always(clk.posedge)
    def read():
        rdata.next = mem[raddr]

    return write, read
