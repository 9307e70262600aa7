"""Run the RTL beside the golden model and report the first divergence.

``compare(net, coeffs, hw, backend, xs)`` steps both through the inputs ``xs``
(``(T, n0)`` float16) in a :class:`~fireflyp.cosim.lockstep.Lockstep` and checks,
after every timestep, the RUN's answer, the outputs and the cycle counter, and (with
``state_every_step``) the weights, V and traces bit for bit (any NaN equals any NaN).
Reading the weights makes the device drain its pending last-layer update, so with
``state_every_step`` every step runs without the cross-timestep overlap; without it,
only the outputs are read until the end, and the steps overlap as in a run.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from fireflyp.golden import F16, Golden

from .accelerator import Accelerator
from .lockstep import Divergence, Lockstep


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


def compare(
    net,
    coeffs,
    hw,
    backend: str,
    xs: np.ndarray,
    *,
    state_every_step: bool = True,
    plasticity: bool = True,
    vcd: str | None = None,
    accelerator: Accelerator | None = None,
) -> Comparison:
    """Step the golden model and the RTL through ``xs``; stop at the first divergence."""
    xs = np.asarray(xs, F16)
    golden = Golden(net, coeffs, plasticity=plasticity)
    acc = accelerator or Accelerator(net, coeffs, hw, backend, plasticity=plasticity, vcd=vcd)
    lockstep = Lockstep(acc, golden, hw, plasticity=plasticity)
    start = time.perf_counter()
    try:
        lockstep.reset()
        for t, x in enumerate(xs):
            lockstep.step(x[None])
            if lockstep.divergence is None and (state_every_step or t == len(xs) - 1):
                lockstep.check_state()
            if lockstep.divergence is not None:
                break
        rtl_cycles = acc.cycles
    finally:
        if accelerator is None:
            acc.close()
    return Comparison(len(xs), lockstep.divergence, rtl_cycles, lockstep.model_cycles, time.perf_counter() - start)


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
