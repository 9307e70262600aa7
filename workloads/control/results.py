"""One episode of a controller on the RTL as one typed record: what
:func:`~fireflyp.workloads.control.evaluate.rtl_episode` returns, what ``fireflyp
control eval --rtl`` prints, what its JSON file holds (``rtl_episode_ant_dir.json``,
written by the suite), and what ``fireflyp report`` reads back. The JSON keys are
the field names; files written before the record existed read back unchanged."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from fireflyp.readers import typed_fields

# the per-step lists, left out of the suite's summary (they are in the episode's own file)
PER_STEP = ("cycles_per_step", "answer_cycles_per_step", "trajectory_rtl", "trajectory_golden")


@dataclass(frozen=True)
class RtlEpisode:
    task: str
    policy: str | None  # the policy file
    target: list[float]
    steps: int
    backend: str
    lanes: int
    clock_mhz: float
    hardware: dict
    bit_identical: bool  # every step's outputs and the final W, V and traces equal the golden model's
    mismatches: list[str]  # the first 20 differences, if any
    cycles_equal_model: bool  # the device counter equals fireflyp.cycles at every step
    cycles_per_step_mean: float  # steady state (from the second step)
    cycles_per_step_max: int
    us_per_step_mean: float  # at clock_mhz
    rtl_return: float
    wall_s: float
    cycles_per_step: list[int] = field(repr=False)
    # the same episode with the FP16 golden model alone as the controller (files from before
    # that comparison existed lack these four)
    golden_return: float | None = None
    trajectories_equal: bool | None = None
    trajectory_rtl: list | None = field(default=None, repr=False)
    trajectory_golden: list | None = field(default=None, repr=False)
    # each step's latency to the RUN's answer (the outputs exist; the update beside the last
    # forward pass may run on), from the RUN response against the counter before the step,
    # and whether it equals fireflyp.cycles.answer_cycles (files from before the early answer lack these)
    answer_cycles_per_step: list[int] | None = field(default=None, repr=False)
    answer_cycles_mean: float | None = None  # steady state (from the second step)
    answer_us_mean: float | None = None  # at clock_mhz
    answers_equal_model: bool | None = None
    # what a step costs on the host link (files from before the count lack these): stream
    # words each way in a steady step (input, RUN, outputs), and their time on the board's
    # UART at ``link_baud``, the bytes on the wire alone (a lower bound: USB round trips add)
    link_words_sent: int | None = None
    link_words_received: int | None = None
    link_baud: int | None = None
    link_us_per_step: float | None = None

    def summary(self) -> str:
        """The line ``fireflyp control eval --rtl`` prints."""
        answer = (
            ""
            if self.answer_cycles_mean is None
            else f"; answered after {self.answer_cycles_mean:.0f} cycles = {self.answer_us_mean:.2f} µs"
        )
        link = (
            ""
            if self.link_us_per_step is None
            else f"; the step's {self.link_words_sent} + {self.link_words_received} stream words take "
            f"{self.link_us_per_step:.0f} µs on a {self.link_baud:,} baud UART"
        )
        return (
            f"RTL episode ({self.steps} steps): bit-identical {self.bit_identical}, cycles == model "
            f"{self.cycles_equal_model}, {self.cycles_per_step_mean:.0f} cycles = {self.us_per_step_mean:.2f} µs "
            f"per control step at {self.clock_mhz:g} MHz{answer}{link}"
        )

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def headline(self) -> dict:
        """Every field but the per-step lists (what the suite's summary keeps)."""
        return {k: v for k, v in self.to_dict().items() if k not in PER_STEP}

    @classmethod
    def from_dict(cls, data: dict, source: str = "RTL episode") -> "RtlEpisode":
        """The record of a JSON file's contents; a missing field is named with ``source``."""
        fields = dataclasses.fields(cls)
        if not isinstance(data, dict):
            raise ValueError(f"{source}: not an RTL episode (a JSON {type(data).__name__})")
        missing = [f.name for f in fields if f.default is dataclasses.MISSING and f.name not in data]
        if missing:
            raise ValueError(f"{source}: not an RTL episode: missing {', '.join(missing)}")
        return cls(**typed_fields(cls, data, source, "RTL episode"))
