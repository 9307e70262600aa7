"""Target-following metrics from hand-made outcomes, and the factored search space."""

import numpy as np
import pytest

from fireflyp.workloads.control import following
from fireflyp.workloads.control.policy import SearchSpace, control_net, param_scale


def test_ant_displacement_is_taken_at_the_last_live_step():
    # two episodes of 4 steps; the second terminates after its 2nd step (then drifts)
    outcome = np.array(
        [[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]], [[0.0, 1.0], [0.0, 2.0], [9.0, 9.0], [9.0, 9.0]]]
    )
    start = np.array([[0.0, 0.0], [0.0, 0.5]])
    alive = np.array([[1, 1, 1, 1], [1, 1, 0, 0]])
    got = following.achieved("ant_dir", outcome, start, alive)
    np.testing.assert_allclose(got["dx"], [3.0, 0.0])
    np.testing.assert_allclose(got["dy"], [0.0, 1.5])
    np.testing.assert_allclose(got["angle"], [0.0, np.pi / 2])
    np.testing.assert_allclose(got["distance"], [3.0, 1.5])


def test_angular_error_wraps_around():
    assert following.angular_error_deg(np.radians(179), np.radians(-179)) == pytest.approx(2.0)
    assert following.angular_error_deg(0.0, np.pi) == pytest.approx(180.0)
    summary = following.summarize(
        "ant_dir", {"angle": np.radians([[10.0, 100.0]]), "distance": np.ones((1, 2))}, np.radians([[0.0], [0.0]])
    )
    assert summary["mean_angular_error_deg"] == pytest.approx(55.0)
    assert summary["fraction_within_45deg"] == 0.5


def test_cheetah_velocity_following():
    v_star = np.array([[2.0], [4.0], [6.0]])
    v = np.array([[1.0, 1.0, 3.0, 3.0], [2.0, 2.0, 6.0, 6.0], [3.0, 3.0, 9.0, 9.0]])[None]  # (E, K, T)
    got = following.achieved("halfcheetah_vel", v[..., None], np.zeros((1, 3, 1)), np.ones((1, 3, 4)))
    np.testing.assert_allclose(got["velocity"], [[2.0, 4.0, 6.0]])
    np.testing.assert_allclose(got["velocity_second_half"], [[3.0, 6.0, 9.0]])
    summary = following.summarize("halfcheetah_vel", got, v_star)
    assert summary["velocity_correlation"] == pytest.approx(1.0)
    assert summary["mean_abs_velocity_error"] == pytest.approx(0.0)
    assert summary["mean_abs_velocity_error_second_half"] == pytest.approx(2.0)
    # one speed whatever the target: no correlation to speak of (NaN, not a fake number)
    flat = {"velocity": np.full((1, 3), 2.0), "velocity_second_half": np.full((1, 3), 2.0)}
    assert np.isnan(following.summarize("halfcheetah_vel", flat, v_star)["velocity_correlation"])


def test_arm_goals_and_final_distance():
    outcome = np.array([[[0, 0.4], [1, 0.3], [2, 0.2]]], float)
    got = following.achieved("ur5e_reach", outcome, np.zeros((1, 2)), np.ones((1, 3)))
    assert got["goals_reached"].tolist() == [2.0] and got["final_distance"].tolist() == [0.2]
    assert "2.00 goals" in following.headline("ur5e_reach", following.summarize("ur5e_reach", got, np.zeros((1, 3))))


def test_factored_space_builds_every_synapse_from_its_two_neurons():
    net = control_net(5, 3, "plastic")  # 5 → 128 → 3
    space = SearchSpace(net, "plastic", "factored")
    assert space.dim == 4 * (128 + 5) + 4 * (3 + 128)
    z = np.random.default_rng(0).standard_normal((2, space.dim))
    theta = space.theta(z)
    assert theta.shape == (2, param_scale(net, "plastic").size) and theta.dtype == np.float32
    # alpha of layer 0 is the first block: post factors (128), then pre factors (5)
    post, pre = z[1, :128], z[1, 128:133]
    expected = 0.05 * (post[:, None] + pre[None, :]) / np.sqrt(2)
    np.testing.assert_allclose(theta[1, : 128 * 5].reshape(128, 5), expected, rtol=1e-6)
    synapse = SearchSpace(net, "plastic")
    w = np.ones((1, synapse.dim))
    np.testing.assert_allclose(synapse.theta(w)[0], param_scale(net, "plastic"), rtol=1e-6)
    with pytest.raises(ValueError, match="'weights' controller has none"):
        SearchSpace(control_net(5, 3, "weights"), "weights", "factored")
    with pytest.raises(ValueError, match="coefficients='rank1'"):
        SearchSpace(net, "plastic", "rank1")


