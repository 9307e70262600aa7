"""Resources of the accelerator (Yosys ``synth_xilinx -family xc7``) against its
cycles: the Pareto table of lanes P, plasticity operator pairs and coefficient
beats (the coefficient memory's rows per weight word), and the board default beside
the paper's Table I and the xc7a35t's capacity.

    python benchmarks/resources.py [--lanes 4 8 16] [--pairs 1 2 4] [--beats 1] [--flat]
                                   [--json docs/results/resources.json]

Every configuration is the ant controller (``fireflyp.config.ant_net``, λ = 0.5, trace decay built as
a halving). Resources come from :func:`fireflyp.bitstream.yosys.estimate_composed`
(everything but the FP16 operators synthesised in one run, each operator kind once,
times its count in the netlist; it agrees with a flat synthesis of a small top,
``tests/test_yosys.py``); ``--flat`` also synthesises the board default flat, as a
check on the method at full size. Cycles are the cycle model's, which the RTL
equals on every configuration the tests run: the ant control step in the steady
state (the last layer's update overlapping the next step, every input active:
the worst case a controller sees) and isolated, and an MNIST image (784-1024-10,
T = 4, every input active). The board default's own episode on the RTL is
``fireflyp control eval --rtl``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from fireflyp import cycles
from fireflyp.bitstream.yosys import capacity, estimate_composed, estimate_design, estimate_memories, fit_check
from fireflyp.tools import yosys_version
from fireflyp.config import HardwareConfig, NetworkConfig, ant_net, board_hardware
from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design
from fireflyp.provenance import write_result

# Table I of the paper (16 PEs per engine, 200 MHz): the whole design
PAPER = {"LUT": 10_900, "FF": 16_600, "DSP48E1": 47, "BRAM tiles": 20.5}
PAPER_CONTROL_US = 8.0
MNIST = NetworkConfig(sizes=[784, 1024, 10], neurons=["lif", "linear"])


def figures(util) -> dict:
    """A utilisation's figures by name (``Utilization.rows``), as the result files hold them."""
    return dict(util.rows())


def components(hw: HardwareConfig, composed, memories) -> dict:
    """The board default by component, as far as a flat netlist allows: each engine's
    FP16 operators (their counts follow from the geometry: the psum unit has P of
    each, the plasticity engine P x pairs, the neuron units the rest), every memory
    (each shape synthesised alone), and what is left: control, address logic and
    the multiplexers of the shared engines."""
    unit = {kind: u for (kind, _), u in composed.units.items()}  # one latency per kind
    kinds = ("add", "mul")
    total = {kind: sum(n for (k, _), n in composed.counts.items() if k == kind) for kind in kinds}
    forward = dict.fromkeys(kinds, hw.lanes)
    update = dict.fromkeys(kinds, hw.lanes * hw.plasticity_pairs)
    neurons = {k: total[k] - forward[k] - update[k] for k in kinds}
    rows = {}
    engines = (("forward (psum unit)", forward), ("update (plasticity engine)", update), ("neuron units", neurons))
    for name, n in engines:
        rows[f"{name}: FP16 operators"] = {
            **n,
            **{f: sum(n[k] * figures(unit[k])[f] for k in kinds) for f in ("LUT", "FF", "DSP48E1")},
        }
    mem = {f: sum(figures(u)[f] for _, u in memories) for f in ("LUT", "LUT as memory", "FF", "BRAM tiles")}
    rows["memories"] = mem
    rest = figures(composed.rest)
    rows["control and multiplexers"] = {"LUT": rest["LUT"] - mem["LUT"], "FF": rest["FF"] - mem["FF"]}
    return rows


def memory_table(memories) -> list[dict]:
    return [{"memory": m.name, "depth": m.depth, "width": m.width, "bits": m.bits, **figures(u)} for m, u in memories]


def print_memories(title: str, rows: list[dict]) -> None:
    print(f"{title}, memories (each shape synthesised alone):")
    print(f"  {'memory':<16}{'words':>7}{'bits':>6}{'RAMB18':>8}{'RAMB36':>8}{'LUT':>6}{'FF':>6}")
    for row in rows:
        print(
            f"  {row['memory']:<16}{row['depth']:>7}{row['width']:>6}{row['RAMB18']:>8}{row['RAMB36']:>8}"
            f"{row['LUT']:>6}{row['FF']:>6}"
        )
    print(
        f"  {'total':<29}{sum(r['RAMB18'] for r in rows):>8}{sum(r['RAMB36'] for r in rows):>8}"
        f"{sum(r['LUT'] for r in rows):>6}{sum(r['FF'] for r in rows):>6}"
    )


def timing(hw: HardwareConfig) -> dict:
    net = ant_net()
    steady, isolated = cycles.timestep_cycles(net, hw), cycles.control_step_cycles(net, hw)
    image = cycles.run_cycles(MNIST, hw, 4)
    return {
        "ant_step_cycles": steady,
        "ant_step_us": cycles.microseconds(steady, hw),
        "ant_isolated_step_cycles": isolated,
        "ant_isolated_step_us": cycles.microseconds(isolated, hw),
        "mnist_image_cycles": image,
        "mnist_fps": cycles.frames_per_second(image, hw),
    }


