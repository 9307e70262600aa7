"""The tree passes the project's lint (ruff.toml: pycodestyle errors and warnings, pyflakes,
120 columns), so an unused import or a dead variable fails the default tier, not a review."""

import subprocess
import sys
from pathlib import Path


def test_ruff_finds_nothing():
    root = Path(__file__).parents[1]
    done = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(root)], capture_output=True,
                          text=True, cwd=root)
    assert done.returncode == 0, done.stdout + done.stderr