def test_term_scale_multiplies_each_term_of_the_rule():
    net = control_net(5, 3, "plastic")
    ones = np.ones((1, SearchSpace(net, "plastic").dim))
    base = SearchSpace(net, "plastic").theta(ones)[0]
    scaled = SearchSpace(net, "plastic", term_scale=(0.1, 1.0, 1.0, 10.0)).theta(ones)[0]
    blocks = np.cumsum([0] + [r * c for r, c in [(128, 5)] * 4 + [(3, 128)] * 4])
    ratios = [float(scaled[a] / base[a]) for a in blocks[:-1]]
    np.testing.assert_allclose(ratios, [0.1, 1, 1, 10] * 2, rtol=1e-6)
    with pytest.raises(ValueError, match="four positive multipliers"):
        SearchSpace(net, "plastic", term_scale=(1.0, 1.0, 0.0, 1.0))


def test_cli_refuses_a_bad_term_scale_and_budget(capsys):
    from fireflyp.cli import main

    for bad, says in (
        (["--term-scale", "1,2"], "four comma-separated"),
        (["--max-env-steps", "2.5"], "whole number"),
        (["--sigma-init", "0"], "finite number > 0"),
    ):
        with pytest.raises(SystemExit) as exit_:
            main(["control", "train", "--task", "ant_dir", "--out", "/tmp/never", *bad])
        assert exit_.value.code == 2 and says in capsys.readouterr().err


def test_readaptation_counts_the_steps_to_close_most_of_the_new_gap():
    T, switch = 60, 20
    steps = np.arange(T)
    before, after = np.asarray([1.0, 2.0, 1.0]), np.asarray([2.0, 1.0, 1.05])
    v = np.empty((3, T))
    v[0] = np.where(steps < switch + 5, 1.0, 2.0)  # jumps to the new target 5 steps after the switch
    v[1] = 2.0  # never moves: never re-adapts
    v[2] = 1.0  # already within 0.1 m/s of the new target: no gap
    got = following.readaptation(v, before, after, switch, window=10, closed=0.7)
    # the 10-step mean error falls to 0.3 of the gap once 7 of its 10 steps are at the new speed
    assert got[0] == 5 + 6
    assert np.isnan(got[1]) and np.isnan(got[2])
    with pytest.raises(ValueError, match="switch_step=55"):
        following.readaptation(v, before, after, 55)


def test_the_ant_readapts_once_it_goes_the_new_way_at_most_of_its_old_speed():
    T, switch = 60, 20
    steps = np.arange(T)
    progress = np.empty((3, T))
    # 0.1 m a step along the old direction, then (the new direction, the opposite) a turn
    # that takes 5 steps of standing before 0.1 m a step the new way; the projection jumps at the switch
    along_new = np.where(steps > switch + 5, (steps - switch - 5) * 0.1, 0.0)
    progress[0] = np.where(steps < switch, steps * 0.1, -switch * 0.1 + along_new)
    progress[1] = np.where(steps < switch, steps * 0.1, -steps * 0.1)  # keeps going the old way
    progress[2] = 0.0  # never moved: nothing to re-reach
    got = following.readaptation_along(progress, switch, window=10, closed=0.7)
    # the 10-step mean speed reaches 0.07 once 7 of its 10 steps go the new way at 0.1
    assert got[0] == 5 + 7
    assert np.isnan(got[1]) and np.isnan(got[2])
    with pytest.raises(ValueError, match="switch_step=50"):
        following.readaptation_along(progress, 50)
