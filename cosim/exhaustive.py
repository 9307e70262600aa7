"""All 2^32 operand pairs of an FP16 unit on Verilator, against numpy.float16.

    python -m fireflyp.cosim.exhaustive [--ops add add_dsp mul] [--latency add=6 mul=7] [--workers 2]
                                        [--state FILE] [--json FILE]

The pairs are split into 65 536 blocks (one per value of ``a``, all ``b``); workers
take blocks in batches, and every finished batch is recorded in a JSON state file,
so a killed run resumes where it stopped. Progress shows blocks per op. The result
(mismatch count, first mismatches, wall time summed over resumed runs) is written
to the state file and printed at the end; ``--json`` also writes it, with its
provenance, where it is kept (``make verify-fp16-exhaustive``: docs/results/).

The checkpoint belongs to one design: its ``design_key`` hashes the sources that
define the units and how they are simulated (:data:`DESIGN_SOURCES`) with the
Verilator and numpy versions. A checkpoint with another key (a source edited, even
a comment, or another simulator) is discarded and the run starts over, so "0
mismatches, complete" always speaks of the code that is there now. ``--latency`` checks
the units with pipeline registers placed for that latency (default: each unit's own,
:data:`fireflyp.cosim.fp16_units.DEFAULT_LATENCY`); the latencies are part of the key
and of the default state file's name.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import time
from pathlib import Path

import numpy as np

from fireflyp.paths import cache_dir

# what decides the result: the units' RTL, the harness around them, the Verilator
# build and its shim, the reference, the bitwise comparison and this checker
DESIGN_SOURCES = (
    "hdl/fp16.py",
    "hdl/units.py",
    "hdl/design.py",
    "cosim/backends.py",
    "cosim/templates/verilator_shim.cpp.in",
    "cosim/fp16_units.py",
    "fireflyp/golden.py",
    "cosim/exhaustive.py",
)

BLOCK = 1 << 16  # one value of a, every b
BATCH = 256  # blocks per task: 2^24 pairs
TASKS = (1 << 16) // BATCH


def _check_batch(args):
    op, latency, task = args
    from .fp16_units import mismatches, reference, run

    b = np.arange(BLOCK, dtype=np.uint32).astype(np.uint16)
    a_values = np.arange(task * BATCH, (task + 1) * BATCH, dtype=np.uint32).astype(np.uint16)
    a = np.repeat(a_values, BLOCK)
    bb = np.tile(b, BATCH)
    bad = mismatches(reference(op, a, bb), run(op, a, bb, backend="verilator", latency=latency), op)
    first = [(int(a[i]), int(bb[i])) for i in bad[:5]]
    return op, task, int(len(bad)), first


def _source_file(relative: str) -> Path:
    """``hdl/fp16.py`` beside ``cosim/`` in a checkout, or in the installed ``fireflyp/``: same layout
    (where the package itself, ``fireflyp/golden.py``, is the folder above ``cosim/``)."""
    root = Path(__file__).resolve().parent.parent
    path = root / relative
    if not path.exists() and relative.startswith("fireflyp/"):
        path = root / relative.removeprefix("fireflyp/")
    return path


# the units checked: the adder in LUTs, the adder on a DSP48E1 (checked at the adder's
# latency: HardwareConfig.add_on_dsp builds it in the adder's place), the multiplier
OPS = ("add", "add_dsp", "mul")
LATENCY_OF = {"add": "add", "add_dsp": "add", "mul": "mul"}  # which --latency a unit takes


def latencies(given: dict | None = None) -> dict:
    """Each unit's pipeline latency: ``given``'s, else the unit's default."""
    from .fp16_units import DEFAULT_LATENCY

    return {op: int((given or {}).get(op, DEFAULT_LATENCY[op])) for op in ("add", "mul")}


def default_state_path(chosen: dict) -> Path:
    """The checkpoint's file in the cache: one per set of latencies (none named at the defaults)."""
    suffix = "" if chosen == latencies() else "-" + "-".join(f"{op}{chosen[op]}" for op in sorted(chosen))
    return cache_dir() / f"fp16-exhaustive{suffix}.json"


def design_key(latency: dict | None = None) -> dict:
    """The hash that ties a checkpoint to the sources, simulator and latencies it checked.
    At the units' default latencies the key is the sources' and versions' alone."""
    from fireflyp.tools import tool_version

    digest = hashlib.sha256()
    for relative in DESIGN_SOURCES:
        digest.update(relative.encode() + b"\0" + _source_file(relative).read_bytes() + b"\0")
    versions = {"verilator": tool_version("verilator"), "numpy": np.__version__}
    digest.update(json.dumps(versions, sort_keys=True).encode())
    chosen = latencies(latency)
    if chosen != latencies():
        digest.update(json.dumps(chosen, sort_keys=True).encode())
    return {"design_key": digest.hexdigest()[:16], "sources": list(DESIGN_SOURCES), **versions, "latency": chosen}


def _load(path: Path, ops, key: dict) -> dict:
    state = json.loads(path.read_text()) if path.is_file() else {}
    if state and state.get("design_key") != key["design_key"]:
        print(
            f"{path}: checkpoint is of design {state.get('design_key')}, the sources now give "
            f"{key['design_key']}: starting over"
        )
        state = {}
    state.update(key)
    for op in ops:
        state.setdefault(op, {"done": [], "mismatches": 0, "first": []})
    state.setdefault("wall_seconds", 0.0)
    return state


