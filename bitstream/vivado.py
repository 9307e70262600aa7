"""The Vivado flow for the Cmod A7-35T: Verilog of the board top, XDC, and a
non-project Tcl script (synth, opt, place, route, reports, bitstream).

``write_build(net, hw, out)`` writes everything into ``out``; ``run_vivado(out)``
runs it when ``vivado`` is on PATH. The reports land in ``out`` under the names
``fireflyp report --vivado`` reads.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.hdl.accelerator import AcceleratorGeometry
from fireflyp.hdl.board import BoardConfig, Mmcm, board_design
from fireflyp.hdl.units import convert

PART = "xc7a35tcpg236-1"
REPORTS = ("utilization.rpt", "utilization_hierarchical.rpt", "power.rpt", "timing_summary.rpt")

XDC = """## fireflyp board top for the Digilent Cmod A7-35T ({part})
## pins as in Digilent's Cmod-A7 master XDC
set_property -dict {{ PACKAGE_PIN L17 IOSTANDARD LVCMOS33 }} [get_ports sysclk]
create_clock -add -name sys_clk_pin -period {period:.3f} -waveform {{0 {half:.3f}}} [get_ports sysclk]
set_property -dict {{ PACKAGE_PIN J17 IOSTANDARD LVCMOS33 }} [get_ports uart_txd_in]
set_property -dict {{ PACKAGE_PIN J18 IOSTANDARD LVCMOS33 }} [get_ports uart_rxd_out]
set_property -dict {{ PACKAGE_PIN A17 IOSTANDARD LVCMOS33 }} [get_ports {{led[0]}}]
set_property -dict {{ PACKAGE_PIN C16 IOSTANDARD LVCMOS33 }} [get_ports {{led[1]}}]
## the UART pins are asynchronous to every clock
set_false_path -from [get_ports uart_txd_in]
set_false_path -to [get_ports uart_rxd_out]
set_false_path -to [get_ports {{led[*]}}]
set_property CONFIG_VOLTAGE 3.3 [current_design]
set_property CFGBVS VCCO [current_design]
"""

TCL = """# fireflyp: non-project Vivado flow for {top} on {part}
# run: vivado -mode batch -source build.tcl   (in this folder)
read_verilog {verilog}
read_xdc board.xdc
synth_design -top {top} -part {part}
report_utilization -file synth_utilization.rpt
opt_design
place_design
route_design
report_utilization -file utilization.rpt
report_utilization -hierarchical -file utilization_hierarchical.rpt
report_power -file power.rpt
report_timing_summary -file timing_summary.rpt
write_bitstream -force {top}.bit
"""


def write_build(net: NetworkConfig, hw: HardwareConfig, out, board: BoardConfig | None = None) -> dict:
    """Write the Verilog, XDC and Tcl for ``net`` on the Cmod A7 into ``out``."""
    board = board or BoardConfig(core_mhz=hw.clock_mhz)
    if hw.part != PART:
        raise ValueError(f"part={hw.part!r}: this flow targets the Cmod A7-35T ({PART})")
    mmcm = Mmcm.for_frequency(board.clock_in_mhz, board.core_mhz)
    design = board_design(AcceleratorGeometry.from_configs(net, hw), board.clks_per_bit, mmcm)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    verilog = convert(design, out)
    period = 1000.0 / board.clock_in_mhz
    (out / "board.xdc").write_text(XDC.format(part=PART, period=period, half=period / 2))
    (out / "build.tcl").write_text(TCL.format(top=design.name, part=PART, verilog=verilog.name))
    net.to_json(out / "net.json")
    hw.to_json(out / "hw.json")
    return {"top": design.name, "verilog": verilog, "mmcm": mmcm, "clks_per_bit": board.clks_per_bit,
            "folder": out}


def vivado_available() -> bool:
    return shutil.which("vivado") is not None


def run_vivado(out) -> subprocess.CompletedProcess:
    out = Path(out)
    with open(out / "vivado.log", "w") as log:
        return subprocess.run(["vivado", "-mode", "batch", "-nojournal", "-source", "build.tcl"], cwd=out,
                              stdout=log, stderr=subprocess.STDOUT)
