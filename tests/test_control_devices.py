"""The control training with its candidates sharded over two XLA host devices gives the
one-device run's numbers (slow tier: a fresh process, since the device count is fixed
when JAX starts)."""

import json
import os
import subprocess
import sys

import pytest

SCRIPT = """
import json, sys
from fireflyp.workloads.control.train import TrainConfig, train
import numpy as np
config = TrainConfig(task="halfcheetah_vel", controller="plastic", population=6, episode_length=6, seed=5,
                     generations=2, devices=int(sys.argv[2]), rank_check_every=1)
policy = train(sys.argv[1], config, progress=False)
lines = [json.loads(line) for line in open(sys.argv[1] + "/log.jsonl")]
print(json.dumps({"theta": policy.theta.tolist(), "norm": policy.norm.total.tolist(),
                  "fitness": [[l["fitness_mean"], l["fitness_max"]] for l in lines],
                  "sigma": [l["sigma_mean"] for l in lines], "rho": [l["rank_rho"] for l in lines]}))
"""


def _run(folder, devices: int) -> dict:
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(folder), str(devices)], env=env, capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_two_host_devices_give_the_one_device_numbers(tmp_path):
    import numpy as np

    one, two = _run(tmp_path / "one", 1), _run(tmp_path / "two", 2)
    # each candidate's episodes are the same computation: fitness, σ, the mean exactly
    assert one["fitness"] == two["fitness"] and one["sigma"] == two["sigma"] and one["rho"] == two["rho"]
    np.testing.assert_array_equal(one["theta"], two["theta"])
    # the observation moments are sums over candidates, reduced across devices: float32 rounding
    np.testing.assert_allclose(one["norm"], two["norm"], rtol=1e-6)
