"""The scheduler alone (MyHDL) against the cycle model: engines stubbed by counters
that report done after the cycle model's own length for each engine, so the
scheduler's phases, its pending update, its drain and its cycle counter are checked
without the datapath. A fault here is the scheduler's, not an engine's."""

import pytest
from myhdl import ConcatSignal, Signal, StopSimulation, always, block, instance, intbv

from fireflyp import cycles
from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.hdl.protocol import COUNT_BITS
from fireflyp.hdl.scheduler import scheduler
from myhdl_benches import free_clock, simulate


def _engine_lengths(net, hw):
    """Cycles from start to done of each layer's forward engine (layer 0's includes
    the input stage) and update engine, every input active."""
    forward, update = [], []
    for l in range(net.n_layers):
        n_out, n_in = net.layer_shape(l)
        forward.append(cycles.forward_cycles(n_in, n_out, n_in, hw, net.neurons[l])
                       + (cycles.input_cycles(net.sizes[0], hw) if l == 0 else 0))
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


@block
def _bench(net, hw, script, log):
    """``script``: ("reset",), ("run", steps) or ("drain",), each waited on until the
    scheduler is done; ``log`` gets the cycle counter and ``pending`` after each run
    or drain."""
    L = net.n_layers
    forward, update = _engine_lengths(net, hw)
    clk = Signal(bool(0))
    reset_req, run_req, drain_req, done, pending, par, first = (Signal(bool(0)) for _ in range(7))
    run_steps = Signal(intbv(0)[COUNT_BITS:])
    fwd_bits, upd_bits = [Signal(bool(0)) for _ in range(16)], [Signal(bool(0)) for _ in range(16)]
    fwd_done, upd_done = ConcatSignal(*reversed(fwd_bits)), ConcatSignal(*reversed(upd_bits))
    upd_en = Signal(intbv(sum(1 << l for l in range(L) if net.plastic[l]))[16:])
    fresh, counter = Signal(intbv(0)[16:]), Signal(intbv(0)[32:])
    input_start = Signal(bool(0))
    psum_start, upd_start = [Signal(bool(0)) for _ in range(L)], [Signal(bool(0)) for _ in range(L)]
    dut = scheduler(clk, reset_req, run_req, drain_req, run_steps, fwd_done, upd_done, upd_en, input_start,
                    psum_start, upd_start, done, pending, par, first, fresh, counter, L)
    # layer 0's forward engine starts with the input stage; the others on their psum start
    starts = [input_start] + psum_start[1:]
    engines = [_stub_engine(clk, starts[l], fwd_bits[l], forward[l]) for l in range(L)]
    engines += [_stub_engine(clk, upd_start[l], upd_bits[l], update[l]) for l in range(L)]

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
            elif pending:                 # as the host port does: a drain only when an update is pending
                drain_req.next = 1
            else:
                log.append((command, int(counter), bool(pending)))
                continue
            yield clk.negedge
            run_req.next = drain_req.next = 0
            while not done:
                yield clk.negedge
            yield clk.negedge
            log.append((command, int(counter), bool(pending)))
        raise StopSimulation

    return dut, engines, host, free_clock(clk)


def _run(net, hw, script):
    log = []
    bench = _bench(net, hw, script, log)
    simulate(bench)
    return log


NETS = [NetworkConfig(sizes=[3, 5, 2], neurons=["lif", "linear"]),
        NetworkConfig(sizes=[4, 3], neurons=["lif"]),                       # L = 1: the update has its own phase
        NetworkConfig(sizes=[4, 7, 5, 3], neurons=["lif", "lif", "linear"])]


@pytest.mark.parametrize("net", NETS, ids=lambda n: "-".join(map(str, n.sizes)))
@pytest.mark.parametrize("steps", [1, 3])
def test_a_run_then_a_drain_costs_what_the_cycle_model_says(net, steps):
    hw = HardwareConfig(lanes=2)
    log = _run(net, hw, [("reset",), ("run", steps), ("drain",)])
    (_, after_run, pending_after_run), (_, after_drain, pending_after_drain) = log
    expected = cycles.run_cycles(net, hw, steps)
    assert after_drain == expected
    assert after_run == expected - cycles.epilogue_cycles(net, hw)
    assert pending_after_run == (net.n_layers > 1) and not pending_after_drain


def test_runs_back_to_back_overlap_the_pending_update():
    # two runs of one step without a drain between cost one run of two steps
    net, hw = NETS[2], HardwareConfig(lanes=3, plasticity_pairs=1)
    log = _run(net, hw, [("reset",), ("run", 1), ("run", 1), ("drain",)])
    assert log[-1][1] == cycles.run_cycles(net, hw, 2)


def test_a_layer_that_does_not_learn_is_never_updated():
    net = NetworkConfig(sizes=[4, 6, 2], neurons=["lif", "linear"], plastic=[True, False])
    hw = HardwareConfig(lanes=2)
    log = _run(net, hw, [("reset",), ("run", 2), ("drain",)])
    assert log[-1][1] == cycles.run_cycles(net, hw, 2) and not log[0][2]   # nothing left pending
