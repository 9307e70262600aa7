"""Every ```python block of each tutorial runs, in order, in one namespace; every image and
page a tutorial links exists; every tutorial links the glossary."""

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


LINK = re.compile(r"!?\[[^\]]*\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("tutorial", TUTORIALS, ids=lambda p: p.stem)
def test_tutorial_links_resolve_and_the_glossary_is_linked(tutorial):
    text = tutorial.read_text()
    local = [target for target in LINK.findall(text) if "://" not in target]
    missing = [target for target in local if not (tutorial.parent / target).exists()]
    assert not missing, f"{tutorial.name} links files that do not exist: {missing}"
    assert "../glossary.md" in local, f"{tutorial.name} does not link the glossary"
