"""Where fireflyp keeps generated files (converted data, compiled simulators)."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir(*parts: str) -> Path:
    """``$FIREFLYP_CACHE`` or ``~/.cache/fireflyp``, joined with ``parts`` and created."""
    root = os.environ.get("FIREFLYP_CACHE") or Path.home() / ".cache" / "fireflyp"
    path = Path(root, *parts)
    path.mkdir(parents=True, exist_ok=True)
    return path
