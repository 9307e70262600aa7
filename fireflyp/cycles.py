"""Analytic cycle model of the FireFly-P schedule.

The RTL is held to these numbers exactly (docs/design.md §5), so every term below names the
piece of hardware that spends the cycles. Every term is pinned by the RTL: the
device's own cycle counter equals these predictions on every configuration the
tests run (``tests/test_accelerator.py``, three simulators).

Engines, per weight layer with ``n_in`` inputs, ``n_out`` outputs and ``P`` lanes:

* **Forward engine** (psum-stationary): the outputs form ``ceil(n_out / P)`` tiles
  of ``P`` neurons, one per lane. A psum accumulates sequentially (the numeric
  contract forbids reassociation), so a lane can add into the same neuron only
  once per adder latency ``k``; the psum unit therefore interleaves groups of
  ``k`` tiles (or, with ``HardwareConfig.wide_groups``, of :func:`group_width`
  ``m >= k``, the sums circulating through ``m - k`` registers more), one tile per
  cycle, and visits only the non-zero inputs (events). Each group costs its width in
  cycles per event (bubbles where the last group has fewer tiles), and at least one
  event slot even when no input is active.
  The neuron unit starts with the psum unit and walks the neurons one per cycle
  (neuron dynamics, trace update, the next layer's event list in ascending order),
  each tile as soon as its sums are written, so it trails the pass: a group's tiles are
  written together, after its last event, and the walk holds at a group's first tile
  until then (:func:`walk_overlap`); then it drains.
* **Plasticity engine**: every synapse updates every timestep (the δ term makes the
  update dense), ``P`` synapses every ``4 / plasticity_pairs`` cycles (the lanes'
  operators take turns on the rule's four products and four sums):
  ``ceil(n_out / P) * n_in * interval`` cycles plus the pipeline drain.

* **Input stage**: a ``linear`` neuron walk over the ``n0`` inputs (input trace,
  layer 0's event list) before layer 0's psum; with a dense input
  (``NetworkConfig.dense_input``) it lists every input and the psum pass over all of
  them starts :func:`dense_pass_delay` cycles after it, so the stage hides under it.

Schedule of one timestep (the paper's pipelined phases, generalised to ``L``
layers): phase ``l`` runs ``F_l`` (forward of layer ``l``) beside ``U_{l-1}`` (the
update of the previous layer, whose traces ``F_l``'s predecessor has just
produced); phase 1 runs the input stage and ``F_1`` beside ``U_L`` of the
*previous* timestep. A phase lasts as long as its longer engine; the next starts
in the cycle the last engine of this one is done. With ``L = 1`` forward and
update share one weight memory and run one after the other. With
``HardwareConfig.early_update`` ``U_1`` (layer 0's update) starts inside phase 1, once the
plasticity engine is free and layer 0's walk has written its first tile's traces
(:func:`first_tile_traces`), and the next phase waits for it (``Phase.ahead``).

``first=True`` is a timestep with no update of the previous one pending: after a
reset, or after the device drained it (it does so before the host reads weights
or writes coefficients or config). The drain (``epilogue_cycles``) is ``U_L``
alone; a run of timesteps the host reads state after ends with it.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from . import config
from .config import NEURON_KINDS, HardwareConfig, NetworkConfig
from .rule_schedule import RuleSchedule, rule_schedule


# --- per-unit latencies (pipeline fill and drain, in cycles) --------------------------


def psum_latency(hw: HardwareConfig) -> int:
    """From the last psum slot issued to its sum written: event-list read and
    weight read (one block-RAM read each), multiply, the last add. Pinned by the
    RTL's psum unit (``hdl/psum.py``, ``tests/test_psum.py``)."""
    return 2 * hw.mem_latency + hw.mul_latency + hw.add_latency


