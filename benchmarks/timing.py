"""Where the clock goes: the static timing estimate of :mod:`fireflyp.bitstream.timing`
for each FP16 unit at the latencies the knob offers, and (``--flat``) the board
default's whole accelerator synthesised flat.

    python benchmarks/timing.py [--add 2 3 4 5 6] [--mul 2 3 4 5 6] [--add-dsp 2 6]
                                [--flat [--hw JSON] [--ecp5-flat]]
                                [--no-ecp5] [--json docs/results/timing.json]

Each unit is timed between registers on its inputs and output (as it sits in the
engines), and placed and routed on an ECP5 by nextpnr as the cross-check; every figure
is given at the three routing costs per net hop (0.20 / 0.30 /
0.45 ns), with the worst path's cells and, for the flat top, the worst path of each
family of registers and the endpoint histogram. Artix-7 −1 cell delays from the locked
Yosys's cells_sim.v; an estimate until Vivado closes timing (docs/timing.md).
"""

from __future__ import annotations

import argparse
import time

from fireflyp.bitstream.timing import (
    HOP_COSTS_NS,
    QUOTED_HOP_NS,
    design_netlist,
    ecp5_fmax,
    estimate_timing,
    estimate_unit_timing,
    netlist_cells,
    unit_verilog,
)
from fireflyp.tools import yosys_version
from fireflyp.config import ant_net, board_hardware, hardware
from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design
from fireflyp.provenance import write_result


def _row(name: str, estimates, seconds: float, ecp5: dict | None = None) -> dict:
    quoted = estimates[HOP_COSTS_NS.index(QUOTED_HOP_NS)]
    routed = f"   ECP5 routed {ecp5['fmax_mhz']:.1f} MHz" if ecp5 else ""
    print(
        f"{name:<24} "
        + "  ".join(f"{e.fmax_mhz:6.1f}" for e in estimates)
        + " MHz"
        + routed
        + f"   {quoted.worst.luts} LUT + {quoted.worst.carry4} CARRY4: {quoted.worst.start} -> {quoted.worst.end}"
    )
    return {"design": name, "seconds": round(seconds, 1), "estimates": [e.to_dict() for e in estimates], "ecp5": ecp5}


def _unit_row(op: str, latency: int, route: bool) -> dict:
    import tempfile

    began = time.perf_counter()
    estimates = estimate_unit_timing(op, latency)
    ecp5 = None
    if route:
        with tempfile.TemporaryDirectory(prefix="fireflyp-ecp5-") as tmp:
            ecp5 = ecp5_fmax(unit_verilog(op, latency, tmp), "timed_unit")
    return _row(f"{op}, latency {latency}", estimates, time.perf_counter() - began, ecp5)


def _ecp5_of_design(design) -> dict:
    import tempfile

    from fireflyp.hdl.design import convert

    with tempfile.TemporaryDirectory(prefix="fireflyp-ecp5-") as tmp:
        return ecp5_fmax(convert(design, tmp), design.name)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--add", type=int, nargs="*", default=[2, 3, 4, 5, 6], help="adder latencies")
    parser.add_argument("--mul", type=int, nargs="*", default=[2, 3, 4, 5, 6], help="multiplier latencies")
    parser.add_argument(
        "--add-dsp", type=int, nargs="*", default=[], help="latencies of the adder on a DSP48E1 (add_on_dsp)"
    )
    parser.add_argument("--flat", action="store_true", help="also the accelerator, flat (~5 min)")
    parser.add_argument("--hw", default=None, help="the flat top's HardwareConfig JSON (default: the board default)")
    parser.add_argument(
        "--ecp5-flat", action="store_true", help="also place and route the flat top on the ECP5 (~7 min more)"
    )
    parser.add_argument("--no-ecp5", action="store_true", help="skip the ECP5 place and route of each unit")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    print(
        f"{yosys_version()} synth_xilinx -flatten; Fmax at "
        + " / ".join(f"{h:.2f}" for h in HOP_COSTS_NS)
        + " ns per hop"
    )
    rows = []
    for op, latencies in (("add", args.add), ("add_dsp", args.add_dsp), ("mul", args.mul)):
        for latency in latencies:
            rows.append(_unit_row(op, latency, not args.no_ecp5))
    if args.flat:
        hw = hardware(args.hw)
        name = "board default (flat)" if hw == board_hardware() else f"{hw.to_dict()} (flat)"
        began = time.perf_counter()
        design = accelerator_design(AcceleratorGeometry.from_configs(ant_net(), hw))
        netlist = design_netlist(design)  # one synthesis: its cells and its timing
        estimates = [estimate_timing(netlist, hop) for hop in HOP_COSTS_NS]
        ecp5 = _ecp5_of_design(design) if args.ecp5_flat else None
        row = _row(name, estimates, time.perf_counter() - began, ecp5)
        rows.append({**row, "hardware": hw.to_dict(), "cells": netlist_cells(netlist, design.name)})
    if args.json:
        write_result(
            args.json,
            {
                "method": "fireflyp.bitstream.timing: register-to-register, Artix-7 -1 cell "
                "delays from Yosys's share/xilinx/cells_sim.v, a routing cost per hop",
                "hop_costs_ns": list(HOP_COSTS_NS),
                "yosys": yosys_version(),
                "rows": rows,
            },
        )
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
