"""What the MyHDL testbenches of single units share: a free-running clock and a run
that always releases the simulator (MyHDL allows one simulation at a time)."""

from myhdl import block, delay, instance


@block
def free_clock(clk, half_period: int = 5):
    @instance
    def toggle():
        while True:
            yield delay(half_period)
            clk.next = not clk

    return toggle


def simulate(bench) -> None:
    """Run ``bench`` until its testbench raises StopSimulation, then release MyHDL."""
    try:
        bench.run_sim(quiet=True)
    finally:
        bench.quit_sim()
