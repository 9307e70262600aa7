"""The control tasks: rewards as specified, target sweeps, the UR5e model's kinematics."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fireflyp.workloads.control import ur5e
from fireflyp.workloads.control.tasks import make_task, sample_goals


@pytest.fixture(scope="module")
def ant():
    return make_task("ant_dir", episode_length=5)


def test_ant_reward_is_velocity_along_the_target_plus_brax_terms(ant):
    theta = 0.7
    state = jax.jit(ant.reset)(jax.random.PRNGKey(0), [theta])
    action = jnp.full(ant.action_size, 0.5)
    nxt = jax.jit(ant.step)(state, action)
    m = nxt.metrics
    expected = (
        math.cos(theta) * m["x_velocity"]
        + math.sin(theta) * m["y_velocity"]
        + m["reward_survive"]
        + m["reward_ctrl"]
        + m["reward_contact"]
    )
    assert float(nxt.reward) == pytest.approx(float(expected), rel=1e-6)
    assert float(m["reward_ctrl"]) == pytest.approx(-0.005 * 8 * 0.25, rel=1e-5)
    plain = make_task("ant_dir", episode_length=5, encoding="plain")
    np.testing.assert_allclose(plain.features(nxt), [math.cos(theta), math.sin(theta)], rtol=1e-6)
    assert plain.input_size == 27 + 2 and ant.input_size == 27 + 8 + 1


def _features(task, target):
    return np.asarray(task.features(task.reset(jax.random.PRNGKey(0), [target])))


def test_the_population_code_tells_a_direction_from_its_opposite():
    """The plastic rule's growth is ~c² for an input c: cos/sin of θ and of θ + π grow the
    same weights; the population code's non-negative units differ for every direction."""
    ant = make_task("ant_dir", episode_length=5)
    for theta in (0.0, 0.7, -2.0):
        here, opposite = _features(ant, theta), _features(ant, theta + math.pi)
        assert (here >= 0).all() and here[-1] == 1.0 and opposite[-1] == 1.0  # the bias input
        assert np.corrcoef(here[:-1], opposite[:-1])[0, 1] < -0.5
        plain = make_task("ant_dir", episode_length=5, encoding="plain")
        np.testing.assert_allclose(_features(plain, theta) ** 2, _features(plain, theta + math.pi) ** 2, atol=1e-6)
    # the unit that prefers θ = 0 (the fifth of −π + 2πk/8) answers most to θ = 0
    assert int(np.argmax(_features(ant, 0.0)[:-1])) == 4


def test_version_2_cheetah_targets_are_reachable_speeds_in_a_population_code():
    cheetah = make_task("halfcheetah_vel", episode_length=5)
    first = make_task("halfcheetah_vel", episode_length=5, version=1)
    assert (cheetah.v_low, cheetah.v_high) == (0.0, 3.0) and (first.v_low, first.v_high) == (1.0, 10.0)
    slow, fast = _features(cheetah, 0.2), _features(cheetah, 2.8)
    assert slow.shape == (9,) and int(np.argmax(slow[:-1])) == 0 and int(np.argmax(fast[:-1])) == 7
    assert _features(first, 5.5).tolist() == [0.0] and first.input_size == cheetah.input_size - 8


def test_sweeps_hold_8_training_and_64_novel_targets(ant):
    cheetah = make_task("halfcheetah_vel", episode_length=5)
    for task, low, high in ((ant, -math.pi, math.pi), (cheetah, 0.0, 3.0)):
        sweep = task.sweep_targets()
        assert sweep.shape == (72, 1)
        train, novel = sweep[:8, 0], sweep[8:, 0]
        assert np.all((sweep >= low) & (sweep < high))
        assert np.min(np.abs(novel[:, None] - train[None, :])) > 1e-3  # no novel target is a training one
    np.testing.assert_allclose(ant.training_targets()[:, 0], -math.pi + 2 * math.pi * np.arange(8) / 8)


def test_cheetah_reward_tracks_the_target_velocity():
    task = make_task("halfcheetah_vel", episode_length=5)
    state = jax.jit(task.reset)(jax.random.PRNGKey(1), [4.0])
    action = jnp.linspace(-1, 1, task.action_size)
    nxt = jax.jit(task.step)(state, action)
    expected = -abs(float(nxt.metrics["x_velocity"]) - 4.0) - 0.01 * float(jnp.sum(action**2))
    assert float(nxt.reward) == pytest.approx(expected, rel=1e-6)


