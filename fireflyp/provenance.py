"""Where a result came from: every JSON the project writes carries a ``provenance`` record.

A figure is only worth quoting with the code, the inputs and the tools that produced
it. :func:`provenance` gathers them; :func:`write_result` is the one JSON writer of
the package's results (``--json`` of the CLI, ``docs/results/``, benchmarks), so
every file has the same fields::

    {"provenance": {"commit": "c092f83…", "dirty": false, "inputs": {"coeffs": "sha256:…"},
                    "packages": {"numpy": "2.3.4", …}, "tools": {"verilator": "5.006", …},
                    "python": "3.11.7", "cores": 2, "cpu": {"model": "AMD EPYC", "simd": "avx2"},
                    "date": "2026-12-16T03:04:05Z",
                    "command": "fireflyp mnist eval --json out.json"}, …}

``dirty`` counts tracked files that differ from the commit, except what cannot
change a result: the docs (``docs/``, ``*.md``), results included (rewriting one
result must not mark the next as produced by modified code).
"""

from __future__ import annotations

import copy
import datetime
import functools
import json
import os
import platform
import re
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Mapping

from .paths import sha256_of, write_atomically

REPO_ROOT = Path(__file__).resolve().parent.parent

# the packages whose version changes a number we report
PACKAGES = ("numpy", "torch", "jax", "jaxlib", "brax", "mujoco", "mujoco-mjx", "myhdl")
# the simulators and the synthesis tool (fireflyp.tools knows how to ask each)
TOOLS = ("verilator", "iverilog", "yosys")
NOT_CODE = ("docs/",)  # prefixes of tracked paths that cannot change a result (and *.md)
FIELDS = ("commit", "dirty", "inputs", "packages", "tools", "python", "cores", "cpu", "date", "command")
# fields recorded since a date: a result written before has none (its date says which)
RECORDED_SINCE = {"cpu": "2026-12-16T19:40:00Z"}
# x86 vector extensions, widest first: XLA compiles for the widest the host has, and a
# float32 physics result (Brax on the CPU) can differ in its last digits between them
SIMD_LEVELS = ("avx512f", "avx2", "avx", "sse4_2")


def file_digest(path: str | Path) -> str:
    """``sha256:<hex>`` of a file's bytes (coefficients, a policy, an HDL source); a
    relative path not found from the working directory is one :func:`recorded_path`
    wrote, from the repository's top."""
    path = Path(path)
    if not path.is_absolute() and not path.exists() and (REPO_ROOT / path).exists():
        path = REPO_ROOT / path
    return "sha256:" + sha256_of(path)


def recorded_path(path: str | Path) -> str:
    """How a result names a file it used: from the repository's top where the file lies in
    the checkout this code runs from (a worktree's as well as the main one's), else from
    the working directory, else as given; so a record does not carry the machine's folder
    names and reads the same from any clone."""
    resolved = Path(path).resolve()
    for root in (REPO_ROOT, Path.cwd().resolve()):
        try:
            return str(resolved.relative_to(root))
        except ValueError:
            continue
    return str(path)


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(REPO_ROOT), *args], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout if done.returncode == 0 else None


@functools.lru_cache(maxsize=None)
def git_state() -> dict:
    """``commit`` (None outside a git checkout), ``dirty`` and the files that make it so.

    Read once per process: a long run records the code it started with, even when a
    commit lands before it writes its result (``fireflyp`` calls this at start-up)."""
    commit = _git("rev-parse", "HEAD")
    if commit is None:
        return {"commit": None, "dirty": None}
    status = _git("status", "--porcelain", "--untracked-files=no") or ""
    changed = [
        path
        for path in (line[3:] for line in status.splitlines())
        if not path.startswith(NOT_CODE) and not path.endswith(".md")
    ]
    state = {"commit": commit.strip(), "dirty": bool(changed)}
    if changed:
        state["dirty_files"] = changed[:20]
    return state


