"""The API reference: one HTML page per module of the package, from its docstrings
(numpy style), by pdoc (the ``[test]`` extra). ``make docs`` writes it to ``build/api/``.

    python -m fireflyp.app.api_docs OUT

A module pdoc cannot import is a failure here, named, not a page left out in silence.
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path

# the installed packages: fireflyp's own folder, and the four setup.cfg maps from folders beside it
# (an editable install's walk of fireflyp may list those too: pdoc then warns it has them already)
PACKAGES = ("fireflyp", "fireflyp.hdl", "fireflyp.cosim", "fireflyp.workloads", "fireflyp.bitstream")


def modules() -> list[str]:
    """Every module of the packages, by their files: a package's ``__all__`` (which pdoc
    follows) names what it exports, not which of its modules get a page."""
    import importlib
    import pkgutil

    names = []
    for package in PACKAGES:
        names.append(package)
        path = importlib.import_module(package).__path__
        found = pkgutil.walk_packages(path, package + ".")
        # a __main__ runs the command line when imported: an entry point, not a page
        names += [i.name for i in found if i.name not in PACKAGES and not i.name.endswith(".__main__")]
    return sorted(set(names))


def build(out: str | Path) -> tuple[Path, list[str]]:
    """Write the reference to ``out``; return its index page and pdoc's warnings."""
    # pdoc refuses subprocesses while it imports (a safety for code it does not know); ours are
    # the package's own imports (MuJoCo's GLFW loader asks a subprocess for the library version)
    os.environ.setdefault("PDOC_ALLOW_EXEC", "1")
    import pdoc
    import pdoc.render

    pdoc.render.configure(docformat="numpy", search=True)
    out = Path(out)
    problems = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            pdoc.pdoc(*modules(), output_directory=out)
        except RuntimeError as err:  # a package itself would not import
            problems.append(f"{err}: {err.__cause__!r}")
    # pdoc warns (and leaves the page out) where a submodule would not import or a docstring link is broken
    problems += [
        str(w.message).splitlines()[0]
        for w in caught
        if "pdoc" in (w.filename or "") and "a module with this name has already been added" not in str(w.message)
    ]
    return out / "index.html", problems


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m fireflyp.app.api_docs OUT", file=sys.stderr)
        return 2
    index, problems = build(args[0])
    for problem in problems:
        print(f"api_docs: {problem}", file=sys.stderr)
    pages = sum(1 for _ in index.parent.rglob("*.html"))
    print(f"{index}: {pages} pages")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