def test_ur5e_mjcf_matches_the_dh_kinematics_in_brax():
    task = make_task("ur5e_reach", episode_length=5)
    env = task.env
    rng = np.random.default_rng(0)
    init = jax.jit(lambda q: env.ee(env.pipeline_init(q, jnp.zeros(6))))
    for _ in range(3):
        q = rng.uniform(-3, 3, 6)
        np.testing.assert_allclose(init(jnp.asarray(q, jnp.float32)), ur5e.forward_kinematics(q), atol=2e-5)


def test_ur5e_reach_rewards_progress_and_draws_a_new_goal_when_reached():
    task = make_task("ur5e_reach", episode_length=5)
    reset, step = jax.jit(task.reset), jax.jit(task.step)
    key, far = jax.random.PRNGKey(2), np.array([0.5, 0.0, 0.5])
    first = step(reset(key, far), jnp.zeros(6))
    ee_after_one_step = task.env.ee(first.pipeline_state)
    # the same episode with its goal placed where the end effector will be after one step
    state = reset(key, ee_after_one_step)
    nxt = step(state, jnp.zeros(6))
    assert float(nxt.metrics["reached"]) == 1.0
    assert not np.allclose(nxt.info["target"], state.info["target"])  # a new goal was drawn
    assert float(nxt.reward) == pytest.approx(10 * float(state.info["distance"]) + 1.0, abs=1e-4)
    # away from the goal: reward = 10 x the progress, nothing reached
    assert float(first.metrics["reached"]) == 0.0
    goals = np.asarray(sample_goals(jax.random.PRNGKey(0), (500,)))
    radius = np.linalg.norm(goals - np.asarray(ur5e.SHOULDER), axis=1)
    assert radius.min() >= 0.3 - 1e-6 and radius.max() <= 0.7 + 1e-6
    assert goals[:, 2].min() > 0.0  # above the mounting plane


def test_unknown_names_are_rejected():
    with pytest.raises(ValueError, match="task='hopper'"):
        make_task("hopper")
    with pytest.raises(ValueError, match="backend='physx'"):
        make_task("ant_dir", backend="physx")


def test_target_lists_from_the_command_line_are_grouped_per_task():
    from fireflyp.workloads.control.evaluate import _check_targets

    arm = make_task("ur5e_reach", episode_length=5)
    assert _check_targets(arm, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]).shape == (2, 3)
    with pytest.raises(ValueError, match="ur5e_reach takes 3 number"):
        _check_targets(arm, [0.1, 0.2, 0.3, 0.4])
    with pytest.raises(ValueError, match="NaN"):
        _check_targets(make_task("ant_dir", episode_length=5), [float("nan")])


def test_importing_the_tasks_prints_nothing_on_stdout():
    """mujoco.mjx announces its missing optional GPU backend with print(); stdout is for results."""
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", "import fireflyp.workloads.control.tasks"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert out.stdout == ""


def test_the_adaptation_switch_sends_each_task_far_from_its_target():
    ant, cheetah, arm = (make_task(name, episode_length=4) for name in ("ant_dir", "halfcheetah_vel", "ur5e_reach"))
    np.testing.assert_allclose(ant.switched_target(jnp.asarray([0.5])), [0.5 - math.pi], atol=1e-6)
    np.testing.assert_allclose(ant.switched_target(jnp.asarray([-3.0])), [math.pi - 3.0], atol=1e-6)
    np.testing.assert_allclose(cheetah.switched_target(jnp.asarray([0.5])), [2.5])  # mirrored in [0, 3]
    goal = np.asarray(ur5e.SHOULDER) + np.asarray([0.3, -0.2, 0.1])
    np.testing.assert_allclose(
        arm.switched_target(jnp.asarray(goal)), np.asarray(ur5e.SHOULDER) + [-0.3, 0.2, 0.1], atol=1e-6
    )
    state = cheetah.reset(jax.random.PRNGKey(0), jnp.asarray([0.5]))
    switched = cheetah.switch(state)
    np.testing.assert_allclose(switched.info["target"], [2.5])
    assert not np.allclose(cheetah.features(switched), cheetah.features(state))  # the controller sees it
    np.testing.assert_array_equal(switched.obs, state.obs)
    arm_state = arm.reset(jax.random.PRNGKey(0), jnp.asarray(goal, jnp.float32))
    moved = arm.switch(arm_state)
    ee = arm.env.ee(arm_state.pipeline_state)
    np.testing.assert_allclose(moved.info["distance"], np.linalg.norm(ee - moved.info["target"]), rtol=1e-6)
