"""The open-source resource estimate: Yosys synth_xilinx into the Utilization
dataclass, and the fit check against the part's capacity."""

import pytest

from fireflyp.bitstream.yosys import (
    Utilization,
    capacity,
    estimate_composed,
    estimate_design,
    fit_check,
    utilization_from_cells,
)
from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design
from fireflyp.hdl.memory import memories_of, memory_design
from fireflyp.hdl.design import convert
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


def test_luts_used_as_memory_count_as_luts():
    util = utilization_from_cells({"LUT6": 2, "RAM32M": 3, "RAM64X1D": 1, "FDRE": 5})
    assert (util.lut, util.lutram, util.ff) == (2 + 3 * 4 + 2, 3 * 4 + 2, 5)


def test_a_small_memory_becomes_distributed_ram_and_a_large_one_block_ram():
    small, large = estimate_design(memory_design(16, 128)), estimate_design(memory_design(512, 72))
    assert small.lutram > 0 and small.bram_tile == 0
    assert large.bram_tile == 1 and large.lutram == 0


def test_every_memory_of_the_top_is_recorded_with_its_shape():
    net = NetworkConfig(sizes=[7, 9, 3], neurons=["lif", "linear"])
    geo = AcceleratorGeometry.from_configs(net, HardwareConfig(lanes=4))
    memories = memories_of(accelerator_design(geo))
    shapes = {m.name: (m.depth, m.width) for m in memories}
    assert len(shapes) == len(memories), "two memories share a name"
    assert shapes["coefficients"] == (geo.plasticity.coeff_words, 64 * 4)
    assert [shapes[f"weights {l}"] for l in range(2)] == [(geo.words(l), 16 * 4) for l in range(2)]
    assert shapes["V 0"] == (9, 16) and "V 1" not in shapes  # a linear layer keeps no V
    assert {"input", "outputs", "traces 0", "events 1", "psums 1"} <= set(shapes)
    # the packed traces: one 16-bit memory per lane, two banks of 2^address_bits(tiles) words
    assert [shapes[f"packed traces 2 lane {p}"] for p in range(4)] == [(2 * 2, 16)] * 4  # 1 tile
    assert [shapes[f"packed traces 1 lane {p}"] for p in range(4)] == [(2 * 4, 16)] * 4  # 3 tiles


def _operator_boxes(net, hw, tmp_path):
    from fireflyp.hdl.operators import black_boxes

    with black_boxes():
        verilog = convert(accelerator_design(AcceleratorGeometry.from_configs(net, hw)), tmp_path).read_text()
    return verilog.count("fp16_add_box #"), verilog.count("fp16_mul_box #")


@pytest.mark.parametrize("pairs, halving", [(4, False), (2, False), (1, True)])
def test_one_engine_pair_holds_every_operator(tmp_path, pairs, halving):
    # ant-like 2 layers at P = 4: ONE psum unit (4 mul + 4 add) and ONE plasticity
    # engine (4 lanes x pairs), whatever the depth; ONE neuron unit, which walks the
    # input stage, the LIF layer and the linear readout (V + I and the trace): 2 adds,
    # and 1 trace multiplier unless the decay is built as a halving
    net = NetworkConfig(sizes=[7, 9, 3], neurons=["lif", "linear"])
    adds, muls = _operator_boxes(net, HardwareConfig(lanes=4, plasticity_pairs=pairs, trace_halving=halving), tmp_path)
    assert adds == 4 + 4 * pairs + 2
    assert muls == 4 + 4 * pairs + (0 if halving else 1)


def test_one_neuron_unit_per_kind_where_the_kinds_trace_adds_would_start_apart(tmp_path):
    # add 3, mul 1: a LIF output comes after the trace's λ·S, a linear one before it, so
    # the two kinds' trace adds start in different cycles: a unit per kind (LIF: V + I and
    # trace; linear: trace), each kind's schedule kept as the cycle model counts it
    net = NetworkConfig(sizes=[7, 9, 3], neurons=["lif", "linear"])
    adds, muls = _operator_boxes(net, HardwareConfig(lanes=4, add_latency=3, mul_latency=1), tmp_path)
    assert adds == 4 + 4 * 4 + 3
    assert muls == 4 + 4 * 4 + 2


def test_trace_halving_needs_lambda_one_half():
    net = NetworkConfig(sizes=[3, 2], neurons=["lif"], lam=0.75)
    with pytest.raises(ValueError, match="lam=0.75"):
        AcceleratorGeometry.from_configs(net, HardwareConfig(lanes=2, trace_halving=True))


@pytest.mark.slow
def test_composed_estimate_agrees_with_a_flat_synthesis():
    # the method `make bench-resources` uses for large tops, against a flat run of a
    # small one (~4 min of Yosys): within 5 % on LUT and FF, exact on DSP
    net = NetworkConfig(sizes=[6, 10, 3], neurons=["lif", "linear"])
    design = accelerator_design(AcceleratorGeometry.from_configs(net, HardwareConfig(lanes=4)))
    flat = estimate_design(design)
    composed = estimate_composed(design).total
    assert composed.dsp == flat.dsp == 4 + 16 + 3
    assert abs(composed.lut - flat.lut) <= 0.05 * flat.lut, (composed, flat)
    assert abs(composed.ff - flat.ff) <= 0.05 * flat.ff, (composed, flat)
