"""The FP16 operators the engines are built from, chosen at elaboration time.

The psum, neuron and plasticity units instantiate :func:`fp_add` and :func:`fp_mul`,
which are the units of :mod:`fireflyp.hdl.fp16`. Inside :func:`black_boxes` they
become placeholders that convert to instances of an external module
(``fp16_add_box`` / ``fp16_mul_box``, with the latency as a parameter): Yosys then
synthesises everything else alone, in a fraction of the time, counts the
operators as cells, and a resource estimate adds their cost, synthesised once per
kind (``fireflyp.bitstream.yosys.estimate_composed``).
"""

from __future__ import annotations

import contextlib

from myhdl import always_comb, block

from .fp16 import fp16_add, fp16_mul

BOX_MODULES = {"add": "fp16_add_box", "add_dsp": "fp16_add_dsp_box", "mul": "fp16_mul_box"}


def _black_box(module: str):
    """A placeholder operator that converts to an instance of ``module``."""

    @block
    def box(clk, a, b, y, latency: int):
        y.driven = "wire"

        @always_comb
        def stand_in():  # converted as the instance below, never simulated
            y.next = a ^ b

        return stand_in

    box.verilog_code = f"{module} #(.LATENCY($latency)) box_$y (.clk($clk), .a($a), .b($b), .y($y));"
    return box


_BOXES = {kind: _black_box(module) for kind, module in BOX_MODULES.items()}


@block
def _fp16_add_on_dsp(clk, a, b, y, latency: int):
    return fp16_add(clk, a, b, y, latency=latency, dsp=True)


_chosen = {"add": fp16_add, "add_dsp": _fp16_add_on_dsp, "mul": fp16_mul}


@block
def fp_add(clk, a, b, y, latency: int = 2, dsp: bool = False):
    """``y = a + b`` (binary16), ``latency`` cycles later: :func:`~fireflyp.hdl.fp16.fp16_add`
    (``dsp``: its alignment and sum on a DSP48E1, operator kind ``add_dsp``)."""
    return _chosen["add_dsp" if dsp else "add"](clk, a, b, y, latency=latency)


@block
def fp_mul(clk, a, b, y, latency: int = 2):
    """``y = a * b`` (binary16), ``latency`` cycles later: :func:`~fireflyp.hdl.fp16.fp16_mul`."""
    return _chosen["mul"](clk, a, b, y, latency=latency)


@contextlib.contextmanager
def black_boxes():
    """Elaborate (and convert) with the operators as external module instances."""
    saved = dict(_chosen)
    _chosen.update(_BOXES)
    try:
        yield BOX_MODULES
    finally:
        _chosen.update(saved)


def box_declarations() -> str:
    """Verilog black-box declarations of the placeholder modules, for Yosys."""
    return "".join(
        f"(* blackbox *)\nmodule {name} #(parameter LATENCY = 2) "
        f"(input clk, input [15:0] a, input [15:0] b, output [15:0] y);\nendmodule\n"
        for name in BOX_MODULES.values()
    )
