"""The exhaustive FP16 check is tied to the design it checked: an edit starts it over."""

import json
import shutil

import pytest

from fireflyp.cosim import exhaustive

pytestmark = pytest.mark.smoke  # part of `make smoke`


@pytest.fixture
def sources(tmp_path, monkeypatch):
    """Copies of the design sources that the key reads, free to edit."""
    copies = {}
    for relative in exhaustive.DESIGN_SOURCES:
        copy = tmp_path / "src" / relative
        copy.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(exhaustive._source_file(relative), copy)
        copies[relative] = copy
    monkeypatch.setattr(exhaustive, "_source_file", lambda relative: copies[relative])
    return copies


def test_editing_a_comment_in_fp16_changes_the_key(sources):
    before = exhaustive.design_key()
    sources["hdl/fp16.py"].write_text(sources["hdl/fp16.py"].read_text() + "\n# a comment\n")
    after = exhaustive.design_key()
    assert before["design_key"] != after["design_key"]
    assert after["sources"] == list(exhaustive.DESIGN_SOURCES) and after["verilator"] == before["verilator"]


def test_a_checkpoint_of_another_design_is_discarded(sources, tmp_path, capsys):
    state_path = tmp_path / "state.json"
    old = exhaustive.design_key()
    state_path.write_text(
        json.dumps({**old, "add": {"done": list(range(256)), "mismatches": 0, "first": []}, "wall_seconds": 300.0})
    )
    resumed = exhaustive._load(state_path, ["add"], old)
    assert len(resumed["add"]["done"]) == 256 and resumed["wall_seconds"] == 300.0  # same design: resume
    sources["hdl/fp16.py"].write_text(sources["hdl/fp16.py"].read_text() + "\n# edited\n")
    fresh = exhaustive._load(state_path, ["add"], exhaustive.design_key())
    assert fresh["add"]["done"] == [] and fresh["wall_seconds"] == 0.0
    assert "starting over" in capsys.readouterr().out


def test_the_committed_result_is_of_the_design_in_this_checkout():
    """docs/results/fp16_exhaustive.json speaks of these sources; after an edit of the
    units, re-run `make verify-fp16-exhaustive` and commit its result."""
    from pathlib import Path

    result = json.loads((Path(__file__).parent.parent / "docs/results/fp16_exhaustive.json").read_text())
    key = exhaustive.design_key()
    assert result["passed"] and all(op["complete"] and op["mismatches"] == 0 for op in result["ops"].values())
    assert all(result["ops"][op]["pairs_checked"] == 1 << 32 for op in exhaustive.OPS)
    if result["verilator"] == key["verilator"] and result["numpy"] == key["numpy"]:
        assert result["design_key"] == key["design_key"], "the units changed since the exhaustive run"


def test_the_latencies_checked_are_part_of_the_key(sources):
    default = exhaustive.design_key()
    assert default["latency"] == exhaustive.latencies() and exhaustive.design_key(exhaustive.latencies()) == default
    deeper = exhaustive.design_key({"add": 6, "mul": 7})
    assert deeper["design_key"] != default["design_key"] and deeper["latency"] == {"add": 6, "mul": 7}


def test_the_pipelined_units_result_if_kept_is_of_this_checkout():
    """docs/results/fp16_exhaustive_pipelined.json: the units at the `pipelined` preset's
    latencies (add 6, mul 7; the DSP adder at the adder's), all 2^32 pairs of each."""
    from pathlib import Path

    path = Path(__file__).parent.parent / "docs/results/fp16_exhaustive_pipelined.json"
    if not path.exists():
        pytest.skip("no exhaustive run of the pipelined units kept")
    result = json.loads(path.read_text())
    key = exhaustive.design_key({"add": 6, "mul": 7})
    assert result["passed"] and result["latency"] == {"add": 6, "mul": 7}  # add_dsp at add's
    assert all(result["ops"][op]["pairs_checked"] == 1 << 32 for op in exhaustive.OPS)
    if result["verilator"] == key["verilator"] and result["numpy"] == key["numpy"]:
        assert result["design_key"] == key["design_key"], "the units changed since the exhaustive run"
