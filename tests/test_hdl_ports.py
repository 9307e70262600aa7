"""hdl/ports.py: an interface over existing signals takes exactly its fields."""

import pytest
from myhdl import Signal, intbv

from fireflyp.hdl.ports import RamPort, ReadPort, RunControl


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
