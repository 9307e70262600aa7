"""Redraw the figures the tutorials show by running their code blocks (the same blocks the
test suite runs) inside ``docs/tutorials/figures/``, so every picture is what the code
draws. ``make docs-figures``; or ``python docs/tutorials/build_figures.py 00-snn-primer``."""

import os
import sys
from pathlib import Path

from fireflyp import tutorials

HERE = Path(__file__).parent
DRAWN_BY = ("00-snn-primer", "02-accelerator")   # the tutorials whose blocks draw linked figures


def build(name: str) -> list[Path]:
    figures = HERE / "figures"
    figures.mkdir(exist_ok=True)
    before = {p: p.stat().st_mtime for p in figures.glob("*")}
    cwd = os.getcwd()
    os.chdir(figures)
    try:
        tutorials.run(HERE / f"{name}.md")
    finally:
        os.chdir(cwd)
    return sorted(p for p in figures.glob("*") if before.get(p) != p.stat().st_mtime)


if __name__ == "__main__":
    for name in sys.argv[1:] or DRAWN_BY:
        for path in build(name):
            print(f"wrote {path}")
