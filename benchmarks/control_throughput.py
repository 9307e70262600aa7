"""Environment steps per second of PGPE training on this machine: how to use both cores.

Runs ``fireflyp control train`` for a few generations in three ways, one after the
other, and reads each generation's wall time from the run's log (the first
generations, which compile, are left out):

* ``default``: one process, XLA's own CPU threading (what ``make control-train`` did);
* ``one_core``: one process pinned to core 0 with single-threaded XLA;
* ``two_runs``: two such processes at once, one per core (what ``make control-campaign`` does);
* ``two_devices``: one process whose candidates are sharded over two XLA host devices
  (``--devices 2``, ``XLA_FLAGS=--xla_force_host_platform_device_count=2``, single-threaded
  XLA): one run on both cores, the way a GPU node's devices would share it (docs/scaling.md).

Simulated steps = (population + 1) × 8 targets × episode length per generation, the
work the scan does; live steps stop at an ant's termination (the budget the logs count).

    python benchmarks/control_throughput.py --task ant_dir --generations 12 --json docs/results/control_throughput.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

SINGLE_THREAD = "--xla_cpu_multi_thread_eigen=false"  # an XLA flag only: a bare word ends XLA's flag parsing
WARMUP = 3  # generations left out: compilation and the first cache writes


def _command(task, controller, generations, population, episode_length, out, devices=1):
    return [
        str(Path(sys.executable).with_name("fireflyp")),
        "control",
        "train",
        "--task",
        task,
        "--controller",
        controller,
        "--generations",
        str(generations),
        "--population",
        str(population),
        "--episode-length",
        str(episode_length),
        "--rank-check-every",
        "0",
        "--devices",
        str(devices),
        "--out",
        str(out),
    ]


def _launch(command, core=None, devices=1):
    env = dict(os.environ)
    if core is not None:
        env["XLA_FLAGS"] = SINGLE_THREAD
        command = ["taskset", "-c", str(core), *command]
    if devices > 1:
        env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices} {SINGLE_THREAD}"
    return subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _rates(log: Path, simulated_per_generation: int) -> dict:
    rows = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    if len(rows) <= WARMUP + 1:
        raise ValueError(f"{log}: {len(rows)} generations; need more than {WARMUP + 1} to time")
    seconds = np.diff([r["seconds"] for r in rows])[WARMUP:]
    live = np.diff([r["env_steps"] for r in rows])[WARMUP:]
    return {
        "seconds_per_generation": float(np.median(seconds)),
        "simulated_steps_per_s": simulated_per_generation / float(np.median(seconds)),
        "live_steps_per_s": float(live.sum() / seconds.sum()),
        "generations_timed": len(seconds),
    }


def measure(task, controller, generations, population, episode_length) -> dict:
    simulated = (population + 1) * 8 * episode_length
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for mode, cores, devices in (
            ("default", [None], 1),
            ("one_core", [0], 1),
            ("two_runs", [0, 1], 1),
            ("two_devices", [None], 2),
        ):
            runs = [Path(tmp) / f"{mode}_{i}" for i in range(len(cores))]
            procs = [
                _launch(
                    _command(task, controller, generations, population, episode_length, run, devices), core, devices
                )
                for run, core in zip(runs, cores)
            ]
            for proc in procs:
                if proc.wait():
                    raise RuntimeError(f"{mode}: `fireflyp control train` exited with {proc.returncode}")
            per_run = [_rates(run / "log.jsonl", simulated) for run in runs]
            results[mode] = {
                "runs": per_run,
                "simulated_steps_per_s": sum(r["simulated_steps_per_s"] for r in per_run),
                "live_steps_per_s": sum(r["live_steps_per_s"] for r in per_run),
            }
            print(
                f"{mode:9s} {results[mode]['simulated_steps_per_s']:8.0f} simulated steps/s "
                f"({results[mode]['live_steps_per_s']:.0f} live)",
                flush=True,
            )
    base = results["default"]["simulated_steps_per_s"]
    for mode in results:
        results[mode]["speedup_vs_default"] = results[mode]["simulated_steps_per_s"] / base
    return dict(
        task=task,
        controller=controller,
        population=population,
        episode_length=episode_length,
        generations=generations,
        warmup_generations=WARMUP,
        cores=os.cpu_count(),
        modes=results,
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="ant_dir")
    parser.add_argument("--controller", default="plastic")
    parser.add_argument("--generations", type=int, default=12)
    parser.add_argument("--population", type=int, default=32)
    parser.add_argument("--episode-length", type=int, default=200)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    result = measure(args.task, args.controller, args.generations, args.population, args.episode_length)
    if args.json:
        from fireflyp.provenance import write_result

        write_result(args.json, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
