"""Simulated cycles per second of the whole accelerator on each installed Verilator.

    taskset -c 0 python benchmarks/sim_speed.py [--steps 400] [--verilators wheel system]
                                                [--nets ant mnist] [--configs board p16_pairs4 two_stage]
                                                [--repeats N] [--json OUT]

For the ant (``fireflyp.config.ant_net``) and MNIST (784-1024-10) nets, on the board default and on
P = 16 with four operator pairs (the fast configuration), in one process so the
configurations share the machine's state: the model is built or loaded first
(not timed), then ``--steps`` timesteps of random signed inputs with random
coefficients run through the host port, state read only at the end. The rate is
the device's cycle counter over the wall time of those steps, host transfers
included (they are part of what a co-simulation costs). Run it pinned to one core.

Every configuration runs on each Verilator in turn (Debian's 5.006 and the 5.48 that
PyPI's wheel ships, the baseline beside the candidate in one run), each building into a
fresh cache so the build time is a cold one. ``--repeats N`` runs N more rounds of every
configuration in turn (A B A B …, the models loaded from the round before's builds) and
records each round's rate and their median: one run of a few seconds is noisy here.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from fireflyp.config import HardwareConfig, NetworkConfig, ant_net, board_hardware, two_stage_hardware
from fireflyp.cosim.accelerator import Accelerator
from fireflyp.cosim.accelerator_check import random_inputs
from fireflyp.golden import random_coeffs
from fireflyp.provenance import write_result
from fireflyp.tools import VERILATOR_CHOICES, verilator

NETS = {"ant": ant_net(), "mnist": NetworkConfig(sizes=[784, 1024, 10], neurons=["lif", "linear"])}
CONFIGS = {
    "board": board_hardware(),
    "p16_pairs4": HardwareConfig(lanes=16, trace_halving=True),
    "two_stage": two_stage_hardware(),
}  # the first board default, before the timing rework (docs/timing.md)


def rate(net: NetworkConfig, hw: HardwareConfig, steps: int) -> dict:
    rng = np.random.default_rng(0)
    coeffs = random_coeffs(net, rng)
    xs = random_inputs(rng, steps, net.sizes[0], "values")
    start = time.perf_counter()
    with Accelerator(net, coeffs, hw, "verilator") as acc:
        build_s = time.perf_counter() - start  # conversion + cold Verilator/g++ build + load
        acc.reset()
        acc.step(xs[0][None])  # warm: first transfer of every memory path
        before, start = acc.cycles, time.perf_counter()
        for x in xs[1:]:
            acc.step(x[None])
        wall, simulated = time.perf_counter() - start, acc.cycles - before
    return {
        "steps": steps - 1,
        "cycles": simulated,
        "wall_s": wall,
        "cycles_per_s": simulated / wall,
        "build_s": build_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--mnist-steps", type=int, default=3)
    parser.add_argument("--json")
    parser.add_argument("--verilators", nargs="+", choices=VERILATOR_CHOICES, default=list(VERILATOR_CHOICES))
    parser.add_argument("--nets", nargs="+", choices=list(NETS), default=list(NETS))
    parser.add_argument("--configs", nargs="+", choices=list(CONFIGS), default=list(CONFIGS))
    parser.add_argument("--repeats", type=int, default=0, help="more rounds of every configuration, in turn")
    args = parser.parse_args()
    results = {}
    for choice in args.verilators:
        tool = verilator(choice)
        if tool is None:
            parser.error(f"the {choice} Verilator is not installed")
        os.environ["FIREFLYP_VERILATOR"] = choice
        runs = results.setdefault(choice, {"version": tool.version().splitlines()[0]})
        with tempfile.TemporaryDirectory(prefix="fireflyp-sim-speed-") as cache:
            os.environ["FIREFLYP_CACHE"] = cache  # cold builds, and nothing left behind
            for net_name in args.nets:
                net = NETS[net_name]
                steps = args.steps if net_name == "ant" else args.mnist_steps + 1
                for hw_name in args.configs:
                    hw = CONFIGS[hw_name]
                    r = runs.setdefault(net_name, {})[hw_name] = {**rate(net, hw, steps), "hardware": hw.to_dict()}
                    print(
                        f"{choice:<7}{net_name:<6}{hw_name:<12}{r['cycles_per_s']:>12,.0f} cycles/s  "
                        f"({r['cycles']:,} cycles in {r['wall_s']:.2f} s; built in {r['build_s']:.0f} s)",
                        flush=True,
                    )
                for _ in range(args.repeats):  # the configurations in turn, builds cached
                    for hw_name in args.configs:
                        again = rate(net, CONFIGS[hw_name], steps)["cycles_per_s"]
                        runs[net_name][hw_name].setdefault("repeats_cycles_per_s", []).append(again)
                for hw_name in args.configs if args.repeats else ():
                    r = runs[net_name][hw_name]
                    r["median_cycles_per_s"] = float(np.median([r["cycles_per_s"], *r["repeats_cycles_per_s"]]))
                    print(f"{choice:<7}{net_name:<6}{hw_name:<12}{r['median_cycles_per_s']:>12,.0f} cycles/s, median")
    if args.json:
        write_result(args.json, results)


if __name__ == "__main__":
    main()
