"""Figures of the control results (matplotlib, Agg): learning curves like the paper's
Fig. 3, the target sweeps (polar for the ant, return vs velocity for the cheetah,
per-goal returns for the arm), and the perturbation recovery curves."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fireflyp.readers import read_json_lines
from fireflyp.plotting import pyplot

COLORS = {"plastic": "tab:red", "weights": "tab:blue"}
LABELS = {"plastic": "plastic rule (W from 0)", "weights": "weight-trained SNN"}


def read_log(path) -> list[dict]:
    return read_json_lines(path, "training log")


def learning_curves(logs: dict, out, title: str) -> Path:
    """``logs``: label → ``(controller, log.jsonl path)``. Mean-policy return per training
    target against environment steps (the paper's Fig. 3), best candidate faint."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.4))
    for number, (label, (controller, path)) in enumerate(logs.items()):
        rows = read_log(path)
        steps = np.array([r["env_steps"] for r in rows]) / 1e6
        style = dict(color=COLORS[controller], ls=("-", "--", ":")[number // 2 % 3])
        ax.plot(steps, [r["mean_policy_return"] for r in rows], label=label, **style)
        ax.plot(steps, [r["fitness_max"] / len(r["mean_policy_returns"]) for r in rows], alpha=0.3, lw=0.8, **style)
    ax.set_xlabel("environment steps (millions)")
    ax.set_ylabel("return per training target")
    ax.set_title(f"{title}: mean policy (line), best candidate (faint)", fontsize=9)
    ax.legend(fontsize=8)
    return _save(fig, out)


def search_diagnostics(logs: dict, out, title: str) -> Path:
    """``logs``: label → ``log.jsonl`` path. Is the search moving on signal? Left: the mean's
    RMS over its null walk's (the same PGPE fed random fitness; 1 = noise alone); middle: the
    rank reproducibility ``rank_rho``; right: the mean policy's clipped action fraction. Logs
    from before these were recorded draw nothing for them."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(9.6, 3))
    for number, (label, path) in enumerate(logs.items()):
        rows = read_log(path)
        style = dict(color=f"C{number}", label=label)
        drift = [(r["env_steps"] / 1e6, r["mean_rms"] / r["null_mean_rms"]) for r in rows if r.get("null_mean_rms")]
        ranks = [(r["env_steps"] / 1e6, r["rank_rho"]) for r in rows if r.get("rank_rho") is not None]
        clipped = [(r["env_steps"] / 1e6, r["mean_policy_clipped"]) for r in rows if "mean_policy_clipped" in r]
        for ax, points in zip(axes, (drift, ranks, clipped)):
            if points:
                ax.plot(*np.array(points).T, marker="." if points is ranks else None, **style)
    axes[0].axhline(1.0, color="k", ls=":", lw=0.8)
    for ax, ylabel in zip(
        axes, ("mean RMS / null walk's", "rank correlation ρ (two key sets)", "mean policy: actions clipped")
    ):
        ax.set_xlabel("environment steps (millions)")
        ax.set_ylabel(ylabel, fontsize=8)
    axes[1].axhline(0.0, color="k", ls=":", lw=0.8)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{title}: does the search move on signal?", fontsize=9)
    return _save(fig, out)


def sweep(results: dict, out) -> Path:
    """``results``: controller → an ``evaluate`` result of the 72-target sweep."""
    plt = pyplot()
    first = next(iter(results.values()))
    task = first["task"]
    polar = task == "ant_dir"
    fig = plt.figure(figsize=(5, 4))
    ax = fig.add_subplot(projection="polar" if polar else None)
    for controller, result in results.items():
        targets = np.asarray(result["targets"])
        returns = np.asarray(result["returns"]).mean(axis=0)
        train = np.arange(len(returns)) < 8
        if task == "ur5e_reach":
            x = np.arange(len(returns))
        else:
            x = targets[:, 0]
        order = np.argsort(x)
        ax.plot(x[order], returns[order], color=COLORS[controller], lw=1, label=LABELS[controller])
        ax.scatter(x[train], returns[train], color=COLORS[controller], marker="*", s=60, zorder=3)
    if polar:
        ax.set_title("ant: return per target direction (★ training)", fontsize=9)
    else:
        ax.set_xlabel("target velocity v* (m/s)" if task == "halfcheetah_vel" else "goal (first 8: training)")
        ax.set_ylabel("return")
        ax.set_title(f"{task}: return per target (★ training)", fontsize=9)
    ax.legend(fontsize=7, loc="lower left" if not polar else "upper right")
    return _save(fig, out)


def following(results: dict, out) -> Path:
    """``results``: controller → an ``evaluate`` result with ``achieved``: what each episode
    achieved against what it was commanded (ant: direction of travel; cheetah: mean
    velocity; arm: goals reached per first goal). The diagonal is perfect following."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.6, 4))
    first = next(iter(results.values()))
    task = first["task"]
    for controller, result in results.items():
        targets = np.asarray(result["targets"])[:, 0]
        got = {k: np.asarray(v).mean(axis=0) for k, v in result["achieved"].items()}
        train = np.arange(len(targets)) < 8
        if task == "ant_dir":
            angle = np.degrees(
                np.arctan2(np.asarray(result["achieved"]["dy"]).mean(0), np.asarray(result["achieved"]["dx"]).mean(0))
            )
            x, y = np.degrees(targets), angle
        elif task == "halfcheetah_vel":
            x, y = targets, got["velocity"]
        else:
            x, y = np.arange(len(targets)), got["goals_reached"]
        style = dict(color=COLORS[controller])
        ax.scatter(x[~train], y[~train], s=12, label=LABELS[controller], **style)
        ax.scatter(x[train], y[train], marker="*", s=60, **style)
    diagonal: list[float] | None
    if task == "ant_dir":
        diagonal = [-180.0, 180.0]
        ax.set_xlabel("commanded direction (°)")
        ax.set_ylabel("direction travelled (°)")
    elif task == "halfcheetah_vel":
        commanded = np.asarray(first["targets"])[:, 0]  # the task version's range: [1, 10) or [0, 3]
        diagonal = [float(commanded.min()), float(commanded.max())]
        ax.set_xlabel("commanded velocity v* (m/s)")
        ax.set_ylabel("mean velocity achieved (m/s)")
    else:  # the arm's goals have no "achieved = commanded" line
        diagonal = None
        ax.set_xlabel("episode (first goal; first 8: training)")
        ax.set_ylabel("goals reached")
    if diagonal:
        ax.plot(diagonal, diagonal, "k:", lw=0.8)
    ax.set_title(f"{task}: achieved vs commanded\n(★ training{', dotted: perfect' if diagonal else ''})", fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, out)


def rtl_trajectory(result, out) -> Path:
    """The torso's path (x, y) of an ``rtl_episode``: the RTL in the loop, and the FP16 golden
    model alone on the same episode drawn over it."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.4, 4))
    rtl, golden = np.asarray(result.trajectory_rtl), np.asarray(result.trajectory_golden)
    ax.plot(golden[:, 0], golden[:, 1], color="0.6", lw=4, label="FP16 golden model alone")
    ax.plot(rtl[:, 0], rtl[:, 1], color=COLORS["plastic"], lw=1.2, label="Verilator RTL in the loop")
    theta = result.target[0]
    reach = max(np.abs(rtl).max(), 0.5)
    ax.annotate(
        "",
        xy=(reach * np.cos(theta), reach * np.sin(theta)),
        xytext=(0, 0),
        arrowprops=dict(arrowstyle="->", color="k", lw=0.8),
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    same = "identical" if result.trajectories_equal else "DIFFERENT"
    ax.set_title(f"ant, {result.steps} steps toward the arrow: paths {same}", fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, out)


def recovery(results: dict, out, *, clean: dict | None = None, window: int = 10) -> Path:
    """``results``: controller → a recorded perturbation ``evaluate`` result (per-step
    rewards); ``clean``: the same episodes unperturbed, drawn faint for reference."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.2))
    kind = None

    def curve(result, **style):
        reward = np.asarray(result["reward"]).mean(axis=(0, 1))
        smooth = np.convolve(reward, np.ones(window) / window, mode="valid")
        ax.plot(np.arange(len(smooth)) + window - 1, smooth, **style)

    for controller, result in results.items():
        curve(result, color=COLORS[controller], label=LABELS[controller])
        if clean and controller in clean:
            curve(clean[controller], color=COLORS[controller], alpha=0.35, ls=":", label=f"{controller}, unperturbed")
        p = result["perturbation"]
        kind = ("leg failure", p["fail_step"]) if p["fail_step"] >= 0 else ("neural injury", p["injury_step"])
    if kind:
        ax.axvline(kind[1], color="k", ls="--", lw=0.8)
        ax.set_title(f"{result['task']}: {kind[0]} at step {kind[1]} (reward, {window}-step mean)", fontsize=9)
    ax.set_xlabel("control step")
    ax.set_ylabel("reward per step")
    ax.legend(fontsize=8)
    return _save(fig, out)


def _save(fig, out) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    pyplot().close(fig)
    return out
