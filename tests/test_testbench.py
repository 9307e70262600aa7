"""The testbench that travels with the Verilog: written by `fireflyp convert
accelerator --testbench`, it replays a run checked against the golden model and
passes on Icarus and on both Verilators (--binary --timing) without Python, and
under cocotb (the same vectors driven from Python), and fails, naming the response,
when an expected word is wrong."""

import json
import shutil
import subprocess

import pytest

from fireflyp.cli import main
from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.tools import VERILATOR_CHOICES, simulators_required, verilator

NET = NetworkConfig(sizes=[3, 5, 2], neurons=["lif", "linear"], w_max=1.0)
HW = HardwareConfig(lanes=2)


def _needs(*tools):
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        (pytest.fail if simulators_required() else pytest.skip)(f"not installed: {' '.join(missing)}")


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    if verilator() is None:  # the recorded run is a Verilator simulation
        (pytest.fail if simulators_required() else pytest.skip)("no Verilator installed")
    folder = tmp_path_factory.mktemp("travelling")
    (folder / "net.json").write_text(json.dumps(NET.to_dict()))
    (folder / "hw.json").write_text(json.dumps(HW.to_dict()))
    assert (
        main(
            [
                "convert",
                "accelerator",
                "--net",
                str(folder / "net.json"),
                "--hw",
                str(folder / "hw.json"),
                "--out",
                str(folder / "rtl"),
                "--no-lint",
                "--testbench",
                str(folder / "tb"),
            ]
        )
        == 0
    )
    verilog = next((folder / "rtl").glob("*.v"))
    return folder / "tb", verilog


def _icarus(tb, verilog, *, passes=True):
    """The testbench's output on Icarus; its exit status must say whether it passed."""
    _needs("iverilog", "vvp")
    top = next(tb.glob("tb_*.v"))
    subprocess.run(["iverilog", "-g2005", "-o", str(tb / "sim"), str(top), str(verilog)], check=True)
    run = subprocess.run(["vvp", "-n", "sim"], cwd=tb, capture_output=True, text=True)
    assert (run.returncode == 0) == passes, f"vvp exit status {run.returncode}: {run.stdout[-500:]}"
    return run.stdout


def test_the_testbench_passes_on_icarus_and_names_a_wrong_response(bench, tmp_path):
    tb, verilog = bench
    assert "PASS: " in _icarus(tb, verilog)
    assert "FAIL: response 2 of " in _icarus(_broken_copy(tb, tmp_path), verilog, passes=False)


def _broken_copy(tb, tmp_path):
    """The vectors with one bit of the third expected response flipped."""
    broken = tmp_path / "broken"
    shutil.copytree(tb, broken)
    lines = (broken / "responses.hex").read_text().splitlines()
    lines[2] = f"{int(lines[2], 16) ^ 1:08x}"
    (broken / "responses.hex").write_text("\n".join(lines) + "\n")
    return broken


@pytest.mark.parametrize("choice", VERILATOR_CHOICES)
def test_the_same_testbench_passes_on_verilator_with_timing(bench, tmp_path, choice):
    tool = verilator(choice)
    if tool is None:
        (pytest.fail if simulators_required() else pytest.skip)(f"the {choice} Verilator is not installed")
    tb, verilog = bench
    top = next(tb.glob("tb_*.v"))
    build = tmp_path / "obj"
    # --timing compiles C++ coroutines: g++ 12 needs C++20 for them (5.006 asks for it itself)
    subprocess.run(
        tool.command(
            "--binary",
            "--timing",
            "-Wno-fatal",
            "-Wno-lint",
            "-Wno-style",
            "--Mdir",
            str(build),
            "-CFLAGS",
            "-std=c++20",
            "--top-module",
            top.stem,
            str(top),
            str(verilog),
            "-j",
            "2",
        ),
        env=tool.env,
        check=True,
        capture_output=True,
    )
    run = subprocess.run([str(build / f"V{top.stem}")], cwd=tb, capture_output=True, text=True, check=True)
    assert "PASS: " in run.stdout
    broken = subprocess.run(
        [str(build / f"V{top.stem}")], cwd=_broken_copy(tb, tmp_path), capture_output=True, text=True
    )
    assert broken.returncode != 0 and "FAIL: response 2 of " in broken.stdout  # a CI job fails on it


def test_cocotb_replays_the_vectors_and_names_a_wrong_response(bench, tmp_path):
    pytest.importorskip("cocotb_tools.runner")
    if verilator("wheel") is None:
        (pytest.fail if simulators_required() else pytest.skip)("cocotb 2.x needs the wheel's Verilator")
    from fireflyp.cosim.cocotb_replay import ReplayFailed, replay

    tb, verilog = bench
    build = tmp_path / "build"
    assert replay(tb, verilog, build_dir=build)["passed"]
    with pytest.raises(ReplayFailed, match="response 2 of .*expected"):
        replay(_broken_copy(tb, tmp_path), verilog, build_dir=build)


def test_the_cocotb_command_line_passes_with_relative_paths_and_fails_on_a_flipped_bit(bench, tmp_path, monkeypatch):
    pytest.importorskip("cocotb_tools.runner")
    if verilator("wheel") is None:
        (pytest.fail if simulators_required() else pytest.skip)("cocotb 2.x needs the wheel's Verilator")
    from fireflyp.cosim.cocotb_replay import main as replay_main

    tb, verilog = bench
    work = tmp_path / "work"
    shutil.copytree(tb, work / "tb")
    shutil.copytree(verilog.parent, work / "rtl")
    _broken_copy(work / "tb", work)  # work/broken: the vectors with one bit flipped
    monkeypatch.chdir(work)
    assert replay_main(["tb", f"rtl/{verilog.name}"]) == 0
    assert replay_main(["broken", f"rtl/{verilog.name}"]) == 1


@pytest.mark.slow
def test_the_same_testbench_passes_on_a_post_synthesis_netlist(bench, tmp_path):
    """Yosys's gate-level netlist of the top (no Vivado here), under Icarus."""
    from fireflyp.cosim.testbench import gate_netlist

    tb, verilog = bench
    netlist = gate_netlist(verilog, tmp_path / "netlist" / verilog.name)
    assert "always" in netlist.read_text() and netlist.read_text() != verilog.read_text()
    assert "PASS: " in _icarus(tb, netlist)
    assert "FAIL: response 2 of " in _icarus(_broken_copy(tb, tmp_path), netlist, passes=False)
