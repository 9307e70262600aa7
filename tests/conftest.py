"""Shared fixtures. ``--sim NAME`` (repeatable) limits co-simulation tests to those
backends. A missing simulator skips its tests on a laptop and fails them in CI
(``FIREFLYP_REQUIRE_SIMULATORS=1``, set by ``.ci/run``)."""

import pytest

from fireflyp.cosim.backends import BACKENDS, SimulatorNotFound, get_backend
from fireflyp.tools import simulators_required


def pytest_addoption(parser):
    parser.addoption(
        "--sim",
        action="append",
        choices=BACKENDS,
        help="run co-simulation tests on this backend only (repeatable; default: all)",
    )


def pytest_generate_tests(metafunc):
    pinned = any("backend" in m.args[0] for m in metafunc.definition.iter_markers("parametrize"))
    if "backend" in metafunc.fixturenames and not pinned:
        chosen = metafunc.config.getoption("sim") or list(BACKENDS)
        metafunc.parametrize("backend", chosen, indirect=True)


@pytest.fixture
def backend(request):
    """The name of a backend whose simulator is installed. A test that pins its backend
    (``parametrize("backend", [...], indirect=True)``, for cases too slow to run on all
    three) is skipped when ``--sim`` names other backends."""
    name = request.param
    chosen = request.config.getoption("sim")
    if chosen and name not in chosen:
        pytest.skip(f"{name}: not among --sim {' '.join(chosen)}")
    try:
        get_backend(name).check()
    except SimulatorNotFound as err:
        if simulators_required():
            pytest.fail(f"{name}: {err}")
        pytest.skip(f"{name}: {err}")
    return name
