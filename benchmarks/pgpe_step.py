"""The optimizer's own time per generation: one ``ask()`` and one ``tell()`` of
``workloads/control/pgpe.py`` (evosax's PGPE), beside the numpy implementation it
replaced, read from git at ``--baseline`` (default ``63b3f21~1``, the
last commit that had it), in the same run.

Each is timed over ``--generations`` generations after one that compiles (evosax) or
warms up (numpy), at the plastic ant's two search sizes (``factored`` 1 172 and
``synapse`` 18 944 dimensions), population 32. A generation's episodes take seconds,
so this only has to stay small.

    python benchmarks/pgpe_step.py --json docs/results/control/pgpe_step.json
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path


from fireflyp.workloads.control.pgpe import Pgpe, PgpeConfig

ROOT = Path(__file__).resolve().parent.parent


def baseline_module(commit: str):
    """``workloads/control/pgpe.py`` as it was at ``commit``, imported under another name."""
    source = subprocess.run(
        ["git", "-C", str(ROOT), "show", f"{commit}:workloads/control/pgpe.py"], capture_output=True, text=True
    )
    if source.returncode != 0:
        sys.exit(f"--baseline {commit}: {source.stderr.strip()}")
    path = Path(tempfile.mkdtemp()) / "numpy_pgpe.py"
    path.write_text(source.stdout)
    spec = importlib.util.spec_from_file_location("numpy_pgpe", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def seconds_per_generation(make, generations: int) -> float:
    es = make()
    x = es.ask()
    es.tell(-(x**2).sum(axis=1))  # evosax compiles here
    began = time.perf_counter()
    for _ in range(generations):
        x = es.ask()
        es.tell(-(x**2).sum(axis=1))
    return (time.perf_counter() - began) / generations


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="63b3f21~1", help="commit whose pgpe.py is the numpy implementation")
    parser.add_argument("--generations", type=int, default=50)
    parser.add_argument("--dims", default="1172,18944")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    numpy_pgpe = baseline_module(args.baseline)
    rows = []
    for dim in map(int, args.dims.split(",")):
        for name, make in (
            ("numpy", lambda: numpy_pgpe.Pgpe(dim, numpy_pgpe.PgpeConfig(population=32))),
            ("evosax", lambda: Pgpe(dim, PgpeConfig(population=32))),
        ):
            ms = 1e3 * seconds_per_generation(make, args.generations)
            rows.append(dict(implementation=name, dim=dim, population=32, ms_per_generation=round(ms, 2)))
            print(f"{dim:6d} dimensions  {name:6s}  {ms:7.2f} ms per ask + tell", flush=True)
    if args.json:
        from fireflyp.provenance import write_result

        write_result(args.json, dict(baseline=args.baseline, generations=args.generations, rows=rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
