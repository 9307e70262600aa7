"""PGPE with ClipUp: shaping, convergence on a known optimum, bounded σ, exact resume."""

import numpy as np
import pytest

from fireflyp.workloads.control.pgpe import Pgpe, PgpeConfig, centered_ranks


def test_centered_ranks_span_minus_half_to_half_in_fitness_order():
    shaped = centered_ranks(np.array([3.0, -1.0, 10.0, 0.0]))
    np.testing.assert_allclose(shaped, [1 / 6, -0.5, 0.5, -1 / 6])


def _optimize(pgpe, optimum, generations):
    for _ in range(generations):
        x = pgpe.ask()
        pgpe.tell(-((x - optimum) ** 2).sum(axis=1))


def test_finds_the_optimum_of_a_quadratic_from_a_zero_mean():
    optimum = np.linspace(-2, 2, 20)
    pgpe = Pgpe(20, PgpeConfig(population=32, sigma_init=1.0, max_speed=0.05), seed=0)
    assert not pgpe.mean.any()                                     # zero-initialized mean
    start = np.linalg.norm(pgpe.mean - optimum)
    _optimize(pgpe, optimum, 100)
    # ClipUp's step has a fixed length, so the mean settles within about a step of the optimum
    assert np.linalg.norm(pgpe.mean - optimum) < 0.1 * start
    assert pgpe.sigma.mean() < 1.0                                 # σ shrinks near the optimum


def test_sigma_change_per_generation_is_bounded():
    config = PgpeConfig(population=8, sigma_lr=100.0, max_sigma_change=0.2)
    pgpe = Pgpe(5, config, seed=1)
    for _ in range(5):
        before = pgpe.sigma.copy()
        x = pgpe.ask()
        pgpe.tell(-(x ** 2).sum(axis=1))
        ratio = pgpe.sigma / before
        assert np.all(ratio >= 0.8 - 1e-12) and np.all(ratio <= 1.2 + 1e-12)


def test_clipup_bounds_the_step():
    config = PgpeConfig(population=8, max_speed=0.05)
    pgpe = Pgpe(100, config, seed=2)
    x = pgpe.ask()
    pgpe.tell(x.sum(axis=1) * 1e6)
    assert np.linalg.norm(pgpe.mean) <= 0.05 * np.sqrt(100) * config.sigma_init + 1e-9


def test_resume_from_state_dict_continues_identically():
    optimum = np.ones(6)
    a = Pgpe(6, PgpeConfig(population=10), seed=5)
    _optimize(a, optimum, 7)
    b = Pgpe(6, PgpeConfig(population=10), seed=99)
    _optimize(b, optimum, 3)
    half = Pgpe(6, PgpeConfig(population=10), seed=5)
    _optimize(half, optimum, 4)
    b.load_state_dict(half.state_dict())
    _optimize(b, optimum, 3)
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.sigma, b.sigma)


def test_bad_settings_and_fitness_are_named():
    with pytest.raises(ValueError, match="population=7"):
        PgpeConfig(population=7)
    pgpe = Pgpe(3, PgpeConfig(population=4))
    pgpe.ask()
    with pytest.raises(ValueError, match="fitness: shape"):
        pgpe.tell(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        pgpe.tell(np.array([0.0, np.nan, 1.0, 2.0]))
