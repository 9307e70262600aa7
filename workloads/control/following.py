"""Target following: what an episode achieved against what it was commanded.

A return mixes following the target with staying alive, moving efficiently and
luck; these numbers say whether the controller did what it was asked:

* ``ant_dir``: the torso's displacement (dx, dy) from reset to the last live step,
  its angle, and the absolute angular error to the commanded direction θ
  (wrapped to [0°, 180°]); summarized as the mean error and the fraction of
  episodes within 45°;
* ``halfcheetah_vel``: mean forward velocity over the episode and over its second
  half (after the rule has had time to build weights); summarized as the
  correlation of the achieved mean velocity with v* and the mean |v − v*|;
* ``ur5e_reach``: goals reached per episode and the final distance to the goal
  being pursued.

Inputs are the per-step outcomes a rollout records (``Task.outcome`` after every
step, ``outcome_start`` at reset) and the ``alive`` flags; numpy only, so the
plots and the suite read results without JAX.
"""

from __future__ import annotations

import numpy as np

WITHIN_DEG = 45.0


def achieved(task: str, outcome, start, alive) -> dict[str, np.ndarray]:
    """Per episode: ``outcome (..., T, m)``, ``start (..., m)``, ``alive (..., T)`` → arrays ``(...)``."""
    outcome, start, alive = np.asarray(outcome, np.float64), np.asarray(start, np.float64), np.asarray(alive)
    steps = alive.sum(axis=-1).astype(int)  # alive is 1 up to termination, then 0
    last = np.take_along_axis(outcome, np.maximum(steps - 1, 0)[..., None, None], axis=-2)[..., 0, :]
    if task == "ant_dir":
        d = last - start
        return {
            "dx": d[..., 0],
            "dy": d[..., 1],
            "angle": np.arctan2(d[..., 1], d[..., 0]),
            "distance": np.hypot(d[..., 0], d[..., 1]),
        }
    if task == "halfcheetah_vel":
        v = outcome[..., 0]
        half = v.shape[-1] // 2
        return {"velocity": v.mean(axis=-1), "velocity_second_half": v[..., half:].mean(axis=-1)}
    if task == "ur5e_reach":
        return {"goals_reached": last[..., 0], "final_distance": last[..., 1]}
    raise ValueError(f"task={task!r}: no target-following metrics")


def angular_error_deg(angle, theta) -> np.ndarray:
    """|angle − θ| wrapped onto [0°, 180°]."""
    wrapped = np.angle(np.exp(1j * (np.asarray(angle) - np.asarray(theta))))
    return np.degrees(np.abs(wrapped))


def summarize(task: str, per_episode: dict, targets) -> dict:
    """Summary over episodes ``(E, K)`` of ``K`` targets ``(K, t)``."""
    targets = np.asarray(targets, np.float64)
    if task == "ant_dir":
        error = angular_error_deg(np.asarray(per_episode["angle"]), targets[None, :, 0])
        return {
            "mean_angular_error_deg": float(error.mean()),
            "fraction_within_45deg": float((error <= WITHIN_DEG).mean()),
            "mean_distance": float(np.mean(per_episode["distance"])),
        }
    if task == "halfcheetah_vel":
        v = np.asarray(per_episode["velocity"]).mean(axis=0)  # per target, over episodes
        v_star = targets[:, 0]
        corr = float(np.corrcoef(v, v_star)[0, 1]) if len(v) > 1 and v.std() > 0 else float("nan")
        return {
            "velocity_correlation": corr,
            "mean_abs_velocity_error": float(np.abs(v - v_star).mean()),
            "mean_abs_velocity_error_second_half": float(
                np.abs(np.asarray(per_episode["velocity_second_half"]).mean(axis=0) - v_star).mean()
            ),
            "velocity_range": [float(v.min()), float(v.max())],
        }
    if task == "ur5e_reach":
        return {
            "goals_per_episode": float(np.mean(per_episode["goals_reached"])),
            "mean_final_distance": float(np.mean(per_episode["final_distance"])),
        }
    raise ValueError(f"task={task!r}: no target-following metrics")


