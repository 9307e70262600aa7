"""Delay lines that end in a flip-flop (``hdl/delays.py``): what they compute, and
that synthesis keeps their last register out of the shift register."""

import json
import subprocess

import pytest
from myhdl import Signal, Simulation, StopSimulation, always, block, delay, instance, intbv

from fireflyp.hdl.delays import flop_ended_line
from fireflyp.hdl.design import Design, Port, convert
from fireflyp.hdl.fp16 import _delay_line

CYCLES = 5


@block
def _bench(script, seen):
    """``script``: per cycle ``(d, keep_soon)``; ``seen`` gets ``q`` at the end of each."""
    clk, keep = Signal(bool(0)), Signal(bool(0))
    d, q = Signal(intbv(0)[8:]), Signal(intbv(0)[8:])
    line = flop_ended_line(clk, d, keep, q, CYCLES)

    @always(delay(5))
    def tick():
        clk.next = not clk

    @instance
    def drive():
        for value, kept in script:
            d.next, keep.next = value, kept
            yield clk.negedge
            seen.append(int(q))
        raise StopSimulation

    return line, tick, drive


def test_the_line_delays_where_the_value_is_kept_and_gives_zero_elsewhere():
    # q at the end of cycle k is d of cycle k - CYCLES + 1 if keep_soon was high in
    # cycle k (the edge that loads the last register), else +0
    script = [(10 + k, k % 3 != 1) for k in range(16)]
    seen: list = []
    Simulation(_bench(script, seen)).run()
    expected = [script[k - CYCLES + 1][0] if script[k][1] else 0 for k in range(CYCLES - 1, len(script))]
    assert seen[CYCLES - 1 :] == expected
    assert expected == [0, 11, 12, 0, 14, 15, 0, 17, 18, 0, 20, 21]


def test_a_line_needs_a_register():
    with pytest.raises(ValueError, match="at least one register"):
        flop_ended_line(Signal(bool(0)), Signal(intbv(0)[8:]), Signal(bool(0)), Signal(intbv(0)[8:]), 0)


def _top(flop_ended: bool) -> Design:
    ports = (Port("clk", 1, "in"), Port("d", 16, "in"), Port("keep", 1, "in"), Port("q", 16, "out"))

    @block
    def line_top(clk, d, keep, q):
        if flop_ended:
            return flop_ended_line(clk, d, keep, q, 7)
        return _delay_line(clk, d, q, 7)

    return Design("flop_ended" if flop_ended else "plain", lambda **s: line_top(**s), ports)


@pytest.mark.parametrize("flop_ended", [False, True])
def test_synthesis_keeps_the_last_register_a_flip_flop(tmp_path, flop_ended):
    """Yosys ``synth_xilinx`` folds a plain 7-cycle line into SRL16Es that drive the
    output; the flop-ended line's output comes from flip-flops (FDRE), one per bit."""
    from fireflyp.tools import yosys_command

    design = _top(flop_ended)
    verilog = convert(design, tmp_path)
    script = f"read_verilog {verilog.name}; synth_xilinx -family xc7 -top {design.name}; tee -q -o stat.json stat -json"
    run = subprocess.run([*yosys_command(), "-q", "-p", script], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-1500:] + run.stderr[-1500:]
    cells = json.loads((tmp_path / "stat.json").read_text())["modules"][f"\\{design.name}"]["num_cells_by_type"]
    flops = sum(n for kind, n in cells.items() if kind.startswith("FD"))
    shift = sum(n for kind, n in cells.items() if kind.startswith("SRL"))
    assert shift == 16  # the first registers: one shift register per bit either way
    assert flops == (16 if flop_ended else 0), cells
