"""`fireflyp report --vivado` on the folders a hardware engineer really has: Vivado
project mode (`<top>_*_placed/routed/synth.rpt` under `.runs/impl_1`, `synth_1`),
non-project mode with our Tcl's names, synthesis only, and two designs in one tree."""

import pytest
from vivado_reports import hierarchical_text, power_text, timing_text, utilization_text

from fireflyp.app.report import gather
from fireflyp.bitstream.discover import VivadoRunError, classify, discover, state_rank
from fireflyp.cli import main

pytestmark = pytest.mark.smoke  # part of `make smoke`

TOP = "fireflyp_board"


def _drc(design=TOP):
    return (
        f"Copyright 1986-2022 Xilinx, Inc. All Rights Reserved.\n---\n| Tool Version : Vivado v.2022.2 (lin64)\n"
        f"| Date         : Mon Dec 14 12:00:00 2026\n| Command      : report_drc -file {design}_drc_routed.rpt\n"
        f"| Design       : {design}\n| Device       : xc7a35tcpg236-1\n---\nReport DRC\n\n1. REPORT SUMMARY\n"
    )


def project_mode(root, top=TOP, synth_lut="11900", placed_lut="10893"):
    """What Vivado 2022.2 writes in project mode after launch_runs impl_1."""
    impl, synth = root / "fireflyp.runs" / "impl_1", root / "fireflyp.runs" / "synth_1"
    impl.mkdir(parents=True)
    synth.mkdir(parents=True)
    (impl / f"{top}_utilization_placed.rpt").write_text(
        utilization_text(
            lut=placed_lut,
            state="Fully Placed",
            design=top,
            command=f"report_utilization -file {top}_utilization_placed.rpt -pb {top}_utilization_placed.pb",
            date="Mon Dec 14 12:30:00 2026",
        )
    )
    (impl / f"{top}_power_routed.rpt").write_text(
        power_text(
            design=top,
            state="routed",
            command=f"report_power -file {top}_power_routed.rpt -pb {top}_power_summary_routed.pb"
            f" -rpx {top}_power_routed.rpx",
            date="Mon Dec 14 12:40:00 2026",
        )
    )
    (impl / f"{top}_timing_summary_routed.rpt").write_text(
        timing_text(
            design=top,
            state="Routed",
            command=f"report_timing_summary -max_paths 10 -report_unconstrained -file "
            f"{top}_timing_summary_routed.rpt -pb {top}_timing_summary_routed.pb",
            date="Mon Dec 14 12:41:00 2026",
        )
    )
    (impl / f"{top}_drc_routed.rpt").write_text(_drc(top))
    (synth / f"{top}_utilization_synth.rpt").write_text(
        utilization_text(
            lut=synth_lut,
            synthesis=True,
            design=top,
            command=f"report_utilization -file {top}_utilization_synth.rpt -pb {top}_utilization_synth.pb",
            date="Mon Dec 14 12:10:00 2026",
        )
    )
    return root


def test_project_folder_picks_each_kind_by_content_and_state(tmp_path):
    run = discover(project_mode(tmp_path / "proj"))
    assert run.design == TOP
    assert run.get("utilization").path.name == f"{TOP}_utilization_placed.rpt"  # placed beats synthesized
    assert run.get("power").path.name == f"{TOP}_power_routed.rpt"
    assert run.get("timing").path.name == f"{TOP}_timing_summary_routed.rpt"
    assert run.get("hierarchical") is None
    passed = {path.name: why for path, why in run.passed_over}
    assert passed[f"{TOP}_drc_routed.rpt"] == "a report_drc report"
    assert "earlier design state" in passed[f"{TOP}_utilization_synth.rpt"]
    figures = {f.name: f for f in gather(tmp_path / "no-results", run)}
    assert figures["LUT"].ours == 10893
    assert "impl_1" in figures["LUT"].source and "Fully Placed" in figures["LUT"].source
    assert figures["power (W)"].ours == 0.713 and f"{TOP}_power_routed.rpt" in figures["power (W)"].source
    assert figures["WNS (ns)"].ours == 0.123 and figures["TNS (ns)"].ours == -2.5
    assert figures["WHS (ns)"].ours == 0.045 and figures["THS (ns)"].ours == 0.0
    assert figures["timing constraints"].ours == "met"
    assert figures["timing constraints"].source.startswith("Vivado 2022.2 report_timing_summary (Routed)")


