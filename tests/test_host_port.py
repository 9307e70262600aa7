"""The host stream port alone (MyHDL, and its Verilog on Icarus), against the protocol: a scripted host on the
command and response streams, a memory that answers reads one cycle later, and a
scheduler stub that answers a run or a drain after a fixed delay (a run's engines
stay busy a while after its answer, as the update beside its last forward pass does).
A fault in the port shows here, next to its cause, instead of as a divergence of the
whole top."""

import pytest
from myhdl import Signal, StopSimulation, always, block, instance, intbv

from fireflyp.cosim.test_tops import host_port_test_top
from fireflyp.hdl.protocol import COUNT_BITS, Op, ReadKind, Reg, WriteKind, header, words_per_item
from myhdl_benches import free_clock, simulate, unit_under_test

pytestmark = pytest.mark.parametrize("backend", ["myhdl", "icarus"], indirect=True)  # a MyHDL bench: not Verilator

LANES = 2
CYCLES = 0x1234ABCD  # what the scheduler stub's cycle counter reads
SCHEDULER_DELAY = 5  # cycles from a run or drain request to done
BACKGROUND = 40  # cycles a run's engines stay busy after its answer


def _sig(bits):
    return Signal(intbv(0)[bits:]) if bits > 1 else Signal(bool(0))


def _memory_word(addr):
    """What the memory stub holds at ``addr`` (16 * LANES bits)."""
    return (0xA000 + addr) | ((0xB000 + addr) << 16)


def _signals(pending_level) -> dict:
    """The port's signals, named as :func:`host_port_test_top` names them."""
    return dict(
        clk=_sig(1),
        cmd_valid=_sig(1),
        cmd_ready=_sig(1),
        cmd_data=_sig(32),
        rsp_valid=_sig(1),
        rsp_ready=_sig(1),
        rsp_data=_sig(32),
        h_we=_sig(1),
        h_wkind=_sig(1),
        h_layer=_sig(4),
        h_waddr=_sig(COUNT_BITS),
        h_wdata=_sig(64 * LANES),
        h_reading=_sig(1),
        h_rkind=_sig(4),
        h_raddr=_sig(COUNT_BITS),
        h_rdata=_sig(max(16 * LANES, 32)),
        cfg_we=_sig(1),
        cfg_reg=_sig(4),
        cfg_val=_sig(16),
        reset_req=_sig(1),
        run_req=_sig(1),
        drain_req=_sig(1),
        run_steps=_sig(COUNT_BITS),
        sched_done=_sig(1),
        sched_busy=_sig(1),
        pending=Signal(bool(pending_level)),
        cycles=Signal(intbv(CYCLES)[32:]),
    )


OUTPUTS = {
    "cmd_ready",
    "rsp_valid",
    "rsp_data",
    "h_we",
    "h_wkind",
    "h_layer",
    "h_waddr",
    "h_wdata",
    "h_reading",
    "h_rkind",
    "h_raddr",
    "cfg_we",
    "cfg_reg",
    "cfg_val",
    "reset_req",
    "run_req",
    "drain_req",
    "run_steps",
}


@block
def _bench(s, commands, log):
    """Send ``commands`` (32-bit words, with None for 'wait until the port is idle') to
    the port on the signals ``s``; record every memory write, config write, scheduler
    request and response in ``log``."""
    clk, cmd_valid, cmd_ready, cmd_data = s["clk"], s["cmd_valid"], s["cmd_ready"], s["cmd_data"]
    rsp_valid, rsp_ready, rsp_data = s["rsp_valid"], s["rsp_ready"], s["rsp_data"]
    h_we, h_wkind, h_layer, h_waddr, h_wdata = s["h_we"], s["h_wkind"], s["h_layer"], s["h_waddr"], s["h_wdata"]
    h_raddr, h_rdata = s["h_raddr"], s["h_rdata"]
    cfg_we, cfg_reg, cfg_val = s["cfg_we"], s["cfg_reg"], s["cfg_val"]
    reset_req, run_req, drain_req, run_steps = s["reset_req"], s["run_req"], s["drain_req"], s["run_steps"]
    sched_done, sched_busy, pending = s["sched_done"], s["sched_busy"], s["pending"]
    countdown, busy_for = [0], [0]

    @always(clk.posedge)
    def peripherals():
        h_rdata.next = _memory_word(int(h_raddr))  # a block RAM: one cycle of read latency
        sched_done.next = 0
        if countdown[0]:
            countdown[0] -= 1
            if countdown[0] == 0:
                sched_done.next = 1
                pending.next = 0  # a drain (or a run's end) leaves nothing pending
        if busy_for[0]:
            busy_for[0] -= 1
            if busy_for[0] == 0:
                sched_busy.next = 0
                log.append(("idle",))
        if run_req or drain_req:
            log.append(("run", int(run_steps)) if run_req else ("drain",))
            countdown[0] = SCHEDULER_DELAY
            busy_for[0] = SCHEDULER_DELAY + (BACKGROUND if run_req else 0)
            sched_busy.next = 1
        if reset_req:
            log.append(("reset",))
        if h_we:
            log.append(("write", int(h_wkind), int(h_layer), int(h_waddr), int(h_wdata)))
        if cfg_we:
            log.append(("config", int(cfg_reg), int(cfg_val)))
        if rsp_valid and rsp_ready:
            log.append(("response", int(rsp_data)))

    @instance
    def host():
        rsp_ready.next = 1
        for word in commands:
            if word is None:  # let the port finish what it is doing
                for _ in range(3 * SCHEDULER_DELAY + 20):
                    yield clk.negedge
                continue
            cmd_valid.next, cmd_data.next = 1, word
            yield clk.posedge
            while not cmd_ready:
                yield clk.posedge
            yield clk.negedge
            cmd_valid.next = 0
        for _ in range(40):
            yield clk.negedge
        raise StopSimulation

    return peripherals, host, free_clock(clk)


