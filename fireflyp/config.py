"""Network and hardware configuration: frozen, validated, JSON round trip.

Every constant the accelerator holds in a register is an IEEE binary16 value. A
constant that float16 cannot represent exactly (``lam=0.9``) is rejected with the
nearest representable value in the message instead of being rounded silently, so
the golden model, the RTL registers and the JSON file always hold the same bits.

Examples
--------
>>> net = NetworkConfig(sizes=[29, 128, 8], neurons=["lif", "linear"])
>>> NetworkConfig.from_dict(net.to_dict()) == net
True
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path
from typing import Any, Callable, NoReturn, Sequence, TypeVar

import numpy as np


@dataclasses.dataclass(frozen=True)
class NeuronKind:
    """What the cycle model and the hardware need to know of a neuron kind; its step
    itself is written once per model of the network (docs/extending.md lists them)."""

    name: str
    letter: str  # its letter in a design's name (so two kinds never share a Verilator build)
    thresholded: bool  # compares V with v_th after the add (LIF), or passes its current on (linear)

    def output_latency(self, add_latency: int, mul_latency: int) -> int:
        """Cycles from issuing a neuron to knowing its output ``a``: ``V + I``, then the
        halving and compare (thresholded), or 1. The halving, compare and spike select
        get a register of their own where the trace's ``λ·S`` (ready ``1 + mul_latency``
        after issue) comes later anyway — ``add_latency < mul_latency`` — so it costs no
        cycle and takes the LIF chain off the clock's critical path (docs/timing.md)."""
        if not self.thresholded:
            return 1
        return 1 + add_latency + self.output_registered(add_latency, mul_latency)

    def output_registered(self, add_latency: int, mul_latency: int) -> bool:
        """Whether the thresholded output ``a`` has its own register (see :meth:`output_latency`)."""
        return self.thresholded and add_latency < mul_latency


# the registry: the only list of neuron kinds (config validation, the cycle model and the HDL read it)
NEURON_KINDS = {
    kind.name: kind for kind in (NeuronKind("lif", "l", thresholded=True), NeuronKind("linear", "n", thresholded=False))
}
PLASTICITY_PAIRS = (1, 2, 4)  # divide the rule's four products and four sums
COEFF_BEATS = (1, 2, 4)  # divide a synapse's four coefficients


def _fail(field: str, value: Any, why: str) -> NoReturn:
    raise ValueError(f"{field}={value!r}: {why}")


def check_operator_sharing(pairs: Any, beats: Any) -> None:
    """``ValueError`` naming the field unless ``pairs`` operator pairs per plasticity
    lane and a synapse's coefficients in ``beats`` memory words go together: both
    divide four, and a word's beats fit the ``4 / pairs`` cycles of its interval.
    The one check of :class:`HardwareConfig` and :func:`~fireflyp.rule_schedule.rule_schedule`."""
    if pairs not in PLASTICITY_PAIRS:
        _fail(
            "plasticity_pairs",
            pairs,
            f"must be one of {list(PLASTICITY_PAIRS)} (operators that share the rule's 4 products and 4 sums)",
        )
    interval = 4 // pairs
    if beats not in COEFF_BEATS or beats > interval:
        _fail(
            "coeff_beats",
            beats,
            f"must be one of {[b for b in COEFF_BEATS if b <= interval]} with "
            f"plasticity_pairs={pairs} (one beat per cycle of a synapse's {interval}-cycle interval)",
        )


def _fp16_constant(field: str, value: Any, *, allow_none: bool = False) -> float | None:
    """Check that ``value`` is a finite float exactly representable in binary16."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        _fail(field, value, "must be a number")
    number = float(value)
    if not math.isfinite(number):
        _fail(field, number, "must be finite")
    nearest = float(np.float16(number))
    if nearest != number:
        _fail(field, number, f"is not exactly representable in float16; the nearest value is {nearest!r}")
    return number


def _positive_int(field: str, value: Any, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        _fail(field, value, "must be an integer")
    if value < 1:
        _fail(field, value, "must be >= 1")
    if maximum is not None and value > maximum:
        _fail(field, value, f"must be <= {maximum}")
    return int(value)


# Bounds of what a config can mean, checked before anything is allocated: a layer of the
# accelerator addresses at most 2^20 words (hdl.protocol.COUNT_BITS), and the golden model's
# state for MAX_SYNAPSES synapses (W and four coefficients, float16) is ~2.7 GB.
MAX_WIDTH = 1 << 16
MAX_SYNAPSES = 1 << 28
MAX_LANES = 1024
MAX_OPERATOR_LATENCY = 32  # cycles of one FP16 adder or multiplier: 6 stages do 200 MHz
MAX_MEM_LATENCY = 4


def _check_keys(cls: type, d: Any, where: str) -> None:
    if not isinstance(d, dict):
        raise ValueError(f"{where}: expected a JSON object, got {type(d).__name__}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {unknown}; known fields are {sorted(names)}")


def is_json_text(source: object) -> bool:
    """Whether a ``--net``/``--hw`` value is JSON text rather than a file's path."""
    return str(source).lstrip()[:1] in ("{", "[")


