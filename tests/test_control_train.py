"""Training checkpoints and resumes exactly; trained policies evaluate in float32, in
FP16 on the golden model, and on the RTL (bit-identical, cycle-exact)."""

import dataclasses
import json
import shutil

import jax
import numpy as np
import pytest

from fireflyp.workloads.control import snn
from fireflyp.workloads.control.evaluate import evaluate, fp16_episodes, rtl_episode, task_of
from fireflyp.workloads.control.policy import RunningNorm, control_net, param_scale
from fireflyp.workloads.control.policy_file import Policy, load_policy, save_policy
from fireflyp.workloads.control.rollout import Perturbation
from fireflyp.workloads.control.train import TrainConfig, train

TINY = dict(task="halfcheetah_vel", controller="plastic", population=4, episode_length=4, seed=3)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("control")
    whole = train(root / "whole", TrainConfig(generations=3, **TINY), progress=False)
    train(root / "resumed", TrainConfig(generations=2, **TINY), progress=False)
    # a kill after the log line but before the checkpoint leaves a line of generation 2 behind
    log = root / "resumed" / "log.jsonl"
    log.write_text(log.read_text() + json.dumps({"generation": 2, "partial": True}) + "\n")
    resumed = train(root / "resumed", TrainConfig(generations=3, **TINY), progress=False)
    return root, whole, resumed


def test_resume_gives_the_uninterrupted_run(runs):
    root, whole, resumed = runs
    np.testing.assert_array_equal(whole.theta, resumed.theta)
    np.testing.assert_array_equal(whole.norm.total, resumed.norm.total)
    lines = [json.loads(line) for line in (root / "resumed" / "log.jsonl").read_text().splitlines()]
    assert [line["generation"] for line in lines] == [0, 1, 2]
    assert "partial" not in lines[-1]
    assert whole.meta["env_steps"] == 3 * 5 * 8 * 4  # (population + mean) x 8 targets x 4 steps
    assert np.abs(whole.theta).max() > 0  # PGPE moved the mean
    # the drift diagnostics: the null walk is replayed on resume, the rank check ran at generation 0
    uninterrupted = [json.loads(line) for line in (root / "whole" / "log.jsonl").read_text().splitlines()]
    for name in ("mean_rms", "null_mean_rms"):
        assert [line[name] for line in lines] == [line[name] for line in uninterrupted]
    rho = lines[0]["rank_rho"]  # None where every candidate scored the same (W = 0 for these 4 steps)
    assert (rho is None or -1 <= rho <= 1) and lines[0]["check_env_steps"] == 4 * 8 * 4 and "rank_rho" not in lines[1]
    assert set(lines[0]["sigma_by_term"]) == {f"{n}{l}" for n in ("alpha", "beta", "gamma", "delta") for l in (1, 2)}


def test_search_state_reads_a_run_s_search_without_resuming_it(runs):
    from fireflyp.workloads.control.train import search_state

    root, whole, _ = runs
    before = (root / "whole" / "log.jsonl").read_text()
    config, task, space, pgpe, norm = search_state(root / "whole")
    assert config == TrainConfig(generations=3, **TINY) and task.name == "halfcheetah_vel"
    assert pgpe.generation == 3 and (root / "whole" / "log.jsonl").read_text() == before
    np.testing.assert_array_equal(space.theta(pgpe.mean[None])[0], whole.theta)  # the policy is its mean
    np.testing.assert_array_equal(norm.total, whole.norm.total)


def test_checkpoint_of_other_settings_is_refused(runs):
    root, _, _ = runs
    with pytest.raises(ValueError, match="population"):
        train(root / "whole", TrainConfig(generations=4, **{**TINY, "population": 6}), progress=False)


