"""The Cmod A7 board top: clock settings, the Vivado build folder, lint, and the
serial host driver against the Verilator model with the UART at bit level."""

import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from myhdl import delay

from fireflyp.bitstream.vivado import write_build
from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.cosim.accelerator import Accelerator
from fireflyp.cosim.accelerator_check import compare, random_inputs
from fireflyp.cosim.host_link import DeviceTimeout, SerialLink, SimulatedBoard
from fireflyp.golden import random_coeffs
from fireflyp.hdl.accelerator import AcceleratorGeometry, lint_waived
from fireflyp.hdl.board import PRIMITIVES_FOR_LINT, BoardConfig, Mmcm, board_design
from fireflyp.hdl.design import convert, lint
from fireflyp.hdl.protocol import Op, WriteKind, header

NET = NetworkConfig(sizes=[3, 5, 2], neurons=["lif", "linear"], w_max=1.0)
HW = HardwareConfig(lanes=2)


def test_mmcm_settings():
    m = Mmcm.for_frequency(12, 200)
    assert (m.mult, m.divclk, m.out_div, m.f_out_mhz) == (50.0, 1, 3.0, 200.0)
    assert 600 <= 12 * m.mult / m.divclk <= 1200
    assert Mmcm.for_frequency(12, 100).f_out_mhz == 100.0
    with pytest.raises(ValueError, match="no MMCM setting"):
        Mmcm.for_frequency(12, 2000)
    assert BoardConfig(core_mhz=200, baud=1_000_000).clks_per_bit == 200
    with pytest.raises(ValueError, match="baud"):
        BoardConfig(core_mhz=12, baud=6_000_000).clks_per_bit


def test_bitstream_folder_without_vivado(tmp_path):
    if shutil.which("vivado"):
        pytest.skip("vivado is installed: the command would run the whole flow")
    (tmp_path / "net.json").write_text(NET.to_json())
    (tmp_path / "hw.json").write_text(HW.to_json())
    out = tmp_path / "build"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "fireflyp.cli",
            "bitstream",
            "--net",
            str(tmp_path / "net.json"),
            "--hw",
            str(tmp_path / "hw.json"),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 3, done.stderr  # the distinct "no Vivado" exit code
    assert "vivado is not on PATH" in done.stderr and "MMCM 12 MHz x 50 / 1 / 3 = 200 MHz" in done.stdout
    xdc = (out / "board.xdc").read_text()
    for needle in (
        "PACKAGE_PIN L17",
        "PACKAGE_PIN J17 IOSTANDARD LVCMOS33 } [get_ports uart_txd_in]",
        "PACKAGE_PIN J18 IOSTANDARD LVCMOS33 } [get_ports uart_rxd_out]",
        "-period 83.333",
        "CONFIG_VOLTAGE 3.3",
        "CFGBVS VCCO",
    ):
        assert needle in xdc
    tcl = (out / "build.tcl").read_text()
    for step in (
        "synth_design",
        "opt_design",
        "place_design",
        "phys_opt_design",
        "route_design",
        "report_utilization -hierarchical",
        "report_power",
        "report_timing_summary",
        "write_bitstream",
    ):
        assert step in tcl
    # a bitstream only after the routed design meets setup and hold, then the flash image of it
    assert tcl.index("get_timing_paths -delay_type max") < tcl.index("exit 2") < tcl.index("write_bitstream")
    assert tcl.index("write_bitstream") < tcl.index("write_cfgmem") and "-interface SPIx4" in tcl
    assert "CONFIG_MODE SPIx4" in xdc and "SPI_BUSWIDTH 4" in xdc
    program = (out / "program.tcl").read_text()
    top = next(out.glob("board_*.v")).stem
    for step in (
        "open_hw_manager",
        "get_hw_devices xc7a35t*",
        f"PROGRAM.FILE {top}.bit",
        "program_hw_devices",
        "mx25l3233f-spi-x1_x2_x4",
        f"PROGRAM.FILES [list {top}.mcs]",
        "program_hw_cfgmem",
    ):
        assert step in program, step
    verilog_text = next(out.glob("board_*.v")).read_text()
    synchronisers = re.findall(r"ASYNC_REG TRUE \[get_cells \{(.*)\}\]", xdc)
    assert len(synchronisers) == 2  # the UART pin's and the MMCM's LOCKED
    for synchroniser in synchronisers:
        names = synchroniser.split()
        assert len(names) == 2 and all(f"reg {name[: -len('_reg')]} = " in verilog_text for name in names)
    assert "MMCME2_BASE" in verilog_text and ".CLKFBOUT_MULT_F(50.0)" in verilog_text
    assert re.search(r"^BUFG fireflyp_core_bufg \(\.I\(fireflyp_mmcm_clk0\), \.O\(core\)\);$", verilog_text, re.M)
    assert "BUFGCE" not in verilog_text  # the clock runs free; LOCKED resets, synchronised


