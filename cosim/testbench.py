"""A testbench that travels with the Verilog: the host stream of a run checked
against the golden model, written as ``$readmemh`` vector files beside a
self-checking Verilog testbench that replays it on the converted top in any
simulator (Icarus, Verilator ``--timing``, Vivado's xsim; a post-synthesis netlist
with the same ports too) and reports the first response that differs.

The vectors come from one run of the top on a simulator of ours through the host
driver, every command recorded with the responses it drew; the run is kept only
if every output, the final weights and the cycle counter equal the golden and the
cycle model, so the recorded responses are the golden model's."""

from __future__ import annotations

import string
from pathlib import Path

import numpy as np

from fireflyp import cycles
from fireflyp.golden import Golden, bits_equal

from .accelerator import Accelerator
from .host_link import HostLink, open_link

TEMPLATE = Path(__file__).parent / "templates" / "testbench.v.in"


class RecordingLink(HostLink):
    """A link that passes every transaction on and keeps its words and responses."""

    def __init__(self, inner: HostLink):
        self.inner, self.commands, self.responses = inner, [], []

    def _transact(self, words, n_responses, max_cycles):
        responses = self.inner.transact(words, n_responses, max_cycles)
        self.commands.extend(int(w) for w in words)
        self.responses.extend(int(r) for r in responses)
        return responses

    def close(self):
        self.inner.close()


def record_run(net, coeffs, hw, inputs, backend: str = "verilator") -> tuple[list, list]:
    """(commands, responses) of ``inputs`` (one per timestep) run on the top, then
    its weights read back; refused unless every figure equals the golden model's."""
    from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design

    design = accelerator_design(AcceleratorGeometry.from_configs(net, hw))
    link = RecordingLink(open_link(design, backend))
    golden = Golden(net, coeffs)
    activity = []
    with Accelerator(net, coeffs, hw, link=link) as acc:
        for t, x in enumerate(inputs):
            y, y_golden = acc.step(x[None]), golden.step(x[None])
            activity.append([int(a[0]) for a in golden.active_inputs])
            if not bits_equal(y, y_golden):
                raise AssertionError(f"timestep {t}: the RTL's outputs differ from the golden model's")
        for l in range(net.n_layers):
            if not bits_equal(acc.weights[l], golden.weights[l]):
                raise AssertionError(f"layer {l}: the RTL's final weights differ from the golden model's")
        model = cycles.run_cycles(net, hw, activity)        # reading the weights drained the last update
        if acc.cycles != model:
            raise AssertionError(f"cycles: RTL {acc.cycles}, model {model}")
    return link.commands, link.responses


def write_testbench(design, commands, responses, out: str | Path, *, clock_mhz: float = 200.0) -> dict:
    """``tb_<top>.v``, ``commands.hex`` and ``responses.hex`` in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "commands.hex").write_text("".join(f"{w:08x}\n" for w in commands))
    (out / "responses.hex").write_text("".join(f"{w:08x}\n" for w in responses))
    half_period = 1000.0 / clock_mhz / 2
    text = string.Template(TEMPLATE.read_text()).substitute(
        top=design.name, n_commands=len(commands), n_responses=len(responses), half_period=f"{half_period:g}",
        max_cycles=50 * len(commands) + 1_000_000)
    bench = out / f"tb_{design.name}.v"
    bench.write_text(text)
    return {"testbench": bench, "commands": out / "commands.hex", "responses": out / "responses.hex",
            "n_commands": len(commands), "n_responses": len(responses)}


def accelerator_testbench(net, hw, out, *, steps: int = 3, seed: int = 0, backend: str = "verilator") -> dict:
    """The travelling testbench of the accelerator for ``net`` on ``hw``: random
    coefficients and ``steps`` timesteps of random signed inputs (seeded)."""
    from fireflyp.cosim.accelerator_check import random_inputs
    from fireflyp.golden import random_coeffs
    from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design

    rng = np.random.default_rng(seed)
    coeffs = random_coeffs(net, rng)
    inputs = random_inputs(rng, steps, net.sizes[0], "values")
    commands, responses = record_run(net, coeffs, hw, inputs, backend)
    design = accelerator_design(AcceleratorGeometry.from_configs(net, hw))
    return write_testbench(design, commands, responses, out, clock_mhz=hw.clock_mhz)
