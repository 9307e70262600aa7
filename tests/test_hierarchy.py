"""The hierarchical Verilog (`fireflyp convert accelerator`, hdl/hierarchy.py): the
top instantiates its engines, neuron units, scheduler, host port and memories as
modules of their own, and is the same hardware as the flat top (`--flat`, what the
co-simulations run): the flat top's recorded, golden-checked vectors pass on it, and
a wrong connection fails them."""

import json
import re
import subprocess

import pytest

from fireflyp.cli import main
from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design, lint_waived
from fireflyp.hdl.design import lint
from fireflyp.hdl.memory import memories_of
from fireflyp.tools import simulators_required, verilator
from test_testbench import _needs

NET = NetworkConfig(sizes=[3, 5, 2], neurons=["lif", "linear"], w_max=1.0)
HW = HardwareConfig(lanes=2)
MODULE = re.compile(r"^module (\w+)", re.MULTILINE)


def _convert(folder, *options):
    (folder / "net.json").write_text(json.dumps(NET.to_dict()))
    (folder / "hw.json").write_text(json.dumps(HW.to_dict()))
    args = ["convert", "accelerator", "--net", str(folder / "net.json"), "--hw", str(folder / "hw.json")]
    assert main([*args, "--no-lint", *options]) == 0
    return folder


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The flat top with its travelling testbench, and the hierarchical top."""
    _needs("iverilog", "vvp")
    if verilator() is None:
        (pytest.fail if simulators_required() else pytest.skip)("the testbench's run is recorded on Verilator")
    folder = tmp_path_factory.mktemp("hierarchy")
    _convert(folder, "--flat", "--out", str(folder / "flat"), "--testbench", str(folder / "tb"))
    _convert(folder, "--out", str(folder / "hier"))
    return folder / "tb", next((folder / "flat").glob("*.v")), next((folder / "hier").glob("*.v"))


def _replay(tb, verilog, tmp_path):
    bench = next(tb.glob("tb_*.v"))
    subprocess.run(["iverilog", "-g2005", "-o", str(tmp_path / "sim"), str(bench), str(verilog)], check=True)
    return subprocess.run(["vvp", "-n", str(tmp_path / "sim")], cwd=tb, capture_output=True, text=True)


def test_the_hierarchical_top_passes_the_flat_tops_golden_checked_vectors(built, tmp_path):
    tb, flat, hier = built
    run = _replay(tb, hier, tmp_path)
    assert run.returncode == 0 and "PASS: " in run.stdout, run.stdout[-800:]


def test_a_wrong_connection_in_the_hierarchy_fails_them(built, tmp_path):
    """Swap two inputs of the same width on the layers' neuron units (the threshold and
    the reset potential): the replay must name a wrong response."""
    tb, flat, hier = built
    text = hier.read_text()
    swapped, n = re.subn(r"\.v_th\((\w+)\),\n(\s*)\.v_reset\((\w+)\)", r".v_th(\3),\n\2.v_reset(\1)", text)
    assert n >= 1  # the one neuron unit's
    (tmp_path / hier.name).write_text(swapped)
    run = _replay(tb, tmp_path / hier.name, tmp_path)
    assert run.returncode != 0 and "FAIL: response" in run.stdout, run.stdout[-800:]


def test_every_component_is_a_module_of_its_own(built):
    tb, flat, hier = built
    design = accelerator_design(AcceleratorGeometry.from_configs(NET, HW))
    top, *modules = MODULE.findall(hier.read_text())
    assert top == design.name and MODULE.findall(flat.read_text()) == [design.name]
    kinds = [m.removeprefix(f"{design.name}_") for m in modules]
    assert {"host_port", "scheduler", "psum_unit", "plasticity_unit"} <= set(kinds)
    assert sum(k.startswith("neuron_unit") for k in kinds) == 1  # one walks the input stage and both layers
    assert sum(k.startswith("sdp_ram") for k in kinds) == len(memories_of(design))
    body = hier.read_text().split("\nmodule ")[1]  # the top's own text: instances and glue only
    for module in modules:
        assert len(re.findall(rf"^{module} \w+ \(", body, re.MULTILINE)) == 1, module


def test_the_hierarchical_top_lints_clean(built):
    tb, flat, hier = built
    assert [w for w in lint(hier) if not lint_waived(w)] == []


@pytest.mark.slow
def test_the_board_defaults_hierarchical_top_passes_its_vectors(tmp_path):
    """The board default (the ant net on the board's hardware, the design the Vivado
    flow builds): its golden-checked run, recorded on the flat top, replayed on the
    hierarchical top on Icarus."""
    _needs("iverilog", "vvp")
    args = ["convert", "accelerator", "--no-lint"]
    assert main([*args, "--flat", "--out", str(tmp_path / "flat"), "--testbench", str(tmp_path / "tb")]) == 0
    assert main([*args, "--out", str(tmp_path / "hier")]) == 0
    run = _replay(tmp_path / "tb", next((tmp_path / "hier").glob("*.v")), tmp_path)
    assert run.returncode == 0 and "PASS: " in run.stdout, run.stdout[-800:]


def test_no_process_of_either_top_infers_a_latch(built, tmp_path):
    """A combinational block that assigns a signal (or a loop index) on one branch only
    is a latch: Vivado warns, the ECP5 flow refuses. Yosys's ``proc`` finds every one."""
    from fireflyp.tools import yosys_command

    tb, flat, hier = built
    for verilog in (flat, hier):
        (tmp_path / verilog.name).write_text(verilog.read_text())
        script = f"read_verilog {verilog.name}; proc; select -assert-none t:$dlatch t:$adlatch"
        run = subprocess.run([*yosys_command(), "-q", "-p", script], cwd=tmp_path, capture_output=True, text=True)
        assert run.returncode == 0, run.stdout[-1500:] + run.stderr[-1500:]