def test_build_rejects_another_part(tmp_path):
    with pytest.raises(ValueError, match="Cmod A7"):
        write_build(NET, HardwareConfig(lanes=2, part="xc7a100tcsg324-1"), tmp_path)


@pytest.mark.parametrize("with_mmcm", [False, True], ids=["simulation", "vivado"])
def test_board_top_lints_clean(tmp_path, with_mmcm):
    mmcm = Mmcm.for_frequency(12, 200) if with_mmcm else None
    design = board_design(AcceleratorGeometry.from_configs(NET, HW), clks_per_bit=8, mmcm=mmcm)
    serious = [w for w in lint(convert(design, tmp_path), PRIMITIVES_FOR_LINT) if not lint_waived(w)]
    assert serious == [], "\n".join(serious[:20])


def test_serial_driver_against_the_board_model_bit_level_uart():
    rng = np.random.default_rng(0)
    coeffs = random_coeffs(NET, rng, scale=(0.5, 0.5, 0.5, 0.3))
    board = SimulatedBoard(board_design(AcceleratorGeometry.from_configs(NET, HW), clks_per_bit=8), 8)
    with Accelerator(NET, coeffs, HW, link=SerialLink(board)) as acc:
        result = compare(NET, coeffs, HW, "verilator", random_inputs(rng, 3, 3), accelerator=acc)
    assert result.ok, str(result.divergence)
    assert result.rtl_cycles == result.model_cycles
    assert board.framing_errors == 0 and board.cycles_run > 8 * 10 * 4  # the bytes really went bit by bit


def test_a_framing_slip_is_recovered_by_a_break():
    """A write cut short leaves the host port waiting for payload, and a stray byte
    shifts every later word: the device answers nothing. A BREAK restarts the bridge and
    the host port with a RESET; the same session then runs exact again."""
    rng = np.random.default_rng(1)
    coeffs = random_coeffs(NET, rng, scale=(0.5, 0.5, 0.5, 0.3))
    board = SimulatedBoard(
        board_design(AcceleratorGeometry.from_configs(NET, HW), clks_per_bit=8), 8, max_cycles=200_000
    )
    with Accelerator(NET, coeffs, HW, link=SerialLink(board)) as acc:
        assert acc.cycles == 0
        acc.run(2)
        ran = acc.cycles
        assert ran > 0
        cut_short = np.array([header(Op.WRITE, WriteKind.INPUT, 0, 4), 0, 0x3C003C00], "<u4")  # 1 of 4 items
        board.write(cut_short.tobytes() + b"\x00")  # and a stray byte
        with pytest.raises(DeviceTimeout):
            acc.cycles  # its words are the write's payload, then halves of words
        acc.recover()
        assert acc.cycles == 0  # the break reset the episode
        result = compare(NET, coeffs, HW, "verilator", random_inputs(rng, 3, 3), accelerator=acc)
    assert result.ok, str(result.divergence)
    assert result.rtl_cycles == result.model_cycles and board.framing_errors == 0


def _uart_frames(rx, data: bytes, cpb: int):
    """Drive ``rx`` with 8N1 frames of ``data``, ``cpb`` cycles of 10 time units per bit."""
    for byte in data:
        for bit in [0] + [(byte >> k) & 1 for k in range(8)] + [1]:
            rx.next = bit
            yield delay(10 * cpb)


