"""Every tutorial as a Jupyter notebook, generated from its markdown and executed:

    python -m fireflyp.app.notebooks docs/tutorials/*.md     # make notebooks

writes ``docs/tutorials/<name>.ipynb`` beside each tutorial (so its figure links
resolve): the prose between the ```python blocks as markdown cells, each block a code
cell with what it printed when this ran, so a code host renders the notebook with its
outputs. The blocks run as the test suite runs them (:func:`fireflyp.app.tutorials.run`:
in order, in one namespace, in a scratch folder, every ``prints`` claim of the prose
checked), so a notebook is only written from a run whose words hold. The format is
nbformat 4.5, written here directly: the notebooks need no Jupyter to be made, and
Jupyter, VS Code or Colab open them. ``tests/test_notebooks.py`` holds every notebook's
cells equal to its tutorial (default tier) and executes the notebooks' own code cells
(slow tier).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from . import tutorials


def cells(tutorial: str | Path) -> list[tuple[str, str]]:
    """The tutorial as ``(kind, text)`` cells: "markdown" for the prose between python
    blocks (other fenced blocks, shell commands and expected output, stay in it), "code"
    for each python block."""
    text = Path(tutorial).read_text()
    out, at = [], 0
    for block in tutorials.BLOCK.finditer(text):
        prose = text[at : block.start()].strip("\n")
        if prose:
            out.append(("markdown", prose))
        out.append(("code", block.group(1).rstrip("\n")))
        at = block.end()
    if text[at:].strip("\n"):
        out.append(("markdown", text[at:].strip("\n")))
    return out


def _lines(text: str) -> list[str]:
    return text.splitlines(keepends=True)


def notebook(tutorial: str | Path, printed: list[str]) -> dict:
    """The nbformat 4.5 notebook of ``tutorial``; ``printed``: each python block's output."""
    found = cells(tutorial)
    if sum(kind == "code" for kind, _ in found) != len(printed):
        raise ValueError(f"{tutorial}: {len(printed)} outputs for a different number of python blocks")
    outputs = iter(printed)
    nb_cells, count = [], 0
    for k, (kind, text) in enumerate(found):
        cell: dict[str, Any] = {"cell_type": kind, "id": f"cell-{k}", "metadata": {}, "source": _lines(text)}
        if kind == "code":
            count += 1
            shown = next(outputs)
            cell["execution_count"] = count
            cell["outputs"] = [{"name": "stdout", "output_type": "stream", "text": _lines(shown)}] if shown else []
        nb_cells.append(cell)
    return {
        "cells": nb_cells,
        "metadata": {
            "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
            "language_info": {"name": "python", "version": f"{sys.version_info.major}.{sys.version_info.minor}"},
            "fireflyp": {"generated_from": Path(tutorial).name, "by": "python -m fireflyp.app.notebooks"},
        },
        "nbformat": 4,
        "nbformat_minor": 5,
    }


@contextlib.contextmanager
def _scratch_folder():
    """Run in a folder of its own: the tutorials write their files where they run."""
    with tempfile.TemporaryDirectory(prefix="fireflyp-notebook-") as folder, contextlib.chdir(folder):
        yield Path(folder)


def write(tutorial: str | Path) -> Path:
    """Run ``tutorial`` and write its notebook beside it; return the notebook's path."""
    tutorial = Path(tutorial).resolve()
    printed: list[str] = []
    with _scratch_folder():
        tutorials.run(tutorial, outputs=printed)
    path = tutorial.with_suffix(".ipynb")
    path.write_text(json.dumps(notebook(tutorial, printed), indent=1, ensure_ascii=False) + "\n")
    return path


def code_cells(path: str | Path) -> list[str]:
    """A notebook's code cells, as text."""
    return ["".join(c["source"]) for c in json.loads(Path(path).read_text())["cells"] if c["cell_type"] == "code"]


def execute(path: str | Path) -> list[str]:
    """Run a notebook's own code cells in order in one namespace (in a scratch folder), the
    claims of its tutorial's prose checked; return what each cell printed."""
    path = Path(path).resolve()
    printed: list[str] = []
    with _scratch_folder():
        tutorials.run(path.with_suffix(".md"), outputs=printed, code_blocks=code_cells(path))
    return printed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("tutorials", nargs="+", type=Path, help="tutorial markdown files")
    args = parser.parse_args(argv)
    for tutorial in args.tutorials:
        if not tutorials.blocks(tutorial):
            continue  # answers.md and the like: no code of their own
        print(f"wrote {write(tutorial)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
