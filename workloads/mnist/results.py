"""The result of an MNIST evaluation as one typed record: what
:func:`~fireflyp.workloads.mnist.evaluate.evaluate` returns, what ``fireflyp mnist
eval`` prints, what its ``--json`` file holds and what ``fireflyp report`` reads back.

The JSON keys are the record's fields, except the cycle figures, which keep the
names that say where they come from: ``predicted_cycles_per_image`` and
``predicted_fps`` for the cycle model on the golden model's activity,
``rtl_cycles_per_image`` and ``rtl_fps`` for the RTL's own counter. Files written
before the record existed read back unchanged."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from fireflyp.readers import typed_fields


@dataclass(frozen=True)
class MnistEvaluation:
    backend: str  # "golden" or an RTL simulator
    engine: str  # golden: "torch" | "numpy"; RTL: "rtl"
    coeffs: str  # the coefficient file, or "shipped"
    split: str  # "test" | "validation"
    start: int
    count: int
    correct: int
    timesteps: int
    plasticity: bool
    encoding: str
    wall_seconds: float
    clock_mhz: float
    lanes: int
    cycles_per_image: float  # mean over the images
    fps: float  # frames/s at clock_mhz from cycles_per_image
    cycles_source: str
    predictions: list[int] = field(repr=False)
    # the RTL's checks (None for the golden model)
    workers: int | None = None
    hardware: dict | None = None
    predictions_match_golden: bool | None = None
    model_cycles_match: bool | None = None
    state_mismatches: list[dict] | None = None
    states_checked: int | None = None  # images whose final W, V and traces were read back and compared
    # how the shards were run (evaluate._shard_runs): worker seconds summed over sessions, commits, CPUs
    shard_runs: dict | None = None

    @property
    def accuracy(self) -> float:
        return self.correct / self.count

    @property
    def images(self) -> str:
        """Which images, for a table's source column: the whole split, its first ``count``,
        or the range."""
        from .data import IMAGES, VALIDATION_SIZE

        whole = IMAGES["test"] if self.split == "test" else VALIDATION_SIZE
        if self.start == 0 and self.count == whole:
            return f"all {whole:,} {self.split} images".replace(",", " ")
        if self.start == 0:
            return f"first {self.count} {self.split} images"
        return f"{self.split} images {self.start}–{self.start + self.count - 1}"

    @property
    def on_rtl(self) -> bool:
        return self.engine == "rtl"

    @property
    def exact(self) -> bool | None:
        """On the RTL: every prediction, every cycle count and every final state equal
        the golden model's and the cycle model's."""
        if not self.on_rtl:
            return None
        return bool(self.predictions_match_golden and self.model_cycles_match and not self.state_mismatches)

    def summary(self) -> str:
        """The line ``fireflyp mnist eval`` prints."""
        if self.on_rtl:
            timing = (
                f"RTL: {self.cycles_per_image:,.0f} cycles/image, {self.fps:,.0f} frames/s; "
                f"predictions == golden: {self.predictions_match_golden}, cycles == cycle model: "
                f"{self.model_cycles_match}, state mismatches: {len(self.state_mismatches or [])}"
                + (
                    ""
                    if self.states_checked in (None, self.count)
                    else f" (state read back for {self.states_checked} of the {self.count} images)"
                )
            )
        else:
            timing = f"cycle model: {self.cycles_per_image:,.0f} cycles/image, {self.fps:,.0f} frames/s"
        gate = "on" if self.plasticity else "off"
        return (
            f"{self.correct}/{self.count} {self.split} images correct: accuracy {self.accuracy:.4f} "
            f"(FP16 {self.backend}, T={self.timesteps}, plasticity {gate}); {timing} at {self.clock_mhz:g} MHz"
        )

    def to_dict(self) -> dict:
        out = dataclasses.asdict(self)
        prefix = "rtl" if self.on_rtl else "predicted"
        out[f"{prefix}_cycles_per_image"] = out.pop("cycles_per_image")
        out[f"{prefix}_fps"] = out.pop("fps")
        out["accuracy"] = self.accuracy
        return {key: value for key, value in out.items() if value is not None}

    @classmethod
    def from_dict(cls, data: dict, source: str = "MNIST result") -> "MnistEvaluation":
        """The record of a JSON file's contents; a missing field is named with ``source``."""
        if not isinstance(data, dict):
            raise ValueError(f"{source}: not an MNIST evaluation (a JSON {type(data).__name__})")
        data = dict(data)
        prefix = "rtl" if data.get("engine") == "rtl" else "predicted"
        for name in ("cycles_per_image", "fps"):
            if f"{prefix}_{name}" in data:
                data[name] = data.pop(f"{prefix}_{name}")
        names = {f.name for f in dataclasses.fields(cls)}
        required = [
            f.name
            for f in dataclasses.fields(cls)
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        ]
        missing = [name for name in required if name not in data]
        if missing:
            raise ValueError(f"{source}: not an MNIST evaluation: missing {', '.join(missing)}")
        return cls(
            **typed_fields(cls, {key: value for key, value in data.items() if key in names}, source, "MNIST evaluation")
        )
