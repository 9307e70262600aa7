"""The Pareto grid at the board default's registers: each shape (lanes P × plasticity
operator pairs) synthesised flat once, its resources and its estimated clock from that one
netlist, its cycles from the cycle model, and the µs and frames/s at the clock it reaches.

    python benchmarks/pareto.py [--lanes 4 8 16] [--pairs 1 2 4] [--json docs/results/pareto.json]

Every shape runs the ant controller (``fireflyp.config.ant_net``) with the board default's latencies (FP16
adder 6, multiplier 7, registered block-RAM reads and start lines:
``fireflyp.config.board_shape``). Per shape: ``synth_xilinx -family xc7 -flatten`` of the
converted top (the locked Yosys, one run: its cells are the resources, its ``write_json``
netlist the input of :mod:`fireflyp.bitstream.timing`, at the three routing costs per
hop); the cycle model's ant step with every input active (its RUN answer, and the
timestep's whole), the isolated step, and an MNIST image (784-1024-10, T = 4, every input
active). µs and frames/s are given at the estimated Fmax at 0.30 ns per hop, the range at
0.20 / 0.45 beside: estimates until Vivado closes timing.

A flat synthesis takes 4 to 20 minutes a shape here; the JSON is written after each, and a
re-run with the same code and ``--json`` keeps the shapes already done (so a stopped run
resumes). ``--table JSON [--episodes EPISODES_JSON]`` prints the table of a finished run,
with the shipped ant rule's RTL episode (``benchmarks/pareto_episodes.py``) answered at
each shape's estimated clock.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from resources import figures

from fireflyp import cycles
from fireflyp.bitstream.timing import HOP_COSTS_NS, QUOTED_HOP_NS, design_netlist, estimate_timing, netlist_cells
from fireflyp.bitstream.yosys import fit_check, utilization_from_cells
from fireflyp.config import HardwareConfig, NetworkConfig, ant_net, board_hardware, board_shape
from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design
from fireflyp.provenance import git_state, provenance, write_result
from fireflyp.readers import read_json
from fireflyp.tools import yosys_version

MNIST = NetworkConfig(sizes=[784, 1024, 10], neurons=["lif", "linear"])
MNIST_STEPS = 4
TIMING_FIELDS = ("per_hop_ns", "worst_ns", "fmax_mhz", "worst", "missing_5ns", "endpoints")


def model_cycles(hw: HardwareConfig) -> dict:
    """The cycle model's figures for ``hw`` (equal to the RTL's counter on every configuration tested)."""
    net = ant_net()
    return {
        "ant_answer_cycles": cycles.answer_cycles(net, hw),
        "ant_step_cycles": cycles.timestep_cycles(net, hw),
        "ant_isolated_step_cycles": cycles.control_step_cycles(net, hw),
        "mnist_image_cycles": cycles.run_cycles(MNIST, hw, MNIST_STEPS),
    }


def at_clock(counts: dict, fmax_mhz: float) -> dict:
    """µs per ant step and MNIST frames/s at ``fmax_mhz``."""
    us = {name.replace("_cycles", "_us"): n / fmax_mhz for name, n in counts.items() if name.startswith("ant")}
    return {**us, "mnist_fps": fmax_mhz * 1e6 / counts["mnist_image_cycles"]}


def measure(hw: HardwareConfig) -> dict:
    began = time.perf_counter()
    design = accelerator_design(AcceleratorGeometry.from_configs(ant_net(), hw))
    netlist = design_netlist(design, timeout=3 * 3600)
    util = utilization_from_cells(netlist_cells(netlist, design.name), source=f"{yosys_version()} synth_xilinx")
    estimates = [estimate_timing(netlist, hop, top=design.name) for hop in HOP_COSTS_NS]
    counts = model_cycles(hw)
    fmax = {f"{e.per_hop_ns:.2f}": round(e.fmax_mhz, 1) for e in estimates}
    quoted = fmax[f"{QUOTED_HOP_NS:.2f}"]
    return {
        "lanes": hw.lanes,
        "plasticity_pairs": hw.plasticity_pairs,
        "hardware": hw.to_dict(),
        "design": design.name,
        "resources": figures(util),
        "fits_xc7a35t": all(ok for *_, ok in fit_check(util, "xc7a35t")),
        "fmax_mhz": fmax,
        "timing": [{key: e.to_dict()[key] for key in TIMING_FIELDS} for e in estimates],
        **counts,
        "at_estimated_clock": at_clock(counts, quoted),
        "at_clock_range": {hop: at_clock(counts, mhz) for hop, mhz in fmax.items()},
        "seconds": round(time.perf_counter() - began, 1),
    }


def table(rows: list[dict], episodes: dict | None = None) -> str:
    """The Pareto table in Markdown; ``episodes``: (P, pairs) -> the shipped ant rule's RTL
    episode at that shape (``benchmarks/pareto_episodes.py``), for its mean answer at the
    shape's estimated clock."""
    board = board_hardware()
    episode_head = " | episode answer µs (RTL)" if episodes else ""
    lines = [
        "| P | pairs | LUT | FF | DSP | BRAM tiles | fits 35T | Fmax MHz (0.20 / **0.30** / 0.45 ns per hop) "
        f"| ant answer µs | ant step µs (isolated){episode_head} | MNIST frames/s |",
        "|---:|---:|---:|---:|---:|---:|:---:|---|---:|---:|" + ("---:|" if episodes else "") + "---:|",
    ]
    quoted = HOP_COSTS_NS.index(QUOTED_HOP_NS)
    for r in rows:
        res, f, at = r["resources"], r["fmax_mhz"], r["at_estimated_clock"]
        shape = (r["lanes"], r["plasticity_pairs"])
        mark = " **(board)**" if shape == (board.lanes, board.plasticity_pairs) else ""
        hops = [f"{f[f'{h:.2f}']:.1f}" for h in HOP_COSTS_NS]
        hops[quoted] = f"**{hops[quoted]}**"
        episode = ""
        if episodes:
            e = episodes.get(shape)
            episode = f" | {e['answer_cycles_mean'] / f[f'{QUOTED_HOP_NS:.2f}']:.2f}" if e else " | —"
        lines.append(
            f"| {r['lanes']}{mark} | {r['plasticity_pairs']} | {res['LUT']:,} | {res['FF']:,} | {res['DSP48E1']} "
            f"| {res['BRAM tiles']:g} | {'yes' if r['fits_xc7a35t'] else 'no'} | {' / '.join(hops)} "
            f"| {at['ant_answer_us']:.2f} | {at['ant_step_us']:.2f} ({at['ant_isolated_step_us']:.2f}){episode} "
            f"| {at['mnist_fps']:.0f} |"
        )
    return "\n".join(lines)


