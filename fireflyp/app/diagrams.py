"""Figures drawn from the package's own objects, so they are right by construction:
the phase timeline from :func:`fireflyp.cycles.timestep_phases`, waveforms from a
real simulation's VCD (and a GTKWave save file naming the same signals), and the
accelerator's block diagram from its geometry and memory inventory. The tutorials
call these; ``make docs-figures`` redraws what they show.
"""

from __future__ import annotations

import re

import dataclasses
from pathlib import Path

from .. import cycles
from ..plotting import pyplot


# --- the phase timeline ------------------------------------------------------------------


def draw_phase_timeline(net, hw, path, *, steps: int = 2, active=None):
    """Two lanes (forward engine, plasticity engine) over ``steps`` steady-state
    timesteps, every bar's length the cycle model's; a phase ends when its longer
    engine is done (dashed lines). Returns the figure's path."""
    plt = pyplot()
    phases = cycles.timestep_phases(net, hw, active, first=False)
    fig, ax = plt.subplots(figsize=(10, 2.6))
    t = 0
    for step in range(steps):
        for phase in phases:
            l = phase.forward_layer
            if l is not None:
                n_out, n_in = net.layer_shape(l)
                pieces = [("input", cycles.input_cycles(net.sizes[0], hw))] if l == 0 else []
                busy = phase.forward - sum(c for _, c in pieces)
                psum = busy - cycles.neuron_cycles(n_out, hw, net.neurons[l])
                pieces += [(f"psum F{l}", psum), (f"neuron F{l}", busy - psum)]
                x = t
                for (label, length), colour in zip(pieces, ("#c7d7ea", "#7fa7d0", "#4a78b0")):
                    ax.broken_barh([(x, length)], (1.1, 0.8), facecolors=colour, edgecolor="black", lw=0.5)
                    ax.text(x + length / 2, 1.5, label, ha="center", va="center", fontsize=7)
                    x += length
            if phase.update_layer is not None:
                u = phase.update_layer
                label = f"U{u}(t-1)" if u > (phase.forward_layer or 0) else f"U{u}"
                begin = t - phase.ahead  # an early update (HardwareConfig.early_update) began in the phase before
                ax.broken_barh([(begin, phase.update)], (0.1, 0.8), facecolors="#f0b27a", edgecolor="black", lw=0.5)
                ax.text(begin + phase.update / 2, 0.5, label, ha="center", va="center", fontsize=7)
            t += phase.cycles
            ax.axvline(t, color="grey", ls="--", lw=0.8)
        ax.text(t, 2.05, f"timestep {step + 1} ends: {t} cycles", ha="right", fontsize=7)
    ax.set_yticks([0.5, 1.5], ["plasticity\nengine", "forward\nengine"])
    ax.set_ylim(0, 2.3)
    ax.set_xlim(0, t * 1.01)
    ax.set_xlabel(f"cycle (steady state; {net.sizes}, P = {hw.lanes}, {hw.plasticity_pairs} operator pairs)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


# --- waveforms from a VCD ----------------------------------------------------------------


@dataclasses.dataclass
class Trace:
    """One signal of a VCD: its full dotted name, width and value changes ``(time, value)``
    (``None`` for x/z)."""

    name: str
    width: int
    changes: list

    def at(self, time: int):
        """The value holding at ``time`` (the last change at or before it)."""
        value = None
        for t, v in self.changes:
            if t > time:
                break
            value = v
        return value


def read_vcd(path, names) -> dict[str, Trace]:
    """The traces of ``names`` (full dotted names such as ``top.scheduler0_0.phase``)
    from the VCD file ``path``; a name the file lacks is an error naming it and the
    file, with the names that end the same way."""
    path = Path(path)
    scope: list[str] = []
    codes: dict[str, list[Trace]] = {}
    declared: dict[str, tuple[str, int]] = {}
    lines = iter(path.read_text().splitlines())
    for line in lines:
        words = line.split()
        if not words:
            continue
        if words[0] == "$scope":
            scope.append(words[2])
        elif words[0] == "$upscope":
            scope.pop()
        elif words[0] == "$var":
            full = ".".join([*scope, words[4]])
            declared[full] = (words[3], int(words[2]))
        elif words[0] == "$enddefinitions":
            break
    missing = [n for n in names if n not in declared]
    if missing:
        hints = {n: sorted(d for d in declared if d.endswith("." + n.rsplit(".", 1)[-1]))[:4] for n in missing}
        raise ValueError(f"{path}: no signal {', '.join(missing)} (signals that end the same: {hints})")
    traces = {n: Trace(n, declared[n][1], []) for n in names}
    for n in names:
        codes.setdefault(declared[n][0], []).append(traces[n])
    time = 0
    for line in lines:
        if not line:
            continue
        if line[0] == "#":
            time = int(line[1:])
            continue
        if line[0] in "bB":
            bits, code = line[1:].split()
        elif line[0] in "01xXzZ":
            bits, code = line[0], line[1:]
        else:
            continue
        value = None if any(c in "xXzZ" for c in bits) else int(bits, 2)
        for trace in codes.get(code, ()):
            trace.changes.append((time, value))
    return traces


def rising_edges(clock: Trace) -> list[int]:
    """Times at which ``clock`` goes 0 -> 1."""
    edges, last = [], 0
    for t, v in clock.changes:
        if v == 1 and last == 0:
            edges.append(t)
        last = v
    return edges


def draw_waveform(
    traces: dict[str, Trace],
    clock: str,
    path,
    *,
    first: int,
    last: int,
    labels: dict | None = None,
    formats: dict | None = None,
    title: str = "",
):
    """Signals sampled at the rising edges ``first``..``last`` of ``clock`` (cycle
    numbers on the x axis): one-bit signals as lines, buses as boxes with their value
    (``formats[name]`` turns a value into its label). Returns the figure's path."""
    plt = pyplot()
    edges = rising_edges(traces[clock])[first : last + 2]
    shown = [n for n in traces if n != clock]
    labels, formats = labels or {}, formats or {}
    fig, ax = plt.subplots(figsize=(11, 0.55 * len(shown) + 0.9))
    chars_per_cycle = 9.0 * 72 / 4.0 / max(len(edges) - 1, 1)  # 9 inches of axis, 6-pt text ~4 pt a character
    for row, name in enumerate(reversed(shown)):
        trace, y = traces[name], row * 1.2
        # cycle i's value: the one just before edge i + 1, which that edge's registers see
        # (the host drives its signals between edges)
        values = [trace.at(t - 1) for t in edges[1:]]
        if trace.width == 1:
            ax.axhline(y, color="#dddddd", lw=0.6, zorder=0)  # the 0 level, so a steady 1 reads as high
            xs, ys = [], []
            for i, v in enumerate(values):
                xs += [first + i, first + i + 1]
                ys += [y + 0.8 * (v or 0)] * 2
            ax.plot(xs, ys, color="#1f4e79", lw=1.2)
        else:
            start = 0
            for i in range(1, len(values) + 1):
                if i == len(values) or values[i] != values[start]:
                    x0, x1 = first + start, first + i
                    ax.fill_between([x0 + 0.08, x1 - 0.08], y, y + 0.8, color="#dbe7f3", edgecolor="#1f4e79", lw=0.8)
                    v = values[start]
                    text = "x" if v is None else formats.get(name, lambda v: f"{v:x}")(v)
                    if len(text) <= chars_per_cycle * (x1 - x0):
                        ax.text((x0 + x1) / 2, y + 0.4, text, ha="center", va="center", fontsize=6)
                    start = i
        ax.text(first - 0.5, y + 0.4, labels.get(name, name.rsplit(".", 1)[-1]), ha="right", va="center", fontsize=8)
    ax.set_xlim(first - 0.2, first + len(edges) - 1)
    ax.set_ylim(-0.3, len(shown) * 1.2)
    ax.set_yticks([])
    ax.set_xlabel("clock cycle")
    for x in range(first, first + len(edges)):
        ax.axvline(x, color="#eeeeee", lw=0.5, zorder=0)
    if title:
        ax.set_title(title, fontsize=9)
    fig.subplots_adjust(left=0.16, right=0.99, bottom=0.7 / (0.55 * len(shown) + 0.9), top=0.92)
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def write_gtkw(vcd, traces: dict[str, Trace], path) -> Path:
    """A GTKWave save file that opens ``vcd`` with ``traces`` shown in this order
    (one-bit signals in binary, buses in hex); every name is one read from the VCD."""
    lines = [f'[dumpfile] "{Path(vcd).name}"', "[timestart] 0"]
    for trace in traces.values():
        if trace.width == 1:
            lines += ["@28", trace.name]
        else:
            lines += ["@22", f"{trace.name}[{trace.width - 1}:0]"]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)


