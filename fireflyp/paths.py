"""Where fireflyp keeps generated files (converted data, compiled simulators)."""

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


def save_npz_atomically(path: str | Path, *, compressed: bool = False, **arrays) -> Path:
    """``numpy.savez`` to ``path`` through a temporary file, so a kill mid-write never
    leaves a truncated file where a complete one was (checkpoints, trained files)."""
    import numpy as np

    path = Path(path)
    tmp = path.with_name(path.stem + ".part.npz")
    (np.savez_compressed if compressed else np.savez)(tmp, **arrays)
    tmp.replace(path)
    return path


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


def open_npz(path: str | Path, what: str):
    """``numpy.load`` of a ``.npz`` archive, with errors that name the file and say
    what is wrong with it (missing, empty, not an archive, truncated or damaged)
    instead of numpy's ``EOFError`` or its hint about ``allow_pickle``.

    ``what`` names the kind of file for the messages ("coefficient file")."""
    import zipfile

    import numpy as np

    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: {what} not found")
    if path.is_dir():
        raise ValueError(f"{path}: is a folder, not a {what}")
    size = path.stat().st_size
    if size == 0:
        raise ValueError(f"{path}: {what} is empty (0 bytes): an interrupted copy or download?")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path}: not a .npz archive ({size} bytes): damaged, truncated, or not a {what}")
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, EOFError, ValueError, zipfile.BadZipFile) as err:
        raise ValueError(f"{path}: damaged {what} ({type(err).__name__}: {err})") from None
