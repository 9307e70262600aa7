"""The whole control evaluation behind docs/results/control: for every task, both
controllers on the 72-target sweep in float32 and in FP16, the perturbations, the
learning curves, one ant episode on the Verilator RTL; JSON beside every figure.

    fireflyp control suite --out docs/results/control [--rtl-steps 100]
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fireflyp.provenance import recorded_path
from fireflyp.readers import read_json
from fireflyp.workloads.control import CONTROLLERS, TASKS

from . import following, plots
from .evaluate import evaluate, rtl_episode, write_json
from .policy_file import load_policy, shipped_policy
from .rollout import Perturbation
from .tasks import N_TRAIN


def perturbations(episode_length: int) -> dict:
    """Leg failure (actuator 0 held at 0) and neural injury (half the synapses cut), mid-episode."""
    middle = episode_length // 2
    return {
        "leg_failure": Perturbation(fail_step=middle, fail_actuator=0),
        "neural_injury": Perturbation(injury_step=middle, injury_fraction=0.5),
    }


def run_suite(
    out, *, tasks=TASKS, trained_dir=None, episodes: int = 2, rtl_steps: int = 100, progress: bool = True
) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary: dict[str, dict[str, Any]] = {"tasks": {}, "files": {}, "logs": {}}
    previous = out / "summary.json"
    if previous.exists():  # a suite of some tasks updates theirs and keeps the others'
        summary.update({k: v for k, v in read_json(previous, "suite summary").items() if k != "provenance"})
    for task in tasks:
        paths = {
            c: (Path(trained_dir) / f"{task}_{c}.npz" if trained_dir else shipped_policy(task, c)) for c in CONTROLLERS
        }
        policies = {c: load_policy(p) for c, p in paths.items() if p.exists()}
        if not policies:
            continue
        rows = {}
        for controller, policy in policies.items():
            row = rows[controller] = {
                "policy": recorded_path(paths[controller]),
                "training": policy.meta.get("training"),
                "env_steps": policy.meta.get("env_steps"),
            }
            for numerics, n in (("float32", episodes), ("fp16", 1)):
                result = evaluate(policy, episodes=n, numerics=numerics, progress=progress)
                training_targets = result["targets"][:N_TRAIN]
                name = f"sweep_{task}_{controller}_{numerics}.json"
                write_json(result, out / name)
                row[numerics] = {
                    "train_mean": result["train_mean"],
                    "novel_mean": result["novel_mean"],
                    "following": result["following"],
                    "episodes": n,
                    "file": name,
                }
            length = policy.meta["training"]["episode_length"]
            clean = evaluate(policy, targets=training_targets, episodes=episodes, record=True, progress=False)
            write_json(clean, out / f"unperturbed_{task}_{controller}.json")
            row["unperturbed_file"] = f"unperturbed_{task}_{controller}.json"
            for kind, perturbation in perturbations(length).items():
                hit = evaluate(
                    policy,
                    targets=training_targets,
                    episodes=episodes,
                    perturbation=perturbation,
                    record=True,
                    progress=False,
                )
                name = f"{kind}_{task}_{controller}.json"
                write_json(hit, out / name)
                row[kind] = {
                    "clean_return": clean["mean_return"],
                    "perturbed_return": hit["mean_return"],
                    **_halves(clean, hit, length // 2),
                    "file": name,
                }
        summary["tasks"][task] = rows
        logs = {plots.LABELS[c]: (c, recorded_path(_log_of(paths[c]))) for c in policies if _log_of(paths[c]).exists()}
        summary["logs"][task] = logs
        summary["files"][task] = _figures(out, task, rows, logs)
    if rtl_steps and "ant_dir" in tasks and "plastic" in summary["tasks"].get("ant_dir", {}):
        rtl = rtl_episode(
            shipped_policy("ant_dir", "plastic") if not trained_dir else Path(trained_dir) / "ant_dir_plastic.npz",
            [0.0],
            steps=rtl_steps,
            progress=progress,
        )
        write_json(rtl, out / "rtl_episode_ant_dir.json")
        plots.rtl_trajectory(rtl, out / "rtl_trajectory_ant_dir.png")
        summary["rtl_episode"] = rtl.headline()
    policies_used = {f"{task}_{c}": row["policy"] for task, rows in summary["tasks"].items() for c, row in rows.items()}
    write_json(summary, out / "summary.json", inputs=policies_used)
    return summary


def _log_of(policy_path: Path) -> Path:
    return policy_path.with_name(policy_path.stem + ".log.jsonl")


def _figures(out: Path, task: str, rows: dict, logs: dict) -> dict:
    """Every figure of a task from the JSON files the suite wrote (``replot`` redraws them)."""
    read = lambda name: read_json(out / name, "control result")  # noqa: E731
    sweeps = {c: read(r["float32"]["file"]) for c, r in rows.items()}
    figures = {
        "sweep": plots.sweep(sweeps, out / f"sweep_{task}.png"),
        "following": plots.following(sweeps, out / f"following_{task}.png"),
    }
    for kind in perturbations(1):
        figures[kind] = plots.recovery(
            {c: read(r[kind]["file"]) for c, r in rows.items()},
            out / f"{kind}_{task}.png",
            clean={c: read(r["unperturbed_file"]) for c, r in rows.items()},
        )
    if logs:
        figures["learning"] = plots.learning_curves(logs, out / f"learning_{task}.png", task)
    return {k: v.name for k, v in figures.items()}


def replot(out) -> list[str]:
    """Redraw the figures of a suite folder from its summary.json and result files."""
    out = Path(out)
    if not (out / "summary.json").exists():
        raise ValueError(f"{out}: no summary.json (run `fireflyp control suite --out {out}` first)")
    summary = read_json(out / "summary.json", "suite summary")
    names: list[str] = []
    for task, rows in summary["tasks"].items():
        logs = {k: v for k, v in summary.get("logs", {}).get(task, {}).items() if Path(v[1]).exists()}
        names += _figures(out, task, rows, logs).values()
    return names


RECOVERY_WINDOW = 50  # the last steps of the episode: has the controller recovered by then?


def _halves(clean: dict, hit: dict, split: int) -> dict:
    """Mean reward per step before and after the perturbation, the clean run's after, and
    the recovery: the perturbed run's reward per step over the episode's last
    RECOVERY_WINDOW steps as a fraction of the clean run's over the same steps."""

    def per_step(result, steps):
        return float(np.asarray(result["reward"]).mean(axis=(0, 1))[steps].mean())

    after, last = slice(split, None), slice(-RECOVERY_WINDOW, None)
    clean_last = per_step(clean, last)
    return {
        "reward_per_step_before": per_step(hit, slice(None, split)),
        "reward_per_step_after": per_step(hit, after),
        "clean_reward_per_step_after": per_step(clean, after),
        "recovered_fraction_last_steps": per_step(hit, last) / clean_last if clean_last > 0 else None,
    }