_Config = TypeVar("_Config", bound="_JsonMixin")


class _JsonMixin:
    """``to_dict``/``from_dict`` and ``to_json``/``from_json`` shared by the configs."""

    def to_dict(self) -> dict[str, Any]:
        fields = dataclasses.asdict(self)  # type: ignore[call-overload]  # every subclass is a dataclass
        return {k: list(v) if isinstance(v, tuple) else v for k, v in fields.items()}

    @classmethod
    def from_dict(cls: type[_Config], d: Any, *, where: str | None = None) -> _Config:  # d: checked here
        where = where or cls.__name__
        _check_keys(cls, d, where)
        try:
            return cls(**d)
        except ValueError as err:
            raise ValueError(f"{where}: {err}") from None
        except TypeError as err:  # missing required field
            raise ValueError(f"{where}: {err}") from None

    def to_json(self, path: str | Path | None = None) -> str:
        text = json.dumps(self.to_dict(), indent=2) + "\n"
        if path is not None:
            Path(path).write_text(text)
        return text

    @classmethod
    def from_json(cls: type[_Config], source: str | Path) -> _Config:
        """Load from a JSON file path or a JSON string; errors name the file."""
        from .readers import MAX_CONFIG_BYTES, loads, read_text

        path = None if is_json_text(source) else Path(source)
        where = str(path) if path else f"{cls.__name__} JSON"
        what = f"{cls.__name__} file" if path is not None else f"{cls.__name__} JSON"
        if path is not None:  # a regular file of bounded size: a FIFO or /dev/zero is refused, not read
            text = read_text(path, what, max_bytes=MAX_CONFIG_BYTES)
        elif len(str(source)) > MAX_CONFIG_BYTES:
            raise ValueError(f"{where}: {len(str(source))} characters, more than a config can be ({MAX_CONFIG_BYTES})")
        else:
            text = str(source)
        return cls.from_dict(loads(text, where, what), where=where)


