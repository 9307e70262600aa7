"""Our PGPE (workloads/control/pgpe.py) against evosax's, at equal budgets, on problems whose
optimum is known: a shifted sphere and the same sphere with noisy fitness, in the dimension
of the factored ant rule (1 172). Both get the same population, σ₀, ClipUp step and bound
(ours scales them by √dim: evosax's ClipUp takes them absolute, so they are passed so),
σ learning rate and bound; both maximize the negated sphere.

evosax is not a dependency: install it beside the venv to run this, e.g.
``pip install --no-deps --target /tmp/evx evosax==0.3.2 dotmap`` then
``PYTHONPATH=/tmp/evx python benchmarks/pgpe_vs_evosax.py --json docs/results/control/pgpe_vs_evosax.json``.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from fireflyp.workloads.control.pgpe import Pgpe, PgpeConfig


def problem(dim: int, noise: float, seed: int):
    optimum = np.random.default_rng(1000 + seed).uniform(-2, 2, dim)
    noise_rng = np.random.default_rng(2000 + seed)

    def fitness(x):  # maximized
        f = -((x - optimum) ** 2).sum(axis=1)
        return f + noise * noise_rng.standard_normal(len(f)) * abs(f).mean() if noise else f

    return optimum, fitness


def ours(dim, population, generations, max_speed, noise, seed):
    optimum, fitness = problem(dim, noise, seed)
    es = Pgpe(dim, PgpeConfig(population=population, max_speed=max_speed), seed=seed)
    for _ in range(generations):
        es.tell(fitness(es.ask()))
    return float(np.linalg.norm(es.mean - optimum))


def evosax(dim, population, generations, max_speed, noise, seed):
    import jax
    import jax.numpy as jnp
    from evosax.algorithms import PGPE
    from evosax.core.optimizer import clipup

    optimum, fitness = problem(dim, noise, seed)
    velocity = max_speed * np.sqrt(dim)                 # our bound, made absolute
    es = PGPE(population, jnp.zeros(dim), optimizer=clipup(learning_rate=velocity / 2, max_velocity=velocity))
    params = es.default_params.replace(std_init=1.0, std_lr=0.1, std_max_change=0.2)
    key = jax.random.key(seed)
    state = es.init(key, jnp.zeros(dim), params)
    for _ in range(generations):
        key, ask_key, tell_key = jax.random.split(key, 3)
        x, state = es.ask(ask_key, state, params)
        state, _ = es.tell(tell_key, x, -jnp.asarray(fitness(np.asarray(x))), state, params)   # evosax minimizes
    return float(np.linalg.norm(np.asarray(state.mean) - optimum))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dim", type=int, default=1172)
    parser.add_argument("--population", type=int, default=32)
    parser.add_argument("--generations", type=int, default=300)
    parser.add_argument("--max-speed", type=float, default=0.15)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    rows = []
    for noise in (0.0, 0.5):
        for name, run in (("fireflyp", ours), ("evosax", evosax)):
            distances = [run(args.dim, args.population, args.generations, args.max_speed, noise, s)
                         for s in range(args.seeds)]
            start = [float(np.linalg.norm(problem(args.dim, noise, s)[0])) for s in range(args.seeds)]
            rows.append(dict(implementation=name, noise=noise, distance_median=float(np.median(distances)),
                             distances=distances, start_distance_median=float(np.median(start))))
            print(f"noise {noise}: {name:9s} distance to the optimum {np.median(distances):8.2f} "
                  f"(start {np.median(start):.2f}; seeds {np.round(distances, 2).tolist()})", flush=True)
    if args.json:
        from fireflyp.provenance import write_result

        write_result(args.json, dict(settings=vars(args) | {"json": None}, rows=rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