def test_a_warm_start_goes_on_from_another_run_s_checkpoint_and_leaves_it_alone(runs, tmp_path):
    root, whole, _ = runs
    source = root / "whole"
    before = {name: (source / name).read_bytes() for name in ("checkpoint.npz", "log.jsonl")}
    continued = tmp_path / "continued"
    shutil.copytree(source, continued)
    going_on = train(continued, TrainConfig(generations=5, **TINY), progress=False)
    # the same fitness from the same checkpoint: the run it starts from, continued, number for number
    tuned = train(tmp_path / "tuned", TrainConfig(generations=5, start_from=str(source), **TINY), progress=False)
    np.testing.assert_array_equal(tuned.theta, going_on.theta)
    np.testing.assert_array_equal(tuned.norm.total, going_on.norm.total)
    assert tuned.meta["env_steps"] == going_on.meta["env_steps"] == 5 * 5 * 8 * 4
    lines = [json.loads(line) for line in (tmp_path / "tuned" / "log.jsonl").read_text().splitlines()]
    assert [line["generation"] for line in lines] == [3, 4]  # its log goes on from the checkpoint
    assert {name: (source / name).read_bytes() for name in before} == before
    assert "--start-from" in tuned.meta["command"]
    # another fitness may differ; the search's settings may not, and the folder must hold a checkpoint
    costly = TrainConfig(generations=4, clip_cost=0.5, fitness="sum", start_from=str(source), **TINY)
    assert train(tmp_path / "costly", costly, progress=False).meta["generations_done"] == 4
    with pytest.raises(ValueError, match=r"population.*a warm start may change only fitness, clip_cost"):
        other = {**TINY, "population": 6}
        train(tmp_path / "other", TrainConfig(generations=4, start_from=str(source), **other), progress=False)
    with pytest.raises(ValueError, match="no checkpoint.npz there"):
        train(tmp_path / "none", TrainConfig(generations=4, start_from=str(tmp_path / "empty"), **TINY), progress=False)


def test_clip_cost_charges_the_fitness_for_clipped_actions_not_the_logged_returns():
    from fireflyp.workloads.control.train import charged

    result = {"returns": np.array([[-10.0, -20.0], [-12.0, -20.0]]), "clipped_rate": np.array([[0.5, 0.0], [0.0, 1.0]])}
    np.testing.assert_array_equal(charged(result, TrainConfig(episode_length=200)), result["returns"])
    cost = charged(result, TrainConfig(episode_length=200, clip_cost=0.1))  # 0.1 a step at 100 % clipped
    np.testing.assert_allclose(cost, [[-20.0, -20.0], [-12.0, -40.0]])
    for bad in (-0.1, float("nan"), float("inf"), True):
        with pytest.raises(ValueError, match="clip_cost"):
            TrainConfig(clip_cost=bad)


def test_an_environment_step_budget_stops_the_run_and_a_larger_one_goes_on(tmp_path):
    """Equal budgets for runs whose episodes end early: --max-env-steps; 160 steps a generation here."""
    config = TrainConfig(generations=50, max_env_steps=300, coefficients="factored", **TINY)
    policy = train(tmp_path / "run", config, progress=False)
    assert policy.meta["generations_done"] == 2 and policy.meta["env_steps"] == 320
    assert "--max-env-steps 300" in policy.meta["command"] and "--coefficients factored" in policy.meta["command"]
    further = train(tmp_path / "run", dataclasses.replace(config, max_env_steps=480), progress=False)
    assert further.meta["generations_done"] == 3
    # the deployed rule is one coefficient per synapse, built from the pre/post factors
    alpha = snn.unflatten(further.net, "plastic", further.theta)[0]["alpha"]
    additive = alpha[:1] + alpha[:, :1] - alpha[0, 0]  # a_i + b_j: rows and columns shift alike
    np.testing.assert_allclose(alpha, additive, atol=1e-7)
    assert np.abs(alpha).max() > 1e-4


