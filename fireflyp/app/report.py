"""The comparison layer behind ``fireflyp report``: our measured figures beside
the paper's, each with its source, missing ones shown as missing.

Sources, in the order they are looked for:

* accuracy: ``docs/results/mnist_fp16_full_test.json`` (FP16 golden model, 10 k
  test images) and ``docs/results/mnist_rtl_board_full.json`` (the same images on the
  board default's RTL);
* frames/s and cycles: the RTL result, else ``docs/results/latency.json``;
* µs per control step: the shipped ant rule's real episode on the Verilator RTL
  (``docs/results/control/rtl_episode_ant_dir.json``, on the hardware it records; and
  ``docs/results/rtl_episode_ant_board.json``, the board default whose resources the
  table shows, only when the first ran on other hardware); the worst case from
  ``docs/results/latency.json``, labelled "= RTL" only where the RTL ran a step
  with every input active and counted the same cycles;
* resources, power and timing: the Vivado reports found at ``--vivado`` (a report,
  a run folder or a project folder: :mod:`fireflyp.bitstream.discover` picks each
  kind by what the files contain), else the board default's flat Yosys synthesis
  (:func:`.result_files.load_board_flat`: the Pareto grid's board row, else
  ``docs/results/resources.json``) for resources, else missing;
  power only from Vivado (no open-source
  estimate exists).

Every time figure is a cycle count at a clock; host transfers are not included. The
headline MNIST frames/s and control step are given at the configured clock (200 MHz) where
the timing estimate of the configuration they ran on reaches it, at that estimate where it
does not (the records of :data:`.result_files.TIMING_FILES`), and at the
configured clock, said to be assumed (:data:`TIME_CONDITIONS`), where no estimate of it
exists. The board default and the two-stage configuration also get their own rows at
their estimated Fmax. No timing closure exists (no Vivado run here).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from fireflyp.provenance import write_result

from fireflyp.bitstream.discover import VivadoRun, discover, parse_chosen, relative
from .result_files import (
    MNIST_GOLDEN,
    MNIST_RTL,
    estimate_for,
    load_board_flat,
    load_episode,
    load_mnist,
    load_result,
    load_timing,
)

TIME_CONDITIONS = "cycles at an assumed clock, no timing closure, host transfers excluded"
PAPER = {  # FireFly-P, docs/design.md §6
    "MNIST accuracy (%)": 97.5,
    "MNIST frames/s": 32.0,
    "control step (µs)": 8.0,
    "LUT": 10_900,
    "FF": 16_600,
    "BRAM tiles": 20.5,
    "DSP": 47,
    "power (W)": 0.713,
    # the latency the host waits for per step, the paper's control step beside it
    "control step to the answer, board default, at the estimated Fmax (µs)": 8.0,
    "control step to the answer, two-stage configuration, at the estimated Fmax (µs)": 8.0,
}


@dataclasses.dataclass(frozen=True)
class Figure:
    name: str
    ours: float | str | None  # a number, a verdict ("met"), or None when nobody measured it
    source: str  # where ours comes from ("missing" when it is not measured)
    paper: float | None

    def row(self) -> list[str]:
        ours = "missing" if self.ours is None else self.ours if isinstance(self.ours, str) else _show(self.ours)
        paper = "" if self.paper is None else _show(self.paper)
        return [self.name, ours, paper, self.source]


def _show(value: float) -> str:
    return f"{value:,.0f}" if abs(value) >= 100 else f"{value:.4g}"


def gather(results: Path, vivado: "Path | VivadoRun | None" = None, top: str | None = None) -> list[Figure]:
    """Our figures beside the paper's. ``vivado``: a report file, a run or project
    folder (see :mod:`fireflyp.bitstream.discover`), or a run already discovered."""
    results = Path(results)
    figures = []
    golden, rtl = load_mnist(results / MNIST_GOLDEN), load_mnist(results / MNIST_RTL)
    latency = load_result(results / "latency.json")
    add = lambda name, value, source: figures.append(  # noqa: E731
        Figure(name, value, source if value is not None else "missing", PAPER.get(name))
    )

    add(
        "MNIST accuracy (%)",
        None if golden is None else 100 * golden.accuracy,
        f"FP16 golden model, {golden.images}" if golden else "",
    )
    if rtl is not None:
        add(
            "MNIST accuracy on the RTL (%)",
            100 * rtl.accuracy,
            f"Verilator RTL, {rtl.images} (predictions == golden: {rtl.predictions_match_golden})",
        )
        mhz, at = _clock(results, rtl.hardware, rtl.clock_mhz)
        add(
            "MNIST frames/s",
            mhz * 1e6 / rtl.cycles_per_image,
            f"RTL cycle counter, {rtl.images}, T={rtl.timesteps}, P={rtl.lanes}, {_unit_latencies(rtl.hardware)}, {at}",
        )
    else:
        add("MNIST frames/s", None, "")
    episode = load_episode(results / "control" / "rtl_episode_ant_dir.json")
    mhz, at = _clock(results, episode.hardware, episode.clock_mhz) if episode else (0.0, "")
    add(
        "control step (µs)",
        None if episode is None else episode.cycles_per_step_mean / mhz,
        f"RTL cycle counter, shipped ant rule, {episode.steps}-step episode, P={episode.lanes}, "
        f"{_unit_latencies(episode.hardware)}, mean, {at}"
        if episode
        else "",
    )
    board = load_episode(results / "rtl_episode_ant_board.json")  # the configuration the resources below are of
    # when the suite's episode already ran on the board default, that one row says it (the newer rule's)
    if episode is None or board is None or board.hardware != episode.hardware:
        mhz, at = _clock(results, board.hardware, board.clock_mhz) if board else (0.0, "")
        add(
            "control step, board default (µs)",
            None if board is None else board.cycles_per_step_mean / mhz,
            f"RTL cycle counter, shipped ant rule, {board.steps}-step episode, board default "
            f"(P={board.lanes}, {board.hardware['plasticity_pairs']} operator pairs, "
            f"{_unit_latencies(board.hardware)}), mean, {at}"
            if board
            else "",
        )
    if board is not None and board.answer_cycles_mean is not None:
        mhz, at = _clock(results, board.hardware, board.clock_mhz)
        add(
            "control step to the answer, board default (µs)",
            board.answer_cycles_mean / mhz,
            f"RTL cycle counter in the RUN response, shipped ant rule, {board.steps}-step episode, board default, "
            f"mean: the outputs exist, the update beside the last forward pass runs on; {at}",
        )
    _at_estimated_clock(add, results, board, rtl)
    # the first board default (two-stage units), on which the earlier records ran
    _at_estimated_clock(
        add,
        results,
        load_episode(results / "rtl_episode_ant_two_stage.json"),
        rtl,
        timing_file="timing_two_stage.json",
        label="two-stage configuration",
    )
    ant = {r["config"]: r for r in (latency or {}).get("rows", [])}.get("ant")
    if ant is not None:
        measured = "= RTL, measured on a fully active step" if ant.get("worst_equals_rtl") else "model only"
        add(
            "control step, worst case (µs)",
            ant["worst_us"],
            f"cycle model ({measured}), ant {'-'.join(map(str, ant['sizes']))}, P={latency['lanes']}, "
            "every input active "
            f"({TIME_CONDITIONS})",
        )

    run = vivado if isinstance(vivado, VivadoRun) or vivado is None else discover(vivado, top)
    parsed = parse_chosen(run) if run is not None else {}

    def source(kind: str, what: str) -> str:  # only asked for a report that was parsed, so run is not None
        assert run is not None
        chosen = run.chosen[kind]
        return f"Vivado {chosen.tool_version} {what} ({chosen.state}), {relative(chosen.path, run.root)}"

    util = parsed.get("utilization")
    if util is not None:
        for name, res in (("LUT", util.lut), ("FF", util.ff), ("BRAM tiles", util.bram_tile), ("DSP", util.dsp)):
            add(name, None if res is None else res.used, source("utilization", "report_utilization"))
    else:
        flat, src = load_board_flat(results)
        for name, key in (("LUT", "LUT"), ("FF", "FF"), ("BRAM tiles", "BRAM tiles"), ("DSP", "DSP48E1")):
            add(name, (flat or {}).get(key), src)
    hier = parsed.get("hierarchical")
    if hier is not None:  # the paper's Table I: resources by component
        for row in hier.rows:
            if 1 <= row.depth <= 2:
                for name, value in (("LUT", row.lut), ("FF", row.ff), ("DSP", row.dsp)):
                    figures.append(
                        Figure(
                            f"{name}: {row.instance}",
                            value,
                            source("hierarchical", "report_utilization -hierarchical")
                            if value is not None
                            else "missing",
                            None,
                        )
                    )
    power = parsed.get("power")
    add(
        "power (W)",
        None if power is None else power.total_w,
        source("power", f"report_power, confidence {power.confidence}") if power else "",
    )
    timing = parsed.get("timing")
    if timing is not None:
        src = source("timing", "report_timing_summary")
        for name, value in (
            ("WNS (ns)", timing.wns),
            ("TNS (ns)", timing.tns),
            ("WHS (ns)", timing.whs),
            ("THS (ns)", timing.ths),
        ):
            add(name, value, src)
        met = {True: "met", False: "NOT met", None: "not stated"}[timing.constraints_met]
        figures.append(Figure("timing constraints", met, src, None))
    return figures


def _clock(results: Path, hardware: dict | None, clock_mhz: float) -> tuple[float, str]:
    """The clock a record's time figure is given at, and how the source column says it: the
    configured clock where its configuration's timing estimate reaches it, the estimate where
    it does not (the configured clock would overstate the figure), the configured clock named
    as assumed where no estimate of that configuration exists."""
    estimate = estimate_for(results, hardware)
    if estimate is None:
        return clock_mhz, f"{clock_mhz:g} MHz ({TIME_CONDITIONS})"
    if estimate.fmax_mhz >= clock_mhz:
        return clock_mhz, (
            f"{clock_mhz:g} MHz, which its configuration's timing estimate reaches ({estimate.fmax_mhz:g} MHz, "
            f"docs/results/{estimate.file}; an estimate until Vivado closes timing, host transfers excluded)"
        )
    return estimate.fmax_mhz, (
        f"{estimate.fmax_mhz:g} MHz, its configuration's timing estimate (docs/results/{estimate.file}), not the "
        f"configured {clock_mhz:g} MHz (an estimate until Vivado closes timing, host transfers excluded)"
    )


def _unit_latencies(hardware: dict | None) -> str:
    """A record's FP16 unit latencies, as a source names them (a record written before a
    field existed ran with that field's default)."""
    from fireflyp.config import HardwareConfig

    hw = HardwareConfig.from_dict(hardware or {})
    return f"FP16 add/mul latency {hw.add_latency}/{hw.mul_latency}"


