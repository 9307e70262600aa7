"""A testbench that travels with the Verilog: the host stream of a run checked
against the golden model, written as ``$readmemh`` vector files beside a
self-checking Verilog testbench that replays it on the converted top in any
simulator (Icarus, Verilator ``--timing``, Vivado's xsim; a post-synthesis netlist
with the same ports too) and reports the first response that differs.

The vectors come from one run of the top on a simulator of ours through the host
driver, every command recorded with the responses it drew; the run is kept only
if every output, the cycle counter and the final W, V and traces equal the golden
and the cycle model, so the recorded responses are the golden model's."""

from __future__ import annotations

import string
from pathlib import Path

import numpy as np

from .accelerator import Accelerator
from .host_link import HostLink, open_link

TEMPLATE = Path(__file__).parent / "templates" / "testbench.v.in"


class RecordingLink(HostLink):
    """A link that passes every transaction on and keeps its words and responses."""

    def __init__(self, inner: HostLink):
        self.inner = inner
        self.commands: list[np.ndarray] = []
        self.responses: list[np.ndarray] = []

    def _transact(self, words, n_responses, max_cycles):
        responses = self.inner.transact(words, n_responses, max_cycles)
        self.commands.extend(int(w) for w in words)
        self.responses.extend(int(r) for r in responses)
        return responses

    def close(self):
        self.inner.close()


def record_run(net, coeffs, hw, inputs, backend: str = "verilator") -> tuple:
    """(design, commands, responses) of ``inputs`` (one per timestep) run on the top
    through :func:`~fireflyp.cosim.accelerator_check.compare` (outputs and the cycle
    counter after every step, then W, V and traces); refused unless nothing diverged."""
    from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design

    from .accelerator_check import compare

    design = accelerator_design(AcceleratorGeometry.from_configs(net, hw))
    link = RecordingLink(open_link(design, backend))
    with Accelerator(net, coeffs, hw, link=link) as acc:
        result = compare(net, coeffs, hw, backend, inputs, state_every_step=False, accelerator=acc)
    if not result.ok:
        raise AssertionError(f"the recorded run diverged from the golden model: {result.divergence}")
    return design, link.commands, link.responses


def write_testbench(design, commands, responses, out: str | Path, *, clock_mhz: float = 200.0) -> dict:
    """``tb_<top>.v``, ``commands.hex`` and ``responses.hex`` in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "commands.hex").write_text("".join(f"{w:08x}\n" for w in commands))
    (out / "responses.hex").write_text("".join(f"{w:08x}\n" for w in responses))
    half_period = 1000.0 / clock_mhz / 2
    text = string.Template(TEMPLATE.read_text()).substitute(
        top=design.name,
        n_commands=len(commands),
        n_responses=len(responses),
        half_period=f"{half_period:g}",
        max_cycles=50 * len(commands) + 1_000_000,
    )
    bench = out / f"tb_{design.name}.v"
    bench.write_text(text)
    return {
        "testbench": bench,
        "commands": out / "commands.hex",
        "responses": out / "responses.hex",
        "n_commands": len(commands),
        "n_responses": len(responses),
    }


def accelerator_testbench(net, hw, out, *, steps: int = 3, seed: int = 0, backend: str = "verilator") -> dict:
    """The travelling testbench of the accelerator for ``net`` on ``hw``: random
    coefficients and ``steps`` timesteps of random signed inputs (seeded)."""
    from fireflyp.golden import random_coeffs

    from .accelerator_check import random_inputs

    rng = np.random.default_rng(seed)
    coeffs = random_coeffs(net, rng)
    inputs = random_inputs(rng, steps, net.sizes[0], "values")
    design, commands, responses = record_run(net, coeffs, hw, inputs, backend)
    return write_testbench(design, commands, responses, out, clock_mhz=hw.clock_mhz)


# Yosys's generic synthesis, flattened, memories mapped to flip-flops: a gate-level
# netlist of plain Verilog expressions and always blocks (no cell library needed),
# for running the same testbench on what synthesis made of the design.
NETLIST_SCRIPT = "read_verilog {src}; synth -top {top} -flatten; memory_map; opt -fast; write_verilog -noattr {out}"


def gate_netlist(verilog: str | Path, out: str | Path, *, timeout: float = 1800) -> Path:
    """``verilog``'s top synthesised by Yosys (``fireflyp.tools.yosys_command``) into a
    gate-level netlist at ``out``, with the same module name and ports, so the
    travelling testbench runs on it unchanged (``tests/test_testbench.py``)."""
    import subprocess

    from fireflyp.tools import yosys_command

    import shutil
    import tempfile

    verilog, out = Path(verilog).resolve(), Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    # in a scratch folder, by relative names: the WebAssembly Yosys sees only its working directory
    with tempfile.TemporaryDirectory(prefix="fireflyp-netlist-") as tmp:
        shutil.copy(verilog, Path(tmp, verilog.name))
        script = NETLIST_SCRIPT.format(src=verilog.name, top=verilog.stem, out="netlist.v")
        done = subprocess.run(
            [*yosys_command(), "-q", "-p", script], cwd=tmp, capture_output=True, text=True, timeout=timeout
        )
        if done.returncode != 0 or not Path(tmp, "netlist.v").is_file():
            raise RuntimeError(f"yosys could not synthesise {verilog}:\n{(done.stdout + done.stderr)[-3000:]}")
        shutil.move(Path(tmp, "netlist.v"), out)
    return out
