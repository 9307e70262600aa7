"""The testbench that travels with the Verilog: written by `fireflyp convert
accelerator --testbench`, it replays a run checked against the golden model and
passes on Icarus and on Verilator (--binary --timing) without Python, and fails,
naming the response, when an expected word is wrong."""

import json
import shutil
import subprocess

import pytest

from fireflyp.cli import main
from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.tools import simulators_required

NET = NetworkConfig(sizes=[3, 5, 2], neurons=["lif", "linear"], w_max=1.0)
HW = HardwareConfig(lanes=2)


def _needs(*tools):
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        (pytest.fail if simulators_required() else pytest.skip)(f"not installed: {' '.join(missing)}")


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    _needs("verilator")                                   # the recorded run is a Verilator simulation
    folder = tmp_path_factory.mktemp("travelling")
    (folder / "net.json").write_text(json.dumps(NET.to_dict()))
    (folder / "hw.json").write_text(json.dumps(HW.to_dict()))
    assert main(["convert", "accelerator", "--net", str(folder / "net.json"), "--hw", str(folder / "hw.json"),
                 "--out", str(folder / "rtl"), "--no-lint", "--testbench", str(folder / "tb")]) == 0
    verilog = next((folder / "rtl").glob("*.v"))
    return folder / "tb", verilog


def _icarus(tb, verilog):
    _needs("iverilog", "vvp")
    top = next(tb.glob("tb_*.v"))
    subprocess.run(["iverilog", "-g2005", "-o", str(tb / "sim"), str(top), str(verilog)], check=True)
    return subprocess.run(["vvp", "-n", "sim"], cwd=tb, capture_output=True, text=True, check=True).stdout


def test_the_testbench_passes_on_icarus_and_names_a_wrong_response(bench, tmp_path):
    tb, verilog = bench
    assert "PASS: " in _icarus(tb, verilog)
    broken = tmp_path / "broken"
    shutil.copytree(tb, broken)
    lines = (broken / "responses.hex").read_text().splitlines()
    lines[2] = f"{int(lines[2], 16) ^ 1:08x}"                    # one bit of the third response
    (broken / "responses.hex").write_text("\n".join(lines) + "\n")
    assert "FAIL: response 2 of " in _icarus(broken, verilog)


def test_the_same_testbench_passes_on_verilator_with_timing(bench, tmp_path):
    tb, verilog = bench
    top = next(tb.glob("tb_*.v"))
    build = tmp_path / "obj"
    subprocess.run(["verilator", "--binary", "--timing", "-Wno-fatal", "-Wno-lint", "-Wno-style", "--Mdir", str(build),
                    "--top-module", top.stem, str(top), str(verilog), "-j", "2"], check=True, capture_output=True)
    run = subprocess.run([str(build / f"V{top.stem}")], cwd=tb, capture_output=True, text=True, check=True)
    assert "PASS: " in run.stdout