def test_a_run_folder_and_a_single_file_work_too(tmp_path):
    project_mode(tmp_path / "proj")
    impl = tmp_path / "proj" / "fireflyp.runs" / "impl_1"
    assert set(discover(impl).chosen) == {"utilization", "power", "timing"}
    single = discover(impl / f"{TOP}_power_routed.rpt")
    assert set(single.chosen) == {"power"}


def test_non_project_mode_with_our_tcl_names(tmp_path):
    out = tmp_path / "build"
    out.mkdir()
    (out / "utilization.rpt").write_text(utilization_text(command="report_utilization -file utilization.rpt"))
    (out / "utilization_hierarchical.rpt").write_text(hierarchical_text())
    (out / "power.rpt").write_text(power_text())
    (out / "timing_summary.rpt").write_text(timing_text(wns="-0.420", met=False))
    run = discover(out)
    assert {k: r.path.name for k, r in run.chosen.items()} == {
        "utilization": "utilization.rpt",
        "hierarchical": "utilization_hierarchical.rpt",
        "power": "power.rpt",
        "timing": "timing_summary.rpt",
    }
    figures = {f.name: f for f in gather(tmp_path, run)}
    assert (
        figures["DSP: plasticity_unit0"].ours == 32
        and "utilization_hierarchical.rpt" in figures["DSP: plasticity_unit0"].source
    )
    assert figures["timing constraints"].ours == "NOT met"


def test_synthesis_only_reports_what_it_has(tmp_path, capsys):
    synth = tmp_path / "proj.runs" / "synth_1"
    synth.mkdir(parents=True)
    (synth / f"{TOP}_utilization_synth.rpt").write_text(utilization_text(synthesis=True, lut="12000"))
    assert main(["report", "--results", str(tmp_path), "--vivado", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert f"utilization   proj.runs/synth_1/{TOP}_utilization_synth.rpt (utilization, Synthesized" in out
    assert "no power, timing report found" in out
    assert "| LUT | 12,000 | 10,900 | Vivado 2023.2 report_utilization (Synthesized)" in out
    assert "| power (W) | missing |" in out


def test_two_designs_are_an_error_that_lists_them_unless_top_chooses(tmp_path, capsys):
    project_mode(tmp_path / "a", top="fireflyp_board")
    project_mode(tmp_path / "b", top="other_top", placed_lut="5000")
    with pytest.raises(
        VivadoRunError,
        match=r"reports of 2 designs; choose one with --top:\n  fireflyp_board: 4 "
        r"report\(s\)\n  other_top: 4 report\(s\)",
    ):
        discover(tmp_path)
    assert main(["report", "--results", str(tmp_path), "--vivado", str(tmp_path)]) == 2
    assert "choose one with --top" in capsys.readouterr().err
    run = discover(tmp_path, top="other_top")
    assert run.get("utilization").path.parent.parent.parent.name == "b"
    assert any("design fireflyp_board, not other_top" in why for _, why in run.passed_over)
    with pytest.raises(VivadoRunError, match="no reports of design 'nope'"):
        discover(tmp_path, top="nope")


def test_newest_wins_at_equal_state_and_the_name_only_breaks_silence(tmp_path):
    (tmp_path / "old.rpt").write_text(utilization_text(lut="100", date="Mon Dec 14 09:00:00 2026"))
    (tmp_path / "new.rpt").write_text(utilization_text(lut="200", date="Tue Dec 15 09:00:00 2026"))
    run = discover(tmp_path)
    assert run.get("utilization").path.name == "new.rpt"
    assert "older than new.rpt" in dict((p.name, w) for p, w in run.passed_over)["old.rpt"]
    # no Design State line: the file name says how far the design had gone
    assert state_rank(None, tmp_path / "top_utilization_placed.rpt") == 2
    assert state_rank("Fully Routed") == 3 and state_rank("Synthesized") == 1


def test_files_that_are_not_reports(tmp_path):
    (tmp_path / "notes.rpt").write_text("nothing here\n")
    assert classify(tmp_path / "notes.rpt") == "not a Vivado utilization, power or timing report"
    with pytest.raises(VivadoRunError, match=r"none of the 1 \.rpt files is a Vivado"):
        discover(tmp_path)
    with pytest.raises(VivadoRunError, match="no such file or folder"):
        discover(tmp_path / "missing")
