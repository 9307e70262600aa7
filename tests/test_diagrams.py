"""The figure helpers read real VCD syntax and refuse names a dump lacks."""

import pytest

from fireflyp.app import diagrams

VCD = """$timescale 1ns $end
$scope module top $end
$var reg 1 ! clk $end
$var reg 8 " data $end
$scope module unit0_0 $end
$var reg 1 # done $end
$upscope $end
$upscope $end
$enddefinitions $end
#0
0!
b0 "
x#
#5
1!
#10
0!
b101 "
0#
#15
1!
#20
0!
1#
#25
1!
"""


def test_traces_hold_their_values_between_changes(tmp_path):
    path = tmp_path / "t.vcd"
    path.write_text(VCD)
    traces = diagrams.read_vcd(path, ["top.clk", "top.data", "top.unit0_0.done"])
    assert diagrams.rising_edges(traces["top.clk"]) == [5, 15, 25]
    assert [traces["top.data"].at(t) for t in (0, 9, 10, 24)] == [0, 0, 5, 5]
    assert traces["top.unit0_0.done"].at(3) is None and traces["top.unit0_0.done"].at(21) == 1
    gtkw = diagrams.write_gtkw(path, traces, tmp_path / "t.gtkw").read_text().splitlines()
    assert gtkw[0] == '[dumpfile] "t.vcd"' and "top.data[7:0]" in gtkw and "top.unit0_0.done" in gtkw


def test_a_name_the_dump_lacks_is_named_with_its_near_misses(tmp_path):
    path = tmp_path / "t.vcd"
    path.write_text(VCD)
    with pytest.raises(ValueError, match=r"t\.vcd: no signal top\.done .*top\.unit0_0\.done"):
        diagrams.read_vcd(path, ["top.clk", "top.done"])
