"""The dependency lock: ``requirements.lock`` against what the running Python holds.

    python -m fireflyp.lock check [LOCK]     # exit 1, listing every difference
    python -m fireflyp.lock extras [LOCK]    # names installed but not locked (for pip uninstall)

The lock is ``pip freeze`` of a venv resolved afresh from ``setup.cfg`` (``make lock``);
the bootstrap installs exactly that list with ``--no-deps``. This module is the check
that the venv still is the lock: a package upgraded, downgraded, added or removed by
hand (``pip install mujoco==4.1.0``) makes ``make test`` stop with its name and both
versions instead of passing on a set nobody tested.

Standard library only: it runs before anything else is known to import.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

DEFAULT_LOCK = Path(__file__).resolve().parent.parent / "requirements.lock"

# The installer and this package itself: in every venv, not part of the resolve.
# setuptools is locked (torch needs a newer one than a new venv has at run time).
NOT_LOCKED = frozenset({"pip", "fireflyp"})

_PIN = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*==\s*([^\s;#]+)\s*(?:[;#].*)?$")


def canonical(name: str) -> str:
    """PEP 503 normalized project name (``Mujoco_MJX`` and ``mujoco-mjx`` are one)."""
    return re.sub(r"[-_.]+", "-", name).lower()


class LockError(ValueError):
    """A lock file that is not a list of ``name==version`` pins."""


def read_lock(path: str | Path = DEFAULT_LOCK) -> dict[str, str]:
    """``{canonical name: version}`` from a lock file; comments and blank lines skipped.

    Anything else (a range, a URL, an editable) is an error naming the line: a lock
    that does not pin exactly cannot reproduce an install."""
    path = Path(path)
    if not path.is_file():
        raise LockError(f"{path}: no lock file (make lock writes it)")
    pins: dict[str, str] = {}
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        match = _PIN.match(text)
        if not match:
            raise LockError(f"{path}:{number}: not an exact pin 'name==version': {text!r}")
        name = canonical(match.group(1))
        if name in pins:
            raise LockError(f"{path}:{number}: {match.group(1)} pinned twice")
        pins[name] = match.group(2)
    return pins


def installed() -> dict[str, str]:
    """``{canonical name: version}`` of the distributions importable by this Python."""
    found: dict[str, str] = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if name:  # a half-removed distribution has no metadata
            found.setdefault(canonical(name), dist.version)
    return found


@dataclass(frozen=True)
class Difference:
    name: str
    locked: str | None  # None: installed but not in the lock
    installed: str | None  # None: in the lock but not installed

    def __str__(self) -> str:
        if self.installed is None:
            return f"{self.name}: locked {self.locked}, not installed"
        if self.locked is None:
            return f"{self.name}: installed {self.installed}, not in the lock"
        return f"{self.name}: locked {self.locked}, installed {self.installed}"


def differences(locked: dict[str, str], present: dict[str, str]) -> list[Difference]:
    """Every package whose installed version is not the locked one, sorted by name."""
    names = (set(locked) | set(present)) - NOT_LOCKED
    out = []
    for name in sorted(names):
        want, have = locked.get(name), present.get(name)
        if want != have:
            out.append(Difference(name, want, have))
    return out


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m fireflyp.lock", description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=["check", "extras"])
    parser.add_argument("lock", nargs="?", type=Path, default=DEFAULT_LOCK)
    args = parser.parse_args(argv)
    try:
        locked = read_lock(args.lock)
    except LockError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    diffs = differences(locked, installed())
    if args.action == "extras":
        print("\n".join(d.name for d in diffs if d.locked is None))
        return 0
    if diffs:
        print(f"error: the venv ({sys.prefix}) is not {args.lock}: {len(diffs)} package(s) differ:", file=sys.stderr)
        for diff in diffs:
            print(f"  {diff}", file=sys.stderr)
        print(
            "fix: `make clean setup` reinstalls the lock; after editing setup.cfg, `make lock` re-resolves it",
            file=sys.stderr,
        )
        return 1
    print(f"venv matches {args.lock.name}: {len(locked)} packages")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
