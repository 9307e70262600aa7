"""Every tutorial's notebook (docs/tutorials/*.ipynb, `make notebooks`) is its markdown,
cell for cell, with the outputs of a run whose prose claims held; the slow tier executes
the notebooks' own code cells."""

import json
from pathlib import Path

import pytest

from fireflyp.app import notebooks, tutorials

TUTORIALS = [
    p for p in sorted((Path(__file__).parent.parent / "docs" / "tutorials").glob("*.md")) if tutorials.blocks(p)
]


@pytest.mark.parametrize("tutorial", TUTORIALS, ids=lambda p: p.stem)
def test_the_notebook_is_its_tutorial_cell_for_cell(tutorial):
    path = tutorial.with_suffix(".ipynb")
    assert path.is_file(), f"{path.name} missing: run `make notebooks`"
    nb = json.loads(path.read_text())
    assert (nb["nbformat"], nb["nbformat_minor"]) == (4, 5)
    assert nb["metadata"]["kernelspec"]["language"] == "python"
    found = [(c["cell_type"], "".join(c["source"])) for c in nb["cells"]]
    assert found == notebooks.cells(tutorial), f"{path.name} is stale: run `make notebooks`"
    ids = [c["id"] for c in nb["cells"]]
    assert len(set(ids)) == len(ids)
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert [c["execution_count"] for c in code] == list(range(1, len(code) + 1))


@pytest.mark.parametrize("tutorial", TUTORIALS, ids=lambda p: p.stem)
def test_the_notebooks_outputs_hold_what_the_prose_says(tutorial):
    """The outputs kept for a code host are of the code as it is now: each block's
    `prints` claims hold in its cell's recorded output."""
    nb = json.loads(tutorial.with_suffix(".ipynb").read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    for number, (cell, claimed) in enumerate(zip(code, tutorials.claims(tutorial), strict=True), 1):
        shown = " ".join("".join("".join(o.get("text", [])) for o in cell["outputs"]).split())
        missing = [claim for claim in claimed if not tutorials.claim_pattern(claim).search(shown)]
        assert not missing, f"{tutorial.name}, cell {number}: no {missing} in its output: run `make notebooks`"


def test_a_notebook_for_other_code_is_refused(tmp_path):
    tutorial = tmp_path / "t.md"
    tutorial.write_text("# t\n\n```python\nprint(1)\n```\n")
    with pytest.raises(ValueError, match="2 outputs for a different number of python blocks"):
        notebooks.notebook(tutorial, ["1\n", "2\n"])


@pytest.mark.slow
@pytest.mark.parametrize("tutorial", TUTORIALS, ids=lambda p: p.stem)
def test_the_notebook_executes(tutorial):
    """Its own code cells, in order, in one namespace, the prose's claims checked."""
    printed = notebooks.execute(tutorial.with_suffix(".ipynb"))
    assert len(printed) == len(tutorials.blocks(tutorial))
