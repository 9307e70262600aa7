"""The host driver: the accelerator behind the golden model's interface.

>>> acc = Accelerator(net, coeffs, hw, backend="verilator")   # doctest: +SKIP
>>> acc.reset(); y = acc.step(x); acc.weights[0]; acc.cycles   # doctest: +SKIP

Everything goes through the host stream port (docs/protocol.md): configuration
and coefficients at construction, then per step the input, a ``RUN`` and the
outputs. State (``weights``, ``v``, ``traces``) is read back from the device when
first asked for after a step, and ``cycles`` is the device's own counter: clock
cycles spent computing since the last reset (host transfers are not counted).

Reading ``weights`` makes the device finish the last layer's update first, which
it otherwise overlaps with the next step's first layer (the cycle model counts
that drain: :func:`fireflyp.cycles.epilogue_cycles`).
"""

from __future__ import annotations

import numpy as np

from fireflyp.config import HardwareConfig, NetworkConfig, board_hardware
from fireflyp.golden import F16, check_array, check_coeffs
from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design
from fireflyp.hdl.protocol import (
    FLAG_CLIP,
    FLAG_GATE,
    Op,
    ReadKind,
    Reg,
    WriteKind,
    flag_plastic,
    header,
    words_per_item,
)
from fireflyp.rule_schedule import coefficient_beats

from .host_link import open_link


def _bits16(x) -> np.ndarray:
    return np.ascontiguousarray(x, F16).view(np.uint16)


def _as_words(halves: np.ndarray) -> np.ndarray:
    """Rows of 16-bit values -> 32-bit stream words, two per word, low half first."""
    rows = halves.reshape(halves.shape[0], -1)
    if rows.shape[1] % 2:
        rows = np.concatenate([rows, np.zeros((rows.shape[0], 1), np.uint16)], axis=1)
    return np.ascontiguousarray(rows).view(np.uint32).reshape(-1)