def _at_estimated_clock(
    add, results: Path, board, rtl, timing_file: str = "timing.json", label: str = "board default"
) -> None:
    """A configuration's estimated Fmax (``make bench-timing`` for the board default,
    ``timing_file`` for another) and its µs and frames/s at that clock: the figures the
    assumed 200 MHz overstates until timing closes. ``board``: that configuration's RTL
    episode; a record of another configuration is not used."""
    estimate = load_timing(results / timing_file)
    if estimate is None:
        return
    fmax = estimate.fmax_mhz
    add(f"estimated Fmax, {label} (MHz)", fmax, estimate.source())
    if board is not None and estimate.is_of(board.hardware):
        add(
            f"control step, {label}, at the estimated Fmax (µs)",
            board.cycles_per_step_mean / fmax,
            f"RTL cycle counter ({board.cycles_per_step_mean:.0f} cycles per step, shipped ant rule) at {fmax:g} MHz, "
            "the estimated clock",
        )
        if board.answer_cycles_mean is not None:
            add(
                f"control step to the answer, {label}, at the estimated Fmax (µs)",
                board.answer_cycles_mean / fmax,
                f"RTL cycle counter in the RUN response ({board.answer_cycles_mean:.0f} cycles per step to the "
                f"answer, shipped ant rule) at {fmax:g} MHz, the estimated clock; the step's rest (the update "
                f"beside the last forward pass) overlaps the host's transfers",
            )
    if rtl is not None and estimate.is_of(rtl.hardware):
        add(
            f"MNIST frames/s, {label}, at the estimated Fmax",
            fmax * 1e6 / rtl.cycles_per_image,
            f"RTL cycle counter ({rtl.cycles_per_image:.0f} cycles per image, {rtl.images}) at {fmax:g} MHz, "
            "the estimated clock of the configuration it ran on",
        )


def markdown(figures: list[Figure]) -> str:
    lines = ["| figure | ours | paper | source of ours |", "|---|---:|---:|---|"]
    lines += ["| " + " | ".join(f.row()) + " |" for f in figures]
    return "\n".join(lines) + "\n"


def write(
    figures: list[Figure], out: Path, table_ii: list | None = None, table_1: list | None = None
) -> tuple[Path, Path]:
    """``report.md`` (the figures, then the resources by component against the paper's
    Table I, :mod:`.table_i`, and the MNIST comparison of its Table II,
    :mod:`.mnist_comparison`, each when given) and ``report.json`` (the figures)."""
    from .mnist_comparison import markdown as table_ii_markdown
    from .table_i import markdown as table_i_markdown

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md, js = out / "report.md", out / "report.json"
    text = "# fireflyp against the paper\n\n" + markdown(figures)
    if table_1 is not None:
        text += "\n## Resources by component against the paper's Table I\n\n" + table_i_markdown(table_1)
    if table_ii is not None:
        text += "\n## MNIST against the paper's Table II\n\n" + table_ii_markdown(table_ii)
    md.write_text(text)
    write_result(js, [dataclasses.asdict(f) for f in figures])
    return md, js