@pytest.fixture
def run(backend, tmp_path):
    """``run(commands, pending=False)``: the log of the port on ``backend`` (the
    MyHDL source, or its converted Verilog on Icarus) answering ``commands``."""

    def run(commands, pending=False):
        log, signals = [], _signals(pending)
        port = unit_under_test(
            backend,
            tmp_path / f"build{len(list(tmp_path.iterdir()))}",
            "host_port_unit",
            host_port_test_top,
            signals,
            OUTPUTS,
            lanes=LANES,
        )
        simulate(_bench(signals, commands, log), port)
        return log

    return run


def test_config_writes_a_register_and_answers_nothing(run):
    log = run([header(Op.CONFIG, Reg.V_TH, 0, 0x3800)])
    assert log == [("config", int(Reg.V_TH), 0x3800)]


def test_a_coefficient_write_assembles_its_words_low_slot_first(run):
    per_word = words_per_item("coeff", LANES)  # 2 * LANES stream words per memory word
    payload = [0x11110000 + i for i in range(2 * per_word)]
    log = run([header(Op.WRITE, WriteKind.COEFF, 3, 2), 7, *payload])
    wide = [sum(w << (32 * k) for k, w in enumerate(payload[m * per_word : (m + 1) * per_word])) for m in range(2)]
    assert log == [("write", int(WriteKind.COEFF), 3, 7, wide[0]), ("write", int(WriteKind.COEFF), 3, 8, wide[1])]


def test_a_coefficient_write_drains_a_pending_update_first(run):
    log = run([header(Op.WRITE, WriteKind.COEFF, 0, 1), 0, *range(words_per_item("coeff", LANES))], pending=True)
    assert [entry[0] for entry in log] == ["drain", "idle", "write"]


def test_a_weight_read_answers_every_word_in_order(run):
    log = run([header(Op.READ, ReadKind.WEIGHT, 1, 3), 4])
    assert log == [("response", _memory_word(4)), ("response", _memory_word(5)), ("response", _memory_word(6))]


def test_run_requests_its_steps_and_answers_the_cycle_counter(run):
    log = run([header(Op.RUN, 0, 0, 3), None, header(Op.RUN, 0, 0, 0)])
    assert log == [("run", 3), ("response", CYCLES), ("idle",), ("response", CYCLES)]  # RUN 0: the counter at once


def test_drain_and_reset(run):
    assert run([header(Op.DRAIN)], pending=True) == [("drain",), ("idle",), ("response", CYCLES)]
    assert run([header(Op.DRAIN)], pending=False) == [("response", CYCLES)]  # nothing to finish
    assert run([header(Op.RESET)]) == [("reset",)]


def test_after_a_run_outputs_are_read_at_once_and_everything_else_waits_for_the_engines(run):
    # the answer comes while the engines still run: the outputs' read and the input's write go
    # ahead; a state read, a run, a reset wait until the engines are done
    lane_words = words_per_item("input", LANES)
    log = run(
        [
            header(Op.RUN, 0, 0, 1),
            header(Op.READ, ReadKind.OUTPUT, 0, 1),
            3,
            header(Op.WRITE, WriteKind.INPUT, 0, 1),
            0,
            *range(lane_words),
            header(Op.READ, ReadKind.V, 1, 1),
            5,
            header(Op.RUN, 0, 0, 1),
            None,
            header(Op.RESET),
        ]
    )
    written = sum(w << (32 * k) for k, w in enumerate(range(lane_words)))
    assert log[:4] == [
        ("run", 1),
        ("response", CYCLES),
        ("response", _memory_word(3)),
        ("write", int(WriteKind.INPUT), 0, 0, written),
    ]
    assert log[4:] == [
        ("idle",),
        ("response", _memory_word(5)),
        ("run", 1),
        ("response", CYCLES),
        ("idle",),
        ("reset",),
    ]


def test_reading_weights_or_writing_config_drains_first_other_reads_do_not(run):
    weights = run([header(Op.READ, ReadKind.WEIGHT, 0, 1), 0], pending=True)
    assert weights == [("drain",), ("idle",), ("response", _memory_word(0))]
    config = run([header(Op.CONFIG, Reg.LAM, 0, 0x3800)], pending=True)
    assert config == [("drain",), ("idle",), ("config", int(Reg.LAM), 0x3800)]
    traces = run([header(Op.READ, ReadKind.TRACE, 1, 1), 2], pending=True)  # an update never changes traces
    assert traces == [("response", _memory_word(2))]