def neuron_cycles(n_out: int, hw: HardwareConfig, neuron: str = "lif") -> int:
    """Cycles of the neuron and trace unit, ``start`` to ``done``: one neuron per
    cycle, then the drain. A neuron's memories answer ``mem_latency`` (R) cycles after
    it is issued; its output ``a`` is known ``R + add`` cycles after issue (``lif``:
    ``V + I``, then the halving and compare, with a register of their own where
    ``mul > add``) or R (``linear``); the trace add starts when both ``a`` and ``λ·S``
    (issued at cycle R) are there and takes ``add`` more. Pinned by the RTL
    (``hdl/neuron.py``, ``tests/test_neuron.py``)."""
    return n_out + trace_start(hw, neuron) + hw.add_latency


def trace_start(hw: HardwareConfig, neuron: str = "lif") -> int:
    """Cycles from a neuron's issue to its trace add, where its output also goes into
    the next layer's event list: both ``a`` (``R - 1`` plus the kind's output latency)
    and ``λ·S`` (``R + mul``) are there."""
    R = hw.mem_latency
    a_ready = NEURON_KINDS[neuron].output_latency(hw.add_latency, hw.mul_latency) + R - 1
    return max(a_ready, R + hw.mul_latency)


def input_cycles(n0: int, hw: HardwareConfig) -> int:
    """The input stage: a ``linear`` neuron unit over the ``n0`` inputs that
    updates the input trace and writes layer 0's event list (``hdl/accelerator.py``)."""
    return neuron_cycles(n0, hw, "linear")


def dense_pass_delay(hw: HardwareConfig) -> int:
    """With a dense input (``NetworkConfig.dense_input``): from the input stage's start to
    layer 0's psum pass. The stage issues input ``e`` in cycle ``1 + e`` and lists it at its
    trace start; the pass starts the cycle after input 0 is listed and reads entry ``e``
    ``e * m`` cycles after entry 0 (``m >= k``, :func:`group_width`), so every entry is
    there before it is read."""
    return 1 + trace_start(hw, "linear")


def update_latency(hw: HardwareConfig) -> int:
    """Drain of the plasticity engine after its last word's issue period: the
    memory read, then the lane's schedule up to the write of ``W + Δ`` (with four
    operator pairs: ``S·S`` and ``α·p``, two adder-tree levels and ``W + Δ``, i.e.
    two multiplies and three adds); the clip is combinational and the write is the
    last cycle. A word issues over ``interval`` cycles and its operands are read in
    the first, so ``interval - 1`` of them overlap the drain. Pinned by the RTL
    (``hdl/plasticity.py``, ``tests/test_accelerator.py``)."""
    schedule = _rule_schedule(hw)
    return hw.mem_latency + schedule.write - (schedule.interval - 1)


def _rule_schedule(hw: HardwareConfig) -> RuleSchedule:
    return rule_schedule(hw.plasticity_pairs, hw.add_latency, hw.mul_latency, hw.coeff_beats)


# --- per-engine cycle counts -----------------------------------------------------------


def group_width(n_in: int, n_out: int, hw: HardwareConfig) -> int:
    """Tiles per group of a layer's psum pass: the adder's latency ``k`` (a tile's running
    sum comes back from the adder just when the slot of its next event comes), or with
    ``hw.wide_groups`` :func:`wide_group_width`. The one place the width is chosen, for
    this model and the RTL (``hdl/psum.py``)."""
    if not hw.wide_groups:
        return hw.add_latency
    return wide_group_width(n_in, n_out, hw.lanes, hw.add_latency)