def test_key_sets_average_each_candidate_s_returns_and_count_every_step(tmp_path):
    """--key-sets N: a candidate's returns are the mean of N draws of the starting states
    (set 0 is the run without the option), every episode's steps are spent and counted,
    the rank check draws N other sets, and the command that resumes the run says N."""
    from fireflyp.workloads.control.rollout import make_rollout
    from fireflyp.workloads.control.tasks import make_task
    from fireflyp.workloads.control.train import _averaged, candidate_episodes, environment_key_sets

    task = make_task("halfcheetah_vel", None, 4)
    net = control_net(task.input_size, task.action_size, "weights")
    rollout = make_rollout(task, net, "weights")
    thetas = np.random.default_rng(0).normal(size=(3, snn.n_params(net, "weights"))).astype(np.float32)
    norm, targets, key = RunningNorm.empty(task.obs_size), task.training_targets(), jax.random.PRNGKey(5)
    keys = environment_key_sets(key, 2)
    assert keys[0] is key
    each = candidate_episodes(rollout, thetas, targets, norm, keys, 3, Perturbation())
    both = _averaged(each)
    assert not np.array_equal(each[0]["returns"], each[1]["returns"])  # two draws, two outcomes
    np.testing.assert_allclose(both["returns"], (each[0]["returns"] + each[1]["returns"]) / 2, rtol=1e-6)
    assert both["length"].shape == (3, 2 * len(targets)) and both["length"].sum() == sum(
        e["length"].sum() for e in each
    )
    assert both["obs_count"] == each[0]["obs_count"] + each[1]["obs_count"]

    one = train(tmp_path / "one", TrainConfig(generations=1, **TINY), progress=False)
    two = train(tmp_path / "two", TrainConfig(generations=1, key_sets=2, **TINY), progress=False)
    assert two.meta["env_steps"] == 2 * one.meta["env_steps"]
    [line_one], [line_two] = (
        [json.loads(x) for x in (tmp_path / r / "log.jsonl").read_text().splitlines()] for r in ("one", "two")
    )
    assert line_two["check_env_steps"] == 2 * line_one["check_env_steps"]
    assert "--key-sets 2" in two.meta["command"] and "--key-sets" not in one.meta["command"]
    assert (line_one["key_sets"], line_two["key_sets"]) == (1, 2)
    # a run whose ranks are luck goes on with more key sets; each log line names its own
    more = train(tmp_path / "one", TrainConfig(generations=2, key_sets=2, **TINY), progress=False)
    assert more.meta["env_steps"] == one.meta["env_steps"] + two.meta["env_steps"]
    lines = [json.loads(x) for x in (tmp_path / "one" / "log.jsonl").read_text().splitlines()]
    assert [line["key_sets"] for line in lines] == [1, 2]
    with pytest.raises(ValueError, match="key_sets"):
        TrainConfig(key_sets=0)


def test_switch_training_runs_every_episode_with_its_target_switched(tmp_path):
    """--switch-step S: the training episodes are the adaptation test's (the target
    switched at step S), so a candidate's fitness is its return across the switch; the
    setting is the run's own (a resume with another is refused) and its command says it."""
    from fireflyp.workloads.control.rollout import make_rollout
    from fireflyp.workloads.control.train import candidate_episodes, search_state

    config = TrainConfig(generations=1, switch_step=2, **TINY)
    switched = train(tmp_path / "switched", config, progress=False)
    plain = train(tmp_path / "plain", dataclasses.replace(config, switch_step=-1), progress=False)
    assert "--switch-step 2" in switched.meta["command"] and "--switch-step" not in plain.meta["command"]
    assert config.perturbation() == Perturbation(switch_step=2)
    # generation 0's mean (W = 0, the same for both runs) scored on the targets it ran
    [line_switched], [line_plain] = (
        [json.loads(x) for x in (tmp_path / r / "log.jsonl").read_text().splitlines()] for r in ("switched", "plain")
    )
    _, task, space, pgpe, norm = search_state(tmp_path / "switched")
    rollout = make_rollout(task, space.net, "plastic")
    start = space.theta(np.zeros((1, space.dim)))
    key = jax.random.fold_in(jax.random.PRNGKey(TINY["seed"]), 0)
    fresh = RunningNorm.empty(task.obs_size)
    for perturbation, line in ((Perturbation(switch_step=2), line_switched), (Perturbation(), line_plain)):
        [run] = candidate_episodes(rollout, start, task.training_targets(), fresh, [key], 1, perturbation)
        np.testing.assert_allclose(run["returns"][0], line["mean_policy_returns"], rtol=1e-6)
    # the cheetah's reward is the distance to its target speed: a switch changes the returns
    assert not np.allclose(line_switched["mean_policy_returns"], line_plain["mean_policy_returns"])
    with pytest.raises(ValueError, match="switch_step"):
        train(tmp_path / "switched", dataclasses.replace(config, generations=2, switch_step=3), progress=False)
    for bad in (0, 4, 2.5, True):
        with pytest.raises(ValueError, match="switch_step"):
            TrainConfig(**{**TINY, "switch_step": bad})


