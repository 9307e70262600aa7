"""Every ```python block of each tutorial runs, in order, in one namespace."""

import re
from pathlib import Path

import pytest

TUTORIALS = sorted((Path(__file__).parent.parent / "docs" / "tutorials").glob("*.md"))
BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


@pytest.mark.parametrize("tutorial", TUTORIALS, ids=lambda p: p.stem)
def test_tutorial_code_runs(tutorial, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = BLOCK.findall(tutorial.read_text())
    assert blocks, f"{tutorial.name} has no python blocks"
    namespace = {}
    for number, code in enumerate(blocks, 1):
        try:
            exec(compile(code, f"{tutorial.name}, block {number}", "exec"), namespace)
        except Exception as err:
            raise AssertionError(f"{tutorial.name} block {number} failed: {err!r}\n{code}") from err
