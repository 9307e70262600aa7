"""How many environment key sets a candidate's fitness needs before its rank reproduces
(issue 32: a search that moves on signal, `fireflyp control train --key-sets`).

    python benchmarks/control_rank_check.py RUN [--key-sets 1 2 4] [--repeats 3]
                                            [--json docs/results/control/rank_check_TASK.json]

From a run folder's last checkpoint (its PGPE mean and σ, its observation statistics, its
settings): a population of candidates drawn around the mean, each run on the 8 training
targets under two independent groups of key sets; for each K, the candidates' shaped
fitness with the returns averaged over the first K sets of each group, and the Spearman
ρ between the two groups (what the training log's ``rank_rho`` measures at K = 1). Beside
it, what Spearman-Brown predicts from K = 1 (``K ρ / (1 + (K − 1) ρ)``: the reliability of
an average of K noisy measurements). Each repeat draws new candidates and new keys.
Costs 2 × max(K) × population × 8 episodes a repeat (the ant's 64 candidates, 200 steps:
8.2e5 steps, about a minute alone on a core here).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax
import numpy as np
from tqdm import tqdm

from fireflyp.provenance import write_result
from fireflyp.workloads.control.rollout import make_rollout
from fireflyp.workloads.control.train import (
    candidate_episodes,
    environment_key_sets,
    search_state,
    shaped_fitness,
    spearman,
)

KEY_BASE = 7 << 20  # the draws here, apart from any training run's generation keys


def rank_check(run: Path, key_sets: list[int], repeats: int) -> dict:
    config, task, space, pgpe, norm = search_state(run)
    rollout = make_rollout(task, space.net, config.controller)
    targets = task.training_targets()
    chunk = max(1, config.envs_per_call // len(targets))
    rng = np.random.default_rng(0)
    most = max(key_sets)
    rho = {k: [] for k in key_sets}
    steps = 0
    for repeat in tqdm(range(repeats), desc=f"{run.name}: repeats"):
        z = pgpe.mean + pgpe.sigma * rng.standard_normal((config.population, space.dim))
        thetas = space.theta(z)
        groups = []
        for group in range(2):
            base = jax.random.PRNGKey(KEY_BASE + 2 * repeat + group)
            keys = environment_key_sets(base, most)
            runs = candidate_episodes(rollout, thetas, targets, norm, keys, chunk, config.perturbation())
            steps += int(sum(r["length"].sum() for r in runs))
            groups.append(np.stack([r["returns"] for r in runs]))  # (sets, C, K)
        for k in key_sets:
            a, b = (shaped_fitness(g[:k].mean(axis=0), config.fitness) for g in groups)
            rho[k].append(float(spearman(a, b)))
    one = float(np.mean(rho[1])) if 1 in rho else None
    return {
        "run": run.as_posix(),
        "task": config.task,
        "controller": config.controller,
        "generation": pgpe.generation,
        "population": config.population,
        "fitness": config.fitness,
        "env_steps": steps,
        "rank_rho": {str(k): v for k, v in rho.items()},
        "rank_rho_mean": {str(k): float(np.mean(v)) for k, v in rho.items()},
        "spearman_brown_from_1": {str(k): k * one / (1 + (k - 1) * one) for k in key_sets} if one is not None else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--key-sets", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json")
    args = parser.parse_args()
    if min(args.key_sets) < 1 or args.repeats < 1:
        parser.error("--key-sets and --repeats: integers >= 1")
    rows = [rank_check(run, sorted(set(args.key_sets)), args.repeats) for run in args.runs]
    for row in rows:
        means = row["rank_rho_mean"]
        predicted = row["spearman_brown_from_1"] or {}
        print(f"{row['run']} (generation {row['generation']}, {row['env_steps']:,} steps):")
        for k, value in means.items():
            extra = f"  (Spearman-Brown from 1: {predicted[k]:.2f})" if k in predicted else ""
            print(f"  {k} key set(s): rank rho {value:+.2f}  {[round(v, 2) for v in row['rank_rho'][k]]}{extra}")
    if args.json:
        write_result(args.json, rows)


if __name__ == "__main__":
    main()
