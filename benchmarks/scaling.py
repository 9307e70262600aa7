"""Wall time of the same MNIST RTL slice on one worker and on two, through the local
process pool and through Ray tasks, in one run (docs/scaling.md).

    python benchmarks/scaling.py [--images 8] [--shard 2] [--json docs/results/scaling.json]

Each way evaluates images 0 .. images-1 of the test set on the board default's Verilator
model, in shards of ``--shard`` images (so two workers have work to share), with the
model built beforehand (not timed: every worker loads it from the cache). The records of
every way must equal the first's (predictions, cycles, states checked); the speedups are
over the one-worker process pool. Run it with both cores free.
"""

from __future__ import annotations

import argparse
import time

from fireflyp.config import board_hardware
from fireflyp.provenance import write_result
from fireflyp.workloads.mnist import evaluate

WAYS = (("process", 1), ("process", 2), ("ray", 2))


def measure(images: int, shard: int) -> dict:
    evaluate.SHARD_IMAGES = shard
    hw = board_hardware()
    evaluate.evaluate(backend="verilator", limit=1, hw=hw, progress=False)  # builds the model (not timed)
    rows, first = [], None
    for executor, workers in WAYS:
        began = time.perf_counter()
        result = evaluate.evaluate(
            backend="verilator",
            limit=images,
            hw=hw,
            progress=False,
            workers=workers,
            executor=executor,
            state_every=images,
        )
        wall = time.perf_counter() - began
        summary = (result.predictions, result.cycles_per_image, result.states_checked, result.state_mismatches)
        first = first or summary
        if summary != first:
            raise AssertionError(f"{executor} x {workers}: the records differ from {WAYS[0]}'s")
        rows.append(
            {
                "executor": executor,
                "workers": workers,
                "wall_s": round(wall, 2),
                "worker_seconds": result.shard_runs["worker_seconds"],
            }
        )
        print(
            f"{executor:8s} x {workers}: {wall:6.1f} s wall, {result.shard_runs['worker_seconds']:.1f} worker-seconds",
            flush=True,
        )
    base = rows[0]["wall_s"]
    for row in rows:
        row["speedup"] = round(base / row["wall_s"], 2)
    return {"images": images, "shard_images": shard, "hardware": hw.to_dict(), "ways": rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", type=int, default=8)
    parser.add_argument("--shard", type=int, default=2)
    parser.add_argument("--json")
    args = parser.parse_args()
    result = measure(args.images, args.shard)
    if args.json:
        write_result(args.json, result)


if __name__ == "__main__":
    main()
