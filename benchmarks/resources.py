"""Yosys ``synth_xilinx -family xc7`` estimate of the whole accelerator.

    python benchmarks/resources.py [--sizes 29 128 8] [--lanes 16] [--json OUT]

Converts the top for the network, synthesises it with Yosys and prints LUT / FF /
DSP / BRAM next to the paper's Table I and the capacity of the target part
(xc7a35t: 20 800 LUT, 41 600 FF, 90 DSP48E1, 50 BRAM tiles). Synthesis of the
ant config at P = 16 takes tens of minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from fireflyp.bitstream.yosys import estimate, fit_check
from fireflyp.config import HardwareConfig, NetworkConfig, ant_net
from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design
from fireflyp.hdl.units import convert
from fireflyp.provenance import write_result

PAPER = {"LUT": 10_900, "FF": 16_600, "DSP48E1": 47, "BRAM tiles": 20.5}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=ant_net().sizes)
    parser.add_argument("--lanes", type=int, default=16)
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    neurons = ["lif"] * (len(args.sizes) - 2) + ["linear"]
    net = NetworkConfig(sizes=args.sizes, neurons=neurons)
    design = accelerator_design(AcceleratorGeometry.from_configs(net, HardwareConfig(lanes=args.lanes)))
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        util = estimate(convert(design, tmp), design.name, timeout=4 * 3600)
    wall = time.perf_counter() - start
    figures = dict(util.rows())
    fit = fit_check(util, "xc7a35t")
    print(f"{design.name}: Yosys synth_xilinx -family xc7 ({wall:.0f} s)")
    print(f"{'resource':<12}{'ours':>10}{'paper':>10}{'xc7a35t':>10}  fits")
    for name, used, avail, fits in fit:
        print(f"{name:<12}{used:>10g}{PAPER[name]:>10g}{avail:>10g}  {'yes' if fits else 'NO'}")
    if args.json:
        write_result(args.json, {"design": design.name, "sizes": args.sizes, "lanes": args.lanes,
                                 "source": util.source, "figures": figures, "paper": PAPER,
                                 "fit_xc7a35t": {name: {"used": u, "available": a, "fits": ok}
                                                 for name, u, a, ok in fit},
                                 "cells": util.cells, "wall_s": wall})


if __name__ == "__main__":
    main()
