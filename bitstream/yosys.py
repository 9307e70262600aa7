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
import subprocess
import tempfile
from pathlib import Path

from fireflyp.tools import yosys_command, yosys_version

FF_CELLS = ("FDRE", "FDSE", "FDCE", "FDPE", "LDCE", "LDPE")
LUT_CELLS = ("LUT1", "LUT2", "LUT3", "LUT4", "LUT5", "LUT6", "INV")
# LUTs used as memory (distributed RAM, shift registers), LUTs per cell (7-series
# CLB guide UG474): Vivado counts them among the slice LUTs, so the LUT figure does too
LUTRAM_CELLS = {
    "RAM32X1S": 1,
    "RAM64X1S": 1,
    "RAM128X1S": 2,
    "RAM256X1S": 4,
    "RAM32X1D": 2,
    "RAM64X1D": 2,
    "RAM128X1D": 4,
    "RAM32M": 4,
    "RAM64M": 4,
    "SRL16E": 1,
    "SRLC32E": 1,
}
REGISTERED_CELLS = ("DSP48E1", "RAMB18E1", "RAMB36E1")  # a path ends at them (their outputs are registered)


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
    lutram: int = 0  # of ``lut``: LUTs used as memory
    cells: dict = dataclasses.field(default_factory=dict, compare=False, repr=False)

    @property
    def bram_tile(self) -> float:
        return self.ramb36 + self.ramb18 / 2

    def rows(self) -> list[tuple[str, float]]:
        return [
            ("LUT", self.lut),
            ("LUT as memory", self.lutram),
            ("FF", self.ff),
            ("CARRY4", self.carry4),
            ("DSP48E1", self.dsp),
            ("RAMB18", self.ramb18),
            ("RAMB36", self.ramb36),
            ("BRAM tiles", self.bram_tile),
        ]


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
    return [
        (name, used, avail, used <= avail)
        for name, used, avail in (
            ("LUT", util.lut, cap.lut),
            ("FF", util.ff, cap.ff),
            ("DSP48E1", util.dsp, cap.dsp),
            ("BRAM tiles", util.bram_tile, cap.bram_tile),
        )
    ]


def utilization_from_cells(cells: dict[str, int], source: str = "yosys synth_xilinx") -> Utilization:
    count = lambda names: sum(cells.get(n, 0) for n in names)  # noqa: E731
    lutram = sum(cells.get(name, 0) * luts for name, luts in LUTRAM_CELLS.items())
    return Utilization(
        lut=count(LUT_CELLS) + lutram,
        ff=count(FF_CELLS),
        carry4=cells.get("CARRY4", 0),
        dsp=cells.get("DSP48E1", 0),
        ramb18=cells.get("RAMB18E1", 0),
        ramb36=cells.get("RAMB36E1", 0),
        source=source,
        lutram=lutram,
        cells=dict(cells),
    )


def synthesize(
    sources: dict[str, str], top: str, *, timeout: float = 1800, longest_path: bool = False, cut: tuple = ()
) -> dict:
    """Run ``synth_xilinx -family xc7`` on ``sources`` (file name -> Verilog text) in
    a scratch folder (the WebAssembly Yosys sees only its working folder); return
    the cell counts and, if asked, the longest combinational path (``ltp`` after
    deleting the flip-flops, DSP and block-RAM cells and the cell types in ``cut``,
    e.g. black boxes measured apart): mapped cells in a row, LUTs, MUXF7/8 and
    CARRY4s, a proxy for the timing no Vivado run measures here."""
    command = yosys_command()
    with tempfile.TemporaryDirectory(prefix="fireflyp-yosys-") as tmp:
        for name, text in sources.items():
            Path(tmp, name).write_text(text)
        reads = "; ".join(f"read_verilog {name}" for name in sources)
        script = f"{reads}; synth_xilinx -family xc7 -top {top}; tee -q -o stat.json stat -json"
        if longest_path:  # cut the netlist at registers (and DSP/RAM cells, registered inside) first
            script += "".join(f"; delete t:{cell}" for cell in (*FF_CELLS, *REGISTERED_CELLS, *cut))
            script += "; tee -q -o ltp.txt ltp"
        stat = run_tool([*command, "-q", "-p", script], tmp, top, timeout, produces="stat.json")
        result = {"cells": json.loads(stat.read_text())["design"]["num_cells_by_type"]}
        if longest_path:
            result["longest_path"] = _longest_path(Path(tmp, "ltp.txt").read_text())
    return result


def run_tool(command: list[str], folder, top: str, timeout: float, produces: str) -> Path:
    """Run an open-source tool (Yosys, nextpnr) in ``folder``; the file it ``produces``
    there, or a RuntimeError naming the tool, the design and the end of its output."""
    name = Path(command[0]).name
    try:
        out = subprocess.run(command, cwd=folder, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"{name}: {top} did not finish in {timeout:.0f} s") from None
    result = Path(folder, produces)
    if out.returncode != 0 or not result.is_file():
        raise RuntimeError(f"{name} failed on {top}:\n{out.stderr[-3000:]}{out.stdout[-3000:]}")
    return result


