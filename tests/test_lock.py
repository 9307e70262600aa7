"""The venv is the lock, and the lock check names what drifted."""

import subprocess
import sys

import pytest

from fireflyp import lock

pytestmark = pytest.mark.smoke  # part of `make smoke`


def test_this_venv_is_the_lock():
    diffs = lock.differences(lock.read_lock(), lock.installed())
    assert diffs == [], "the venv is not requirements.lock: " + "; ".join(map(str, diffs))


def test_lock_pins_the_packages_that_broke_before():
    pins = lock.read_lock()
    for name in ("mujoco", "mujoco-mjx", "brax", "jax", "jaxlib", "torch", "numpy", "myhdl", "softfloatpy"):
        assert name in pins, f"{name} missing from requirements.lock"
    assert not pins["mujoco"].startswith("4.1"), "mujoco 4.1 breaks brax 0.14.2 (geom_solmix)"


def test_differences_name_each_package_and_both_versions():
    locked = {"mujoco": "4.0.1", "numpy": "2.4.6", "jax": "0.10.2"}
    present = {"mujoco": "4.1.0", "numpy": "2.4.6", "scipy": "1.16.0", "pip": "23.2.1", "fireflyp": "0.1.0"}
    diffs = lock.differences(locked, present)
    assert [str(d) for d in diffs] == [
        "jax: locked 0.10.2, not installed",
        "mujoco: locked 4.0.1, installed 4.1.0",
        "scipy: installed 1.16.0, not in the lock",
    ]


def test_check_command_fails_naming_a_hand_upgrade(tmp_path):
    """What `make test` runs first: a lock that says mujoco 4.0.0 against this venv fails."""
    edited = tmp_path / "requirements.lock"
    text = lock.DEFAULT_LOCK.read_text()
    version = lock.read_lock()["mujoco"]
    edited.write_text(text.replace(f"mujoco=={version}\n", "mujoco==4.0.0\n"))
    out = subprocess.run([sys.executable, "-m", "fireflyp.lock", "check", str(edited)], capture_output=True, text=True)
    assert out.returncode == 1
    assert f"mujoco: locked 4.0.0, installed {version}" in out.stderr


def test_names_are_compared_normalized():
    assert lock.canonical("Mujoco_MJX") == lock.canonical("mujoco.mjx") == "mujoco-mjx"


@pytest.mark.parametrize(
    "line, message",
    [
        ("numpy>=2", "not an exact pin"),
        ("-e .", "not an exact pin"),
        ("numpy==2.4.6\nNumPy==2.4.5", "NumPy pinned twice"),
    ],
)
def test_a_lock_that_does_not_pin_is_rejected_with_its_line(tmp_path, line, message):
    bad = tmp_path / "requirements.lock"
    bad.write_text("# header\n" + line + "\n")
    with pytest.raises(lock.LockError, match=rf"requirements.lock:\d: {message}"):
        lock.read_lock(bad)
