"""Evaluating trained controllers: target sweeps, perturbations, FP16 deployment, RTL.

* ``numerics="float32"``: the JAX controller (:mod:`.rollout`), what training ran;
* ``numerics="fp16"``: the bit-exact FP16 golden model (:class:`fireflyp.golden.Golden`)
  drives the environment — what the chip would do. Observations are normalized
  on the host in float32, then rounded to float16; the outputs come back as
  float16 and are clipped to the action range in float32.

Both use the same environment keys and injury masks, so for a given seed they
face the same episodes.
"""

from __future__ import annotations

import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from fireflyp.golden import COEFF_NAMES, F16, Golden
from fireflyp.provenance import recorded_path

from . import following
from .policy import normalize
from .policy_file import Policy, load_policy
from .results import RtlEpisode
from .rollout import NO_PERTURBATION, Perturbation, episode_keys, injury_masks, make_rollout
from .tasks import N_TRAIN, make_task

NUMERICS = ("float32", "fp16")


def _recorded(policy: Policy) -> str | None:
    path = policy.meta.get("path")
    return recorded_path(path) if path else None


def task_of(policy: Policy, episode_length: int | None = None, backend: str | None = None):
    training = policy.meta.get("training", {})
    return make_task(
        policy.task,
        backend or training.get("backend"),
        episode_length or training.get("episode_length", 200),
        version=policy.task_version,
        encoding=policy.encoding,
    )


def evaluate(
    policy: Policy | str | Path,
    *,
    targets=None,
    episodes: int = 1,
    numerics: str = "float32",
    perturbation: Perturbation = NO_PERTURBATION,
    seed: int = 0,
    record: bool = False,
    episode_length: int | None = None,
    progress: bool = True,
) -> dict:
    """Returns of ``policy`` on ``targets`` (default: the 72-target sweep), ``episodes`` each.

    The result's ``returns`` is ``(episodes, targets)``; ``train_mean`` and
    ``novel_mean`` split the default sweep into its 8 training and 64 novel
    targets, as ``following`` and (float32 only) ``clipped`` do: the share of action
    components outside [-1, 1] before the clip. With ``record``: per-step ``reward`` and ``progress`` ``(episodes,
    targets, T)``, and in float32 ``weight_change`` ``(episodes, targets, T, layers)``
    (:func:`.rollout.make_rollout`; the FP16 host loop does not record it).
    """
    if not isinstance(policy, Policy):
        policy = load_policy(policy)
    if numerics not in NUMERICS:
        raise ValueError(f"numerics={numerics!r}: expected one of {NUMERICS}")
    if episodes < 1:
        raise ValueError(f"episodes={episodes}: must be >= 1")
    task = task_of(policy, episode_length)
    perturbation.check(policy.net.sizes[-1], task.episode_length)
    sweep = targets is None
    targets = task.sweep_targets() if sweep else _check_targets(task, targets)
    if numerics == "float32":
        run = _float32_runner(task, policy, targets, perturbation, record)
    else:
        loop = HostLoop(task, policy)  # compiled once; a fresh golden model per episode (W from 0)

        def run(key):
            return host_episodes(loop, golden_controller(policy, len(targets)), targets, key, perturbation)

    episodes_out = []
    for e in tqdm(range(episodes), desc=f"{policy.task} {policy.controller} {numerics}", disable=not progress):
        episodes_out.append(run(jax.random.fold_in(jax.random.PRNGKey(seed), e)))
    returns = np.stack([o["returns"] for o in episodes_out])
    if not np.isfinite(returns).all():  # a diverged simulation is a failed evaluation, not a figure
        raise ValueError(
            f"{policy.meta.get('path', 'policy')}: {int((~np.isfinite(returns)).sum())} of "
            f"{returns.size} episode returns are NaN or infinite ({numerics}): the episode diverged"
        )
    reached = following.achieved(
        policy.task, *(np.stack([o[name] for o in episodes_out]) for name in ("outcome", "outcome_start", "alive"))
    )
    result = dict(
        task=policy.task,
        controller=policy.controller,
        numerics=numerics,
        episodes=episodes,
        episode_length=task.episode_length,
        seed=seed,
        perturbation=perturbation.__dict__,
        targets=np.asarray(targets).tolist(),
        returns=returns.tolist(),
        mean_return=float(returns.mean()),
        policy=_recorded(policy),
        achieved={name: value.tolist() for name, value in reached.items()},
    )
    if sweep:
        result.update(train_mean=float(returns[:, :N_TRAIN].mean()), novel_mean=float(returns[:, N_TRAIN:].mean()))
        parts = {"training": slice(None, N_TRAIN), "novel": slice(N_TRAIN, None)}
    else:
        parts = {"all": slice(None)}
    result["following"] = {
        part: following.summarize(policy.task, {k: v[:, cut] for k, v in reached.items()}, np.asarray(targets)[cut])
        for part, cut in parts.items()
    }
    if "clipped_rate" in episodes_out[0]:  # float32: the share of action components the clip cut
        clipped = np.stack([o["clipped_rate"] for o in episodes_out])  # (episodes, targets)
        result["clipped"] = {part: float(clipped[:, cut].mean()) for part, cut in parts.items()}
    if record or numerics == "fp16":
        for name in ("reward", "progress", "weight_change"):
            if name in episodes_out[0]:
                result[name] = np.stack([o[name] for o in episodes_out]).tolist()
    return result


