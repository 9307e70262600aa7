"""Verbs of the accelerator itself: info, demo, convert, estimate, cosim, bitstream, report."""

from __future__ import annotations

import platform
import sys
from importlib import metadata
from pathlib import Path

from .. import __version__
from .arguments import (
    config_source,
    operator_latency,
    output_file,
    output_folder,
    positive,
    positive_float,
    test_images,
)
from .errors import EXIT_NO_VIVADO

BOARD_HW_HELP = (
    "a preset (board, two_stage, fast: fireflyp.config.HARDWARE_PRESETS) or HardwareConfig JSON "
    "(default: board, P = 8, 2 operator pairs per plasticity lane, lam = 0.5 built in, "
    "FP16 units at latency 6 / 7)"
)


def _cmd_info(args) -> int:
    from ..lock import DEFAULT_LOCK, LockError, differences, installed, read_lock
    from ..paths import cache_dir
    from ..provenance import PACKAGES
    from ..tools import SIMULATORS, VERILATOR_CHOICES, myhdl_vpi_path, tool_version, verilator
    from ..workloads.mnist.data import fetched_pickle

    print(f"fireflyp {__version__} (Python {platform.python_version()}, {sys.prefix})")
    for dist in PACKAGES:
        try:
            version = metadata.version(dist)
        except metadata.PackageNotFoundError:
            version = "not installed"
        print(f"  {dist:<12} {version}")
    try:
        drift = differences(read_lock(), installed())
        print(f"  lock         {'matches' if not drift else f'{len(drift)} package(s) differ'} ({DEFAULT_LOCK.name})")
    except LockError as err:
        print(f"  lock         {err}")
    print("simulators and tools:")
    for name in SIMULATORS:
        print(f"  {name:<12} {tool_version(name) or 'not found'}")
    used = verilator()
    for choice in VERILATOR_CHOICES:  # both installs, and which one FIREFLYP_VERILATOR (or the default) picks
        found = verilator(choice)
        mark = " (used)" if used and found and found.executable == used.executable else ""
        print(f"  {'  ' + choice:<12} {found.version().splitlines()[0] + mark if found else 'not installed'}")
    vpi = myhdl_vpi_path()
    print(f"  {'myhdl.vpi':<12} {vpi or 'not found (make builds it into .venv/lib/)'}")
    print("paths:")
    print(f"  cache        {cache_dir()}")
    pickle_state = "fetched" if fetched_pickle().is_file() else "not fetched: fireflyp mnist fetch"
    print(f"  mnist        {cache_dir('mnist')} (pickle {pickle_state})")
    return 0


def _cmd_demo(args) -> int:
    import dataclasses

    from ..config import hardware
    from ..app.demo import print_report, run_demo

    hw = hardware(args.hw)
    overrides = {
        name: value for name, value in (("lanes", args.lanes), ("clock_mhz", args.clock_mhz)) if value is not None
    }
    hw = dataclasses.replace(hw, **overrides) if overrides else hw
    # missing MNIST data (exit 6) and bad values (exit 2) end at main()'s boundary
    result = run_demo(n_images=args.images, timesteps=args.timesteps, seed=args.seed, hw=hw, trained=not args.random)
    print_report(result)
    if args.rtl != "none":
        from rich.console import Console

        from ..app.demo_rtl import print_cosim

        print_cosim(args.rtl, hw, Console(soft_wrap=True))
    return 0


def _accelerator_configs(args):
    """``--net``/``--hw`` of convert and estimate (defaults: the ant control net on the
    board configuration)."""
    from ..config import NetworkConfig, ant_net, hardware

    net = NetworkConfig.from_json(args.net) if args.net else ant_net()
    hw = hardware(args.hw)
    return net, hw


def _unit_design(args):
    """The FP16 unit named on the command line, or the whole accelerator for
    ``--net``/``--hw`` (:func:`_accelerator_configs`)."""
    if args.unit in ("accelerator", "board"):
        from ..hdl.accelerator import AcceleratorGeometry, accelerator_design
        from ..hdl.board import BoardConfig, Mmcm, board_design

        net, hw = _accelerator_configs(args)
        geo = AcceleratorGeometry.from_configs(net, hw)
        if args.unit == "accelerator":
            return accelerator_design(geo)
        board = BoardConfig(core_mhz=hw.clock_mhz)  # as `fireflyp bitstream` builds it
        return board_design(geo, board.clks_per_bit, Mmcm.for_frequency(board.clock_in_mhz, board.core_mhz))
    from ..hdl.units import unit_design

    return unit_design(args.unit, args.latency)


