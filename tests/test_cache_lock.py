"""Parallel workers (pytest -n 2) fill one cache entry in turns, never at once."""

import multiprocessing as mp
import time

from fireflyp.paths import exclusive


def _work(lock, log, name):
    with exclusive(lock):
        with open(log, "a") as f:
            f.write(f"{name} in\n")
        time.sleep(0.2)
        with open(log, "a") as f:
            f.write(f"{name} out\n")


def test_two_processes_take_turns(tmp_path):
    lock, log = tmp_path / "entry" / "build.lock", tmp_path / "log"
    workers = [mp.get_context("spawn").Process(target=_work, args=(lock, log, n)) for n in "ab"]
    for w in workers:
        w.start()
    for w in workers:
        w.join(30)
    lines = log.read_text().split("\n")[:-1]
    assert len(lines) == 4 and lines[0].split()[0] == lines[1].split()[0] and lines[2].split()[0] == lines[3].split()[0]
    assert [line.split()[1] for line in lines] == ["in", "out", "in", "out"]
