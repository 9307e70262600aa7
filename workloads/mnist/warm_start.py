"""Does the full rule earn its keep? δ-only against the full rule at equal budget.

    fireflyp mnist plasticity-study --out runs/mnist_study --seeds 0 1 2 [--workers 2]

For every seed a δ-only network is trained first (``base_epochs``: α = β = γ = 0,
the weights ramp as ``(t-1)·δ``, a static network in disguise). The arms then
continue from that same rule for ``tune_epochs`` each, with the same data order,
learning-rate schedule and float16 fine-tuning:

- ``delta_only``: δ alone stays trainable (more of the same);
- ``full``: α, β, γ become trainable too, starting from 0, so the arm starts from
  exactly the δ-only network and every change is the plasticity terms' doing;
- ``full_gentle``: the same, with α, β, γ learning at a tenth of δ's rate (Adam
  moves every coefficient by about the learning rate per step, and a plasticity
  term multiplies traces summed over hundreds of inputs).

Every arm sees ``base_epochs + tune_epochs`` epochs in all: the comparison is at
equal training budget, paired per seed. Each arm's rule is scored by the FP16
golden model on the validation split (and in float32 on all 10 000 validation
images); the test set is not touched. Every training resumes from its checkpoint.
Writes ``study.json`` and ``study.png`` into ``--out``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from fireflyp.plotting import pyplot
from fireflyp.provenance import write_result

from .arms import ARM_SETTINGS, ARMS  # noqa: F401 (ARMS: the study's public list)
from .data import VALIDATION_SIZE
from .train import TrainConfig

ARM_LABELS = {"delta_only": "δ only", "full": "full rule\n(from δ only)", "full_gentle": "full rule, α β γ\nat lr/10"}


@dataclasses.dataclass(frozen=True)
class StudyConfig:
    seeds: tuple[int, ...] = (0, 1, 2)
    arms: tuple[str, ...] = ARMS
    base_epochs: int = 12
    tune_epochs: int = 6
    tune_lr: float = 3e-4  # fixed before any run (a third of the base's), not tuned
    shift: int = 2
    eval_limit: int | None = 2000
    workers: int = 1
    limit: int | None = None  # first N training images only (tests, quick runs)
    validation_limit: int | None = None  # first N validation images for the float32 accuracy

    def __post_init__(self):  # refused before any training, not after the bases
        if set(self.arms) - set(ARMS) or "delta_only" not in self.arms:
            raise ValueError(f"arms={list(self.arms)}: choose from {list(ARMS)}, delta_only among them (the reference)")

    def base(self, seed: int) -> tuple[str, TrainConfig]:
        return (
            f"delta_only_shift{self.shift}_s{seed}",
            TrainConfig(
                epochs=self.base_epochs,
                variant="delta_only",
                seed=seed,
                shift=self.shift,
                limit=self.limit,
                validation_limit=self.validation_limit,
            ),
        )

    def arm(self, out: Path, seed: int, arm: str) -> tuple[str, TrainConfig]:
        name, base = self.base(seed)
        return (
            f"{name}_then_{arm}",
            dataclasses.replace(
                base,
                epochs=self.tune_epochs,
                lr=self.tune_lr,
                warm_start=str(out / name / "coeffs.npz"),
                **ARM_SETTINGS[arm],
            ),
        )


def _train_one(job: tuple[str, TrainConfig]) -> dict:
    """One training in a worker process, on one core (the others train beside it)."""
    import torch

    from .train import train

    torch.set_num_threads(1)
    folder, config = job
    return train(folder, config, progress=False)


def _fp16_one(job: tuple[str, int | None]) -> float:
    """The FP16 golden model's validation accuracy of one run's rule, kept beside it
    (keyed by the file's digest and the image count) so a rerun of the study does
    not evaluate it again."""
    import json

    import torch

    from fireflyp.readers import read_json
    from fireflyp.provenance import file_digest

    from .evaluate import evaluate

    coeffs, limit = job
    kept = Path(coeffs).with_name(f"fp16_validation_{limit or 'all'}.json")
    key = {"coeffs": file_digest(coeffs), "limit": limit}
    score = read_json(kept, "FP16 score") if kept.is_file() else {}
    if score.get("key") == key:
        return score["accuracy"]
    torch.set_num_threads(1)
    accuracy = evaluate(coeffs, split="validation", limit=limit, progress=False).accuracy
    kept.write_text(json.dumps({"key": key, "accuracy": accuracy}))
    return accuracy


def _run_all(function, jobs: list, workers: int) -> list:
    if workers == 1 or len(jobs) < 2:
        return [function(job) for job in jobs]
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(min(workers, len(jobs))) as pool:
        return pool.map(function, jobs, chunksize=1)


def run_study(out: str | Path, study: StudyConfig = StudyConfig()) -> dict:
    out = Path(out)
    bases = [study.base(seed) for seed in study.seeds]
    base_meta = _run_all(_train_one, [(str(out / name), config) for name, config in bases], study.workers)
    arms = [(seed, arm, *study.arm(out, seed, arm)) for seed in study.seeds for arm in study.arms]
    arm_meta = _run_all(_train_one, [(str(out / name), config) for _, _, name, config in arms], study.workers)
    fp16 = _run_all(
        _fp16_one, [(str(out / name / "coeffs.npz"), study.eval_limit) for _, _, name, _ in arms], study.workers
    )
    rows = []
    for (seed, arm, name, _), meta, accuracy in zip(arms, arm_meta, fp16):
        base = base_meta[study.seeds.index(seed)]
        rows.append(
            {
                "seed": seed,
                "arm": arm,
                "run": name,
                "coeffs": str(out / name / "coeffs.npz"),
                "epochs": study.base_epochs + study.tune_epochs,
                "base_float32_validation_accuracy": base["validation_accuracy_float32"],
                "float32_validation_accuracy": meta["validation_accuracy_float32"],
                "fp16_validation_accuracy": accuracy,
                "train_seconds": base["wall_seconds"] + meta["wall_seconds"],
            }
        )
    result = {
        "study": dataclasses.asdict(study),
        "fp16_images": study.eval_limit or VALIDATION_SIZE,
        "rows": rows,
        "gain": gains(rows),
    }
    write_result(out / "study.json", result)
    plot(result, out / "study.png")
    return result


def gains(rows: list[dict]) -> dict:
    """Each full-rule arm minus δ-only, paired by seed: mean, sample standard
    deviation and the per-seed values, in accuracy (0.01 = one percentage point)."""
    by_seed: dict[int, dict] = {}
    for r in rows:
        by_seed.setdefault(r["seed"], {})[r["arm"]] = r
    summary: dict[str, Any] = {}
    for arm in sorted({r["arm"] for r in rows} - {"delta_only"}):
        summary[arm] = {}
        for key in ("float32_validation_accuracy", "fp16_validation_accuracy"):
            diffs = [
                pair[arm][key] - pair["delta_only"][key]
                for pair in by_seed.values()
                if arm in pair and "delta_only" in pair
            ]
            summary[arm][key] = {
                "per_seed": diffs,
                "mean": float(np.mean(diffs)),
                "std": float(np.std(diffs, ddof=1)) if len(diffs) > 1 else None,
            }
    return summary


def best_full(result: dict) -> dict:
    """The rule that ships: the full-rule arm with the best float32 accuracy on all
    10 000 validation images (the product is a plastic rule; the δ-only arms are the
    ablation). Not the FP16 score: on the 2 000 images it is measured on, its
    standard error (~0.27 points) is larger than the differences between arms."""
    return max((r for r in result["rows"] if r["arm"] != "delta_only"), key=lambda r: r["float32_validation_accuracy"])


def ship(result: dict, into: str | Path | None = None) -> Path:
    """Copy :func:`best_full`'s rule over the shipped one (``coeffs_T4.npz`` in
    ``into``, default the package's ``trained/``) with the training log of both of
    its stages (the δ-only base, then the arm), each line naming its stage; returns
    the shipped file."""
    import json
    import shutil

    from .shipped import SHIPPED, SHIPPED_DIR, load_coeffs

    best = best_full(result)
    into = Path(into) if into is not None else SHIPPED_DIR
    arm_folder = Path(best["coeffs"]).parent
    base_folder = Path(load_coeffs(best["coeffs"])[1]["warm_start"]["path"]).parent
    lines = []
    for stage, folder in (("delta_only base", base_folder), (best["arm"], arm_folder)):
        for line in (folder / "log.jsonl").read_text().splitlines():
            lines.append(json.dumps({"stage": stage, "run": folder.name, **json.loads(line)}))
    target = into / SHIPPED.name
    shutil.copyfile(best["coeffs"], target)
    (into / "train_log_T4.jsonl").write_text("\n".join(lines) + "\n")
    return target


def plot(result: dict, path: Path) -> None:
    plt = pyplot()
    rows = result["rows"]
    seeds = sorted({r["seed"] for r in rows})
    arms = [a for a in ARMS if any(r["arm"] == a for r in rows)]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=False)
    for ax, key, title in (
        (axes[0], "float32_validation_accuracy", "float32, 10 000 validation images"),
        (axes[1], "fp16_validation_accuracy", f"FP16 golden, {result['fp16_images']} validation images"),
    ):
        for seed in seeds:
            pair = {r["arm"]: 100 * r[key] for r in rows if r["seed"] == seed}
            ax.plot(range(len(arms)), [pair.get(a, np.nan) for a in arms], "o-", color="tab:gray", alpha=0.7)
            ax.annotate(f"seed {seed}", (len(arms) - 0.97, pair.get(arms[-1], np.nan)), fontsize=7, va="center")
        ax.set_xticks(range(len(arms)), [ARM_LABELS[a] for a in arms], fontsize=8)
        ax.set_xlim(-0.3, len(arms) - 0.6)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("validation accuracy (%)")
    study = result["study"]
    fig.suptitle(
        f"MNIST: {study['base_epochs']} epochs δ only, then {study['tune_epochs']} more "
        f"per arm (shift ±{study['shift']} px)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown_table(result: dict) -> str:
    lines = [
        "| seed | arm | float32, 10 k validation | FP16 golden, validation | train wall (s) |",
        "|---:|---|---:|---:|---:|",
    ]
    for r in result["rows"]:
        lines.append(
            f"| {r['seed']} | {r['arm']} | {100 * r['float32_validation_accuracy']:.2f} % | "
            f"{100 * r['fp16_validation_accuracy']:.2f} % ({result['fp16_images']}) | "
            f"{r['train_seconds']:.0f} |"
        )
    return "\n".join(lines)