@functools.lru_cache(maxsize=None)
def tool_version(name: str) -> str | None:
    """The version number a simulator or Yosys prints (``5.006``), None when absent."""
    from .tools import tool_version as banner

    text = banner(name)
    if text is None:
        return None
    match = re.search(r"\d+\.\d+(?:\.\d+)?(?:\+\d+)?", text)
    return match.group(0) if match else text


def package_versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def command_line(argv: list[str] | None = None) -> str:
    """The command as a user would type it again (``fireflyp mnist eval …``)."""
    argv = list(sys.argv if argv is None else argv)
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    if argv and argv[0].endswith(".py") and spec is not None:  # python -m package.module
        argv[0] = "python -m " + spec.name.removesuffix(".__main__")
    elif argv:
        argv[0] = Path(argv[0]).name
    return " ".join([argv[0], *map(shlex.quote, argv[1:])]) if argv else ""


@functools.cache
def cpu(cpuinfo: Path = Path("/proc/cpuinfo")) -> dict:
    """The host processor's model name and its widest SIMD extension (``None`` where
    ``cpuinfo`` does not say: not Linux, or not x86)."""
    fields: dict[str, str] = {}
    try:
        for line in cpuinfo.read_text().splitlines():  # the first core's lines
            key, _, value = line.partition(":")
            fields.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    flags = set(fields.get("flags", "").split())
    return {"model": fields.get("model name"), "simd": next((level for level in SIMD_LEVELS if level in flags), None)}


def provenance(inputs: Mapping[str, str | Path] | None = None, command: str | None = None) -> dict:
    """The record of :data:`FIELDS`; ``inputs`` maps a role (``coeffs``, ``policy``) to a file."""
    return {
        **copy.deepcopy(git_state()),
        "inputs": {role: file_digest(path) for role, path in (inputs or {}).items()},
        "packages": package_versions(),
        "tools": {name: tool_version(name) for name in TOOLS},
        "python": platform.python_version(),
        "cores": os.cpu_count(),
        "cpu": cpu(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": command if command is not None else command_line(),
    }


def write_result(
    path: str | Path, result, *, inputs: Mapping[str, str | Path] | None = None, record: dict | None = None
) -> Path:
    """Write ``result`` as JSON with its provenance first, through a temporary file.

    A dict gains a ``provenance`` key; a list becomes ``{"provenance": …, "rows": [...]}``.
    ``record`` passes a provenance gathered earlier (a long run records it at its start)."""
    record = record if record is not None else provenance(inputs)
    if isinstance(result, Mapping):
        body = {"provenance": record, **{k: v for k, v in result.items() if k != "provenance"}}
    else:
        body = {"provenance": record, "rows": list(result)}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomically(path, json.dumps(body, indent=1) + "\n")


def backfill(path: str | Path, commit: str, note: str) -> Path:
    """Give a result written before provenance existed the record it can honestly have.

    Only the commit it was committed in is known (its producing code is that commit's
    or older); versions, tools, date and command were not recorded and stay None.
    ``note`` says what changed since, so a reader knows how far to trust it."""
    path = Path(path)
    from .readers import read_json

    body = read_json(path, "result file")
    if isinstance(body, Mapping) and "provenance" in body:
        raise ValueError(f"{path}: already has a provenance record")
    record = {
        "commit": commit,
        "dirty": None,
        "inputs": {},
        "packages": dict.fromkeys(PACKAGES),
        "tools": dict.fromkeys(TOOLS),
        "python": None,
        "cores": None,
        "cpu": None,
        "date": None,
        "command": None,
        "backfilled": f"recorded after the fact: committed in {commit[:12]}; {note}",
    }
    return write_result(path, body if isinstance(body, Mapping) else list(body), record=record)


# A result names the code its run started from: the state is read when this module is first
# imported (a run imports before it works), not when the result is written, which may be
# hours and commits later (the CLI reads it again at start-up; the cache makes that free).
git_state()
