"""PGPE with ClipUp (evosax's, wrapped): convergence on a known optimum, bounded σ and
step, the velocity's sign, exact resume, and resume from the numpy implementation's state."""

import numpy as np
import pytest

from fireflyp.workloads.control.pgpe import Pgpe, PgpeConfig


def _optimize(pgpe, optimum, generations):
    for _ in range(generations):
        x = pgpe.ask()
        pgpe.tell(-((x - optimum) ** 2).sum(axis=1))


def test_finds_the_optimum_of_a_quadratic_from_a_zero_mean():
    optimum = np.linspace(-2, 2, 20)
    pgpe = Pgpe(20, PgpeConfig(population=32, sigma_init=1.0, max_speed=0.05), seed=0)
    assert not pgpe.mean.any()  # zero-initialized mean
    start = np.linalg.norm(pgpe.mean - optimum)
    _optimize(pgpe, optimum, 100)
    # ClipUp's step has a fixed length (0.11 here, the velocity up to 0.22), so the mean
    # settles within a few steps of the optimum: 0.26-0.59 over seeds 0-7, from 5.3
    assert np.linalg.norm(pgpe.mean - optimum) < 0.15 * start
    assert pgpe.sigma.mean() < 1.0  # σ shrinks near the optimum


def test_sigma_change_per_generation_is_bounded():
    config = PgpeConfig(population=8, sigma_lr=100.0, max_sigma_change=0.2)
    pgpe = Pgpe(5, config, seed=1)
    for _ in range(5):
        before = pgpe.sigma.copy()
        x = pgpe.ask()
        pgpe.tell(-(x**2).sum(axis=1))
        ratio = pgpe.sigma / before
        assert np.all(ratio >= 0.8 - 1e-6) and np.all(ratio <= 1.2 + 1e-6)  # float32 state


def test_clipup_bounds_the_step():
    config = PgpeConfig(population=8, max_speed=0.05)
    pgpe = Pgpe(100, config, seed=2)
    x = pgpe.ask()
    pgpe.tell(x.sum(axis=1) * 1e6)
    assert np.linalg.norm(pgpe.mean) <= 0.05 * np.sqrt(100) * config.sigma_init * (1 + 1e-6)


def test_velocity_is_the_mean_step_toward_higher_fitness():
    pgpe = Pgpe(4, PgpeConfig(population=8, max_speed=0.05), seed=3)
    for _ in range(3):
        before = pgpe.mean.copy()
        x = pgpe.ask()
        pgpe.tell(x @ np.array([1.0, 0.0, 0.0, 0.0]))  # fitness rises with the first coordinate
        np.testing.assert_allclose(pgpe.mean - before, pgpe.velocity, atol=1e-6)
    assert pgpe.mean[0] > 0 and pgpe.generation == 3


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


def test_a_numpy_implementation_state_resumes_from_its_mean_sigma_and_velocity():
    # what a checkpoint of the PGPE this wrapper replaced holds: no evosax key
    old = dict(mean=np.linspace(-1, 1, 6), sigma=np.full(6, 0.7), velocity=np.full(6, 0.01), generation=12)
    pgpe = Pgpe(6, PgpeConfig(population=10), seed=5)
    pgpe.load_state_dict(old)
    np.testing.assert_allclose(pgpe.mean, old["mean"], rtol=1e-6)
    np.testing.assert_allclose(pgpe.sigma, old["sigma"], rtol=1e-6)
    np.testing.assert_allclose(pgpe.velocity, old["velocity"], rtol=1e-6)
    assert pgpe.generation == 12
    before = pgpe.mean.copy()
    x = pgpe.ask()
    pgpe.tell(-(x**2).sum(axis=1))
    assert pgpe.generation == 13 and not np.array_equal(pgpe.mean, before)
    with pytest.raises(ValueError, match="mean has shape"):
        pgpe.load_state_dict(dict(old, mean=np.zeros(5)))


def test_bad_settings_and_fitness_are_named():
    with pytest.raises(ValueError, match="population=7"):
        PgpeConfig(population=7)
    pgpe = Pgpe(3, PgpeConfig(population=4))
    pgpe.ask()
    with pytest.raises(ValueError, match="fitness: shape"):
        pgpe.tell(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        pgpe.tell(np.array([0.0, np.nan, 1.0, 2.0]))
