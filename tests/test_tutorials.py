"""Every ```python block of each tutorial runs, in order, in one namespace; every image and
page a tutorial links exists; every tutorial links the glossary."""

import re
from pathlib import Path

import pytest

from fireflyp.app import tutorials

TUTORIALS = sorted((Path(__file__).parent.parent / "docs" / "tutorials").glob("*.md"))


@pytest.mark.parametrize("tutorial", TUTORIALS, ids=lambda p: p.stem)
def test_tutorial_code_runs(tutorial, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert tutorials.blocks(tutorial), f"{tutorial.name} has no python blocks"
    tutorials.run(tutorial)


LINK = re.compile(r"!?\[[^\]]*\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("tutorial", TUTORIALS, ids=lambda p: p.stem)
def test_tutorial_links_resolve_and_the_glossary_is_linked(tutorial):
    text = tutorial.read_text()
    local = [target for target in LINK.findall(text) if "://" not in target]
    missing = [target for target in local if not (tutorial.parent / target).exists()]
    assert not missing, f"{tutorial.name} links files that do not exist: {missing}"
    assert "../glossary.md" in local, f"{tutorial.name} does not link the glossary"
