"""The device and the golden model stepped together on the same inputs: the one
comparison every RTL run shares (the accelerator check, the MNIST RTL evaluation, the
control episode on the RTL).

Each :meth:`Lockstep.step` runs one timestep on both and checks, in this order, the
RUN's answer (the counter when the outputs existed) against
:func:`fireflyp.cycles.answer_cycles`, the outputs bit for bit (any NaN equals any NaN:
:func:`fireflyp.golden.bit_differences`), and the device's cycle counter against the
cycle model's total. :meth:`Lockstep.check_state` compares W, V and traces; reading the
weights makes the device finish its pending last-layer update, which the model's total
then counts too. Every difference is kept as a :class:`Divergence` naming the timestep,
the quantity, the layer and the index; the runs decide whether to stop at the first.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fireflyp import cycles as cycle_model
from fireflyp.golden import F16, Golden, bit_differences

# what a Divergence can be of: the bits of a result, or the device's timing
BIT_QUANTITIES = ("outputs", "weights", "v", "traces")
TIMING_QUANTITIES = ("cycles", "answer")


@dataclasses.dataclass
class Divergence:
    step: int
    quantity: str  # one of BIT_QUANTITIES or TIMING_QUANTITIES (answer: the RUN response's counter)
    layer: int | None
    index: tuple
    rtl: object
    golden: object

    @property
    def of_bits(self) -> bool:
        return self.quantity in BIT_QUANTITIES

    def __str__(self) -> str:
        where = f"{self.quantity}" + (f"[{self.layer}]" if self.layer is not None else "")
        if self.quantity == "cycles":
            return f"timestep {self.step}: cycles: RTL {self.rtl} != model {self.golden}"
        if self.quantity == "answer":
            return f"timestep {self.step}: the RUN's answer came at cycle {self.rtl}, the model says {self.golden}"
        return f"timestep {self.step}: {where}{list(self.index)}: RTL {_show(self.rtl)} != golden {_show(self.golden)}"


def _show(value: object) -> str:
    half = np.asarray(value, F16)
    return f"{float(half):g} (0x{int(half.view(np.uint16)):04x})"


def first_difference(rtl: np.ndarray, golden: np.ndarray) -> tuple[int, ...] | None:
    """Index of the first element whose bits differ (NaN equals NaN), or None."""
    differ = bit_differences(rtl, golden)
    if not differ.any():
        return None
    return tuple(int(i) for i in np.argwhere(differ)[0])


def state_divergence(step: int, acc, golden: Golden) -> Divergence | None:
    """The first W, V or trace value where the device ``acc`` and ``golden`` differ after
    timestep ``step`` (``None``: every bit equal)."""
    for name in ("weights", "v", "traces"):
        for layer, (r, g) in enumerate(zip(getattr(acc, name), getattr(golden, name))):
            at = first_difference(r, g)
            if at is not None:
                return Divergence(step, name, layer, at[1:], r[at], g[at])
    return None


@dataclasses.dataclass(frozen=True)
class StepCycles:
    """One timestep's counts, device beside model, as totals since the episode's reset."""

    answer: int  # the RUN response: the counter when the outputs existed
    model_answer: int
    cycles: int  # the counter after the step (the update beside the last forward pass included)
    model_cycles: int
    # stream words the step moved (input, RUN, outputs; not the checks' reads), each way
    words_sent: int = 0
    words_received: int = 0


class Lockstep:
    """``acc`` (a :class:`~fireflyp.cosim.accelerator.Accelerator`) beside ``golden`` (a
    batch-1 :class:`~fireflyp.golden.Golden` of the same network and coefficients), one
    episode at a time. :attr:`divergences` holds every difference found, in order;
    :attr:`steps` each timestep's cycle counts."""

    def __init__(self, acc, golden: Golden, hw, *, plasticity: bool = True):
        self.acc, self.golden, self.hw, self.plasticity = acc, golden, hw, plasticity
        self._drain = cycle_model.epilogue_cycles(golden.net, hw, plasticity=plasticity)
        self._clear()

    def _clear(self) -> None:
        self.divergences: list[Divergence] = []
        self.steps: list[StepCycles] = []
        self.golden_outputs: np.ndarray = np.zeros((1, 0), F16)  # the golden model's outputs of the last step
        self.model_cycles = 0  # the cycle model's total since the reset
        self._pending = False  # a last-layer update the device has not finished yet

    def reset(self) -> None:
        """A new episode on both."""
        self.acc.reset()
        self.golden.reset()
        self._clear()

    @property
    def divergence(self) -> Divergence | None:
        """The first difference, or None."""
        return self.divergences[0] if self.divergences else None

    @property
    def bit_divergences(self) -> list[Divergence]:
        return [d for d in self.divergences if d.of_bits]

    def step(self, x: np.ndarray) -> np.ndarray:
        """One timestep of ``x`` ``(1, n0)`` on both; returns the device's outputs (the
        golden model's are :attr:`golden_outputs`)."""
        t = len(self.steps)
        words_before = self.acc.link_words
        y, y_golden = self.acc.step(x), self.golden.step(x)
        sent, received = (after - before for after, before in zip(self.acc.link_words, words_before))
        self.golden_outputs = y_golden
        net, hw, first = self.golden.net, self.hw, not self._pending
        active = [int(a[0]) for a in self.golden.active_inputs]
        model_answer = self.model_cycles + cycle_model.answer_cycles(
            net, hw, active, first=first, plasticity=self.plasticity
        )
        self.model_cycles += cycle_model.timestep_cycles(net, hw, active, first=first, plasticity=self.plasticity)
        self._pending = self._drain > 0
        if self.acc.answer != model_answer:
            self.divergences.append(Divergence(t, "answer", None, (), self.acc.answer, model_answer))
        at = first_difference(y, y_golden)
        if at is not None:
            self.divergences.append(Divergence(t, "outputs", None, at[1:], y[at], y_golden[at]))
        counted = self.acc.cycles
        if counted != self.model_cycles:
            self.divergences.append(Divergence(t, "cycles", None, (), counted, self.model_cycles))
        self.steps.append(StepCycles(int(self.acc.answer), model_answer, counted, self.model_cycles, sent, received))
        return y

    def check_state(self) -> Divergence | None:
        """W, V and traces after the last step, bit for bit; then the counter, which now
        counts the pending update the read made the device finish. Returns the first
        difference of the two checks (also kept in :attr:`divergences`), or None."""
        t = len(self.steps) - 1
        found = state_divergence(t, self.acc, self.golden)
        if found is not None:
            self.divergences.append(found)
        self.model_cycles += self._drain if self._pending else 0
        self._pending = False
        counted = self.acc.cycles
        if found is None and counted != self.model_cycles:
            found = Divergence(t, "cycles", None, (), counted, self.model_cycles)
            self.divergences.append(found)
        return found
