"""Vivado report texts in the formats of 2018-2025, for the parser and discovery tests:
header lines as Vivado writes them (tool version, date, command, design, device,
design state), tables with the column variants of the versions."""

DATE = "Mon Dec 14 12:00:00 2026"
DESIGN = "fireflyp_board"


def _header(version, device, state, command="report_utilization -file util.rpt", design=DESIGN, date=DATE):
    lines = [
        "Copyright 1986-2022 Xilinx, Inc. All Rights Reserved.",
        "-------------------------------------------------------------------------------------",
        f"| Tool Version : Vivado v.{version} (lin64) Build 3671981 Fri Oct 14 04:59:54 MDT 2022",
        f"| Date         : {date}",
        "| Host         : ci running 64-bit Debian",
    ]
    if command is not None:
        lines.append(f"| Command      : {command}")
    lines += [f"| Design       : {design}", f"| Device       : {device}"]
    if state is not None:
        lines.append(f"| Design State : {state}")
    lines.append("-------------------------------------------------------------------------------------")
    return "\n".join(lines) + "\n"


def _table(columns, rows):
    widths = [max(len(str(c)), *(len(str(r[k])) for r in rows)) for k, c in enumerate(columns)]
    border = "+" + "+".join("-" * (w + 2) for w in widths) + "+"

    def line(cells):  # the first column left-aligned (Vivado indents instance names there), the rest right
        return (
            "|"
            + "|".join(f" {str(c):{'<' if k == 0 else '>'}{w}} " for k, (c, w) in enumerate(zip(cells, widths)))
            + "|"
        )

    return "\n".join([border, line(columns), border, *(line(r) for r in rows), border]) + "\n"


def utilization_text(
    prohibited=True, synthesis=False, version="2023.2", device="xc7a35tcpg236-1", lut="10893", **header
):
    cols = ["Site Type", "Used", "Fixed"] + (["Prohibited"] if prohibited else []) + ["Available", "Util%"]
    pad = lambda used, avail, util: [used, "0"] + (["0"] if prohibited else []) + [avail, util]  # noqa: E731
    lut_row = "Slice LUTs*" if synthesis else "Slice LUTs"
    logic = _table(
        cols,
        [
            [lut_row, *pad(lut, "20800", "52.37")],
            ["  LUT as Logic", *pad("10801", "20800", "51.93")],
            ["Slice Registers", *pad("16620", "41600", "39.95")],
            ["F7 Muxes", *pad("0", "16300", "0.00")],
        ],
    )
    memory = _table(
        cols,
        [
            ["Block RAM Tile", *pad("20.5", "50", "41.00")],
            ["  RAMB36/FIFO*", *pad("18", "50", "36.00")],
            ["    RAMB36E1 only", "18", "", *([""] if prohibited else []), "", ""],
            ["  RAMB18", *pad("5", "100", "5.00")],
        ],
    )
    dsp = _table(
        cols, [["DSPs", *pad("47", "90", "52.22")], ["  DSP48E1 only", "47", "", *([""] if prohibited else []), "", ""]]
    )
    toc = "Table of Contents\n-----------------\n1. Slice Logic\n2. Memory\n3. DSP\n"
    if synthesis:  # synthesis reports: fewer sections, other numbers
        body = f"1. Slice Logic\n--------------\n\n{logic}\n2. Memory\n---------\n\n{memory}\n3. DSP\n------\n\n{dsp}"
    else:
        body = (
            f"1. Slice Logic\n--------------\n\n{logic}\n2. Slice Logic Distribution\n---------------------------\n\n"
            + _table(["Site Type", "Used", "Fixed", "Available", "Util%"], [["Slice", "3500", "0", "8150", "42.9"]])
            + f"\n3. Memory\n---------\n\n{memory}\n4. DSP\n------\n\n{dsp}"
        )
    header.setdefault("state", "Synthesized" if synthesis else "Routed")
    return _header(version, device, **header) + "\nUtilization Design Information\n\n" + toc + "\n" + body


