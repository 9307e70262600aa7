"""Discovery of the external simulators and synthesis tools."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

SIMULATORS = {  # name -> (executable, version flag)
    "iverilog": ("iverilog", "-V"),
    "vvp": ("vvp", "-V"),
    "verilator": ("verilator", "--version"),
    "yosys": ("yosys", "-V"),
}


def tool_version(name: str) -> str | None:
    """First line of the tool's version output, or ``None`` if it is not on PATH."""
    exe, flag = SIMULATORS[name]
    if shutil.which(exe) is None:
        return None
    try:
        out = subprocess.run([exe, flag], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    lines = (out.stdout or out.stderr).strip().splitlines()
    return lines[0].strip() if lines else "(version unknown)"


def myhdl_vpi_path() -> Path | None:
    """MyHDL's Icarus VPI module: ``$FIREFLYP_MYHDL_VPI``, else ``<venv>/lib/myhdl.vpi``
    (where ``make`` builds it from the MyHDL sdist)."""
    candidates = [os.environ.get("FIREFLYP_MYHDL_VPI"), Path(sys.prefix, "lib", "myhdl.vpi")]
    for path in candidates:
        if path and Path(path).is_file():
            return Path(path)
    return None


def simulators_required() -> bool:
    """In CI (``FIREFLYP_REQUIRE_SIMULATORS=1``) a missing simulator is a failure, not a skip."""
    return os.environ.get("FIREFLYP_REQUIRE_SIMULATORS", "") not in ("", "0")
