"""What the two shared engines (the psum unit and the plasticity engine) both are
built from: every layer's shape, the lanes, the operator and memory latencies, with the
per-layer counts they derive alike. The accelerator's geometry makes one view of
it per engine (``AcceleratorGeometry.psum``, ``.plasticity``)."""

from __future__ import annotations

import dataclasses

from fireflyp import config

from .memory import address_bits


@dataclasses.dataclass(frozen=True)
class EngineGeometry:
    """``shapes`` holds ``(n_in, n_out)`` of every layer the engine serves (one
    layer at a time; its widths fit the largest)."""

    shapes: tuple
    lanes: int
    add_latency: int = 2
    mul_latency: int = 2
    mem_latency: int = 1  # read latency of the memories the engine reads (memory.READ_LATENCIES)
    add_on_dsp: bool = False  # the adders' alignment and sum on DSP48E1s (HardwareConfig.add_on_dsp)

    def __post_init__(self):
        from .memory import READ_LATENCIES

        if self.mem_latency not in READ_LATENCIES:
            raise ValueError(
                f"mem_latency={self.mem_latency}: the RTL's block RAMs read in one of {READ_LATENCIES} cycles"
            )
        if not self.shapes:
            raise ValueError(f"{type(self).__name__}: shapes: an engine needs at least one layer")
        for n_in, n_out in self.shapes:
            for name, value in (("n_in", n_in), ("n_out", n_out)):
                if value < 1:
                    raise ValueError(f"{name}={value}: must be >= 1")
        for name in ("lanes", "add_latency"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}={getattr(self, name)}: must be >= 1")
        if self.mul_latency < 0:
            raise ValueError(f"mul_latency={self.mul_latency}: must be >= 0")

    @property
    def layers(self) -> int:
        return len(self.shapes)

    def n_in_of(self, layer: int) -> int:
        return self.shapes[layer][0]

    def tiles_of(self, layer: int) -> int:
        """Output tiles (words of P neurons) of ``layer``."""
        return config.tiles(self.shapes[layer][1], self.lanes)

    def largest(self, count) -> int:
        """The largest of ``count(layer)`` over the layers."""
        return max(count(l) for l in range(self.layers))

    def bits(self, count) -> int:
        """Address bits for the largest of ``count(layer)`` over the layers."""
        return address_bits(self.largest(count))
