"""hdl/ports.py: an interface over existing signals takes exactly its fields."""

import pytest
from myhdl import Signal, intbv

from fireflyp.hdl.ports import (
    ConfigWrite,
    EngineControl,
    HostMemory,
    PortConflict,
    RamPort,
    ReadPort,
    RunControl,
    Stream,
    WritePort,
)


def test_of_wraps_the_signals_it_is_given():
    addr, data = Signal(intbv(0)[4:]), Signal(intbv(0)[16:])
    port = ReadPort.of(raddr=addr, rdata=data)
    assert port.raddr is addr and port.rdata is data


@pytest.mark.parametrize(
    "kind, signals",
    [
        (ReadPort, {"raddr": 0, "data": 0}),  # a field misnamed
        (RamPort, {"raddr": 0, "rdata": 0, "we": 0}),  # fields missing
    ],
)
def test_of_refuses_names_the_interface_does_not_have(kind, signals):
    with pytest.raises(TypeError, match=f"{kind.__name__}.of: takes {', '.join(kind.FIELDS)}"):
        kind.of(**{name: Signal(bool(0)) for name in signals})


def test_a_new_interface_has_its_fields_at_their_widths():
    ctl = RunControl(count_bits=12, cycle_bits=32)
    assert {name: len(getattr(ctl, name)) for name in RunControl.FIELDS} == {
        "reset_req": 1,
        "run_req": 1,
        "drain_req": 1,
        "run_steps": 12,
        "done": 1,
        "busy": 1,
        "pending": 1,
        "cycles": 32,
    }


INTERFACES = [ReadPort, WritePort, RamPort, Stream, HostMemory, ConfigWrite, RunControl, EngineControl]


@pytest.mark.parametrize("kind", INTERFACES, ids=lambda k: k.__name__)
def test_every_field_is_driven_by_exactly_one_side(kind):
    driven = [field for fields in kind.DRIVES.values() for field in fields]
    assert sorted(driven) == sorted(kind.FIELDS)


def _stream() -> Stream:
    return Stream.of(valid=Signal(bool(0)), ready=Signal(bool(0)), data=Signal(intbv(0)[32:]))


def _host_port_ports(cmd: Stream):
    memory = HostMemory(field_bits=4, addr_bits=20, wdata_bits=128, rdata_bits=32)
    return cmd, _stream(), memory, ConfigWrite(4, 16), RunControl(20, 32)


def test_two_sinks_on_one_stream_are_refused_at_elaboration():
    """Two host ports on one command stream would both drive its ready: the second is refused
    while the design is built, naming both units, not as two drivers in the converter."""
    from myhdl import block

    from fireflyp.hdl.host_port import host_port

    clk, cmd = Signal(bool(0)), _stream()

    @block
    def two_ports():
        first = host_port(clk, *_host_port_ports(cmd), 2)
        second = host_port(clk, *_host_port_ports(cmd), 2)  # the same command stream again
        return first, second

    with pytest.raises(
        PortConflict, match="Stream: host_port and host_port both take its sink side, so both would drive ready"
    ):
        two_ports()


def test_a_side_an_interface_does_not_have_is_named():
    with pytest.raises(ValueError, match="no side 'reader'; its sides are \\['source', 'sink'\\]"):
        _stream().take("reader", "a test")


def test_two_schedulers_on_one_set_of_engines_are_refused_at_elaboration():
    """Both would drive the engines' start lines (EngineControl's scheduler side)."""
    from myhdl import block

    from fireflyp.hdl.scheduler import scheduler

    clk, layers = Signal(bool(0)), 2
    vector = lambda: Signal(intbv(0)[16:])  # noqa: E731
    engines = EngineControl(layers, fwd_done=vector(), upd_done=vector())
    assert [len(engines.psum_start), len(engines.upd_start)] == [layers, layers]

    def one(ctl):
        return scheduler(clk, ctl, engines, vector(), Signal(bool(0)), Signal(bool(0)), vector(), vector(), layers)

    @block
    def two_schedulers():
        return one(RunControl(12, 32)), one(RunControl(12, 32))

    with pytest.raises(PortConflict, match="EngineControl: scheduler and scheduler both take its scheduler side"):
        two_schedulers()
