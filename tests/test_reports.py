"""Vivado report parsers on report files written to cover the format variants of
2018-2025: columns found by name (Prohibited or not), sections by title (synthesis
reports have fewer), `Slice LUTs*`, fractional BRAM, `<0.01`, `NA`, `inf`, blank
cells, CRLF, device names with or without `xc`; malformed reports name file and line."""

import math
import re

import pytest

from fireflyp.bitstream.reports import (
    HierarchicalUtilization,
    PowerReport,
    ReportParseError,
    TimingReport,
    UtilizationReport,
    parse,
    parse_number,
    parse_power,
    parse_timing,
    parse_utilization,
)
from vivado_reports import hierarchical_text, power_text, timing_text, utilization_text

pytestmark = pytest.mark.smoke  # part of `make smoke`


def test_utilization_routed_2023(tmp_path):
    path = tmp_path / "util.rpt"
    path.write_text(utilization_text())
    r = parse_utilization(path)
    assert isinstance(r, UtilizationReport)
    assert (r.lut.used, r.lut.available, r.ff.used) == (10893, 20800, 16620)
    assert (r.bram_tile.used, r.ramb36.used, r.ramb18.used, r.dsp.used, r.dsp.available) == (20.5, 18, 5, 47, 90)
    assert r.header.tool_version == "2023.2" and r.header.part == "xc7a35tcpg236-1"
    assert r.header.design_state == "Routed" and r.sites["LUT as Logic"].used == 10801


def test_utilization_synthesis_2018_crlf_no_prohibited_no_xc(tmp_path):
    path = tmp_path / "synth_util.rpt"
    path.write_bytes(
        utilization_text(prohibited=False, synthesis=True, version="2018.3", device="7a35tcpg236-1")
        .replace("\n", "\r\n")
        .encode()
    )
    r = parse(path)
    assert isinstance(r, UtilizationReport)
    assert r.lut.used == 10893 and r.bram_tile.used == 20.5 and r.dsp.used == 47  # "Slice LUTs*" found
    assert r.header.device == "7a35tcpg236-1" and r.header.part == "xc7a35tcpg236-1"
    assert r.header.tool_version == "2018.3" and r.header.design_state == "Synthesized"


@pytest.mark.parametrize("dsp_column", ["DSP Blocks", "DSP48 Blocks"])
def test_hierarchical_utilization(tmp_path, dsp_column):
    path = tmp_path / "util_hier.rpt"
    path.write_text(hierarchical_text(dsp_column))
    r = parse(path)
    assert isinstance(r, HierarchicalUtilization)
    top, core, plast = r.rows[0], r.by_instance("core"), r.by_instance("plasticity_unit0")
    assert (top.depth, core.depth, plast.depth) == (0, 1, 2)
    assert (core.lut, core.ff, core.ramb36, core.ramb18, core.dsp) == (10773, 16320, 18, 5, 47)
    assert plast.ramb36 is None and plast.dsp == 32  # blank cells stay missing, never 0
    with pytest.raises(KeyError, match="nowhere"):
        r.by_instance("nowhere")


def test_power(tmp_path):
    path = tmp_path / "power.rpt"
    path.write_text(power_text())
    r = parse(path)
    assert isinstance(r, PowerReport)
    assert (r.total_w, r.dynamic_w, r.static_w, r.junction_c, r.confidence) == (0.713, 0.640, 0.073, 28.6, "Low")
    dsp = r.components["DSPs"]
    assert dsp.power_w == 0.001 and dsp.below and dsp.used == 47
    assert r.components["Clocks"].available is None and r.components["Block RAM"].used == 20.5


def test_timing_met_and_not_met(tmp_path):
    path = tmp_path / "timing.rpt"
    path.write_text(timing_text())
    r = parse(path)
    assert isinstance(r, TimingReport)
    assert (r.wns, r.tns, r.tns_failing_endpoints, r.whs, r.ths) == (0.123, -2.5, 12, 0.045, 0.0)
    assert r.constraints_met is True
    assert [(c.name, c.period_ns, c.frequency_mhz, c.depth) for c in r.clocks] == [
        ("sys_clk_pin", 83.333, 12.0, 0),
        ("clk_core", 5.0, 200.0, 1),
    ]
    assert r.fmax_mhz == pytest.approx(1000 / (5.0 - 0.123))
    path.write_text(timing_text(wns="-0.420", met=False))
    assert parse_timing(path).constraints_met is False and parse_timing(path).wns == -0.42
    path.write_text(timing_text(wns="inf"))
    assert parse_timing(path).wns == math.inf and parse_timing(path).fmax_mhz is None


