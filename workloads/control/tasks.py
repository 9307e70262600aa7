"""The three control tasks: Brax environments with a target that the policy sees.

Every task keeps its current target in ``state.info["target"]``; the controller's
input is the normalized raw observation followed by :meth:`Task.features` of the
target (not normalized: the encodings are already of unit scale).

* ``ant_dir``: reward = velocity along (cos θ, sin θ) + healthy bonus − control
  cost − contact cost (Brax's ant terms); the episode ends when the torso leaves
  the healthy height range. Targets: θ; training θ_k = −π + 2πk/8; the 64 novel
  angles sit half-way between the points of a 64-grid, so none is a training one.
* ``halfcheetah_vel``: reward = −|v_x − v*| − 0.01‖a‖²; 8 training velocities at the
  bin centres of the task's range, 64 novel ones likewise on a 64-grid (never equal
  to a training one).
* ``ur5e_reach``: the UR5e arm of :mod:`.ur5e`; goals drawn at random in the
  reachable shell around the shoulder; reward = 10·(progress toward the goal) −
  0.01‖a‖², plus 1 on reaching it (within 5 cm), after which a new goal is drawn.
  Targets are the first goal of an episode; later goals come from the episode's key.

Task versions (``version``; a policy records the one it was trained on) and target
encodings (``encoding``; by default the version's own):

* version **1**, what the first campaigns trained with: cheetah v* ∈ [1, 10) m/s, the
  ``plain`` encoding;
* version **2** (the default): cheetah v* ∈ [0, 3] m/s, the meta-RL
  half-cheetah-velocity range, which the gaits can reach (at [1, 10) the controllers
  ran 0.5–3.4 m/s, and "run faster" drowned every other signal); the ``population``
  encoding.
* ``plain``: the ant sees (cos θ, sin θ), the cheetah (v* − mid)/half of its range,
  the arm its goal (x, y, z);
* ``population``: a non-negative population code plus a constant bias input — the ant
  8 von Mises tuning curves over θ, the cheetah 8 Gaussian ones over its range, the arm
  its goal and the bias. Why: the plastic rule's weights grow from the product of pre-
  and post-synaptic traces, and for a signed input c that growth is ~c², blind to the
  sign of c (the plain ant saw the axis of θ, not its direction); units that are ≥ 0
  and each active over a part of the range give every target its own active synapses.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import warnings
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from fireflyp.paths import cache_dir

from . import (
    BACKENDS,
    ENCODINGS,
    LATEST_TASK_VERSION,
    TARGET_UNITS,
    TASK_VERSIONS,
    TASKS,
    VERSION_ENCODING,
    feature_size,
    task_info,
    ur5e,
)

warnings.filterwarnings("ignore", message="Brax System, piplines and environments")
# compiled rollouts are reused across runs (compiling a Brax episode takes 20-60 s on 2 cores)
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    jax.config.update("jax_compilation_cache_dir", str(cache_dir("jax")))


def _import_brax_quietly():
    """Import Brax without mujoco.mjx's "Failed to import warp" lines on stdout (an optional
    GPU backend we do not use; stdout is for results). Anything else it prints goes to stderr."""
    import contextlib
    import io
    import sys

    captured = io.StringIO()
    with contextlib.redirect_stdout(captured):
        import brax.envs  # noqa: F401
    for line in captured.getvalue().splitlines():
        if not line.startswith(("Failed to import warp", "Failed to import mujoco_warp")):
            print(line, file=sys.stderr)


_import_brax_quietly()
from brax import envs  # noqa: E402  (after the warning filter)
from brax.envs.base import PipelineEnv, State  # noqa: E402
from brax.io import mjcf  # noqa: E402

N_TRAIN, N_NOVEL = 8, 64


class Task:
    """A Brax environment, its target, and the reward of the task."""

    name: str
    target_size: int
    env: Any  # the Brax environment, made by each task's __init__

    def __init__(
        self, backend: str, episode_length: int, version: int = LATEST_TASK_VERSION, encoding: str | None = None
    ):
        if backend not in BACKENDS:
            raise ValueError(f"backend={backend!r}: expected one of {BACKENDS}")
        if episode_length < 1:
            raise ValueError(f"episode_length={episode_length}: must be >= 1")
        if version not in TASK_VERSIONS:
            raise ValueError(f"version={version!r}: expected one of {TASK_VERSIONS}")
        encoding = encoding or VERSION_ENCODING[version]
        if encoding not in ENCODINGS:
            raise ValueError(f"encoding={encoding!r}: expected one of {ENCODINGS}")
        self.backend, self.episode_length, self.version = backend, int(episode_length), version
        self.encoding = encoding

    @property
    def feature_size(self) -> int:
        return feature_size(self.name, self.encoding)

    @property
    def obs_size(self) -> int:
        return self.env.observation_size

    @property
    def action_size(self) -> int:
        return self.env.action_size

    @property
    def input_size(self) -> int:
        return self.obs_size + self.feature_size

    def reset(self, key, target):
        state = self.env.reset(key)
        return state.replace(info={**state.info, "target": jnp.asarray(target, jnp.float32)})

    def observe(self, state):
        """The raw observation (before normalization)."""
        return state.obs

    def switched_target(self, target):
        """The target an episode switches to in the adaptation test (one far from ``target``)."""
        raise NotImplementedError

    def switch(self, state):
        """``state`` with its target replaced by :meth:`switched_target` (Brax's step keeps ``info``)."""
        return state.replace(info={**state.info, "target": self.switched_target(state.info["target"])})

    def features(self, state):
        raise NotImplementedError

    def outcome(self, state):
        """What the agent has achieved so far, the numbers :mod:`.following` reads."""
        raise NotImplementedError

    def training_targets(self) -> np.ndarray:
        raise NotImplementedError

    def novel_targets(self, seed: int = 0) -> np.ndarray:
        raise NotImplementedError

    def sweep_targets(self, seed: int = 0) -> np.ndarray:
        """The 8 training targets, then 64 novel ones: the 72-target sweep."""
        return np.concatenate([self.training_targets(), self.novel_targets(seed)])


_TASK_CLASSES: dict[str, type[Task]] = {}


def _registered(cls: type[Task]) -> type[Task]:
    """A task class, under the name the JAX-free registry (``TASK_INFO``) knows it by."""
    task_info(cls.name)  # a name the registry lacks is refused here, at import
    _TASK_CLASSES[cls.name] = cls
    return cls


@_registered
class AntDir(Task):
    name, target_size = "ant_dir", 1
    KAPPA = 2.0  # version 2: von Mises concentration, a tuning curve ~1 rad wide at half height

    # the ant-direction task of the meta-RL literature (Finn et al. 2017, rllab's AntDir):
    # a control cost of 0.005‖a‖² and a survival bonus of 0.05, so that standing still
    # is not the best a policy can do (docs/design.md §7: with Brax's 0.5 and 1.0 it was)
    def __init__(
        self,
        backend="spring",
        episode_length=200,
        version=LATEST_TASK_VERSION,
        encoding=None,
        healthy_reward=0.05,
        ctrl_cost_weight=0.005,
    ):
        super().__init__(backend, episode_length, version, encoding)
        self.env = envs.get_environment(
            "ant", backend=backend, healthy_reward=healthy_reward, ctrl_cost_weight=ctrl_cost_weight
        )

    def step(self, state, action):
        nxt = self.env.step(state, action)
        theta = state.info["target"][0]
        m = nxt.metrics
        reward = (
            jnp.cos(theta) * m["x_velocity"]
            + jnp.sin(theta) * m["y_velocity"]
            + m["reward_survive"]
            + m["reward_ctrl"]
            + m["reward_contact"]
        )
        return nxt.replace(reward=reward)  # Brax's step keeps state.info, the target with it

    def switched_target(self, target):
        """The opposite direction."""
        return jnp.angle(jnp.exp(1j * (jnp.asarray(target, jnp.float32) + math.pi))).astype(jnp.float32)

    def progress(self, state):
        """Displacement along the target direction (m): the number the plots show."""
        theta = state.info["target"][0]
        return jnp.cos(theta) * state.metrics["x_position"] + jnp.sin(theta) * state.metrics["y_position"]

    def features(self, state):
        theta = state.info["target"][0]
        if self.encoding == "plain":
            return jnp.stack([jnp.cos(theta), jnp.sin(theta)])
        preferred = -math.pi + 2 * math.pi * jnp.arange(TARGET_UNITS) / TARGET_UNITS
        tuning = jnp.exp(self.KAPPA * (jnp.cos(theta - preferred) - 1.0))  # 1 at the preferred angle
        return jnp.concatenate([tuning, jnp.ones(1)])

    def outcome(self, state):
        """Torso (x, y) in m: the displacement since reset says where the ant went."""
        return state.pipeline_state.x.pos[0, :2]

    def training_targets(self):
        return (-math.pi + 2 * math.pi * np.arange(N_TRAIN) / N_TRAIN)[:, None]

    def novel_targets(self, seed=0):
        return (-math.pi + 2 * math.pi * (np.arange(N_NOVEL) + 0.5) / N_NOVEL)[:, None]


@_registered
class HalfCheetahVel(Task):
    name, target_size = "halfcheetah_vel", 1
    V_RANGE = {1: (1.0, 10.0), 2: (0.0, 3.0)}  # m/s, per task version

    def __init__(self, backend="spring", episode_length=200, version=LATEST_TASK_VERSION, encoding=None):
        super().__init__(backend, episode_length, version, encoding)
        self.env = envs.get_environment("halfcheetah", backend=backend)
        self.v_low, self.v_high = self.V_RANGE[version]

    def step(self, state, action):
        nxt = self.env.step(state, action)
        v_target = state.info["target"][0]
        reward = -jnp.abs(nxt.metrics["x_velocity"] - v_target) - 0.01 * jnp.sum(action**2)
        return nxt.replace(reward=reward)  # Brax's step keeps state.info, the target with it

    def switched_target(self, target):
        """The velocity mirrored in the task's range: slow becomes fast, fast slow."""
        return self.v_low + self.v_high - jnp.asarray(target, jnp.float32)

    def progress(self, state):
        return state.metrics["x_velocity"]

    def features(self, state):
        v = state.info["target"][0]
        if self.encoding == "plain":
            mid, half = (self.v_high + self.v_low) / 2, (self.v_high - self.v_low) / 2
            return ((v - mid) / half)[None]
        spacing = (self.v_high - self.v_low) / TARGET_UNITS
        preferred = self.v_low + spacing * (jnp.arange(TARGET_UNITS) + 0.5)
        tuning = jnp.exp(-0.5 * ((v - preferred) / spacing) ** 2)  # neighbours cross at 0.61
        return jnp.concatenate([tuning, jnp.ones(1)])

    def outcome(self, state):
        """Forward velocity (m/s) of this step."""
        return state.metrics["x_velocity"][None]

    def _grid(self, n):
        return (self.v_low + (self.v_high - self.v_low) * (np.arange(n) + 0.5) / n)[:, None]

    def training_targets(self):
        return self._grid(N_TRAIN)

    def novel_targets(self, seed=0):
        return self._grid(N_NOVEL)


@_registered
class Ur5eReach(Task):
    name, target_size = "ur5e_reach", 3
    REACHED = 0.05  # m
    BONUS = 1.0
    PROGRESS_GAIN = 10.0

    def __init__(self, backend="generalized", episode_length=200, version=LATEST_TASK_VERSION, encoding=None):
        super().__init__(backend, episode_length, version, encoding)
        self.env = Ur5eEnv(backend=backend)

    def reset(self, key, target):
        key_env, key_goals = jax.random.split(key)
        state = self.env.reset(key_env)
        goal = jnp.asarray(target, jnp.float32)
        return state.replace(
            info={
                **state.info,
                "target": goal,
                "goal_key": key_goals,
                "distance": jnp.linalg.norm(self.env.ee(state.pipeline_state) - goal),
            }
        )

    def step(self, state, action):
        nxt = self.env.step(state, action)
        goal = state.info["target"]
        distance = jnp.linalg.norm(self.env.ee(nxt.pipeline_state) - goal)
        reached = distance < self.REACHED
        key, sub = jax.random.split(state.info["goal_key"])
        new_goal = jnp.where(reached, sample_goals(sub, ()), goal)
        reward = (
            self.PROGRESS_GAIN * (state.info["distance"] - distance) + self.BONUS * reached - 0.01 * jnp.sum(action**2)
        )
        new_distance = jnp.where(reached, jnp.linalg.norm(self.env.ee(nxt.pipeline_state) - new_goal), distance)
        metrics = {**nxt.metrics, "reached": nxt.metrics["reached"] + reached}
        return nxt.replace(
            reward=reward,
            metrics=metrics,
            info={**nxt.info, "target": new_goal, "goal_key": key, "distance": new_distance},
        )

    def switched_target(self, target):
        """The goal turned half a circle about the shoulder's vertical axis."""
        shoulder = jnp.asarray(ur5e.SHOULDER, jnp.float32)
        return shoulder + (jnp.asarray(target, jnp.float32) - shoulder) * jnp.asarray([-1.0, -1.0, 1.0])

    def switch(self, state):
        goal = self.switched_target(state.info["target"])
        distance = jnp.linalg.norm(self.env.ee(state.pipeline_state) - goal)
        return state.replace(info={**state.info, "target": goal, "distance": distance})

    def progress(self, state):
        return state.metrics["reached"]

    def observe(self, state):
        return self.env.observe(state)

    def features(self, state):
        goal = state.info["target"]
        return goal if self.encoding == "plain" else jnp.concatenate([goal, jnp.ones(1)])

    def outcome(self, state):
        """Goals reached so far, distance (m) to the current goal."""
        return jnp.stack([state.metrics["reached"], state.info["distance"]])

    def training_targets(self):
        return np.asarray(sample_goals(jax.random.PRNGKey(1234), (N_TRAIN,)))

    def novel_targets(self, seed=0):
        return np.asarray(sample_goals(jax.random.PRNGKey(5678 + seed), (N_NOVEL,)))


def sample_goals(key, shape):
    """Uniform in radius 0.3–0.7 m around the shoulder, any azimuth, elevation −0.2…1.2 rad."""
    k_r, k_az, k_el = jax.random.split(key, 3)
    r = jax.random.uniform(k_r, shape, minval=0.3, maxval=0.7)
    az = jax.random.uniform(k_az, shape, minval=-math.pi, maxval=math.pi)
    el = jax.random.uniform(k_el, shape, minval=-0.2, maxval=1.2)
    offset = jnp.stack([jnp.cos(el) * jnp.cos(az), jnp.cos(el) * jnp.sin(az), jnp.sin(el)], axis=-1)
    return jnp.asarray(ur5e.SHOULDER) + r[..., None] * offset


class Ur5eEnv(PipelineEnv):
    """Brax pipeline environment of the arm: obs = cos q, sin q, q̇, end effector, end effector − goal."""

    def __init__(self, backend="generalized", n_frames=2, reset_noise=0.05):
        super().__init__(sys=mjcf.loads(ur5e.mjcf()), backend=backend, n_frames=n_frames)
        self.reset_noise = reset_noise

    @property
    def observation_size(self) -> int:
        return 6 * 3 + 3 + 3

    def ee(self, pipeline_state):
        """World position of the ``ee`` site: link 6's frame applied to the site offset."""
        x = pipeline_state.x
        offset = jnp.asarray((ur5e.DH_A[5], 0.0, ur5e.DH_D[5]), jnp.float32)
        return x.pos[-1] + _rotate(x.rot[-1], offset)

    def reset(self, rng):
        q = jnp.asarray(ur5e.HOME, jnp.float32) + self.reset_noise * jax.random.normal(rng, (6,))
        ps = self.pipeline_init(q, jnp.zeros(6))
        zero = jnp.zeros(())
        return State(ps, jnp.zeros(self.observation_size), zero, zero, {"reached": zero}, {})

    def step(self, state, action):
        ps = self.pipeline_step(state.pipeline_state, jnp.clip(action, -1.0, 1.0))
        return state.replace(pipeline_state=ps, done=jnp.zeros(()))

    def observe(self, state):
        ps = state.pipeline_state
        ee = self.ee(ps)
        return jnp.concatenate([jnp.cos(ps.q), jnp.sin(ps.q), ps.qd, ee, ee - state.info["target"]])


def _rotate(quat, vec):
    """Rotate ``vec`` by the unit quaternion ``quat`` (w, x, y, z)."""
    w, u = quat[0], quat[1:]
    return vec + 2 * jnp.cross(u, jnp.cross(u, vec) + w * vec)


def make_task(
    name: str,
    backend: str | None = None,
    episode_length: int = 200,
    version: int = LATEST_TASK_VERSION,
    encoding: str | None = None,
) -> Task:
    """``backend=None``: the task's default (:data:`~fireflyp.workloads.control.TASK_INFO`: spring;
    generalized for the arm, see :mod:`.ur5e`); ``version``, ``encoding``: the targets and how the
    controller sees them (the module's docstring)."""
    info = task_info(name)
    with _physics_on_this_process():
        return _TASK_CLASSES[name](
            backend=backend or info.default_backend, episode_length=episode_length, version=version, encoding=encoding
        )


@contextlib.contextmanager
def _physics_on_this_process():
    """Under jax.distributed, build the physics model on this process's device. MJX's
    ``put_model``, which Brax's MJCF loader calls without a device, picks
    ``jax.devices()[0]``: in every process but the first that is another process's
    device, whose arrays this one can neither read nor compile a rollout over."""
    if jax.process_count() == 1:
        yield
        return
    from mujoco import mjx

    put_model = mjx.put_model
    mjx.put_model = functools.partial(put_model, device=jax.local_devices()[0])
    try:
        yield
    finally:
        mjx.put_model = put_model


if set(_TASK_CLASSES) != set(TASKS):  # every registered name has its task, and no more
    raise ImportError(f"tasks.py builds {sorted(_TASK_CLASSES)}, the registry names {sorted(TASKS)}")
