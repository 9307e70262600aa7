"""Latency of the accelerator: cycles per timestep, µs per control step, MNIST
frames/s, beside the paper and the lower bound (``fireflyp.cycles.lower_bound_cycles``:
the update of every plastic synapse, ``4·S / (P·pairs)`` cycles, or the serial forward
passes, whichever is longer); and the Verilator model's simulation speed.

    python benchmarks/latency.py [--hardware board|fast] [--steps 20] [--json docs/results/latency.json]

For each config, on the board default (``fireflyp.config.board_hardware()``: P = 8,
2 operator pairs, trace decay as a halving) or the fast configuration for a larger
Artix-7 (``HardwareConfig()``'s P = 16, 4 pairs), at 200 MHz:

* ``worst``: the cycle model with every input active (an upper bound), and the
  RTL's count for a step where every input of every layer really was active
  (all coefficients positive, all inputs 1.0: from the third step every hidden
  neuron spikes), so the worst case is measured, not only predicted;
* ``rtl``: the Verilator RTL's own cycle counter over ``--steps`` timesteps of
  random inputs (control: signed observation values, so every layer-1 input is
  active, and the LIF layer spikes as it does) with random coefficients, in the
  steady state where the last layer's update overlaps the next step (one SNN
  timestep per environment step); the model's prediction for the same activity
  is checked equal;
* MNIST: the shipped rule on test image 0, T = 4, cycles per image as counted by
  the device (the last update of an image is dropped by the next reset).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fireflyp import cycles
from fireflyp.config import HardwareConfig, NetworkConfig, board_hardware
from fireflyp.cosim.accelerator import Accelerator
from fireflyp.cosim.accelerator_check import random_inputs
from fireflyp.golden import Golden, random_coeffs
from fireflyp.provenance import write_result

PAPER_CONTROL_US, PAPER_FPS = 8.0, 32.0
# the shipped controllers' tasks: their nets are the policy files' (observation + target
# encoding, 128 LIF, one output per actuator, a dense input list)
CONTROL = {"ant": "ant_dir", "halfcheetah": "halfcheetah_vel"}


def shipped_net(task: str) -> NetworkConfig:
    from fireflyp.workloads.control.policy_file import load_policy, shipped_policy

    return load_policy(shipped_policy(task, "plastic")).net


def fully_active_step(net: NetworkConfig, hw: HardwareConfig, steps: int = 4) -> dict:
    """The RTL's cycles on the first step in which every layer's every input is non-zero."""
    coeffs = [
        {name: np.full(net.layer_shape(l), 0.25, np.float16) for name in ("alpha", "beta", "gamma", "delta")}
        for l in range(net.n_layers)
    ]
    x = np.ones((1, net.sizes[0]), np.float16)
    golden = Golden(net, coeffs)
    with Accelerator(net, coeffs, hw, "verilator") as acc:
        acc.reset()
        previous = 0
        for t in range(steps):
            acc.step(x)
            golden.step(x)
            spent, previous = acc.cycles - previous, acc.cycles
            if t > 0 and [int(a[0]) for a in golden.active_inputs] == list(net.sizes[:-1]):
                return {"step": t, "rtl_cycles": spent, "model_cycles": cycles.timestep_cycles(net, hw)}
    raise RuntimeError(f"{net.sizes}: no fully active step within {steps} steps")


def control_config(name: str, net: NetworkConfig, hw: HardwareConfig, steps: int, seed: int = 0) -> dict:
    sizes = list(net.sizes)
    rng = np.random.default_rng(seed)
    coeffs = random_coeffs(net, rng)
    xs = random_inputs(rng, steps, sizes[0], "values")
    golden = Golden(net, coeffs)
    with Accelerator(net, coeffs, hw, "verilator") as acc:
        acc.reset()
        start, counts, predicted = time.perf_counter(), [], []
        for t, x in enumerate(xs):
            acc.step(x[None])
            golden.step(x[None])
            counts.append(acc.cycles)
            predicted.append(cycles.timestep_cycles(net, hw, [int(a[0]) for a in golden.active_inputs], first=t == 0))
        wall = time.perf_counter() - start
        simulated = acc._link.cycles_run
    per_step = np.diff([0, *counts])
    steady = per_step[1:]
    worst = cycles.timestep_cycles(net, hw)
    full = fully_active_step(net, hw)
    bound = cycles.lower_bound_cycles(net, hw)
    return {
        "config": name,
        "sizes": sizes,
        "worst_cycles_per_step": worst,
        "worst_us": cycles.microseconds(worst, hw),
        "worst_rtl_cycles": full["rtl_cycles"],
        "worst_equals_rtl": full["rtl_cycles"] == worst,
        "worst_isolated_step_cycles": cycles.control_step_cycles(net, hw),
        "rtl_cycles_per_step_mean": float(steady.mean()),
        "rtl_cycles_per_step_max": int(steady.max()),
        "rtl_us_per_step_mean": cycles.microseconds(float(steady.mean()), hw),
        "rtl_equals_model": bool(np.array_equal(per_step, predicted)),
        "lower_bound_cycles": bound,
        "worst_over_bound": worst / bound,
        "rtl_over_bound": float(steady.mean()) / bound,
        "paper_us": PAPER_CONTROL_US,
        "verilator_cycles_per_s": simulated / wall,
        "device_cycles_per_s": counts[-1] / wall,
    }


def mnist_config(hw: HardwareConfig) -> dict:
    from fireflyp.workloads.mnist.evaluate import evaluate

    start = time.perf_counter()
    result = evaluate(backend="verilator", limit=1, hw=hw, progress=False)
    net = NetworkConfig(sizes=[784, 1024, 10], neurons=["lif", "linear"])
    worst = cycles.timestep_cycles(net, hw)
    return {
        "config": "mnist",
        "sizes": [784, 1024, 10],
        "timesteps": result.timesteps,
        "rtl_cycles_per_image": result.cycles_per_image,
        "rtl_fps": result.fps,
        "rtl_equals_model": result.model_cycles_match,
        "worst_cycles_per_step": worst,
        "lower_bound_cycles": cycles.lower_bound_cycles(net, hw),
        "rtl_over_bound": result.cycles_per_image / result.timesteps / cycles.lower_bound_cycles(net, hw),
        "paper_fps": PAPER_FPS,
        "wall_s_incl_build": time.perf_counter() - start,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--no-mnist", action="store_true")
    parser.add_argument(
        "--hardware",
        choices=("board", "fast"),
        default="board",
        help="board: board_hardware(), what the Cmod A7-35T holds; fast: HardwareConfig(), P = 16",
    )
    parser.add_argument("--json")
    args = parser.parse_args()
    hw = board_hardware() if args.hardware == "board" else HardwareConfig(clock_mhz=200)
    rows = [control_config(name, shipped_net(task), hw, args.steps) for name, task in CONTROL.items()]
    print(
        f"P = {hw.lanes}, {hw.plasticity_pairs} pairs, {hw.clock_mhz:g} MHz; RTL = Verilator model's cycle counter, "
        "steady state"
    )
    print(
        f"{'config':<12}{'worst cyc':>10}{'worst µs':>9}{'RTL cyc':>9}{'RTL µs':>8}{'bound':>7}"
        f"{'RTL/bound':>10}{'paper µs':>9}{'model==RTL':>11}{'sim cyc/s':>11}"
    )
    for r in rows:
        print(
            f"{r['config']:<12}{r['worst_cycles_per_step']:>10}{r['worst_us']:>9.2f}"
            f"{r['rtl_cycles_per_step_mean']:>9.0f}{r['rtl_us_per_step_mean']:>8.2f}{r['lower_bound_cycles']:>7}"
            f"{r['rtl_over_bound']:>10.2f}{r['paper_us']:>9.1f}{str(r['rtl_equals_model']):>11}"
            f"{r['verilator_cycles_per_s']:>11.3g}"
        )
    if not args.no_mnist:
        m = mnist_config(hw)
        rows.append(m)
        print(
            f"mnist T={m['timesteps']}: {m['rtl_cycles_per_image']:,.0f} cycles/image = {m['rtl_fps']:,.0f} frames/s "
            f"(paper {PAPER_FPS:g}); {m['rtl_over_bound']:.2f}x the bound per timestep; "
            f"model == RTL: {m['rtl_equals_model']}"
        )
    if args.json:
        write_result(args.json, {"lanes": hw.lanes, "clock_mhz": hw.clock_mhz, "hardware": hw.to_dict(), "rows": rows})
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
