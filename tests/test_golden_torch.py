"""TorchGolden must equal the numpy Golden bit for bit (NaN = NaN)."""

import numpy as np
import pytest

pytest.importorskip("torch")

from fireflyp.config import NetworkConfig  # noqa: E402
from fireflyp.app.demo import MNIST_NET, demo_coeffs  # noqa: E402
from fireflyp.workloads.mnist import pixels_fp16  # noqa: E402
from fireflyp.golden import Golden, random_coeffs  # noqa: E402
from fireflyp.golden import bits_equal as same  # noqa: E402
from fireflyp.golden_torch import TorchGolden  # noqa: E402


def assert_same_state(ref, fast):
    for name in ("weights", "v", "traces"):
        for l, (r, f) in enumerate(zip(getattr(ref, name), getattr(fast, name))):
            assert same(r, f), f"{name}[{l}] differs"
    for r, f in zip(ref.active_inputs, fast.active_inputs):
        assert np.array_equal(r, f)


@pytest.mark.parametrize("seed", range(6))
def test_random_networks(seed):
    rng = np.random.default_rng(100 + seed)
    n_layers = int(rng.integers(1, 4))
    sizes = [int(n) for n in rng.integers(1, 9, n_layers + 1)]
    net = NetworkConfig(
        sizes=sizes,
        neurons=[str(k) for k in rng.choice(["lif", "linear"], n_layers)],
        lam=0.75,
        w_max=[None, 2.0][seed % 2],
    )
    coeffs = random_coeffs(net, rng, scale=(0.5, 0.3, 0.3, 0.1))
    ref, fast = Golden(net, coeffs), TorchGolden(net, coeffs)
    ref.reset(batch=3)
    fast.reset(batch=3)
    for _ in range(6):
        kind = rng.integers(0, 3, (3, sizes[0]))
        x = np.select([kind == 0, kind == 1], [0.0, 1.0], rng.standard_normal((3, sizes[0])) * 3).astype(np.float16)
        assert same(ref.step(x), fast.step(x))
        assert_same_state(ref, fast)


def test_mnist_sized_network_on_digits():
    from fireflyp.workloads.mnist import mnist_arrays

    images, _ = mnist_arrays(train=False)
    x = pixels_fp16(images[:3])
    coeffs = demo_coeffs(MNIST_NET, seed=1)
    ref, fast = Golden(MNIST_NET, coeffs), TorchGolden(MNIST_NET, coeffs)
    ref.reset(batch=3)
    fast.reset(batch=3)
    for _ in range(3):
        assert same(ref.step(x), fast.step(x))
    assert_same_state(ref, fast)


def test_non_finite_weights_with_partly_zero_inputs():
    # inf * 0 would be NaN: where some episodes' input is zero the skip must be exact.
    net = NetworkConfig(sizes=[3, 2], neurons=["linear"], plastic=[False])
    coeffs = random_coeffs(net, np.random.default_rng(0))
    ref, fast = Golden(net, coeffs), TorchGolden(net, coeffs)
    for g in (ref, fast):
        g.reset(batch=2)
        g.weights[0][:] = np.float16([[np.inf, 1.0, -2.0], [3.0, np.nan, 0.5]])
    x = np.float16([[0.0, 1.0, 2.0], [1.0, 0.0, -0.0]])
    y_ref, y_fast = ref.step(x), fast.step(x)
    assert same(y_ref, y_fast)
    assert y_ref[0, 0] == -3.0 and np.isinf(y_ref[1, 0]) and y_ref[1, 1] == 3.0
