"""The comparison layer behind ``fireflyp report``: our measured figures beside
the paper's, each with its source, missing ones shown as missing.

Sources, in the order they are looked for:

* accuracy: ``docs/results/mnist_fp16_full_test.json`` (FP16 golden model, 10 k
  test images) and ``docs/results/mnist_rtl_first200.json`` (the RTL);
* frames/s and cycles: the RTL result, else ``docs/results/latency.json``;
* µs per control step: ``docs/results/latency.json`` (the RTL's cycle counter);
* resources: a Vivado build folder (``utilization.rpt``, ``power.rpt``,
  ``timing_summary.rpt``, parsed by :mod:`fireflyp.bitstream.reports`) if given,
  else ``docs/results/resources_ant_p16.json`` (Yosys), else missing;
* power: a Vivado power report only (no open-source estimate exists).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from fireflyp.provenance import write_result

PAPER = {  # FireFly-P, docs/design.md §6
    "MNIST accuracy (%)": 97.5, "MNIST frames/s": 32.0, "control step (µs)": 8.0, "LUT": 10_900,
    "FF": 16_600, "BRAM tiles": 20.5, "DSP": 47, "power (W)": 0.713,
}


@dataclasses.dataclass(frozen=True)
class Figure:
    name: str
    ours: float | None
    source: str           # where ours comes from ("missing" when it is not measured)
    paper: float | None

    def row(self) -> list[str]:
        ours = "missing" if self.ours is None else _show(self.ours)
        paper = "" if self.paper is None else _show(self.paper)
        return [self.name, ours, paper, self.source]


def _show(value: float) -> str:
    return f"{value:,.0f}" if abs(value) >= 100 else f"{value:.4g}"


def _load(path: Path):
    return json.loads(path.read_text()) if path.is_file() else None


def gather(results: Path, vivado: Path | None = None) -> list[Figure]:
    results = Path(results)
    figures = []
    golden = _load(results / "mnist_fp16_full_test.json")
    rtl = _load(results / "mnist_rtl_first200.json")
    latency = _load(results / "latency.json")
    add = lambda name, value, source: figures.append(  # noqa: E731
        Figure(name, value, source if value is not None else "missing", PAPER.get(name)))

    add("MNIST accuracy (%)", None if golden is None else 100 * golden["accuracy"],
        f"FP16 golden model, {golden['count']} test images" if golden else "")
    if rtl is not None:
        add("MNIST accuracy on the RTL (%)", 100 * rtl["accuracy"],
            f"Verilator RTL, first {rtl['count']} test images (predictions == golden: {rtl['predictions_match_golden']})")
        add("MNIST frames/s", rtl["rtl_fps"], f"RTL cycle counter, T={rtl['timesteps']}, {rtl['clock_mhz']:g} MHz")
    else:
        add("MNIST frames/s", None, "")
    rows = {r["config"]: r for r in (latency or {}).get("rows", [])}
    ant = rows.get("ant")
    add("control step (µs)", None if ant is None else ant["rtl_us_per_step_mean"],
        "RTL cycle counter, ant 28-128-8, P=16, 200 MHz, steady state, random inputs and coefficients" if ant else "")
    if ant is not None:
        add("control step, worst case (µs)", ant["worst_us"], "cycle model (= RTL), every input active")

    util = power = timing = None
    if vivado is not None:
        from .reports import parse_power, parse_timing, parse_utilization

        vivado = Path(vivado)
        util = parse_utilization(vivado / "utilization.rpt") if (vivado / "utilization.rpt").is_file() else None
        power = parse_power(vivado / "power.rpt") if (vivado / "power.rpt").is_file() else None
        timing = parse_timing(vivado / "timing_summary.rpt") if (vivado / "timing_summary.rpt").is_file() else None
    if util is not None:
        src = f"Vivado {util.header.tool_version} report_utilization ({util.header.design_state})"
        for name, res in (("LUT", util.lut), ("FF", util.ff), ("BRAM tiles", util.bram_tile), ("DSP", util.dsp)):
            add(name, None if res is None else res.used, src)
    else:
        yosys = _load(results / "resources_ant_p16.json")
        src = "Yosys synth_xilinx estimate, ant 28-128-8, P=16" if yosys else ""
        f = (yosys or {}).get("figures", {})
        for name, key in (("LUT", "LUT"), ("FF", "FF"), ("BRAM tiles", "BRAM tiles"), ("DSP", "DSP48E1")):
            add(name, f.get(key), src)
    hier_path = None if vivado is None else Path(vivado) / "utilization_hierarchical.rpt"
    if hier_path is not None and hier_path.is_file():   # Table I: resources by component
        from .reports import parse_hierarchical_utilization

        for row in parse_hierarchical_utilization(hier_path).rows:
            if 1 <= row.depth <= 2:
                for name, value in (("LUT", row.lut), ("FF", row.ff), ("DSP", row.dsp)):
                    figures.append(Figure(f"{name}: {row.instance}", value,
                                          "Vivado report_utilization -hierarchical" if value is not None else "missing",
                                          None))
    add("power (W)", None if power is None else power.total_w,
        f"Vivado report_power (confidence {power.confidence})" if power else "")
    if timing is not None:
        add("WNS (ns)", timing.wns, "Vivado report_timing_summary")
    return figures


def markdown(figures: list[Figure]) -> str:
    lines = ["| figure | ours | paper | source of ours |", "|---|---:|---:|---|"]
    lines += ["| " + " | ".join(f.row()) + " |" for f in figures]
    return "\n".join(lines) + "\n"


def write(figures: list[Figure], out: Path) -> tuple[Path, Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md, js = out / "report.md", out / "report.json"
    md.write_text("# fireflyp against the paper\n\n" + markdown(figures))
    write_result(js, [dataclasses.asdict(f) for f in figures])
    return md, js
