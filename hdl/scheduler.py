"""The scheduler: the phases of ``fireflyp.cycles.timestep_phases`` in hardware.

Phases of a timestep with ``L`` layers (0-based): phase ``p < L`` runs the forward
engine of layer ``p`` (phase 0 starts with the input stage) beside the update of
layer ``p - 1``; phase 0 runs the *pending* update of the last layer from the
previous timestep. Phase ``L`` runs the update of layer ``L - 1`` alone: for
``L = 1`` it ends every timestep (forward and update share one weight memory);
for ``L >= 2`` it is the drain the host port asks for before state that the
pending update would change is read. A phase ends in the cycle its last engine
reports done, and the next phase's engines start in that same cycle (or, built with
``start_register``, from a register one cycle later: every phase one cycle longer,
and the phase decode no longer in the same cycle as the engines' counters), so a run
lasts exactly the sum of its phases.

Episode reset costs no pass over the memories: ``fresh[l]`` makes layer ``l``'s
weights read as +0 until its first update has rewritten every word, and
``first`` makes V and the old traces read as +0 during the first timestep.
Traces live in two banks chosen by the timestep parity ``par``: a forward engine
writes bank ``par`` while the pending update of the previous timestep still
reads bank ``not par``.
"""

from __future__ import annotations

from myhdl import Signal, always, always_comb, block, intbv

from .fp16 import stage   # a start line: a wire, or with start_register a register
from .ports import RunControl
from .protocol import COUNT_BITS


@block
def scheduler(clk, ctl: RunControl, fwd_done, upd_done, upd_en, input_start, psum_start, upd_start, par, first, fresh,
              layers: int, start_register: bool = False):
    """``ctl``: the host port's requests, answered with ``done``, ``pending`` and
    ``cycles``; ``fwd_done``, ``upd_done``, ``upd_en`` (in) and ``fresh`` (out) hold one bit
    per layer (16-bit vectors, so that the 4-bit phase indexes them); ``psum_start``
    and ``upd_start`` are lists of one start line per layer (``psum_start[0]`` stays
    low: the input stage's ``done`` starts layer 0's psum)."""
    L = layers
    DRAIN = L                      # the update-only phase
    running, kick = Signal(bool(0)), Signal(bool(0))
    phase, sp, sp_layer = Signal(intbv(0)[4:]), Signal(intbv(0)[4:]), Signal(intbv(0)[4:])
    steps = Signal(intbv(0)[COUNT_BITS:])
    CYCLE_BITS = len(ctl.cycles)
    fwd_out, upd_out = Signal(bool(0)), Signal(bool(0))
    complete, step_end, run_end, go, sp_upd = (Signal(bool(0)) for _ in range(5))

    @always_comb
    def progress():
        fwd_now = bool(0)
        upd_now = bool(0)
        last = bool(0)
        layer = intbv(0)[4:]
        if phase == 0 or phase == DRAIN:
            layer[:] = L - 1
        else:
            layer[:] = phase - 1
        if phase != DRAIN:
            fwd_now = fwd_done[phase]
        upd_now = upd_done[layer]
        complete.next = running and (not fwd_out or fwd_now) and (not upd_out or upd_now)
        if L == 1:
            if upd_en[0]:
                last = phase == 1
            else:
                last = phase == 0
        else:
            last = phase == L - 1
        step_end.next = running and (not fwd_out or fwd_now) and (not upd_out or upd_now) and last
        run_end.next = running and (not fwd_out or fwd_now) and (not upd_out or upd_now) and (
            (last and steps == 1) or (L > 1 and phase == DRAIN))

    @always_comb
    def next_phase():
        go.next = kick or (complete and not run_end)
        if kick:
            sp.next = phase
        elif step_end:
            sp.next = 0
        else:
            sp.next = phase + 1

    @always_comb
    def start_lines():
        layer = intbv(0)[4:]
        if sp == 0 or sp == DRAIN:
            layer[:] = L - 1
        else:
            layer[:] = sp - 1
        sp_layer.next = layer
        if sp == 0:
            if L == 1:
                sp_upd.next = 0
            elif kick:
                sp_upd.next = ctl.pending
            else:
                sp_upd.next = upd_en[L - 1]
        elif sp == DRAIN:
            if L == 1:
                sp_upd.next = upd_en[0]
            else:
                sp_upd.next = 1
        else:
            sp_upd.next = upd_en[layer]

    @always_comb
    def finished():
        ctl.done.next = run_end

    input_now = Signal(bool(0))

    @always_comb
    def starts():
        input_now.next = go and sp == 0

    layer_starts = [stage(clk, input_now, input_start, start_register)]
    for l in range(L):  # plain loop: MyHDL wants sub-blocks created in the block's own frame
        psum_now, upd_now = Signal(bool(0)), Signal(bool(0))
        layer_starts += [_layer_start(go, sp, sp_upd, sp_layer, psum_now, upd_now, l),
                         stage(clk, psum_now, psum_start[l], start_register),
                         stage(clk, upd_now, upd_start[l], start_register)]

    @always(clk.posedge)
    def control():
        kick.next = 0
        if ctl.reset_req:
            par.next = 0
            first.next = 1
            ctl.pending.next = 0
            fresh.next = (1 << L) - 1
            ctl.cycles.next = 0
        else:
            if ctl.run_req:
                kick.next = 1
                phase.next = 0
                steps.next = ctl.run_steps
            elif ctl.drain_req:
                kick.next = 1
                phase.next = DRAIN
                steps.next = 1
            if running:
                counted = intbv(0)[CYCLE_BITS + 1:]
                counted[:] = ctl.cycles + 1
                ctl.cycles.next = counted[CYCLE_BITS:]   # wraps around
            if go:
                running.next = 1
                phase.next = sp
                fwd_out.next = sp != DRAIN
                upd_out.next = sp_upd
                if sp == 0 or sp == DRAIN:
                    ctl.pending.next = 0
            else:
                if run_end:
                    running.next = 0
                    if L > 1 and phase != DRAIN:
                        ctl.pending.next = upd_en[L - 1]
                if phase != DRAIN and fwd_done[phase]:
                    fwd_out.next = 0
                if upd_done != 0:
                    upd_out.next = 0
            if step_end:
                par.next = not par
                first.next = 0
                steps.next = steps - 1
            for l in range(L):
                if upd_done[l]:
                    fresh.next[l] = 0

    return progress, next_phase, start_lines, finished, starts, control, layer_starts



@block
def _layer_start(go, sp, sp_upd, sp_layer, psum_start, upd_start, layer: int):
    """Start lines of one layer's psum unit (phase ``layer``; layer 0's psum is
    started by the input stage instead) and plasticity engine."""
    forward_phase = layer if layer > 0 else (1 << len(sp)) - 1   # unreachable (phases <= 14) for layer 0

    @always_comb
    def lines():
        psum_start.next = go and sp == forward_phase
        upd_start.next = go and sp_upd and sp_layer == layer

    return lines
