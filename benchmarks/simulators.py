"""Cycles/s of the three co-simulation backends on the same FP16 unit and vectors.

    python benchmarks/simulators.py [--unit add] [--vectors 5000] [--json OUT]

Each backend streams the same random operand pairs through the same harness. The
rate is marginal, (N - n0) / (t(N) - t(n0)) with a short run of n0 = 50 vectors,
so one-off costs (Icarus compiling, MyHDL elaborating) are reported apart as
"setup". Verilator also runs 10 M vectors, where its rate is steady; its one-off
build is cached and not counted.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fireflyp.cosim.fp16_units import run
from fireflyp.provenance import write_result

SHORT = 50


def timed(op, a, b, backend):
    start = time.perf_counter()
    run(op, a, b, backend=backend)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--unit", default="add", choices=["add", "mul"])
    parser.add_argument("--vectors", type=int, default=5000)
    parser.add_argument("--json")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    a = rng.integers(0, 1 << 16, args.vectors, dtype=np.uint32).astype(np.uint16)
    b = rng.integers(0, 1 << 16, args.vectors, dtype=np.uint32).astype(np.uint16)
    run(args.unit, a[:SHORT], b[:SHORT], backend="verilator")  # build (or load) once
    results = {}
    print(f"unit fp16_{args.unit}, {args.vectors} vectors (one per cycle)")
    print(f"{'backend':<12}{'cycles/s':>14}{'setup s':>10}")
    for backend in ("myhdl", "icarus", "verilator"):
        t_short = timed(args.unit, a[:SHORT], b[:SHORT], backend)
        t_long = timed(args.unit, a, b, backend)
        rate = (args.vectors - SHORT) / max(t_long - t_short, 1e-9)
        setup = max(t_short - SHORT / rate, 0.0)
        results[backend] = {"cycles_per_s": rate, "setup_s": setup}
        print(f"{backend:<12}{rate:>14,.0f}{setup:>10.2f}")
    big = 10_000_000
    a = rng.integers(0, 1 << 16, big, dtype=np.uint32).astype(np.uint16)
    b = rng.integers(0, 1 << 16, big, dtype=np.uint32).astype(np.uint16)
    t = timed(args.unit, a, b, "verilator")
    results["verilator_10M"] = {"cycles_per_s": big / t}
    print(f"{'verilator':<12}{big / t:>14,.0f}{'':>10}   (10 M vectors)")
    slowest = results["myhdl"]["cycles_per_s"]
    print("speed-up over MyHDL: " + ", ".join(f"{k} {v['cycles_per_s'] / slowest:,.0f}x" for k, v in results.items()))
    if args.json:
        write_result(args.json, results)


if __name__ == "__main__":
    main()
