"""Re-adaptation after a target switch (issue 32's adaptation test): each policy runs its
task's 64 novel targets with the target switched at mid-episode — the cheetah's mirrored in
its range (v* -> v_low + v_high - v*), the ant's turned to the opposite direction — and the
steps until it has re-adapted (the cheetah: closed 70 % of the new velocity gap; the ant:
gone the new way at 70 % of the speed it went the old way), plastic beside weights, and how
far each layer's W moves per step around the switch.

    python benchmarks/control_adaptation.py RUN_OR_POLICY [...] [--switch-step 100]
                                            [--json docs/results/control/adaptation.json]

A run folder is read at its last checkpoint (as benchmarks/control_paired.py does); a
policy.npz as it is. float32 (what training ran), one episode per target, seed 0; the
figure (JSON's name with .png) shows the median velocity error around the switch, a few
episodes' velocities, and the median RMS change of each layer's W per step (the plastic
rule's weights are built in the episode; the weight-trained controller's never move).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fireflyp.provenance import write_result
from fireflyp.workloads.control.evaluate import evaluate, task_of
from fireflyp.workloads.control.following import readaptation, readaptation_along
from fireflyp.workloads.control.policy_file import load_policy
from fireflyp.workloads.control.rollout import Perturbation
from fireflyp.workloads.control.train import checkpoint_policy


SWITCH_TASKS = ("halfcheetah_vel", "ant_dir")


def _policy(source: Path):
    return checkpoint_policy(source)[0] if source.is_dir() else load_policy(source)


def adaptation(source: Path, switch_step: int | None) -> dict:
    policy = _policy(source)
    if policy.task not in SWITCH_TASKS:
        raise ValueError(f"{source}: a {policy.task} policy; the switch test is measured on {', '.join(SWITCH_TASKS)}")
    task = task_of(policy)  # the task evaluate runs: the policy's backend, length, version, encoding
    switch = task.episode_length // 2 if switch_step is None else switch_step
    targets = task.novel_targets()
    result = evaluate(
        policy, targets=targets, perturbation=Perturbation(switch_step=switch), record=True, progress=False
    )
    # (targets, T): the cheetah's x velocity, the ant's displacement along the commanded direction
    velocity = np.asarray(result["progress"])[0]
    weight_change = np.median(np.asarray(result["weight_change"])[0], axis=0)  # (T, layers) over the targets
    after = np.asarray([task.switched_target(t) for t in targets])[:, 0]
    if policy.task == "ant_dir":
        steps = readaptation_along(velocity, switch)
    else:
        steps = readaptation(velocity, targets[:, 0], after, switch)
    done = np.isfinite(steps)
    return {
        "source": str(source),
        "task": policy.task,
        "controller": policy.controller,
        "env_steps": policy.meta.get("env_steps"),  # the training steps behind it (a run still going moves on)
        "switch_step": switch,
        "targets_before": targets[:, 0].tolist(),
        "targets_after": after.tolist(),
        "readaptation_steps": [None if not ok else int(s) for s, ok in zip(steps, done)],
        "fraction_readapted": float(done.mean()),
        "median_readaptation_steps": float(np.median(steps[done])) if done.any() else None,
        "mean_return": result["mean_return"],
        "velocity": velocity.round(4).tolist(),
        "median_weight_change": weight_change.tolist(),
    }


def _figure(rows: list, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ant = rows[0].get("task") == "ant_dir"
    fig, (ax_err, ax_v, ax_w) = plt.subplots(1, 3, figsize=(16, 4))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for colour, row in zip(colours, rows):
        v = np.asarray(row["velocity"])
        before, after, switch = np.asarray(row["targets_before"]), np.asarray(row["targets_after"]), row["switch_step"]
        target = np.where(np.arange(v.shape[1])[None, :] < switch, before[:, None], after[:, None])
        label = f"{row['controller']} ({Path(row['source']).name})"
        if ant:  # the speed along the commanded direction (the step of the switch left out: its projection jumps)
            median = np.median(np.diff(v, axis=1), axis=0)
            median[switch - 1] = np.nan  # breaks the line there
            ax_err.plot(np.arange(1, v.shape[1]), median, color=colour, label=label)
        else:
            ax_err.plot(np.median(np.abs(v - target), axis=0), color=colour, label=label)
        for k, style in ((8, "-"), (56, "--")):  # two targets (the cheetah's: slow -> fast, fast -> slow)
            ax_v.plot(v[k], color=colour, lw=1, ls=style, label=label if k == 8 else None)
        change = np.asarray(row["median_weight_change"])
        if change.any():  # the weight-trained controller's W never moves: nothing to draw
            for layer, style in zip(range(change.shape[1]), ("-", "--", ":")):
                ax_w.plot(change[:, layer], color=colour, lw=1, ls=style, label=f"{label}, W{layer + 1}")
    if not ant:
        for k, style in ((8, "-"), (56, "--")):
            ax_v.plot(target[k], color="k", lw=1, ls=style)
    for ax in (ax_err, ax_v, ax_w):
        ax.axvline(rows[0]["switch_step"], color="k", lw=0.8)
        ax.set_xlabel("step")
    if ant:
        ax_err.set_ylabel("median speed along the commanded way (m/step)")
        ax_v.set_ylabel("displacement along the commanded way (m)")
    else:
        ax_err.set_ylabel("median |v - v*| over the 64 novel targets (m/s)")
        ax_v.set_ylabel("forward velocity (m/s); black: v* (two targets)")
    ax_w.set_ylabel("median RMS change of W per step")
    ax_w.set_yscale("log")
    ax_w.legend(fontsize=8)
    ax_err.legend(fontsize=8)
    ax_v.legend(fontsize=8)
    fig.suptitle(
        "ant_dir: the commanded direction turned to the opposite at the vertical line"
        if ant
        else "halfcheetah_vel: the target mirrored in [0, 3] m/s at the vertical line"
    )
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sources", nargs="+", type=Path, help="run folders or policy.npz files")
    parser.add_argument("--switch-step", type=int, default=None, help="default: mid-episode")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    rows = [adaptation(source, args.switch_step) for source in args.sources]
    for row in rows:
        print(
            f"{row['controller']:>8} {Path(row['source']).name:<28} readapted {row['fraction_readapted']:.0%}, "
            f"median {row['median_readaptation_steps']} steps, return {row['mean_return']:.1f}"
        )
    if args.json:
        write_result(
            args.json, {"runs": rows}, inputs={str(s): s / "checkpoint.npz" if s.is_dir() else s for s in args.sources}
        )
        _figure(rows, args.json.with_suffix(".png"))
        print(f"wrote {args.json} and {args.json.with_suffix('.png')}")


if __name__ == "__main__":
    main()