def test_numbers():
    assert parse_number(" <0.01 ").below and parse_number("<0.01").value == 0.01
    assert parse_number("NA").value is None and parse_number("").value is None and parse_number("---").value is None
    assert parse_number("20.5").value == 20.5 and parse_number("1,234").value == 1234
    with pytest.raises(ValueError, match="not a number"):
        parse_number("lots")


def test_malformed_reports_name_file_and_line(tmp_path):
    bad_cell = tmp_path / "bad_cell.rpt"
    bad_cell.write_text(utilization_text().replace("| 16620 |", "|  many |"))
    with pytest.raises(ReportParseError, match=r"bad_cell\.rpt:\d+: Slice Registers: not a number: 'many'"):
        parse_utilization(bad_cell)
    short_row = tmp_path / "short_row.rpt"
    short_row.write_text(re.sub(r"(\| DSPs\s+\|)", r"\1 x |", power_text(), count=1))
    with pytest.raises(ReportParseError, match=r"short_row\.rpt:\d+: On-Chip Components: row has"):
        parse_power(short_row)
    wrong = tmp_path / "notes.txt"
    wrong.write_text("hello\r\nworld\r\n")
    with pytest.raises(ReportParseError, match="notes.txt: not a Vivado"):
        parse(wrong)
    with pytest.raises(ReportParseError, match="not a power report"):
        parse_power(wrong)
    no_total = tmp_path / "no_total.rpt"
    no_total.write_text(power_text(total="NA"))
    with pytest.raises(ReportParseError, match=r"no_total\.rpt:\d+: power summary: the total"):
        parse_power(no_total)
    with pytest.raises(ReportParseError, match="cannot read"):
        parse(tmp_path / "missing.rpt")


def test_report_puts_sources_beside_the_paper(tmp_path):
    import json

    from test_mnist_results import golden_evaluation

    from fireflyp.app.report import gather, markdown, write

    results, vivado = tmp_path / "results", tmp_path / "vivado"
    results.mkdir()
    vivado.mkdir()
    golden = golden_evaluation(correct=9814, count=10000)
    (results / "mnist_fp16_full_test.json").write_text(json.dumps(golden.to_dict()))
    (vivado / "utilization.rpt").write_text(utilization_text())
    (vivado / "power.rpt").write_text(power_text())
    (vivado / "utilization_hierarchical.rpt").write_text(hierarchical_text())
    figures = {f.name: f for f in gather(results, vivado)}
    assert figures["DSP: plasticity_unit0"].ours == 32 and figures["LUT: core"].ours == 10773
    assert figures["MNIST accuracy (%)"].ours == 98.14 and figures["MNIST accuracy (%)"].paper == 97.5
    assert figures["LUT"].ours == 10893 and "Vivado 2023.2" in figures["LUT"].source
    assert figures["power (W)"].ours == 0.713 and "confidence Low" in figures["power (W)"].source
    assert figures["MNIST frames/s"].ours is None and figures["MNIST frames/s"].source == "missing"
    table = markdown(list(figures.values()))
    assert "| MNIST frames/s | missing | 32 | missing |" in table and "| LUT | 10,893 | 10,900 |" in table
    md, js = write(list(figures.values()), tmp_path / "out")
    assert md.read_text().startswith("# fireflyp against the paper") and json.loads(js.read_text())


@pytest.mark.parametrize("cut_at", ["| Slice Registers", "2. Memory\n---", "| DSPs", "3. DSP\n---", "|   RAMB18"])
def test_a_report_cut_short_is_an_error_not_a_partial_result(tmp_path, cut_at):
    """Cut inside a table (no closing border) or before a section its contents list: no figures."""
    text = utilization_text(synthesis=True)
    path = tmp_path / "cut.rpt"
    path.write_text(text[: text.index(cut_at, text.index("1. Slice Logic\n---"))])
    with pytest.raises(ReportParseError, match=r"cut\.rpt(:\d+)?: .*(cut short)"):
        parse_utilization(path)


def test_a_power_report_cut_short_is_refused(tmp_path):
    text = power_text()
    path = tmp_path / "power_cut.rpt"
    path.write_text(text.rstrip("\n").rsplit("\n", 1)[0] + "\n")  # the last table's closing border gone
    with pytest.raises(ReportParseError, match="power_cut.rpt.*cut short"):
        parse_power(path)


