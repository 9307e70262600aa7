"""The block RAM template: its output register's clear (what a fresh layer's weights read)."""

import pytest
from myhdl import Signal, Simulation, StopSimulation, always, block, delay, instance, intbv

from fireflyp.hdl.memory import sdp_ram


def _signals(width=8, depth=4):
    return dict(
        clk=Signal(bool(0)),
        we=Signal(bool(0)),
        waddr=Signal(intbv(0, 0, depth)),
        wdata=Signal(intbv(0)[width:]),
        raddr=Signal(intbv(0, 0, depth)),
        rdata=Signal(intbv(0)[width:]),
    )


@block
def _bench(s, clear, script, seen):
    """``script``: per cycle ``(raddr, clear)``, after the words 1 .. depth are written;
    ``seen`` gets ``rdata`` at the end of each of those cycles."""
    ram = sdp_ram(**s, depth=4, latency=2, clear=clear)

    @always(delay(5))
    def tick():
        s["clk"].next = not s["clk"]

    @instance
    def drive():
        for a in range(4):
            yield s["clk"].negedge
            s["we"].next, s["waddr"].next, s["wdata"].next = 1, a, a + 1
        yield s["clk"].negedge
        s["we"].next = 0
        for addr, zero in script:
            s["raddr"].next, clear.next = addr, zero
            yield s["clk"].negedge
            seen.append(int(s["rdata"]))
        raise StopSimulation

    return ram, tick, drive


def test_the_output_register_loads_zero_while_clear_is_high():
    # the output register loads, at the end of cycle k, the word the array read at the
    # end of cycle k - 1 (address raddr[k - 1]), or +0 where clear[k] is high
    seen: list = []
    clear = Signal(bool(0))
    script = [(0, False), (1, False), (2, False), (3, True), (1, False), (2, True), (0, False), (0, False)]
    Simulation(_bench(_signals(), clear, script, seen)).run()
    words = [a + 1 for a in range(4)]
    expected = [0 if zero else words[script[k - 1][0]] for k, (_, zero) in enumerate(script) if k > 0]
    assert seen[1:] == expected == [1, 2, 0, 4, 0, 3, 1]


def test_a_clear_needs_the_output_register():
    s = _signals()
    with pytest.raises(ValueError, match="clear needs the output register"):
        sdp_ram(**s, depth=4, latency=1, clear=Signal(bool(0)))
