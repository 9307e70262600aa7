"""Episodes of a task under the JAX SNN controller, batched over candidates and targets.

One compiled function runs ``(candidates, targets)`` episodes in ``lax.scan``;
candidates share the environment keys (common random numbers, so PGPE ranks
policies, not luck). Perturbations are traced values, so one compile serves all:

* leg failure: from step ``fail_step`` on, actuator ``fail_actuator`` is held at 0;
* neural injury: at step ``injury_step``, a random ``injury_fraction`` of every
  layer's synapses is set to 0 (the plastic rule may regrow them; fixed weights
  stay cut);
* target switch: from step ``switch_step`` on, the episode's target is
  :meth:`Task.switched_target` of the one it started with (the adaptation test).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from . import snn
from .policy import normalize


@dataclasses.dataclass(frozen=True)
class Perturbation:
    fail_step: int = -1  # -1: off
    fail_actuator: int = 0
    injury_step: int = -1  # -1: off
    injury_fraction: float = 0.5
    switch_step: int = -1  # -1: off

    def check(self, n_actuators: int, episode_length: int) -> "Perturbation":
        """Refuse what a traced rollout would silently ignore (an out-of-range actuator
        one-hot encodes to all zeros; a step past the episode never comes)."""
        for name in ("fail_step", "injury_step", "switch_step"):
            step = getattr(self, name)
            if step != -1 and not 0 <= step < episode_length:
                raise ValueError(
                    f"{name}={step}: must be in 0..{episode_length - 1} (the episode has "
                    f"{episode_length} steps), or -1 for none"
                )
        if self.fail_step != -1 and not 0 <= self.fail_actuator < n_actuators:
            raise ValueError(f"fail_actuator={self.fail_actuator}: this task has actuators 0..{n_actuators - 1}")
        if self.injury_step != -1 and not 0.0 <= self.injury_fraction <= 1.0:
            raise ValueError(f"injury_fraction={self.injury_fraction}: must be between 0 and 1")
        return self

    def as_array(self):
        return jnp.asarray(
            [self.fail_step, self.fail_actuator, self.injury_step, self.injury_fraction, self.switch_step], jnp.float32
        )


NO_PERTURBATION = Perturbation()


def episode_keys(key, n_targets: int):
    """Per target ``(env reset key, injury mask key)``: shared by the float32 and FP16 runs."""
    keys = jax.random.split(key, n_targets)
    return jax.vmap(jax.random.split)(keys)


def injury_masks(net, key, fraction):
    """Per layer, 1 where a synapse survives the injury (``fraction`` of them are cut)."""
    return tuple(
        jax.random.uniform(jax.random.fold_in(key, l), net.layer_shape(l)) >= fraction for l in range(net.n_layers)
    )


def make_rollout(task, net, controller: str, *, record: bool = False, devices: int = 1):
    """``fn(thetas (C, D), targets (K, t), mean, std, key, perturbation) -> dict`` (jitted).

    ``devices``: how many of JAX's local devices share the candidates (the population axis
    sharded over a one-axis mesh, XLA partitioning the program: several GPUs, or the CPU
    cores of one host split with ``XLA_FLAGS=--xla_force_host_platform_device_count=N``).
    Each candidate's episodes are computed as on one device; only the sums of the
    observation moments over candidates may differ in their last float32 bits.

    Returns ``returns (C, K)``, ``length (C, K)`` (steps before termination), the
    observation moments ``obs_count, obs_sum, obs_sq`` over every live step, the
    hidden layer's mean spike rate ``hidden_rate (C, K)``, the fraction of action
    components outside [-1, 1] before the clip ``clipped_rate (C, K)``, what each episode achieved
    (``outcome (C, K, T, m)`` after every step, ``outcome_start (C, K, m)`` at reset,
    ``alive (C, K, T)``: :mod:`.following` reads them), and with ``record`` per-step
    ``reward`` and ``progress`` ``(C, K, T)`` and ``weight_change (C, K, T, L)``, the RMS
    of each layer's ``W(t) - W(t - 1)`` over its synapses (the plastic rule's update, an
    injury's cut; 0 for fixed weights otherwise).
    """
    length = task.episode_length

    def episode(theta, target, mean, std, keys, perturb):
        params = snn.unflatten(net, controller, theta)
        env_state = task.reset(keys[0], target)
        snn_state = snn.initial_state(net, controller, params)
        masks = injury_masks(net, keys[1], perturb[3])
        fail_mask = 1.0 - jax.nn.one_hot(perturb[1].astype(jnp.int32), task.action_size)

        def body(carry, t):
            env_state, snn_state, alive = carry
            snn_state = jax.lax.cond(t == perturb[2], lambda s: snn.injure(s, masks), lambda s: s, snn_state)
            env_state = jax.lax.cond(t == perturb[4], task.switch, lambda s: s, env_state)
            obs = task.observe(env_state)
            x = jnp.concatenate([normalize(obs, mean, std, jnp), task.features(env_state)])
            snn_state, y = snn.step(net, controller, params, snn_state, x)
            action = jnp.clip(y, -1.0, 1.0)
            action = jnp.where((perturb[0] >= 0) & (t >= perturb[0]), action * fail_mask, action)
            env_state = task.step(env_state, action)
            hidden = jnp.mean(snn_state.traces[1] - net.lam * carry[1].traces[1])  # this step's spikes
            clipped = jnp.mean(jnp.abs(y) > 1.0)  # the fraction of the action the range cut
            out = dict(
                reward=env_state.reward * alive,
                obs=obs,
                alive=alive,
                hidden=hidden * alive,
                clipped=clipped * alive,
                progress=task.progress(env_state),
                outcome=task.outcome(env_state),
            )
            if record:  # each layer's W moved by the step: the rule's update, an injury's cut
                moved = zip(snn_state.weights, carry[1].weights)
                out["weight_change"] = jnp.stack([jnp.sqrt(jnp.mean((new - old) ** 2)) for new, old in moved])
            alive = alive * (1.0 - env_state.done)
            return (env_state, snn_state, alive), out

        start = task.outcome(env_state)
        _, out = jax.lax.scan(body, (env_state, snn_state, jnp.ones(())), jnp.arange(length))
        alive = out["alive"]
        result = dict(
            returns=out["reward"].sum(),
            length=alive.sum(),
            obs_count=alive.sum(),
            obs_sum=(out["obs"] * alive[:, None]).sum(0),
            obs_sq=(out["obs"] ** 2 * alive[:, None]).sum(0),
            hidden_rate=out["hidden"].sum() / jnp.maximum(alive.sum(), 1.0),
            clipped_rate=out["clipped"].sum() / jnp.maximum(alive.sum(), 1.0),
            outcome=out["outcome"],
            outcome_start=start,
            alive=alive,
        )
        if record:
            result.update(reward=out["reward"], progress=out["progress"], weight_change=out["weight_change"])
        return result

    per_target = jax.vmap(episode, in_axes=(None, 0, None, None, 0, None))

    @jax.jit
    def run(thetas, real, targets, mean, std, key, perturb):
        keys = episode_keys(key, targets.shape[0])
        out = jax.vmap(per_target, in_axes=(0, None, None, None, None, None))(thetas, targets, mean, std, keys, perturb)
        for name in ("obs_count", "obs_sum", "obs_sq"):  # padding rows (real = 0) count for nothing
            weight = real.reshape(real.shape + (1,) * (out[name].ndim - 1))
            out[name] = (out[name] * weight).sum(axis=(0, 1))
        return out

    spread = _candidate_sharding(devices)
    compiled: dict = {}  # under jax.distributed: the rollout compiled per argument shapes

    def call(thetas, targets, mean, std, key, perturbation: Perturbation = NO_PERTURBATION):
        thetas = np.asarray(thetas, np.float32)
        count = len(thetas)
        real = np.ones(count, np.float32)
        if spread is not None and count % devices:  # pad to a multiple of the devices, rows that count nothing
            pad = devices - count % devices
            thetas = np.concatenate([thetas, np.repeat(thetas[-1:], pad, axis=0)])
            real = np.concatenate([real, np.zeros(pad, np.float32)])
        if spread is not None:  # each device (of every process, under jax.distributed) takes its rows
            thetas, real = _placed(thetas, spread), _placed(real, spread)
        else:
            thetas, real = jnp.asarray(thetas), jnp.asarray(real)
        args = (
            thetas,
            real,
            jnp.asarray(targets, jnp.float32),
            jnp.asarray(mean, jnp.float32),
            jnp.asarray(std, jnp.float32),
            key,
            perturbation.as_array(),
        )
        out = _to_host(_run_everywhere(run, args, compiled) if jax.process_count() > 1 else run(*args))
        return {name: value if name.startswith("obs_") else value[:count] for name, value in out.items()}

    return call


def _candidate_sharding(devices: int):
    """The population axis over the first ``devices`` of JAX's devices (``None`` for one): the
    local ones, or under :func:`join_processes` every process's, process 0's first."""
    if isinstance(devices, bool) or not isinstance(devices, int) or devices < 1:
        raise ValueError(f"devices={devices!r}: must be an integer >= 1")
    if devices == 1 and jax.process_count() == 1:
        return None
    available = jax.devices()
    if jax.process_count() > 1 and devices != len(available):
        raise ValueError(
            f"devices={devices}: under jax.distributed every process's devices share the candidates "
            f"({len(available)} in all, over {jax.process_count()} processes)"
        )
    if devices > len(available):
        raise ValueError(
            f"devices={devices}: JAX sees {len(available)} device(s) ({available[0].platform}); "
            "on a CPU, XLA_FLAGS=--xla_force_host_platform_device_count=N makes N of them"
        )
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    return NamedSharding(Mesh(np.array(available[:devices]), ("candidates",)), PartitionSpec("candidates"))


def _run_everywhere(run, args, compiled: dict):
    """``run(*args)`` under jax.distributed: compiled first, then every process waits for the
    others, so none sits in a collective while another is still compiling (Gloo gives up
    after 30 s). Compiled once per argument shapes, kept in ``compiled``: every process
    meets the same new shapes at the same call, as all run the same search."""
    shapes = tuple((leaf.shape, leaf.dtype) for leaf in jax.tree_util.tree_leaves(args))
    if shapes not in compiled:
        from jax.experimental import multihost_utils

        compiled[shapes] = run.lower(*args).compile()
        multihost_utils.sync_global_devices("fireflyp rollout compiled")
    return compiled[shapes](*args)


def _placed(rows: np.ndarray, sharding):
    """``rows`` (the same on every process) as one array split over ``sharding``'s devices."""
    return jax.make_array_from_callback(rows.shape, sharding, lambda index: rows[index])


def _to_host(out: dict) -> dict:
    """The call's results as numpy on this process: gathered from every process under
    jax.distributed (each holds the rows of its own devices)."""
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        return {name: np.asarray(multihost_utils.process_allgather(value, tiled=True)) for name, value in out.items()}
    return jax.tree_util.tree_map(np.asarray, out)


def join_processes(coordinator: str, processes: int, process_id: int) -> None:
    """Join a run of ``processes`` cooperating processes (one per host, or several on one:
    ``jax.distributed``), before anything else touches JAX. Every process runs the same
    training with the same seed; each call's candidates are split over all their devices
    and the results gathered back to each, so every process takes the same PGPE step and
    process 0 alone writes the run folder. CPU devices talk over Gloo."""
    if processes < 2 or not 0 <= process_id < processes:
        raise ValueError(f"processes={processes}, process_id={process_id}: need 2 or more, and 0 <= id < processes")
    from jax.experimental import multihost_utils

    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(coordinator_address=coordinator, num_processes=processes, process_id=process_id)
    multihost_utils.sync_global_devices("fireflyp joined")  # the processes' collectives set up while all are here
