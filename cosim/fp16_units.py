"""Run bit-pattern vectors through the FP16 units on any backend, and the numpy
reference they are held to.

>>> import numpy as np
>>> a = np.float16([1.5, 65504]).view(np.uint16); b = np.float16([2, 65504]).view(np.uint16)
>>> run("add", a, b, backend="myhdl").view(np.float16)
array([3.5, inf], dtype=float16)
"""

from __future__ import annotations

import functools

import numpy as np

from fireflyp.golden import F16, bit_differences
from fireflyp.hdl.units import DEFAULT_LATENCY, UNITS, unit_design

from .backends import VerilatorBackend, VerilatorModel, get_backend

CHUNK = 1 << 22


def _bits(name: str, value) -> np.ndarray:
    if not isinstance(value, np.ndarray) or value.dtype != np.uint16 or value.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D numpy.uint16 array of bit patterns")
    return value


@functools.lru_cache(maxsize=None)
def verilator_model(op: str, latency: int) -> VerilatorModel:
    """One compiled, loaded model per unit and latency, kept for the process."""
    return VerilatorBackend().build(unit_design(op, latency))


def run(
    op: str, a_bits: np.ndarray, b_bits: np.ndarray, backend: str = "verilator", latency: int | None = None
) -> np.ndarray:
    """Results of ``op`` on the operand pairs, as uint16 bit patterns.

    ``op`` is one of ``add``, ``mul``, ``ge``, ``half``, ``clip`` (``b`` is ignored
    by ``half`` and is the limit of ``clip``). The vectors stream through the
    pipeline one pair per cycle, followed by ``latency`` idle cycles to drain it.
    """
    if op not in UNITS:
        raise ValueError(f"op {op!r}: unknown; choose from {list(UNITS)}")
    a, b = _bits("a_bits", a_bits), _bits("b_bits", b_bits)
    if len(a) != len(b):
        raise ValueError(f"a_bits and b_bits: lengths differ ({len(a)} != {len(b)})")
    latency = DEFAULT_LATENCY[op] if latency is None else latency
    drain = np.zeros(latency, np.uint16)
    a, b = np.concatenate([a, drain]), np.concatenate([b, drain])
    if backend == "verilator":
        model = verilator_model(op, latency)
        parts = [model.stream({"a": a[i : i + CHUNK], "b": b[i : i + CHUNK]})["y"] for i in range(0, len(a), CHUNK)]
        y = np.concatenate(parts) if parts else np.zeros(0, np.uint16)
    else:
        y = get_backend(backend).stream(unit_design(op, latency), {"a": a, "b": b})["y"]
    return y[latency:]


def reference(op: str, a_bits: np.ndarray, b_bits: np.ndarray) -> np.ndarray:
    """What numpy.float16 computes, as uint16 bit patterns."""
    a, b = a_bits.view(F16), b_bits.view(F16)
    with np.errstate(all="ignore"):
        if op in ("add", "add_dsp"):  # the adder in LUTs, or with its alignment on a DSP48E1
            return (a + b).view(np.uint16)
        if op == "mul":
            return (a * b).view(np.uint16)
        if op == "half":
            return (a * F16(0.5)).view(np.uint16)
        if op == "ge":
            return (a >= b).astype(np.uint16)
        if op == "clip":
            return np.clip(a, -b, b).view(np.uint16)
    raise ValueError(f"op {op!r}: unknown; choose from {list(UNITS)}")


def mismatches(expected_bits: np.ndarray, actual_bits: np.ndarray, op: str = "add") -> np.ndarray:
    """Indices where the results differ, counting any NaN equal to any NaN."""
    if op == "ge":
        return np.flatnonzero(expected_bits != actual_bits)
    return np.flatnonzero(bit_differences(expected_bits, actual_bits))
