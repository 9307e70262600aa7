"""The Vivado flow for the Cmod A7-35T: Verilog of the board top, XDC, and a
non-project Tcl script (synth, opt, place, route, reports, bitstream).

``write_build(net, hw, out)`` writes everything into ``out``; ``run_vivado(out)``
runs it when ``vivado`` is on PATH. The reports land in ``out`` under the names
``fireflyp report --vivado`` reads.
"""

from __future__ import annotations

import shutil
import string
import subprocess
from pathlib import Path

from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.hdl.accelerator import AcceleratorGeometry
from fireflyp.hdl.board import BoardConfig, Mmcm, board_design
from fireflyp.hdl.hierarchy import convert_hierarchical

PART = "xc7a35tcpg236-1"
REPORTS = ("utilization.rpt", "utilization_hierarchical.rpt", "power.rpt", "timing_summary.rpt")

TEMPLATES = Path(__file__).parent / "templates"  # board.xdc.in, build.tcl.in: the files Vivado reads


def _template(name: str, **fields) -> str:
    return string.Template((TEMPLATES / name).read_text()).substitute(fields)


# the Cmod A7-35T's FPGA on the JTAG chain and its configuration flash, as Vivado's
# hardware manager names them
JTAG_DEVICE = "xc7a35t"
FLASH_PART = "mx25l3233f-spi-x1_x2_x4"


def write_build(net: NetworkConfig, hw: HardwareConfig, out, board: BoardConfig | None = None) -> dict:
    """Write the Verilog, XDC, the build Tcl (bitstream and flash image) and the programming
    Tcl for ``net`` on the Cmod A7 into ``out``."""
    board = board or BoardConfig(core_mhz=hw.clock_mhz)
    if hw.part != PART:
        raise ValueError(f"part={hw.part!r}: this flow targets the Cmod A7-35T ({PART})")
    mmcm = Mmcm.for_frequency(board.clock_in_mhz, board.core_mhz)
    design = board_design(AcceleratorGeometry.from_configs(net, hw), board.clks_per_bit, mmcm)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # the hierarchical Verilog: synth_design's default (-flatten_hierarchy rebuilt) optimises
    # across the modules and keeps them for report_utilization -hierarchical (Table I's rows)
    verilog, _ = convert_hierarchical(design, out)
    period = 1000.0 / board.clock_in_mhz
    (out / "board.xdc").write_text(
        _template("board.xdc.in", part=PART, period=f"{period:.3f}", half=f"{period / 2:.3f}")
    )
    (out / "build.tcl").write_text(_template("build.tcl.in", top=design.name, part=PART, verilog=verilog.name))
    (out / "program.tcl").write_text(_template("program.tcl.in", top=design.name, device=JTAG_DEVICE, flash=FLASH_PART))
    net.to_json(out / "net.json")
    hw.to_json(out / "hw.json")
    return {"top": design.name, "verilog": verilog, "mmcm": mmcm, "clks_per_bit": board.clks_per_bit, "folder": out}


def vivado_available() -> bool:
    return shutil.which("vivado") is not None


def run_vivado(out) -> subprocess.CompletedProcess:
    out = Path(out)
    with open(out / "vivado.log", "w") as log:
        return subprocess.run(
            ["vivado", "-mode", "batch", "-nojournal", "-source", "build.tcl"],
            cwd=out,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