def _save(path: Path, state: dict) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(state, indent=1))
    os.replace(tmp, path)


def verify(
    ops=OPS,
    workers: int = 2,
    state_path: Path | None = None,
    progress: bool = True,
    executor: str = "process",
    address: str | None = None,
    latency: dict | None = None,
) -> dict:
    """Every operand pair of ``ops`` on the Verilator models against the reference, in blocks
    run by ``workers`` local processes or (``executor="ray"``) as Ray tasks on the cluster at
    ``address`` (:mod:`fireflyp.executors`); the state file is written after every block, so a
    stopped run resumes, whichever ran the blocks."""
    from tqdm import tqdm

    from fireflyp.executors import unordered

    from .fp16_units import verilator_model

    chosen = latencies(latency)
    state_path = Path(state_path or default_state_path(chosen))
    state = _load(state_path, ops, design_key(chosen))
    for op in ops:  # build once, before the workers load the cached library
        verilator_model(op, chosen[LATENCY_OF[op]])
    done = {op: set(state[op]["done"]) for op in ops}
    todo = [(op, chosen[LATENCY_OF[op]], t) for op in ops for t in range(TASKS) if t not in done[op]]
    bars = {
        op: tqdm(total=TASKS, initial=len(state[op]["done"]), desc=f"{op} blocks of 2^24 pairs", disable=not progress)
        for op in ops
    }
    last = time.time()
    for _, (op, task, bad, first) in unordered(_check_batch, todo, workers=workers, executor=executor, address=address):
        entry = state[op]
        entry["done"].append(task)
        entry["mismatches"] += bad
        entry["first"] = (entry["first"] + first)[:10]
        now = time.time()
        state["wall_seconds"] += now - last  # summed over resumed runs
        last = now
        _save(state_path, state)
        bars[op].update(1)
    for bar in bars.values():
        bar.close()
    for op in ops:
        entry = state[op]
        entry["complete"] = len(set(entry["done"])) == TASKS
    state["state_file"] = str(state_path)
    _save(state_path, state)
    return state


def main() -> None:
    parser = argparse.ArgumentParser(description="exhaustive FP16 unit check on Verilator")
    parser.add_argument("--ops", nargs="+", default=list(OPS), choices=list(OPS))
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    parser.add_argument(
        "--executor",
        choices=["process", "ray"],
        default="process",
        help="local processes, or Ray tasks (the [cluster] extra; docs/scaling.md)",
    )
    parser.add_argument("--ray-address", default=None, help="--executor ray: the cluster (default: $RAY_ADDRESS)")
    parser.add_argument("--state", type=Path, help="checkpoint file (default: in the cache)")
    parser.add_argument("--restart", action="store_true", help="discard the checkpoint first")
    parser.add_argument("--json", type=Path, help="also write the finished result here, with its provenance")
    parser.add_argument(
        "--latency",
        nargs="+",
        default=[],
        metavar="OP=N",
        help="pipeline latency of a unit (default: each unit's own), e.g. add=6 mul=7",
    )
    args = parser.parse_args()
    latency = {}
    for item in args.latency:
        op, _, value = item.partition("=")
        if op not in ("add", "mul") or not value.isdigit():
            parser.error(f"--latency {item}: expected add=N or mul=N with N a whole number (add_dsp takes add's)")
        latency[op] = int(value)
    chosen = latencies(latency)
    state_path = args.state or default_state_path(chosen)
    if args.restart and state_path.exists():
        state_path.unlink()
    state = verify(args.ops, args.workers, state_path, executor=args.executor, address=args.ray_address, latency=chosen)
    summary = summarize(state, args.ops, args.workers)
    for op, entry in summary["ops"].items():
        print(
            f"{op}: {entry['pairs_checked']:,} pairs checked, {entry['mismatches']} mismatches, "
            f"complete={entry['complete']}, first={entry['first'][:3]}"
        )
    print(
        f"design {summary['design_key']} (Verilator {summary['verilator']}), wall time "
        f"{summary['wall_seconds']:.0f} s with {args.workers} workers (state: {state_path})"
    )
    if args.json and summary["passed"]:
        from fireflyp.provenance import write_result

        write_result(args.json, summary)
        print(f"wrote {args.json}")
    raise SystemExit(0 if summary["passed"] else 1)


def summarize(state: dict, ops, workers: int) -> dict:
    """The result worth keeping: counts per op and the design it belongs to (no block lists)."""
    per_op = {
        op: {
            "pairs_checked": len(set(state[op]["done"])) * BATCH * BLOCK,
            "mismatches": state[op]["mismatches"],
            "complete": state[op]["complete"],
            "first": state[op]["first"],
        }
        for op in ops
    }
    return {
        "check": "every binary16 operand pair against numpy.float16 on Verilator, NaN = NaN",
        **{k: state[k] for k in ("design_key", "sources", "verilator", "numpy", "latency")},
        "ops": per_op,
        "wall_seconds": state["wall_seconds"],
        "workers": workers,
        "passed": all(e["complete"] and e["mismatches"] == 0 for e in per_op.values()),
    }


if __name__ == "__main__":
    main()
