"""Golden-model throughput, beside a naive per-operation numpy.float16 implementation.

    python benchmarks/golden.py [--repeats N] [--naive-rows R] [--json OUT]

Prints MNIST 784-1024-10 timesteps/s of the numpy golden model and of its torch
engine (TorchGolden, bit-identical) and synapse updates/s (synapses x timesteps per
second, whole timestep: psum, neurons, traces and plasticity) at batch 1 and 32, plus
the plasticity update alone (real test digits as input, random coefficients), and the same
work done the naive way: Python loops over numpy.float16 scalars, one numpy call
per operation. The naive timestep is run on the first ``R`` output neurons of each
layer (all of them with ``--naive-rows 0``) and scaled to the full layer, which is
exact for this loop since every output neuron costs the same.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fireflyp.app.demo import MNIST_NET, demo_coeffs
from fireflyp.workloads.mnist import pixels_fp16
from fireflyp.golden import F16, Golden, plasticity_update
from fireflyp.workloads.mnist import mnist_arrays
from fireflyp.provenance import write_result


def best_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def naive_layer(w, a, pre, v, trace, c, lif, lam, rows):
    """One layer of one timestep, one numpy.float16 scalar operation at a time."""
    n_in = len(a)
    half, v_th, zero, one = F16(0.5), F16(0.5), F16(0), F16(1)
    for i in range(rows):
        acc = zero
        for j in range(n_in):
            if a[j] != 0:
                acc = acc + w[i, j] * a[j]
        if lif:
            v[i] = (v[i] + acc) * half
            out = one if v[i] >= v_th else zero
            if out:
                v[i] = zero
        else:
            out = acc
        trace[i] = lam * trace[i] + out
        post = trace[i]
        for j in range(n_in):
            p = pre[j] * post
            w[i, j] = w[i, j] + (
                (c["alpha"][i, j] * p + c["beta"][i, j] * pre[j]) + (c["gamma"][i, j] * post + c["delta"][i, j])
            )


def naive_timestep_seconds(coeffs, x, rows: int) -> tuple[float, int]:
    """Seconds for one naive MNIST timestep at batch 1 (scaled from ``rows`` per layer)."""
    lam = F16(MNIST_NET.lam)
    pre = lam * np.zeros(784, F16) + x
    spent = 0.0
    a = x
    for l, lif in enumerate((True, False)):
        n_out, n_in = MNIST_NET.layer_shape(l)
        r = n_out if rows <= 0 else min(rows, n_out)
        w = np.zeros((n_out, n_in), F16)
        v, trace = np.zeros(n_out, F16), np.zeros(n_out, F16)
        start = time.perf_counter()
        naive_layer(w, a, pre, v, trace, coeffs[l], lif, lam, r)
        spent += (time.perf_counter() - start) * n_out / r
        a = (np.random.default_rng(l).uniform(size=n_out) < 0.2).astype(F16)  # layer-2 events
        pre = trace
    return spent, rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--naive-rows", type=int, default=16, help="output neurons per layer timed naively (0: all)")
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args()

    images, _ = mnist_arrays(train=False)
    coeffs = demo_coeffs(MNIST_NET, seed=0)
    synapses = MNIST_NET.synapses
    results = {"synapses_per_timestep": synapses}
    print(f"MNIST {'-'.join(map(str, MNIST_NET.sizes))}: {synapses:,} synapses per timestep")
    print(f"{'implementation':<34}{'batch':>6}{'timesteps/s':>14}{'synapse updates/s':>20}{'plasticity alone':>20}")

    from fireflyp.golden_torch import TorchGolden

    for batch in (1, 32):
        x = pixels_fp16(images[:batch])
        fast = TorchGolden(MNIST_NET, coeffs)
        fast.reset(batch=batch)
        fast.step(x)
        fast_s = best_time(lambda: fast.step(x), args.repeats)
        results[f"torch_golden_batch{batch}"] = {
            "timesteps_per_s": batch / fast_s,
            "synapse_updates_per_s": synapses * batch / fast_s,
        }
        print(f"{'TorchGolden (same bits)':<34}{batch:>6}{batch / fast_s:>14.2f}{synapses * batch / fast_s:>20.3e}")
        golden = Golden(MNIST_NET, coeffs)
        golden.reset(batch=batch)
        golden.step(x)  # warm up: weights become non-zero as in a real run
        step_s = best_time(lambda: golden.step(x), args.repeats)
        w, pre, post = golden.weights[0], golden.traces[0], golden.traces[1]
        upd_s = best_time(lambda: plasticity_update(w, pre, post, coeffs[0], None), args.repeats)
        layer1 = w[0].size * batch
        results[f"golden_batch{batch}"] = {
            "timesteps_per_s": batch / step_s,
            "synapse_updates_per_s": synapses * batch / step_s,
            "plasticity_only_updates_per_s": layer1 / upd_s,
        }
        print(
            f"{'Golden (vectorised numpy.float16)':<34}{batch:>6}{batch / step_s:>14.2f}"
            f"{synapses * batch / step_s:>20.3e}{layer1 / upd_s:>20.3e}"
        )

    naive_s, rows = naive_timestep_seconds(coeffs, pixels_fp16(images[:1])[0], args.naive_rows)
    results["naive_batch1"] = {
        "timesteps_per_s": 1 / naive_s,
        "synapse_updates_per_s": synapses / naive_s,
        "rows_timed_per_layer": rows,
    }
    print(
        f"{'naive per-op numpy.float16':<34}{1:>6}{1 / naive_s:>14.4f}{synapses / naive_s:>20.3e}"
        f"   (timed on {rows or 'all'} rows per layer, scaled)"
    )
    speedup = results["golden_batch1"]["timesteps_per_s"] * naive_s
    print(f"Golden vs naive at batch 1: {speedup:,.0f}x")
    results["speedup_batch1"] = speedup
    if args.json:
        write_result(args.json, results)


if __name__ == "__main__":
    main()
