"""Open-source resource estimate: Yosys ``synth_xilinx`` for 7-series parts.

The figures are Yosys's cell counts after technology mapping, not Vivado's: they
are a quick, reproducible estimate (Vivado's own optimisation usually lands
lower in LUTs). LUTs count LUT1..LUT6 plus ``INV`` (an inverter is a LUT1 in
Vivado); FFs count every flip-flop primitive; a BRAM tile is one RAMB36E1 or two
RAMB18E1.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import tempfile
from pathlib import Path

FF_CELLS = ("FDRE", "FDSE", "FDCE", "FDPE", "LDCE", "LDPE")
LUT_CELLS = ("LUT1", "LUT2", "LUT3", "LUT4", "LUT5", "LUT6", "INV")


@dataclasses.dataclass(frozen=True)
class Utilization:
    """Resource counts of one design (``source`` says which tool measured them)."""

    lut: int
    ff: int
    carry4: int
    dsp: int
    ramb18: int
    ramb36: int
    source: str = "yosys synth_xilinx"
    cells: dict = dataclasses.field(default_factory=dict, compare=False, repr=False)

    @property
    def bram_tile(self) -> float:
        return self.ramb36 + self.ramb18 / 2

    def rows(self) -> list[tuple[str, float]]:
        return [("LUT", self.lut), ("FF", self.ff), ("CARRY4", self.carry4), ("DSP48E1", self.dsp),
                ("RAMB18", self.ramb18), ("RAMB36", self.ramb36), ("BRAM tiles", self.bram_tile)]


# capacity of the target parts (7-series data sheet DS180): LUT, FF, CARRY4 (= slices), DSP48E1, RAMB18, RAMB36
CAPACITY = {
    # 50 BRAM tiles (each one RAMB36 or two RAMB18): counted as 50 RAMB36 so bram_tile is 50
    "xc7a35t": Utilization(lut=20_800, ff=41_600, carry4=8_150, dsp=90, ramb18=0, ramb36=50, source="DS180"),
}


def capacity(part: str) -> Utilization:
    """The capacity of ``part`` (any package/speed suffix: ``xc7a35tcpg236-1``)."""
    for name, cap in CAPACITY.items():
        if part.lower().startswith(name):
            return cap
    raise ValueError(f"part {part!r}: no capacity table; known: {sorted(CAPACITY)}")


def fit_check(util: Utilization, part: str) -> list[tuple[str, float, float, bool]]:
    """(resource, used, available, fits) for LUT, FF, DSP and BRAM tiles."""
    cap = capacity(part)
    return [(name, used, avail, used <= avail) for name, used, avail in
            (("LUT", util.lut, cap.lut), ("FF", util.ff, cap.ff), ("DSP48E1", util.dsp, cap.dsp),
             ("BRAM tiles", util.bram_tile, cap.bram_tile))]


def utilization_from_cells(cells: dict[str, int], source: str = "yosys synth_xilinx") -> Utilization:
    count = lambda names: sum(cells.get(n, 0) for n in names)  # noqa: E731
    return Utilization(lut=count(LUT_CELLS), ff=count(FF_CELLS), carry4=cells.get("CARRY4", 0),
                       dsp=cells.get("DSP48E1", 0), ramb18=cells.get("RAMB18E1", 0),
                       ramb36=cells.get("RAMB36E1", 0), source=source, cells=dict(cells))


def estimate(verilog: str | Path, top: str, *, timeout: float = 1800) -> Utilization:
    """Synthesise ``verilog`` (top module ``top``) with ``synth_xilinx -family xc7``."""
    if shutil.which("yosys") is None:
        raise FileNotFoundError("yosys not found; install it with: apt-get install yosys")
    verilog = Path(verilog).resolve()
    with tempfile.TemporaryDirectory(prefix="fireflyp-yosys-") as tmp:
        stat = Path(tmp, "stat.json")
        script = f"read_verilog {verilog}; synth_xilinx -family xc7 -top {top}; tee -q -o {stat} stat -json"
        out = subprocess.run(["yosys", "-q", "-p", script], capture_output=True, text=True, timeout=timeout)
        if out.returncode != 0 or not stat.is_file():
            raise RuntimeError(f"yosys failed on {verilog}:\n{out.stderr[-3000:]}{out.stdout[-3000:]}")
        report = json.loads(stat.read_text())
    return utilization_from_cells(report["design"]["num_cells_by_type"])


def estimate_design(design) -> Utilization:
    """Convert a :class:`fireflyp.hdl.units.Design` and estimate it."""
    from fireflyp.hdl.units import convert

    with tempfile.TemporaryDirectory(prefix="fireflyp-convert-") as tmp:
        return estimate(convert(design, tmp), design.name)