def wide_group_width(n_in: int, n_out: int, lanes: int, add_latency: int) -> int:
    """The width ``m >= k`` that makes a layer's forward pass shortest when every input is
    an event (the worst case, and a dense input's every case): a pass issues
    ``ceil(T / m) * m`` slots an event for ``T`` tiles, and its neuron walk hides under it
    all but what :func:`walk_overlap` leaves, so wider groups leave fewer empty slots in
    the last group and more of the walk behind the pass. The smallest such ``m`` is taken
    (the fewest registers); ``k`` where the layer has no more than ``k`` tiles."""
    k, layer_tiles = add_latency, config.tiles(n_out, lanes)
    if layer_tiles <= k:
        return k

    def pass_cost(m: int) -> int:  # the terms of forward_cycles that depend on m
        return _slots(layer_tiles, m, n_in) - _hidden_walk(layer_tiles, m, n_in, lanes)

    return min(range(k, layer_tiles + 1), key=lambda m: (pass_cost(m), m))


def _slots(layer_tiles: int, width: int, active: int) -> int:
    """Slots a pass issues: its tiles in groups of ``width``, each group ``width`` slots an event."""
    return config.tiles(layer_tiles, width) * width * max(active, 1)


def _hidden_walk(layer_tiles: int, width: int, active: int, lanes: int) -> int:
    return (width - 1) + (config.tiles(layer_tiles, width) - 1) * width * min(max(active, 1), lanes)


def psum_cycles(n_in: int, n_out: int, active: int, hw: HardwareConfig, width: int | None = None) -> int:
    """Cycles of one layer's psum unit, ``start`` to ``done``, with ``active`` events, its
    tiles in groups of ``width`` (default: :func:`group_width`)."""
    if not 0 <= active <= n_in:
        raise ValueError(f"active={active}: must be between 0 and n_in={n_in}")
    width = group_width(n_in, n_out, hw) if width is None else width
    return _slots(config.tiles(n_out, hw.lanes), width, active) + psum_latency(hw)


def forward_cycles(n_in: int, n_out: int, active: int, hw: HardwareConfig, neuron: str = "lif") -> int:
    """Cycles of one layer's forward engine with ``active`` non-zero inputs: the psum
    unit and the neuron unit, started together, the walk trailing the pass
    (:func:`walk_overlap`)."""
    return (
        psum_cycles(n_in, n_out, active, hw) + neuron_cycles(n_out, hw, neuron) - walk_overlap(n_in, n_out, active, hw)
    )


def walk_overlap(n_in: int, n_out: int, active: int, hw: HardwareConfig) -> int:
    """How much of the neuron walk hides under its layer's psum pass. The pass writes
    tile ``s`` of group ``g`` (of ``G``, ``m`` tiles each: :func:`group_width`)
    ``(G - 1 - g) * m * E + (m - 1 - s)`` cycles before its last write (``E = max(active, 1)``
    events, ``m`` slots each), and the walk issues a neuron once its tile is written (the
    cycle after), ``P`` neurons per tile; it waits only at a group's first tile. Its last
    neuron goes out ``max_g`` of (group ``g``'s first write, plus the neurons from ``g``'s
    first on), which is earlier than a walk started after the pass by
    ``m - 1 + (G - 1) * m * min(E, P)``: a group of ``m * P`` neurons is walked while the
    next group's ``m * E`` slots issue, so the walk keeps up with the pass (``E >= P``: it
    waits at every group and only the last group's walk is left after the pass) or runs
    free once group 0 is written (``E < P``). Pinned by the RTL (``hdl/neuron.py``'s
    ``ready``, ``hdl/psum.py``'s ``written``)."""
    layer_tiles = config.tiles(n_out, hw.lanes)
    return _hidden_walk(layer_tiles, group_width(n_in, n_out, hw), active, hw.lanes)


def _update_issue(n_in: int, n_out: int, hw: HardwareConfig) -> int:
    """The plasticity engine's issue cycles for one layer: one weight word of ``P``
    synapses every ``4 / plasticity_pairs`` cycles."""
    return config.tiles(n_out, hw.lanes) * n_in * _rule_schedule(hw).interval


def update_cycles(n_in: int, n_out: int, hw: HardwareConfig) -> int:
    """Cycles of one layer's plasticity engine (dense: every synapse, every step):
    its issue cycles, then the drain."""
    return _update_issue(n_in, n_out, hw) + update_latency(hw)


