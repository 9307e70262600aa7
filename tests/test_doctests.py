"""The examples in docstrings run: every module of the package whose docstrings hold a
``>>>`` line is found by reading the sources (so a new example is collected without a
list to update) and run with :mod:`doctest`."""

import doctest
import importlib

import pytest
from package_layout import ROOT, package_folders


def _modules_with_examples() -> list[str]:
    found = []
    for package, folder in package_folders().items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            if ">>> " in path.read_text():
                parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
                found.append(".".join([package, *(parts[:-1] if parts[-1] == "__init__" else parts)]))
    return found


MODULES = _modules_with_examples()


def test_the_examples_are_found():
    assert {"fireflyp.config", "fireflyp.cosim.fp16_units"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"
