"""The Brax control verbs: train, eval, plot, export, suite."""

from __future__ import annotations

import sys
from pathlib import Path

from .arguments import (
    config_source,
    finite_float,
    input_file,
    non_negative,
    non_negative_float,
    output_file,
    output_folder,
    population,
    positive,
    positive_float,
    step_count,
    term_scale,
    write_json_if_asked,
)


def _cmd_control_train(args) -> int:
    if args.processes > 1:  # before anything else touches JAX
        from ..workloads.control.rollout import join_processes

        if args.coordinator is None or args.process_id is None:
            print("fireflyp control train: --processes needs --coordinator HOST:PORT and --process-id", file=sys.stderr)
            return 2
        join_processes(args.coordinator, args.processes, args.process_id)
    from ..workloads.control.train import TrainConfig, train

    config = TrainConfig(
        task=args.task,
        controller=args.controller,
        generations=args.generations,
        population=args.population,
        episode_length=args.episode_length,
        backend=args.backend,
        seed=args.seed,
        coefficients=args.coefficients,
        max_speed=args.max_speed,
        max_env_steps=args.max_env_steps,
        sigma_init=args.sigma_init,
        term_scale=args.term_scale,
        task_version=args.task_version,
        target_encoding=args.target_encoding,
        readout_scale=args.readout_scale,
        fitness=args.fitness,
        envs_per_call=args.envs_per_call,
        rank_check_every=args.rank_check_every,
        key_sets=args.key_sets,
        switch_step=args.switch_step,
        clip_cost=args.clip_cost,
        start_from=None if args.start_from is None else str(args.start_from),
        devices=args.devices,
    )
    policy = train(args.out, config)
    print(
        f"{policy.meta['generations_done']} generations, {policy.meta['env_steps']:,} environment steps; "
        f"policy in {args.out}/policy.npz"
    )
    return 0


def _policy_path(args):
    from ..workloads.control.policy_file import shipped_policy

    return args.policy or shipped_policy(args.task, args.controller)


def _perturbation(args, episode_length: int):
    from ..workloads.control.rollout import Perturbation

    if args.perturb == "none":
        return Perturbation()
    step = args.perturb_step if args.perturb_step is not None else episode_length // 2
    if args.perturb == "leg":
        return Perturbation(fail_step=step, fail_actuator=args.actuator)
    if args.perturb == "switch":
        return Perturbation(switch_step=step)
    return Perturbation(injury_step=step, injury_fraction=args.injury_fraction)


def _cmd_control_eval(args) -> int:
    from ..workloads.control.evaluate import evaluate, rtl_episode, write_json
    from ..workloads.control.policy_file import load_policy

    policy = load_policy(_policy_path(args))
    if policy.task != args.task or policy.controller != args.controller:
        raise ValueError(
            f"{policy.meta['path']}: holds {policy.task}/{policy.controller}, not {args.task}/{args.controller}"
        )
    if args.rtl:
        from ..config import hardware

        episode = rtl_episode(
            policy, args.targets, steps=args.episode_length or 100, seed=args.seed, hw=hardware(args.hw)
        )
        print(episode.summary())
        return write_json_if_asked(args, episode, write_json)
    length = args.episode_length or policy.meta["training"]["episode_length"]
    result = evaluate(
        policy,
        targets=args.targets,
        episodes=args.episodes,
        numerics=args.numerics,
        perturbation=_perturbation(args, length),
        seed=args.seed,
        episode_length=args.episode_length,
        record=args.perturb != "none",
    )
    split = (
        f"; 8 training targets {result['train_mean']:.2f}, 64 novel {result['novel_mean']:.2f}"
        if "novel_mean" in result
        else ""
    )
    print(
        f"{args.task} {args.controller} ({args.numerics}): mean return {result['mean_return']:.2f} over "
        f"{len(result['targets'])} targets x {args.episodes} episodes{split}"
    )
    return write_json_if_asked(args, result, write_json)


def _cmd_control_plot(args) -> int:
    from ..workloads.control import plots, suite
    from ..workloads.control.train import run_label

    if args.runs:
        logs = {}
        for run in args.runs:
            controller, log = run_label(run)
            logs[f"{Path(run).name} ({controller})"] = (controller, log)
        print(f"wrote {plots.learning_curves(logs, args.out, 'training')}")
        beside = Path(args.out).with_name(Path(args.out).stem + "_search" + Path(args.out).suffix)
        print(f"wrote {plots.search_diagnostics({k: log for k, (_, log) in logs.items()}, beside, 'training')}")
    else:
        for name in suite.replot(args.results):
            print(f"wrote {args.results}/{name}")
    return 0


def _cmd_control_export(args) -> int:
    from ..workloads.control.train import export_policy

    policy = export_policy(args.run, args.out)
    print(
        f"{args.out}: the {policy.task} {policy.controller} policy of {args.run}'s last checkpoint "
        f"({policy.meta['generations_done']} generations, {policy.meta['env_steps']:,} environment steps)"
    )
    return 0


