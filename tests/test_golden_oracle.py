"""Golden against an independent scalar oracle: every operation exact in float64,
then one rounding to binary16 (products and sums of two binary16 values are exact
in float64, and numpy's float64 -> float16 conversion rounds to nearest even)."""

import math

import numpy as np
import pytest

from fireflyp.config import NetworkConfig
from fireflyp.golden import Golden, random_coeffs
from fireflyp.golden import bits_equal as same_bits


def r(x: float) -> float:
    """One rounding to binary16."""
    with np.errstate(over="ignore"):
        return float(np.float16(x))


def add(a, b):
    return r(a + b)


def mul(a, b):
    return r(a * b)


class ScalarOracle:
    """docs/design.md §3 written with Python floats and explicit loops, one sample at a time."""

    def __init__(self, net, coeffs, plasticity=True):
        self.net, self.plasticity = net, plasticity
        self.c = [{k: v.astype(np.float64).tolist() for k, v in layer.items()} for layer in coeffs]
        self.w = [[[0.0] * n_in for _ in range(n_out)] for n_out, n_in in map(net.layer_shape, range(net.n_layers))]
        self.v = [[0.0] * n for n in net.sizes[1:]]
        self.s = [[0.0] * n for n in net.sizes]

    def step(self, x):
        net, lam = self.net, self.net.lam
        a = [float(v) for v in x]
        self.s[0] = [add(mul(lam, s), ai) for s, ai in zip(self.s[0], a)]
        for l in range(net.n_layers):
            w, c = self.w[l], self.c[l]
            current = []
            for i in range(len(w)):
                acc = 0.0
                for j, aj in enumerate(a):
                    if aj != 0:
                        acc = add(acc, mul(w[i][j], aj))
                current.append(acc)
            if net.neurons[l] == "lif":
                out = []
                for i, cur in enumerate(current):
                    v = mul(add(self.v[l][i], cur), 0.5)
                    fired = v >= net.v_th
                    self.v[l][i] = net.v_reset if fired else v
                    out.append(1.0 if fired else 0.0)
                a = out
            else:
                a = current
            self.s[l + 1] = [add(mul(lam, s), ai) for s, ai in zip(self.s[l + 1], a)]
            if self.plasticity and net.plastic[l]:
                pre, post = self.s[l], self.s[l + 1]
                for i in range(len(w)):
                    for j in range(len(pre)):
                        p = mul(pre[j], post[i])
                        left = add(mul(c["alpha"][i][j], p), mul(c["beta"][i][j], pre[j]))
                        right = add(mul(c["gamma"][i][j], post[i]), c["delta"][i][j])
                        wij = add(w[i][j], add(left, right))
                        if net.w_max is not None and not math.isnan(wij):
                            wij = min(max(wij, -net.w_max), net.w_max)
                        w[i][j] = wij
        return a


def random_inputs(rng, steps, batch, n0):
    kind = rng.integers(0, 3, (steps, batch, n0))
    values = rng.standard_normal((steps, batch, n0)) * 2
    return np.select([kind == 0, kind == 1], [0.0, 1.0], values).astype(np.float16)


@pytest.mark.parametrize("seed", [pytest.param(s, marks=pytest.mark.smoke) if s < 2 else s for s in range(8)])
def test_golden_equals_scalar_oracle_on_random_networks(seed):
    rng = np.random.default_rng(seed)
    n_layers = int(rng.integers(1, 4))
    sizes = [int(n) for n in rng.integers(1, 7, n_layers + 1)]
    neurons = [str(k) for k in rng.choice(["lif", "linear"], n_layers)]
    net = NetworkConfig(
        sizes=sizes,
        neurons=neurons,
        lam=[0.5, 0.75, 0.875][seed % 3],
        v_th=0.5,
        v_reset=[0.0, -0.25][seed % 2],
        w_max=[None, 1.5][seed % 2],
        plastic=[bool(p) for p in rng.integers(0, 2, n_layers)] if seed % 4 == 3 else None,
    )
    coeffs = random_coeffs(net, rng, scale=(0.5, 0.3, 0.3, 0.1))
    batch, steps = 2, 6
    xs = random_inputs(rng, steps, batch, sizes[0])
    golden = Golden(net, coeffs)
    golden.reset(batch=batch)
    oracles = [ScalarOracle(net, coeffs) for _ in range(batch)]
    for t in range(steps):
        y = golden.step(xs[t])
        for b, oracle in enumerate(oracles):
            assert same_bits(y[b], oracle.step(xs[t, b])), f"output differs at t={t}, episode {b}"
            for l in range(net.n_layers):
                assert same_bits(golden.weights[l][b], oracle.w[l]), f"weights[{l}] differ at t={t}"
                if net.neurons[l] == "lif":
                    assert same_bits(golden.v[l][b], oracle.v[l]), f"v[{l}] differs at t={t}"
            for l, trace in enumerate(oracle.s):
                assert same_bits(golden.traces[l][b], trace), f"traces[{l}] differ at t={t}"
