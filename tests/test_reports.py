"""Vivado report parsers on report files written to cover the format variants of
2018-2025: columns found by name (Prohibited or not), sections by title (synthesis
reports have fewer), `Slice LUTs*`, fractional BRAM, `<0.01`, `NA`, `inf`, blank
cells, CRLF, device names with or without `xc`; malformed reports name file and line."""

import math
import re

import pytest

from fireflyp.bitstream.reports import (HierarchicalUtilization, PowerReport, ReportParseError, TimingReport,
                                        UtilizationReport, parse, parse_hierarchical_utilization, parse_number,
                                        parse_power, parse_timing, parse_utilization)


def _header(version, device, state):
    return f"""Copyright 1986-2022 Xilinx, Inc. All Rights Reserved.
-------------------------------------------------------------------------------------
| Tool Version : Vivado v.{version} (lin64) Build 3671981 Fri Oct 14 04:59:54 MDT 2022
| Date         : Mon Dec 14 12:00:00 2026
| Host         : ci running 64-bit Debian
| Command      : report_utilization -file util.rpt
| Design       : fireflyp_board
| Device       : {device}
| Design State : {state}
-------------------------------------------------------------------------------------
"""


def _table(columns, rows):
    widths = [max(len(str(c)), *(len(str(r[k])) for r in rows)) for k, c in enumerate(columns)]
    border = "+" + "+".join("-" * (w + 2) for w in widths) + "+"
    def line(cells):   # the first column left-aligned (Vivado indents instance names there), the rest right
        return "|" + "|".join(f" {str(c):{'<' if k == 0 else '>'}{w}} " for k, (c, w) in enumerate(zip(cells, widths))) + "|"

    return "\n".join([border, line(columns), border, *(line(r) for r in rows), border]) + "\n"


def utilization_text(prohibited=True, synthesis=False, version="2023.2", device="xc7a35tcpg236-1"):
    cols = ["Site Type", "Used", "Fixed"] + (["Prohibited"] if prohibited else []) + ["Available", "Util%"]
    pad = lambda used, avail, util: [used, "0"] + (["0"] if prohibited else []) + [avail, util]  # noqa: E731
    lut = "Slice LUTs*" if synthesis else "Slice LUTs"
    logic = _table(cols, [[lut, *pad("10893", "20800", "52.37")], ["  LUT as Logic", *pad("10801", "20800", "51.93")],
                          ["Slice Registers", *pad("16620", "41600", "39.95")],
                          ["F7 Muxes", *pad("0", "16300", "0.00")]])
    memory = _table(cols, [["Block RAM Tile", *pad("20.5", "50", "41.00")], ["  RAMB36/FIFO*", *pad("18", "50", "36.00")],
                           ["    RAMB36E1 only", "18", "", *([""] if prohibited else []), "", ""],
                           ["  RAMB18", *pad("5", "100", "5.00")]])
    dsp = _table(cols, [["DSPs", *pad("47", "90", "52.22")], ["  DSP48E1 only", "47", "", *([""] if prohibited else []),
                                                                 "", ""]])
    toc = "Table of Contents\n-----------------\n1. Slice Logic\n2. Memory\n3. DSP\n"
    if synthesis:   # synthesis reports: fewer sections, other numbers
        body = f"1. Slice Logic\n--------------\n\n{logic}\n2. Memory\n---------\n\n{memory}\n3. DSP\n------\n\n{dsp}"
    else:
        body = (f"1. Slice Logic\n--------------\n\n{logic}\n2. Slice Logic Distribution\n---------------------------\n\n"
                + _table(["Site Type", "Used", "Fixed", "Available", "Util%"], [["Slice", "3500", "0", "8150", "42.9"]])
                + f"\n3. Memory\n---------\n\n{memory}\n4. DSP\n------\n\n{dsp}")
    state = "Synthesized" if synthesis else "Routed"
    return _header(version, device, state) + "\nUtilization Design Information\n\n" + toc + "\n" + body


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
    path.write_bytes(utilization_text(prohibited=False, synthesis=True, version="2018.3",
                                      device="7a35tcpg236-1").replace("\n", "\r\n").encode())
    r = parse(path)
    assert isinstance(r, UtilizationReport)
    assert r.lut.used == 10893 and r.bram_tile.used == 20.5 and r.dsp.used == 47   # "Slice LUTs*" found
    assert r.header.device == "7a35tcpg236-1" and r.header.part == "xc7a35tcpg236-1"
    assert r.header.tool_version == "2018.3" and r.header.design_state == "Synthesized"


def hierarchical_text(dsp_column="DSP Blocks"):
    rows = [["fireflyp_board", "(top)", "10893", "10801", "92", "0", "16620", "18", "5", "47"],
            ["  (fireflyp_board)", "(top)", "120", "120", "0", "0", "300", "0", "0", "0"],
            ["  core", "fireflyp_28_128_8", "10773", "10681", "92", "0", "16320", "18", "5", "47"],
            ["    plasticity_unit0", "plasticity_unit", "4000", "4000", "0", "0", "6000", "", "", "32"]]
    cols = ["Instance", "Module", "Total LUTs", "Logic LUTs", "LUTRAMs", "SRLs", "FFs", "RAMB36", "RAMB18", dsp_column]
    return (_header("2020.1", "xc7a35tcpg236-1", "Routed") + "\n1. Utilization by Hierarchy\n"
            "---------------------------\n\n" + _table(cols, rows))


