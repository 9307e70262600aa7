"""The paper's resource breakdown (its Table I) beside ours, row by row: forward,
update and the rest.

The paper's engines are one forward and one update engine per layer (16 PEs each);
ours are one psum unit and one plasticity engine shared by the layers, so the paper's
two layers are summed into one row each (docs/resources.md). Ours come from a
hierarchical synthesis, where every component is a module of its own
(:mod:`fireflyp.hdl.hierarchy`): Vivado's ``report_utilization -hierarchical`` of a
board build when one is given (its instances grouped by their module), else Yosys's
per-module figures in ``docs/results/components.json`` (``make bench-components``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .result_files import load_result

# the paper's Table I (LUT, DSP48E1, BRAM tiles), its layers' engines summed: L1 + L2
# forward 2.9 k + 1.6 k LUT, 12 + 3 DSP; L1 + L2 update 3.1 k + 3.2 k LUT, 16 + 16 DSP;
# the rest 0.1 k LUT and 18 BRAM tiles (docs/design.md §6)
PAPER = {
    "forward": {"LUT": 4_500, "DSP": 15, "BRAM tiles": None},
    "update": {"LUT": 6_300, "DSP": 32, "BRAM tiles": None},
    "others": {"LUT": 100, "DSP": None, "BRAM tiles": 18},
}
WHAT = {
    "forward": "psum unit and neuron units",
    "update": "plasticity engine",
    "others": "memories, scheduler, host port, glue",
}
COLUMNS = ("LUT", "FF", "DSP", "BRAM tiles")


@dataclasses.dataclass(frozen=True)
class Row:
    group: str
    ours: dict  # column -> figure (None: not measured)
    paper: dict
    source: str


def rows(results: Path, hierarchical=None) -> list[Row]:
    """Table I's rows with ours; ``hierarchical``: a parsed Vivado
    ``report_utilization -hierarchical`` (:class:`~fireflyp.bitstream.reports.HierarchicalUtilization`)
    to take ours from instead of the Yosys record. Empty when neither exists."""
    if hierarchical is not None:
        groups, source = _from_vivado(hierarchical), f"Vivado report_utilization -hierarchical, {hierarchical.path}"
    else:
        record = load_result(Path(results) / "components.json")
        if record is None:
            return []
        groups = {g: _columns(figures) for g, figures in record["groups"].items()}
        source = f"{record['yosys']}, hierarchy kept, board default {record['design']}, docs/results/components.json"
    return [Row(g, groups[g], PAPER[g], source) for g in PAPER]


def _columns(figures: dict) -> dict:
    return {"LUT": figures["LUT"], "FF": figures["FF"], "DSP": figures["DSP48E1"], "BRAM tiles": figures["BRAM tiles"]}


def _from_vivado(report) -> dict:
    """Vivado's rows summed by group: each instance of a component's module (at any
    depth: on the board the components may sit one level down; they do not nest), and
    the rest of the top (its glue, the board's UART and clocking) in "others"."""
    from fireflyp.hdl.hierarchy import group_of_module

    top = next(r for r in report.rows if r.depth == 0)
    sums = {g: dict.fromkeys(COLUMNS, 0.0) for g in PAPER}
    rest = {c: _value(top, c) for c in COLUMNS}
    for row in report.rows[1:]:
        group = group_of_module(row.module)
        if group is None:
            continue
        for c in COLUMNS:
            sums[group][c] += _value(row, c)
            rest[c] -= _value(row, c)
    for c in COLUMNS:
        sums["others"][c] += rest[c]
    return sums


def _value(row, column: str) -> float:
    if column == "BRAM tiles":
        return (row.ramb36 or 0) + (row.ramb18 or 0) / 2
    return {"LUT": row.lut, "FF": row.ff, "DSP": row.dsp}[column] or 0


def markdown(table: list[Row]) -> str:
    if not table:
        return "no hierarchical synthesis recorded (`make bench-components`, or a Vivado build's reports)\n"
    lines = [
        "| row | ours: " + " | ".join(COLUMNS) + " | paper: LUT | DSP | BRAM tiles |",
        "|---|" + "---:|" * (len(COLUMNS) + 3),
    ]
    for row in table:
        ours = [_show(row.ours.get(c)) for c in COLUMNS]
        paper = [_show(row.paper[c]) for c in ("LUT", "DSP", "BRAM tiles")]
        lines.append(f"| {row.group} ({WHAT[row.group]}) | " + " | ".join(ours + paper) + " |")
    return "\n".join(lines) + f"\n\nours: {table[0].source}\n"


def _show(value) -> str:
    return "" if value is None else f"{value:,.0f}" if float(value).is_integer() else f"{value:g}"