def test_table_ii_sets_the_paper_row_beside_ours_and_says_what_is_missing(tmp_path):
    import json

    from test_mnist_results import golden_evaluation, rtl_evaluation

    from fireflyp.app import mnist_comparison
    from fireflyp.app.result_files import MNIST_GOLDEN, MNIST_RTL

    (tmp_path / MNIST_GOLDEN).write_text(json.dumps(golden_evaluation(correct=9801, count=10000).to_dict()))
    (tmp_path / MNIST_RTL).write_text(json.dumps(rtl_evaluation().to_dict()))
    rows = mnist_comparison.rows(tmp_path)
    prior = len(mnist_comparison.PRIOR_ROWS)
    assert prior == 6
    assert [r.work for r in rows[prior:]] == ["FireFly-P", "fireflyp, FP16 golden model", "fireflyp, RTL"]
    paper = rows[prior]
    assert paper.accuracy_pct == 97.5 and paper.fps == 32 and "as reported in the paper" in paper.source
    assert rows[prior + 1].accuracy_pct == pytest.approx(98.01) and rows[prior + 2].accuracy_pct == pytest.approx(90.0)
    assert all("as printed in the paper's Table II" in r.source and '"' in r.source for r in rows[:prior])
    text = mnist_comparison.markdown(rows)
    assert "| fireflyp, RTL |" in text and "at an assumed" in text  # no timing record beside these results
    # the paper's "forward / learning" pairs, with — where it gives none
    assert "| 317 / 61 |" in text and "| 1.89 / — |" in text and "| — / — |" in text and "| 32 |" in text
    assert [r.work for r in mnist_comparison.rows(tmp_path / "nothing")][prior:] == ["FireFly-P"]  # nothing else


def test_the_report_gives_the_board_default_at_its_estimated_clock(tmp_path):
    """With docs/results/timing.json beside the RTL results, the report adds the estimated
    Fmax and the control step and MNIST frames/s at it, from the same cycle counts."""
    import json
    import shutil
    from pathlib import Path

    from fireflyp.app.report import gather

    shipped = Path(__file__).parents[1] / "docs" / "results"
    for name in (
        "timing.json",
        "rtl_episode_ant_board.json",
        "timing_two_stage.json",
        "rtl_episode_ant_two_stage.json",
        "mnist_rtl_board_full.json",
    ):
        shutil.copy(shipped / name, tmp_path / name)
    figures = {f.name: f for f in gather(tmp_path)}
    for timing, episode, label in (
        ("timing.json", "rtl_episode_ant_board.json", "board default"),
        ("timing_two_stage.json", "rtl_episode_ant_two_stage.json", "two-stage configuration"),
    ):
        fmax = json.loads((shipped / timing).read_text())["rows"][-1]["estimates"][1]["fmax_mhz"]
        record = json.loads((shipped / episode).read_text())
        assert figures[f"estimated Fmax, {label} (MHz)"].ours == fmax
        assert figures[f"control step, {label}, at the estimated Fmax (µs)"].ours == pytest.approx(
            record["cycles_per_step_mean"] / fmax
        )
        assert figures[f"control step to the answer, {label}, at the estimated Fmax (µs)"].ours == pytest.approx(
            record["answer_cycles_mean"] / fmax
        )
    # the MNIST run's frames/s at the estimate of the configuration it ran on, and no other
    from fireflyp.config import HardwareConfig

    mnist = HardwareConfig.from_dict(json.loads((shipped / "mnist_rtl_board_full.json").read_text())["hardware"])
    at = [name for name in figures if name.startswith("MNIST frames/s,") and "estimated" in name]
    # the headline figure too: the configured 200 MHz only where the estimate reaches it
    assert len(at) == 1 and figures[at[0]].ours == pytest.approx(figures["MNIST frames/s"].ours)
    assert "not the configured 200 MHz" in figures["MNIST frames/s"].source
    two_stage = json.loads((shipped / "timing_two_stage.json").read_text())["rows"][-1]["hardware"]
    two_stage = HardwareConfig.from_dict(two_stage)
    assert ("two-stage" in at[0]) == (mnist == two_stage)
    # Table II gives the same run at the same clock
    from fireflyp.app import mnist_comparison

    rtl_row = next(r for r in mnist_comparison.our_rows(tmp_path) if r.work == "fireflyp, RTL")
    assert rtl_row.fps == pytest.approx(figures[at[0]].ours) and rtl_row.clock_mhz < 200
    assert "at the estimated Fmax of its configuration" in rtl_row.source
    for timing in ("timing.json", "timing_two_stage.json"):  # no estimate: no such rows, nothing invented
        (tmp_path / timing).unlink()
    without = {f.name: f for f in gather(tmp_path)}
    assert not any("estimated" in name for name in without)
    assert "assumed clock" in without["MNIST frames/s"].source  # the configured clock, said to be assumed
    assert without["MNIST frames/s"].ours > figures["MNIST frames/s"].ours


def test_report_outside_the_checkout_finds_its_results(tmp_path, monkeypatch):
    """Run from another folder, `fireflyp report` reads the checkout's docs/results."""
    from fireflyp.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["report", "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "report.json").is_file()
