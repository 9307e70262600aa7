"""The plasticity engine alone (MyHDL, and its Verilog on Icarus) against the golden model's update: its
memories are Python models with the block RAMs' one cycle of read latency, loaded
in the accelerator's word layouts, and the weights it writes back must equal
``golden.plasticity_update`` bit for bit, for each operator sharing (1, 2, 4 pairs
per lane), with and without the clip, on the first and on a later layer of a shared
engine (whose coefficients start at the layer's base in the one memory)."""

import numpy as np
import pytest
from myhdl import Signal, StopSimulation, always, block, instance, intbv

from fireflyp.golden import F16, bits_equal, plasticity_update
from fireflyp.cosim.test_tops import plasticity_test_top
from fireflyp.hdl.plasticity import PlasticityGeometry
from myhdl_benches import free_clock, simulate, unit_under_test

COEFFS = ("alpha", "beta", "gamma", "delta")


def _lanes_word(values16: np.ndarray) -> int:
    """Lane p of the word holds ``values16[p]`` (16 bits each, lane 0 in the low bits)."""
    return sum(int(v) << (16 * p) for p, v in enumerate(values16))


def _padded(x: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros(n, np.uint16)
    out[: len(x)] = x
    return out


class _Layer:
    """One layer's arrays in the accelerator's layouts (``hdl/accelerator.py``)."""

    def __init__(self, rng, n_in, n_out, P):
        self.n_in, self.n_out, self.P = n_in, n_out, P
        self.tiles = -(-n_out // P)
        self.w = (rng.normal(0, 0.5, (n_out, n_in))).astype(F16)
        self.pre = rng.choice([0.0, 0.25, 0.5, 1.0, 1.5], n_in).astype(F16)
        self.post = rng.choice([0.0, 0.5, 0.75, 1.0], n_out).astype(F16)
        self.coeffs = {k: rng.normal(0, 0.3, (n_out, n_in)).astype(F16) for k in COEFFS}

    def weight_words(self) -> list[int]:
        bits = self.w.view(np.uint16)
        return [
            _lanes_word(_padded(bits[t * self.P : (t + 1) * self.P, j], self.P))
            for t in range(self.tiles)
            for j in range(self.n_in)
        ]

    def coefficient_words(self) -> list[int]:
        words = []
        for t in range(self.tiles):
            for j in range(self.n_in):
                halves = []
                for p in range(self.P):  # lane p: {α, β, γ, δ}, α in the low bits
                    i = t * self.P + p
                    halves += [int(self.coeffs[k][i, j].view(np.uint16)) if i < self.n_out else 0 for k in COEFFS]
                words.append(_lanes_word(halves))
        return words

    def pre_words(self) -> list[int]:
        bits = self.pre.view(np.uint16)
        return [
            _lanes_word(_padded(bits[q * self.P : (q + 1) * self.P], self.P)) for q in range(-(-self.n_in // self.P))
        ]

    def post_words(self) -> list[int]:
        bits = self.post.view(np.uint16)
        return [_lanes_word(_padded(bits[t * self.P : (t + 1) * self.P], self.P)) for t in range(self.tiles)]

    def weights_from(self, words) -> np.ndarray:
        out = np.zeros((self.tiles * self.P, self.n_in), np.uint16)
        for t in range(self.tiles):
            for j in range(self.n_in):
                word = words[t * self.n_in + j]
                for p in range(self.P):
                    out[t * self.P + p, j] = (word >> (16 * p)) & 0xFFFF
        return out[: self.n_out].view(F16)


def _signals(geo, w_max) -> dict:
    """The engine's ports, named as :func:`plasticity_test_top` names them."""
    P = geo.lanes
    sig = lambda bits: Signal(intbv(0)[bits:]) if bits > 1 else Signal(bool(0))  # noqa: E731
    return dict(
        clk=sig(1),
        start=sig(1),
        layer=sig(4),
        done=sig(1),
        current=sig(4),
        clip_en=sig(1),
        w_max=Signal(intbv(int(np.float16(w_max or 0).view(np.uint16)))[16:]),
        c_addr=sig(geo.word_bits),
        c_data=sig(64 * P),
        pre_addr=sig(geo.bits(geo.pre_words)),
        pre_data=sig(16 * P),
        post_addr=sig(geo.bits(geo.tiles_of)),
        post_data=sig(16 * P),
        w_raddr=sig(geo.word_bits),
        w_rdata=sig(16 * P),
        w_we=sig(1),
        w_waddr=sig(geo.word_bits),
        w_wdata=sig(16 * P),
    )


OUTPUTS = {"done", "current", "c_addr", "pre_addr", "post_addr", "w_raddr", "w_we", "w_waddr", "w_wdata"}


@block
def _bench(s, layers, update, w_max, result):
    """Update layer ``update`` of ``layers`` once through the engine on the signals
    ``s``; ``result`` gets its weight words."""
    clk, start, done, clip_en, layer = s["clk"], s["start"], s["done"], s["clip_en"], s["layer"]
    c_addr, c_data, pre_addr, pre_data = s["c_addr"], s["c_data"], s["pre_addr"], s["pre_data"]
    post_addr, post_data, w_raddr, w_rdata = s["post_addr"], s["post_data"], s["w_raddr"], s["w_rdata"]
    w_we, w_waddr, w_wdata = s["w_we"], s["w_waddr"], s["w_wdata"]
    target = layers[update]
    coefficients = [w for lay in layers for w in lay.coefficient_words()]  # every layer's, one after the other
    weights, pre, post = target.weight_words(), target.pre_words(), target.post_words()

    @always(clk.posedge)
    def memories():
        # reads see the word before this edge's write (the simple-dual-port template)
        c_data.next = coefficients[int(c_addr)] if int(c_addr) < len(coefficients) else 0
        pre_data.next = pre[int(pre_addr)] if int(pre_addr) < len(pre) else 0
        post_data.next = post[int(post_addr)] if int(post_addr) < len(post) else 0
        w_rdata.next = weights[int(w_raddr)] if int(w_raddr) < len(weights) else 0
        if w_we:
            weights[int(w_waddr)] = int(w_wdata)

    @instance
    def host():
        clip_en.next = w_max is not None
        layer.next = update
        yield clk.negedge
        start.next = 1
        yield clk.negedge
        start.next = 0
        for _ in range(20 * len(weights) + 100):
            yield clk.negedge
            if done:
                for _ in range(3):  # let the last write land
                    yield clk.negedge
                result.extend(weights)
                raise StopSimulation
        raise AssertionError("the engine never reported done")

    return memories, host, free_clock(clk)


def _update_on_the_engine(backend, workdir, shapes, P, pairs, update, w_max, seed=0):
    rng = np.random.default_rng(seed)
    layers = [_Layer(rng, n_in, n_out, P) for n_in, n_out in shapes]
    geo = PlasticityGeometry(tuple(shapes), P, 2, 2, pairs=pairs)
    words = []
    signals = _signals(geo, w_max)
    engine = unit_under_test(
        backend, workdir, f"plasticity_p{P}_m{pairs}", plasticity_test_top, signals, OUTPUTS, geo=geo
    )
    simulate(_bench(signals, layers, update, w_max, words), engine)
    target = layers[update]
    expected = plasticity_update(
        target.w.copy()[None],
        target.pre[None],
        target.post[None],
        target.coeffs,
        None if w_max is None else np.float16(w_max),
    )[0]
    return target.weights_from(words), expected


@pytest.mark.parametrize("backend", ["myhdl", "icarus"], indirect=True)  # a MyHDL bench: not Verilator
@pytest.mark.parametrize("pairs", [1, 2, 4])
def test_one_layer_update_equals_the_golden_model(backend, tmp_path, pairs):
    got, expected = _update_on_the_engine(backend, tmp_path, [(5, 7)], P=3, pairs=pairs, update=0, w_max=None)
    assert bits_equal(got, expected)
    assert not bits_equal(_Layer(np.random.default_rng(0), 5, 7, 3).w, got)  # the update changed the weights


@pytest.mark.parametrize("backend", ["myhdl", "icarus"], indirect=True)
def test_the_clip_and_a_later_layer_of_a_shared_engine(backend, tmp_path):
    got, expected = _update_on_the_engine(
        backend, tmp_path, [(4, 6), (6, 5)], P=2, pairs=2, update=1, w_max=0.5, seed=1
    )
    assert bits_equal(got, expected) and np.abs(expected.astype(np.float32)).max() <= 0.5
