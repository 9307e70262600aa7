"""One typed record for an MNIST evaluation: the JSON file it writes reads back as the
same record, the committed result files read as records, and a file that is not
one is refused by name."""

import dataclasses
import json
from pathlib import Path

import pytest

from fireflyp.workloads.mnist.results import MnistEvaluation

RESULTS = Path(__file__).parent.parent / "docs" / "results"


def golden_evaluation(correct=9, count=10, **changes):
    fields = dict(
        backend="golden",
        engine="torch",
        coeffs="shipped",
        split="test",
        start=0,
        count=count,
        correct=correct,
        timesteps=4,
        plasticity=True,
        encoding="direct",
        wall_seconds=1.5,
        clock_mhz=200.0,
        lanes=8,
        cycles_per_image=869_000.0,
        fps=230.1,
        cycles_source="fireflyp.cycles model",
        predictions=list(range(count)),
    )
    return MnistEvaluation(**{**fields, **changes})


def rtl_evaluation():
    return golden_evaluation(
        backend="verilator",
        engine="rtl",
        workers=2,
        hardware={"lanes": 8},
        predictions_match_golden=True,
        model_cycles_match=True,
        state_mismatches=[],
    )


@pytest.mark.parametrize("make", [golden_evaluation, rtl_evaluation])
def test_the_json_form_reads_back_as_the_same_record(make):
    record = make()
    data = json.loads(json.dumps(record.to_dict()))
    assert MnistEvaluation.from_dict(data) == record
    assert data["accuracy"] == pytest.approx(0.9)


def test_cycle_figures_keep_names_that_say_where_they_come_from():
    assert {"predicted_cycles_per_image", "predicted_fps"} <= set(golden_evaluation().to_dict())
    assert {"rtl_cycles_per_image", "rtl_fps"} <= set(rtl_evaluation().to_dict())
    assert "workers" not in golden_evaluation().to_dict()  # RTL-only fields are left out, not null


def test_exact_is_every_check_of_an_rtl_run():
    assert rtl_evaluation().exact is True
    assert golden_evaluation().exact is None
    broken = MnistEvaluation.from_dict({**rtl_evaluation().to_dict(), "state_mismatches": [{"image": 3}]})
    assert broken.exact is False and "state mismatches: 1" in broken.summary()


def test_images_names_the_whole_split_its_first_images_or_the_range():
    record = rtl_evaluation()
    assert dataclasses.replace(record, start=0, count=10000, split="test").images == "all 10 000 test images"
    assert dataclasses.replace(record, start=0, count=200, split="test").images == "first 200 test images"
    assert dataclasses.replace(record, start=600, count=20, split="validation").images == "validation images 600–619"


@pytest.mark.parametrize("name", ["mnist_fp16_full_test.json", "mnist_rtl_board.json", "mnist_rtl_board_full.json"])
def test_the_committed_results_read_as_records(name):
    data = json.loads((RESULTS / name).read_text())
    record = MnistEvaluation.from_dict(data, name)
    assert record.count == data["count"] and record.accuracy == pytest.approx(data["accuracy"])


def test_a_file_that_is_not_an_evaluation_is_named():
    with pytest.raises(ValueError, match=r"results/x\.json: not an MNIST evaluation: missing backend, engine"):
        MnistEvaluation.from_dict({"accuracy": 0.98, "count": 10}, "results/x.json")
