"""The control training with its candidates sharded over two XLA host devices, or over two
cooperating processes (jax.distributed, one device each), gives the one-device run's
numbers (slow tier: fresh processes, since the device count is fixed when JAX starts)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = """
import json, sys
if len(sys.argv) > 3:   # coordinator, processes, this process's id
    from fireflyp.workloads.control.rollout import join_processes
    join_processes(sys.argv[3], int(sys.argv[4]), int(sys.argv[5]))
from fireflyp.workloads.control.train import TrainConfig, train
import numpy as np
config = TrainConfig(task="halfcheetah_vel", controller="plastic", population=6, episode_length=6, seed=5,
                     generations=2, devices=int(sys.argv[2]), rank_check_every=1)
policy = train(sys.argv[1], config, progress=False)
out = {"theta": policy.theta.tolist(), "norm": policy.norm.total.tolist()}
if len(sys.argv) <= 3 or sys.argv[5] == "0":   # the log: the folder's writer's (process 0 under jax.distributed)
    lines = [json.loads(line) for line in open(sys.argv[1] + "/log.jsonl")]
    out.update(fitness=[[l["fitness_mean"], l["fitness_max"]] for l in lines], sigma=[l["sigma_mean"] for l in lines],
               rho=[l["rank_rho"] for l in lines])
print(json.dumps(out))
"""


def _run(folder, devices: int) -> dict:
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(folder), str(devices)], env=env, capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def _run_two_processes(folder) -> dict:
    """Two processes on this host, one XLA device each, joined by jax.distributed."""
    import socket

    with socket.socket() as probe:  # a free port for the coordinator
        probe.bind(("127.0.0.1", 0))
        coordinator = f"127.0.0.1:{probe.getsockname()[1]}"
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=1"}
    # each process's output to files: read one pipe at a time, the other process could fill
    # its pipe, stall, and miss JAX's shutdown barrier
    logs = Path(folder).parent / f"{Path(folder).name}-logs"
    logs.mkdir()
    runs = []
    for rank in (0, 1):
        with open(logs / f"{rank}.out", "w") as out, open(logs / f"{rank}.err", "w") as err:
            command = [sys.executable, "-c", SCRIPT, str(folder), "2", coordinator, "2", str(rank)]
            runs.append(subprocess.Popen(command, env=env, stdout=out, stderr=err))
    for rank, run in enumerate(runs):
        run.wait(timeout=900)
        assert run.returncode == 0, (logs / f"{rank}.err").read_text()[-3000:]
    first, second = (json.loads((logs / f"{rank}.out").read_text().strip().splitlines()[-1]) for rank in (0, 1))
    assert {k: first[k] for k in second} == second  # every process took the same steps to the same mean
    assert (Path(folder) / "log.jsonl").read_text().count("\n") == 2  # one writer: two generations, two lines
    return first


@pytest.mark.slow
def test_two_host_devices_give_the_one_device_numbers(tmp_path):
    import numpy as np

    one, two = _run(tmp_path / "one", 1), _run(tmp_path / "two", 2)
    # each candidate's episodes are the same computation: fitness, σ, the mean exactly
    assert one["fitness"] == two["fitness"] and one["sigma"] == two["sigma"] and one["rho"] == two["rho"]
    np.testing.assert_array_equal(one["theta"], two["theta"])
    # the observation moments are sums over candidates, reduced across devices: float32 rounding
    np.testing.assert_allclose(one["norm"], two["norm"], rtol=1e-6)


@pytest.mark.slow
def test_two_processes_give_the_one_device_numbers(tmp_path):
    """jax.distributed: the candidates split over two processes' devices, the results gathered
    back to each: the same numbers as the two-device and one-device runs."""
    import numpy as np

    one, two = _run(tmp_path / "one", 1), _run_two_processes(tmp_path / "two")
    assert one["fitness"] == two["fitness"] and one["sigma"] == two["sigma"] and one["rho"] == two["rho"]
    np.testing.assert_array_equal(one["theta"], two["theta"])
    np.testing.assert_allclose(one["norm"], two["norm"], rtol=1e-6)