def _check_targets(task, targets) -> np.ndarray:
    targets = np.asarray(targets, np.float64)
    if targets.ndim == 1 and targets.size % task.target_size == 0:  # a flat list, as the command line gives
        targets = targets.reshape(-1, task.target_size)
    if targets.ndim != 2 or targets.shape[1] != task.target_size or len(targets) < 1:
        raise ValueError(
            f"targets: {task.name} takes {task.target_size} number(s) per target, got an array of shape {targets.shape}"
        )
    if not np.isfinite(targets).all():
        raise ValueError("targets: contains NaN or infinity")
    return targets


def _float32_runner(task, policy: Policy, targets, perturbation: Perturbation, record: bool):
    rollout = make_rollout(task, policy.net, policy.controller, record=record)

    def run(key):
        out = rollout(policy.theta[None], targets, policy.norm.mean, policy.norm.std, key, perturbation)
        return {name: value[0] for name, value in out.items() if np.ndim(value) >= 2}

    return run


# --- FP16: the golden model in the loop ----------------------------------------------------


def golden_controller(policy: Policy, batch: int) -> Golden:
    """A :class:`Golden` holding the policy in float16, reset to ``batch`` episodes: plastic
    W starts at 0; the weight-trained controller gets its fixed W (plasticity off)."""
    layers = policy.layers16()
    if policy.controller == "plastic":
        golden = Golden(policy.net, layers)
        golden.reset(batch=batch)
        return golden
    zeros = [
        {name: np.zeros(policy.net.layer_shape(l), F16) for name in COEFF_NAMES} for l in range(policy.net.n_layers)
    ]
    golden = Golden(policy.net, zeros, plasticity=False)
    golden.reset(batch=batch)
    for l, layer in enumerate(layers):
        golden.weights[l][:] = layer["weight"]
    return golden


