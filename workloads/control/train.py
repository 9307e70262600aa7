"""PGPE training of a controller (plastic rule or weights) on a task's 8 training targets.

Fitness of a candidate (``fitness``): ``per_target`` (the default) ranks the candidates
on each training target separately and sums the centred ranks, so no target's return
scale dominates the search (a far cheetah velocity costs more per step than a near one);
``sum`` adds the raw returns (the first campaigns). Each generation also runs the current
mean (the policy that gets deployed), so the log has its learning curve.

Whether the search moves on signal is logged, not assumed: beside the mean's RMS
(``mean_rms``, in the search space's units) the log carries ``null_mean_rms``, the RMS
of the same PGPE fed random fitness for as many generations (a walk driven by noise
alone; replayed on resume, it depends only on the seed and the settings), and every
``rank_check_every`` generations ``rank_rho``: the Spearman correlation between the
population's fitness and its fitness on a second set of environment keys (near 0: the
ranks PGPE follows are luck). Those extra episodes are counted apart
(``check_env_steps``), not in the budget. With ``key_sets`` N > 1 a candidate's
returns are averaged over N sets of environment keys before the ranks (where one draw's
ranks are luck; the rank check then draws N other sets). Episodes run ``envs_per_call`` at a time
(one compiled call of ≤ 128 environments measured fastest on this CPU: docs/control.md).
With ``switch_step`` S every training episode's target switches at step S to the task's
:meth:`~.tasks.Task.switched_target` (the ant turns about, the cheetah's velocity is
mirrored in its range), so the return rewards re-adapting as well as following: the
adaptation test's switch, trained for.

With ``clip_cost`` c > 0 the fitness (not the logged returns) charges each episode
c × (its share of action components outside [-1, 1]) × ``episode_length``: the reward's
own action cost sees the clipped action, so nothing else asks a search for actions in
range (docs/control.md, "Where the results stand"). ``start_from`` RUN starts a new run
folder from another run's last checkpoint (its search state, observation statistics and
step count) where only the fitness may differ (:data:`WARM_START_MAY_DIFFER`): a
fine-tune of a trained search under another fitness, its log going on from that
generation.

The run folder holds:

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
from typing import Any

import jax
import numpy as np
from tqdm import tqdm

from fireflyp.paths import run_lock, save_npz_atomically, trim_json_lines
from fireflyp.readers import open_npz, read_json_lines

from . import ENCODINGS, ENVS_PER_CALL, LATEST_TASK_VERSION, MAX_SPEED, POPULATION, READOUT_SCALE, TASK_VERSIONS
from .pgpe import Pgpe, PgpeConfig
from .policy import RunningNorm, SearchSpace, control_net
from .policy_file import Policy, save_policy
from .rollout import Perturbation, make_rollout
from .tasks import make_task


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    task: str = "ant_dir"
    controller: str = "plastic"
    generations: int = 100
    population: int = POPULATION  # this and max_speed: the package's __init__ says why
    episode_length: int = 200
    backend: str | None = None  # None: the task's default
    seed: int = 0
    sigma_init: float = 1.0
    max_speed: float = MAX_SPEED
    coefficients: str = "synapse"  # policy.SearchSpace: per synapse, or pre/post factors
    max_env_steps: int | None = None  # stop once this many environment steps are spent (equal budgets)
    term_scale: tuple = (1.0, 1.0, 1.0, 1.0)  # multipliers of policy.PLASTIC_SCALE (α, β, γ, δ)
    task_version: int = LATEST_TASK_VERSION  # tasks.py: the targets (the cheetah's range)
    target_encoding: str | None = None  # tasks.ENCODINGS; None: the version's own
    readout_scale: float = READOUT_SCALE  # policy.READOUT_SCALE: the readout's rule terms
    fitness: str = "per_target"  # FITNESS: how returns on the targets become one number
    envs_per_call: int = ENVS_PER_CALL  # episodes per compiled call (speed only)
    devices: int = 1  # JAX devices sharing each call's candidates (rollout.py)
    rank_check_every: int = 10  # generations between rank checks; 0: none
    key_sets: int = 1  # environment key sets a candidate's returns are averaged over
    switch_step: int = -1  # train on episodes whose target switches at this step (-1: none)
    clip_cost: float = 0.0  # the fitness's cost per step of fully clipped actions (0: none)
    start_from: str | None = None  # a run folder whose last checkpoint this run starts from

    def __post_init__(self):
        import math

        if self.task_version not in TASK_VERSIONS or isinstance(self.task_version, bool):
            raise ValueError(f"task_version={self.task_version!r}: expected one of {TASK_VERSIONS}")
        if self.target_encoding is not None and self.target_encoding not in ENCODINGS:
            raise ValueError(f"target_encoding={self.target_encoding!r}: expected one of {ENCODINGS} or None")
        if self.fitness not in FITNESS:
            raise ValueError(f"fitness={self.fitness!r}: expected one of {FITNESS}")
        for name, least in (("envs_per_call", 1), ("rank_check_every", 0), ("devices", 1), ("key_sets", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise ValueError(f"{name}={value!r}: must be an integer >= {least}")
        cost = self.clip_cost  # 0 is allowed (no cost), unlike the positive settings below
        if isinstance(cost, bool) or not isinstance(cost, (int, float)) or not 0 <= cost < math.inf:
            raise ValueError(f"clip_cost={cost!r}: must be a finite number >= 0")
        for name in ("sigma_init", "max_speed", "readout_scale"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
                raise ValueError(f"{name}={value!r}: must be a finite number > 0")
        if isinstance(self.switch_step, bool) or not isinstance(self.switch_step, int):
            raise ValueError(f"switch_step={self.switch_step!r}: must be an integer")
        if self.switch_step != -1 and not 0 < self.switch_step < self.episode_length:
            raise ValueError(
                f"switch_step={self.switch_step}: must be in 1..{self.episode_length - 1} (a step of the "
                f"{self.episode_length}-step episode after its first), or -1 for none"
            )
        scales = self.term_scale
        if len(scales) != 4 or not all(isinstance(v, (int, float)) and 0 < v < math.inf for v in scales):
            raise ValueError(f"term_scale={scales!r}: four finite numbers > 0 (alpha, beta, gamma, delta)")

    def pgpe(self) -> PgpeConfig:
        return PgpeConfig(population=self.population, sigma_init=self.sigma_init, max_speed=self.max_speed)

    def perturbation(self) -> Perturbation:
        """What the training episodes run under: the target switch, or nothing."""
        return Perturbation(switch_step=self.switch_step)


FITNESS = ("per_target", "sum")
DEFAULTS = json.loads(json.dumps(dataclasses.asdict(TrainConfig())))  # as a checkpoint holds them
# a checkpoint written before these fields existed ran with these values, not today's defaults
BEFORE_FIELDS = dict(
    task_version=1,
    target_encoding=None,
    readout_scale=1.0,
    fitness="sum",
    envs_per_call=128,
    rank_check_every=0,
    devices=1,
)
# may change between a run and its resume: the budget, how the work is cut (not what it
# computes), and how many key sets a fitness averages (the estimate of each candidate's
# fitness, not the search's state: a run whose ranks turn out to be luck can go on with more;
# each log line names its own)
BUDGET = ("generations", "max_env_steps", "envs_per_call", "rank_check_every", "devices", "key_sets")
# may differ between a warm start (``start_from``) and the run it starts from: what the
# fitness asks for, not the search space, the task or PGPE's settings
WARM_START_MAY_DIFFER = ("fitness", "clip_cost", "switch_step", "start_from")


def saved_config(data) -> dict:
    """A checkpoint's settings (its ``config`` array), the fields it predates filled with
    what such a run used: today's defaults, or for the fields of task version 2 the
    values before them (:data:`BEFORE_FIELDS`)."""
    return {**DEFAULTS, **BEFORE_FIELDS, **json.loads(str(data["config"]))}


def checkpoint_policy(run: str | Path) -> tuple[Policy, TrainConfig]:
    """The policy of a run folder's last checkpoint (the search's mean), with the run's
    settings, without touching the folder: a copy is resumed for zero generations. A run
    still going, or stopped before its budget, can be evaluated this way."""
    import shutil
    import tempfile

    run = Path(run)
    saved, generation = _saved_run(run)
    config = dataclasses.replace(saved, generations=generation, max_env_steps=None)
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / run.name
        shutil.copytree(run, copy, ignore=shutil.ignore_patterns(".fireflyp-run.lock"))
        return train(copy, config, progress=False), config


def search_state(run: str | Path):
    """A run folder's search as its last checkpoint left it, read and not resumed:
    ``(config, task, space, pgpe, norm)`` — the settings, the task, the search space, the
    PGPE state (mean, σ) and the observation statistics."""
    run = Path(run)
    config, _ = _saved_run(run)
    task, space, pgpe = _search(config)
    norm, _ = _load_checkpoint(run / "checkpoint.npz", config, pgpe, task.obs_size)
    return config, task, space, pgpe, norm


def _saved_run(run: Path) -> tuple[TrainConfig, int]:
    """A run folder's settings (as :func:`saved_config` fills them) and its checkpoint's generation."""
    with open_npz(run / "checkpoint.npz", "PGPE checkpoint") as data:
        saved = saved_config(data)
        generation = int(data["generation"])
    saved["term_scale"] = tuple(saved["term_scale"])  # the checkpoint's JSON holds a list
    return TrainConfig(**saved), generation


def _search(config: TrainConfig):
    """``(task, space, pgpe)`` for ``config``: the task, the search space over its
    controller, and a fresh PGPE (a checkpoint's state is loaded into it after)."""
    task = make_task(config.task, config.backend, config.episode_length, config.task_version, config.target_encoding)
    net = control_net(task.input_size, task.action_size, config.controller)
    space = SearchSpace(net, config.controller, config.coefficients, config.term_scale, config.readout_scale)
    return task, space, Pgpe(space.dim, config.pgpe(), seed=config.seed)


def export_policy(run: str | Path, out: str | Path) -> Policy:
    """Write the policy of a run folder's last checkpoint to ``out`` (a policy file to
    evaluate or ship), with the run's log up to that checkpoint beside it (``out`` with
    ``.log.jsonl``) and, as its command, the one that continues the run (not the
    zero-generation resume that wrote it). A run still going is read from one copy of its
    folder, so the policy, its settings and its log are of the same checkpoint."""
    import shutil
    import tempfile

    run = Path(run)
    run_label(run)  # a run folder, or an error that says it is not one
    with tempfile.TemporaryDirectory() as tmp:
        snapshot = Path(tmp) / run.name
        shutil.copytree(run, snapshot, ignore=shutil.ignore_patterns(".fireflyp-run.lock"))
        policy, _ = checkpoint_policy(snapshot)
        saved, _ = _saved_run(snapshot)
        entries = read_json_lines(snapshot / "log.jsonl", "training log", torn_tail="drop")
    done = policy.meta["generations_done"]
    log = "".join(json.dumps(entry) + "\n" for entry in entries if entry["generation"] < done)
    meta = {**policy.meta, "command": " ".join(_command(saved, run)), "run": run.as_posix()}
    policy = dataclasses.replace(policy, meta=meta)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_policy(out, policy)
    out.with_suffix(".log.jsonl").write_text(log)
    return policy


def _load_checkpoint(path: Path, config: TrainConfig, pgpe: Pgpe, norm_size: int, may_differ: tuple = ()):
    with open_npz(path, "PGPE checkpoint") as data:
        try:
            saved = saved_config(data)
            asked = json.loads(json.dumps(dataclasses.asdict(config)))  # tuples compare as the saved lists
            free = BUDGET + may_differ
            diff = {k: (saved[k], v) for k, v in asked.items() if k not in free and saved[k] != v}
            if diff:  # a larger budget than before is a resume that goes further
                raise ValueError(
                    f"{path}: checkpoint of a different run (saved vs asked: {diff}); "
                    "use another --out or the same settings"
                    + (f" (a warm start may change only {', '.join(may_differ)})" if may_differ else "")
                )
            pgpe.load_state_dict(data)  # takes its own fields; it knows the numpy PGPE's checkpoints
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
    save_npz_atomically(
        path,
        config=np.array(json.dumps(dataclasses.asdict(config))),
        **pgpe.state_dict(),
        env_steps=np.array(env_steps),
        **norm.to_arrays(),
    )


def _trim_log(log: Path, generations: int) -> None:
    """Keep the log lines of the generations the checkpoint covers (0 .. generations - 1)."""
    trim_json_lines(log, "training log", "generation", generations)


def train(out: str | Path, config: TrainConfig, *, progress: bool = True) -> Policy:
    """Train (or resume) into ``out``, holding the folder for the run
    (:func:`fireflyp.paths.run_lock`: a second run on it is refused by name). Under
    ``jax.distributed`` (:func:`~fireflyp.workloads.control.rollout.join_processes`) every
    process trains the same search and process 0 alone holds and writes the folder; the
    others read its checkpoint to resume (a folder every host sees)."""
    out = Path(out)
    if jax.process_index() != 0:
        policy = _train(out, config, progress=False, writes=False)
    else:
        with run_lock(out, " ".join(_command(config, out))):  # also clears a SIGKILLed checkpoint's temporary
            policy = _train(out, config, progress, writes=True)
    if jax.process_count() > 1:  # the writer finishes later; meet it here, so all reach JAX's shutdown together
        from jax.experimental import multihost_utils

        multihost_utils.sync_global_devices("fireflyp training done")
    return policy


def _train(out: Path, config: TrainConfig, progress: bool, writes: bool) -> Policy:
    task, space, pgpe = _search(config)
    net = space.net
    norm, env_steps = RunningNorm.empty(task.obs_size), 0
    checkpoint, log = out / "checkpoint.npz", out / "log.jsonl"
    if checkpoint.exists():
        norm, env_steps = _load_checkpoint(checkpoint, config, pgpe, task.obs_size)
    elif config.start_from is not None:
        source = Path(config.start_from) / "checkpoint.npz"
        if not source.exists():
            raise ValueError(f"start_from={config.start_from!r}: no checkpoint.npz there to start from")
        norm, env_steps = _load_checkpoint(source, config, pgpe, task.obs_size, WARM_START_MAY_DIFFER)
    if writes:
        _trim_log(log, pgpe.generation)
    null = NullWalk(space.dim, config, pgpe.generation)
    rollout = make_rollout(task, net, config.controller, devices=config.devices)
    targets = task.training_targets()
    chunk = max(1, config.envs_per_call // len(targets))  # candidates per compiled call
    base_key = jax.random.PRNGKey(config.seed)
    started = time.time()
    # the bar counts what bounds the run: environment steps under a step budget, else generations
    by_steps = config.max_env_steps is not None
    bar = tqdm(
        total=config.max_env_steps if by_steps else config.generations,
        initial=env_steps if by_steps else pgpe.generation,
        unit="step" if by_steps else "gen",
        unit_scale=by_steps,
        desc=f"{config.task} {config.controller}",
        disable=not progress,
        file=sys.stderr,
    )

    def scored(rows, key) -> dict:  # the rows' episodes under each of the run's key sets, averaged
        keys = environment_key_sets(key, config.key_sets)
        return _averaged(candidate_episodes(rollout, rows, targets, norm, keys, chunk, config.perturbation()))

    for generation in range(pgpe.generation, config.generations):
        if config.max_env_steps is not None and env_steps >= config.max_env_steps:
            break
        z = pgpe.ask()
        thetas = space.theta(np.concatenate([z, pgpe.mean[None]]))  # the last row: the current mean
        key = jax.random.fold_in(base_key, generation)
        result = scored(thetas, key)
        returns = result["returns"]
        if not np.isfinite(returns).all():
            raise ValueError(
                f"generation {generation}: {int((~np.isfinite(returns).all(axis=1)).sum())} "
                "candidate(s) with a non-finite return (the simulation diverged); "
                "the last checkpoint is kept"
            )
        fitness = shaped_fitness(charged(result, config)[:-1], config.fitness)
        entry: dict[str, Any] = {"generation": generation, "key_sets": config.key_sets}
        if config.rank_check_every and generation % config.rank_check_every == 0:
            again = scored(thetas[:-1], jax.random.fold_in(key, RANK_CHECK_KEY))
            rho = spearman(fitness, shaped_fitness(charged(again, config), config.fitness))
            entry.update(
                rank_rho=rho if np.isfinite(rho) else None,  # None: a constant fitness, no ranks
                check_env_steps=int(again["length"].sum()),
            )
        pgpe.tell(fitness)
        null.step()
        norm.update(result["obs_count"], result["obs_sum"], result["obs_sq"])
        env_steps += int(result["length"].sum())
        mean_returns = returns[-1]
        raw = returns[:-1].sum(axis=1)
        entry.update(
            fitness_mean=float(raw.mean()),
            fitness_max=float(raw.max()),
            mean_policy_return=float(mean_returns.mean()),
            mean_policy_returns=mean_returns.tolist(),
            sigma_mean=float(pgpe.sigma.mean()),
            sigma_by_term=_sigma_by_term(space, pgpe.sigma),
            mean_rms=rms(pgpe.mean),
            null_mean_rms=rms(null.mean),
            mean_policy_clipped=float(result["clipped_rate"][-1].mean()),
            hidden_rate=float(result["hidden_rate"].mean()),
            episode_length=float(result["length"].mean()),
            env_steps=env_steps,
            seconds=round(time.time() - started, 1),
        )
        if writes:
            with log.open("a") as f:
                f.write(json.dumps(entry) + "\n")
            _save_checkpoint(checkpoint, config, pgpe, norm, env_steps)
        bar.update(int(result["length"].sum()) if by_steps else 1)
        bar.set_postfix(
            mean_return=f"{entry['mean_policy_return']:.1f}",
            drift=f"{entry['mean_rms'] / max(entry['null_mean_rms'], 1e-12):.2f}x noise",
        )
    bar.close()
    meta = dict(
        training=dataclasses.asdict(config),
        generations_done=pgpe.generation,
        env_steps=env_steps,
        command=" ".join(_command(config, out)),
    )
    policy = Policy(config.task, config.controller, net, space.theta(pgpe.mean[None])[0], norm, meta)
    if writes:
        save_policy(out / "policy.npz", policy)
    return policy


RANK_CHECK_KEY = 1 << 30  # folded into a generation's key: the rank check's second set of episodes
AVERAGED = ("returns", "hidden_rate", "clipped_rate")  # per candidate and target, over the key sets


def environment_key_sets(key, count: int) -> list:
    """``count`` environment key sets: ``key`` itself first (one set is the run without
    the option, number for number), then ``key`` folded with 1, 2, … (far from
    :data:`RANK_CHECK_KEY`)."""
    return [key] + [jax.random.fold_in(key, s) for s in range(1, count)]


def candidate_episodes(
    rollout, thetas, targets, norm: RunningNorm, keys: list, chunk: int, perturbation: Perturbation
) -> list[dict]:
    """Each candidate's episodes on every target, one result per key set of ``keys``: the
    rollout over ``thetas`` ``chunk`` candidates per call (every call of a set shares its
    key, so a candidate's episodes do not depend on how the rows are cut), per-episode
    arrays concatenated, the observation moments summed."""
    return [_episodes(rollout, thetas, targets, norm, key, chunk, perturbation) for key in keys]


def _averaged(runs: list[dict]) -> dict:
    """The episodes of several key sets as one: each candidate's returns on a target, its
    spike and clip rates, averaged over the sets (a fitness less bound to one draw of the
    starting states, where one draw's ranks do not reproduce on another); the episodes'
    lengths kept one per episode (``length (C, K × sets)``: their sum is the steps spent),
    the observation moments summed over all."""
    if len(runs) == 1:
        return runs[0]
    merged = {name: np.mean([run[name] for run in runs], axis=0) for name in AVERAGED}
    merged["length"] = np.concatenate([run["length"] for run in runs], axis=1)
    for name in ("obs_count", "obs_sum", "obs_sq"):
        merged[name] = sum(run[name] for run in runs)
    return merged


def _episodes(rollout, thetas, targets, norm: RunningNorm, key, chunk: int, perturbation: Perturbation) -> dict:
    parts = [
        rollout(thetas[i : i + chunk], targets, norm.mean, norm.std, key, perturbation)
        for i in range(0, len(thetas), chunk)
    ]
    merged = {}
    for name in parts[0]:
        values = [part[name] for part in parts]
        merged[name] = sum(values) if name.startswith("obs_") else np.concatenate(values)
    return merged


def charged(result: dict, config: TrainConfig) -> np.ndarray:
    """``(C, K)`` returns as the fitness sees them: less ``clip_cost`` per step of fully
    clipped actions, over the episode's nominal length (the logged returns stay the task's)."""
    returns = np.asarray(result["returns"], np.float64)
    if not config.clip_cost:
        return returns
    return returns - config.clip_cost * config.episode_length * np.asarray(result["clipped_rate"], np.float64)


def shaped_fitness(returns: np.ndarray, how: str) -> np.ndarray:
    """``(C, K)`` returns → ``(C,)`` fitness: the sum over targets, or (``per_target``) the
    sum of each target's centred ranks in [-0.5, 0.5] (ties share their mean rank)."""
    returns = np.asarray(returns, np.float64)
    if how == "sum":
        return returns.sum(axis=1)
    ranks = np.stack([_ranks(column) for column in returns.T], axis=1)
    return (ranks / max(len(returns) - 1, 1) - 0.5).sum(axis=1)


def _ranks(values: np.ndarray) -> np.ndarray:
    """0-based ranks, ties given their mean rank (scipy.stats.rankdata − 1, without scipy)."""
    order = np.argsort(values, kind="stable")
    _, first, counts = np.unique(values[order], return_index=True, return_counts=True)
    ranks = np.empty(len(values))
    ranks[order] = np.repeat(first + (counts - 1) / 2, counts)
    return ranks


def spearman(a, b) -> float:
    """Spearman's rank correlation (NaN when either side is constant)."""
    ra, rb = _ranks(np.asarray(a, np.float64)), _ranks(np.asarray(b, np.float64))
    ra, rb = ra - ra.mean(), rb - rb.mean()
    denominator = np.sqrt((ra**2).sum() * (rb**2).sum())
    return float((ra * rb).sum() / denominator) if denominator > 0 else float("nan")


def rms(values) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def _sigma_by_term(space: SearchSpace, sigma: np.ndarray) -> dict:
    """Mean σ per rule term and layer (or per weight layer): ``{"alpha1": …, "weight2": …}``."""
    return {f"{name}{layer + 1}": float(sigma[cut].mean()) for name, layer, cut in space.block_slices()}


class NullWalk:
    """The run's PGPE fed random fitness: how far noise alone moves the mean. Deterministic in
    the seed and the settings, so a resumed run replays it to where its checkpoint is."""

    SEED_OFFSET = 7919  # its own stream of samples, apart from the run's

    def __init__(self, dim: int, config: TrainConfig, generations_done: int = 0):
        self._pgpe = Pgpe(dim, config.pgpe(), seed=config.seed + self.SEED_OFFSET)
        self._seed = config.seed
        for _ in range(generations_done):
            self.step()

    def step(self) -> None:
        self._pgpe.ask()
        noise = np.random.default_rng([self._seed, self._pgpe.generation]).standard_normal(self._pgpe.config.population)
        self._pgpe.tell(noise)

    @property
    def mean(self) -> np.ndarray:
        return self._pgpe.mean


def _command(config: TrainConfig, out: Path) -> list[str]:
    return [
        "fireflyp",
        "control",
        "train",
        "--task",
        config.task,
        "--controller",
        config.controller,
        "--generations",
        str(config.generations),
        "--population",
        str(config.population),
        "--episode-length",
        str(config.episode_length),
        "--seed",
        str(config.seed),
        "--coefficients",
        config.coefficients,
        "--max-speed",
        f"{config.max_speed:g}",
        "--sigma-init",
        f"{config.sigma_init:g}",
        "--term-scale",
        ",".join(f"{v:g}" for v in config.term_scale),
        "--task-version",
        str(config.task_version),
        *(["--target-encoding", config.target_encoding] if config.target_encoding else []),
        "--readout-scale",
        f"{config.readout_scale:g}",
        "--fitness",
        config.fitness,
        "--envs-per-call",
        str(config.envs_per_call),
        "--rank-check-every",
        str(config.rank_check_every),
        *(["--key-sets", str(config.key_sets)] if config.key_sets > 1 else []),
        *(["--switch-step", str(config.switch_step)] if config.switch_step != -1 else []),
        *(["--clip-cost", f"{config.clip_cost:g}"] if config.clip_cost else []),
        *(["--start-from", config.start_from] if config.start_from is not None else []),
        *(["--devices", str(config.devices)] if config.devices > 1 else []),
        "--out",
        str(out),
        *(["--max-env-steps", str(config.max_env_steps)] if config.max_env_steps else []),
        *(["--backend", config.backend] if config.backend else []),
    ]


def run_label(run) -> tuple[str, Path]:
    """``(controller, log.jsonl)`` of a run folder, from its checkpoint's settings."""
    run = Path(run)
    log, checkpoint = run / "log.jsonl", run / "checkpoint.npz"
    if not log.exists() or not checkpoint.exists():
        raise ValueError(f"{run}: not a `fireflyp control train` run folder (no log.jsonl/checkpoint.npz)")
    with open_npz(checkpoint, "PGPE checkpoint") as data:
        return json.loads(str(data["config"]))["controller"], log
