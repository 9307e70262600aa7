"""How the sources install (setup.cfg's ``package_dir``: ``hdl/`` is ``fireflyp.hdl``, and
so on), for the checks that read the sources as the installed package: the import floors
(``test_layers.py``) and the type check (``test_lint.py``, ``make typecheck``), which needs
the installed layout on disk and gets it as a tree of links.

    python tests/package_layout.py DIR    # DIR/fireflyp/... linked to the sources
"""

import configparser
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]


def package_folders(root: Path = ROOT) -> dict[str, str]:
    """Each top-level folder's package: ``{"fireflyp": "fireflyp", "fireflyp.hdl": "hdl", ...}``."""
    setup = configparser.ConfigParser()
    setup.read(root / "setup.cfg")
    mapping = {}
    for line in setup["options"]["package_dir"].strip().splitlines():
        package, _, folder = (part.strip() for part in line.partition("="))
        if "/" not in folder:  # subpackages of a mapped folder (workloads/mnist) follow it
            mapping[package] = folder
    return mapping


def linked_tree(into: Path, root: Path = ROOT) -> Path:
    """``into/fireflyp``: the package as it installs, every file a link to its source."""
    package = into / "fireflyp"
    package.mkdir(parents=True)
    folders = package_folders(root)
    for entry in sorted((root / folders.pop("fireflyp")).iterdir()):
        if entry.name != "__pycache__":
            (package / entry.name).symlink_to(entry.resolve())
    for name, folder in folders.items():
        (package / name.split(".", 1)[1]).symlink_to((root / folder).resolve())
    return package


if __name__ == "__main__":
    print(linked_tree(Path(sys.argv[1])))
