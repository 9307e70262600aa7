"""Running a tutorial: its ```python blocks, in order, in one namespace, as the test suite and
``make docs-figures`` do. Each block is registered with :mod:`linecache` under a name like
``01-fp16-in-myhdl.md, block 5``, so tracebacks show its lines and MyHDL's ``@block`` (which
reads a function's source) works on code defined in a tutorial."""

from __future__ import annotations

import linecache
import re
from pathlib import Path

BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


def blocks(tutorial: str | Path) -> list[str]:
    return BLOCK.findall(Path(tutorial).read_text())


def run(tutorial: str | Path, namespace: dict | None = None) -> dict:
    """Execute every block of ``tutorial``; a failing block raises with its name and code."""
    tutorial = Path(tutorial)
    namespace = {} if namespace is None else namespace
    for number, code in enumerate(blocks(tutorial), 1):
        name = f"{tutorial.name}, block {number}"
        linecache.cache[name] = (len(code), None, code.splitlines(keepends=True), name)
        try:
            exec(compile(code, name, "exec"), namespace)
        except Exception as err:
            raise AssertionError(f"{name} failed: {err!r}\n{code}") from err
    return namespace