def readaptation(velocity, before, after, switch_step: int, *, window: int = 10, closed: float = 0.7) -> np.ndarray:
    """``halfcheetah_vel`` after a target switch: per episode, the steps from ``switch_step``
    until the ``window``-step mean of ``|v - v*|`` (v* the new target ``after``) has closed
    ``closed`` of the gap it had over the ``window`` steps before the switch; NaN where it
    never does, or where there was no gap (the old velocity already within 0.1 m/s of v*).
    ``velocity (K, T)`` per step, ``before``, ``after`` ``(K,)``: one episode per target."""
    velocity = np.asarray(velocity, np.float64)
    after = np.asarray(after, np.float64)[:, None]
    if not window <= switch_step <= velocity.shape[1] - window:
        raise ValueError(f"switch_step={switch_step}: needs {window} steps on each side in {velocity.shape[1]}")
    error = np.abs(velocity - after)
    gap = error[:, switch_step - window : switch_step].mean(axis=1)
    steps = np.full(len(velocity), np.nan)
    for k in range(len(velocity)):
        if gap[k] >= 0.1:  # re-adapted once a window's mean error is down to (1 - closed) of the gap
            steps[k] = _first_window(error[k, switch_step:], window, lambda mean: mean <= (1.0 - closed) * gap[k])
    return steps


def readaptation_along(progress, switch_step: int, *, window: int = 10, closed: float = 0.7) -> np.ndarray:
    """``ant_dir`` after a target switch (to the opposite direction): per episode, the steps
    from ``switch_step`` until the ``window``-step mean speed along the new direction has
    reached ``closed`` of the mean speed along the old one over the ``window`` steps before
    the switch; NaN where it never does, or where the ant was not going the old way
    (mean speed ≤ 0). ``progress (K, T)``: the displacement along each step's commanded
    direction (``Task.progress``), which jumps at the switch, so the speed of that step is
    left out."""
    progress = np.asarray(progress, np.float64)
    if not window + 1 <= switch_step <= progress.shape[1] - window - 1:
        raise ValueError(f"switch_step={switch_step}: needs {window + 1} steps on each side in {progress.shape[1]}")
    speed = np.diff(progress, axis=1)  # speed[:, t - 1]: step t's, progress[t] - progress[t - 1]
    before = speed[:, switch_step - 1 - window : switch_step - 1].mean(axis=1)  # steps switch - window .. switch - 1
    after = speed[:, switch_step:]  # steps switch + 1 ..., along the new direction
    steps = np.full(len(progress), np.nan)
    for k in range(len(progress)):
        if before[k] > 0:  # after[k] starts a step after the switch
            steps[k] = 1 + _first_window(after[k], window, lambda mean: mean >= closed * before[k])
    return steps


def _first_window(values, window: int, reached) -> float:
    """Steps from ``values``' first to the last of the first ``window`` consecutive ones
    whose mean is ``reached`` (a predicate); NaN where none is."""
    means = np.convolve(values, np.ones(window) / window, mode="valid")  # means[i]: values i .. i + window - 1
    hit = np.flatnonzero(reached(means))
    return float(hit[0] + window - 1) if hit.size else np.nan


def headline(task: str, summary: dict) -> str:
    """One table cell: the aim's figure of the task."""
    if task == "ant_dir":
        return (
            f"{summary['mean_angular_error_deg']:.0f}° error, {100 * summary['fraction_within_45deg']:.0f} % within 45°"
        )
    if task == "halfcheetah_vel":
        # no "|" here: the headline sits in a Markdown table cell
        return (
            f"r = {summary['velocity_correlation']:.2f}, mean speed error {summary['mean_abs_velocity_error']:.1f} m/s"
        )
    return f"{summary['goals_per_episode']:.2f} goals, {summary['mean_final_distance']:.2f} m left"