def test_the_bridge_is_held_by_reset_and_restarted_by_a_break():
    """MyHDL, the bridge alone: bytes under ``reset`` (the MMCM not locked) make no word;
    after it, four bytes make one; a break drops a partial word, holds ``link_reset``
    and clears ``overrun``, and the next four bytes are a word again."""
    from myhdl import Signal, StopSimulation, always, block, instance, intbv

    from fireflyp.hdl.ports import Stream
    from fireflyp.hdl.uart import BREAK_BITS, uart_bridge

    cpb = 4
    clk, rx, tx, overrun, reset, link_reset = (Signal(bool(v)) for v in (0, 1, 1, 0, 1, 0))
    cmd = Stream.of(valid=Signal(bool(0)), ready=Signal(bool(1)), data=Signal(intbv(0)[32:]))
    rsp = Stream.of(valid=Signal(bool(0)), ready=Signal(bool(0)), data=Signal(intbv(0)[32:]))
    words, restarted = [], []

    @block
    def bench():
        @instance
        def clock():
            while True:
                yield delay(5)
                clk.next = not clk

        @always(clk.posedge)
        def watch():
            if cmd.valid:
                words.append(int(cmd.data))
            if link_reset:
                restarted.append(1)

        @instance
        def host():
            yield _uart_frames(rx, b"\x11\x22\x33\x44", cpb)  # while not locked
            reset.next = 0
            yield delay(40)
            assert words == [] and restarted
            restarted.clear()
            yield _uart_frames(rx, b"\x01\x02\x03\x04", cpb)
            yield delay(40)
            assert words == [0x04030201] and not restarted
            cmd.ready.next = 0  # the port busy: a word waits, the next is lost (overrun), half a word more
            yield _uart_frames(rx, bytes(range(5, 15)), cpb)
            yield delay(40)
            assert overrun
            rx.next = 0
            yield delay(10 * cpb * (BREAK_BITS + 5))  # the break
            rx.next = 1
            yield delay(10 * cpb * 2)
            assert restarted and not overrun
            words.clear()
            cmd.ready.next = 1
            yield _uart_frames(rx, b"\xaa\xbb\xcc\xdd", cpb)
            yield delay(40)
            assert words == [0xDDCCBBAA]
            raise StopSimulation

        return clock, watch, host, uart_bridge(clk, rx, tx, cmd, rsp, overrun, reset, link_reset, cpb)

    sim = bench()
    try:
        sim.run_sim(quiet=True)
    finally:
        sim.quit_sim()


def _tcl_commands(text: str) -> list[list[str]]:
    """Split Tcl into commands of words, honouring {braces} and [brackets]; unbalanced is an error."""
    commands = []
    for number, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        words, word, depth = [], "", []
        for char in line:
            if char in "{[":
                depth.append(char)
            elif char in "}]":
                assert depth and depth.pop() == {"}": "{", "]": "["}[char], f"line {number}: unbalanced {char!r}"
            if char == " " and not depth:
                if word:
                    words.append(word)
                word = ""
            else:
                word += char
        assert not depth, f"line {number}: unclosed {depth}"
        commands.append(words + ([word] if word else []))
    return commands


def test_generated_xdc_and_tcl_parse_and_name_only_what_exists(tmp_path):
    """The templates' output is well-formed Tcl; the XDC constrains only the board top's ports;
    the Tcl reads the files the folder has and writes the reports `fireflyp report` reads."""
    import re

    from fireflyp.bitstream.vivado import REPORTS, write_build
    from fireflyp.hdl.board import BOARD_PORTS

    built = write_build(NET, HW, tmp_path)
    ports = {p.name for p in BOARD_PORTS}
    xdc = _tcl_commands((tmp_path / "board.xdc").read_text())
    assert {c[0] for c in xdc} <= {"set_property", "create_clock", "set_false_path"}
    xdc = [c for c in xdc if not any("get_cells" in w for w in c)]  # the synchroniser's cells, checked above
    named = {m for c in xdc for w in c for m in re.findall(r"get_ports \{?(\w+)", w)}  # led[0] -> led
    assert named == ports
    tcl = _tcl_commands((tmp_path / "build.tcl").read_text())
    assert [c[1] for c in tcl if c[0] in ("read_verilog", "read_xdc")] == [built["verilog"].name, "board.xdc"]
    assert all((tmp_path / c[1]).is_file() for c in tcl if c[0] in ("read_verilog", "read_xdc"))
    written = {c[c.index("-file") + 1] for c in tcl if "-file" in c}
    assert set(REPORTS) <= written
    assert ["synth_design", "-top", built["top"]] == tcl[2][:3]
