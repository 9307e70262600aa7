"""PGPE training of a controller (plastic rule or weights) on a task's 8 training targets.

Fitness of a candidate = the sum of its returns over the training targets. Each
generation also runs the current mean (the policy that gets deployed), so the
log has its learning curve at no extra compile. The run folder holds:

* ``checkpoint.npz``: PGPE state (mean, σ, ClipUp velocity, random key), observation
  statistics, generation — written atomically every generation; a killed run
  resumes where it stopped (same numbers as an uninterrupted one);
* ``log.jsonl``: one line per generation;
* ``policy.npz``: the mean θ and the observation statistics (``policy_file``).
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import jax
import numpy as np
from tqdm import tqdm

from fireflyp.paths import run_lock, save_npz_atomically, trim_json_lines
from fireflyp.readers import open_npz

from .pgpe import Pgpe, PgpeConfig
from .policy import RunningNorm, SearchSpace, control_net
from .policy_file import Policy, save_policy
from .rollout import make_rollout
from .tasks import make_task


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    task: str = "ant_dir"
    controller: str = "plastic"
    generations: int = 100
    population: int = 32
    episode_length: int = 200
    backend: str | None = None      # None: the task's default
    seed: int = 0
    sigma_init: float = 1.0
    max_speed: float = 0.15
    coefficients: str = "synapse"   # policy.SearchSpace: per synapse, or pre/post factors
    max_env_steps: int | None = None   # stop once this many environment steps are spent (equal budgets)
    term_scale: tuple = (1.0, 1.0, 1.0, 1.0)   # multipliers of policy.PLASTIC_SCALE (α, β, γ, δ)

    def __post_init__(self):
        import math

        for name in ("sigma_init", "max_speed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
                raise ValueError(f"{name}={value!r}: must be a finite number > 0")
        scales = self.term_scale
        if len(scales) != 4 or not all(isinstance(v, (int, float)) and 0 < v < math.inf for v in scales):
            raise ValueError(f"term_scale={scales!r}: four finite numbers > 0 (alpha, beta, gamma, delta)")

    def pgpe(self) -> PgpeConfig:
        return PgpeConfig(population=self.population, sigma_init=self.sigma_init, max_speed=self.max_speed)


DEFAULTS = json.loads(json.dumps(dataclasses.asdict(TrainConfig())))   # as a checkpoint holds them
BUDGET = ("generations", "max_env_steps")   # may change between a run and its resume


def _load_checkpoint(path: Path, config: TrainConfig, pgpe: Pgpe, norm_size: int):
    with open_npz(path, "PGPE checkpoint") as data:
        try:
            saved = {**DEFAULTS, **json.loads(str(data["config"]))}   # fields added since default as before
            asked = json.loads(json.dumps(dataclasses.asdict(config)))   # tuples compare as the saved lists
            diff = {k: (saved[k], v) for k, v in asked.items() if k not in BUDGET and saved[k] != v}
            if diff:  # a larger budget than before is a resume that goes further
                raise ValueError(f"{path}: checkpoint of a different run (saved vs asked: {diff}); "
                                 "use another --out or the same settings")
            pgpe.load_state_dict(data)   # takes its own fields; it knows the numpy PGPE's checkpoints
            try:
                norm = RunningNorm.from_arrays(data)
            except ValueError as err:
                raise ValueError(f"{path}: {err}") from None
            env_steps = int(data["env_steps"])
        except (KeyError, TypeError, json.JSONDecodeError) as err:
            raise ValueError(f"{path}: not a fireflyp PGPE checkpoint (missing or bad {err})") from None
    if norm.total.shape != (norm_size,):
        raise ValueError(f"{path}: observation statistics of size {norm.total.shape}, expected ({norm_size},)")
    return norm, env_steps


def _save_checkpoint(path: Path, config: TrainConfig, pgpe: Pgpe, norm: RunningNorm, env_steps: int) -> None:
    save_npz_atomically(path, config=np.array(json.dumps(dataclasses.asdict(config))), **pgpe.state_dict(),
                        env_steps=np.array(env_steps), **norm.to_arrays())


def _trim_log(log: Path, generations: int) -> None:
    """Keep the log lines of the generations the checkpoint covers (0 .. generations - 1)."""
    trim_json_lines(log, "training log", "generation", generations)


def train(out: str | Path, config: TrainConfig, *, progress: bool = True) -> Policy:
    """Train (or resume) into ``out``, holding the folder for the run
    (:func:`fireflyp.paths.run_lock`: a second run on it is refused by name)."""
    out = Path(out)
    with run_lock(out, " ".join(_command(config, out))):   # also clears a SIGKILLed checkpoint's temporary
        return _train(out, config, progress)


def _train(out: Path, config: TrainConfig, progress: bool) -> Policy:
    task = make_task(config.task, config.backend, config.episode_length)
    net = control_net(task.input_size, task.action_size, config.controller)
    space = SearchSpace(net, config.controller, config.coefficients, config.term_scale)
    pgpe = Pgpe(space.dim, config.pgpe(), seed=config.seed)
    norm, env_steps = RunningNorm.empty(task.obs_size), 0
    checkpoint, log = out / "checkpoint.npz", out / "log.jsonl"
    if checkpoint.exists():
        norm, env_steps = _load_checkpoint(checkpoint, config, pgpe, task.obs_size)
    _trim_log(log, pgpe.generation)
    rollout = make_rollout(task, net, config.controller)
    targets = task.training_targets()
    base_key = jax.random.PRNGKey(config.seed)
    started = time.time()
    # the bar counts what bounds the run: environment steps under a step budget, else generations
    by_steps = config.max_env_steps is not None
    bar = tqdm(total=config.max_env_steps if by_steps else config.generations,
               initial=env_steps if by_steps else pgpe.generation, unit="step" if by_steps else "gen",
               unit_scale=by_steps, desc=f"{config.task} {config.controller}", disable=not progress, file=sys.stderr)
    for generation in range(pgpe.generation, config.generations):
        if by_steps and env_steps >= config.max_env_steps:
            break
        z = pgpe.ask()
        thetas = space.theta(np.concatenate([z, pgpe.mean[None]]))   # the last row: the current mean
        result = rollout(thetas, targets, norm.mean, norm.std, jax.random.fold_in(base_key, generation))
        returns = result["returns"]
        fitness = returns[:-1].sum(axis=1)
        mean_returns = returns[-1]
        if not np.isfinite(fitness).all():
            raise ValueError(f"generation {generation}: {int((~np.isfinite(fitness)).sum())} candidate(s) with a "
                             "non-finite fitness (the simulation diverged); the last checkpoint is kept")
        pgpe.tell(fitness)
        norm.update(result["obs_count"], result["obs_sum"], result["obs_sq"])
        env_steps += int(result["length"].sum())
        entry = dict(generation=generation, fitness_mean=float(fitness.mean()), fitness_max=float(fitness.max()),
                     mean_policy_return=float(mean_returns.mean()), mean_policy_returns=mean_returns.tolist(),
                     sigma_mean=float(pgpe.sigma.mean()), hidden_rate=float(result["hidden_rate"].mean()),
                     episode_length=float(result["length"].mean()), env_steps=env_steps,
                     seconds=round(time.time() - started, 1))
        with log.open("a") as f:
            f.write(json.dumps(entry) + "\n")
        _save_checkpoint(checkpoint, config, pgpe, norm, env_steps)
        bar.update(int(result["length"].sum()) if by_steps else 1)
        bar.set_postfix(mean_return=f"{entry['mean_policy_return']:.1f}", best=f"{fitness.max() / len(targets):.1f}")
    bar.close()
    meta = dict(training=dataclasses.asdict(config), generations_done=pgpe.generation, env_steps=env_steps,
                command=" ".join(_command(config, out)))
    policy = Policy(config.task, config.controller, net, space.theta(pgpe.mean[None])[0], norm, meta)
    save_policy(out / "policy.npz", policy)
    return policy


def _command(config: TrainConfig, out: Path) -> list[str]:
    return ["fireflyp", "control", "train", "--task", config.task, "--controller", config.controller,
            "--generations", str(config.generations), "--population", str(config.population),
            "--episode-length", str(config.episode_length), "--seed", str(config.seed),
            "--coefficients", config.coefficients, "--max-speed", f"{config.max_speed:g}",
            "--sigma-init", f"{config.sigma_init:g}", "--term-scale", ",".join(f"{v:g}" for v in config.term_scale),
            "--out", str(out),
            *(["--max-env-steps", str(config.max_env_steps)] if config.max_env_steps else []),
            *(["--backend", config.backend] if config.backend else [])]


def run_label(run) -> tuple[str, Path]:
    """``(controller, log.jsonl)`` of a run folder, from its checkpoint's settings."""
    run = Path(run)
    log, checkpoint = run / "log.jsonl", run / "checkpoint.npz"
    if not log.exists() or not checkpoint.exists():
        raise ValueError(f"{run}: not a `fireflyp control train` run folder (no log.jsonl/checkpoint.npz)")
    with open_npz(checkpoint, "PGPE checkpoint") as data:
        return json.loads(str(data["config"]))["controller"], log