def episodes_by_shape(path: str) -> dict:
    """(P, pairs) -> row of a ``pareto_episodes.py`` JSON; only rows run at the board's
    latencies (the shapes this table times) and bit-identical to the golden model."""
    rows = read_json(path, "Pareto RTL episodes")["configs"]
    kept = {}
    for row in rows:
        hw = row.get("hardware")
        # (read as a config, so that a field added since, at its default, still matches)
        shape = board_shape(row["lanes"], row["plasticity_pairs"])
        if hw and HardwareConfig.from_dict(hw) == shape and row["bit_identical"]:
            kept[(row["lanes"], row["plasticity_pairs"])] = row
    return kept


def resumable(path: str | None) -> tuple[dict | None, dict]:
    """The provenance and rows of an earlier run of the same code at ``path``, else (None, {})."""
    if not path or not Path(path).is_file():
        return None, {}
    earlier = read_json(path, "Pareto results")
    record = earlier.get("provenance", {})
    state = git_state()
    same_code = state["commit"] is not None and not state["dirty"] and record.get("commit") == state["commit"]
    if not same_code or record.get("dirty"):
        return None, {}  # other code: start afresh
    return record, {(r["lanes"], r["plasticity_pairs"]): r for r in earlier.get("configs", [])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--lanes", type=int, nargs="+", default=[4, 8, 16])
    parser.add_argument("--pairs", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--json", help="write the figures here (after each shape; a re-run resumes)")
    parser.add_argument("--table", metavar="JSON", help="print the table of an earlier run's JSON; measure nothing")
    parser.add_argument("--episodes", metavar="JSON", help="with --table: pareto_episodes.py's JSON, for a column")
    args = parser.parse_args()
    if args.table:
        rows = read_json(args.table, "Pareto results")["configs"]
        print(table(rows, episodes_by_shape(args.episodes) if args.episodes else None))
        return
    record, done = resumable(args.json)
    record = record or provenance()
    grid = [(lanes, pairs) for lanes in args.lanes for pairs in args.pairs]
    version = yosys_version()
    print(
        f"{version} synth_xilinx -flatten, ant {ant_net().shape} at the board default's latencies; "
        f"{len(done)} shapes kept"
    )
    for n, (lanes, pairs) in enumerate(grid, 1):
        if (lanes, pairs) not in done:
            done[(lanes, pairs)] = measure(board_shape(lanes, pairs))
        r = done[(lanes, pairs)]
        print(
            f"[{n}/{len(grid)}] P={lanes:<3} pairs={pairs}: {r['resources']['LUT']:>7,} LUT "
            f"{r['resources']['DSP48E1']:>3} DSP, "
            + " / ".join(f"{v:.1f}" for v in r["fmax_mhz"].values())
            + f" MHz, ant answer {r['at_estimated_clock']['ant_answer_us']:.2f} µs ({r['seconds']:.0f} s)",
            flush=True,
        )
        if args.json:
            rows = [done[c] for c in grid if c in done]
            write_result(
                args.json,
                {"yosys": version, "net": ant_net().sizes, "configs": rows, "table_md": table(rows)},
                record=record,
            )
    print(table([done[c] for c in grid]))


if __name__ == "__main__":
    main()
