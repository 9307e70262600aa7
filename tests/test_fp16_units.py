"""The FP16 units, bit-exact against numpy.float16 on every backend (NaN = NaN), and
numpy.float16 itself held to a second, independent oracle: Berkeley SoftFloat."""

import numpy as np
import pytest
import softfloatpy as sf

from fireflyp.cosim.backends import VerilatorBackend
from fireflyp.cosim.fp16_units import mismatches, reference, run
from fireflyp.hdl.design import convert, lint
from fireflyp.hdl.units import unexpected_warnings, unit_design

F16 = np.float16
SPECIAL_VALUES = [
    0x0000,
    0x0001,
    0x0002,
    0x01FF,
    0x0200,
    0x03FF,  # zero, subnormal edges
    0x0400,
    0x0401,
    0x07FF,
    0x0800,  # smallest normals
    0x3BFF,
    0x3C00,
    0x3C01,
    0x4000,  # around one
    0x7BFE,
    0x7BFF,  # largest normals
    0x7C00,
    0x7C01,
    0x7E00,
    0x7FFF,  # inf, NaNs
]
SPECIALS = np.array(SPECIAL_VALUES + [v | 0x8000 for v in SPECIAL_VALUES], np.uint16)
RANDOM_COUNT = {"myhdl": 10_000, "icarus": 10_000}


def special_pairs():
    a, b = np.meshgrid(SPECIALS, SPECIALS)
    return a.ravel(), b.ravel()


SOFTFLOAT_OPS = {"add": sf.f16_add, "mul": sf.f16_mul}
SOFTFLOAT_SAMPLE = 200_000  # pairs per check held to SoftFloat too (about 0.2 s)


def softfloat(op, a, b):
    """Berkeley SoftFloat's binary16 result, round to nearest even, as bit patterns
    (softfloatpy takes big-endian bytes). ``half`` is a multiplication by 0.5."""
    sf.set_rounding_mode(sf.RoundingMode.NEAR_EVEN)
    if op == "half":
        op, b = "mul", np.full_like(a, 0x3800)
    fn, f16 = SOFTFLOAT_OPS[op], sf.Float16.from_bytes
    out = [
        fn(f16(int(x).to_bytes(2, "big")), f16(int(y).to_bytes(2, "big"))).to_bytes()
        for x, y in zip(a.tolist(), b.tolist())
    ]
    return np.frombuffer(b"".join(out), ">u2").astype(np.uint16)


def assert_numpy_is_softfloat(op, a, b, expected):
    """numpy.float16's results equal SoftFloat's on (a sample of) the vectors."""
    if op not in ("add", "mul", "half"):
        return
    pick = (
        np.arange(len(a))
        if len(a) <= SOFTFLOAT_SAMPLE
        else np.random.default_rng(len(a)).choice(len(a), SOFTFLOAT_SAMPLE, replace=False)
    )
    oracle = softfloat(op, a[pick], b[pick])
    bad = mismatches(oracle, expected[pick], op)
    detail = [
        f"{op}({a[pick][i]:#06x}, {b[pick][i]:#06x}): numpy {expected[pick][i]:#06x}, SoftFloat {oracle[i]:#06x}"
        for i in bad[:5]
    ]
    assert len(bad) == 0, f"numpy and SoftFloat disagree on {len(bad)} of {len(pick)}: " + "; ".join(detail)


def assert_exact(op, a, b, y):
    expected = reference(op, a, b)
    assert_numpy_is_softfloat(op, a, b, expected)
    bad = mismatches(expected, y, op)
    detail = [f"{op}({a[i]:#06x}, {b[i]:#06x}) = {y[i]:#06x}, numpy {expected[i]:#06x}" for i in bad[:5]]
    assert len(bad) == 0, f"{len(bad)} of {len(a)} differ: " + "; ".join(detail)


def positive_limits(b):
    """Clip limits must be positive and finite: map any bits to 0x0001..0x7BFF."""
    return (b % 0x7BFF + 1).astype(np.uint16)