@pytest.mark.parametrize("dsp_column", ["DSP Blocks", "DSP48 Blocks"])
def test_hierarchical_utilization(tmp_path, dsp_column):
    path = tmp_path / "util_hier.rpt"
    path.write_text(hierarchical_text(dsp_column))
    r = parse(path)
    assert isinstance(r, HierarchicalUtilization)
    top, core, plast = r.rows[0], r.by_instance("core"), r.by_instance("plasticity_unit0")
    assert (top.depth, core.depth, plast.depth) == (0, 1, 2)
    assert (core.lut, core.ff, core.ramb36, core.ramb18, core.dsp) == (10773, 16320, 18, 5, 47)
    assert plast.ramb36 is None and plast.dsp == 32      # blank cells stay missing, never 0
    with pytest.raises(KeyError, match="nowhere"):
        r.by_instance("nowhere")


def power_text(total="0.713"):
    summary = _table(["Total On-Chip Power (W)", total],
                     [["Design Power Budget (W)", "Unspecified*"], ["Power Budget Margin (W)", "NA"],
                      ["Dynamic (W)", "0.640"], ["Device Static (W)", "0.073"], ["Effective TJA (C/W)", "5.0"],
                      ["Junction Temperature (C)", "28.6"], ["Confidence Level", "Low"]])
    # the summary table has no header row of its own in Vivado: its first row is the total
    comps = _table(["On-Chip", "Power (W)", "Used", "Available", "Utilization (%)"],
                   [["Clocks", "0.012", "3", "---", "---"], ["Slice Logic", "0.008", "28000", "---", "---"],
                    ["Block RAM", "0.020", "20.5", "50", "41.00"], ["DSPs", "<0.001", "47", "90", "52.22"],
                    ["MMCM", "0.106", "1", "5", "20.00"], ["Static Power", "0.073", "", "", ""],
                    ["Total", total, "", "", ""]])
    return (_header("2024.1", "xc7a35tcpg236-1", "routed") + "\nTable of Contents\n-----------------\n1. Summary\n"
            "1.1 On-Chip Components\n\n1. Summary\n----------\n\n" + summary + "\n1.1 On-Chip Components\n"
            "----------------------\n\n" + comps)


def test_power(tmp_path):
    path = tmp_path / "power.rpt"
    path.write_text(power_text())
    r = parse(path)
    assert isinstance(r, PowerReport)
    assert (r.total_w, r.dynamic_w, r.static_w, r.junction_c, r.confidence) == (0.713, 0.640, 0.073, 28.6, "Low")
    dsp = r.components["DSPs"]
    assert dsp.power_w == 0.001 and dsp.below and dsp.used == 47
    assert r.components["Clocks"].available is None and r.components["Block RAM"].used == 20.5


def timing_text(wns="0.123", met=True):
    verdict = "All user specified timing constraints are met." if met else "Timing constraints are not met."
    return (_header("2022.2", "xc7a35tcpg236-1", "Routed") + """
------------------------------------------------------------------------------------------------
| Design Timing Summary
| ---------------------
------------------------------------------------------------------------------------------------

    WNS(ns)      TNS(ns)  TNS Failing Endpoints  TNS Total Endpoints      WHS(ns)      THS(ns)  THS Failing Endpoints  THS Total Endpoints     WPWS(ns)     TPWS(ns)  TPWS Failing Endpoints  TPWS Total Endpoints
    -------      -------  ---------------------  -------------------      -------      -------  ---------------------  -------------------     --------     --------  ----------------------  --------------------
""" + f"      {wns}       -2.500                     12                 1234        0.045        0.000                      0                 1234        2.000        0.000                       0                   567\n\n\n{verdict}\n" + """

------------------------------------------------------------------------------------------------
| Clock Summary
| -------------
------------------------------------------------------------------------------------------------

Clock             Waveform(ns)         Period(ns)      Frequency(MHz)
-----             ------------         ----------      --------------
sys_clk_pin       {0.000 41.666}       83.333          12.000
  clk_core        {0.000 2.500}        5.000           200.000

""")


def test_timing_met_and_not_met(tmp_path):
    path = tmp_path / "timing.rpt"
    path.write_text(timing_text())
    r = parse(path)
    assert isinstance(r, TimingReport)
    assert (r.wns, r.tns, r.tns_failing_endpoints, r.whs, r.ths) == (0.123, -2.5, 12, 0.045, 0.0)
    assert r.constraints_met is True
    assert [(c.name, c.period_ns, c.frequency_mhz, c.depth) for c in r.clocks] == [
        ("sys_clk_pin", 83.333, 12.0, 0), ("clk_core", 5.0, 200.0, 1)]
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

    from fireflyp.bitstream.compare import gather, markdown, write

    results, vivado = tmp_path / "results", tmp_path / "vivado"
    results.mkdir()
    vivado.mkdir()
    (results / "mnist_fp16_full_test.json").write_text(json.dumps({"accuracy": 0.9814, "count": 10000}))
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
