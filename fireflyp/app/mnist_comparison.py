"""The paper's comparison table for MNIST (its Table II, "edge-computing SNN hardware
on MNIST"): the six prior designs and the paper's own row as the paper prints them,
each with the work the paper cites (docs/design.md §6), and ours from the measured
result files. The paper gives prior designs' frames/s as forward / learning where
they learn on chip; FireFly-P gives one end-to-end figure, its forward pass and its
update running side by side."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .result_files import MNIST_GOLDEN, MNIST_RTL, estimate_for, load_mnist

RULE = "four-term plasticity (α, β, γ, δ per synapse), coefficients optimised offline"


@dataclasses.dataclass(frozen=True)
class Row:
    work: str
    platform: str
    learning_rule: str
    network: str
    accuracy_pct: float | None
    fps: float | None
    clock_mhz: float | None
    source: str
    learning_fps: float | None = None  # frames/s while learning (None: not given)
    split_fps: bool = False  # fps is the forward figure of a "forward / learning" pair


_AS_PRINTED = "as printed in the paper's Table II"


PAPER_ROW = Row(
    "FireFly-P",
    "Cmod A7-35T (xc7a35t)",
    RULE,
    "784-1024-10",
    97.5,
    32.0,
    200.0,
    "as reported in the paper (docs/design.md §6); end to end, forward and update pipelined",
)


def _prior(work, rule, network, accuracy, fps, learning_fps, mhz, citation) -> Row:
    return Row(
        work,
        "— (not in the table)",
        rule,
        network,
        accuracy,
        fps,
        mhz,
        f"{_AS_PRINTED}; {citation}",
        learning_fps,
        split_fps=True,
    )


# the paper's prior-work rows, in its order; frames/s forward, then learning (None: not given)
PRIOR_ROWS: tuple[Row, ...] = (
    _prior(
        "Yousefzadeh et al. 2018",
        "stochastic STDP, 1-bit weights",
        "784-6400-10",
        95.7,
        None,
        None,
        100,
        '"On practical issues for stochastic STDP hardware with 1-bit synaptic weights", '
        "Frontiers in Neuroscience 12:665",
    ),
    _prior(
        "Li et al. 2021",
        "pair-based STDP",
        "784-200-100-10",
        92.93,
        317,
        61,
        100,
        '"A fast and energy-efficient SNN processor with adaptive clock/event-driven computation scheme and '
        'online learning", IEEE TCAS-I 68(4):1543-1552',
    ),
    _prior(
        "Neil & Liu 2014 (Minitaur)",
        "persistent contrastive divergence",
        "784-500-500-10",
        92,
        1.89,
        None,
        75,
        '"Minitaur, an event-driven FPGA-based spiking network accelerator", IEEE TVLSI 22(12):2621-2628',
    ),
    _prior(
        "Wang et al. 2017",
        "pair-based STDP",
        "784-800",
        89.1,
        0.12,
        0.06,
        120,
        '"Energy efficient parallel neuromorphic architectures with approximate arithmetic on FPGA", '
        "Neurocomputing 221:146-158",
    ),
    _prior(
        "Ma et al. 2017 (Darwin)",
        "persistent contrastive divergence",
        "784-500-500-10",
        93.8,
        6.25,
        None,
        25,
        '"Darwin: a neuromorphic hardware co-processor based on spiking neural networks", '
        "J. Systems Architecture 77:43-51",
    ),
    _prior(
        "He et al. 2021",
        "triplet reward-modulated STDP",
        "784-2048-100",
        93,
        30,
        22.5,
        200,
        '"A low-cost FPGA implementation of spiking extreme learning machine with on-chip reward-modulated '
        'STDP learning", IEEE TCAS-II 69(3):1657-1661',
    ),
)


def our_rows(results: Path) -> list[Row]:
    """Ours: the FP16 golden model's accuracy on the whole test set, and the RTL's
    (its images, its frames/s from the device's cycle counter) where those files exist,
    each at the estimated Fmax of the configuration it ran on where a timing record is of
    it (else at its assumed clock, and the source says so)."""
    rows = []
    golden_path, rtl_path = Path(results, MNIST_GOLDEN), Path(results, MNIST_RTL)
    golden, rtl = load_mnist(golden_path), load_mnist(rtl_path)
    if golden is not None:
        mhz, fps, clock = _clock(results, golden)
        rows.append(
            Row(
                "fireflyp, FP16 golden model",
                f"bit-exact model of the RTL, P={golden.lanes}",
                RULE,
                "784-1024-10",
                100 * golden.accuracy,
                fps,
                mhz,
                f"{golden_path.name}: {golden.images}, T={golden.timesteps}; frames/s: the "
                f"cycle model on their activity, {clock}",
            )
        )
    if rtl is not None:
        mhz, fps, clock = _clock(results, rtl)
        rows.append(
            Row(
                "fireflyp, RTL",
                f"Verilator simulation, P={rtl.lanes}, not built",
                RULE,
                "784-1024-10",
                100 * rtl.accuracy,
                fps,
                mhz,
                f"{rtl_path.name}: {rtl.images}, predictions == golden: "
                f"{rtl.predictions_match_golden}; frames/s: the device's cycle counter, {clock}",
            )
        )
    return rows


def _clock(results: Path, evaluation) -> tuple[float, float, str]:
    """(MHz, frames/s, what the clock is) for an MNIST evaluation's cycles per image."""
    estimate = estimate_for(results, evaluation.hardware)
    if estimate is None:
        return (
            evaluation.clock_mhz,
            evaluation.fps,
            f"at an assumed {evaluation.clock_mhz:g} MHz (no timing record of its configuration)",
        )
    return (
        estimate.fmax_mhz,
        estimate.fmax_mhz * 1e6 / evaluation.cycles_per_image,
        f"at the estimated Fmax of its configuration ({estimate.source()})",
    )


def rows(results: Path) -> list[Row]:
    return [*PRIOR_ROWS, PAPER_ROW, *our_rows(results)]


def _number(value: float | None) -> str:
    """As the paper prints it: no trailing zeros, thousands separated; — when not given."""
    if value is None:
        return "—"
    return f"{value:,.0f}" if value >= 100 else f"{value:.3g}"


def frames_per_second(row: Row) -> str:
    """``forward / learning`` for the prior designs (— where the paper gives none), else the one figure."""
    return f"{_number(row.fps)} / {_number(row.learning_fps)}" if row.split_fps else _number(row.fps)


def markdown(table: list[Row]) -> str:
    lines = [
        "| work | platform | learning rule | network | accuracy (%) | frames/s (forward / learning) | MHz | source |",
        "|---|---|---|---|---:|---:|---:|---|",
    ]
    lines += [
        f"| {r.work} | {r.platform} | {r.learning_rule} | {r.network} | "
        f"{'—' if r.accuracy_pct is None else f'{r.accuracy_pct:g}'} | {frames_per_second(r)} | "
        f"{_number(r.clock_mhz)} | {r.source} |"
        for r in table
    ]
    return "\n".join(lines) + "\n"
