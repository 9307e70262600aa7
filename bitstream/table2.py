"""The paper's comparison table for MNIST (its Table II), as far as this repository
can fill it: the paper's own row as it reports it (docs/design.md §6), and ours from
the measured result files. The prior hardware rows of the paper's table are not
here: the table's text is not in the repository and was not available to us, and a
row typed from memory would be a figure without a source. ``PRIOR_ROWS`` is where
they go, each with the citation the paper gives."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .result_files import MNIST_GOLDEN, MNIST_RTL, load_mnist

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


PAPER_ROW = Row("FireFly-P", "Cmod A7-35T (xc7a35t)", RULE, "784-1024-10", 97.5, 32.0, 200.0,
                "as reported in the paper (docs/design.md §6)")

PRIOR_ROWS: tuple[Row, ...] = ()   # the paper's prior-work rows, "as reported in the paper", with citations


def our_rows(results: Path) -> list[Row]:
    """Ours: the FP16 golden model's accuracy on the whole test set, and the RTL's
    (its images, its frames/s from the device's cycle counter) where those files exist."""
    rows = []
    golden_path, rtl_path = Path(results, MNIST_GOLDEN), Path(results, MNIST_RTL)
    golden, rtl = load_mnist(golden_path), load_mnist(rtl_path)
    if golden is not None:
        rows.append(Row("fireflyp, FP16 golden model", f"bit-exact model of the RTL, P={golden.lanes}", RULE,
                        "784-1024-10", 100 * golden.accuracy, golden.fps, golden.clock_mhz,
                        f"{golden_path.name}: {golden.images}, T={golden.timesteps}; frames/s: the "
                        f"cycle model on their activity, at an assumed clock"))
    if rtl is not None:
        rows.append(Row("fireflyp, RTL", f"Verilator simulation, P={rtl.lanes}, not built", RULE, "784-1024-10",
                        100 * rtl.accuracy, rtl.fps, rtl.clock_mhz,
                        f"{rtl_path.name}: {rtl.images}, predictions == golden: "
                        f"{rtl.predictions_match_golden}; frames/s: the device's cycle counter, at an assumed clock"))
    return rows


def rows(results: Path) -> list[Row]:
    return [*PRIOR_ROWS, PAPER_ROW, *our_rows(results)]


def markdown(table: list[Row]) -> str:
    def show(value, digits):
        return "—" if value is None else f"{value:,.{digits}f}"

    lines = ["| work | platform | learning rule | network | accuracy (%) | frames/s | MHz | source |",
             "|---|---|---|---|---:|---:|---:|---|"]
    lines += [f"| {r.work} | {r.platform} | {r.learning_rule} | {r.network} | {show(r.accuracy_pct, 2)} | "
              f"{show(r.fps, 0)} | {show(r.clock_mhz, 0)} | {r.source} |" for r in table]
    if not PRIOR_ROWS:
        lines += ["", "The prior hardware rows of the paper's Table II are not reproduced: the table's text "
                      "was not available to this project (bitstream/table2.py, PRIOR_ROWS)."]
    return "\n".join(lines) + "\n"
