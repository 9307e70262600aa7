"""The result files the report reads (``fireflyp report``: :mod:`.compare` for the
figures, :mod:`.table2` for the paper's Table II), each as its typed record or None when
the file is not there."""

from __future__ import annotations

from pathlib import Path

from fireflyp.readers import read_json

# the MNIST result files: the FP16 golden model and the board default's RTL, all 10 000 test images
MNIST_GOLDEN, MNIST_RTL = "mnist_fp16_full_test.json", "mnist_rtl_board_full.json"


def load_result(path: Path):
    """A result file's JSON, or None if there is none."""
    return read_json(path, "result file") if path.is_file() else None


def load_episode(path: Path):
    """The RTL control episode a ``fireflyp control eval --rtl --json`` file holds, or None."""
    from fireflyp.workloads.control.results import RtlEpisode

    data = load_result(path)
    return None if data is None else RtlEpisode.from_dict(data, str(path))


def load_mnist(path: Path):
    """The MNIST evaluation a ``fireflyp mnist eval --json`` file holds, or None."""
    from fireflyp.workloads.mnist.results import MnistEvaluation

    data = load_result(path)
    return None if data is None else MnistEvaluation.from_dict(data, str(path))
