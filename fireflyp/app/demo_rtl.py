"""The demo's co-simulation part: the accelerator RTL on Verilator beside the
golden model, for the ant control config and for the MNIST config."""

from __future__ import annotations

import numpy as np

from .. import cycles
from ..config import HardwareConfig, ant_net
from ..golden import random_coeffs

ANT = ant_net()


def control_cosim(hw: HardwareConfig, steps: int = 5, seed: int = 0) -> dict:
    from ..cosim.accelerator_check import compare, random_inputs

    rng = np.random.default_rng(seed)
    coeffs = random_coeffs(ANT, rng)
    result = compare(
        ANT, coeffs, hw, "verilator", random_inputs(rng, steps, ANT.sizes[0], "values"), state_every_step=False
    )
    return {
        "net": "ant " + ANT.shape,
        "steps": steps,
        "ok": result.ok,
        "divergence": str(result.divergence or ""),
        "rtl_cycles": result.rtl_cycles,
        "model_cycles": result.model_cycles,
        "cycles_per_step": (result.rtl_cycles - cycles.epilogue_cycles(ANT, hw)) / steps,
    }


def mnist_cosim(hw: HardwareConfig) -> dict:
    from ..workloads.mnist.evaluate import evaluate

    result = evaluate(backend="verilator", limit=1, hw=hw, progress=False)
    return {
        "net": "mnist 784-1024-10",
        "ok": result.predictions_match_golden and not result.state_mismatches,
        "correct": result.correct,
        "timesteps": result.timesteps,
        "rtl_cycles": result.cycles_per_image,
        "model_match": result.model_cycles_match,
        "fps": result.fps,
    }


def print_cosim(which: str, hw: HardwareConfig, console) -> None:
    from ..cosim.backends import SimulatorNotFound

    console.print(
        f"[bold]Co-simulation[/bold]: the accelerator RTL on Verilator (P={hw.lanes}) beside the golden "
        "model (the first run builds each model, a minute or two)"
    )
    try:
        c = control_cosim(hw)
        verdict = "[green]bit-identical[/green]" if c["ok"] else f"[red]DIVERGED[/red]: {c['divergence']}"
        console.print(
            f"  {c['net']}, {c['steps']} timesteps: outputs, W, V, traces {verdict}; device cycles "
            f"{c['rtl_cycles']:,} = model {c['model_cycles']:,}: {c['rtl_cycles'] == c['model_cycles']}; "
            f"{c['cycles_per_step']:,.0f} cycles/step = {cycles.microseconds(c['cycles_per_step'], hw):.2f} "
            f"µs at {hw.clock_mhz:g} MHz (paper: 8 µs)"
        )
        if which == "all":
            m = mnist_cosim(hw)
            verdict = "[green]bit-identical[/green]" if m["ok"] else "[red]DIVERGED[/red]"
            console.print(
                f"  {m['net']}, test image 0, T={m['timesteps']}: prediction and final state {verdict} "
                f"({'right' if m['correct'] else 'wrong'} digit); device cycles {m['rtl_cycles']:,.0f} "
                f"(model equal: {m['model_match']}) → {m['fps']:,.0f} frames/s"
            )
    except SimulatorNotFound as err:
        console.print(f"  skipped: {err}")
