"""fireflyp.verilog_equivalence: the same module up to renamed signals, and nothing looser."""

import pytest

from fireflyp.verilog_equivalence import compare, main

MODULE = """
module top (clk, a, y);
input clk;
input [3:0] a;
output [3:0] y;
reg [3:0] y;
reg [3:0] unit0_x;
wire [3:0] unit0_z;
reg unit0_busy;
assign unit0_z = a + 1;
always @(a, unit0_z) begin: top_comb
    unit0_x = unit0_z ^ a;
end
always @(posedge clk) begin: top_seq
    unit0_busy <= 1;
    y <= unit0_x;
end
endmodule
"""


def renamed(text, *pairs):
    for old, new in pairs:
        text = text.replace(old, new)
    return text


def test_a_module_is_equivalent_to_itself():
    result = compare(MODULE, MODULE)
    assert result.equivalent and result.renamed == {} and result.count == 12


def test_renamed_signals_reordered_declarations_and_labels_are_equivalent():
    new = renamed(MODULE, ("unit0_x", "unit0_port_x"), ("unit0_z", "other_z"), ("top_comb", "another_label"))
    lines = new.splitlines()
    i, j = lines.index("reg [3:0] unit0_port_x;"), lines.index("reg unit0_busy;")
    lines[i], lines[j] = lines[j], lines[i]  # declarations in another order
    new = "\n".join(lines).replace("@(a, other_z)", "@(other_z, a)")  # and the sensitivity list
    result = compare(MODULE, new)
    assert result.equivalent
    assert result.renamed == {"unit0_x": "unit0_port_x", "unit0_z": "other_z"}


@pytest.mark.parametrize(
    "change",
    [
        ("    unit0_busy <= 1;\n    y <= unit0_x;", "    y <= unit0_x;\n    unit0_busy <= 1;"),  # statement order
        ("unit0_z ^ a", "unit0_z | a"),  # an operator
        ("a + 1", "a + 2"),  # a constant
        ("y <= unit0_x;", "y <= unit0_z;"),  # another signal
    ],
    ids=["order", "operator", "constant", "source"],
)
def test_a_change_of_logic_is_not_equivalent(change):
    result = compare(MODULE, MODULE.replace(*change))
    assert not result.equivalent and result.only_old and result.only_new


def test_two_signals_renamed_onto_one_are_not_equivalent():
    merged = renamed(MODULE, ("reg [3:0] unit0_x;\n", ""), ("unit0_x", "unit0_z"))
    assert not compare(MODULE, merged).equivalent


def test_the_command_line_says_which_and_exits_by_it(tmp_path, capsys):
    old, new = tmp_path / "old.v", tmp_path / "new.v"
    old.write_text(MODULE)
    new.write_text(renamed(MODULE, ("unit0_x", "unit0_port_x")))
    assert main([str(old), str(new), "--map"]) == 0
    assert "unit0_x -> unit0_port_x" in capsys.readouterr().out
    new.write_text(MODULE.replace("a + 1", "a - 1"))
    assert main([str(old), str(new)]) == 1
    assert "NOT equivalent" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main([str(old), str(tmp_path / "missing.v")])
    assert "missing.v: no such file" in capsys.readouterr().err