@pytest.mark.smoke
@pytest.mark.parametrize("op", ["add", "add_dsp", "mul"])
def test_special_pairs(op, backend):
    a, b = special_pairs()
    assert_exact(op, a, b, run(op, a, b, backend=backend))


@pytest.mark.parametrize("op", ["ge", "half", "clip"])
def test_helper_units_on_specials(op, backend):
    a, b = special_pairs()
    if op == "clip":
        b = positive_limits(b)
    assert_exact(op, a, b, run(op, a, b, backend=backend))


def hard_cases(rng, n):
    """Near-cancellation, overflow and underflow sets, n pairs each, and uniform bits."""

    def bits(sign, exp, man):
        return ((sign << 15) | (exp << 10) | man).astype(np.uint16)

    uniform_a = rng.integers(0, 1 << 16, n, dtype=np.uint32).astype(np.uint16)
    uniform_b = rng.integers(0, 1 << 16, n, dtype=np.uint32).astype(np.uint16)
    # a + b with b ~ -a: the opposite sign, a mantissa a few ulps away, exponent equal or one off
    near_a = rng.integers(0, 1 << 16, n, dtype=np.uint32).astype(np.uint16)
    offset = rng.integers(-8, 9, n)
    near_b = ((near_a.astype(np.int64) ^ 0x8000) + offset).clip(0, 0xFFFF).astype(np.uint16)

    # large exponents: sums and products that overflow, or round up into infinity
    def big():
        return bits(rng.integers(0, 2, n), rng.integers(15, 31, n), rng.integers(0, 1024, n))

    # small exponents and subnormals: products that underflow and round near 2^-24
    def small():
        return bits(rng.integers(0, 2, n), rng.integers(0, 16, n), rng.integers(0, 1024, n))

    a = np.concatenate([uniform_a, near_a, big(), small(), small()])
    b = np.concatenate([uniform_b, near_b, big(), small(), big()])
    return a, b


