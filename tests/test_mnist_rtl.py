"""The shipped MNIST rule through the accelerator RTL (Verilator): the same
predictions and the same final state as the FP16 golden model, image by image,
and the device's cycles equal to the cycle model's. Slow: ~12 s per image."""

import json
from pathlib import Path

import pytest

RECORDED = Path(__file__).parent.parent / "docs" / "results" / "mnist_rtl_first200.json"


@pytest.mark.slow
def test_first_200_test_images_on_the_rtl_equal_the_golden_model():
    from fireflyp.workloads.mnist.evaluate import evaluate

    result = evaluate(backend="verilator", limit=200, progress=False)
    assert result["count"] == 200
    assert result["predictions_match_golden"]
    assert result["state_mismatches"] == []
    assert result["model_cycles_match"]
    recorded = json.loads(RECORDED.read_text())
    assert result["predictions"] == recorded["predictions"]
    assert result["rtl_cycles_per_image"] == recorded["rtl_cycles_per_image"]
