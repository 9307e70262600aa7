"""What every convertible top of the package is, and the tools around it: the
:class:`Design` record (a MyHDL block and its flat port list), conversion to Verilog
that gives the same text in every process, the key of that text for build caches,
and Verilator lint. The FP16 unit harnesses (:mod:`.units`), the accelerator top
(:mod:`.accelerator`) and the board top (:mod:`.board`) are all :class:`Design` s.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
from pathlib import Path
from typing import Callable

from myhdl import Signal, intbv


@dataclasses.dataclass(frozen=True)
class Port:
    name: str
    width: int
    direction: str  # "in" or "out"


@dataclasses.dataclass(frozen=True)
class Design:
    """A convertible top-level block and its flat port list (clock first)."""

    name: str
    factory: Callable  # factory(**signals) -> MyHDL block instance
    ports: tuple[Port, ...]
    clock: str = "clk"
    # what determines the Verilog completely (elaboration constants + HDL sources):
    # lets a build cache skip the conversion; None: hash the converted Verilog
    source_key: str | None = None

    def signals(self) -> dict:
        return {p.name: Signal(intbv(0)[p.width :]) if p.width > 1 else Signal(bool(0)) for p in self.ports}

    @property
    def inputs(self) -> list[Port]:
        return [p for p in self.ports if p.direction == "in" and p.name != self.clock]

    @property
    def outputs(self) -> list[Port]:
        return [p for p in self.ports if p.direction == "out"]


def hdl_source_key(*constants) -> str:
    """A key that changes whenever the Verilog of a design could: its elaboration
    constants, every HDL source file and the MyHDL version."""
    import hashlib

    import myhdl

    digest = hashlib.sha256(repr(constants).encode() + myhdl.__version__.encode())
    for path in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(path.read_bytes())
    return digest.hexdigest()


def convert(design: Design, out_dir: str | Path, *, testbench: bool = False) -> Path:
    """Write ``<out_dir>/<design.name>.v`` (and MyHDL's cosimulation ``tb_*.v`` if
    ``testbench``); return the Verilog path."""
    import warnings

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    _reset_instance_names()
    instance = design.factory(**design.signals())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "port not used: clk" for latency 0 (see docs/fp16.md)
        instance.convert(hdl="Verilog", path=str(out_dir), name=design.name, testbench=testbench, initial_values=True)
    path = out_dir / f"{design.name}.v"
    path.write_text(deterministic(path.read_text()))
    return path


def _reset_instance_names() -> None:
    """MyHDL names instances (and so the signals in the Verilog) by per-block call
    counters that grow with every elaboration in the process; start them afresh
    so that a design converts to the same text whatever was elaborated before."""
    import myhdl._block
    import myhdl._simulator

    for decorator in myhdl._simulator._blocks:
        decorator.calls = 0
    myhdl._block._name_set.clear()
    myhdl._block._inst_name_set.clear()


_SENSITIVITY = re.compile(r"^(always @\()([^)]*)(\))", re.MULTILINE)


def deterministic(verilog: str) -> str:
    """The same Verilog for the same design in every process: MyHDL orders the
    sensitivity lists of combinational blocks by Python's per-process string
    hashing and stamps the date and output path; sort the former, drop the latter."""

    def sort_list(m):
        names = [n.strip() for n in m.group(2).split(",")]
        if any(n.startswith(("posedge", "negedge")) for n in names):
            return m.group(0)
        return m.group(1) + ", ".join(sorted(names)) + m.group(3)

    lines = [l for l in verilog.splitlines() if not l.startswith(("// Date:", "// File:"))]
    return _SENSITIVITY.sub(sort_list, "\n".join(lines) + "\n")


def lint(verilog: str | Path, library: str | None = None) -> list[str]:
    """``verilator --lint-only -Wall``: the warning lines (empty when clean).
    ``library``: Verilog of modules the design instantiates but does not define
    (vendor primitives); its own warnings are not reported."""
    from fireflyp.tools import verilator

    tool = verilator()
    if tool is None:
        raise FileNotFoundError("verilator not found; install it with: apt-get install verilator")
    verilog = Path(verilog)
    files = [verilog.name]
    if library is not None:
        (verilog.parent / "lint_library.v").write_text(library)
        files.append("lint_library.v")
    out = subprocess.run(
        tool.command("--lint-only", "-Wall", "--top-module", verilog.stem, *files),
        cwd=verilog.parent,
        env=tool.env,
        capture_output=True,
        text=True,
    )
    return [
        line
        for line in (out.stdout + out.stderr).splitlines()
        if line.startswith("%")
        and not line.startswith(("%Error: Exiting due to", *INTENDED))
        and "lint_library.v" not in line
    ]


# Verilator >= 5.02x warns of a register declared with an initial value and assigned in
# a process: that is how MyHDL writes ``initial_values=True``, and the FPGA's
# configuration loads those values on purpose (docs/simulators.md)
INTENDED = ("%Warning-PROCASSINIT",)
