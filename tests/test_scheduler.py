"""The scheduler alone (MyHDL, and its Verilog on Icarus) against the cycle model: engines stubbed by counters
that report done after the cycle model's own length for each engine, so the
scheduler's phases, its pending update, its drain and its cycle counter are checked
without the datapath. A fault here is the scheduler's, not an engine's."""

import pytest
from myhdl import Signal, StopSimulation, always, block, instance, intbv

from fireflyp import cycles
from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.hdl.protocol import COUNT_BITS
from fireflyp.cosim.test_tops import scheduler_test_top
from myhdl_benches import free_clock, simulate, unit_under_test

pytestmark = pytest.mark.parametrize("backend", ["myhdl", "icarus"], indirect=True)  # a MyHDL bench: not Verilator


def _engine_lengths(net, hw):
    """Cycles from start to done of each layer's forward engine (layer 0's includes
    the input stage) and update engine, every input active."""
    forward, update = [], []
    for l in range(net.n_layers):
        n_out, n_in = net.layer_shape(l)
        forward.append(
            cycles.forward_cycles(n_in, n_out, n_in, hw, net.neurons[l])
            + (cycles.input_cycles(net.sizes[0], hw) if l == 0 else 0)
        )
        update.append(cycles.update_cycles(n_in, n_out, hw))
    return forward, update


@block
def _stub_engine(clk, start, done, length: int):
    """Raises ``done`` for one cycle, ``length`` cycles after the cycle ``start`` is high."""
    left = [0]

    @always(clk.posedge)
    def count():
        done.next = 0
        if left[0]:
            left[0] -= 1
            if left[0] == 0:
                done.next = 1
        if start:
            left[0] = length - 1
            if length == 1:
                done.next = 1

    return count


def _signals(net) -> dict:
    """The flat ports of :func:`~fireflyp.cosim.test_tops.scheduler_test_top`."""
    flag, vector = (lambda: Signal(bool(0))), (lambda bits=16: Signal(intbv(0)[bits:]))  # noqa: E731
    return dict(
        clk=flag(),
        reset_req=flag(),
        run_req=flag(),
        drain_req=flag(),
        run_steps=vector(COUNT_BITS),
        fwd_done=vector(),
        upd_done=vector(),
        upd_en=Signal(intbv(sum(1 << l for l in range(net.n_layers) if net.plastic[l]))[16:]),
        input_start=flag(),
        psum_starts=vector(),
        upd_starts=vector(),
        done=flag(),
        busy=flag(),
        pending=flag(),
        par=flag(),
        first=flag(),
        fresh=vector(),
        fresh_soon=vector(),
        cycles=vector(32),
    )


OUTPUTS = {
    "input_start",
    "psum_starts",
    "upd_starts",
    "done",
    "busy",
    "pending",
    "par",
    "first",
    "fresh",
    "fresh_soon",
    "cycles",
}


@block
def _bench(s, net, hw, script, log, fresh_trace):
    """``script``: ("reset",), ("run", steps) or ("drain",), each waited on until the
    scheduler on the signals ``s`` is done and no longer busy, as the host port waits;
    ``log`` gets, for each run or drain, the cycle counter at its answer, the counter
    once the engines are done, and ``pending`` then; ``fresh_trace`` gets, every clock,
    ``(fresh_soon, fresh)`` as they stand before the edge."""
    L = net.n_layers
    forward, update = _engine_lengths(net, hw)
    clk, reset_req, run_req, drain_req, run_steps = (
        s["clk"],
        s["reset_req"],
        s["run_req"],
        s["drain_req"],
        s["run_steps"],
    )
    done, busy, pending, counter = s["done"], s["busy"], s["pending"], s["cycles"]
    fwd_bits, upd_bits = [Signal(bool(0)) for _ in range(16)], [Signal(bool(0)) for _ in range(16)]
    starts = [Signal(bool(0)) for _ in range(L)]
    upd_starts = [Signal(bool(0)) for _ in range(L)]

    fwd_done, upd_done = s["fwd_done"], s["upd_done"]
    input_start, psum_vector, upd_vector = s["input_start"], s["psum_starts"], s["upd_starts"]

    @always(*fwd_bits, *upd_bits)
    def lines():
        # the stubs' done bits into the scheduler's vectors
        fwd, upd = intbv(0)[16:], intbv(0)[16:]
        for l in range(16):
            fwd[l], upd[l] = fwd_bits[l], upd_bits[l]
        fwd_done.next, upd_done.next = fwd, upd

    @always(input_start, psum_vector, upd_vector)
    def start_lines():
        # its start vectors out to the stubs: layer 0's forward engine starts with the
        # input stage, the others on their psum start
        for l in range(L):
            starts[l].next = input_start if l == 0 else psum_vector[l]
            upd_starts[l].next = upd_vector[l]

    @always(clk.posedge)
    def watch_fresh():
        fresh_trace.append((int(s["fresh_soon"]), int(s["fresh"])))

    engines = [_stub_engine(clk, starts[l], fwd_bits[l], forward[l]) for l in range(L)]
    engines += [_stub_engine(clk, upd_starts[l], upd_bits[l], update[l]) for l in range(L)]

    @instance
    def host():
        for command in script:
            yield clk.negedge
            if command[0] == "reset":
                reset_req.next = 1
                yield clk.negedge
                reset_req.next = 0
                continue
            if command[0] == "run":
                run_req.next, run_steps.next = 1, command[1]
            elif pending:  # as the host port does: a drain only when an update is pending
                drain_req.next = 1
            else:
                log.append((command, int(counter), int(counter), bool(pending)))
                continue
            yield clk.negedge
            run_req.next = drain_req.next = 0
            while not done:
                yield clk.negedge
            yield clk.negedge
            answered = int(counter)  # what the host port latches for the response
            while busy:
                yield clk.negedge
            log.append((command, answered, int(counter), bool(pending)))
        raise StopSimulation

    return lines, start_lines, watch_fresh, engines, host, free_clock(clk)


