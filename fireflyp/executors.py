"""Where independent pieces of work run: a local process pool, or Ray tasks on a cluster.

    for item, result in unordered(check_block, blocks, workers=2, executor="ray"):
        ...   # the caller writes each result (atomically, resumably), as it comes back

The work is a module-level function of one picklable piece (a shard of MNIST images, a
block of FP16 operand pairs); the caller keeps the bookkeeping — checkpoints, result files,
provenance — so they are the same whichever executor ran the pieces. ``process`` needs
nothing beyond the standard library; ``ray`` needs the ``[cluster]`` extra and joins the
cluster at ``address`` (else ``RAY_ADDRESS``, else it starts a local instance of
``workers`` CPUs and stops it afterwards). docs/scaling.md.
"""

from __future__ import annotations

import functools
import os
from typing import Callable, Iterable, Iterator

EXECUTORS = ("process", "ray")


def check_executor(executor: str) -> str:
    if executor not in EXECUTORS:
        raise ValueError(f"executor {executor!r}: choose from {list(EXECUTORS)}")
    return executor


def _tagged(fn: Callable, pair):
    index, item = pair
    return index, fn(item)


def unordered(
    fn: Callable, items: Iterable, *, workers: int = 1, executor: str = "process", address: str | None = None
) -> Iterator[tuple]:
    """``(item, fn(item))`` for every item, in the order they finish."""
    check_executor(executor)
    items = list(items)
    if not items:
        return
    if executor == "ray":
        yield from _on_ray(fn, items, workers, address)
    elif workers == 1:
        for item in items:
            yield item, fn(item)
    else:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(workers) as pool:
            for index, result in pool.imap_unordered(functools.partial(_tagged, fn), enumerate(items)):
                yield items[index], result


def _on_ray(fn: Callable, items: list, workers: int, address: str | None) -> Iterator[tuple]:
    import ray  # the [cluster] extra; the command line's error boundary names it when missing

    address = address or os.environ.get("RAY_ADDRESS")
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, num_cpus=None if address else workers, include_dashboard=False, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1)(fn)
        waiting = {task.remote(item): item for item in items}
        pending = list(waiting)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield waiting[ready[0]], ray.get(ready[0])
    finally:
        if started:
            ray.shutdown()
