"""Drive the neuron unit (``cosim.test_tops.neuron_test_top``) through any backend and
compare it with the golden model's neuron and trace steps."""

from __future__ import annotations

import dataclasses

import numpy as np

from fireflyp.golden import F16, lif_neuron, trace_update
from fireflyp.hdl.memory import address_bits
from fireflyp.hdl.neuron import NeuronGeometry
from fireflyp.hdl.design import Design, Port

from .backends import get_backend
from .test_tops import neuron_test_top


def neuron_design(geo: NeuronGeometry) -> Design:
    nb = geo.neuron_bits
    data_bits = max(16 * geo.lanes, 16)
    ports = (
        Port("clk", 1, "in"),
        Port("host_we", 1, "in"),
        Port("host_sel", 2, "in"),
        Port("host_addr", max(nb, address_bits(geo.tiles)), "in"),
        Port("host_data", data_bits, "in"),
        Port("lam", 16, "in"),
        Port("v_th", 16, "in"),
        Port("v_reset", 16, "in"),
        Port("start", 1, "in"),
        Port("read_sel", 2, "in"),
        Port("read_addr", nb, "in"),
        Port("read_data", nb + 16, "out"),
        Port("done", 1, "out"),
        Port("n_events", geo.count_bits, "out"),
    )
    name = (
        f"neuron_{geo.kind}_o{geo.n_out}_p{geo.lanes}_a{geo.add_latency}_m{geo.mul_latency}"
        f"{'_half' if geo.trace_halving else ''}"
    )
    return Design(name, lambda **sig: neuron_test_top(**sig, geo=geo), ports)


@dataclasses.dataclass
class NeuronRun:
    a: np.ndarray
    v: np.ndarray
    trace: np.ndarray
    events: list  # [(i, a_bits)]
    expected_a: np.ndarray
    expected_v: np.ndarray
    expected_trace: np.ndarray
    expected_events: list
    cycles: int


def _bits(x) -> int:
    return int(np.asarray(x, F16).view(np.uint16))


def run_neuron(
    geo: NeuronGeometry, current, v_old, s_old, lam=0.5, v_th=0.5, v_reset=0.0, backend: str = "myhdl"
) -> NeuronRun:
    if geo.trace_halving and lam != 0.5:
        raise ValueError(f"lam={lam}: a unit built with trace_halving decays by 0.5 only")
    n, P = geo.n_out, geo.lanes
    cur = np.zeros(geo.tiles * P, F16)
    cur[:n] = current
    rows = []  # (we, sel, addr, data, start, read_sel, read_addr)
    for t in range(geo.tiles):
        word = sum(_bits(cur[t * P + p]) << (16 * p) for p in range(P))
        rows.append((1, 0, t, word, 0, 0, 0))
    for i in range(n):
        rows.append((1, 1, i, _bits(v_old[i]), 0, 0, 0))
        rows.append((1, 2, i, _bits(s_old[i]), 0, 0, 0))
    start_at = len(rows)
    rows.append((0, 0, 0, 0, 1, 0, 0))
    rows.extend([(0, 0, 0, 0, 0, 0, 0)] * (n + geo.trace_start + geo.add_latency + 4))
    read_at = len(rows)
    for sel in range(4):
        rows.extend((0, 0, 0, 0, 0, sel, i) for i in range(n))
    rows.append((0, 0, 0, 0, 0, 0, 0))
    cols = np.array(rows, dtype=np.uint64).T
    length = len(rows)
    inputs = {
        "host_we": cols[0],
        "host_sel": cols[1],
        "host_addr": cols[2],
        "host_data": cols[3],
        "start": cols[4],
        "read_sel": cols[5],
        "read_addr": cols[6],
        "lam": np.full(length, _bits(lam), np.uint64),
        "v_th": np.full(length, _bits(v_th), np.uint64),
        "v_reset": np.full(length, _bits(v_reset), np.uint64),
    }
    out = get_backend(backend).stream(neuron_design(geo), inputs)
    done_at = np.flatnonzero(out["done"])
    if len(done_at) != 1:
        raise AssertionError(f"expected one done pulse, saw {len(done_at)}")
    data = out["read_data"][read_at + 1 : read_at + 1 + 4 * n].reshape(4, n)
    count = int(out["n_events"][read_at])
    mask = (1 << 16) - 1
    v = (data[0] & mask).astype(np.uint16).view(F16)
    trace = (data[1] & mask).astype(np.uint16).view(F16)
    events = [(int(w) >> 16, int(w) & mask) for w in data[2][:count]]
    a = (data[3] & mask).astype(np.uint16).view(F16)

    cur_b, v_b, s_b = (np.asarray(x, F16)[None] for x in (current, v_old, s_old))
    if geo.kind == "lif":
        exp_a, exp_v = lif_neuron(v_b, cur_b, F16(v_th), F16(v_reset))
    else:
        exp_a, exp_v = cur_b, v_b
    exp_s = trace_update(s_b, exp_a, F16(lam))
    exp_events = [(int(i), _bits(exp_a[0, i])) for i in np.flatnonzero(exp_a[0] != 0)]
    return NeuronRun(a, v, trace, events, exp_a[0], exp_v[0], exp_s[0], exp_events, int(done_at[0]) - start_at)