class _Sketch:
    """Rounded boxes with a title and lines of text, and arrows, on an axis in data
    units: what the block diagrams are drawn with."""

    def __init__(self, ax, *, title_pt: float, top: float, first: float, spacing: float):
        from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

        self.ax, self.title_pt, self.top, self.first, self.spacing = ax, title_pt, top, first, spacing
        self._arrow, self._box = FancyArrowPatch, FancyBboxPatch

    @classmethod
    def figure(cls, plt, size, width: float, height: float, **style):
        """A new figure whose blank axis spans ``width`` x ``height`` data units."""
        fig, ax = plt.subplots(figsize=size)
        ax.set_xlim(0, width)
        ax.set_ylim(0, height)
        ax.axis("off")
        return fig, ax, cls(ax, **style)

    def box(self, x, y, w, h, title, lines=(), colour="#dbe7f3"):
        ax = self.ax
        ax.add_patch(self._box((x, y), w, h, boxstyle="round,pad=0.4", fc=colour, ec="#1f4e79", lw=1))
        ax.text(x + w / 2, y + h - self.top, title, ha="center", va="top", fontsize=self.title_pt, weight="bold")
        for i, line in enumerate(lines):
            ax.text(x + w / 2, y + h - self.first - self.spacing * i, line, ha="center", va="top", fontsize=7)

    def arrow(self, a, b, label="", both=False):
        self.ax.add_patch(
            self._arrow(a, b, arrowstyle="<|-|>" if both else "-|>", mutation_scale=10, color="#444444", lw=1)
        )
        if label:
            self.ax.text((a[0] + b[0]) / 2, (a[1] + b[1]) / 2 + 0.8, label, ha="center", fontsize=7, color="#444444")


