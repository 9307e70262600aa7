"""The open-source resource estimate: Yosys synth_xilinx into the Utilization
dataclass, and the fit check against the part's capacity."""

import pytest

from fireflyp.bitstream.yosys import Utilization, capacity, estimate_design, fit_check
from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design
from fireflyp.hdl.units import unit_design


def test_fit_check_against_xc7a35t():
    cap = capacity("xc7a35tcpg236-1")
    assert (cap.lut, cap.ff, cap.dsp, cap.bram_tile) == (20_800, 41_600, 90, 50)
    small = Utilization(lut=10_000, ff=20_000, carry4=0, dsp=47, ramb18=1, ramb36=20)
    big = Utilization(lut=10_000, ff=20_000, carry4=0, dsp=160, ramb18=0, ramb36=60)
    assert all(fits for *_, fits in fit_check(small, "xc7a35t"))
    verdict = {name: fits for name, _, _, fits in fit_check(big, "xc7a35t")}
    assert verdict == {"LUT": True, "FF": True, "DSP48E1": False, "BRAM tiles": False}
    with pytest.raises(ValueError, match="no capacity table"):
        capacity("xcku040")


def test_fp16_multiplier_maps_its_mantissa_product_to_one_dsp():
    util = estimate_design(unit_design("mul", 2))
    assert util.dsp == 1 and util.lut > 100


@pytest.mark.slow
def test_small_accelerator_costs_what_its_fp16_operators_cost():
    # ~10 min of Yosys. Measured once: 30 618 LUT, 6 772 FF, 43 DSP48E1 (its small
    # memories map to LUT RAM, not block RAM).
    net = NetworkConfig(sizes=[6, 10, 3], neurons=["lif", "linear"])
    util = estimate_design(accelerator_design(AcceleratorGeometry.from_configs(net, HardwareConfig(lanes=4))))
    # per layer 4 psum lanes + 4 plasticity lanes x 4 multipliers, plus one trace
    # multiplier per neuron unit (input stage and two layers): one DSP48E1 each
    muls = 2 * (4 + 16) + 3
    adds = 2 * (4 + 16) + 4            # and the adds: LIF V + I, three trace adds
    assert util.dsp == muls
    derived = muls * 361 + adds * 314  # the per-unit LUT counts of docs/fp16.md
    assert abs(util.lut - derived) < 0.15 * derived
