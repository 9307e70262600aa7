"""PGPE (Sehnke et al. 2010) with ClipUp (Toklu et al. 2020), in numpy.

A short implementation of the standard algorithm, the one evosax and evotorch
ship, kept here so that every choice is visible and its state checkpoints as a
few arrays:

* antithetic sampling: candidates ``μ ± ε``, ``ε ~ N(0, σ²)``;
* fitness shaping by centered ranks in [-0.5, 0.5];
* mean gradient ``Σ_k (r⁺_k − r⁻_k)/2 · ε_k / n``, followed by ClipUp on the mean
  (heavy-ball momentum whose velocity norm is clipped to ``max_speed``);
* σ gradient ``Σ_k ((r⁺_k + r⁻_k)/2 − b) · (ε_k² − σ²)/σ / n`` (``b`` the mean shaped
  fitness), a step of ``sigma_lr``, each coordinate's relative change bounded
  by ``max_sigma_change``;
* the mean starts at zero.

The search runs in a scaled space ``z``; the caller maps ``θ = scale ⊙ z`` (one
scale per parameter block) so that one σ suits terms of very different sizes.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class PgpeConfig:
    population: int = 32          # candidates per generation (even: antithetic pairs)
    sigma_init: float = 1.0       # in the scaled space
    sigma_lr: float = 0.1
    max_sigma_change: float = 0.2
    max_speed: float = 0.15       # ClipUp: velocity norm bound, per √dimension
    momentum: float = 0.9

    def __post_init__(self):
        if self.population < 2 or self.population % 2:
            raise ValueError(f"population={self.population}: must be an even number >= 2 (antithetic pairs)")
        for field in ("sigma_init", "sigma_lr", "max_sigma_change", "max_speed"):
            if not getattr(self, field) > 0:
                raise ValueError(f"{field}={getattr(self, field)}: must be > 0")
        if not 0 <= self.momentum < 1:
            raise ValueError(f"momentum={self.momentum}: must be in [0, 1)")


def centered_ranks(fitness: np.ndarray) -> np.ndarray:
    """Ranks mapped linearly onto [-0.5, 0.5] (ties broken by order)."""
    ranks = np.empty(len(fitness))
    ranks[np.argsort(fitness, kind="stable")] = np.arange(len(fitness))
    return ranks / (len(fitness) - 1) - 0.5


class Pgpe:
    """Maximizes fitness. ``ask()`` → ``(population, dim)`` candidates; ``tell(fitness)``."""

    def __init__(self, dim: int, config: PgpeConfig = PgpeConfig(), seed: int = 0):
        self.dim, self.config = int(dim), config
        self.mean = np.zeros(self.dim)
        self.sigma = np.full(self.dim, config.sigma_init)
        self.velocity = np.zeros(self.dim)
        self.rng = np.random.default_rng(seed)
        self.generation = 0
        self._eps = None

    def ask(self) -> np.ndarray:
        half = self.config.population // 2
        self._eps = self.rng.standard_normal((half, self.dim)) * self.sigma
        return np.concatenate([self.mean + self._eps, self.mean - self._eps])

    def tell(self, fitness) -> None:
        if self._eps is None:
            raise RuntimeError("tell() without ask()")
        fitness = np.asarray(fitness, np.float64)
        if fitness.shape != (self.config.population,):
            raise ValueError(f"fitness: shape {fitness.shape}, expected ({self.config.population},)")
        if not np.isfinite(fitness).all():
            raise ValueError("fitness: contains NaN or infinity")
        shaped = centered_ranks(fitness)
        half = len(self._eps)
        plus, minus = shaped[:half], shaped[half:]
        grad_mean = ((plus - minus) / 2) @ self._eps / half
        baseline = shaped.mean()
        grad_sigma = ((plus + minus) / 2 - baseline) @ ((self._eps ** 2 - self.sigma ** 2) / self.sigma) / half
        self._clipup(grad_mean)
        change = np.clip(self.config.sigma_lr * grad_sigma / self.sigma, -self.config.max_sigma_change,
                         self.config.max_sigma_change)
        self.sigma = self.sigma * (1 + change)
        self._eps = None
        self.generation += 1

    def _clipup(self, grad: np.ndarray) -> None:
        """ClipUp: normalized gradient step of max_speed/2, momentum, velocity norm clipped to max_speed."""
        max_speed = self.config.max_speed * np.sqrt(self.dim) * self.config.sigma_init
        norm = np.linalg.norm(grad)
        step = grad / norm * (max_speed / 2) if norm > 0 else grad
        self.velocity = self.config.momentum * self.velocity + step
        speed = np.linalg.norm(self.velocity)
        if speed > max_speed:
            self.velocity *= max_speed / speed
        self.mean = self.mean + self.velocity

    # --- checkpointing ------------------------------------------------------------
    def state_dict(self) -> dict:
        return dict(mean=self.mean, sigma=self.sigma, velocity=self.velocity, generation=self.generation,
                    rng=self.rng.bit_generator.state)

    def load_state_dict(self, state: dict) -> None:
        for name in ("mean", "sigma", "velocity"):
            value = np.asarray(state[name], np.float64)
            if value.shape != (self.dim,):
                raise ValueError(f"checkpoint: {name} has shape {value.shape}, expected ({self.dim},)")
            setattr(self, name, value.copy())
        self.generation = int(state["generation"])
        self.rng.bit_generator.state = state["rng"]
        self._eps = None
