"""The paper's Table I beside ours in `fireflyp report`: from a Vivado
`report_utilization -hierarchical` of a board build (the components' instances summed
by group, the rest of the top in "others") or from the Yosys record of the
hierarchical synthesis (`make bench-components`)."""

import json

import pytest
from vivado_reports import hierarchical_text, utilization_text

from fireflyp.app import table_i
from fireflyp.bitstream.reports import parse_hierarchical_utilization
from fireflyp.cli import main

pytestmark = pytest.mark.smoke  # part of `make smoke`


def _groups(rows):
    return {row.group: row.ours for row in rows}


def test_vivado_instances_are_summed_by_their_components_group(tmp_path):
    path = tmp_path / "utilization_hierarchical.rpt"
    path.write_text(hierarchical_text())
    rows = table_i.rows(tmp_path, parse_hierarchical_utilization(path))
    ours = _groups(rows)
    # the fake board: 10 893 LUT in all, the plasticity engine's 4 000 of them in one instance
    assert ours["update"] == {"LUT": 4000, "FF": 6000, "DSP": 32, "BRAM tiles": 0}
    assert ours["forward"] == {"LUT": 0, "FF": 0, "DSP": 0, "BRAM tiles": 0}
    assert ours["others"] == {"LUT": 10893 - 4000, "FF": 16620 - 6000, "DSP": 47 - 32, "BRAM tiles": 18 + 5 / 2}
    assert [r.paper["LUT"] for r in rows] == [4500, 6300, 100]
    assert "utilization_hierarchical.rpt" in rows[0].source


def _record(results, groups):
    figures = lambda lut, ff, dsp, bram: {"LUT": lut, "FF": ff, "DSP48E1": dsp, "BRAM tiles": bram}  # noqa: E731
    record = {"design": "fireflyp_x", "yosys": "Yosys 0.70", "groups": {g: figures(*v) for g, v in groups.items()}}
    (results / "components.json").write_text(json.dumps(record))


def test_the_yosys_record_gives_the_rows_and_the_report_prints_them(tmp_path, capsys):
    _record(tmp_path, {"forward": (5000, 900, 8, 0), "update": (7000, 1500, 16, 0), "others": (4000, 9000, 0, 19.5)})
    rows = table_i.rows(tmp_path)
    assert _groups(rows)["update"] == {"LUT": 7000, "FF": 1500, "DSP": 16, "BRAM tiles": 0}
    text = table_i.markdown(rows)
    assert "| update (plasticity engine) | 7,000 | 1,500 | 16 | 0 | 6,300 | 32 |  |" in text
    assert "| others (memories, scheduler, host port, glue) | 4,000 | 9,000 | 0 | 19.5 | 100 |  | 18 |" in text
    assert "docs/results/components.json" in text
    (tmp_path / "utilization.rpt").write_text(utilization_text())
    assert main(["report", "--results", str(tmp_path), "--vivado", str(tmp_path), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "against the paper's Table I:\n| row | ours: LUT" in out
    assert "| forward (psum unit and neuron units) | 5,000" in out
    assert "## Resources by component against the paper's Table I" in (tmp_path / "o" / "report.md").read_text()


def test_without_a_hierarchical_synthesis_the_table_says_so(tmp_path):
    assert table_i.rows(tmp_path) == []
    assert "no hierarchical synthesis recorded" in table_i.markdown([])


def test_the_report_takes_the_board_default_flat_from_the_pareto_grid_then_resources(tmp_path):
    import json

    from fireflyp.app.result_files import load_board_flat
    from fireflyp.config import board_hardware, board_shape

    assert load_board_flat(tmp_path) == (None, "")
    old = {"resources": {"LUT": 17120}, "design": "fireflyp_board"}
    (tmp_path / "resources.json").write_text(json.dumps({"yosys": "Yosys 0.70", "board_flat": old}))
    assert load_board_flat(tmp_path) == (
        {"LUT": 17120},
        "Yosys 0.70 synth_xilinx, board default fireflyp_board (flat), resources.json",
    )
    rows = [
        {"hardware": board_shape(4, 1).to_dict(), "resources": {"LUT": 7960}, "design": "small", "commit": "f" * 40},
        {
            "hardware": board_hardware().to_dict(),
            "resources": {"LUT": 16260},
            "design": "fireflyp_board",
            "commit": "abf2ad7" + "0" * 33,
        },
    ]
    (tmp_path / "pareto.json").write_text(json.dumps({"yosys": "Yosys 0.70", "configs": rows}))
    resources, source = load_board_flat(tmp_path)
    assert resources == {"LUT": 16260} and source.endswith("(flat), pareto.json, at abf2ad7")
