"""`fireflyp cosim --json/--junit`: what a CI job reads from a co-simulation."""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from fireflyp.cli import main
from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.cosim.accelerator_check import Comparison
from fireflyp.cosim.lockstep import Divergence
from fireflyp.cosim.ci_report import cosim_record, step_outcomes, write_junit

pytestmark = pytest.mark.smoke  # part of `make smoke`

NET = NetworkConfig(sizes=[3, 5, 2], neurons=["lif", "linear"])


def test_cli_writes_json_and_junit_a_ci_can_read(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    NET.to_json(tmp_path / "net.json")
    HardwareConfig(lanes=2).to_json(tmp_path / "hw.json")
    assert (
        main(
            [
                "cosim",
                "--net",
                "net.json",
                "--hw",
                "hw.json",
                "--backend",
                "myhdl",
                "--steps",
                "2",
                "--json",
                "out/cosim.json",
                "--junit",
                "out/cosim.xml",
            ]
        )
        == 0
    )
    record = json.loads((tmp_path / "out" / "cosim.json").read_text())
    assert record["passed"] and record["first_divergence"] is None
    assert [s["status"] for s in record["per_step"]] == ["passed", "passed"]
    assert record["rtl_cycles"] == record["model_cycles"] > 0 and "commit" in record["provenance"]
    suite = ET.parse(tmp_path / "out" / "cosim.xml").getroot().find("testsuite")
    assert suite.get("tests") == "2" and suite.get("failures") == "0"
    assert [c.get("name") for c in suite.iter("testcase")] == ["timestep 0", "timestep 1"]


def test_a_divergence_fails_its_step_and_skips_the_rest(tmp_path):
    divergence = Divergence(1, "weights", 0, (2, 1), np.float16(0.5), np.float16(0.25))
    result = Comparison(steps=4, divergence=divergence, rtl_cycles=100, model_cycles=100, wall_s=0.5)
    assert [o["status"] for o in step_outcomes(result)] == ["passed", "failed", "skipped", "skipped"]
    record = cosim_record(result, net=NET, hw=HardwareConfig(lanes=2), backend="icarus", inputs="mixed", seed=3)
    assert not record["passed"] and record["first_divergence"]["quantity"] == "weights"
    assert record["first_divergence"]["index"] == [2, 1]
    root = ET.parse(write_junit(tmp_path / "j.xml", record)).getroot()
    suite = root.find("testsuite")
    assert (suite.get("failures"), suite.get("skipped")) == ("1", "2")
    failure = suite.findall("testcase")[1].find("failure")
    assert failure is not None
    assert "weights[0][2, 1]: RTL 0.5 (0x3800) != golden 0.25 (0x3400)" in failure.get("message")


def test_junit_summary_names_each_failing_case(tmp_path):
    from fireflyp.cosim.ci_report import junit_summary

    (tmp_path / "a.xml").write_text(
        '<testsuites><testsuite name="pytest" tests="3" failures="1" errors="0" skipped="1">'
        '<testcase classname="tests.test_x" name="test_ok"/>'
        '<testcase classname="tests.test_x" name="test_bad"><failure>assert 1 == 2\nmore</failure>'
        '</testcase><testcase classname="tests.test_x" name="test_skip"><skipped/></testcase>'
        "</testsuite></testsuites>"
    )
    (tmp_path / "b.xml").write_text(
        '<testsuite name="cosim" tests="2" failures="0" errors="0" skipped="0">'
        '<testcase name="timestep 0"/><testcase name="timestep 1"/></testsuite>'
    )
    text = junit_summary([tmp_path / "a.xml", tmp_path / "b.xml"])
    assert "| a.xml | 3 | 1 | 0 | 1 |" in text and "| b.xml | 2 | 0 | 0 | 0 |" in text
    assert "- **failure** `tests.test_x.test_bad`: assert 1 == 2" in text and "more" not in text


def test_junit_summary_names_a_bad_file(tmp_path):
    from fireflyp.cosim.ci_report import junit_summary

    (tmp_path / "bad.xml").write_text("<html>")
    with pytest.raises(ValueError, match="bad.xml: not a readable JUnit XML"):
        junit_summary([tmp_path / "bad.xml"])
    (tmp_path / "other.xml").write_text("<html/>")
    with pytest.raises(ValueError, match=r"other.xml: not JUnit XML \(root element <html>\)"):
        junit_summary([tmp_path / "other.xml"])
