"""Running a tutorial: its ```python blocks, in order, in one namespace, as the test suite and
``make docs-figures`` do. Each block is registered with :mod:`linecache` under a name like
``01-fp16-in-myhdl.md, block 5``, so tracebacks show its lines and MyHDL's ``@block`` (which
reads a function's source) works on code defined in a tutorial.

The prose is checked too: after a block, every ``prints `…` `` claim of the paragraph
right after it, and every line of an "Expected output" block that paragraph introduces,
must appear in what that block printed — whitespace runs compare as one space, and ``...``
or ``…`` inside a claim stands for any text (the digits a claim leaves out) — so a
tutorial's words cannot drift from its code."""

from __future__ import annotations

import contextlib
import io
import linecache
import re
import sys
from pathlib import Path

BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)
FENCE = re.compile(r"^```[^\n]*\n.*?^```", re.MULTILINE | re.DOTALL)
# "prints `A`", "prints the two phases: `A`, `B` and `C`", "prints the accuracy (`A`": the
# spans a claim lists, right after "prints" or after the colon or parenthesis that introduces them
CLAIM = re.compile(r"\bprints(?:\s+|\s[^`.;]{0,60}?[:(]\s*)(`[^`]+`(?:(?:,\s*|\s+)(?:and\s+)?`[^`]+`)*)")
SPAN = re.compile(r"`([^`]+)`")


def blocks(tutorial: str | Path) -> list[str]:
    return BLOCK.findall(Path(tutorial).read_text())


def claims(tutorial: str | Path) -> list[list[str]]:
    """Per python block, the ``prints `…` `` claims of the paragraph right after it (later
    paragraphs describe other things: shell commands, exercises)."""
    text = Path(tutorial).read_text()
    fences = list(FENCE.finditer(text))
    out = []
    for k, fence in enumerate(fences):
        if not fence.group(0).startswith("```python\n"):
            continue
        following = fences[k + 1] if k + 1 < len(fences) else None
        prose = text[fence.end() : following.start() if following else len(text)]
        prose = prose.strip("\n").split("\n\n")[0]
        found = [span for listed in CLAIM.findall(prose) for span in SPAN.findall(listed)]
        if prose.startswith("Expected output") and following and following.group(0).startswith("```\n"):
            found += [line for line in following.group(0).splitlines()[1:-1] if line.strip()]
        out.append(found)
    return out


def claim_pattern(claim: str) -> re.Pattern:
    """The text a ``prints `…` `` claim matches: whitespace runs as one space, ``...`` as any text."""
    parts = re.split(r"\.\.\.|…", " ".join(claim.split()))
    return re.compile(".*?".join(re.escape(part) for part in parts), re.DOTALL)


class _Tee(io.StringIO):
    """What a block prints, kept, and still shown."""

    def __init__(self, shown):
        super().__init__()
        self._shown = shown

    def write(self, text):
        self._shown.write(text)
        return super().write(text)


def run(
    tutorial: str | Path,
    namespace: dict | None = None,
    *,
    check_claims: bool = True,
    outputs: list | None = None,
    code_blocks: list | None = None,
) -> dict:
    """Execute every block of ``tutorial``; a failing block raises with its name and code, and
    (``check_claims``) a ``prints `…` `` claim its output does not hold raises with both.
    ``outputs``: a list that receives what each block printed, in order; ``code_blocks``: run
    these instead of the tutorial's own (a notebook's cells, :mod:`.notebooks`)."""
    tutorial = Path(tutorial)
    namespace = {} if namespace is None else namespace
    claimed = claims(tutorial)
    for number, code in enumerate(blocks(tutorial) if code_blocks is None else code_blocks, 1):
        name = f"{tutorial.name}, block {number}"
        linecache.cache[name] = (len(code), None, code.splitlines(keepends=True), name)
        printed = _Tee(sys.stdout)
        try:
            with contextlib.redirect_stdout(printed):
                exec(compile(code, name, "exec"), namespace)
        except Exception as err:
            raise AssertionError(f"{name} failed: {err!r}\n{code}") from err
        if outputs is not None:
            outputs.append(printed.getvalue())
        output = " ".join(printed.getvalue().split())
        for claim in claimed[number - 1] if check_claims else ():
            if not claim_pattern(claim).search(output):
                raise AssertionError(f"{name}: the prose says it prints `{claim}`, it printed:\n{printed.getvalue()}")
    return namespace