# --- the schedule ----------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Phase:
    """One phase of a timestep: the engines that run side by side and its length."""

    forward_layer: int | None  # 0-based layer whose forward engine runs, or None
    update_layer: int | None  # 0-based layer whose plasticity engine runs, or None
    forward: int  # cycles the forward engine needs (0 if idle)
    update: int  # cycles the plasticity engine needs (0 if idle)
    start: int = 0  # the start lines' register (HardwareConfig.start_register): 0 or 1
    ahead: int = 0  # cycles the update started before this phase would have started it (early_update)

    @property
    def cycles(self) -> int:
        return self.start + max(self.forward, self.update - self.ahead)


# per layer, the non-zero inputs of its psum (a list, an array); None: every input (the worst case)
Active = Sequence[int] | np.ndarray | None


def _active_list(net: NetworkConfig, active: Active) -> list[int]:
    if active is None:  # worst case: every input non-zero
        return list(net.sizes[:-1])
    counts = [int(a) for a in np.asarray(active).reshape(-1)]
    if len(counts) != net.n_layers:
        raise ValueError(f"active: expected {net.n_layers} counts (one per layer), got {len(counts)}")
    return counts


def _update(net: NetworkConfig, hw: HardwareConfig, layer: int | None, plasticity: bool) -> tuple[int | None, int]:
    if layer is None or not (plasticity and net.plastic[layer]):
        return None, 0
    n_out, n_in = net.layer_shape(layer)
    return layer, update_cycles(n_in, n_out, hw)


def _first_forward(net: NetworkConfig, hw: HardwareConfig, active: int) -> int:
    """The input stage and layer 0's forward pass. Sparse: the pass starts when the stage
    is done, over the ``active`` non-zero inputs. Dense (``net.dense_input``): the pass
    runs over every input from :func:`dense_pass_delay`. Its neuron walk starts only when
    the stage is done (one unit walks both), but it would wait anyway: the pass writes
    its first tile after the last input's round of ``k`` slots and its pipeline, later
    than the stage ends (``tests/test_cycles.py`` checks it over every latency), so the
    walk trails the pass as if it had started with it."""
    n_out, n_in = net.layer_shape(0)
    start, events = _first_pass(net, hw, active)
    return start + forward_cycles(n_in, n_out, events, hw, net.neurons[0])


def _first_pass(net: NetworkConfig, hw: HardwareConfig, active: int) -> tuple[int, int]:
    """When layer 0's pass starts, from phase 0's start lines, and the events it visits:
    after the input stage over the ``active`` non-zero inputs, or (``net.dense_input``)
    :func:`dense_pass_delay` after its start over every input."""
    if net.dense_input:
        return dense_pass_delay(hw), net.sizes[0]
    return input_cycles(net.sizes[0], hw), active


def early_update_applies(net: NetworkConfig, hw: HardwareConfig) -> bool:
    """Whether hardware built with ``hw.early_update`` starts layer 0's update in phase 0
    (:func:`first_tile_traces`), the one test for this model and the RTL. It needs a
    layer after layer 0 (with one layer forward and update share one weight memory and
    run one after the other), and it is exact only where the update never overtakes the
    neuron walk: the update reaches tile ``t`` ``t * n_in * interval`` cycles after its
    start, the walk writes tile ``t``'s traces no later than ``t * P`` cycles after
    tile 0's within a group, and ``g * m * E`` (``E <= n_in`` events) later for group
    ``g``'s first tile, so ``n_in * interval >= P`` is enough. The pass reads the words of
    a tile before the walk of that tile, so the update never rewrites a word the pass has
    yet to read."""
    if not hw.early_update or net.n_layers < 2:
        return False
    n_in = net.sizes[0]
    return n_in * _rule_schedule(hw).interval >= hw.lanes