def test_a_checkpoint_from_before_the_newer_settings_resumes(runs, tmp_path):
    """Checkpoints written before ``coefficients``/``max_env_steps`` existed: read as the defaults."""
    root, whole, _ = runs
    old = tmp_path / "old"
    old.mkdir()
    with np.load(root / "whole" / "checkpoint.npz") as data:
        arrays = dict(data)
    config = json.loads(str(arrays["config"]))
    for newer in ("coefficients", "max_env_steps"):
        config.pop(newer)
    arrays["config"] = np.array(json.dumps(config))
    np.savez(old / "checkpoint.npz", **arrays)
    resumed = train(old, TrainConfig(generations=3, **TINY), progress=False)  # nothing left to do
    np.testing.assert_array_equal(resumed.theta, whole.theta)


def test_a_checkpoint_from_before_task_versions_is_read_as_version_1(tmp_path):
    """Checkpoints of the first campaigns (no task_version, readout_scale, fitness, ...) ran
    version 1's targets with one term scale and summed returns: a resume under today's
    defaults is refused by name, one that asks for those settings goes on."""
    first = TrainConfig(generations=1, task_version=1, readout_scale=1.0, fitness="sum", rank_check_every=0, **TINY)
    run = tmp_path / "first_campaign"
    done = train(run, first, progress=False)
    with np.load(run / "checkpoint.npz") as data:
        arrays = dict(data)
    config = json.loads(str(arrays["config"]))
    for newer in ("task_version", "target_encoding", "readout_scale", "fitness", "envs_per_call", "rank_check_every"):
        config.pop(newer)
    arrays["config"] = np.array(json.dumps(config))
    np.savez(run / "checkpoint.npz", **arrays)
    with pytest.raises(ValueError, match="task_version.*readout_scale.*fitness"):
        train(run, TrainConfig(generations=1, **TINY), progress=False)
    np.testing.assert_array_equal(train(run, first, progress=False).theta, done.theta)  # nothing left to do
    assert load_policy(run / "policy.npz").task_version == 1


