"""What the MyHDL testbenches of single units share: a free-running clock, the unit
under test on the simulator a test asks for, and a run that always releases the
simulator (MyHDL allows one simulation at a time)."""

from myhdl import Simulation, block, delay, instance

from fireflyp.cosim.backends import get_backend
from fireflyp.hdl.design import Design, Port


@block
def free_clock(clk, half_period: int = 5):
    @instance
    def toggle():
        while True:
            yield delay(half_period)
            clk.next = not clk

    return toggle


def unit_under_test(backend: str, workdir, name: str, unit, signals: dict, outputs: set, **params):
    """``unit(**signals, **params)`` on ``backend``: the MyHDL block itself, or (icarus)
    its converted Verilog compiled in ``workdir`` and cosimulated on the same signals,
    so one bench checks both. ``outputs``: the names of the ports the unit drives."""
    ports = tuple(
        Port(n, len(s), "out" if n in outputs else "in")
        for n, s in sorted(signals.items(), key=lambda item: item[0] != "clk")
    )  # clock first
    design = Design(name, lambda **s: unit(**s, **params), ports)
    return get_backend(backend).instance(design, signals, workdir)


def simulate(bench, *units) -> None:
    """Run ``bench`` (with ``units`` made by :func:`unit_under_test`, when the bench does
    not hold its unit) until its testbench raises StopSimulation, then release MyHDL."""
    if not units:
        try:
            bench.run_sim(quiet=True)
        finally:
            bench.quit_sim()
        return
    sim = Simulation(bench, *units)
    try:
        sim.run(quiet=True)
    finally:
        if not sim._finished:  # run() releases the simulator itself when it ends (twice closes vvp's pipes)
            sim.quit()