class HostLoop:
    """The host's side of a control step, jitted over a batch of episodes: observe, encode
    the target, step the environment."""

    def __init__(self, task, policy: Policy):
        self.task = task
        mean, std = jnp.asarray(policy.norm.mean, jnp.float32), jnp.asarray(policy.norm.std, jnp.float32)

        def inputs(state):
            x = jnp.concatenate([normalize(task.observe(state), mean, std, jnp), task.features(state)])
            return x.astype(jnp.float16)

        self.reset = jax.jit(jax.vmap(task.reset))
        self.inputs = jax.jit(jax.vmap(inputs))
        self.step = jax.jit(jax.vmap(task.step))
        self.progress = jax.jit(jax.vmap(task.progress))
        self.outcome = jax.jit(jax.vmap(task.outcome))
        self.switch = jax.jit(jax.vmap(task.switch))

    @staticmethod
    def actions(y16: np.ndarray, t: int, perturbation: Perturbation) -> np.ndarray:
        action = np.clip(y16.astype(np.float32), -1.0, 1.0)
        if 0 <= perturbation.fail_step <= t:
            action[:, perturbation.fail_actuator] = 0.0
        return action


def host_episodes(
    loop: HostLoop,
    controller,
    targets,
    key,
    perturbation: Perturbation = NO_PERTURBATION,
    *,
    progress: str | None = None,
) -> dict:
    """One episode per target with ``controller`` (a fresh :func:`golden_controller`, or
    anything with its ``step``) in the loop; an injury cuts ``controller.weights``.
    ``progress``: a label for a progress bar over the steps."""
    keys = episode_keys(key, len(targets))
    state = loop.reset(keys[:, 0], jnp.asarray(targets, jnp.float32))
    alive = np.ones(len(targets))
    start = np.asarray(loop.outcome(state))
    rewards, progressed, outcome, alives = [], [], [], []  # not `progress`: that is the bar's label
    for t in tqdm(range(loop.task.episode_length), desc=progress, disable=progress is None):
        if t == perturbation.injury_step:
            masks = jax.vmap(lambda k: injury_masks(controller.net, k, perturbation.injury_fraction))(keys[:, 1])
            for l, mask in enumerate(masks):
                controller.weights[l] = np.where(np.asarray(mask), controller.weights[l], F16(0))
        if t == perturbation.switch_step:
            state = loop.switch(state)
        y = controller.step(np.asarray(loop.inputs(state)))
        state = loop.step(state, jnp.asarray(loop.actions(y, t, perturbation)))
        rewards.append(np.asarray(state.reward) * alive)
        progressed.append(np.asarray(loop.progress(state)))
        outcome.append(np.asarray(loop.outcome(state)))
        alives.append(alive)
        alive = alive * (1.0 - np.asarray(state.done))
    reward = np.stack(rewards, axis=1)
    return dict(
        returns=reward.sum(axis=1),
        reward=reward,
        progress=np.stack(progressed, axis=1),
        outcome=np.stack(outcome, axis=1),
        outcome_start=start,
        alive=np.stack(alives, axis=1),
    )


def fp16_episodes(task, policy: Policy, targets, key, perturbation: Perturbation = NO_PERTURBATION) -> dict:
    """One episode per target with the FP16 golden model as the controller."""
    return host_episodes(HostLoop(task, policy), golden_controller(policy, len(targets)), targets, key, perturbation)


# --- one episode through the RTL --------------------------------------------------------------