# --- the block diagram -------------------------------------------------------------------


def draw_block_diagram(geo, memories, path):
    """The accelerator as boxes and arrows: the host port, the scheduler, the input
    stage, the shared psum unit and plasticity engine (their operator counts from the
    geometry), the neuron unit(s) that walk the groups, and every memory with its shape (the
    inventory :func:`fireflyp.hdl.memory.memories_of` took while the top was
    built). SVG when ``path`` ends in ``.svg``. Returns the path."""
    plt = pyplot()

    P, pairs = geo.lanes, geo.plasticity_pairs
    fig, ax, sketch = _Sketch.figure(plt, (12, 7), 120, 70, title_pt=9, top=2, first=5.5, spacing=2.8)
    box, arrow = sketch.box, sketch.arrow

    box(2, 56, 30, 11, "host stream port", ["32-bit cmd / rsp, valid/ready", "docs/protocol.md"], "#e8e8e8")
    box(
        40,
        56,
        38,
        11,
        "scheduler",
        ["phases of fireflyp.cycles, trace-bank parity,", "pending last-layer update, cycle counter"],
        "#e8e8e8",
    )
    box(2, 34, 30, 16, "input stage", ["linear neuron walk over x:", "input trace S0, event list E0"])
    box(
        40,
        34,
        38,
        16,
        "forward engine: psum unit",
        [
            f"{P} lanes, each 1 FP16 mul + 1 add",
            "event-driven (zero inputs skipped),",
            "psum-stationary over output tiles",
        ],
    )
    from ..hdl.accelerator import neuron_units  # the grouping the top builds

    units = len(neuron_units(geo))
    box(
        40,
        8,
        38,
        18,
        f"neuron unit{'s' if units > 1 else ''} ({units})",
        [
            "one walks the input stage and every layer" if units == 1 else "one per neuron kind, each walking",
            "one neuron a cycle: LIF (halving, reset)" if units == 1 else "its groups: LIF (halving, reset)",
            "or linear; trace λS + a into the other",
            "bank; the next layer's event list",
        ],
    )
    box(
        86,
        34,
        32,
        16,
        "plasticity engine",
        [
            f"{P} lanes x {pairs} FP16 mul/add pair(s)",
            "αp + βS_j + γS_i + δ, W + Δ, clip;",
            f"one weight word every {4 // pairs} cycles",
        ],
        "#fbe3cf",
    )
    # "weights 0", "weights 1" -> one line per kind; a group's lane memories
    # ("packed traces 1 lane 0" ...) -> one entry, "8 x 32x16"
    shapes: dict[str, dict[str, list]] = {}
    for m in memories:
        memory = re.sub(r" lane \d+$", "", m.name)
        entry = shapes.setdefault(memory.rstrip("0123456789 "), {}).setdefault(memory, [f"{m.depth}x{m.width}", 0])
        entry[1] += 1
    lines = [
        f"{kind}: " + ", ".join(shape if n == 1 else f"{n} x {shape}" for shape, n in entries.values())
        for kind, entries in shapes.items()
    ]
    box(2, 1, 34, 29, "memories (words x bits)", lines, "#f4f4f4")
    box(
        86,
        8,
        32,
        18,
        "host access",
        ["writes coefficients, input,", "config registers;", "reads W, V, traces, outputs,", "the cycle counter"],
        "#e8e8e8",
    )
    arrow((32, 61), (40, 61), "run / drain / done", both=True)
    arrow((17, 56), (17, 50), "x")
    arrow((32, 42), (40, 42), "E0")
    arrow((59, 56), (59, 50), "F_l start")
    arrow((78, 61), (100, 50), "U_l start")
    arrow((55, 34), (55, 26), "psums")
    arrow((66, 26), (66, 34), "E_l+1")
    arrow((78, 17), (92, 34), "traces S")
    arrow((32, 58), (86, 20), "")
    ax.text(60, 68.5, f"{geo.name}: P = {P}, {pairs} operator pair(s) per plasticity lane", ha="center", fontsize=10)
    fig.tight_layout()
    # text stays text in the SVG; no date and fixed ids, so a redraw of the same design is the same file
    with plt.rc_context({"svg.fonttype": "none", "svg.hashsalt": "fireflyp"}):
        fig.savefig(path, metadata={"Date": None})
    plt.close(fig)
    return Path(path)