class Accelerator:
    """One episode at a time on the RTL, with :class:`fireflyp.golden.Golden`'s interface."""

    def __init__(
        self,
        net: NetworkConfig,
        coeffs,
        hw: HardwareConfig | None = None,
        backend: str = "verilator",
        *,
        plasticity: bool = True,
        vcd: str | None = None,
        link=None,
    ):
        if not isinstance(net, NetworkConfig):
            raise ValueError(f"net: expected a NetworkConfig, got {type(net).__name__}")
        self.net, self.hw = net, hw or board_hardware()
        self.coeffs = check_coeffs(net, coeffs)
        self.plasticity = bool(plasticity)
        self.answer: int | None = None  # the last step's RUN response (see run)
        self.backend = backend if link is None else type(link).__name__
        self.geometry = AcceleratorGeometry.from_configs(net, self.hw)
        self.design = accelerator_design(self.geometry)
        # ``link``: an open HostLink instead (a serial port to the board, ``host_link.SerialLink``)
        self._link = link if link is not None else open_link(self.design, backend, vcd=vcd)
        self._state: dict | None = None  # the state read back, until the device changes it
        self._configure()
        self.reset()

    # --- the Golden interface ---------------------------------------------------------
    @property
    def batch(self) -> int:
        return 1

    def reset(self, batch: int = 1) -> None:
        """Start a new episode: W, V and traces become +0 (on the device, without a
        pass over the memories), and the cycle counter 0."""
        if isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch != 1:
            raise ValueError(f"batch={batch!r}: the accelerator holds one episode; run batches one at a time")
        self._send([header(Op.RESET)])
        self._state = None

    def step(self, x: np.ndarray) -> np.ndarray:
        """One timestep: ``x`` ``(1, n0)`` float16 -> the last layer's outputs ``(1, nL)``."""
        a = check_array("x", x, (1, self.net.sizes[0]))
        self.write_input(a[0])
        self.answer = self.run(1)  # the counter when the outputs existed (the update beside may run on)
        return self.read(ReadKind.OUTPUT, 0, self.net.sizes[-1])[None]

    def run(self, steps: int) -> int:
        """``steps`` timesteps on the input last written; returns the cycle counter when
        the run was answered: its outputs exist, the update beside the last forward pass
        may still run (:func:`fireflyp.cycles.answer_cycles`; :attr:`cycles` waits for it)."""
        self._state = None
        return int(self._link.transact([header(Op.RUN, count=steps)], 1)[0])

    def write_input(self, x: np.ndarray) -> None:
        P = self.hw.lanes
        padded = np.zeros(self.geometry.tiles(self.net.sizes[0]) * P, np.uint16)
        padded[: len(x)] = _bits16(x)
        words = _as_words(padded.reshape(-1, P))
        self._write(WriteKind.INPUT, 0, padded.size // P, words)

    @property
    def weights(self) -> list[np.ndarray]:
        return self._read_state()["weights"]

    @property
    def v(self) -> list[np.ndarray]:
        return self._read_state()["v"]

    @property
    def traces(self) -> list[np.ndarray]:
        return self._read_state()["traces"]

    @property
    def cycles(self) -> int:
        """Clock cycles the device computed since the last reset (its own counter)."""
        return int(self.read_raw(ReadKind.CYCLES, 0, 1)[0])

    @property
    def link_words(self) -> tuple[int, int]:
        """Stream words moved so far, (sent, received): on the board each is four UART
        bytes (docs/protocol.md)."""
        return self._link.words_sent, self._link.words_received

    def drain(self) -> int:
        """Finish a pending last-layer update; returns the cycle counter."""
        return int(self._link.transact([header(Op.DRAIN)], 1)[0])

    def recover(self) -> None:
        """After a framing slip on a serial link (a lost or extra byte: answers missing or
        wrong): a BREAK restarts the board's link and resets the episode, then the
        registers and coefficients are written again, since a command cut short may have
        written part of them."""
        self._link.resynchronise()
        self._configure()
        self.reset()

    def close(self) -> None:
        """End the simulation (or release the serial port); closing twice is harmless,
        and any use after it says so instead of reaching a dead simulator."""
        link, self._link = self._link, _ClosedLink()
        link.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- the protocol -------------------------------------------------------------------
    def _send(self, words) -> None:
        self._link.transact(words, 0)

    def _write(self, kind: WriteKind, layer: int, count: int, payload: np.ndarray) -> None:
        self._send(np.concatenate([np.array([header(Op.WRITE, kind, layer, count), 0], np.uint32), payload]))

    def read_raw(self, kind: ReadKind, layer: int, count: int) -> np.ndarray:
        per = words_per_item("weight" if kind == ReadKind.WEIGHT else "scalar", self.hw.lanes)
        return self._link.transact([header(Op.READ, kind, layer, count), 0], count * per)

    def read(self, kind: ReadKind, layer: int, count: int) -> np.ndarray:
        """``count`` scalar fp16 values of memory ``kind`` (V, TRACE, OUTPUT)."""
        return (self.read_raw(kind, layer, count) & 0xFFFF).astype(np.uint16).view(F16)

    def set_plasticity(self, on: bool) -> None:
        """The global plasticity gate (``Golden.plasticity``). The device first
        finishes an update still pending from the last step, made under the old gate."""
        self.plasticity = bool(on)
        self._send([self._flags_word()])
        self._state = None

    def _flags_word(self) -> int:
        flags = FLAG_GATE if self.plasticity else 0
        flags |= FLAG_CLIP if self.net.w_max is not None else 0
        for l, plastic in enumerate(self.net.plastic):
            flags |= flag_plastic(l) if plastic else 0
        return header(Op.CONFIG, Reg.FLAGS, count=flags)

    def _configure(self) -> None:
        net = self.net
        regs = {
            Reg.LAM: net.lam,
            Reg.V_TH: net.v_th,
            Reg.V_RESET: net.v_reset,
            Reg.W_MAX: 0.0 if net.w_max is None else net.w_max,
        }
        words = [header(Op.CONFIG, reg, count=int(np.float16(v).view(np.uint16))) for reg, v in regs.items()]
        self._send(words + [self._flags_word()])
        for l in range(net.n_layers):
            self._write(WriteKind.COEFF, l, self.geometry.words(l) * self.hw.coeff_beats, self._coefficient_words(l))

    def _coefficient_words(self, layer: int) -> np.ndarray:
        P, beats = self.hw.lanes, self.hw.coeff_beats
        n_out, n_in = self.net.layer_shape(layer)
        tiles = self.geometry.tiles(n_out)
        rows = coefficient_beats(beats)  # the names in each row of a word, lane by lane
        packed = np.zeros((tiles * P, n_in, beats, len(rows[0])), np.uint16)
        for r, names in enumerate(rows):
            for k, name in enumerate(names):
                packed[:n_out, :, r, k] = _bits16(self.coeffs[layer][name])
        # row r of word (tile, j): lane p = synapse (tile*P + p, j), 4 / beats halves each
        words = packed.reshape(tiles, P, n_in, beats, -1).transpose(0, 2, 3, 1, 4).reshape(tiles * n_in * beats, -1)
        return _as_words(words)

    def _read_weights(self, layer: int) -> np.ndarray:
        P = self.hw.lanes
        n_out, n_in = self.net.layer_shape(layer)
        tiles = self.geometry.tiles(n_out)
        raw = self.read_raw(ReadKind.WEIGHT, layer, tiles * n_in)
        halves = raw.view(np.uint16).reshape(tiles, n_in, -1)[:, :, :P]
        return halves.transpose(0, 2, 1).reshape(tiles * P, n_in)[:n_out].view(F16)

    def _read_state(self) -> dict:
        if self._state is None:
            net = self.net
            self._state = {
                "weights": [self._read_weights(l)[None] for l in range(net.n_layers)],
                "v": [self.read(ReadKind.V, l, net.sizes[l + 1])[None] for l in range(net.n_layers)],
                "traces": [self.read(ReadKind.TRACE, g, n)[None] for g, n in enumerate(net.sizes)],
            }
        return self._state


class _ClosedLink:
    """What a closed :class:`Accelerator` talks to."""

    CLOSED = "Accelerator: already closed; open a new one (reset() starts a new episode on an open one)"

    def transact(self, *_):
        raise RuntimeError(self.CLOSED)

    @property
    def words_sent(self) -> int:
        raise RuntimeError(self.CLOSED)

    words_received = words_sent

    def close(self) -> None:
        pass
