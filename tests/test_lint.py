"""The tree passes the project's lint (ruff.toml: pycodestyle errors and warnings, pyflakes,
120 columns), is in ruff's format, and passes the type check (pyproject.toml's [tool.mypy]: the whole package, the
specification strictly), so an unused import, a dead variable or a None where a number
must be fails the default tier, not a review."""

import subprocess
import sys
from pathlib import Path

from package_layout import linked_tree


def test_ruff_finds_nothing():
    root = Path(__file__).parents[1]
    done = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "--no-cache", str(root)], capture_output=True, text=True, cwd=root
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_tree_is_formatted():
    root = Path(__file__).parents[1]
    done = subprocess.run(
        [sys.executable, "-m", "ruff", "format", "--check", "--no-cache", str(root)],
        capture_output=True,
        text=True,
        cwd=root,
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_mypy_finds_nothing(tmp_path):
    root = Path(__file__).parents[1]
    linked_tree(tmp_path)
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy",
            "--config-file",
            str(root / "pyproject.toml"),
            "--cache-dir",
            str(tmp_path / ".mypy_cache"),
            "-p",
            "fireflyp",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stdout + done.stderr