def _longest_path(report: str) -> int:
    """``ltp`` prints ``Longest topological path in TOP (length=N):``."""
    import re

    found = re.findall(r"length=(\d+)", report)
    if not found:
        raise RuntimeError(f"yosys ltp: no path length in its report: {report[:300]!r}")
    return max(int(n) for n in found)


def estimate(verilog: str | Path, top: str, *, timeout: float = 1800) -> Utilization:
    """Synthesise ``verilog`` (top module ``top``) with ``synth_xilinx -family xc7``."""
    verilog = Path(verilog)
    cells = synthesize({verilog.name: verilog.read_text()}, top, timeout=timeout)["cells"]
    return utilization_from_cells(cells, source=f"{yosys_version()} synth_xilinx")


def estimate_design(design, *, timeout: float = 1800) -> Utilization:
    """Convert a :class:`fireflyp.hdl.design.Design` and estimate it."""
    cells = _synthesize_design(design, timeout=timeout)["cells"]
    return utilization_from_cells(cells, source=f"{yosys_version()} synth_xilinx")


def _synthesize_design(design, **options) -> dict:
    """:func:`synthesize` of a design's converted Verilog (``options`` as there)."""
    from fireflyp.hdl.design import convert

    with tempfile.TemporaryDirectory(prefix="fireflyp-convert-") as tmp:
        path = convert(design, tmp)
        return synthesize({path.name: path.read_text()}, design.name, **options)


@dataclasses.dataclass(frozen=True)
class ComposedEstimate:
    """A design estimated in parts: everything but the FP16 operators synthesised
    in one run (``rest``), each operator kind once (``units``), and how many of each
    the netlist holds (``counts``, keyed ``(kind, latency)``)."""

    rest: Utilization
    units: dict
    counts: dict
    longest_path: int  # the longest of the rest's and each operator's own
    seconds: float

    @property
    def total(self) -> Utilization:
        parts = [(self.rest, 1)] + [(self.units[key], n) for key, n in self.counts.items()]
        return _summed(parts, f"{self.rest.source}, composed")


def estimate_composed(design, *, timeout: float = 1800) -> ComposedEstimate:
    """Estimate ``design`` as its FP16 operators plus the rest: convert it with the
    operators as black boxes (:func:`fireflyp.hdl.operators.black_boxes`),
    synthesise that, and add each operator kind's own synthesis times its count.
    Far faster than a flat synthesis of a large top; the two agree on a small top
    (``tests/test_yosys.py``). The longest path is the longest of the rest's (cut
    at the operators) and each operator's own."""
    import re
    import time

    from fireflyp.hdl.operators import BOX_MODULES, black_boxes, box_declarations
    from fireflyp.hdl.design import convert
    from fireflyp.hdl.units import unit_design

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="fireflyp-convert-") as tmp, black_boxes():
        verilog = convert(design, tmp).read_text()
    counts: dict[tuple[str, int], int] = {}
    for kind, module in BOX_MODULES.items():
        for latency in re.findall(rf"^\s*{module} #\(\.LATENCY\((\d+)\)\)", verilog, flags=re.M):
            counts[(kind, int(latency))] = counts.get((kind, int(latency)), 0) + 1
    rest = synthesize(
        {f"{design.name}.v": verilog, "boxes.v": box_declarations()},
        design.name,
        timeout=timeout,
        longest_path=True,
        cut=tuple(BOX_MODULES.values()),
    )
    cells = {k: v for k, v in rest["cells"].items() if k not in BOX_MODULES.values()}
    version = yosys_version()
    units, paths = {}, [rest["longest_path"]]
    for kind, latency in counts:
        run = _synthesize_design(unit_design(kind, latency), timeout=timeout, longest_path=True)
        units[(kind, latency)] = utilization_from_cells(run["cells"], source=f"{version} synth_xilinx")
        paths.append(run["longest_path"])
    return ComposedEstimate(
        utilization_from_cells(cells, source=f"{version} synth_xilinx"),
        units,
        counts,
        max(paths),
        time.perf_counter() - start,
    )


def estimate_memories(design, *, timeout: float = 1800) -> list[tuple]:
    """Every memory of ``design`` with its block-RAM cost: ``[(MemoryShape, Utilization)]``
    in the order the design builds them. Each distinct shape (depth × width) is
    synthesised alone, once; how Yosys packs a shape into RAMB18/RAMB36 depends only
    on it, so the sum matches the memories of a flat synthesis of the whole top."""
    from fireflyp.hdl.memory import memories_of, memory_design

    shapes = memories_of(design)
    units = {}
    for memory in shapes:
        key = (memory.depth, memory.width)
        if key not in units:
            units[key] = estimate_design(memory_design(*key), timeout=timeout)
    return [(memory, units[(memory.depth, memory.width)]) for memory in shapes]


