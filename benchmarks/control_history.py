"""Novel-target following on the steps axis: every committed checkpoint of each run folder,
read back from git and evaluated as `control_paired.py` evaluates a run's last one.

    python benchmarks/control_history.py RUN [RUN ...] [--every 1e7] \
        [--json docs/results/control/campaign/history_halfcheetah_vel.json] [--plot PNG]

A campaign keeps one checkpoint per run folder and overwrites it, but every commit of it is
a point of the search's past: ``git log -- RUN/checkpoint.npz`` lists them, ``git show``
restores each with the log committed beside it (into a scratch folder; the run folder and
the working tree are not touched). Checkpoints closer than ``--every`` environment steps to
the last one kept are skipped; the newest is always kept. Each point: the mean policy on the
task's 64 novel targets in float32 (one episode each, seed 0), the clipped share and the
search diagnostics of the log committed with it. The figure draws the task's following
figure (the cheetah's r(v, v*), the ant's mean angular error, the arm's goals per episode)
and the clipped share against steps, each with its floor dotted, plastic in red and weights in blue, one line style per
seed, so two seeds of a campaign read side by side.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from control_paired import summarize
from tqdm import tqdm

# The following figure each task's page quotes, and the floor docs/control.md holds it to
# (the arm has none), drawn dotted; beside it the clipped share's floor, < 30 %.
FIGURE = {
    "halfcheetah_vel": ("velocity_correlation", "novel targets: r(v, v*)", 0.5),
    "ant_dir": ("mean_angular_error_deg", "novel targets: mean angular error (°)", 60.0),
    "ur5e_reach": ("goals_per_episode", "novel goals: goals reached per episode", None),
}
CLIPPED_FLOOR = 0.3


def _git(*args: str, cwd: Path) -> str:
    done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True)
    if done.returncode:  # a folder outside a checkout, or a path git does not know
        raise SystemExit(f"{cwd}: git {' '.join(args)} failed: {done.stderr.strip()}")
    return done.stdout


def in_checkout(run: Path) -> tuple[Path, Path]:
    """``(top, folder)``: the checkout ``run`` lies in, and ``run`` relative to its top."""
    top = Path(_git("rev-parse", "--show-toplevel", cwd=run).strip())
    return top, run.resolve().relative_to(top)


def checkpoint_commits(top: Path, folder: Path) -> list[str]:
    """The commits that changed ``folder``'s checkpoint, oldest first."""
    path = folder / "checkpoint.npz"
    commits = _git("log", "--format=%H", "--", str(path), cwd=top).split()
    if not commits:
        raise SystemExit(f"{folder}: no committed checkpoint.npz (git log -- {path} is empty)")
    return commits[::-1]


def restore(top: Path, folder: Path, commit: str, into: Path) -> Path:
    """``folder``'s checkpoint and log as ``commit`` holds them, written under ``into``."""
    out = into / commit[:12] / folder.name
    out.mkdir(parents=True)
    for name in ("checkpoint.npz", "log.jsonl"):
        blob = subprocess.run(["git", "show", f"{commit}:{folder / name}"], cwd=top, capture_output=True)
        if blob.returncode:  # a checkpoint committed without its log
            raise SystemExit(f"{folder}: commit {commit[:12]} has no {name}: {blob.stderr.decode().strip()}")
        (out / name).write_bytes(blob.stdout)
    return out


def _env_steps(folder: Path) -> int:
    with np.load(folder / "checkpoint.npz", allow_pickle=False) as data:
        return int(data["env_steps"])


def history(run: Path, every: float, scratch: Path) -> list[dict]:
    """One row per kept checkpoint of ``run``, oldest first."""
    top, folder = in_checkout(run)
    restored = [(commit, restore(top, folder, commit, scratch)) for commit in checkpoint_commits(top, folder)]
    steps = [_env_steps(folder) for _, folder in restored]
    kept, last = [], -np.inf
    for index, step in enumerate(steps):
        newest = index == len(steps) - 1
        if (step - last >= every or newest) and (not kept or step > steps[kept[-1]]):
            kept.append(index)
            last = step
    rows = []
    for index in tqdm(kept, desc=run.name, unit="checkpoint"):
        commit, folder = restored[index]
        row = summarize(folder)  # its diagnostics: the log's last row, committed with the checkpoint
        row.update(run=run.name, commit=commit, env_steps=steps[index])
        rows.append(row)
    return rows


def plot(runs: dict[str, list[dict]], out: Path) -> Path:
    from fireflyp.plotting import pyplot
    from fireflyp.workloads.control.plots import COLORS, LABELS, _save

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    task = next(iter(runs.values()))[0]["task"]
    key, ylabel, floor = FIGURE[task]
    for name, rows in runs.items():
        controller = rows[0]["settings"]["controller"]
        seed = rows[0]["settings"]["seed"]
        style = dict(color=COLORS[controller], ls=("-", "--", ":")[seed % 3], marker=".")
        steps = np.array([r["env_steps"] for r in rows]) / 1e6
        label = f"{LABELS[controller]}, seed {seed}"
        axes[0].plot(steps, [r["novel_following"][key] for r in rows], label=label, **style)
        axes[1].plot(steps, [r["mean_policy_clipped"] for r in rows], label=label, **style)
    if floor is not None:
        axes[0].axhline(floor, color="k", ls=":", lw=0.8)
    axes[1].axhline(CLIPPED_FLOOR, color="k", ls=":", lw=0.8)
    axes[0].set_ylabel(ylabel, fontsize=8)
    axes[1].set_ylabel("mean policy: actions clipped", fontsize=8)
    for ax in axes:
        ax.set_xlabel("environment steps (millions)")
    axes[1].set_ylim(0, 1)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{task}: each committed checkpoint on the 64 novel targets (float32)", fontsize=9)
    return _save(fig, out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--every", type=float, default=1e7, help="environment steps between kept checkpoints")
    parser.add_argument("--json")
    parser.add_argument("--plot", type=Path)
    args = parser.parse_args()
    tasks = set()
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for run in args.runs:
            if not (run / "checkpoint.npz").is_file():
                raise SystemExit(f"{run}: not a run folder (no checkpoint.npz)")
            runs[run.name] = history(run, args.every, Path(tmp) / run.name)
            tasks.add(runs[run.name][0]["task"])
            if len(tasks) > 1:  # before the next runs' evaluations, not after them
                raise SystemExit(f"runs of several tasks ({sorted(tasks)}): one task per figure")
            for row in runs[run.name]:
                print(
                    f"{run.name} {row['env_steps']:>11,d} {row['commit'][:9]}: "
                    f"{row['novel_following']} clipped {row['mean_policy_clipped']:.3f}",
                    flush=True,
                )
    if args.json:
        from fireflyp.provenance import write_result

        write_result(args.json, {"every": args.every, "runs": runs})
    if args.plot:
        print(plot(runs, args.plot))


if __name__ == "__main__":
    main()