def rtl_episode(
    policy: Policy | str | Path,
    target=None,
    *,
    steps: int = 100,
    seed: int = 0,
    hw=None,
    backend: str = "verilator",
    progress: bool = True,
) -> RtlEpisode:
    """One episode with the Verilator RTL as the controller and the FP16 golden model beside it.

    Every step's outputs must be bit-identical; W, V and traces are compared at the
    end. ``cycles_per_step`` is the device's own counter, step by step. ``target``:
    one target (default: the task's first training target).
    """
    from fireflyp import cycles
    from fireflyp.config import board_hardware
    from fireflyp.cosim.accelerator import Accelerator
    from fireflyp.cosim.host_link import line_us
    from fireflyp.cosim.lockstep import Lockstep
    from fireflyp.hdl.board import BoardConfig

    if not isinstance(policy, Policy):
        policy = load_policy(policy)
    if policy.controller != "plastic":
        raise ValueError("rtl_episode: the accelerator runs the plastic controller (W starts at zero)")
    hw = hw or board_hardware()  # the controller as deployed on the board
    task = task_of(policy, steps)
    targets = task.training_targets()[:1] if target is None else _check_targets(task, [target])
    if len(targets) != 1:
        raise ValueError(f"target: one {task.name} target, got {len(targets)}")
    started = time.perf_counter()
    with Accelerator(policy.net, policy.layers16(), hw, backend) as acc:
        lockstep = Lockstep(acc, golden_controller(policy, 1), hw)
        lockstep.reset()
        episode = host_episodes(
            HostLoop(task, policy),
            lockstep,
            targets,
            jax.random.PRNGKey(seed),
            progress="RTL episode" if progress else None,
        )
        steps_run = list(lockstep.steps)  # the counts before the state read's drain
        lockstep.check_state()  # W, V and traces at the end
        mismatches = [str(d) for d in lockstep.bit_divergences]
    # per step, counted from the step's start: the device's cycles and its answer, beside the model's
    counted, modelled = (np.array([getattr(s, name) for s in steps_run]) for name in ("cycles", "model_cycles"))
    step_start, model_step_start = np.r_[0, counted[:-1]], np.r_[0, modelled[:-1]]
    per_step, predicted = counted - step_start, modelled - model_step_start
    answers = np.array([s.answer for s in steps_run]) - step_start
    predicted_answers = np.array([s.model_answer for s in steps_run]) - model_step_start
    # the same episode with the FP16 golden model alone as the controller: the trajectory the
    # RTL-driven one must reproduce (same controller bits -> same actions -> same physics)
    alone = fp16_episodes(task, policy, targets, jax.random.PRNGKey(seed))
    steady = per_step[1:] if steps > 1 else per_step
    steady_answers = answers[1:] if steps > 1 else answers
    # every step moves the same words (the protocol fixes them); the largest, to be safe
    sent, received = (
        max(getattr(s, name) for s in steps_run[-len(steady) :]) for name in ("words_sent", "words_received")
    )
    baud = BoardConfig().baud
    return RtlEpisode(
        task=policy.task,
        policy=_recorded(policy),
        target=targets[0].tolist(),
        steps=steps,
        backend=backend,
        lanes=hw.lanes,
        clock_mhz=hw.clock_mhz,
        hardware=hw.to_dict(),
        bit_identical=not mismatches,
        mismatches=mismatches[:20],
        cycles_per_step=per_step.tolist(),
        cycles_equal_model=bool(np.array_equal(per_step, predicted)),
        cycles_per_step_mean=float(steady.mean()),
        cycles_per_step_max=int(steady.max()),
        us_per_step_mean=cycles.microseconds(float(steady.mean()), hw),
        rtl_return=float(episode["returns"][0]),
        golden_return=float(alone["returns"][0]),
        trajectory_rtl=episode["outcome"][0].tolist(),
        trajectory_golden=alone["outcome"][0].tolist(),
        trajectories_equal=bool(np.array_equal(episode["outcome"], alone["outcome"])),
        answer_cycles_per_step=answers.tolist(),
        answer_cycles_mean=float(steady_answers.mean()),
        answer_us_mean=cycles.microseconds(float(steady_answers.mean()), hw),
        answers_equal_model=bool(np.array_equal(answers, predicted_answers)),
        link_words_sent=int(sent),
        link_words_received=int(received),
        link_baud=baud,
        link_us_per_step=line_us(sent + received, baud),
        wall_s=time.perf_counter() - started,
    )


def write_json(result: "dict | RtlEpisode", path, inputs: dict | None = None) -> Path:
    """The result with its provenance; ``inputs`` defaults to the policy file it names."""
    from fireflyp.provenance import write_result

    if isinstance(result, RtlEpisode):
        result = result.to_dict()
    if inputs is None:
        inputs = {"policy": result["policy"]} if result.get("policy") else {}
    return write_result(path, result, inputs=inputs)
