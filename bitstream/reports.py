"""Parsers of Vivado's post-synthesis and post-implementation text reports.

``parse_utilization`` (``report_utilization``), ``parse_hierarchical_utilization``
(``report_utilization -hierarchical``), ``parse_power`` (``report_power``),
``parse_timing`` (``report_timing_summary``), and ``parse``, which detects the
kind. They hold across Vivado 2018-2025 because they never count on positions:
sections are found by title (synthesis reports have fewer, differently numbered
sections), table columns by header name (``Prohibited`` appeared in 2019),
rows by site type with footnote stars dropped (``Slice LUTs*``). Cells may be
fractional (``20.5`` BRAM tiles), ``<0.01``, ``NA``, ``inf``, ``---`` or blank;
line endings may be CRLF. A report that does not have what a parser needs
raises :class:`ReportParseError` naming the file and line.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any, NoReturn


class ReportParseError(ValueError):
    """A report is malformed or of the wrong kind; says which file and line."""

    def __init__(self, path, line: int | None, message: str):
        self.path, self.line = str(path), line
        where = f"{path}:{line}" if line else f"{path}"
        super().__init__(f"{where}: {message}")


# --- cells ------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Number:
    """A numeric cell: ``value`` (None for NA/blank/---), ``below`` for ``<x``."""

    value: float | None
    below: bool = False

    def __float__(self) -> float:
        return math.nan if self.value is None else self.value


_MISSING = {"", "na", "n/a", "---", "--", "-", "unspecified", "unspecified*"}


def parse_number(cell: str) -> Number:
    text = cell.strip().rstrip("*").replace(",", "")
    if text.lower() in _MISSING:
        return Number(None)
    below = text.startswith("<")
    text = text.lstrip("<").strip()
    if text.lower() in ("inf", "+inf", "-inf"):
        return Number(math.inf if not text.startswith("-") else -math.inf)
    try:
        return Number(float(text), below)
    except ValueError:
        raise ValueError(f"not a number: {cell.strip()!r}") from None


# --- common structure -------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ReportHeader:
    tool_version: str | None  # "2022.2"
    device: str | None  # as written, e.g. "7a35tcpg236-1" or "xc7a35tcpg236-1"
    design: str | None
    design_state: str | None  # "Synthesized", "Routed", ...

    @property
    def part(self) -> str | None:
        """The device with the ``xc`` prefix, lower case."""
        if self.device is None:
            return None
        d = self.device.strip().lower()
        return d if d.startswith("xc") else "xc" + d


def header_fields(lines: list[str]) -> dict:
    """The ``| Key : value`` lines at the top of a Vivado report, keys lower case
    (``tool version``, ``date``, ``command``, ``design``, ``device``, ``design state``)."""
    fields: dict[str, str] = {}
    for line in lines[:40]:
        m = re.match(r"^\|\s*([A-Za-z][A-Za-z ]*?)\s*:\s*(.*?)\s*$", line)
        if m:
            fields.setdefault(m.group(1).lower(), m.group(2))
    return fields


def tool_version(fields: dict) -> str | None:
    """``2022.2`` from ``Vivado v.2022.2 (lin64) Build …`` (the text as written if it has no such number)."""
    if "tool version" not in fields:
        return None
    m = re.search(r"v\.?\s*(\d{4}\.\d+(?:\.\d+)?)", fields["tool version"])
    return m.group(1) if m else fields["tool version"]


class _Lines:
    def __init__(self, text: str, path):
        self.lines = text.splitlines()  # CRLF and LF alike
        self.path = path

    def fail(self, line: int | None, message: str) -> NoReturn:
        raise ReportParseError(self.path, line, message)

    def header(self) -> ReportHeader:
        fields = header_fields(self.lines)
        return ReportHeader(
            tool_version(fields), fields.get("device"), fields.get("design"), fields.get("design state")
        )

    def check_complete(self, kind: str) -> None:
        """A report cut short is an error, not a partial result: every section its own
        table of contents lists must be there (reports without a contents list pass)."""
        toc = next((i for i, line in enumerate(self.lines) if line.strip().lower() == "table of contents"), None)
        if toc is None:
            return
        listed = []
        for line in self.lines[toc + 2 :]:  # after the title and its underline
            entry = re.match(r"^\s*\d+(?:\.\d+)*\.?\s+(.+?)\s*$", line)
            if not entry:
                break
            listed.append(entry.group(1))
        for title in listed:
            if self.section(title, start=toc + 2 + len(listed)) is None:
                self.fail(
                    None, f"{kind} report cut short: section {title!r}, listed in its table of contents, is missing"
                )

    def section(self, *titles: str, start: int = 0) -> int | None:
        """Index of the line holding one of ``titles`` as a section title
        (optionally numbered: ``3. Memory``, ``1.1 On-Chip Components``)."""
        pattern = re.compile(
            r"^\s*(?:\|\s*)?(?:\d+(?:\.\d+)*\.?\s+)?(" + "|".join(map(re.escape, titles)) + r")\s*$", re.IGNORECASE
        )
        for i in range(start, len(self.lines) - 1):
            # a title, not its table-of-contents entry: the next line underlines it
            underline = self.lines[i + 1].strip().lstrip("|").strip()
            if pattern.match(self.lines[i]) and len(underline) >= 3 and set(underline) == {"-"}:
                return i
        return None

    def table(self, start: int, what: str, header_is_data: bool = False):
        """The first ``+---+`` table after line ``start``: (header cells, rows of
        (line number, cells, indentation of the first cell)); the header row is
        also the first of ``rows`` when ``header_is_data`` (key/value tables)."""
        i = start
        while i < len(self.lines) and not self.lines[i].lstrip().startswith("+"):
            i += 1
        if i >= len(self.lines):
            self.fail(start + 1, f"no table found for {what}")
        header, rows, widths, closed, borders = None, [], None, False, 0
        while i < len(self.lines):
            line = self.lines[i].rstrip()
            stripped = line.lstrip()
            if stripped.startswith("+"):
                closed, borders = True, borders + 1
                i += 1
                continue
            if not stripped.startswith("|"):
                break
            closed = False
            cells = stripped.strip().strip("|").split("|")
            if header is None:
                header = [c.strip() for c in cells]
                widths = len(header)
                if header_is_data:
                    rows.append((i + 1, header, 0))
            else:
                if len(cells) != widths:
                    self.fail(i + 1, f"{what}: row has {len(cells)} cells, the header {widths}")
                first = cells[0]
                rows.append((i + 1, [c.strip() for c in cells], len(first) - len(first.lstrip())))
            i += 1
        if header is None:
            self.fail(start + 1, f"{what}: table has no header row")
        # the file or the table stops after a row, or right under the header: cut short
        if not closed or borders < (2 if header_is_data else 3):
            self.fail(i, f"{what}: table cut short (no closing +---+ border after line {i})")
        return header, rows


def _column(lines: _Lines, header: list[str], names: tuple[str, ...], what: str, at: int, required=True):
    lowered = [h.lower() for h in header]
    for name in names:
        if name.lower() in lowered:
            return lowered.index(name.lower())
    if required:
        lines.fail(at, f"{what}: no column named {' or '.join(repr(n) for n in names)} (columns: {header})")
    return None


def _number(lines: _Lines, cell: str, line: int, what: str) -> Number:
    try:
        return parse_number(cell)
    except ValueError as err:
        lines.fail(line, f"{what}: {err}")


def _open_section(source, title: str, kind: str) -> tuple[_Lines, int]:
    """The report's lines and the index of its section ``title``; a report
    without it is not of ``kind``."""
    text, path = _read(source)
    lines = _Lines(text, path)
    at = lines.section(title)
    if at is None:
        lines.fail(None, f"no {title!r} section: not a {kind} report")
    lines.check_complete(kind)
    return lines, at


def _read(source) -> tuple[str, object]:
    path = Path(source)
    try:
        return path.read_text(errors="replace"), path
    except OSError as err:
        raise ReportParseError(path, None, f"cannot read the report: {err}") from None


# --- utilization ----------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Resource:
    used: float | None
    available: float | None
    util_percent: float | None = None


@dataclasses.dataclass(frozen=True)
class UtilizationReport:
    header: ReportHeader
    lut: Resource
    ff: Resource
    bram_tile: Resource | None
    ramb36: Resource | None
    ramb18: Resource | None
    dsp: Resource | None
    sites: dict  # every "Site Type" row: name -> Resource
    path: str


_SITE_SECTIONS = ("Slice Logic", "CLB Logic", "Memory", "BLOCKRAM", "DSP", "ARITHMETIC")
_LUT = ("Slice LUTs", "CLB LUTs")
_FF = ("Slice Registers", "CLB Registers", "Register as Flip Flop")


def parse_utilization(source) -> UtilizationReport:
    text, path = _read(source)
    lines = _Lines(text, path)
    sites: dict[str, Any] = {}
    seen = False
    for title in _SITE_SECTIONS:
        at = lines.section(title)
        if at is None:
            continue
        header, rows = lines.table(at, f"section {title!r}")
        site = _column(lines, header, ("Site Type",), f"section {title!r}", at + 1)
        used = _column(lines, header, ("Used",), f"section {title!r}", at + 1)
        avail = _column(lines, header, ("Available",), f"section {title!r}", at + 1)
        util = _column(lines, header, ("Util%",), f"section {title!r}", at + 1, required=False)
        for line, cells, _ in rows:
            name = cells[site].rstrip("*").strip()
            sites.setdefault(
                name,
                Resource(
                    _number(lines, cells[used], line, name).value,
                    _number(lines, cells[avail], line, name).value,
                    None if util is None else _number(lines, cells[util], line, name).value,
                ),
            )
        seen = True
    if not seen:
        lines.fail(None, "no 'Slice Logic'/'CLB Logic' section: not a utilization report")
    lines.check_complete("utilization")

    def find(names, required=False):
        for n in names:
            if n in sites:
                return sites[n]
        if required:
            lines.fail(None, f"no {' or '.join(names)} row in the utilization tables")
        return None

    return UtilizationReport(
        lines.header(),
        find(_LUT, True),
        find(_FF, True),
        find(("Block RAM Tile",)),
        find(("RAMB36/FIFO", "RAMB36")),
        find(("RAMB18",)),
        find(("DSPs", "DSP48E1", "DSP48E2")),
        sites,
        str(path),
    )


_HIERARCHY_COLUMNS = {
    "lut": ("Total LUTs",),
    "ff": ("FFs",),
    "ramb36": ("RAMB36",),
    "ramb18": ("RAMB18",),
    "dsp": ("DSP Blocks", "DSP48 Blocks", "DSPs"),
}  # names across Vivado versions


@dataclasses.dataclass(frozen=True)
class HierarchyRow:
    instance: str
    module: str
    depth: int  # 0 for the top, 1 for its children, ...
    values: dict  # column name -> float or None
    lut: float | None = None
    ff: float | None = None
    ramb36: float | None = None
    ramb18: float | None = None
    dsp: float | None = None

    @classmethod
    def from_values(cls, instance: str, module: str, depth: int, values: dict) -> "HierarchyRow":
        picked = {
            field: next((values[n] for n in names if n in values), None) for field, names in _HIERARCHY_COLUMNS.items()
        }
        return cls(instance, module, depth, values, **picked)


@dataclasses.dataclass(frozen=True)
class HierarchicalUtilization:
    header: ReportHeader
    rows: list
    path: str

    def by_instance(self, name: str) -> HierarchyRow:
        for row in self.rows:
            if row.instance == name:
                return row
        raise KeyError(f"no instance {name!r} in {self.path}")


def parse_hierarchical_utilization(source) -> HierarchicalUtilization:
    lines, at = _open_section(source, "Utilization by Hierarchy", "hierarchical utilization")
    header, rows = lines.table(at, "Utilization by Hierarchy")
    inst = _column(lines, header, ("Instance",), "Utilization by Hierarchy", at + 1)
    mod = _column(lines, header, ("Module",), "Utilization by Hierarchy", at + 1)
    if not rows:
        lines.fail(at + 1, "Utilization by Hierarchy: the table has no rows")
    base = rows[0][2]
    parsed = []
    for line, cells, indent in rows:
        values = {
            header[k]: _number(lines, c, line, header[k]).value for k, c in enumerate(cells) if k not in (inst, mod)
        }
        parsed.append(HierarchyRow.from_values(cells[inst], cells[mod], max(0, (indent - base) // 2), values))
    return HierarchicalUtilization(lines.header(), parsed, str(lines.path))


# --- power -------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class PowerComponent:
    name: str
    power_w: float | None
    below: bool  # the report said "<x"
    used: float | None
    available: float | None


@dataclasses.dataclass(frozen=True)
class PowerReport:
    header: ReportHeader
    total_w: float
    dynamic_w: float | None
    static_w: float | None
    junction_c: float | None
    confidence: str | None
    components: dict  # name -> PowerComponent
    path: str


def parse_power(source) -> PowerReport:
    lines, at = _open_section(source, "Summary", "power")
    _, rows = lines.table(at, "power summary", header_is_data=True)  # a key/value table: no header row
    summary, where = {}, {}
    for line, cells, _ in rows:
        if len(cells) >= 2:
            key = re.sub(r"\s*\(.*?\)\s*", "", cells[0]).strip().lower()  # "Dynamic (W)" -> "dynamic"
            summary[key], where[key] = cells[1], line

    def value(key, required=False):
        if key not in summary:
            if required:
                lines.fail(at + 1, f"power summary: no {key!r} row")
            return None
        return _number(lines, summary[key], where[key], key).value

    total = value("total on-chip power", required=True)
    if total is None:
        lines.fail(where["total on-chip power"], "power summary: the total on-chip power is not a number")
    components = {}
    comp_at = lines.section("On-Chip Components", start=at + 1)
    if comp_at is not None:
        header, rows = lines.table(comp_at, "On-Chip Components")
        name = _column(lines, header, ("On-Chip",), "On-Chip Components", comp_at + 1)
        power = _column(lines, header, ("Power (W)",), "On-Chip Components", comp_at + 1)
        used = _column(lines, header, ("Used",), "On-Chip Components", comp_at + 1, required=False)
        avail = _column(lines, header, ("Available",), "On-Chip Components", comp_at + 1, required=False)
        for line, cells, _ in rows:
            p = _number(lines, cells[power], line, cells[name])
            u = None if used is None else _number(lines, cells[used], line, cells[name]).value
            a = None if avail is None else _number(lines, cells[avail], line, cells[name]).value
            components[cells[name]] = PowerComponent(cells[name], p.value, p.below, u, a)
    confidence = summary.get("confidence level")
    return PowerReport(
        lines.header(),
        total,
        value("dynamic"),
        value("device static"),
        value("junction temperature"),
        confidence.strip() if confidence else None,
        components,
        str(lines.path),
    )


# --- timing ------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Clock:
    name: str
    period_ns: float | None
    frequency_mhz: float | None
    waveform: str
    depth: int  # generated clocks are indented under their source


@dataclasses.dataclass(frozen=True)
class TimingReport:
    header: ReportHeader
    wns: float | None
    tns: float | None
    tns_failing_endpoints: int | None
    whs: float | None
    ths: float | None
    ths_failing_endpoints: int | None
    constraints_met: bool | None  # None when the report states neither
    clocks: list
    path: str

    @property
    def fmax_mhz(self) -> float | None:
        """Estimate for the fastest clock: ``1000 / (period - WNS)``."""
        periods = [c.period_ns for c in self.clocks if c.period_ns]
        if not periods or self.wns is None or not math.isfinite(self.wns):
            return None
        return 1000.0 / (min(periods) - self.wns)


def parse_timing(source) -> TimingReport:
    lines, at = _open_section(source, "Design Timing Summary", "timing summary")
    i = at + 1
    while i < len(lines.lines) and "WNS(ns)" not in lines.lines[i]:
        i += 1
    if i + 2 >= len(lines.lines):
        lines.fail(at + 1, "Design Timing Summary: no WNS(ns) header")
    names = re.split(r"\s{2,}", lines.lines[i].strip())
    k = i + 1
    while k < len(lines.lines) and (set(lines.lines[k].strip()) <= {"-", " "}):
        k += 1
    values = lines.lines[k].split()
    if len(values) != len(names):
        lines.fail(k + 1, f"Design Timing Summary: {len(values)} values under {len(names)} columns")
    row = {}
    for n, v in zip(names, values):
        row[n] = _number(lines, v, k + 1, n).value

    def count(name):
        v = row.get(name)
        return None if v is None else int(v)

    met = None
    rest = "\n".join(lines.lines[k : k + 12]).lower()
    if "timing constraints are not met" in rest:
        met = False
    elif "timing constraints are met" in rest:
        met = True
    clocks = []
    clock_at = lines.section("Clock Summary", start=k)
    if clock_at is not None:
        j = clock_at + 1
        while j < len(lines.lines) and not lines.lines[j].startswith("Clock "):
            j += 1
        j += 2  # the header and its dashes
        pattern = re.compile(r"^(\s*)(\S+)\s+\{([^}]*)\}\s+(\S+)\s+(\S+)\s*$")
        while j < len(lines.lines) and lines.lines[j].strip():
            m = pattern.match(lines.lines[j])
            if not m:
                lines.fail(j + 1, f"Clock Summary: cannot read {lines.lines[j].strip()!r}")
            clocks.append(
                Clock(
                    m.group(2),
                    _number(lines, m.group(4), j + 1, "Period(ns)").value,
                    _number(lines, m.group(5), j + 1, "Frequency(MHz)").value,
                    m.group(3).strip(),
                    len(m.group(1)) // 2,
                )
            )
            j += 1
    return TimingReport(
        lines.header(),
        row.get("WNS(ns)"),
        row.get("TNS(ns)"),
        count("TNS Failing Endpoints"),
        row.get("WHS(ns)"),
        row.get("THS(ns)"),
        count("THS Failing Endpoints"),
        met,
        clocks,
        str(lines.path),
    )


# --- any ---------------------------------------------------------------------------------------------


def parse(source):
    """Detect the kind of report and parse it."""
    text, path = _read(source)
    if "Design Timing Summary" in text:
        return parse_timing(path)
    if "Total On-Chip Power" in text:
        return parse_power(path)
    if "Utilization by Hierarchy" in text:
        return parse_hierarchical_utilization(path)
    if re.search(r"Site Type", text):
        return parse_utilization(path)
    raise ReportParseError(
        path, None, "not a Vivado utilization, hierarchical utilization, power or timing summary report"
    )
