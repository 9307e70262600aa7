"""``fireflyp demo``: a plastic 784-1024-10 network on a few MNIST digits.

By default the network runs the shipped, trained plasticity rule
(``workloads/mnist/trained``); ``--random`` uses random coefficients instead. The
report shows what the FP16 golden model computes at each timestep, how the weights
grow from zero by the rule alone, and what the cycle model predicts for the
accelerator on exactly this activity.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import cycles
from ..config import HardwareConfig, NetworkConfig, board_hardware
from ..golden import COEFF_NAMES, F16, Golden
from ..workloads.mnist.network import MNIST_NET

PAPER_MNIST_FPS = 32.0
# Initial scales that make layer-1 neurons spike from the first images (docs/design.md §7).
DEMO_SCALES = ((0.01, 0.05, 0.01, 0.05), (1e-3, 0.01, 1e-3, 0.01))


def demo_coeffs(net: NetworkConfig, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    return [
        {name: (rng.standard_normal(net.layer_shape(l)) * s).astype(F16) for name, s in zip(COEFF_NAMES, scales)}
        for l, scales in enumerate(DEMO_SCALES)
    ]


@dataclasses.dataclass
class DemoResult:
    labels: np.ndarray  # (B,)
    outputs: np.ndarray  # (T, B, 10) layer-2 psums per timestep
    hidden_spikes: np.ndarray  # (T, B) spikes of layer 1 per timestep
    mean_abs_w: np.ndarray  # (T, L) mean |W| over the batch after each timestep
    max_abs_w: np.ndarray  # (T, L)
    step_cycles: np.ndarray  # (T, B) predicted cycles of each timestep per image
    image_cycles: np.ndarray  # (B,) predicted cycles per image, epilogue included
    hw: HardwareConfig
    net: NetworkConfig
    trained: bool = True

    @property
    def predictions(self) -> np.ndarray:
        return self.outputs.astype(np.float32).sum(axis=0).argmax(axis=1)

    @property
    def fps(self) -> float:
        return cycles.frames_per_second(float(self.image_cycles.mean()), self.hw)


def run_demo(
    n_images: int = 4,
    timesteps: int = 4,
    seed: int = 0,
    hw: HardwareConfig | None = None,
    progress: bool = True,
    trained: bool = True,
) -> DemoResult:
    from fireflyp.workloads.mnist import mnist_arrays, pixels_fp16
    from fireflyp.workloads.mnist.shipped import load_coeffs

    hw = hw or board_hardware()
    net = MNIST_NET
    images, labels = mnist_arrays(train=False)
    x = pixels_fp16(images[:n_images])
    coeffs = load_coeffs()[0] if trained else demo_coeffs(net, seed)
    golden = Golden(net, coeffs)
    golden.reset(batch=n_images)
    outputs, spikes, mean_w, max_w, active_per_step = [], [], [], [], []
    steps = range(timesteps)
    if progress:
        from tqdm import tqdm

        steps = tqdm(steps, desc="golden timesteps", unit="step", leave=False, disable=None)
    for _ in steps:
        outputs.append(golden.step(x))
        spikes.append(golden.active_inputs[1].copy())  # layer 2's events are layer 1's spikes
        mean_w.append([float(np.abs(w.astype(np.float32)).mean()) for w in golden.weights])
        max_w.append([float(np.abs(w.astype(np.float32)).max()) for w in golden.weights])
        active_per_step.append(np.stack(golden.active_inputs, axis=1))  # (B, L)
    activity = np.stack(active_per_step)  # (T, B, L)
    step_cycles = np.array(
        [
            [cycles.timestep_cycles(net, hw, activity[t, b], first=(t == 0)) for b in range(n_images)]
            for t in range(timesteps)
        ]
    )
    image_cycles = np.array([cycles.run_cycles(net, hw, list(activity[:, b])) for b in range(n_images)])
    return DemoResult(
        labels[:n_images].copy(),
        np.stack(outputs),
        np.stack(spikes),
        np.array(mean_w),
        np.array(max_w),
        step_cycles,
        image_cycles,
        hw,
        net,
        trained,
    )


def print_report(result: DemoResult, console=None) -> None:
    from rich.console import Console
    from rich.table import Table

    console = console or Console()
    net, hw = result.net, result.hw
    T, B, _ = result.outputs.shape
    console.print(
        f"[bold]FireFly-P golden model[/bold]: {'-'.join(map(str, net.sizes))} "
        f"({', '.join(net.neurons)}), λ={net.lam}, v_th={net.v_th}, "
        f"{'the shipped trained' if result.trained else 'random'} plasticity coefficients, "
        f"weights start at 0, {B} MNIST test digits, T={T}"
    )

    steps = Table(title="Per timestep (all digits)")
    for col in ("t", "hidden spikes / digit", "mean |W1|", "max |W1|", "mean |W2|", "max |W2|", "cycles / digit"):
        steps.add_column(col, justify="right")
    for t in range(T):
        steps.add_row(
            str(t + 1),
            f"{result.hidden_spikes[t].mean():.1f}",
            *(f"{v:.4g}" for pair in zip(result.mean_abs_w[t], result.max_abs_w[t]) for v in pair),
            f"{result.step_cycles[t].mean():,.0f}",
        )
    console.print(steps)

    outs = Table(title="Layer-2 outputs (linear readout) per timestep")
    outs.add_column("digit", justify="right")
    outs.add_column("label", justify="right")
    for t in range(T):
        outs.add_column(f"t={t + 1}: argmax (max)", justify="right")
    outs.add_column("prediction", justify="right")
    for b in range(B):
        cells = [f"{int(np.argmax(result.outputs[t, b]))} ({float(result.outputs[t, b].max()):.3g})" for t in range(T)]
        outs.add_row(str(b), str(int(result.labels[b])), *cells, str(int(result.predictions[b])))
    console.print(outs)

    lower = cycles.lower_bound_cycles(net, hw)
    console.print(
        f"Cycle model at P={hw.lanes}, {hw.clock_mhz:g} MHz: {result.image_cycles.mean():,.0f} cycles per image "
        f"({cycles.microseconds(result.image_cycles.mean(), hw):,.1f} µs) → [bold]{result.fps:,.0f} frames/s[/bold] "
        f"(paper: {PAPER_MNIST_FPS:g} FPS); lower bound (the update or the forward passes): "
        f"{lower:,} cycles per timestep."
    )
    correct = int((result.predictions == result.labels).sum())
    if result.trained:
        console.print(
            f"{correct}/{B} digits classified correctly by the learned rule alone "
            f"(the whole test set: `fireflyp mnist eval`, docs/mnist.md)."
        )
    else:
        console.print(
            "[dim]Random coefficients: the predictions mean nothing; drop --random for the trained rule.[/dim]"
        )
