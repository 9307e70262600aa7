"""Drive the psum unit (``cosim.test_tops.psum_test_top``) through any backend and compare
it with the golden model's psum, bit for bit and cycle for cycle."""

from __future__ import annotations

import dataclasses

import numpy as np

from fireflyp.golden import psum
from fireflyp.hdl.memory import address_bits
from fireflyp.hdl.psum import PsumGeometry
from fireflyp.hdl.design import Design, Port

from .backends import get_backend
from .test_tops import psum_test_top


def psum_design(geo: PsumGeometry) -> Design:
    width = 16 * geo.lanes
    data_bits = max(width, geo.event_bits + 16)
    addr_bits = max(address_bits(geo.weight_depth), geo.event_bits)
    ports = (
        Port("clk", 1, "in"),
        Port("host_we", 1, "in"),
        Port("host_sel", 1, "in"),
        Port("host_addr", addr_bits, "in"),
        Port("host_data", data_bits, "in"),
        Port("n_events", geo.count_bits, "in"),
        Port("start", 1, "in"),
        Port("res_raddr", address_bits(geo.tiles), "in"),
        Port("res_rdata", width, "out"),
        Port("done", 1, "out"),
    )
    name = f"psum_i{geo.n_in}_o{geo.n_out}_p{geo.lanes}_a{geo.add_latency}_m{geo.mul_latency}" + (
        "" if geo.mem_latency == 1 else f"_d{geo.mem_latency}"
    )
    return Design(name, lambda **sig: psum_test_top(**sig, geo=geo), ports)


@dataclasses.dataclass
class PsumRun:
    sums: np.ndarray  # (n_out,) float16 from the RTL
    expected: np.ndarray  # (n_out,) float16 from the golden model
    cycles: int  # from start to done, measured
    events: int


def run_psum(geo: PsumGeometry, weights: np.ndarray, a: np.ndarray, backend: str = "myhdl") -> PsumRun:
    """Load ``weights`` ``(n_out, n_in)`` and the events of input ``a`` ``(n_in,)``,
    start, wait for ``done``, read the sums back."""
    if geo.lanes * 16 > 64:
        raise ValueError(f"lanes={geo.lanes}: the test port carries at most 4 lanes (64 bits)")
    w_bits = np.zeros((geo.tiles * geo.lanes, geo.n_in), np.uint64)
    w_bits[: geo.n_out] = weights.view(np.uint16)
    events = np.flatnonzero(a != 0)
    rows = []  # (we, sel, addr, data, start, raddr)
    for t in range(geo.tiles):
        for j in range(geo.n_in):
            word = 0
            for p in range(geo.lanes):
                word |= int(w_bits[t * geo.lanes + p, j]) << (16 * p)
            rows.append((1, 0, t * geo.n_in + j, word, 0, 0))
    for e, index in enumerate(events):
        rows.append((1, 1, e, (int(index) << 16) | int(a.view(np.uint16)[index]), 0, 0))
    start_at = len(rows)
    rows.append((0, 0, 0, 0, 1, 0))
    budget = geo.groups * geo.width * max(len(events), 1) + 2 * geo.mem_latency + geo.mul_latency + geo.add_latency + 8
    rows.extend([(0, 0, 0, 0, 0, 0)] * budget)
    read_at = len(rows)
    rows.extend((0, 0, 0, 0, 0, t) for t in range(geo.tiles))
    rows.append((0, 0, 0, 0, 0, 0))
    cols = np.array(rows, dtype=np.uint64).T
    design = psum_design(geo)
    inputs = {
        "host_we": cols[0],
        "host_sel": cols[1],
        "host_addr": cols[2],
        "host_data": cols[3],
        "n_events": np.full(len(rows), len(events), np.uint64),
        "start": cols[4],
        "res_raddr": cols[5],
    }
    out = get_backend(backend).stream(design, inputs)
    done_at = np.flatnonzero(out["done"])
    if len(done_at) != 1:
        raise AssertionError(f"expected one done pulse, saw {len(done_at)}")
    words = out["res_rdata"][read_at + 1 : read_at + 1 + geo.tiles]
    lanes = np.array([[(int(w) >> (16 * p)) & 0xFFFF for p in range(geo.lanes)] for w in words], np.uint16)
    sums = lanes.reshape(-1)[: geo.n_out].view(np.float16)
    expected = psum(weights[None], a[None])[0]
    return PsumRun(sums, expected, int(done_at[0]) - start_at, len(events))
