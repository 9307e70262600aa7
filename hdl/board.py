"""The Cmod A7-35T board top: 12 MHz clock -> MMCM -> core clock, the UART
bridge onto the host stream port, two status LEDs.

Pins (Digilent's Cmod A7 master XDC names): ``sysclk`` L17 (12 MHz),
``uart_txd_in`` J17 (the FPGA's serial input), ``uart_rxd_out`` J18 (its output),
``led[0]`` A17 (heartbeat: the core clock runs), ``led[1]`` C16 (UART overrun, or
the MMCM not locked).

Reset: the core clock runs free from a BUFG; the MMCM's asynchronous ``LOCKED``
passes a two-flop synchroniser (``ASYNC_REG`` in the XDC) into the core domain, and
until it is high the UART bridge and the host port are held in a synchronous reset.
They are the only logic an outside event moves (the receive pin); every engine waits
for a request from the host port, so an unlocked clock finds them idle. The host
resets the same two over the wire with a BREAK (``hdl/uart.py``), which also performs
the protocol's ``RESET``: the way out of a framing slip without reconfiguring.

``mmcm=None`` builds the simulation variant: the core clock is ``sysclk`` itself
(Verilator and MyHDL have no MMCM model); the UART timing is the same in core
clock cycles, so the bit-level co-simulation covers the bridge and the port.
"""

from __future__ import annotations

import dataclasses

from myhdl import Signal, always, always_comb, block, intbv

from fireflyp import config

from .accelerator import AcceleratorGeometry, accelerator
from .ports import Stream
from .uart import uart_bridge
from .design import Design, Port, hdl_source_key


@dataclasses.dataclass(frozen=True)
class Mmcm:
    """MMCME2 settings: VCO = f_in * mult / divclk (600-1200 MHz on -1 parts),
    f_out = VCO / out_div."""

    f_in_mhz: float
    mult: float
    divclk: int
    out_div: float

    @property
    def f_out_mhz(self) -> float:
        return self.f_in_mhz * self.mult / self.divclk / self.out_div

    @classmethod
    def for_frequency(cls, f_in_mhz: float, f_out_mhz: float) -> "Mmcm":
        """The exact (or nearest) setting; ``ValueError`` when nothing is within 0.5 %."""
        best = None
        for divclk in range(1, 11):
            for mult8 in range(16, 513):  # CLKFBOUT_MULT_F 2.000-64.000 in 1/8 steps
                mult = mult8 / 8
                vco = f_in_mhz * mult / divclk
                if not 600 <= vco <= 1200:
                    continue
                for out8 in range(8, 1025):  # CLKOUT0_DIVIDE_F 1.000-128.000 in 1/8 steps
                    f = vco / (out8 / 8)
                    err = abs(f - f_out_mhz)
                    if best is None or err < best[0] - 1e-9:
                        best = (err, cls(f_in_mhz, mult, divclk, out8 / 8))
        if best is None or best[0] > 0.005 * f_out_mhz:
            raise ValueError(f"core clock {f_out_mhz} MHz: no MMCM setting from {f_in_mhz} MHz within 0.5 %")
        return best[1]


@dataclasses.dataclass(frozen=True)
class BoardConfig:
    core_mhz: float = 200.0
    baud: int = config.BOARD_BAUD
    clock_in_mhz: float = 12.0

    @property
    def clks_per_bit(self) -> int:
        cpb = round(self.core_mhz * 1e6 / self.baud)
        if cpb < 4:
            raise ValueError(f"baud={self.baud}: needs at least 4 core clock cycles per bit at {self.core_mhz} MHz")
        return cpb


BOARD_PORTS = (
    Port("sysclk", 1, "in"),
    Port("uart_txd_in", 1, "in"),
    Port("uart_rxd_out", 1, "out"),
    Port("led", 2, "out"),
)


def board_design(geo: AcceleratorGeometry, clks_per_bit: int, mmcm: Mmcm | None = None) -> Design:
    name = f"board_{geo.name}_b{clks_per_bit}" + ("" if mmcm is None else "_mmcm")
    return Design(
        name,
        lambda **sig: board_top(**sig, geo=geo, clks_per_bit=clks_per_bit, mmcm=mmcm),
        BOARD_PORTS,
        clock="sysclk",
        source_key=hdl_source_key("board", geo, clks_per_bit, mmcm),
    )