def measure(hw: HardwareConfig) -> dict:
    design = accelerator_design(AcceleratorGeometry.from_configs(ant_net(), hw))
    composed = estimate_composed(design)
    total = composed.total
    return {
        "design": design.name,
        "lanes": hw.lanes,
        "plasticity_pairs": hw.plasticity_pairs,
        "coeff_beats": hw.coeff_beats,
        "operators": {f"{kind}_l{latency}": n for (kind, latency), n in composed.counts.items()},
        "resources": figures(total),
        "rest": figures(composed.rest),
        "operator_units": {f"{k}_l{lat}": figures(u) for (k, lat), u in composed.units.items()},
        "longest_path_cells": composed.longest_path,
        "fits_xc7a35t": all(ok for *_, ok in fit_check(total, "xc7a35t")),
        "estimate_s": composed.seconds,
        "_composed": composed,
        **timing(hw),
    }


def table(rows: list[dict], board: HardwareConfig) -> str:
    lines = [
        "| P | pairs | beats | mul | add | LUT | FF | DSP | BRAM tiles | path (cells) | fits 35T "
        "| ant step µs (isolated) | MNIST fps |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|---:|---:|",
    ]
    for r in rows:
        ops = r["operators"]
        mark = " **(board)**" if _is_board(r, board) else ""
        res = r["resources"]
        lines.append(
            f"| {r['lanes']}{mark} | {r['plasticity_pairs']} | {r.get('coeff_beats', 1)} "
            f"| {sum(v for k, v in ops.items() if k.startswith('mul'))} "
            f"| {sum(v for k, v in ops.items() if k.startswith('add'))} | {res['LUT']:,} | {res['FF']:,} "
            f"| {res['DSP48E1']} | {res['BRAM tiles']:g} | {r['longest_path_cells']} "
            f"| {'yes' if r['fits_xc7a35t'] else 'no'} "
            f"| {r['ant_step_us']:.2f} ({r['ant_isolated_step_us']:.2f}) "
            f"| {r['mnist_fps']:.0f} |"
        )
    return "\n".join(lines)


def _is_board(row: dict, board: HardwareConfig) -> bool:
    return (row["lanes"], row["plasticity_pairs"], row.get("coeff_beats", 1)) == (
        board.lanes,
        board.plasticity_pairs,
        board.coeff_beats,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--lanes", type=int, nargs="+", default=[4, 8, 16])
    parser.add_argument("--pairs", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument(
        "--beats",
        type=int,
        nargs="+",
        default=[1],
        help="coefficient rows per weight word, those a pairs choice allows (default 1: the "
        "Pareto table; make bench-resources asks for 1 2 4)",
    )
    parser.add_argument("--flat", action="store_true", help="also synthesise the board default flat")
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    board = board_hardware()
    version = yosys_version()
    print(f"{version} synth_xilinx -family xc7, ant {ant_net().shape}, trace decay as a halving")
    rows = []
    for lanes in args.lanes:
        for pairs in args.pairs:
            for beats in (b for b in args.beats if b <= 4 // pairs):
                hw = HardwareConfig(lanes=lanes, plasticity_pairs=pairs, trace_halving=True, coeff_beats=beats)
                rows.append(measure(hw))
                r = rows[-1]
                print(
                    f"P={lanes:<3} pairs={pairs} beats={beats}: {r['resources']['LUT']:>7,} LUT "
                    f"{r['resources']['FF']:>6,} FF {r['resources']['DSP48E1']:>3} DSP "
                    f"{r['resources']['BRAM tiles']:>5g} BRAM tiles, ant step {r['ant_step_us']:.2f} µs "
                    f"({r['estimate_s']:.0f} s)",
                    flush=True,
                )
    print(table(rows, board))
    result = {
        "yosys": version,
        "net": ant_net().sizes,
        "board_default": board.to_dict(),
        "paper": PAPER,
        "paper_control_us": PAPER_CONTROL_US,
        "capacity_xc7a35t": figures(capacity("xc7a35t")),
        "configs": rows,
        "table_md": table(rows, board),
    }
    design = accelerator_design(AcceleratorGeometry.from_configs(ant_net(), board))
    memories = estimate_memories(design)
    result["board_memories"] = memory_table(memories)
    print_memories("board default", result["board_memories"])
    # the board default with its coefficients in other beats: what each memory costs then
    result["board_memories_by_beats"] = {}
    for beats in (b for b in args.beats if b != board.coeff_beats and b <= 4 // board.plasticity_pairs):
        other = dataclasses.replace(board, coeff_beats=beats)
        table_rows = memory_table(
            estimate_memories(accelerator_design(AcceleratorGeometry.from_configs(ant_net(), other)))
        )
        result["board_memories_by_beats"][str(beats)] = table_rows
        print_memories(f"board default with coeff_beats={beats}", table_rows)
    board_row = next((r for r in rows if _is_board(r, board)), None)
    if board_row:
        result["board_components"] = components(board, board_row.pop("_composed"), memories)
        print("board default by component:")
        for name, row in result["board_components"].items():
            print(f"  {name:<46}" + "  ".join(f"{k} {v:g}" for k, v in row.items()))
    for r in rows:
        r.pop("_composed", None)
    if args.flat:
        start = time.perf_counter()
        util = estimate_design(design, timeout=3600)
        flat = {"design": design.name, "resources": figures(util), "synthesis_s": time.perf_counter() - start}
        result["board_flat"] = flat
        print(
            f"board default, flat: {util.lut:,} LUT {util.ff:,} FF {util.dsp} DSP {util.bram_tile:g} BRAM tiles "
            f"({flat['synthesis_s']:.0f} s)"
        )
        print(f"{'resource':<12}{'ours':>10}{'paper':>10}{'xc7a35t':>10}  fits")
        for name, used, avail, fits in fit_check(util, "xc7a35t"):
            print(f"{name:<12}{used:>10g}{PAPER[name]:>10g}{avail:>10g}  {'yes' if fits else 'NO'}")
    if args.json:
        write_result(args.json, result)


if __name__ == "__main__":
    main()