@dataclasses.dataclass(frozen=True)
class NetworkConfig(_JsonMixin):
    """A feed-forward plastic SNN, as in docs/design.md §3.

    Parameters
    ----------
    sizes : sequence of int
        ``[n0, n1, ..., nL]``: input width then the width of each of the ``L >= 1``
        weight layers.
    neurons : sequence of {"lif", "linear"}, optional
        Neuron kind per weight layer. Default: ``lif`` for hidden layers and
        ``linear`` for the output layer (a psum readout).
    lam : float
        Trace decay λ (binary16-exact).
    v_th, v_reset : float
        LIF threshold and reset potential (binary16-exact).
    w_max : float or None
        If set, every weight is clipped to ``[-w_max, w_max]`` after its update.
    plastic : sequence of bool, optional
        Per-layer plasticity enable (default: all layers plastic).
    dense_input : bool
        How the accelerator feeds the input vector to layer 0 (the numbers are the same
        either way: a zero input adds +0, which changes no sum, docs/cycles.md). ``False``:
        layer 0's psum visits the non-zero inputs only, after the input stage has listed
        them (spikes, as MNIST's). ``True``: it visits every input, starting as the input
        stage lists the first, so the listing hides under the pass; for real-valued
        observations, where nearly every input is non-zero (the control tasks).

    Raises
    ------
    ValueError
        Naming the field, for any invalid value.
    """

    # Any sequence goes in; __post_init__ keeps tuples, and fills the two defaults, so a
    # constructed config never holds None for neurons or plastic (hence the ignores).
    sizes: Sequence[int]
    neurons: Sequence[str] = None  # type: ignore[assignment]
    lam: float = 0.5
    v_th: float = 0.5
    v_reset: float = 0.0
    w_max: float | None = None
    plastic: Sequence[bool] = None  # type: ignore[assignment]
    dense_input: bool = False

    def __post_init__(self) -> None:
        def set_(name: str, value: Any) -> None:  # the dataclass is frozen
            object.__setattr__(self, name, value)

        sizes = self.sizes
        if isinstance(sizes, (str, bytes)) or not isinstance(sizes, Sequence):
            _fail("sizes", sizes, "must be a list of layer widths")
        if len(sizes) < 2:
            _fail("sizes", sizes, "needs an input width and at least one layer (L >= 1)")
        set_("sizes", tuple(_positive_int(f"sizes[{i}]", n, MAX_WIDTH) for i, n in enumerate(sizes)))
        if self.synapses > MAX_SYNAPSES:
            _fail(
                "sizes",
                list(self.sizes),
                f"has {self.synapses} synapses, more than {MAX_SYNAPSES} "
                "(the golden model's state would not fit in memory)",
            )
        n_layers = len(self.sizes) - 1

        neurons = self.neurons
        if neurons is None:
            neurons = ["lif"] * (n_layers - 1) + ["linear"]
        if isinstance(neurons, str) or not isinstance(neurons, Sequence) or len(neurons) != n_layers:
            _fail("neurons", neurons, f"must list one neuron kind per layer ({n_layers})")
        for i, kind in enumerate(neurons):
            if kind not in NEURON_KINDS:
                _fail(f"neurons[{i}]", kind, f"unknown neuron kind; choose from {list(NEURON_KINDS)}")
        set_("neurons", tuple(neurons))

        for name in ("lam", "v_th", "v_reset"):
            set_(name, _fp16_constant(name, getattr(self, name)))
        set_("w_max", _fp16_constant("w_max", self.w_max, allow_none=True))
        if self.w_max is not None and self.w_max <= 0:
            _fail("w_max", self.w_max, "must be > 0 (or None for no clip)")

        plastic = self.plastic
        if plastic is None:
            plastic = [True] * n_layers
        if isinstance(plastic, (str, bool)) or not isinstance(plastic, Sequence) or len(plastic) != n_layers:
            _fail("plastic", plastic, f"must list one bool per layer ({n_layers})")
        for i, flag in enumerate(plastic):
            if not isinstance(flag, (bool, np.bool_)):
                _fail(f"plastic[{i}]", flag, "must be true or false")
        set_("plastic", tuple(bool(f) for f in plastic))
        if not isinstance(self.dense_input, (bool, np.bool_)):
            _fail("dense_input", self.dense_input, "must be true or false")
        set_("dense_input", bool(self.dense_input))

    @property
    def n_layers(self) -> int:
        """Number of weight layers ``L``."""
        return len(self.sizes) - 1

    def layer_shape(self, layer: int) -> tuple[int, int]:
        """``(n_out, n_in)`` of weight layer ``layer`` (0-based: layer 0 is ``W[1]`` of docs/design.md §3)."""
        return self.sizes[layer + 1], self.sizes[layer]

    @property
    def shape(self) -> str:
        """The layer sizes as one reads them, ``"29-128-8"``."""
        return "-".join(map(str, self.sizes))

    @property
    def synapses(self) -> int:
        return sum(a * b for a, b in zip(self.sizes[:-1], self.sizes[1:]))


def ant_net() -> NetworkConfig:
    """The deployed ant controller, the default network of the CLI, demo and benchmarks:
    27 observations + the target direction as 8 von Mises units + a constant bias input
    (task version 2, docs/control.md), 128 LIF, 8 actuators; its real-valued inputs are
    dense (``dense_input``)."""
    return NetworkConfig(sizes=[36, 128, 8], neurons=["lif", "linear"], dense_input=True)


_PART = re.compile(r"xc[0-9a-z]+-[0-9a-z]+")  # fullmatch: "$" would let a trailing newline through