@pytest.fixture
def run(backend, tmp_path):
    """``run(net, hw, script)``: the log of the scheduler on ``backend`` (the MyHDL
    source, or its converted Verilog on Icarus) running ``script``; with
    ``fresh_trace=[]`` that list gets ``(fresh_soon, fresh)`` every clock."""

    def run(net, hw, script, fresh_trace=None):
        log, signals = [], _signals(net)
        fresh_trace = [] if fresh_trace is None else fresh_trace
        unit = unit_under_test(
            backend,
            tmp_path / f"build{len(list(tmp_path.iterdir()))}",
            f"scheduler_l{net.n_layers}",
            scheduler_test_top,
            signals,
            OUTPUTS,
            layers=net.n_layers,
        )
        simulate(_bench(signals, net, hw, script, log, fresh_trace), unit)
        return log

    return run


NETS = [
    NetworkConfig(sizes=[3, 5, 2], neurons=["lif", "linear"]),
    NetworkConfig(sizes=[4, 3], neurons=["lif"]),  # L = 1: the update has its own phase
    NetworkConfig(sizes=[4, 7, 5, 3], neurons=["lif", "lif", "linear"]),
]


@pytest.mark.parametrize("net", NETS, ids=lambda n: "-".join(map(str, n.sizes)))
@pytest.mark.parametrize("steps", [1, 3])
def test_a_run_then_a_drain_costs_what_the_cycle_model_says(run, net, steps):
    hw = HardwareConfig(lanes=2)
    log = run(net, hw, [("reset",), ("run", steps), ("drain",)])
    (_, answered, after_run, pending_after_run), (_, drain_answered, after_drain, pending_after_drain) = log
    expected = cycles.run_cycles(net, hw, steps)
    assert after_drain == drain_answered == expected
    assert after_run == expected - cycles.epilogue_cycles(net, hw)
    # the answer: the last timestep's last forward pass done, the update beside it not waited for
    last = cycles.timestep_cycles(net, hw, first=steps == 1)
    assert answered == after_run - last + cycles.answer_cycles(net, hw, first=steps == 1)
    assert (answered < after_run) == (net.n_layers > 1 and _update_outlasts_the_last_forward(net, hw))
    assert pending_after_run == (net.n_layers > 1) and not pending_after_drain


def _update_outlasts_the_last_forward(net, hw) -> bool:
    last = cycles.timestep_phases(net, hw)[-1]
    return last.update > last.forward


def test_runs_back_to_back_overlap_the_pending_update(run):
    # two runs of one step without a drain between cost one run of two steps
    net, hw = NETS[2], HardwareConfig(lanes=3, plasticity_pairs=1)
    log = run(net, hw, [("reset",), ("run", 1), ("run", 1), ("drain",)])
    assert log[-1][2] == cycles.run_cycles(net, hw, 2)


def test_a_layer_that_does_not_learn_is_never_updated(run):
    net = NetworkConfig(sizes=[4, 6, 2], neurons=["lif", "linear"], plastic=[True, False])
    hw = HardwareConfig(lanes=2)
    log = run(net, hw, [("reset",), ("run", 2), ("drain",)])
    assert log[-1][2] == cycles.run_cycles(net, hw, 2) and not log[0][3]  # nothing left pending


def test_fresh_soon_is_the_value_fresh_takes_at_the_next_edge(run):
    # what lets a weight memory's output register load the +0 of a fresh layer itself
    net = NETS[2]
    trace: list = []
    run(net, HardwareConfig(lanes=2), [("reset",), ("run", 2), ("drain",), ("reset",), ("run", 1)], trace)
    soon, now = zip(*trace)
    assert list(now[1:]) == list(soon[:-1])
    everything = (1 << net.n_layers) - 1
    # a reset makes every layer fresh; each layer's first update clears its bit, one by one
    assert now.count(everything) > 1 and now[-1] != everything
    assert len(set(now)) > net.n_layers