def _cmd_convert(args) -> int:
    from ..hdl.design import convert, lint
    from ..hdl.units import harness_only_ports, unexpected_warnings

    if args.testbench and args.unit != "accelerator":
        print(
            "fireflyp convert: --testbench is written for the accelerator (the units have "
            "`make verify-fp16-exhaustive`)",
            file=sys.stderr,
        )
        return 2
    design = _unit_design(args)
    if args.unit in ("accelerator", "board") and not args.flat:
        from ..hdl.hierarchy import convert_hierarchical

        path, modules = convert_hierarchical(design, args.out)
        print(f"wrote {path}: {design.name} and the {len(modules)} modules it instantiates")
        for module in modules:
            print(f"  {module.group:<8} {module.name} ({module.label})")
    else:
        path = convert(design, args.out)
        print(f"wrote {path}")
    if args.testbench:
        from ..cosim.testbench import accelerator_testbench

        net, hw = _accelerator_configs(args)
        bench = accelerator_testbench(net, hw, args.testbench, steps=args.testbench_steps)
        print(
            f"wrote {bench['testbench']} with {bench['commands'].name} ({bench['n_commands']} words) and "
            f"{bench['responses'].name} ({bench['n_responses']} words), a run checked against the golden model; "
            f"from that folder: iverilog -g2005 -o sim {bench['testbench'].name} {path.resolve()} && vvp sim; "
            f"under cocotb: python -m fireflyp.cosim.cocotb_replay {args.testbench} {path}"
        )
    if args.no_lint:
        return 0
    library = None
    if args.unit == "board":
        from ..hdl.board import PRIMITIVES_FOR_LINT

        library = PRIMITIVES_FOR_LINT
    try:
        warnings = lint(path, library)
    except FileNotFoundError as err:
        print(f"lint skipped: {err}", file=sys.stderr)
        return 0
    for w in warnings:
        print(w)
    if args.unit in ("accelerator", "board"):
        from ..hdl.accelerator import lint_waived

        real = [w for w in warnings if not lint_waived(w)]
    else:
        real = unexpected_warnings(warnings, args.unit, _latency(args))
    if real:
        print(f"verilator --lint-only -Wall: {len(real)} warning(s)", file=sys.stderr)
        return 1
    if args.unit in ("accelerator", "board"):
        note = " (waived: unused unit outputs and address bits, the FSM case; see lint_waived)" if warnings else ""
    else:
        expected = sorted(harness_only_ports(args.unit, _latency(args)))
        note = f" (expected: unused harness port(s) {expected})" if warnings else ""
    print(f"verilator --lint-only -Wall: clean{note}")
    return 0


def _latency(args) -> int:
    from ..hdl.units import DEFAULT_LATENCY

    return DEFAULT_LATENCY[args.unit] if args.latency is None else args.latency


def _cmd_estimate(args) -> int:
    from ..bitstream.yosys import estimate_design

    design = _unit_design(args)
    if args.by_component:
        return _print_components(args, design)
    util = _synthesised(estimate_design, design)
    if util is None:
        return 2
    print(f"{design.name}: {util.source}, family xc7")
    for name, value in util.rows():
        print(f"  {name:<14}{value:>8g}")
    if args.unit in ("accelerator", "board"):
        from ..bitstream.yosys import fit_check

        for name, used, avail, fits in fit_check(util, "xc7a35t"):
            print(f"  xc7a35t {name}: {used:g} of {avail:g} -> {'fits' if fits else 'DOES NOT FIT'}")
    if args.timing:
        _print_timing(args, design)
    return 0


def _synthesised(estimate, design):
    """``estimate(design)`` (a Yosys run), or None once the reason it could not run is printed."""
    try:
        return estimate(design)
    except (FileNotFoundError, RuntimeError) as err:
        print(f"fireflyp estimate: {err}", file=sys.stderr)
        return None


def _print_components(args, design) -> int:
    """``estimate --by-component``: the hierarchical synthesis, module by module, summed
    into the paper's Table I rows."""
    from ..bitstream.yosys import estimate_components

    if args.unit not in ("accelerator", "board"):
        print("fireflyp estimate: --by-component splits the accelerator or the board top", file=sys.stderr)
        return 2
    estimate = _synthesised(estimate_components, design)
    if estimate is None:
        return 2
    print(f"{design.name}: {estimate.source}, family xc7, hierarchy kept ({estimate.seconds:.0f} s)")
    print(estimate.table())
    return 0