@pytest.mark.parametrize("op", ["add", "add_dsp", "mul"])
def test_random_vectors(op, backend):
    rng = np.random.default_rng({"add": 1, "add_dsp": 1, "mul": 2}[op])
    if backend == "verilator":
        a, b = hard_cases(rng, 2_000_000)  # 10 M pairs
    else:
        a, b = hard_cases(rng, RANDOM_COUNT[backend] // 5)
    assert len(a) >= (10_000_000 if backend == "verilator" else 10_000)
    assert_exact(op, a, b, run(op, a, b, backend=backend))


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
def test_half_exhaustive_on_verilator(backend):
    a = np.arange(1 << 16, dtype=np.uint32).astype(np.uint16)
    assert_exact("half", a, a, run("half", a, a, backend=backend))


@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
@pytest.mark.parametrize("op", ["ge", "clip"])
def test_compare_and_clip_random_on_verilator(op, backend):
    rng = np.random.default_rng(3)
    a = rng.integers(0, 1 << 16, 1_000_000, dtype=np.uint32).astype(np.uint16)
    b = rng.integers(0, 1 << 16, 1_000_000, dtype=np.uint32).astype(np.uint16)
    if op == "clip":
        b = positive_limits(b)
    assert_exact(op, a, b, run(op, a, b, backend=backend))


@pytest.mark.smoke
@pytest.mark.parametrize("op", ["add", "mul"])
def test_numpy_reference_equals_softfloat_without_a_simulator(op):
    """The reference every unit test uses, on specials, hard cases and uniform bits."""
    a, b = special_pairs()
    assert_numpy_is_softfloat(op, a, b, reference(op, a, b))
    a, b = hard_cases(np.random.default_rng(7), SOFTFLOAT_SAMPLE // 5)
    assert_numpy_is_softfloat(op, a, b, reference(op, a, b))


def test_softfloat_oracle_sees_a_wrong_result():
    """The second oracle is not vacuous: one flipped bit of numpy's answer is caught."""
    a, b = special_pairs()
    wrong = reference("add", a, b).copy()
    wrong[5] ^= 1
    with pytest.raises(AssertionError, match="numpy and SoftFloat disagree on 1 "):
        assert_numpy_is_softfloat("add", a, b, wrong)


@pytest.mark.parametrize("op", ["add", "add_dsp", "mul"])
@pytest.mark.parametrize("latency", [0, 1, 3, 4, 5, 6, 7, 8])
def test_every_latency_gives_the_same_results(op, latency):
    rng = np.random.default_rng(latency)
    a, b = hard_cases(rng, 200)
    assert_exact(op, a, b, run(op, a, b, backend="myhdl", latency=latency))


def test_results_arrive_after_exactly_latency_cycles():
    from fireflyp.cosim.backends import get_backend

    one, two = np.uint16(0x3C00), np.uint16(0x4000)
    a = np.array([one, two] + [0] * 10, np.uint16)
    for latency in range(9):  # every slot of both units filled, then one output register more
        for add in ("add", "add_dsp"):
            y = get_backend("myhdl").stream(unit_design(add, latency), {"a": a, "b": a})["y"]
            assert y[latency] == 0x4000 and y[latency + 1] == 0x4400, f"{add} {latency}"  # 1+1, then 2+2
        y = get_backend("myhdl").stream(unit_design("mul", latency), {"a": a, "b": a})["y"]
        assert y[latency] == 0x3C00 and y[latency + 1] == 0x4400, f"mul {latency}"  # 1*1, then 2*2


@pytest.mark.parametrize(
    "op, latencies",
    [
        ("add", [0, 1, 2, 3, 4, 5, 6, 7]),
        ("add_dsp", [0, 1, 2, 3, 4, 5, 6, 7]),
        ("mul", [0, 1, 2, 3, 4, 5, 6, 7, 8]),
        ("ge", [0, 1]),
        ("half", [0, 1]),
        ("clip", [0, 1]),
    ],
)
def test_converted_verilog_passes_verilator_lint(op, latencies, tmp_path):
    for latency in latencies:
        # ports the uniform harness keeps but the unit ignores are expected
        warnings = unexpected_warnings(lint(convert(unit_design(op, latency), tmp_path)), op, latency)
        assert warnings == [], f"{op} latency {latency}: {warnings}"


def test_verilator_build_cache_key_follows_verilog_and_options():
    backend = VerilatorBackend()
    folder, _, _ = backend.build_folder(unit_design("add", 2))
    assert backend.build_folder(unit_design("add", 2))[0] == folder
    assert backend.build_folder(unit_design("add", 3))[0] != folder

    class Faster(VerilatorBackend):
        VERILATOR_FLAGS = ("-O2",)

    assert Faster().build_folder(unit_design("add", 2))[0] != folder


def test_bad_vectors_are_rejected_clearly():
    a = np.zeros(4, np.uint16)
    with pytest.raises(ValueError, match="a_bits: expected a 1-D numpy.uint16"):
        run("add", a.astype(np.int32), a, backend="myhdl")
    with pytest.raises(ValueError, match="lengths differ"):
        run("add", a, a[:2], backend="myhdl")
    with pytest.raises(ValueError, match="op 'div': unknown"):
        run("div", a, a, backend="myhdl")
    with pytest.raises(ValueError, match="backend 'modelsim': unknown"):
        run("add", a, a, backend="modelsim")
    with pytest.raises(ValueError, match="latency=-1"):
        unit_design("add", -1)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["verilator"], indirect=True)
@pytest.mark.parametrize("op", ["add", "add_dsp", "mul"])
def test_every_pair_with_a_subnormal_or_zero_operand(op, backend):
    """2 x 1024 subnormal/zero values of a against all 65 536 b: 134 M pairs per op."""
    every_b = np.arange(1 << 16, dtype=np.uint32).astype(np.uint16)
    for start in (0x0000, 0x8000):
        for chunk in range(start, start + 0x400, 128):
            a = np.repeat(np.arange(chunk, chunk + 128, dtype=np.uint32).astype(np.uint16), 1 << 16)
            b = np.tile(every_b, 128)
            assert_exact(op, a, b, run(op, a, b, backend=backend))