def hierarchical_text(dsp_column="DSP Blocks", **header):
    rows = [
        ["fireflyp_board", "(top)", "10893", "10801", "92", "0", "16620", "18", "5", "47"],
        ["  (fireflyp_board)", "(top)", "120", "120", "0", "0", "300", "0", "0", "0"],
        ["  core", "fireflyp_28_128_8", "10773", "10681", "92", "0", "16320", "18", "5", "47"],
        ["    plasticity_unit0", "plasticity_unit", "4000", "4000", "0", "0", "6000", "", "", "32"],
    ]
    cols = ["Instance", "Module", "Total LUTs", "Logic LUTs", "LUTRAMs", "SRLs", "FFs", "RAMB36", "RAMB18", dsp_column]
    header = {"state": "Routed", "command": "report_utilization -hierarchical -file util_hier.rpt", **header}
    return (
        _header("2020.1", "xc7a35tcpg236-1", **header) + "\n1. Utilization by Hierarchy\n"
        "---------------------------\n\n" + _table(cols, rows)
    )


def power_text(total="0.713", **header):
    summary = _table(
        ["Total On-Chip Power (W)", total],
        [
            ["Design Power Budget (W)", "Unspecified*"],
            ["Power Budget Margin (W)", "NA"],
            ["Dynamic (W)", "0.640"],
            ["Device Static (W)", "0.073"],
            ["Effective TJA (C/W)", "5.0"],
            ["Junction Temperature (C)", "28.6"],
            ["Confidence Level", "Low"],
        ],
    )
    # the summary table has no header row of its own in Vivado: its first row is the total
    comps = _table(
        ["On-Chip", "Power (W)", "Used", "Available", "Utilization (%)"],
        [
            ["Clocks", "0.012", "3", "---", "---"],
            ["Slice Logic", "0.008", "28000", "---", "---"],
            ["Block RAM", "0.020", "20.5", "50", "41.00"],
            ["DSPs", "<0.001", "47", "90", "52.22"],
            ["MMCM", "0.106", "1", "5", "20.00"],
            ["Static Power", "0.073", "", "", ""],
            ["Total", total, "", "", ""],
        ],
    )
    header = {"state": "routed", "command": "report_power -file power.rpt", **header}
    return (
        _header("2024.1", "xc7a35tcpg236-1", **header) + "\nTable of Contents\n-----------------\n1. Summary\n"
        "1.1 On-Chip Components\n\n1. Summary\n----------\n\n" + summary + "\n1.1 On-Chip Components\n"
        "----------------------\n\n" + comps
    )


def timing_text(wns="0.123", met=True, **header):
    verdict = "All user specified timing constraints are met." if met else "Timing constraints are not met."
    header = {"state": "Routed", "command": "report_timing_summary -max_paths 10 -file timing.rpt", **header}
    return (
        _header("2022.2", "xc7a35tcpg236-1", **header)
        + """
------------------------------------------------------------------------------------------------
| Design Timing Summary
| ---------------------
------------------------------------------------------------------------------------------------

    WNS(ns)      TNS(ns)  TNS Failing Endpoints  TNS Total Endpoints      WHS(ns)      THS(ns)  THS Failing Endpoints  THS Total Endpoints     WPWS(ns)     TPWS(ns)  TPWS Failing Endpoints  TPWS Total Endpoints
    -------      -------  ---------------------  -------------------      -------      -------  ---------------------  -------------------     --------     --------  ----------------------  --------------------
"""
        + f"      {wns}       -2.500                     12                 1234        0.045        0.000                      0                 1234        2.000        0.000                       0                   567\n\n\n{verdict}\n"
        + """

------------------------------------------------------------------------------------------------
| Clock Summary
| -------------
------------------------------------------------------------------------------------------------

Clock             Waveform(ns)         Period(ns)      Frequency(MHz)
-----             ------------         ----------      --------------
sys_clk_pin       {0.000 41.666}       83.333          12.000
  clk_core        {0.000 2.500}        5.000           200.000

"""
    )
