"""The host stream protocol (docs/protocol.md): opcodes, memory kinds, config
registers and the header word, shared by the RTL (``host_port``) and every host
driver (simulation or serial), so the two sides cannot drift apart.

Header word: ``op[31:28] kind[27:24] layer[23:20] count[19:0]``; ``CONFIG`` puts
the register in ``kind`` and the value in ``count[15:0]``.
"""

from __future__ import annotations

import enum
import math

COUNT_BITS = 20
MAX_COUNT = (1 << COUNT_BITS) - 1
# the header's fields as (high bit + 1, low bit), the order of an intbv slice [hi:lo]
OP_FIELD = (32, 28)
KIND_FIELD = (28, 24)
LAYER_FIELD = (24, 20)
VALUE_BITS = 16  # CONFIG's value, in count[15:0]
MAX_LAYERS = 14  # flags register: bit 0 clip, bit 1 gate, bits 2.. per-layer enables


class Op(enum.IntEnum):
    NOP = 0
    RESET = 1  # episode reset: W, V, traces -> +0, cycle counter -> 0 (config and θ kept)
    CONFIG = 2  # write a config register (no response)
    WRITE = 3  # address word, then payload (no response)
    READ = 4  # address word; the device answers with the payload
    RUN = 5  # run `count` timesteps on the current input; answers the cycle counter
    DRAIN = 6  # finish a pending last-layer update; answers the cycle counter


class WriteKind(enum.IntEnum):
    COEFF = 0  # layer `layer`: word (tile, j) = 4*P fp16 {α, β, γ, δ} per lane, lane 0 first
    INPUT = 1  # tile words of P fp16 inputs


class ReadKind(enum.IntEnum):
    WEIGHT = 0  # layer `layer`: word (tile, j) = P fp16
    V = 1  # layer `layer`: one fp16 per word (+0 for linear layers)
    TRACE = 2  # group `layer` (0 = input trace): one fp16 per word
    OUTPUT = 3  # the last layer's outputs a: one fp16 per word
    CYCLES = 4  # the cycle counter (32 bits, one word)


class Reg(enum.IntEnum):
    LAM = 0
    V_TH = 1
    V_RESET = 2
    W_MAX = 3
    FLAGS = 4


FLAG_CLIP = 1 << 0
FLAG_GATE = 1 << 1


def flag_plastic(layer: int) -> int:
    return 1 << (2 + layer)


def header(op: Op, kind: int = 0, layer: int = 0, count: int = 0) -> int:
    if not 0 <= count <= MAX_COUNT:
        raise ValueError(f"count={count}: the header holds at most {MAX_COUNT} words")
    if not 0 <= layer < 16 or not 0 <= kind < 16:
        raise ValueError(f"kind={kind}, layer={layer}: each must fit 4 bits")
    return (int(op) << OP_FIELD[1]) | (int(kind) << KIND_FIELD[1]) | (layer << LAYER_FIELD[1]) | count


def words_per_item(kind: str, lanes: int, coeff_beats: int = 1) -> int:
    """32-bit stream words per memory word of each kind (a coefficient word holds
    ``4 / coeff_beats`` fp16 values per lane: ``HardwareConfig.coeff_beats``)."""
    return {
        "coeff": math.ceil(2 * lanes / coeff_beats),
        "input": math.ceil(lanes / 2),
        "weight": math.ceil(lanes / 2),
        "scalar": 1,
    }[kind]