def _cmd_control_suite(args) -> int:
    from ..workloads.control.suite import markdown, run_suite

    summary = run_suite(
        args.out, tasks=args.tasks, trained_dir=args.trained, episodes=args.episodes, rtl_steps=args.rtl_steps
    )
    text = markdown(summary)
    Path(args.out, "summary.md").write_text(text)
    print(text)
    return 0


def add_parsers(sub) -> None:
    from ..workloads.control import (
        BACKENDS,
        COEFFICIENT_FORMS,
        CONTROLLERS,
        ENCODINGS,
        ENVS_PER_CALL,
        LATEST_TASK_VERSION,
        MAX_SPEED,
        POPULATION,
        READOUT_SCALE,
        TASK_VERSIONS,
        TASKS,
    )

    control = sub.add_parser("control", help="Brax control with PGPE-trained plasticity: train, eval, plot")
    control_sub = control.add_subparsers(dest="control_command", metavar="COMMAND")
    control_sub.required = True
    tr = control_sub.add_parser("train", help="PGPE on the 8 training targets (checkpoints every generation, resumes)")
    tr.add_argument("--task", choices=TASKS, required=True)
    tr.add_argument("--controller", choices=CONTROLLERS, default="plastic")
    tr.add_argument(
        "--out", type=output_folder, required=True, help="run folder: checkpoint.npz, log.jsonl, policy.npz"
    )
    tr.add_argument("--generations", type=positive, default=100)
    tr.add_argument("--population", type=population, default=POPULATION)
    tr.add_argument("--episode-length", type=positive, default=200)
    tr.add_argument("--backend", choices=BACKENDS, default=None, help="Brax backend (default: the task's)")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument(
        "--coefficients",
        choices=COEFFICIENT_FORMS,
        default="synapse",
        help="plastic rule searched per synapse, or as pre/post neuron factors (deployed per synapse)",
    )
    tr.add_argument(
        "--sigma-init",
        type=positive_float,
        default=1.0,
        help="initial search spread, in units of each term's scale (also scales ClipUp's step)",
    )
    tr.add_argument(
        "--term-scale",
        type=term_scale,
        default=(1.0, 1.0, 1.0, 1.0),
        metavar="A,B,G,D",
        help="multipliers of the rule terms' search scales alpha, beta, gamma, delta (default 1,1,1,1)",
    )
    tr.add_argument(
        "--max-speed",
        type=positive_float,
        default=MAX_SPEED,
        help="ClipUp's velocity bound per sqrt(dimension), in units of the initial sigma "
        "(the first campaigns' 0.15 walked like noise)",
    )
    tr.add_argument(
        "--task-version",
        type=int,
        choices=TASK_VERSIONS,
        default=LATEST_TASK_VERSION,
        help="the targets: 1, the first campaigns' (cheetah v* in [1, 10) m/s, plain code); "
        "2, cheetah v* in [0, 3] m/s, population code",
    )
    tr.add_argument(
        "--target-encoding",
        choices=ENCODINGS,
        default=None,
        help="how the controller sees its target (default: the task version's): plain numbers, or a "
        "non-negative population code plus a bias input",
    )
    tr.add_argument(
        "--readout-scale",
        type=positive_float,
        default=READOUT_SCALE,
        help="the readout layer's rule terms searched at this fraction of the hidden layer's scales",
    )
    tr.add_argument(
        "--fitness",
        choices=["per_target", "sum"],
        default="per_target",
        help="rank candidates per training target and sum the ranks, or sum the raw returns",
    )
    tr.add_argument(
        "--envs-per-call",
        type=positive,
        default=ENVS_PER_CALL,
        help="episodes per compiled rollout call (speed only; <= 128 ran fastest here)",
    )
    tr.add_argument(
        "--devices",
        type=positive,
        default=1,
        help="JAX devices that share each rollout's candidates (GPUs, or CPU cores split with "
        "XLA_FLAGS=--xla_force_host_platform_device_count=N; with --processes: every process's; docs/scaling.md)",
    )
    tr.add_argument(
        "--processes",
        type=positive,
        default=1,
        help="cooperating processes (jax.distributed: one per host, the same command on each); process 0 writes --out",
    )
    tr.add_argument("--coordinator", default=None, help="--processes: process 0's HOST:PORT, the same for all")
    tr.add_argument("--process-id", type=int, default=None, help="--processes: this process's number, 0 .. N-1")
    tr.add_argument(
        "--rank-check-every",
        type=non_negative,
        default=10,
        help="re-run the population on other environment keys every N generations and log the rank "
        "correlation (0: never)",
    )
    tr.add_argument(
        "--key-sets",
        type=positive,
        default=1,
        help="average each candidate's returns over N sets of environment keys (N times the steps a "
        "generation; where one set's ranks do not reproduce on another: the log's rank_rho)",
    )
    tr.add_argument(
        "--switch-step",
        type=int,
        default=-1,
        help="train on episodes whose target switches at step S (the ant turns about, the cheetah's "
        "velocity is mirrored), so the return rewards re-adapting; -1: none",
    )
    tr.add_argument(
        "--clip-cost",
        type=non_negative_float,
        default=0.0,
        help="charge the fitness C per step of fully clipped actions (the share of action components "
        "outside [-1, 1]); the logged returns stay the task's (0: none)",
    )
    tr.add_argument(
        "--start-from",
        type=Path,
        default=None,
        metavar="RUN",
        help="start a new --out from RUN's last checkpoint (a fine-tune: only --fitness, --clip-cost "
        "and --switch-step may differ from RUN's settings); resume --out with the same command",
    )
    tr.add_argument(
        "--max-env-steps",
        type=step_count,
        default=None,
        help="stop once this many environment steps are spent (runs of equal budget)",
    )
    tr.set_defaults(func=_cmd_control_train)
    ev = control_sub.add_parser("eval", help="returns on targets (default: the 72-target sweep), float32 or FP16")
    ev.add_argument("--task", choices=TASKS, required=True)
    ev.add_argument("--controller", choices=CONTROLLERS, default="plastic")
    ev.add_argument("--policy", type=input_file, help="policy.npz (default: the shipped one of --task/--controller)")
    ev.add_argument(
        "--targets",
        type=finite_float,
        nargs="+",
        default=None,
        help="explicit targets: angles (rad), velocities (m/s) or x y z goals",
    )
    ev.add_argument("--episodes", type=positive, default=1, help="episodes per target")
    ev.add_argument(
        "--numerics",
        choices=["float32", "fp16"],
        default="float32",
        help="JAX float32 controller, or the bit-exact FP16 golden model",
    )
    ev.add_argument("--episode-length", type=positive, default=None, help="default: the training length")
    ev.add_argument(
        "--perturb",
        choices=["none", "leg", "injury", "switch"],
        default="none",
        help="leg failure, synapse injury, or a switch of the target (ant: the opposite direction; "
        "cheetah: the velocity mirrored in its range) at --perturb-step",
    )
    ev.add_argument("--perturb-step", type=int, default=None, help="default: mid-episode")
    ev.add_argument("--actuator", type=int, default=0, help="leg failure: the actuator held at 0")
    ev.add_argument("--injury-fraction", type=finite_float, default=0.5, help="injury: fraction of synapses cut")
    ev.add_argument(
        "--rtl",
        action="store_true",
        help="one episode on the Verilator RTL beside the golden model (--targets: one target, "
        "default the first training one; plastic only)",
    )
    ev.add_argument(
        "--hw",
        type=config_source,
        default=None,
        help="--rtl: the accelerator's configuration, a preset (board, two_stage, fast) or "
        "HardwareConfig JSON (default: board)",
    )
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--json", type=output_file, help="write the result here")
    ev.set_defaults(func=_cmd_control_eval)
    pl = control_sub.add_parser("plot", help="learning curves of run folders, or redraw a suite's figures")
    pl.add_argument(
        "--runs",
        nargs="+",
        help="`control train` run folders (learning curves into --out, the search's "
        "drift, rank and clip diagnostics beside it as OUT_search.png)",
    )
    pl.add_argument("--out", default="learning.png", type=output_file)
    pl.add_argument("--results", default="docs/results/control", help="a `control suite` folder to redraw")
    pl.set_defaults(func=_cmd_control_plot)
    ex = control_sub.add_parser(
        "export",
        help="the policy of a run folder's last checkpoint (a run still going or stopped), to evaluate or ship",
    )
    ex.add_argument("run", type=input_file, help="a `control train` run folder (checkpoint.npz, log.jsonl)")
    ex.add_argument(
        "--out", required=True, type=output_file, help="policy file (.npz); the run's log is copied beside it"
    )
    ex.set_defaults(func=_cmd_control_export)
    su = control_sub.add_parser(
        "suite",
        help="every task and controller: sweeps (float32, FP16), perturbations, learning curves, one ant RTL episode",
    )
    su.add_argument(
        "--out",
        default="docs/results/control",
        type=output_folder,
        help="results folder: JSON beside every figure, summary.json and summary.md (a suite of "
        "some tasks updates their rows and keeps the others')",
    )
    su.add_argument("--tasks", nargs="+", choices=TASKS, default=list(TASKS), help="default: all three")
    su.add_argument("--trained", default=None, help="folder of {task}_{controller}.npz (default: the shipped ones)")
    su.add_argument("--episodes", type=positive, default=2, help="float32 episodes per target")
    su.add_argument(
        "--rtl-steps",
        type=non_negative,
        default=100,
        help="control steps of the ant's episode on the Verilator RTL (0: none)",
    )
    su.set_defaults(func=_cmd_control_suite)
