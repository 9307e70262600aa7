"""What the plasticity contributes: the full rule against ablations at the same
training budget, each evaluated by the FP16 golden model.

    fireflyp mnist ablations --out runs/mnist [--epochs 5] [--eval-limit 2000]

Variants: the full rule at T = 4 (and T = 2, 8), δ only (α = β = γ = 0: weights
ramp as (t-1)·δ, a static network in disguise), shared coefficients (one scalar per
term and layer), and the full rule with the plasticity gate off at test time
(weights stay 0, no training needed). Every training resumes from its checkpoint,
so a killed run picks up where it stopped. Writes ``ablations.json`` and
``ablations.png`` into ``--out``.

Everything here is measured on the validation split (training images
50 000-59 999; training sees the first 50 000), never on the test set: the rule
that ships is the full-rule run with the best FP16 validation accuracy
(:func:`chosen`), and only that one is then evaluated on the test set.
"""

from __future__ import annotations

from pathlib import Path

from fireflyp.plotting import pyplot
from fireflyp.provenance import write_result

from .evaluate import evaluate
from .train import TrainConfig, train

RUNS = (  # name, variant, timesteps
    ("full_T4", "full", 4),
    ("delta_only_T4", "delta_only", 4),
    ("shared_T4", "shared", 4),
    ("full_T2", "full", 2),
    ("full_T8", "full", 8),
)


def run_ablations(out: str | Path, epochs: int = 5, eval_limit: int | None = 2000, seed: int = 0) -> list[dict]:
    out = Path(out)
    rows = []
    for name, variant, timesteps in RUNS:
        folder = out / name
        meta = train(folder, TrainConfig(epochs=epochs, timesteps=timesteps, variant=variant, seed=seed))
        fp16 = evaluate(folder / "coeffs.npz", split="validation", limit=eval_limit)
        rows.append(
            {
                "run": name,
                "variant": variant,
                "timesteps": timesteps,
                "epochs": epochs,
                "float32_validation_accuracy": meta["validation_accuracy_float32"],
                "fp16_validation_accuracy": fp16.accuracy,
                "fp16_images": fp16.count,
                "train_seconds": meta["wall_seconds"],
                "gate": "on",
                "coeffs": str(folder / "coeffs.npz"),
            }
        )
        if name == "full_T4":
            gated = evaluate(folder / "coeffs.npz", split="validation", limit=eval_limit, plasticity=False)
            rows.append(
                {
                    "run": "full_T4_gate_off",
                    "variant": variant,
                    "timesteps": timesteps,
                    "epochs": epochs,
                    "float32_validation_accuracy": None,
                    "fp16_validation_accuracy": gated.accuracy,
                    "fp16_images": gated.count,
                    "train_seconds": 0.0,
                    "gate": "off",
                    "coeffs": None,
                }
            )
        write_result(out / "ablations.json", rows)
    plot(rows, out / "ablations.png")
    return rows


def chosen(rows: list[dict]) -> dict:
    """The run that ships: the full rule (the product is a plastic rule; the other
    variants are ablations) with the best FP16 validation accuracy, gate on."""
    candidates = [r for r in rows if r["variant"] == "full" and r["gate"] == "on"]
    if not candidates:
        raise ValueError("no full-rule run among the ablation rows")
    return max(candidates, key=lambda r: r["fp16_validation_accuracy"])


def plot(rows: list[dict], path: Path) -> None:
    plt = pyplot()
    names = [r["run"] for r in rows]
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.bar(
        range(len(rows)),
        [100 * r["fp16_validation_accuracy"] for r in rows],
        color="tab:blue",
        label=f"FP16 golden (first {rows[0]['fp16_images']} validation)",
    )
    f32 = [(i, 100 * r["float32_validation_accuracy"]) for i, r in enumerate(rows) if r["float32_validation_accuracy"]]
    ax.plot([i for i, _ in f32], [v for _, v in f32], "o", color="tab:orange", label="float32 (10k validation)")
    ax.axhline(97.5, color="gray", ls="--", lw=1, label="paper 97.5 %")
    ax.set_xticks(range(len(rows)), names, rotation=20, ha="right")
    ax.set_ylabel("validation accuracy (%)")
    ax.set_ylim(0, 100)
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title("MNIST 784-1024-10: what the plasticity contributes (same budget)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown_table(rows: list[dict]) -> str:
    """The ablation rows as the Markdown table of docs/mnist.md."""
    lines = [
        "| run | variant | T | gate | float32, 10 k validation | FP16 golden, validation | train wall (s) |",
        "|---|---|---:|---|---:|---:|---:|",
    ]
    for r in rows:
        f32 = "—" if r["float32_validation_accuracy"] is None else f"{100 * r['float32_validation_accuracy']:.2f} %"
        lines.append(
            f"| {r['run']} | {r['variant']} | {r['timesteps']} | {r['gate']} | {f32} | "
            f"{100 * r['fp16_validation_accuracy']:.2f} % ({r['fp16_images']}) | {r['train_seconds']:.0f} |"
        )
    return "\n".join(lines)
