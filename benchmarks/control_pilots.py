"""Summarize short PGPE pilot runs side by side: their settings (from each checkpoint) and how
far each moved in its budget (from each log), for choosing the campaign's settings.

    python benchmarks/control_pilots.py --runs runs/pilots/* --json docs/results/control/pilots.json

Per run: environment steps, generations, the mean policy's return over the first and the
last 10 generations, the population's mean fitness per target likewise, the episode length
and hidden spike rate at the end. The ant's standing-still return over 200 steps is 10.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from fireflyp.readers import open_npz, read_json_lines
from fireflyp.workloads.control.train import saved_config

WINDOW = 10


def summarize(run: Path) -> dict:
    rows = read_json_lines(run / "log.jsonl", "training log")
    with open_npz(run / "checkpoint.npz", "PGPE checkpoint") as data:
        config = saved_config(data)  # fields added later: what such a run used
    targets = len(rows[0]["mean_policy_returns"])
    mean_policy = np.array([r["mean_policy_return"] for r in rows])
    population = np.array([r["fitness_mean"] for r in rows]) / targets
    return {
        "run": run.name,
        "settings": {
            k: config[k]
            for k in (
                "task",
                "controller",
                "coefficients",
                "sigma_init",
                "term_scale",
                "max_speed",
                "population",
                "episode_length",
                "seed",
            )
        },
        "generations": len(rows),
        "env_steps": rows[-1]["env_steps"],
        "mean_policy_return_first": float(mean_policy[:WINDOW].mean()),
        "mean_policy_return_last": float(mean_policy[-WINDOW:].mean()),
        "population_fitness_per_target_first": float(population[:WINDOW].mean()),
        "population_fitness_per_target_last": float(population[-WINDOW:].mean()),
        "episode_length_last": float(np.mean([r["episode_length"] for r in rows[-WINDOW:]])),
        "hidden_rate_last": float(rows[-1]["hidden_rate"]),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", nargs="+", required=True, help="`fireflyp control train` run folders")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    rows = [summarize(Path(run)) for run in args.runs]
    for r in rows:
        s = r["settings"]
        print(
            f"{r['run']:24s} {s['coefficients']:8s} sigma {s['sigma_init']} terms {s['term_scale']} "
            f"{r['env_steps'] / 1e6:5.2f} M steps: mean policy {r['mean_policy_return_first']:6.1f} -> "
            f"{r['mean_policy_return_last']:6.1f}, population {r['population_fitness_per_target_first']:5.1f} -> "
            f"{r['population_fitness_per_target_last']:5.1f}"
        )
    if args.json:
        from fireflyp.provenance import write_result

        write_result(args.json, {"window_generations": WINDOW, "runs": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
