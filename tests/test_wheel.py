"""The package installs from its wheel: the Verilog and Tcl templates, the trained
models and the measured results `fireflyp report` reads travel inside it, and the
report runs from the installed wheel in a folder that is no checkout; in a fresh venv
with the wheel alone (slow tier) the hardware commands work without an extra."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from fireflyp.cli import EXIT_MISSING_EXTRA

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


def _wheel(folder: Path) -> Path:
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", str(ROOT), "-w", "whl"],
        cwd=folder,
        check=True,
        capture_output=True,
    )
    return next((folder / "whl").glob("fireflyp-*.whl"))


def test_the_wheel_holds_its_data_and_reports_outside_a_checkout(tmp_path):
    wheel = _wheel(tmp_path)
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


@pytest.mark.slow
def test_a_fresh_venv_with_the_wheel_alone_converts_and_cosimulates_the_board_default(tmp_path):
    """`pip install fireflyp-*.whl` into a new venv (no extras; versions held to the lock):
    the help, the board default's conversion and a one-step co-simulation on Icarus work,
    and a command that needs an extra names it."""
    from fireflyp.tools import myhdl_vpi_path

    if shutil.which("iverilog") is None or myhdl_vpi_path() is None:
        pytest.skip("Icarus and MyHDL's VPI module are needed (make setup builds the VPI)")
    wheel = _wheel(tmp_path)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "-c", str(ROOT / "requirements.lock")]
    subprocess.run([*pip, str(wheel)], check=True, capture_output=True)
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "FIREFLYP_MYHDL_VPI": str(myhdl_vpi_path()), "HOME": str(tmp_path)}

    def fireflyp(*args):
        command = [str(venv / "bin" / "fireflyp"), *args]
        return subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True)

    assert fireflyp("--help").returncode == 0
    converted = fireflyp("convert", "board", "--out", "rtl", "--no-lint")
    assert converted.returncode == 0 and next((tmp_path / "rtl").glob("board_*.v")).stat().st_size > 0
    cosim = fireflyp("cosim", "--backend", "icarus", "--steps", "1")
    assert cosim.returncode == 0 and "bit-identical to the golden model" in cosim.stdout, cosim.stderr[-2000:]
    mnist = fireflyp("mnist", "eval", "--limit", "1")
    assert mnist.returncode == EXIT_MISSING_EXTRA and "needs the [mnist] extra" in mnist.stderr
