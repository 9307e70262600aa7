"""The package installs from its wheel: the Verilog and Tcl templates, the trained
models and the measured results `fireflyp report` reads travel inside it, and the
report runs from the installed wheel in a folder that is no checkout."""

import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).parents[1]
# what the package reads from its own files: one of each kind
PACKAGE_DATA = (
    "fireflyp/cosim/templates/testbench.v.in",
    "fireflyp/bitstream/templates/build.tcl.in",
    "fireflyp/workloads/control/trained/ant_dir_plastic.npz",
    "fireflyp/results/resources.json",
    "fireflyp/results/mnist_fp16_full_test.json",
    "fireflyp/results/control/rtl_episode_ant_dir.json",
)


def test_the_wheel_holds_its_data_and_reports_outside_a_checkout(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", str(ROOT), "-w", "whl"],
        cwd=tmp_path,
        check=True,
        capture_output=True,
    )
    wheel = next((tmp_path / "whl").glob("fireflyp-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    assert [name for name in PACKAGE_DATA if name not in names] == []
    assert not any("/campaign" in name for name in names)  # training logs stay in the repository
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", "site", str(wheel)],
        cwd=tmp_path,
        check=True,
        capture_output=True,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    program = "import sys, fireflyp; from fireflyp.cli import main; print(fireflyp.__file__); "
    program += "sys.exit(main(['report']))"
    done = subprocess.run(
        [sys.executable, "-c", program],
        cwd=elsewhere,
        env={"PYTHONPATH": str(tmp_path / "site"), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    first, table = done.stdout.split("\n", 1)
    assert first.startswith(str(tmp_path / "site"))  # the wheel's package, not the checkout's
    accuracy = next(line for line in table.splitlines() if line.startswith("| MNIST accuracy (%) |"))
    assert "missing" not in accuracy and "| 97.5 |" in accuracy
