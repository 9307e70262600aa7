"""fireflyp.executors: every piece once, with its own result, whichever executor (Ray's
path is in the slow tier: tests/test_mnist_rtl.py)."""

import pytest

from fireflyp.executors import check_executor, unordered


def square(x):
    return x * x


@pytest.mark.parametrize("workers", [1, 2])
def test_the_process_pool_returns_each_piece_with_its_result(workers):
    got = dict(unordered(square, range(7), workers=workers))
    assert got == {x: x * x for x in range(7)}
    assert list(unordered(square, [], workers=workers)) == []


def test_an_unknown_executor_is_named():
    with pytest.raises(ValueError, match="executor 'dask': choose from"):
        check_executor("dask")


def test_every_backend_has_a_host_link():
    from fireflyp.cosim.backends import BACKENDS
    from fireflyp.cosim.host_link import LINKS

    assert set(LINKS) == set(BACKENDS)