def _print_timing(args, design) -> None:
    """The register-to-register estimate of :mod:`fireflyp.bitstream.timing` at each hop cost."""
    from ..bitstream.timing import estimate_design_timing, estimate_unit_timing

    if args.unit in ("accelerator", "board"):
        estimates = estimate_design_timing(design)
    else:
        estimates = estimate_unit_timing(args.unit, _latency(args))
    print(
        "  timing estimate (Artix-7 -1 cell delays of Yosys's cells_sim.v + a routing cost per net hop; "
        "an estimate until Vivado closes timing):"
    )
    for estimate in estimates:
        print(f"    {estimate.summary()}")
    worst = estimates[len(estimates) // 2].worst
    print(f"    longest path ({worst.hops} hops): {' -> '.join(worst.cells)}")


def _cmd_cosim(args) -> int:
    import numpy as np

    from ..config import NetworkConfig, ant_net, hardware
    from ..cosim.accelerator_check import compare, random_inputs
    from ..golden import random_coeffs
    from ..hdl.accelerator import AcceleratorGeometry

    net = NetworkConfig.from_json(args.net) if args.net else ant_net()
    hw = hardware(args.hw)
    AcceleratorGeometry.from_configs(net, hw)  # sizes the hardware cannot hold: refused before any allocation
    rng = np.random.default_rng(args.seed)
    coeffs = random_coeffs(net, rng)
    xs = random_inputs(rng, args.steps, net.sizes[0], args.inputs)
    result = compare(net, coeffs, hw, args.backend, xs, state_every_step=args.state_every_step, vcd=args.vcd)
    if args.json or args.junit:
        from ..cosim.ci_report import cosim_record, write_junit
        from ..provenance import write_result

        record = cosim_record(result, net=net, hw=hw, backend=args.backend, inputs=args.inputs, seed=args.seed)
        if args.json:
            print(f"wrote {write_result(args.json, record)}")
        if args.junit:
            print(f"wrote {write_junit(args.junit, record)}")
    sizes = net.shape
    if result.ok:
        print(
            f"{sizes} on {args.backend}, {args.steps} timesteps: outputs, W, V, traces bit-identical to the golden "
            f"model; device cycles {result.rtl_cycles:,} = model {result.model_cycles:,} ({result.wall_s:.1f} s)"
        )
    else:
        print(f"{sizes} on {args.backend}: first divergence at {result.divergence}", file=sys.stderr)
    if args.vcd:
        print(f"waveform: {args.vcd}.vcd")
    return 0 if result.ok else 1


def _cmd_bitstream(args) -> int:
    from ..bitstream.vivado import REPORTS, run_vivado, vivado_available, write_build
    from ..config import NetworkConfig, ant_net, hardware
    from ..hdl.board import BoardConfig

    net = NetworkConfig.from_json(args.net) if args.net else ant_net()
    hw = hardware(args.hw)
    built = write_build(net, hw, args.out, BoardConfig(core_mhz=hw.clock_mhz, baud=args.baud))
    m = built["mmcm"]
    print(
        f"wrote {built['verilog']}, board.xdc, build.tcl, program.tcl into {args.out} (top {built['top']}; MMCM "
        f"{m.f_in_mhz:g} MHz x {m.mult:g} / {m.divclk} / {m.out_div:g} = {m.f_out_mhz:g} MHz; UART {args.baud} baud)"
    )
    if not vivado_available():
        print(
            f"vivado is not on PATH: the folder is ready; run `cd {args.out} && vivado -mode batch -source "
            f"build.tcl`, then `fireflyp report --vivado {args.out}`",
            file=sys.stderr,
        )
        return EXIT_NO_VIVADO
    done = run_vivado(args.out)
    if done.returncode != 0:
        log = Path(args.out) / "vivado.log"
        failed = [line for line in log.read_text(errors="replace").splitlines() if "timing NOT met" in line]
        print(failed[0] if failed else f"vivado failed (exit {done.returncode}): see {log}", file=sys.stderr)
        return 1
    missing = [r for r in REPORTS if not (Path(args.out) / r).is_file()]
    if missing:
        print(f"vivado finished but did not write {missing}", file=sys.stderr)
        return 1
    return _report(results_folder(None), vivado=args.out)


def results_folder(asked) -> Path:
    """``--results``, else ``docs/results`` here, else the results this package was
    installed with (a checkout's ``docs/results``, a wheel's ``fireflyp/results``: the
    files ``report`` reads), so ``report`` works outside the repository's folder."""
    if asked is not None:
        return Path(asked)
    here = Path("docs/results")
    if here.is_dir():
        return here
    installed = Path(__file__).resolve().parents[1] / "results"  # the wheel's package data
    checkout = Path(__file__).resolve().parents[2] / "docs" / "results"
    return installed if installed.is_dir() else checkout


def _cmd_report(args) -> int:
    return _report(results_folder(args.results), vivado=args.vivado, top=args.top, out=args.out)


def _report(results, *, vivado=None, top=None, out=None) -> int:
    """Our figures beside the paper's (``fireflyp report``, and after a Vivado run)."""
    from ..app.report import gather, markdown, write
    from ..bitstream.discover import discover, relative
    from ..bitstream.reports import parse_hierarchical_utilization

    # a bad report or folder is a ValueError: main() reports it (exit 2)
    if not Path(results).is_dir():
        raise ValueError(f"{results}: results folder not found (--results names the folder of result JSON files)")
    run = discover(vivado, top) if vivado else None
    figures = gather(Path(results), run)
    if all(figure.ours is None for figure in figures):
        raise ValueError(
            f"{results}: holds none of the result files the report reads, and no Vivado reports were "
            "given: nothing measured to report (see docs/results/ for the files)"
        )
    if run is not None:
        print(f"Vivado reports under {run.root} (design {run.design or 'not named'}):")
        for kind, report in run.chosen.items():
            print(f"  {kind:<13} {report.describe(run.root)}")
        for path, why in run.passed_over:
            print(f"  passed over   {relative(path, run.root)}: {why}")
        missing = [k for k in ("utilization", "power", "timing") if k not in run.chosen]
        if missing:
            print(f"  no {', '.join(missing)} report found")
        print()
    from ..app import mnist_comparison, table_i

    print(markdown(figures), end="")
    chosen = run.chosen.get("hierarchical") if run is not None else None
    hierarchical = parse_hierarchical_utilization(chosen.path) if chosen is not None else None
    table_1 = table_i.rows(Path(results), hierarchical)
    print("\nResources by component against the paper's Table I:\n" + table_i.markdown(table_1), end="")
    table_ii = mnist_comparison.rows(Path(results))
    print("\nMNIST against the paper's Table II:\n" + mnist_comparison.markdown(table_ii), end="")
    if out:
        md, js = write(figures, Path(out), table_ii, table_1)
        print(f"wrote {md} and {js}")
    return 0


def add_parsers(sub) -> None:
    from ..config import BOARD_BAUD, ant_net
    from ..cosim.backends import BACKENDS  # the registry of simulators: the only list of their names

    net_help = f"NetworkConfig JSON (default: the ant controller, {ant_net().shape})"

    info = sub.add_parser("info", help="versions, simulators found, cache paths")
    info.set_defaults(func=_cmd_info)

    demo = sub.add_parser("demo", help="run a plastic 784-1024-10 network on MNIST digits and report")
    demo.add_argument("--images", type=test_images, default=4, help="MNIST test digits (default 4)")
    demo.add_argument("--timesteps", type=positive, default=4, help="timesteps per digit (default 4)")
    demo.add_argument("--random", action="store_true", help="random coefficients instead of the trained rule")
    demo.add_argument("--seed", type=int, default=0, help="seed of the random coefficients")
    demo.add_argument("--hw", type=config_source, help=BOARD_HW_HELP)
    demo.add_argument("--lanes", type=positive, default=None, help="processing elements P (default: --hw's)")
    demo.add_argument("--clock-mhz", type=positive_float, default=None, help="core clock (default: --hw's, 200)")
    demo.add_argument(
        "--rtl",
        choices=["all", "control", "none"],
        default="all",
        help="co-simulate the RTL on Verilator: ant and MNIST configs (all), ant only, or none",
    )
    demo.set_defaults(func=_cmd_demo)

    co = sub.add_parser("cosim", help="run the accelerator RTL beside the golden model on random inputs")
    co.add_argument("--net", type=config_source, help=net_help)
    co.add_argument("--hw", type=config_source, help=BOARD_HW_HELP)
    co.add_argument("--backend", choices=BACKENDS, default="verilator")
    co.add_argument("--steps", type=positive, default=5)
    co.add_argument("--inputs", choices=["mixed", "spikes", "values"], default="mixed")
    co.add_argument("--seed", type=int, default=0)
    co.add_argument(
        "--state-every-step",
        action="store_true",
        help="read W, V, traces after every step (drains the pending update each time)",
    )
    co.add_argument("--vcd", help="myhdl backend: write the waveform to VCD.vcd for GTKWave")
    co.add_argument(
        "--json", type=output_file, help="write the outcome (pass/fail per timestep, first divergence, cycles) here"
    )
    co.add_argument("--junit", type=output_file, help="write a JUnit XML report here (a test case per timestep) for CI")
    co.set_defaults(func=_cmd_cosim)
    bit = sub.add_parser(
        "bitstream",
        help="Verilog, XDC and Vivado Tcl for the Cmod A7-35T; runs Vivado if present "
        f"(exit {EXIT_NO_VIVADO} when it is not)",
    )
    bit.add_argument("--net", type=config_source, help=net_help)
    bit.add_argument("--hw", default=None, type=config_source, help=BOARD_HW_HELP)
    bit.add_argument("--out", required=True, help="build folder", type=output_folder)
    bit.add_argument("--baud", type=positive, default=BOARD_BAUD, help=f"UART baud rate (default {BOARD_BAUD:,})")
    bit.set_defaults(func=_cmd_bitstream)
    rep = sub.add_parser("report", help="our measured figures beside the paper's, each with its source")
    rep.add_argument(
        "--results", default=None, help="folder of result JSON files (default: docs/results here, else the checkout's)"
    )
    rep.add_argument(
        "--vivado",
        default=None,
        help="a Vivado report, run folder (impl_1, synth_1) or project folder: reports are found by "
        "their contents, routed over placed over synthesized, newest first",
    )
    rep.add_argument("--top", default=None, help="the design to report when the folder holds several")
    rep.add_argument("--out", default=None, help="write report.md and report.json here", type=output_folder)
    rep.set_defaults(func=_cmd_report)

    from ..hdl.units import UNITS

    for verb, helptext, func in (
        ("convert", "convert an FP16 unit or the accelerator to Verilog and lint it", _cmd_convert),
        ("estimate", "Yosys synth_xilinx resource estimate of an FP16 unit or the accelerator", _cmd_estimate),
    ):
        cmd = sub.add_parser(verb, help=helptext)
        cmd.add_argument(
            "unit",
            choices=[*UNITS, "accelerator", "board"],
            help="an FP16 unit, the whole accelerator, or the Cmod A7 board top around it",
        )
        cmd.add_argument("--net", type=config_source, help=f"accelerator: {net_help}")
        cmd.add_argument("--hw", type=config_source, help=f"accelerator: {BOARD_HW_HELP}")
        cmd.add_argument(
            "--latency", type=operator_latency, default=None, help="pipeline registers (default: the unit's)"
        )
        if verb == "estimate":
            cmd.add_argument(
                "--timing",
                action="store_true",
                help="also estimate the worst register-to-register path and Fmax (flat synthesis)",
            )
            cmd.add_argument(
                "--by-component",
                action="store_true",
                help="accelerator/board: synthesise the hierarchical Verilog and give each module's "
                "resources and the paper's Table I rows (forward, update, others)",
            )
        if verb == "convert":
            cmd.add_argument("--out", required=True, help="output folder", type=output_folder)
            cmd.add_argument("--no-lint", action="store_true", help="skip verilator --lint-only -Wall")
            cmd.add_argument(
                "--flat",
                action="store_true",
                help="accelerator/board: one flat module (what the co-simulations run) instead of a "
                "top instantiating its engines, neuron units, scheduler, host port and memories",
            )
            cmd.add_argument(
                "--testbench",
                type=output_folder,
                default=None,
                help="accelerator: also write a self-checking Verilog testbench here, with the "
                "vectors of a run checked against the golden model (Icarus, Verilator, xsim)",
            )
            cmd.add_argument("--testbench-steps", type=positive, default=3, help="timesteps of that run")
        cmd.set_defaults(func=func)
