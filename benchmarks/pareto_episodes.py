"""The shipped ant rule's episode on the Verilator RTL for every configuration of
the Pareto grid (docs/resources.md), each shape at the board default's latencies and
registers (``fireflyp.config.board_shape``): cycles per control step and the cycle of
the RUN's answer as the device counts them, checked bit-identical to the FP16 golden
model and equal to the cycle model.

    python benchmarks/pareto_episodes.py [--lanes 4 8 16] [--pairs 1 2 4] [--json OUT]
                                         [--workers N] [--executor process|ray] [--ray-address ADDR]

Each configuration is one task (``fireflyp.executors``): a local process pool by default,
or Ray tasks on a cluster (``--executor ray``; the ``[cluster]`` extra), each worker
building its own Verilator model. The rows come back in the grid's order whichever ran
them, with the host each ran on.
"""

from __future__ import annotations

import argparse
import socket

from fireflyp.config import board_shape
from fireflyp.executors import EXECUTORS, unordered
from fireflyp.provenance import write_result
from fireflyp.workloads.control.evaluate import rtl_episode

POLICY = "workloads/control/trained/ant_dir_plastic.npz"
FIELDS = (
    "bit_identical",
    "cycles_equal_model",
    "cycles_per_step_mean",
    "cycles_per_step_max",
    "us_per_step_mean",
    "answer_cycles_mean",
    "answers_equal_model",
    "steps",
    "wall_s",
)


def episode(config: tuple[int, int]) -> dict:
    """One grid point's RTL episode (a task: module level, one picklable argument)."""
    lanes, pairs = config
    hw = board_shape(lanes, pairs)
    r = rtl_episode(POLICY, hw=hw, progress=False)
    return {
        "lanes": lanes,
        "plasticity_pairs": pairs,
        "hardware": hw.to_dict(),
        **{k: getattr(r, k) for k in FIELDS},
        "host": socket.gethostname(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--lanes", type=int, nargs="+", default=[4, 8, 16])
    parser.add_argument("--pairs", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--json")
    parser.add_argument("--workers", type=int, default=1, help="configurations at once (one per core)")
    parser.add_argument("--executor", choices=EXECUTORS, default="process")
    parser.add_argument("--ray-address", default=None, help="--executor ray: the cluster (default $RAY_ADDRESS)")
    args = parser.parse_args()
    grid = [(lanes, pairs) for lanes in args.lanes for pairs in args.pairs]
    done = {}
    for config, row in unordered(episode, grid, workers=args.workers, executor=args.executor, address=args.ray_address):
        done[config] = row
        print(
            f"P={row['lanes']:<3} pairs={row['plasticity_pairs']}: {row['cycles_per_step_mean']:.0f} cycles per "
            f"step, answered after {row['answer_cycles_mean']:.0f}, bit-identical {row['bit_identical']}, = model "
            f"{row['cycles_equal_model'] and row['answers_equal_model']} ({row['host']}, {row['wall_s']:.0f} s)",
            flush=True,
        )
    rows = [done[config] for config in grid]
    if args.json:
        write_result(args.json, {"policy": POLICY, "executor": args.executor, "configs": rows})


if __name__ == "__main__":
    main()