def first_tile_traces(net: NetworkConfig, hw: HardwareConfig, active: int) -> int:
    """Cycles from the start of phase 0 (its start lines, ``start`` cycles after the phase
    begins) to the cycle layer 0's neuron walk writes its first tile's last trace, with
    ``active`` events into layer 0. The pass writes tile 0 of group 0 ``(G - 1) * m * E
    + m - 1`` cycles before the write a walk started after the pass would wait for
    (:func:`walk_overlap`); the walk issues its neurons from the cycle after, one a cycle,
    and writes a neuron's trace :func:`trace_start` plus the adder's latency after its
    issue. Pinned by the RTL (``tests/test_accelerator.py``)."""
    n_out, n_in = net.layer_shape(0)
    pass_start, active = _first_pass(net, hw, active)
    layer_tiles, width = config.tiles(n_out, hw.lanes), group_width(n_in, n_out, hw)
    tile0_written = (
        pass_start
        + psum_cycles(n_in, n_out, active, hw)
        - (config.tiles(layer_tiles, width) - 1) * width * max(active, 1)
        - (width - 1)
    )
    last_of_tile0 = min(hw.lanes, n_out) - 1
    return tile0_written + 1 + last_of_tile0 + trace_start(hw, net.neurons[0]) + hw.add_latency


def timestep_phases(
    net: NetworkConfig, hw: HardwareConfig, active: Active = None, *, first: bool = False, plasticity: bool = True
) -> list[Phase]:
    """Phases of one timestep.

    ``active``: per layer, the number of non-zero inputs of its psum (as recorded
    by ``Golden.active_inputs``); ``None`` is the worst case. ``first``: the
    timestep right after a reset (no previous ``U_L`` to overlap). With
    ``L = 1`` the update follows the forward pass in a phase of its own.
    """
    active = _active_list(net, active)
    L = net.n_layers
    phases = []
    for l in range(L):
        n_out, n_in = net.layer_shape(l)
        if l == 0:
            fwd = _first_forward(net, hw, active[0])
            previous = None if (first or L == 1) else L - 1
        else:
            fwd = forward_cycles(n_in, n_out, active[l], hw, net.neurons[l])
            previous = l - 1
        up_layer, up = _update(net, hw, previous, plasticity)
        phases.append(Phase(l, up_layer, fwd, up, int(hw.start_register)))
    if early_update_applies(net, hw) and phases[1].update_layer == 0:
        phases[1] = dataclasses.replace(phases[1], ahead=_early_lead(net, hw, phases[0], active[0]))
    if L == 1:
        up_layer, up = _update(net, hw, 0, plasticity)
        if up:  # with no update the scheduler skips this phase
            phases.append(Phase(None, up_layer, 0, up, int(hw.start_register)))
    return phases


def _early_lead(net: NetworkConfig, hw: HardwareConfig, phase0: Phase, active: int) -> int:
    """How many cycles before phase 1's start lines an early update of layer 0 starts
    (:func:`early_update_applies`): the scheduler decides it in the first cycle, counted
    from phase 0's start, that layer 0's first tile of traces is written (the cycle after
    :func:`first_tile_traces`, from a register) and the pending update is done; if phase 0
    ends in or before that cycle, phase 1 starts it as without the early start (0)."""
    s = phase0.start
    decided = max(s + first_tile_traces(net, hw, active) + 1, s + phase0.update)
    return max(phase0.cycles - decided, 0)


def timestep_cycles(
    net: NetworkConfig, hw: HardwareConfig, active: Active = None, *, first: bool = False, plasticity: bool = True
) -> int:
    """Cycles from the start of one timestep to the start of the next, in a run."""
    return sum(p.cycles for p in timestep_phases(net, hw, active, first=first, plasticity=plasticity))