@dataclasses.dataclass(frozen=True)
class HardwareConfig(_JsonMixin):
    """Elaboration parameters of the accelerator.

    Parameters
    ----------
    lanes : int
        Processing elements per engine (P in the paper).
    clock_mhz : float
        Core clock used to turn cycle counts into time.
    part : str
        Target FPGA part, e.g. ``xc7a35tcpg236-1`` (the Cmod A7-35T).
    add_latency, mul_latency : int
        Pipeline depth in cycles of the FP16 adder (>= 1: its depth is also the
        recurrence length of the psum accumulation) and multiplier (>= 0).
    mem_latency : int
        Read latency of the block RAMs the engines read (weights, coefficients, event
        lists, traces, psum words, V, inputs): 1, or 2 with the RAMs' output registers
        (DO_REG), one cycle more per read and 2.5 ns less on the path behind it. The cycle model takes
        any value up to 4; the RTL builds 1 and 2.
    plasticity_pairs : {1, 2, 4}
        FP16 multipliers and adders per plasticity lane. The rule has four products
        and four sums per synapse; with fewer operators they take turns and a lane
        takes ``4 / plasticity_pairs`` cycles per synapse (``fireflyp.rule_schedule``).
    trace_halving : bool
        Build the trace decay ``λ·S`` as an exact halving instead of a multiplier:
        the accelerator then runs only networks with ``lam = 0.5`` (same cycles).
    coeff_beats : {1, 2, 4}
        Words the coefficient memory holds one weight word's α, β, γ, δ in
        (``64·P / coeff_beats`` bits each, read on consecutive cycles of a word's
        interval, so at most ``4 / plasticity_pairs``): narrower, deeper words pack
        block RAM better for a few LUTs of read logic, at the same throughput (and,
        at the default latencies, the same cycles: ``fireflyp.rule_schedule``).
    start_register : bool
        A register on the scheduler's start lines: every phase takes one cycle more,
        and the scheduler's decode of the phase and the engines' done lines no longer
        shares a clock cycle with the engines' counters (docs/timing.md).
    add_on_dsp : bool
        Every FP16 adder's alignment and add/subtract on a DSP48E1 (the smaller
        significand times a signed power of two, the larger added by the post-adder)
        instead of a shifter and a carry chain in LUTs: the same function and cycles,
        one DSP48E1 more per adder for a few LUTs and flip-flops fewer; on the board
        default 1 % of its LUTs and a lower estimated clock (176 against 202 MHz), so
        off by default (docs/timing.md).
    wide_groups : bool
        The psum unit's tile groups (the tiles one pass interleaves: each event visits
        every tile of a group, one a cycle, before the next event) as wide as makes the
        layer's pass shortest (``fireflyp.cycles.group_width``) instead of the adder's latency
        ``add_latency``: a group of ``m`` tiles keeps its running sums circulating through
        ``m - add_latency`` registers per lane behind the adder. A layer of 16 tiles at
        latency 6 then runs two groups of 8 (16 slots an event) instead of three of 6
        (18 slots, two of them empty); its neuron walk, which trails the pass group by
        group, is left a larger last group (docs/cycles.md).
    early_update : bool
        Start the update of layer 0 inside the timestep's first phase, as soon as the
        plasticity engine is free (the last layer's pending update is done) and layer 0's
        neuron walk has written its first tile's traces, instead of after layer 0's
        forward pass. The update then runs while the pass still reads layer 0's weights,
        so the psum unit reads a copy of them that the update writes beside the first
        (one weight memory more). The answer comes in the same cycle; the timestep ends
        sooner. Built where it is exact (``fireflyp.cycles.early_update_applies``: two
        or more layers, and layer 0's update no faster per tile than its neuron walk),
        else ignored (docs/cycles.md).
    """

    lanes: int = 16
    clock_mhz: float = 200.0
    part: str = "xc7a35tcpg236-1"
    add_latency: int = 2
    mul_latency: int = 2
    mem_latency: int = 1
    plasticity_pairs: int = 4
    trace_halving: bool = False
    coeff_beats: int = 1
    start_register: bool = False
    add_on_dsp: bool = False
    wide_groups: bool = False
    early_update: bool = False

    def __post_init__(self) -> None:
        bounds = {
            "lanes": MAX_LANES,
            "add_latency": MAX_OPERATOR_LATENCY,
            "mem_latency": MAX_MEM_LATENCY,
            "plasticity_pairs": None,
            "coeff_beats": None,
        }
        for name, maximum in bounds.items():
            object.__setattr__(self, name, _positive_int(name, getattr(self, name), maximum))
        check_operator_sharing(self.plasticity_pairs, self.coeff_beats)
        mul = self.mul_latency
        if isinstance(mul, bool) or not isinstance(mul, (int, np.integer)) or not 0 <= mul <= MAX_OPERATOR_LATENCY:
            _fail("mul_latency", mul, f"must be an integer from 0 to {MAX_OPERATOR_LATENCY}")
        object.__setattr__(self, "mul_latency", int(mul))
        for name in ("trace_halving", "start_register", "add_on_dsp", "wide_groups", "early_update"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                _fail(name, getattr(self, name), "must be true or false")
            object.__setattr__(self, name, bool(getattr(self, name)))
        clock = self.clock_mhz
        if isinstance(clock, bool) or not isinstance(clock, (int, float)) or not math.isfinite(clock) or clock <= 0:
            _fail("clock_mhz", clock, "must be a positive finite number")
        object.__setattr__(self, "clock_mhz", float(clock))
        if not isinstance(self.part, str) or not _PART.fullmatch(self.part.lower()):
            _fail("part", self.part, "must be a Xilinx part name like 'xc7a35tcpg236-1'")


def tiles(n: int, lanes: int) -> int:
    """Words of ``lanes`` values that hold ``n`` of them (the last one padded): how
    the accelerator stores a layer's neurons, ``ceil(n / lanes)``. The one place this
    is computed, for the cycle model and every HDL geometry."""
    return -(-n // lanes)


def two_stage_hardware() -> HardwareConfig:
    """The first board default, before the timing rework: the board's shape with FP16 adder
    and multiplier in two stages (latency 2) and one-cycle memory reads. Estimated at 63 MHz
    (docs/timing.md); the results recorded before the switch ran on it (each record names
    its configuration)."""
    return HardwareConfig(lanes=8, plasticity_pairs=2, trace_halving=True)


# Named configurations (``--hw NAME`` on the command line, :func:`hardware`); each a
# function so that a preset is built when asked for, the one place each is defined.
HARDWARE_PRESETS: dict[str, tuple[str, Callable[[], HardwareConfig]]] = {
    "board": (
        "the Cmod A7-35T's default (P = 8, 2 operator pairs, lam = 0.5 built in, the FP16 units at "
        "latency 6 / 7, registered memory reads and start lines: 200 MHz by the estimate)",
        lambda: board_hardware(),
    ),
    "pipelined": (
        "the board default (its name while the timing rework ran beside the first default)",
        lambda: board_hardware(),
    ),
    "two_stage": (
        "the first board default: FP16 units in two stages, one-cycle reads (63 MHz by the estimate)",
        lambda: two_stage_hardware(),
    ),
    "fast": (
        "P = 16, 4 operator pairs (HardwareConfig()'s defaults; does not fit the xc7a35t)",
        lambda: HardwareConfig(),
    ),
}


def hardware(source: str | Path | None = None) -> HardwareConfig:
    """A hardware configuration by preset name (:data:`HARDWARE_PRESETS`), JSON file or JSON
    text; ``None`` is the board default, the one default of the command line and the API."""
    if source is None:
        return board_hardware()
    if isinstance(source, str) and source in HARDWARE_PRESETS:
        return HARDWARE_PRESETS[source][1]()
    return HardwareConfig.from_json(source)


BOARD_BAUD = 1_000_000
"""The board's UART rate, 8N1: the default of ``hdl.board.BoardConfig``, ``fireflyp
bitstream --baud`` and ``cosim.host_link.open_serial`` (200 core cycles a bit at 200 MHz)."""


def board_hardware() -> HardwareConfig:
    """The board default: the configuration built for the Cmod A7-35T (xc7a35t). Its
    shape (P = 8, 2 operator pairs per plasticity lane) is the fastest of the Pareto
    table of docs/resources.md whose Yosys synthesis fits the part; its registers are
    the timing rework's (docs/timing.md): FP16 adder and multiplier at latency 6 and 7,
    block-RAM output registers, registered start lines, so that the static timing
    estimate reaches 200 MHz (an estimate until Vivado closes timing; the µs it gives
    the ant's steps are in docs/timing.md); its psum groups as wide as shortens each
    layer's pass (``wide_groups``); layer 0's update started inside the timestep's
    first phase (``early_update``)."""
    return HardwareConfig(
        lanes=8,
        plasticity_pairs=2,
        trace_halving=True,
        add_latency=6,
        mul_latency=7,
        mem_latency=2,
        start_register=True,
        wide_groups=True,
        early_update=True,
    )


def board_shape(lanes: int, plasticity_pairs: int) -> HardwareConfig:
    """The board default with another shape (``lanes`` P, operator pairs per plasticity
    lane), its latencies and registers kept: a point of the Pareto grid (docs/resources.md)."""
    return dataclasses.replace(board_hardware(), lanes=lanes, plasticity_pairs=plasticity_pairs)