def test_fitness_shaping_and_rank_correlation():
    from fireflyp.workloads.control.train import shaped_fitness, spearman

    returns = np.array([[-100.0, 1.0], [-300.0, 3.0], [-200.0, 2.0], [-200.0, 0.0]])
    np.testing.assert_array_equal(shaped_fitness(returns, "sum"), returns.sum(axis=1))
    # per target: ranks 0..3 scaled to [-0.5, 0.5]; the two -200 share rank 1.5
    np.testing.assert_allclose(
        shaped_fitness(returns, "per_target"), [0.5 + (1 / 3 - 0.5), -0.5 + 0.5, 0.0 + (2 / 3 - 0.5), 0.0 - 0.5]
    )
    assert spearman([1, 2, 3, 4], [10, 20, 30, 40]) == pytest.approx(1.0)
    assert spearman([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    assert np.isnan(spearman([1, 1, 1], [1, 2, 3]))


def test_a_checkpoint_of_the_numpy_pgpe_goes_on(runs, tmp_path):
    """Checkpoints written before PGPE was evosax's hold numpy's RNG state instead of a key:
    they resume from the same mean, σ and velocity and go on."""
    root, whole, _ = runs
    old = tmp_path / "numpy_pgpe"
    old.mkdir()
    with np.load(root / "whole" / "checkpoint.npz") as data:
        arrays = dict(data)
    del arrays["key"], arrays["clipup_velocity"]
    arrays["rng"] = np.array(json.dumps(np.random.default_rng(3).bit_generator.state))
    np.savez(old / "checkpoint.npz", **arrays)
    further = train(old, TrainConfig(generations=4, **TINY), progress=False)
    assert further.meta["generations_done"] == 4 and not np.array_equal(further.theta, whole.theta)
    with np.load(old / "checkpoint.npz") as data:
        assert "key" in data and int(data["generation"]) == 4


def test_policy_file_round_trip_and_bad_files(runs, tmp_path):
    root, whole, _ = runs
    loaded = load_policy(root / "whole" / "policy.npz")
    np.testing.assert_array_equal(loaded.theta, whole.theta)
    assert loaded.net == whole.net and loaded.task == "halfcheetah_vel"
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="bad.npz: not a .npz archive .9 bytes.: damaged, truncated, or not a policy"):
        load_policy(tmp_path / "bad.npz")
    np.savez(tmp_path / "other.npz", theta=np.zeros(3))  # an archive, but not ours
    with pytest.raises(ValueError, match="other.npz: not a fireflyp control policy .KeyError"):
        load_policy(tmp_path / "other.npz")
    with pytest.raises(ValueError, match="policy file not found"):
        load_policy(tmp_path / "missing.npz")


def test_fp16_deployment_tracks_float32(runs):
    """The golden model in the loop: same episodes as float32, returns close (float16
    rounding only; the episodes are short, so trajectories have no time to diverge)."""
    _, whole, _ = runs
    targets = [[2.0], [7.5]]
    f32 = evaluate(whole, targets=targets, progress=False, record=True)
    f16 = evaluate(whole, targets=targets, numerics="fp16", progress=False)
    np.testing.assert_allclose(f16["returns"], f32["returns"], rtol=0.02, atol=0.02)
    assert np.isfinite(f16["reward"]).all() and np.shape(f16["reward"]) == (1, 2, 4)


def _random_policy(task_name, episode_length, seed=0, controller="plastic"):
    """A strong random rule (5x the search scale), so every actuator moves from the first steps."""
    meta = {"training": {"episode_length": episode_length, "backend": None}}
    task = task_of(Policy(task_name, controller, None, None, None, meta), episode_length)
    net = control_net(task.input_size, task.action_size, controller)
    scale = param_scale(net, controller)
    theta = (np.random.default_rng(seed).standard_normal(scale.size) * scale * 5).astype(np.float32)
    return Policy(task_name, controller, net, theta, RunningNorm.empty(task.obs_size), meta)


@pytest.mark.parametrize("controller", ["plastic", "weights"])
def test_perturbations_change_the_episode_from_their_step_on(controller):
    policy = _random_policy("halfcheetah_vel", 8, controller=controller)
    targets = [[5.0]]
    clean = np.asarray(evaluate(policy, targets=targets, record=True, progress=False)["reward"])
    for perturbation in (
        Perturbation(fail_step=4, fail_actuator=0),
        Perturbation(injury_step=4),
        Perturbation(switch_step=4),
    ):
        hit = np.asarray(
            evaluate(policy, targets=targets, record=True, progress=False, perturbation=perturbation)["reward"]
        )
        np.testing.assert_array_equal(hit[..., :4], clean[..., :4])
        assert not np.array_equal(hit[..., 4:], clean[..., 4:])
    # the FP16 host loop switches the target at the same step
    clean16, switched16 = (
        np.asarray(evaluate(policy, targets=targets, numerics="fp16", progress=False, perturbation=p)["reward"])
        for p in (Perturbation(), Perturbation(switch_step=4))
    )
    np.testing.assert_array_equal(switched16[..., :4], clean16[..., :4])
    assert not np.array_equal(switched16[..., 4:], clean16[..., 4:])
    with pytest.raises(ValueError, match="switch_step=8: must be in 0..7"):
        evaluate(policy, targets=targets, perturbation=Perturbation(switch_step=8), progress=False)
    with pytest.raises(ValueError, match="targets: halfcheetah_vel takes 1 number"):
        evaluate(policy, targets=[[1.0, 2.0]], progress=False)


def test_recorded_weight_change_is_the_rule_s_update_and_an_injury_s_cut():
    targets = [[1.0], [2.0]]
    injury = Perturbation(injury_step=3)
    fixed = np.asarray(
        evaluate(
            _random_policy("halfcheetah_vel", 6, controller="weights"),
            targets=targets,
            record=True,
            perturbation=injury,
            progress=False,
        )["weight_change"]
    )
    assert fixed.shape == (1, 2, 6, 2)  # (episodes, targets, steps, layers)
    assert not fixed[:, :, [0, 1, 2, 4, 5]].any()  # fixed weights move only where the injury cuts them
    assert (fixed[:, :, 3] > 0).all()
    plastic = evaluate(_random_policy("halfcheetah_vel", 6), targets=targets, record=True, progress=False)
    change = np.asarray(plastic["weight_change"])
    assert (change[..., 0] > 0).all()  # the hidden layer's rule runs every step from W = 0
    # the FP16 host loop does not record it
    fp16 = evaluate(_random_policy("halfcheetah_vel", 6), targets=targets, numerics="fp16", progress=False)
    assert "weight_change" not in fp16 and "clipped" not in fp16  # the FP16 host loop records neither


def test_the_evaluation_counts_the_actions_the_clip_cuts():
    targets = [[0.5], [2.5]]
    still = _random_policy("halfcheetah_vel", 6)
    still = dataclasses.replace(still, theta=np.zeros_like(still.theta))  # no rule: W stays 0, y = 0
    assert evaluate(still, targets=targets, progress=False)["clipped"] == {"all": 0.0}
    strong = _random_policy("halfcheetah_vel", 6, controller="weights")  # 5x the search scale: large actions
    share = evaluate(strong, targets=targets, progress=False)["clipped"]["all"]
    assert 0 < share <= 1


def test_ant_episode_on_the_rtl_is_bit_identical_and_cycle_exact(tmp_path):
    policy = _random_policy("ant_dir", 6)
    save_policy(tmp_path / "ant.npz", policy)
    result = rtl_episode(tmp_path / "ant.npz", [0.3], steps=6, progress=False)
    assert result.bit_identical, result.mismatches
    assert result.cycles_equal_model and result.answers_equal_model
    assert len(result.cycles_per_step) == 6 and min(result.cycles_per_step) > 0
    assert isinstance(result.wall_s, float) and result.wall_s > 0  # one number, not one per step
    # the answer does not wait for the update beside the last forward pass (layer 0's, the long one)
    assert all(0 < a < c for a, c in zip(result.answer_cycles_per_step, result.cycles_per_step))
    # and the same controller drove the same environment in the golden-only FP16 path
    fp16 = fp16_episodes(task_of(policy, 6), policy, np.array([[0.3]]), jax.random.PRNGKey(0))
    assert fp16["returns"][0] == pytest.approx(result.rtl_return, rel=1e-5)
    assert result.trajectories_equal and np.shape(result.trajectory_rtl) == (6, 2)
    from fireflyp.workloads.control.plots import rtl_trajectory

    assert rtl_trajectory(result, tmp_path / "path.png").stat().st_size > 1000


def test_cli_eval_and_plot(runs, tmp_path, capsys):
    from fireflyp.cli import main

    root, _, _ = runs
    policy = str(root / "whole" / "policy.npz")
    out = tmp_path / "eval.json"
    assert (
        main(
            [
                "control",
                "eval",
                "--task",
                "halfcheetah_vel",
                "--policy",
                policy,
                "--targets",
                "2",
                "5",
                "--episode-length",
                "4",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    result = json.loads(out.read_text())
    assert result["targets"] == [[2.0], [5.0]] and np.shape(result["returns"]) == (1, 2)
    from fireflyp.provenance import FIELDS, file_digest

    assert set(FIELDS) <= set(result["provenance"])
    assert result["provenance"]["inputs"] == {"policy": file_digest(policy)}
    assert "mean return" in capsys.readouterr().out
    assert (
        main(
            [
                "control",
                "plot",
                "--runs",
                str(root / "whole"),
                str(root / "resumed"),
                "--out",
                str(tmp_path / "curves.png"),
            ]
        )
        == 0
    )
    assert (tmp_path / "curves.png").stat().st_size > 1000
    # a policy of another task is refused by name
    assert main(["control", "eval", "--task", "ant_dir", "--policy", policy]) == 2
    assert "holds halfcheetah_vel/plastic, not ant_dir/plastic" in capsys.readouterr().err


def test_suite_writes_results_figures_and_a_table(runs, tmp_path):
    from fireflyp.workloads.control.suite import markdown, replot, run_suite

    root, _, _ = runs
    trained = tmp_path / "trained"
    trained.mkdir()
    weights = train(root / "weights", TrainConfig(generations=1, **{**TINY, "controller": "weights"}), progress=False)
    save_policy(trained / "halfcheetah_vel_weights.npz", weights)
    (trained / "halfcheetah_vel_plastic.npz").write_bytes((root / "whole" / "policy.npz").read_bytes())
    (trained / "halfcheetah_vel_plastic.log.jsonl").write_text((root / "whole" / "log.jsonl").read_text())
    out = tmp_path / "results"
    summary = run_suite(out, tasks=("halfcheetah_vel",), trained_dir=trained, episodes=1, rtl_steps=0, progress=False)
    rows = summary["tasks"]["halfcheetah_vel"]
    assert set(rows) == {"plastic", "weights"}
    for row in rows.values():
        assert np.isfinite(
            [row["float32"]["novel_mean"], row["fp16"]["novel_mean"], row["leg_failure"]["reward_per_step_after"]]
        ).all()
    figures = ("sweep", "following", "leg_failure", "neural_injury", "learning")
    assert set(summary["files"]["halfcheetah_vel"]) == set(figures)
    sweep = json.loads((out / "sweep_halfcheetah_vel_plastic_fp16.json").read_text())
    assert np.shape(sweep["returns"]) == (1, 72)
    # what each episode achieved, and the summary over the 64 novel targets
    assert np.shape(sweep["achieved"]["velocity"]) == (1, 72)
    assert set(sweep["following"]) == {"training", "novel"}
    assert np.isfinite(sweep["following"]["novel"]["mean_abs_velocity_error"])
    table = markdown(summary)
    assert "| halfcheetah_vel | plastic |" in table and "m/s" in table
    assert sorted(replot(out)) == sorted(f"{k}_halfcheetah_vel.png" for k in figures)


def test_the_suite_table_gives_the_rtl_episode_its_answer():
    from fireflyp.workloads.control.suite import markdown

    rtl = dict(
        steps=100,
        lanes=8,
        bit_identical=True,
        cycles_equal_model=True,
        cycles_per_step_mean=1690.0,
        us_per_step_mean=8.45,
        clock_mhz=200.0,
        cycles_per_step_max=1690,
        trajectories_equal=True,
    )
    before = markdown({"tasks": {}, "rtl_episode": rtl})  # a record from before the early answer
    assert "1690 cycles = 8.45 µs per control step at 200 MHz (max 1690); torso path" in before
    answered = {**rtl, "answer_cycles_mean": 955.76, "answer_us_mean": 4.7788, "answers_equal_model": True}
    assert "answered after 956 cycles = 4.78 µs (answers == model: True)" in markdown(
        {"tasks": {}, "rtl_episode": answered}
    )


@pytest.mark.slow
def test_shipped_ant_rule_on_the_rtl_reproduces_the_recorded_episode():
    """docs/results/control/rtl_episode_ant_dir.json, re-run: the same 100 steps, bit-identical
    to the golden model, the same cycles per step and the same return."""
    from pathlib import Path

    from fireflyp.workloads.control.policy_file import shipped_policy

    recorded = json.loads((Path(__file__).parent.parent / "docs/results/control/rtl_episode_ant_dir.json").read_text())
    from fireflyp.config import HardwareConfig

    hw = HardwareConfig.from_dict(recorded["hardware"])  # the configuration it was recorded on
    result = rtl_episode(
        shipped_policy("ant_dir", "plastic"), recorded["target"], steps=recorded["steps"], hw=hw, progress=False
    )
    assert result.bit_identical, result.mismatches
    assert result.cycles_equal_model
    assert result.cycles_per_step == recorded["cycles_per_step"]
    # the physics is float32 XLA code whose last bits depend on the SIMD width it is
    # compiled for (capped at AVX2 by fireflyp.workloads.control): a difference names both hosts
    from fireflyp.provenance import cpu

    assert result.rtl_return == pytest.approx(recorded["rtl_return"], rel=1e-6), (
        f"recorded on {recorded['provenance'].get('cpu')}, re-run on {cpu()}"
    )


def test_a_policy_with_nan_is_refused_and_a_diverged_episode_fails(tmp_path):
    policy = _random_policy("halfcheetah_vel", 4)
    bad = dataclasses.replace(policy, theta=policy.theta.copy())
    bad.theta[3] = np.nan
    save_policy(tmp_path / "nan.npz", bad)
    with pytest.raises(ValueError, match=r"nan.npz: theta holds 1 NaN or infinite value"):
        load_policy(tmp_path / "nan.npz")
    fixed = _random_policy("halfcheetah_vel", 4, controller="weights")
    readout = fixed.theta.copy()
    readout[-1] = np.nan  # a NaN readout weight: NaN actions, a NaN simulation (held in memory, never saved)
    with pytest.raises(ValueError, match="episode returns are NaN or infinite .float32.: the episode diverged"):
        evaluate(dataclasses.replace(fixed, theta=readout), targets=[[2.0]], progress=False)


def test_the_committed_rtl_episodes_read_as_records():
    """Both recorded episodes (the suite's and the older board-default one, from before
    the golden-alone comparison) read back through RtlEpisode; a file that is not one is named."""
    from pathlib import Path

    from fireflyp.workloads.control.results import RtlEpisode

    results = Path(__file__).parent.parent / "docs" / "results"
    for path in (results / "control" / "rtl_episode_ant_dir.json", results / "rtl_episode_ant_board.json"):
        data = json.loads(path.read_text())
        episode = RtlEpisode.from_dict(data, path.name)
        assert episode.bit_identical and episode.us_per_step_mean == data["us_per_step_mean"]
        assert "µs per control step" in episode.summary() and "trajectory_rtl" not in episode.headline()
    with pytest.raises(ValueError, match=r"x\.json: not an RTL episode: missing task"):
        RtlEpisode.from_dict({"steps": 3}, "x.json")


def test_cli_export_writes_the_checkpoint_policy_with_the_command_that_continues_it(runs, tmp_path, capsys):
    from fireflyp.cli import main
    from fireflyp.workloads.control.policy_file import load_policy

    root, whole, _ = runs
    out = tmp_path / "shipped" / "halfcheetah_vel_plastic.npz"
    assert main(["control", "export", str(root / "whole"), "--out", str(out)]) == 0
    assert "3 generations" in capsys.readouterr().out
    exported = load_policy(out)
    np.testing.assert_array_equal(exported.theta, whole.theta)  # the checkpoint's mean is the run's policy
    assert f"--out {(root / 'whole').as_posix()}" in exported.meta["command"]
    assert out.with_suffix(".log.jsonl").read_text() == (root / "whole" / "log.jsonl").read_text()
    # a run still going has logged a generation its checkpoint does not hold yet: left out
    going = tmp_path / "going"
    shutil.copytree(root / "whole", going)
    with (going / "log.jsonl").open("a") as log:
        log.write(json.dumps({"generation": 3, "partial": True}) + "\n")
    assert main(["control", "export", str(going), "--out", str(tmp_path / "going.npz")]) == 0
    assert (tmp_path / "going.log.jsonl").read_text() == (root / "whole" / "log.jsonl").read_text()
    assert main(["control", "export", str(tmp_path), "--out", str(tmp_path / "p.npz")]) == 2  # not a run folder
    assert "not a `fireflyp control train` run folder" in capsys.readouterr().err
