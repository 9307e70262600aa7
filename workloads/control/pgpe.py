"""PGPE (Sehnke et al. 2010) with ClipUp (Toklu et al. 2020): evosax's, behind the
``ask()``/``tell()`` interface and the numpy checkpoint the training loop uses.

The algorithm, as evosax 0.3.2 implements it (``evosax.algorithms.PGPE`` with
``evosax.core.optimizer.clipup``):

* antithetic sampling: candidates ``μ ± ε``, ``ε ~ N(0, σ²)``;
* fitness shaping by centered ranks in [-0.5, 0.5];
* mean gradient ``Σ_k (r⁺_k − r⁻_k)/2 · ε_k / n``, followed by ClipUp on the mean
  (the gradient normalized to a step of ``max_speed/2``, heavy-ball momentum, the
  velocity's norm clipped to ``max_speed``);
* σ gradient ``Σ_k ((r⁺_k + r⁻_k)/2 − b) · (ε_k² − σ²)/σ / n`` (``b`` the mean shaped
  fitness), a step of ``sigma_lr``, each coordinate's change bounded by
  ``max_sigma_change`` of its σ;
* the mean starts at zero.

A checkpoint of the project's earlier numpy implementation of the same steps resumes
here from its mean, σ and velocity (:meth:`Pgpe.load_state_dict`); why the library's
replaced it: docs/control.md, "What moves the plastic rule".

The search runs in a scaled space ``z``; the caller maps ``θ = scale ⊙ z`` (one
scale per parameter block) so that one σ suits terms of very different sizes.
``max_speed`` is per √dimension and per unit of ``sigma_init``, so one value suits
searches of any size.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class PgpeConfig:
    population: int = 32  # candidates per generation (even: antithetic pairs)
    sigma_init: float = 1.0  # in the scaled space
    sigma_lr: float = 0.1
    max_sigma_change: float = 0.2
    max_speed: float = 0.15  # ClipUp: velocity norm bound, per √dimension
    momentum: float = 0.9

    def __post_init__(self):
        if self.population < 2 or self.population % 2:
            raise ValueError(f"population={self.population}: must be an even number >= 2 (antithetic pairs)")
        for field in ("sigma_init", "sigma_lr", "max_sigma_change", "max_speed"):
            if not getattr(self, field) > 0:
                raise ValueError(f"{field}={getattr(self, field)}: must be > 0")
        if not 0 <= self.momentum < 1:
            raise ValueError(f"momentum={self.momentum}: must be in [0, 1)")


class Pgpe:
    """Maximizes fitness. ``ask()`` → ``(population, dim)`` candidates; ``tell(fitness)``.

    ``mean``, ``sigma`` and ``velocity`` (the mean's last step) are numpy views of
    evosax's state; the random key is part of the state, so a run resumed from
    :meth:`state_dict` continues exactly as an uninterrupted one."""

    def __init__(self, dim: int, config: PgpeConfig = PgpeConfig(), seed: int = 0):
        self.dim, self.config, self.seed = int(dim), config, int(seed)
        speed = config.max_speed * np.sqrt(self.dim) * config.sigma_init  # evosax takes it absolute
        self._learning_rate = speed / 2
        self._es = _evosax_pgpe(config.population, self.dim, self._learning_rate, speed, config.momentum)
        self._params = self._es.default_params.replace(
            std_init=config.sigma_init, std_lr=config.sigma_lr, std_max_change=config.max_sigma_change
        )
        self._key, init_key = jax.random.split(jax.random.key(self.seed))
        # evosax's initial state has weakly typed leaves that tell() returns strongly typed:
        # fix the types now, or ask() and tell() compile twice (seconds each on the CPU)
        self._state = jax.tree.map(_strongly_typed, self._es.init(init_key, jnp.zeros(self.dim), self._params))
        self._asked = None

    # --- the state, as numpy ---------------------------------------------------------
    @property
    def mean(self) -> np.ndarray:
        return np.asarray(self._state.mean)

    @property
    def sigma(self) -> np.ndarray:
        return np.asarray(self._state.std)

    @property
    def velocity(self) -> np.ndarray:
        # optax applies −learning_rate × ClipUp's velocity (evosax minimizes); the
        # mean's step toward higher fitness is that, with our sign
        return -self._learning_rate * np.asarray(self._clipup_state().velocity)

    @property
    def generation(self) -> int:
        return int(self._state.generation_counter)

    # --- ask / tell ------------------------------------------------------------------
    def ask(self) -> np.ndarray:
        self._key, ask_key = jax.random.split(self._key)
        population, self._state = self._es.ask(ask_key, self._state, self._params)
        self._asked = population
        return np.asarray(population)

    def tell(self, fitness) -> None:
        if self._asked is None:
            raise RuntimeError("tell() without ask()")
        fitness = np.asarray(fitness, np.float64)
        if fitness.shape != (self.config.population,):
            raise ValueError(f"fitness: shape {fitness.shape}, expected ({self.config.population},)")
        if not np.isfinite(fitness).all():
            raise ValueError("fitness: contains NaN or infinity")
        self._key, tell_key = jax.random.split(self._key)
        self._state, _ = self._es.tell(
            tell_key, self._asked, jnp.asarray(-fitness, jnp.float32), self._state, self._params
        )  # evosax minimizes
        self._asked = None

    # --- checkpointing ---------------------------------------------------------------
    def state_dict(self) -> dict:
        # velocity (the mean's step) for readers; clipup_velocity, evosax's own, to resume
        # exactly (float32: velocity → clipup_velocity is not an exact round trip)
        return dict(
            mean=self.mean,
            sigma=self.sigma,
            velocity=self.velocity,
            generation=self.generation,
            clipup_velocity=np.asarray(self._clipup_state().velocity),
            key=np.asarray(jax.random.key_data(self._key)),
        )

    def load_state_dict(self, state: dict) -> None:
        """Resume from :meth:`state_dict`, exactly. A state without ``key`` and
        ``clipup_velocity`` (a checkpoint of the numpy implementation this module
        replaced, whose random stream was numpy's) continues from its mean, σ and
        velocity with a key derived from the seed and the generation: the same optimizer
        state, a new stream of samples."""
        arrays = {}
        for name in ("mean", "sigma", "velocity"):
            value = np.asarray(state[name])
            if value.shape != (self.dim,):
                raise ValueError(f"checkpoint: {name} has shape {value.shape}, expected ({self.dim},)")
            if value.dtype.kind != "f" or not np.isfinite(value).all():
                raise ValueError(f"checkpoint: {name} must hold finite real numbers")
            arrays[name] = jnp.asarray(value, jnp.float32)
        if not (arrays["sigma"] > 0).all():
            raise ValueError("checkpoint: sigma must be > 0 everywhere")
        generation = int(state["generation"])
        if generation < 0:
            raise ValueError(f"checkpoint: generation={generation}, must be >= 0")
        if "key" in state:
            key = jax.random.wrap_key_data(jnp.asarray(state["key"], jnp.uint32))
            velocity = jnp.asarray(state["clipup_velocity"], jnp.float32)
        else:
            key = jax.random.fold_in(jax.random.key(self.seed), generation)
            velocity = -arrays["velocity"] / self._learning_rate
        if velocity.shape != (self.dim,):
            raise ValueError(f"checkpoint: clipup_velocity has shape {velocity.shape}, expected ({self.dim},)")
        clipup = self._clipup_state()._replace(velocity=velocity, count=jnp.asarray(generation, jnp.int32))
        opt_state = tuple(clipup if type(part) is type(clipup) else part for part in self._state.opt_state)
        self._state = self._state.replace(
            mean=arrays["mean"],
            std=arrays["sigma"],
            opt_state=opt_state,
            generation_counter=_strongly_typed(generation),
        )
        self._key, self._asked = key, None

    def _clipup_state(self):
        from evosax.core.optimizer import ScaleByClipUpState

        (clipup,) = [part for part in self._state.opt_state if isinstance(part, ScaleByClipUpState)]
        return clipup


@functools.lru_cache(maxsize=None)
def _evosax_pgpe(population: int, dim: int, learning_rate: float, max_velocity: float, momentum: float):
    """One evosax PGPE per setting: its ask() and tell() are compiled per object, so
    instances of one setting (a run and its resume, a test's several) share the compile."""
    from evosax.algorithms import PGPE
    from evosax.core.optimizer import clipup

    return PGPE(
        population,
        jnp.zeros(dim),
        optimizer=clipup(learning_rate=learning_rate, max_velocity=max_velocity, momentum=momentum),
    )


def _strongly_typed(leaf):
    value = jnp.asarray(leaf)
    return jnp.asarray(value, dtype=value.dtype)  # an explicit dtype drops JAX's weak type
