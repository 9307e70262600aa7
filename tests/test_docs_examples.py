"""The Python blocks of docs/*.md run as a reader pastes them (each page in one namespace,
in order), so an API example in a reference page cannot rot; pages whose blocks are
shell or text are not read."""

from pathlib import Path

import pytest

from fireflyp.app import tutorials

DOCS = Path(__file__).parents[1] / "docs"
PAGES = sorted(p for p in DOCS.glob("*.md") if tutorials.blocks(p))


def test_the_pages_with_examples_are_found():
    assert {"cycles.md", "design.md"} <= {p.name for p in PAGES}


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_the_examples_of_a_page_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = tutorials.run(page)
    assert namespace, f"{page.name}: nothing ran"
