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
lasts exactly the sum of its phases. Built with ``traces_ready``
(``HardwareConfig.early_update``), the update of layer 0 starts inside phase 0 instead,
once the engine is free and layer 0's walk has written its first tile's traces, and
phase 1 waits for it (``fireflyp.cycles.first_tile_traces``).

A run is answered (``done``) in the cycle its final timestep's last forward pass is
done: the outputs exist, and the update of layer ``L - 2`` beside it runs on (``busy``)
while the host reads them; the host port holds every command that needs the engines or
their state until it ends. The cycle counter counts it, so a run's total is the sum of
its phases either way.

Episode reset costs no pass over the memories: ``fresh[l]`` makes layer ``l``'s
weights read as +0 until its first update has rewritten every word (``fresh_soon``
is the value ``fresh`` takes at the next edge, so that a memory's output register
can load the +0 itself, in the same cycle ``fresh`` would mask it), and
``first`` makes V and the old traces read as +0 during the first timestep.
Traces live in two banks chosen by the timestep parity ``par``: a forward engine
writes bank ``par`` while the pending update of the previous timestep still
reads bank ``not par``.
"""

from __future__ import annotations

from myhdl import Signal, always, always_comb, block, concat, intbv

from .fp16 import stage  # a start line: a wire, or with start_register a register
from .ports import EngineControl, RunControl
from .protocol import COUNT_BITS
from .hierarchy import component


@component("others")
def scheduler(
    clk,
    ctl: RunControl,
    engines: EngineControl,
    upd_en,
    par,
    first,
    fresh,
    fresh_soon,
    layers: int,
    start_register: bool = False,
    traces_ready=None,
):
    """``ctl``: the host port's requests, answered with ``done``, ``pending`` and
    ``cycles``; ``engines``: the engines' start lines (driven here) and done lines;
    ``upd_en`` (in: which layers learn), ``fresh`` and ``fresh_soon`` (out) hold one
    bit per layer (16-bit vectors).

    The next phase is one of three: the phase a request set (``kick``), 0 (a timestep
    ends) or ``phase + 1``. Each candidate is decoded from registers alone
    (:func:`_phase_lines`) and the running phase's completion only picks one, so the
    done lines and the phase decode are not one chain; what the running phase needs
    (whether it ends the timestep, whether it is the drain, whether the run is in its
    last timestep) is latched with it, and any done line counts, as only the engines
    the phase started are running."""
    ctl.take("scheduler", "scheduler")
    engines.take("scheduler", "scheduler")
    fwd_done, upd_done = engines.fwd_done, engines.upd_done
    input_start, psum_start, upd_start = engines.input_start, engines.psum_start, engines.upd_start
    L = layers
    DRAIN = L  # the update-only phase
    running, kick = Signal(bool(0)), Signal(bool(0))
    phase, sp, following = Signal(intbv(0)[4:]), Signal(intbv(0)[4:]), Signal(intbv(0)[4:])
    steps = Signal(intbv(0)[COUNT_BITS:])
    final_step = Signal(bool(0))  # steps == 1, kept beside steps
    CYCLE_BITS = len(ctl.cycles)
    LOW_BITS = CYCLE_BITS // 2
    HIGH_BITS = CYCLE_BITS - LOW_BITS
    LOW_ALL_ONES, HIGH_ALL_ONES = (1 << LOW_BITS) - 1, (1 << HIGH_BITS) - 1
    fwd_out, upd_out = Signal(bool(0)), Signal(bool(0))
    complete, step_end, run_end, go = (Signal(bool(0)) for _ in range(4))
    in_last, in_drain = Signal(bool(0)), Signal(bool(0))  # of the running phase
    zero = Signal(intbv(0)[4:])  # the first phase of a timestep (an undriven constant)
    kicked, restarted, advanced, chosen = (Signal(intbv(0)[PHASE_LINES:]) for _ in range(4))

    @always_comb
    def progress():
        # any done line is the running phase's: only the engines it started run (one
        # forward pass at a time, one plasticity engine), so no decode picks a line
        fwd_now = fwd_done != 0
        upd_now = upd_done != 0
        engines_done = running and (not fwd_out or fwd_now) and (not upd_out or upd_now)
        complete.next = engines_done
        step_end.next = engines_done and in_last
        run_end.next = engines_done and ((in_last and final_step) or (L > 1 and in_drain))

    @always_comb
    def next_phase():
        following.next = phase + 1
        go.next = kick or (complete and not run_end)
        if kick:
            sp.next = phase
            chosen.next = kicked
        elif step_end:
            sp.next = 0
            chosen.next = restarted
        else:
            sp.next = following
            chosen.next = advanced

    # the answer to a run: the cycle the final timestep's last forward pass is done (the
    # outputs exist); the update beside it runs on while the host reads them (``busy``).
    # A drain, and with L = 1 (the update after the forward pass), answer at their end.
    ANSWER_EARLY = L > 1

    @always_comb
    def finished():
        if ANSWER_EARLY and not in_drain:
            ctl.done.next = running and in_last and final_step and fwd_out and fwd_done != 0
        else:
            ctl.done.next = run_end
        ctl.busy.next = running

    @always_comb
    def fresh_ahead():
        # (no loop: its index would be a variable assigned on one branch only, a latch)
        if ctl.reset_req:
            fresh_soon.next = (1 << L) - 1
        else:
            fresh_soon.next = fresh & ~upd_done

    EARLY = traces_ready is not None and L > 1
    in_zero, seen, early_started, early_now = (Signal(bool(0)) for _ in range(4))
    if EARLY:

        @always_comb
        def early_start():
            # the pending update's done frees the engine in its own cycle, as a phase's
            # end starts the next phase's engines in the cycle of the last done line
            free = not upd_out or upd_done != 0
            early_now.next = running and in_zero and upd_en[0] and seen and not early_started and free and not complete

        @always(clk.posedge)
        def early_track():
            if go and sp == 0:
                seen.next = 0
                early_started.next = 0
            else:
                if traces_ready:
                    seen.next = 1
                if early_now:
                    early_started.next = 1
            if go:
                in_zero.next = sp == 0 and not chosen[DRAINS]

    input_now = Signal(bool(0))

    @always_comb
    def starts():
        input_now.next = go and sp == 0

    parts = [
        _phase_lines(phase, True, ctl.pending, upd_en, kicked, L),
        _phase_lines(zero, False, ctl.pending, upd_en, restarted, L),
        _phase_lines(following, False, ctl.pending, upd_en, advanced, L),
        stage(clk, input_now, input_start, start_register),
    ]
    for l in range(L):  # plain loop: MyHDL wants sub-blocks created in the block's own frame
        psum_now, upd_now = Signal(bool(0)), Signal(bool(0))
        parts += [
            _layer_start(go, sp, chosen, psum_now, upd_now, l, early_now, early_started, EARLY and l == 0),
            stage(clk, psum_now, psum_start[l], start_register),
            stage(clk, upd_now, upd_start[l], start_register),
        ]

    @always(clk.posedge)
    def control():
        kick.next = 0
        fresh.next = fresh_soon
        if ctl.reset_req:
            par.next = 0
            first.next = 1
            ctl.pending.next = 0
            ctl.cycles.next = 0
        else:
            if ctl.run_req:
                kick.next = 1
                phase.next = 0
                steps.next = ctl.run_steps
                final_step.next = ctl.run_steps == 1
            elif ctl.drain_req:
                kick.next = 1
                phase.next = DRAIN
                steps.next = 1
                final_step.next = 1
            if running:
                # two half-width counters (wrapping around): the upper half counts when
                # the lower is about to wrap, so no carry runs through all the bits in a cycle
                low = intbv(0)[LOW_BITS:]
                high = intbv(0)[HIGH_BITS:]
                low[:] = ctl.cycles[LOW_BITS:]
                high[:] = ctl.cycles[CYCLE_BITS:LOW_BITS]
                if low == LOW_ALL_ONES:
                    low[:] = 0
                    if high == HIGH_ALL_ONES:
                        high[:] = 0
                    else:
                        high[:] = high + 1
                else:
                    low[:] = low + 1
                ctl.cycles.next = concat(high, low)
            if go:
                running.next = 1
                phase.next = sp
                fwd_out.next = not chosen[DRAINS]
                upd_out.next = chosen[UPDATES]
                in_last.next = chosen[ENDS_STEP]
                in_drain.next = chosen[DRAINS]
                if sp == 0 or chosen[DRAINS]:
                    ctl.pending.next = 0
            else:
                if run_end:
                    running.next = 0
                    if L > 1 and not in_drain:
                        ctl.pending.next = upd_en[L - 1]
                if fwd_done != 0:
                    fwd_out.next = 0
                if upd_done != 0:
                    upd_out.next = 0
            if step_end:
                par.next = not par
                first.next = 0
                steps.next = steps - 1
                final_step.next = steps == 2

    if EARLY:
        parts += [early_start, early_track]
    return progress, next_phase, finished, fresh_ahead, starts, control, parts


# the bits of _phase_lines: whether it updates, the update's layer, ends the timestep, is the drain
UPDATES, LAYER_LOW, LAYER_HIGH, ENDS_STEP, DRAINS, PHASE_LINES = 0, 1, 5, 5, 6, 7


@block
def _phase_lines(c, kicked: bool, pending, upd_en, lines, layers: int):
    """What phase ``c`` is, from registers only (combinational), as the bits of
    ``lines``: :data:`UPDATES` whether it runs an update, above it the layer whose update
    it runs (4 bits), :data:`ENDS_STEP` whether it ends the timestep, :data:`DRAINS`
    whether it is the drain. Phase 0 runs the last layer's pending update (``pending``
    where a request ``kicked`` the run, else the plastic flag); the drain runs it alone."""
    L = layers
    DRAIN = L
    KICKED = int(kicked)

    @always_comb
    def decode():
        v = intbv(0)[PHASE_LINES:]
        layer = intbv(0)[4:]
        upd = bool(0)
        if c == 0 or c == DRAIN:
            layer[:] = L - 1
        else:
            layer[:] = c - 1
        if c == 0:
            if L == 1:
                upd = False
            elif KICKED == 1:
                upd = bool(pending)
            else:
                upd = bool(upd_en[L - 1])
        elif c == DRAIN:
            if L == 1:
                upd = bool(upd_en[0])
            else:
                upd = True
        else:
            upd = bool(upd_en[layer])
        v[UPDATES] = upd
        v[LAYER_HIGH:LAYER_LOW] = layer
        if L == 1:
            if upd_en[0]:
                v[ENDS_STEP] = c == 1
            else:
                v[ENDS_STEP] = c == 0
        else:
            v[ENDS_STEP] = c == L - 1
        v[DRAINS] = c == DRAIN
        lines.next = v

    return decode


@block
def _layer_start(go, sp, chosen, psum_start, upd_start, layer: int, early_now, early_started, early: bool):
    """Start lines of one layer's psum unit (phase ``layer``; layer 0's psum is
    started by the input stage instead) and plasticity engine, from the next phase
    ``sp`` and its decoded lines ``chosen`` (:func:`_phase_lines`); with ``early``
    (layer 0 only) its update also starts with ``early_now``, and its phase does not
    start it again once it has (``early_started``)."""
    forward_phase = layer if layer > 0 else (1 << len(sp)) - 1  # unreachable (phases <= 14) for layer 0

    @always_comb
    def lines():
        psum_start.next = go and sp == forward_phase
        upd_start.next = go and chosen[UPDATES] and chosen[LAYER_HIGH:LAYER_LOW] == layer

    @always_comb
    def early_lines():
        psum_start.next = go and sp == forward_phase
        upd_start.next = early_now or (
            go and chosen[UPDATES] and chosen[LAYER_HIGH:LAYER_LOW] == layer and not early_started
        )

    return early_lines if early else lines