def markdown(summary: dict) -> str:
    lines = [
        "| task | controller | train targets (f32) | novel targets (f32) | novel (FP16) | "
        "novel: target following (f32) | novel: following (FP16) | "
        "leg failure: reward/step after (clean) | injury: after (clean) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for task, rows in summary["tasks"].items():
        for controller, r in rows.items():
            leg, inj = r["leg_failure"], r["neural_injury"]
            follow = {
                n: following.headline(task, r[n]["following"]["novel"]) if "following" in r[n] else "—"
                for n in ("float32", "fp16")
            }
            lines.append(
                f"| {task} | {controller} | {r['float32']['train_mean']:.1f} | "
                f"{r['float32']['novel_mean']:.1f} | {r['fp16']['novel_mean']:.1f} | "
                f"{follow['float32']} | {follow['fp16']} | "
                f"{leg['reward_per_step_after']:.3f} ({leg['clean_reward_per_step_after']:.3f}) | "
                f"{inj['reward_per_step_after']:.3f} ({inj['clean_reward_per_step_after']:.3f}) |"
            )
    rtl = summary.get("rtl_episode")
    if rtl:
        lines.append("")
        lines.append(
            f"RTL ant episode ({rtl['steps']} steps, P = {rtl['lanes']}): bit-identical to the golden "
            f"model: {rtl['bit_identical']}; cycles == model: {rtl['cycles_equal_model']}; "
            f"{rtl['cycles_per_step_mean']:.0f} cycles = {rtl['us_per_step_mean']:.2f} µs per control step "
            f"at {rtl['clock_mhz']:g} MHz (max {rtl['cycles_per_step_max']})"
            + (
                f", answered after {rtl['answer_cycles_mean']:.0f} cycles = {rtl['answer_us_mean']:.2f} µs "
                f"(answers == model: {rtl['answers_equal_model']})"
                if rtl.get("answer_cycles_mean") is not None
                else ""
            )
            + f"; torso path identical to the golden model alone: {rtl.get('trajectories_equal')}"
        )
    return "\n".join(lines) + "\n"
