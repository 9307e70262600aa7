"""Where fireflyp keeps generated files (converted data, compiled simulators), and how it
writes them: atomic replacement, locks on shared cache entries and on run folders, and the
check that no output of a run is one of its inputs. Reading lives in :mod:`fireflyp.readers`."""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path


def cache_dir(*parts: str) -> Path:
    """``$FIREFLYP_CACHE`` or ``~/.cache/fireflyp``, joined with ``parts`` and created."""
    root = os.environ.get("FIREFLYP_CACHE") or Path.home() / ".cache" / "fireflyp"
    path = Path(root, *parts)
    path.mkdir(parents=True, exist_ok=True)
    return path


PART_MARK = ".part-"  # in the name of every temporary file of replaced_atomically


def _remove_stale_parts(folder: Path) -> list[Path]:
    """Delete the temporaries a killed writer left in ``folder`` (SIGKILL runs no ``finally``);
    only :func:`run_lock` calls it, once it holds the folder. Returns what it removed."""
    stale = [p for p in Path(folder).glob(f"*{PART_MARK}*") if p.is_file()]
    for p in stale:
        p.unlink(missing_ok=True)
    return stale


@contextlib.contextmanager
def replaced_atomically(path: str | Path):
    """Yield a temporary path beside ``path`` (``name.part-PID.ext``) to write; when the
    block ends normally, move it onto ``path`` with one ``os.replace``. Readers, and a
    resumed run, see the old file or the new one, never a torn one; a block that raises (a
    failed checksum, a full disk) leaves ``path`` as it was and no temporary file behind.
    The process id in the name keeps two writers of one path off each other's temporary."""
    path = Path(path)
    tmp = path.with_name(f"{path.stem}{PART_MARK}{os.getpid()}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_atomically(path: str | Path, data: str | bytes) -> Path:
    """Write text or bytes to ``path`` through :func:`replaced_atomically` (results, shards, converted data)."""
    with replaced_atomically(path) as tmp:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)
    return Path(path)


def save_npz_atomically(path: str | Path, *, compressed: bool = False, **arrays) -> Path:
    """``numpy.savez`` to ``path`` through :func:`replaced_atomically` (checkpoints, trained files)."""
    import numpy as np

    with replaced_atomically(path) as tmp:  # tmp ends in .npz, so numpy writes exactly there
        (np.savez_compressed if compressed else np.savez)(tmp, **arrays)
    return Path(path)


def sha256_of(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes, read in 1 MiB blocks (data checksums, provenance digests)."""
    import hashlib

    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@contextlib.contextmanager
def exclusive(lock_file: str | Path):
    """Hold an exclusive lock on ``lock_file`` (created if needed) for the block:
    processes that fill the same cache entry (parallel test workers building one
    Verilator model) take turns instead of writing the same files at once."""
    lock_file = Path(lock_file)
    lock_file.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_file, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def trim_json_lines(path: str | Path, what: str, key: str, below: int) -> None:
    """Keep the lines of a JSON-lines log whose integer ``key`` is below ``below`` (what a
    checkpoint covers: a run killed between its log append and its checkpoint wrote one
    more) and drop a torn last line with a warning; rewritten atomically."""
    import json

    from .readers import read_json_lines

    path = Path(path)
    if not path.exists():
        return
    rows = read_json_lines(path, what, torn_tail="drop")
    kept = [row for row in rows if isinstance(row.get(key), int) and row[key] < below]
    write_atomically(path, "".join(json.dumps(row) + "\n" for row in kept))


LOCK_NAME = ".fireflyp-run.lock"


def _holder(lock_file: Path) -> dict:
    import json

    try:
        holder = json.loads(lock_file.read_text() or "{}")
    except (OSError, ValueError):
        return {}
    return holder if isinstance(holder, dict) else {}


def _alive(pid) -> bool:
    try:
        os.kill(int(pid), 0)
    except (OSError, ValueError, TypeError):
        return False
    return True


@contextlib.contextmanager
def run_lock(folder: str | Path, command: str = ""):
    """Hold ``folder`` for one run: a lock file ``.fireflyp-run.lock`` with the holder's PID,
    host, start time and command, under an exclusive ``flock``. A second run on the same
    folder is refused at once, naming the holder; a lock file left by a run that died
    (its ``flock`` went with it) is taken over with a note on stderr, and the temporaries
    that run's killed writes left (``*.part-PID.*``) are removed. The lock file is removed
    when the block ends."""
    import json
    import socket
    import sys
    import time

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    lock_file = folder / LOCK_NAME
    handle = open(lock_file, "a+")
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(lock_file)
            raise ValueError(
                f"{folder}: in use by another run (PID {holder.get('pid', '?')} on "
                f"{holder.get('host', '?')}, since {holder.get('started', '?')}: "
                f"{holder.get('command') or 'fireflyp'}); wait for it to end or use another folder"
            ) from None
        stale = _holder(lock_file)
        if stale and stale.get("pid") != os.getpid():
            gone = "no longer running" if not _alive(stale.get("pid")) else "its lock released"
            print(f"note: {lock_file}: a stale lock of PID {stale.get('pid')} ({gone}) taken over", file=sys.stderr)
        handle.seek(0)
        handle.truncate()
        handle.write(
            json.dumps(
                {
                    "pid": os.getpid(),
                    "host": socket.gethostname(),
                    "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    "command": command,
                }
            )
        )
        handle.flush()
        _remove_stale_parts(folder)
        try:
            yield folder
        finally:
            lock_file.unlink(missing_ok=True)  # still under the flock: no other run holds it
    finally:
        handle.close()


def _identity(path: Path) -> tuple:
    """What makes two paths the same file: (device, inode) when it exists, else the resolved path."""
    try:
        info = path.stat()
        return ("inode", info.st_dev, info.st_ino)
    except OSError:
        return ("path", str(path.resolve()))


def refuse_overlaps(inputs: dict[str, Path], outputs: dict[str, Path], output_folders: dict[str, Path]) -> None:
    """Refuse, before any work, a run that would write over what it reads or write twice
    to one place: an output file that is an input or another output, an output folder
    that is an output file, or an input inside an output folder (the run would replace
    it). Keys are the option names for the message (``--json``)."""
    seen: dict[tuple, str] = {}
    for kind, group in (("input", inputs), ("output", outputs), ("output folder", output_folders)):
        for option, path in group.items():
            key = _identity(Path(path))
            if key in seen:
                raise ValueError(
                    f"{path}: given as {seen[key]} and as {option}; a run never writes over "
                    "its inputs or one output over another: give another path"
                )
            seen[key] = option
    for option, folder in output_folders.items():
        folder = Path(folder).resolve()
        for name, path in inputs.items():
            if folder in Path(path).resolve().parents:
                raise ValueError(
                    f"{path}: the input {name} lies inside the output folder {option} {folder}, "
                    "which the run writes into; copy it elsewhere first"
                )