def answer_cycles(
    net: NetworkConfig, hw: HardwareConfig, active: Active = None, *, first: bool = False, plasticity: bool = True
) -> int:
    """Cycles from the start of a run's final timestep to the run's answer: the RUN
    response comes in the cycle the last layer's forward pass is done, so the update
    beside it (layer ``L - 2``'s) is not waited for: it ends in the background, while the
    host reads the outputs, and the counter counts it (the timestep's whole is still
    :func:`timestep_cycles`). With ``L = 1`` the update follows the forward pass and the
    answer waits for it."""
    phases = timestep_phases(net, hw, active, first=first, plasticity=plasticity)
    if net.n_layers == 1:
        return sum(p.cycles for p in phases)
    *before, last = phases
    return sum(p.cycles for p in before) + last.start + last.forward


def epilogue_cycles(net: NetworkConfig, hw: HardwareConfig, *, plasticity: bool = True) -> int:
    """The last layer's update that closes a run (0 when ``L = 1``: already serial)."""
    if net.n_layers == 1:
        return 0
    update = _update(net, hw, net.n_layers - 1, plasticity)[1]
    return update + int(hw.start_register) if update else 0


def run_cycles(
    net: NetworkConfig, hw: HardwareConfig, active_per_step: Sequence[Active] | int, *, plasticity: bool = True
) -> int:
    """Cycles of a run of timesteps starting right after a reset, epilogue included.

    ``active_per_step``: a sequence with one ``active`` entry per timestep (each
    ``None`` or a per-layer list), or an int ``T`` for ``T`` worst-case steps.
    """
    steps: Sequence[Active] = (
        [None] * int(active_per_step) if isinstance(active_per_step, (int, np.integer)) else active_per_step
    )
    if len(steps) < 1:
        raise ValueError("active_per_step: a run needs at least one timestep")
    total = sum(timestep_cycles(net, hw, act, first=(t == 0), plasticity=plasticity) for t, act in enumerate(steps))
    return total + epilogue_cycles(net, hw, plasticity=plasticity)


def control_step_cycles(
    net: NetworkConfig, hw: HardwareConfig, active: Active = None, *, plasticity: bool = True
) -> int:
    """Latency of one control step: one timestep, inference and plasticity, with
    the device idle before and after (the host steps the environment between)."""
    return run_cycles(net, hw, [active], plasticity=plasticity)


def update_bound_cycles(net: NetworkConfig, hw: HardwareConfig) -> int:
    """The plasticity engine's issue cycles for every plastic layer, back to back: one
    weight word of ``P`` synapses every ``interval`` cycles (``4 / pairs``: a synapse's
    update is four multiplies and four adds, a lane has ``pairs`` of each), i.e.
    ``4 * S / (P * pairs)`` for ``S`` plastic synapses."""
    shapes = [net.layer_shape(l) for l in range(net.n_layers) if net.plastic[l]]  # (n_out, n_in)
    return sum(_update_issue(n_in, n_out, hw) for n_out, n_in in shapes)


def forward_bound_cycles(net: NetworkConfig, hw: HardwareConfig, active: Active = None) -> int:
    """The forward passes one after another, the input stage first (each layer's input
    is the last one's output, so no schedule overlaps them), at ``active`` events per
    layer (``None``: every input, the worst case)."""
    return sum(p.forward for p in timestep_phases(net, hw, active))


def lower_bound_cycles(net: NetworkConfig, hw: HardwareConfig) -> int:
    """What no input and no schedule of these engines beats in a steady timestep: the
    update of every plastic synapse (:func:`update_bound_cycles`) or the serial forward
    passes with no events at all (:func:`forward_bound_cycles`), whichever is longer;
    the two could at best overlap completely."""
    return max(update_bound_cycles(net, hw), forward_bound_cycles(net, hw, [0] * net.n_layers))


def microseconds(cycles: float, hw: HardwareConfig) -> float:
    return cycles / hw.clock_mhz


def frames_per_second(cycles_per_frame: float, hw: HardwareConfig) -> float:
    return hw.clock_mhz * 1e6 / cycles_per_frame
