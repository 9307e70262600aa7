"""Run the RTL beside the golden model and report the first divergence.

``compare(net, coeffs, hw, backend, xs)`` steps both through the inputs ``xs``
(``(T, n0)`` float16) and checks, after every timestep, the outputs and (with
``state_every_step``) the weights, V and traces bit for bit (any NaN equals any
NaN), and the device's cycle counter against :mod:`fireflyp.cycles`. Reading the
weights makes the device drain its pending last-layer update, so with
``state_every_step`` every step runs without the cross-timestep overlap; without
it, only the outputs are read until the end, and the steps overlap as in a run.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from fireflyp import cycles as cycle_model
from fireflyp.golden import F16, Golden, bit_differences

from .accelerator import Accelerator


@dataclasses.dataclass
class Divergence:
    step: int
    quantity: str           # outputs, weights, v, traces, cycles or answer (the RUN response's counter)
    layer: int | None
    index: tuple
    rtl: object
    golden: object

    def __str__(self) -> str:
        where = f"{self.quantity}" + (f"[{self.layer}]" if self.layer is not None else "")
        if self.quantity == "cycles":
            return f"timestep {self.step}: cycles: RTL {self.rtl} != model {self.golden}"
        if self.quantity == "answer":
            return f"timestep {self.step}: the RUN's answer came at cycle {self.rtl}, the model says {self.golden}"
        return (f"timestep {self.step}: {where}{list(self.index)}: RTL {_show(self.rtl)} != golden "
                f"{_show(self.golden)}")


@dataclasses.dataclass
class Comparison:
    steps: int
    divergence: Divergence | None
    rtl_cycles: int
    model_cycles: int
    wall_s: float

    @property
    def ok(self) -> bool:
        return self.divergence is None


def _show(value) -> str:
    value = np.asarray(value, F16)
    return f"{float(value):g} (0x{int(value.view(np.uint16)):04x})"


def first_difference(rtl: np.ndarray, golden: np.ndarray):
    """Index of the first element whose bits differ (NaN equals NaN), or None."""
    differ = bit_differences(rtl, golden)
    if not differ.any():
        return None
    return tuple(int(i) for i in np.argwhere(differ)[0])


def state_divergence(step, acc, golden) -> Divergence | None:
    """The first W, V or trace value where the device ``acc`` and ``golden`` differ after
    timestep ``step`` (``None``: every bit equal); the MNIST evaluation's final-state check too."""
    for name in ("weights", "v", "traces"):
        for layer, (r, g) in enumerate(zip(getattr(acc, name), getattr(golden, name))):
            at = first_difference(r, g)
            if at is not None:
                return Divergence(step, name, layer, at[1:], r[at], g[at])
    return None


def compare(net, coeffs, hw, backend: str, xs: np.ndarray, *, state_every_step: bool = True,
            plasticity: bool = True, vcd: str | None = None, accelerator: Accelerator | None = None) -> Comparison:
    """Step the golden model and the RTL through ``xs``; stop at the first divergence."""
    xs = np.asarray(xs, F16)
    golden = Golden(net, coeffs, plasticity=plasticity)
    acc = accelerator or Accelerator(net, coeffs, hw, backend, plasticity=plasticity, vcd=vcd)
    drain = cycle_model.epilogue_cycles(net, hw, plasticity=plasticity)
    start = time.perf_counter()
    expected, divergence, pending = 0, None, False
    try:
        acc.reset()
        for t, x in enumerate(xs):
            y = acc.step(x[None])
            y_golden = golden.step(x[None])
            active = [int(a[0]) for a in golden.active_inputs]
            answer = expected + cycle_model.answer_cycles(net, hw, active, first=not pending, plasticity=plasticity)
            expected += cycle_model.timestep_cycles(net, hw, active, first=not pending, plasticity=plasticity)
            pending = drain > 0
            if acc.answer != answer:
                divergence = Divergence(t, "answer", None, (), acc.answer, answer)
                break
            at = first_difference(y, y_golden)
            if at is not None:
                divergence = Divergence(t, "outputs", None, at[1:], y[at], y_golden[at])
                break
            if acc.cycles != expected:
                divergence = Divergence(t, "cycles", None, (), acc.cycles, expected)
                break
            if state_every_step or t == len(xs) - 1:
                divergence = state_divergence(t, acc, golden)
                expected += drain if pending else 0
                pending = False
                if divergence is None and acc.cycles != expected:
                    divergence = Divergence(t, "cycles", None, (), acc.cycles, expected)
                if divergence is not None:
                    break
        rtl_cycles = acc.cycles
    finally:
        if accelerator is None:
            acc.close()
    return Comparison(len(xs), divergence, rtl_cycles, expected, time.perf_counter() - start)


def random_inputs(rng: np.random.Generator, steps: int, n0: int, kind: str = "mixed") -> np.ndarray:
    """Test inputs: ``spikes`` (0/1), ``values`` (signed fp16, some zeros), or
    ``mixed`` (spikes, values, ±0 and the odd inf/NaN)."""
    shape = (steps, n0)
    spikes = (rng.random(shape) < 0.5).astype(F16)
    if kind == "spikes":
        return spikes
    values = (rng.standard_normal(shape) * (rng.random(shape) < 0.7)).astype(F16)
    if kind == "values":
        return values
    pick = rng.integers(0, 4, shape)
    mixed = np.where(pick == 0, spikes, np.where(pick == 1, values, np.where(pick == 2, F16(-0.0), F16(1.0))))
    specials = rng.random(shape) < 0.02
    mixed[specials] = rng.choice(np.array([np.inf, -np.inf, np.nan], F16), specials.sum())
    return mixed.astype(F16)