@block
def board_top(
    sysclk, uart_txd_in, uart_rxd_out, led, geo: AcceleratorGeometry, clks_per_bit: int, mmcm: Mmcm | None = None
):
    parts = []
    if mmcm is None:
        core, locked = sysclk, Signal(bool(1))  # undriven: a constant "locked"
    else:
        core, locked = Signal(bool(0)), Signal(bool(0))
        parts.append(
            mmcm_clock(sysclk, core, locked, round(1000.0 / mmcm.f_in_mhz, 3), mmcm.mult, mmcm.divclk, mmcm.out_div)
        )
    # LOCKED into the core domain: both flops start (and stay, until lock) at "not locked"
    locked_meta, locked_sync, link_reset = Signal(bool(0)), Signal(bool(0)), Signal(bool(0))
    cmd_valid, cmd_ready, rsp_valid, rsp_ready, overrun = (Signal(bool(0)) for _ in range(5))
    cmd_data, rsp_data = Signal(intbv(0)[32:]), Signal(intbv(0)[32:])
    heartbeat = Signal(intbv(0)[27:])  # the top bit toggles every 0.67 s at 200 MHz
    not_locked = Signal(bool(1))
    parts += [
        accelerator(core, cmd_valid, cmd_ready, cmd_data, rsp_valid, rsp_ready, rsp_data, geo, link_reset),
        uart_bridge(
            core,
            uart_txd_in,
            uart_rxd_out,
            Stream.of(valid=cmd_valid, ready=cmd_ready, data=cmd_data),
            Stream.of(valid=rsp_valid, ready=rsp_ready, data=rsp_data),
            overrun,
            not_locked,
            link_reset,
            clks_per_bit,
        ),
    ]

    @always(core.posedge)
    def synchronise_locked():
        locked_meta.next = locked
        locked_sync.next = locked_meta

    @always_comb
    def hold():
        not_locked.next = not locked_sync

    @always(core.posedge)
    def beat():
        counted = intbv(0)[28:]
        counted[:] = heartbeat + 1
        heartbeat.next = counted[27:]  # wraps around

    @always_comb
    def leds():
        led.next[0] = heartbeat[len(heartbeat) - 1]
        led.next[1] = overrun or not_locked  # lit: the UART lost a word, or the MMCM has not locked

    return parts + [synchronise_locked, hold, beat, leds]


STAND_IN_LOCK_CYCLES = 16  # the MyHDL stand-in's lock time (a real MMCM takes ~100 µs)


@block
def mmcm_clock(clk_in, clk_out, locked, period: float, mult: float, divclk: int, out_div: float):
    """MMCME2_BASE + a free-running BUFG; ``locked`` is the MMCM's asynchronous LOCKED
    (the board top synchronises it and holds its reset until it is high). In MyHDL
    simulation a stand-in passes the input clock through and locks after
    :data:`STAND_IN_LOCK_CYCLES` input cycles."""
    waited = Signal(intbv(0, min=0, max=STAND_IN_LOCK_CYCLES + 1))

    @always_comb
    def stand_in():
        clk_out.next = clk_in

    @always(clk_in.posedge)
    def lock():
        if waited == STAND_IN_LOCK_CYCLES:
            locked.next = 1
        else:
            waited.next = waited + 1

    clk_out.driven = "wire"
    locked.driven = "wire"
    return stand_in, lock


mmcm_clock.verilog_code = """
wire fireflyp_mmcm_feedback;
wire fireflyp_mmcm_clk0;
MMCME2_BASE #(
    .CLKIN1_PERIOD($period),
    .CLKFBOUT_MULT_F($mult),
    .DIVCLK_DIVIDE($divclk),
    .CLKOUT0_DIVIDE_F($out_div)
) fireflyp_mmcm (
    .CLKIN1($clk_in),
    .CLKFBIN(fireflyp_mmcm_feedback),
    .CLKFBOUT(fireflyp_mmcm_feedback),
    .CLKOUT0(fireflyp_mmcm_clk0),
    .LOCKED($locked),
    .PWRDWN(1'b0),
    .RST(1'b0)
);
BUFG fireflyp_core_bufg (.I(fireflyp_mmcm_clk0), .O($clk_out));
"""


# Behavioural stand-ins of the two Xilinx primitives, for Verilator's lint only
PRIMITIVES_FOR_LINT = """
module MMCME2_BASE #(parameter real CLKIN1_PERIOD = 10.0, parameter real CLKFBOUT_MULT_F = 5.0,
                     parameter integer DIVCLK_DIVIDE = 1, parameter real CLKOUT0_DIVIDE_F = 1.0)
                    (input CLKIN1, input CLKFBIN, output CLKFBOUT, output CLKOUT0, output LOCKED,
                     input PWRDWN, input RST);
    assign CLKFBOUT = CLKFBIN;
    assign CLKOUT0 = CLKIN1;
    assign LOCKED = !RST && !PWRDWN;
endmodule
module BUFG (input I, output O);
    assign O = I;
endmodule
"""
