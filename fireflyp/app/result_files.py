"""The result files the report reads (``fireflyp report``: :mod:`.compare` for the
figures, :mod:`.mnist_comparison` for the paper's Table II), each as its typed record or None when
the file is not there."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from fireflyp.bitstream.timing import QUOTED_HOP_NS  # the routing figure the report quotes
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


# the timing estimates (``make bench-timing``): the board default's, and the first board
# default's (two-stage units), on which the longest RTL runs were made
TIMING_FILES = ("timing.json", "timing_two_stage.json")


@dataclasses.dataclass(frozen=True)
class TimingEstimate:
    hardware: object  # the HardwareConfig the record's netlist was built from
    fmax_mhz: float  # at QUOTED_HOP_NS
    spread: str  # every routing figure's Fmax, for the source column
    file: str

    def source(self) -> str:
        return (
            f"static timing estimate of the flat Yosys netlist, Artix-7 -1 cell delays, {QUOTED_HOP_NS:.2f} "
            f"ns per hop (MHz: {self.spread}), docs/results/{self.file}; an estimate until Vivado closes timing"
        )

    def is_of(self, hardware: dict | None) -> bool:
        """Whether a result's ``hardware`` is this configuration (compared as configs: a record
        written before a field existed ran with that field's default)."""
        from fireflyp.config import HardwareConfig

        return hardware is not None and HardwareConfig.from_dict(hardware) == self.hardware


def load_timing(path: Path) -> TimingEstimate | None:
    """The estimate a ``benchmarks/timing.py`` record holds for its hardware configuration, or None."""
    from fireflyp.config import HardwareConfig

    timing = load_result(path)
    row = next((r for r in (timing or {}).get("rows", []) if r.get("hardware")), None)
    if row is None:
        return None
    quoted = next(e for e in row["estimates"] if e["per_hop_ns"] == QUOTED_HOP_NS)
    spread = ", ".join(f"{e['fmax_mhz']:g} at {e['per_hop_ns']:.2f}" for e in row["estimates"])
    return TimingEstimate(
        HardwareConfig.from_dict(row["hardware"], where=f"{path}: hardware"), quoted["fmax_mhz"], spread, path.name
    )


def estimate_for(results: Path, hardware: dict | None) -> TimingEstimate | None:
    """The timing estimate of the configuration a result ran on, if one of TIMING_FILES is of it."""
    for name in TIMING_FILES:
        estimate = load_timing(results / name)
        if estimate is not None and estimate.is_of(hardware):
            return estimate
    return None


def load_board_flat(results: Path) -> tuple[dict | None, str]:
    """The board default synthesised flat by Yosys: its resources and where they come from.
    The Pareto grid's board row (``benchmarks/pareto.py``, re-run whenever the board's
    Verilog changes; the row names its commit) where ``pareto.json`` has one of today's
    board default, else ``resources.json``'s (``make bench-resources``); ``(None, "")``
    when neither exists."""
    from fireflyp.config import HardwareConfig, board_hardware

    pareto = load_result(results / "pareto.json") or {}
    for row in pareto.get("configs", []):
        if HardwareConfig.from_dict(row["hardware"], where=f"{results / 'pareto.json'}: hardware") == board_hardware():
            at = f", at {row['commit'][:7]}" if row.get("commit") else ""
            source = f"{pareto['yosys']} synth_xilinx, board default {row['design']} (flat), pareto.json{at}"
            return row["resources"], source
    resources = load_result(results / "resources.json") or {}
    flat = resources.get("board_flat")
    if not flat:
        return None, ""
    source = f"{resources['yosys']} synth_xilinx, board default {flat['design']} (flat), resources.json"
    return flat["resources"], source