# --- the board's clock and UART paths ----------------------------------------------------


def draw_board_paths(built: dict, hw, path):
    """The Cmod A7 board top's clock path (oscillator pin, MMCM with its
    multiplier and dividers, a free-running BUFG, LOCKED synchronised into the reset of
    the bridge and the host port) and its UART path (pins,
    clocks per bit, the byte-to-word bridge into the host stream port), with the
    numbers of the build folder ``built`` (:func:`fireflyp.bitstream.vivado.write_build`).
    Returns the figure's path."""
    plt = pyplot()

    mmcm = built["mmcm"]
    vco = mmcm.f_in_mhz * mmcm.mult / mmcm.divclk
    core = vco / mmcm.out_div
    baud = core * 1e6 / built["clks_per_bit"]
    fig, ax, sketch = _Sketch.figure(plt, (11, 4.2), 110, 42, title_pt=8.5, top=1.5, first=4.6, spacing=2.6)
    box, arrow = sketch.box, sketch.arrow

    box(1, 27, 16, 11, "oscillator", [f"{mmcm.f_in_mhz:g} MHz", "pin L17 (sysclk)"], "#e8e8e8")
    box(
        23,
        27,
        22,
        11,
        "MMCME2",
        [f"x {mmcm.mult:g} / {mmcm.divclk} -> VCO {vco:g} MHz", f"/ {mmcm.out_div:g} -> {core:g} MHz", "LOCKED"],
    )
    box(51, 27, 16, 11, "BUFG", ["core clock,", "free-running"])
    box(
        74,
        18,
        34,
        20,
        "accelerator",
        [
            f"P = {hw.lanes}, {hw.plasticity_pairs} operator pair(s)",
            f"core clock {core:g} MHz (a target:",
            "no timing closure yet)",
            "host stream port",
        ],
        "#fbe3cf",
    )
    box(1, 12, 16, 9, "UART in", ["pin J17 (uart_txd_in)"], "#e8e8e8")
    box(1, 1, 16, 9, "UART out", ["pin J18 (uart_rxd_out)"], "#e8e8e8")
    box(
        23,
        3,
        22,
        16,
        "UART bridge",
        [
            f"{built['clks_per_bit']} clocks per bit",
            f"= {baud:,.0f} baud",
            "4 bytes <-> 1 word, little-endian;",
            "a BREAK restarts the link",
        ],
    )
    box(84, 1, 24, 11, "LEDs", ["A17: heartbeat", "C16: overrun or unlocked"], "#e8e8e8")
    arrow((17, 32.5), (23, 32.5), "12 MHz")
    arrow((45, 32.5), (51, 32.5))
    arrow((67, 32.5), (74, 32.5), "clk")
    arrow((34, 27), (34, 19), "LOCKED, 2 flops: reset")
    arrow((17, 16), (23, 16), "bits")
    arrow((23, 5.5), (17, 5.5), "bits")
    arrow((45, 15), (74, 23), "cmd words")
    arrow((74, 20), (45, 9), "rsp words")
    ax.text(55, 41, f"{built['top']}", ha="center", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)