@dataclasses.dataclass(frozen=True)
class ModuleEstimate:
    """One module of a hierarchical synthesis: its own cells (submodules excluded),
    how many instances the design has, and the Table I group it counts in; ``label``:
    what the top calls its instance (``ram_weights_0``) or its component's name."""

    name: str
    function: str
    label: str
    group: str
    instances: int
    own: Utilization


@dataclasses.dataclass(frozen=True)
class ComponentEstimate:
    """A design synthesised with its hierarchy kept (``synth_xilinx`` without
    ``-flatten``): every component module and the top's own logic (the glue between
    them, counted in "others")."""

    modules: tuple[ModuleEstimate, ...]
    top: Utilization
    source: str
    seconds: float

    def group(self, group: str) -> Utilization:
        """The sum over ``group``'s modules (each times its instances); "others" also
        holds the top's own logic."""
        parts = [(m.own, m.instances) for m in self.modules if m.group == group]
        if group == "others":
            parts.append((self.top, 1))
        return _summed(parts, f"{self.source}, {group}")

    @property
    def total(self) -> Utilization:
        return _summed([(m.own, m.instances) for m in self.modules] + [(self.top, 1)], f"{self.source}, hierarchical")

    def table(self) -> str:
        """Each module, then the groups and the total, as a fixed-width table."""
        from fireflyp.hdl.hierarchy import GROUPS

        head = f"{'module':<40}{'group':<9}{'n':>3}{'LUT':>8}{'FF':>8}{'DSP':>5}{'BRAM':>6}"

        def line(name, group, n, u):
            return f"{name:<40}{group:<9}{n:>3}{u.lut:>8,}{u.ff:>8,}{u.dsp:>5}{u.bram_tile:>6g}"

        rows = [head] + [line(m.label, m.group, m.instances, m.own) for m in self.modules]
        rows.append(line("(the top's own logic)", "others", 1, self.top))
        rows += [line(f"= {g}", "", "", self.group(g)) for g in GROUPS]
        rows.append(line("= total", "", "", self.total))
        return "\n".join(rows)


def _summed(parts: list, source: str) -> Utilization:
    """The sum of ``(utilization, count)`` parts, each counted ``count`` times."""
    fields = ("lut", "ff", "carry4", "dsp", "ramb18", "ramb36", "lutram")
    return Utilization(**{f: sum(n * getattr(u, f) for u, n in parts) for f in fields}, source=source)


def estimate_components(design, *, timeout: float = 3600) -> ComponentEstimate:
    """Convert ``design`` with its components as modules of their own
    (:func:`fireflyp.hdl.hierarchy.convert_hierarchical`), synthesise it keeping the
    hierarchy, and read each module's own cells from ``stat -json``. Yosys optimises
    inside each module only (a constant input is not propagated into the module), so
    the total can exceed a flat synthesis's: both are in docs/resources.md."""
    import time

    from fireflyp.hdl.hierarchy import convert_hierarchical

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="fireflyp-convert-") as tmp:
        path, modules = convert_hierarchical(design, tmp)
        text = path.read_text()
    with tempfile.TemporaryDirectory(prefix="fireflyp-yosys-") as tmp:
        Path(tmp, path.name).write_text(text)
        script = f"read_verilog {path.name}; synth_xilinx -family xc7 -top {design.name}; "
        script += "tee -q -o stat.json stat -json"
        stat = run_tool([*yosys_command(), "-q", "-p", script], tmp, design.name, timeout, produces="stat.json")
        per_module = json.loads(stat.read_text())["modules"].items()
        cells = {name.lstrip("\\"): m["num_cells_by_type"] for name, m in per_module}
    version = yosys_version()
    names = {m.name for m in modules}
    own = lambda by_type: utilization_from_cells(  # noqa: E731
        {k: v for k, v in by_type.items() if k.lstrip("\\") not in names}, source=f"{version} synth_xilinx"
    )
    top_cells = cells[design.name]
    found = tuple(
        ModuleEstimate(m.name, m.function, m.label, m.group, _instances(cells, m.name), own(cells[m.name]))
        for m in modules
    )
    return ComponentEstimate(found, own(top_cells), f"{version} synth_xilinx", time.perf_counter() - start)


def _instances(cells: dict, module: str) -> int:
    """How many times ``module`` is instantiated, over the whole hierarchy (each module's
    count of it times that module's own instances; components do not nest here)."""
    return sum(by_type.get(module, 0) + by_type.get(f"\\{module}", 0) for by_type in cells.values())
