"""The paired experiment of docs/control.md ("Decide before you scale"): each run folder's
mean policy on the task's 64 novel targets, with the search diagnostics of its log.

    python benchmarks/control_paired.py RUN [RUN ...] [--json docs/results/control/paired.json]

A run still going (or stopped) is read at its last checkpoint: the folder is copied and
resumed for zero generations, which writes the policy of the checkpoint's mean without
touching the original. Each policy is evaluated in float32 on the 72-target sweep
(8 training, 64 novel), one episode each, seed 0.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from fireflyp.readers import read_json_lines
from fireflyp.workloads.control.evaluate import evaluate
from fireflyp.workloads.control.train import checkpoint_policy


def summarize(run: Path) -> dict:
    policy, config = checkpoint_policy(run)
    result = evaluate(policy, progress=False)
    log = read_json_lines(run / "log.jsonl", "training log")
    last = log[-1]
    ranks = [row["rank_rho"] for row in log if row.get("rank_rho") is not None]
    novel = result["following"]["novel"]
    return {
        "run": run.name,
        "task": policy.task,
        "settings": {k: v for k, v in dataclasses.asdict(config).items() if k not in ("generations", "max_env_steps")},
        "generations": last["generation"] + 1,
        "env_steps": last["env_steps"],
        "mean_rms": last["mean_rms"],
        "null_mean_rms": last["null_mean_rms"],
        "drift_over_noise": last["mean_rms"] / last["null_mean_rms"],
        "rank_rho_mean": float(np.mean(ranks)) if ranks else None,
        "rank_checks": len(ranks),
        "mean_policy_clipped": last["mean_policy_clipped"],  # the log's last generation, training targets
        "novel_clipped": result["clipped"]["novel"],  # this evaluation's, on the 64 novel targets
        "train_mean_return": result["train_mean"],
        "novel_mean_return": result["novel_mean"],
        "novel_following": novel,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--json")
    args = parser.parse_args()
    rows = []
    for run in args.runs:
        row = summarize(run)
        rows.append(row)
        print(
            json.dumps(
                {
                    k: row[k]
                    for k in (
                        "run",
                        "env_steps",
                        "drift_over_noise",
                        "rank_rho_mean",
                        "mean_policy_clipped",
                        "novel_clipped",
                        "novel_mean_return",
                    )
                }
            ),
            flush=True,
        )
        print("   novel:", json.dumps(row["novel_following"]), flush=True)
    if args.json:
        from fireflyp.provenance import write_result

        write_result(args.json, {"runs": rows})


if __name__ == "__main__":
    main()
