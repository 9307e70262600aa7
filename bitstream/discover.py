"""Finding the Vivado reports of a run by what they contain, not by their names.

``fireflyp report --vivado PATH`` accepts a report file, a run folder
(``<project>.runs/impl_1``, ``synth_1``) or a whole project or build folder. Every
``*.rpt`` below it is classified from its own header: the ``Command`` line
(``report_utilization``, ``report_utilization -hierarchical``, ``report_power``,
``report_timing_summary``), the ``Design``, the ``Design State`` and the ``Date``.
Reports of other commands (DRC, methodology, clock utilization, control sets, IO,
route status) are passed over. Of each kind the report of the most advanced design
state wins (routed over placed over synthesized), then the newest by its date
line; every file not chosen is listed with the reason, so a reader sees which
file each figure came from and which were set aside.

Vivado names the files differently by flow (project mode writes
``<top>_utilization_placed.rpt``, ``<top>_power_routed.rpt``,
``<top>_timing_summary_routed.rpt`` under ``impl_1/`` and
``<top>_utilization_synth.rpt`` under ``synth_1/``; our Tcl writes
``utilization.rpt``, ``power.rpt`` …), which is why names are never relied on.
A folder holding the reports of several designs is an error that lists them,
unless ``top`` picks one.
"""

from __future__ import annotations

import dataclasses
import datetime
import re
from pathlib import Path

from .reports import header_fields, tool_version

KINDS = ("utilization", "hierarchical", "power", "timing")
_COMMANDS = {"report_utilization": "utilization", "report_power": "power", "report_timing_summary": "timing"}
# what a report without a Command line (older or edited files) is recognised by
_TITLES = (
    ("Utilization by Hierarchy", "hierarchical"),
    ("Design Timing Summary", "timing"),
    ("Total On-Chip Power", "power"),
    ("Site Type", "utilization"),
)


@dataclasses.dataclass(frozen=True)
class FoundReport:
    path: Path
    kind: str  # one of KINDS
    design: str | None
    state: str | None  # the header's Design State, as written
    date: datetime.datetime | None
    tool_version: str | None

    @property
    def state_rank(self) -> int:
        """Routed 3, placed 2, synthesized (or optimized, opened) 1, unknown 0."""
        return state_rank(self.state, self.path)

    def describe(self, root: Path) -> str:
        state = self.state or "state unknown"
        when = f", {self.date.strftime('%Y-%m-%d %H:%M')}" if self.date else ""
        return f"{relative(self.path, root)} ({self.kind}, {state}{when})"


def relative(path: Path, root: Path) -> str:
    """``path`` as seen from the folder the user named (the file's name when it is that file)."""
    if path == root:
        return path.name
    try:
        return str(path.relative_to(root))
    except ValueError:
        return str(path)


def state_rank(state: str | None, path: Path | None = None) -> int:
    """How far the design had gone when the report was written; the file name
    (``_routed``, ``_placed``, ``_synth``) only where the header does not say."""
    for text in (state or "", path.name if path is not None else ""):
        low = text.lower()
        if "rout" in low:
            return 3
        if "plac" in low:
            return 2
        if "synth" in low or "optimiz" in low or "open" in low:
            return 1
    return 0


@dataclasses.dataclass(frozen=True)
class VivadoRun:
    """The report chosen for each kind (None when the run has none) and what was passed over."""

    root: Path
    design: str | None
    chosen: dict  # kind -> FoundReport
    passed_over: list  # (path, reason)

    def get(self, kind: str) -> FoundReport | None:
        return self.chosen.get(kind)


class VivadoRunError(ValueError):
    """The folder has no usable report, or reports of several designs."""


def _date(text: str | None) -> datetime.datetime | None:
    if not text:
        return None
    cleaned = re.sub(r"\s+", " ", text.strip())
    for form in ("%a %b %d %H:%M:%S %Y", "%a %d %b %Y %H:%M:%S"):
        try:
            return datetime.datetime.strptime(cleaned, form)
        except ValueError:
            continue
    return None


def classify(path: Path) -> FoundReport | str:
    """A :class:`FoundReport`, or the reason the file is not one of ours."""
    try:
        text = path.read_text(errors="replace")
    except OSError as err:
        return f"cannot read ({err.strerror})"
    fields = header_fields(text.splitlines())
    command = fields.get("command", "").split()
    kind = None
    if command:
        kind = _COMMANDS.get(command[0])
        if kind is None:
            return f"a {command[0]} report"
        if kind == "utilization" and "-hierarchical" in command:
            kind = "hierarchical"
    else:
        kind = next((k for title, k in _TITLES if title in text), None)
        if kind is None:
            return "not a Vivado utilization, power or timing report"
    return FoundReport(
        path, kind, fields.get("design"), fields.get("design state"), _date(fields.get("date")), tool_version(fields)
    )


def discover(path: str | Path, top: str | None = None) -> VivadoRun:
    """Classify every report at or under ``path`` and choose one per kind."""
    root = Path(path)
    if not root.exists():
        raise VivadoRunError(f"{root}: no such file or folder")
    files = [root] if root.is_file() else sorted(p for p in root.rglob("*.rpt") if p.is_file())
    found, passed = [], []
    for file in files:
        result = classify(file)
        if isinstance(result, FoundReport):
            found.append(result)
        else:
            passed.append((file, result))
    if not found:
        what = "the file" if root.is_file() else f"none of the {len(files)} .rpt files"
        raise VivadoRunError(
            f"{root}: {what} is a Vivado utilization, power or timing summary report"
            + "".join(f"\n  {p}: {why}" for p, why in passed[:10])
        )
    designs = sorted({r.design for r in found if r.design})
    if top is not None:
        if top not in designs:
            raise VivadoRunError(
                f"{root}: no reports of design {top!r} (designs found: {', '.join(designs) or 'none'})"
            )
        passed += [(r.path, f"design {r.design}, not {top}") for r in found if r.design not in (None, top)]
        found = [r for r in found if r.design in (None, top)]
    elif len(designs) > 1:
        listing = "\n".join(f"  {d}: {sum(r.design == d for r in found)} report(s)" for d in designs)
        raise VivadoRunError(f"{root}: reports of {len(designs)} designs; choose one with --top:\n{listing}")
    chosen = {}
    for kind in KINDS:
        candidates = sorted(
            (r for r in found if r.kind == kind),
            key=lambda r: (r.state_rank, r.date or datetime.datetime.min, str(r.path)),
            reverse=True,
        )
        if candidates:
            chosen[kind] = candidates[0]
            best = candidates[0]
            for other in candidates[1:]:
                why = (
                    "an earlier design state"
                    if other.state_rank < best.state_rank
                    else "older"
                    if (other.date or datetime.datetime.min) < (best.date or datetime.datetime.min)
                    else "same state and date, another file chosen"
                )
                passed.append((other.path, f"{kind}: {why} than {best.path.name}"))
    return VivadoRun(root, top or (designs[0] if designs else None), chosen, passed)


def parse_chosen(run: VivadoRun) -> dict:
    """The parsed report of each chosen kind (``fireflyp.bitstream.reports`` objects)."""
    from .reports import parse_hierarchical_utilization, parse_power, parse_timing, parse_utilization

    parsers = {
        "utilization": parse_utilization,
        "hierarchical": parse_hierarchical_utilization,
        "power": parse_power,
        "timing": parse_timing,
    }
    return {kind: parsers[kind](report.path) for kind, report in run.chosen.items()}
