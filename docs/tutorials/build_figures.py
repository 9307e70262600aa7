"""Redraw the figures the tutorials show by running their code blocks (the same blocks the
test suite runs) in a scratch folder, then copying into ``docs/tutorials/figures/`` every
file a tutorial links there, so every picture is what the code draws and nothing else the
blocks write (builds, dumps) lands in the repository. ``make docs-figures``; or
``python docs/tutorials/build_figures.py 02-accelerator``."""

import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

from fireflyp.app import tutorials

HERE = Path(__file__).parent
# the tutorials whose blocks draw linked figures
DRAWN_BY = ("00-snn-primer", "01-fp16-in-myhdl", "02-accelerator", "05-vivado")
LINKED = re.compile(r"\]\(figures/([^)#\s]+)\)")


def build(name: str) -> list[Path]:
    tutorial = HERE / f"{name}.md"
    linked = LINKED.findall(tutorial.read_text())
    figures = HERE / "figures"
    figures.mkdir(exist_ok=True)
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="fireflyp-figures-") as scratch:
        os.chdir(scratch)
        try:
            tutorials.run(tutorial)
        finally:
            os.chdir(cwd)
        missing = [f for f in linked if not (Path(scratch) / f).is_file()]
        if missing:
            raise SystemExit(f"{tutorial}: links figures/{', figures/'.join(missing)}, which its code did not write")
        return [Path(shutil.copy(Path(scratch) / f, figures / f)) for f in linked]


if __name__ == "__main__":
    for name in sys.argv[1:] or DRAWN_BY:
        for path in build(name):
            print(f"wrote {path}")
