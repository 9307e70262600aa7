"""The controller network of a task, parameter scales, observation normalization."""

from __future__ import annotations

import dataclasses

import numpy as np

from fireflyp.config import NetworkConfig
from fireflyp.golden import COEFF_NAMES

from . import COEFFICIENT_FORMS, READOUT_SCALE, snn  # noqa: F401  (READOUT_SCALE re-exported)

HIDDEN = 128
W_MAX = 2.0
CLIP_OBS = 5.0
# θ = scale ⊙ z: PGPE searches z with one σ; these put each term where an episode of a
# few hundred steps keeps W well inside ±W_MAX (W grows like δ·t: docs/design.md §7)
PLASTIC_SCALE = dict(alpha=0.05, beta=0.01, gamma=0.01, delta=0.001)
WEIGHT_SCALE = (0.3, 0.1)  # input → hidden, hidden → readout
# The readout is linear, so its post-synaptic trace is the unclipped action (|y| up to
# hundreds) where the hidden layer's is a spike trace ≤ 2: at the hidden layer's scales a
# fresh candidate clipped ~75 % of its actions and drove half of W2 to ±W_MAX within 50
# steps. Its rule terms are searched at READOUT_SCALE of the hidden layer's (the default of
# `fireflyp control train --readout-scale`; 1 is the first campaigns' setting).


def control_net(input_size: int, action_size: int, controller: str) -> NetworkConfig:
    """obs → 128 LIF → actions (linear readout), docs/design.md §3; plastic only for
    ``plastic``. Observations are real-valued, so nearly every input is non-zero: the
    accelerator visits them all (``dense_input``)."""
    plastic = controller == "plastic"
    return NetworkConfig(
        sizes=[input_size, HIDDEN, action_size],
        neurons=["lif", "linear"],
        lam=0.5,
        v_th=0.5,
        v_reset=0.0,
        w_max=W_MAX if plastic else None,
        plastic=[plastic, plastic],
        dense_input=True,
    )


def _block_scale(
    name: str, layer: int, n_layers: int, controller: str, term_scale=None, readout_scale: float = 1.0
) -> float:
    if controller != "plastic":
        return WEIGHT_SCALE[layer]
    scale = PLASTIC_SCALE[name] * (1.0 if term_scale is None else term_scale[COEFF_NAMES.index(name)])
    return scale * (readout_scale if layer == n_layers - 1 else 1.0)


def param_scale(net: NetworkConfig, controller: str, term_scale=None, readout_scale: float = 1.0) -> np.ndarray:
    """Per-parameter scale of the search space, in :func:`snn.param_shapes` order;
    ``term_scale``: multipliers of α, β, γ, δ's built-in scales; ``readout_scale``: a
    further multiplier of the last layer's (both plastic only)."""
    return np.concatenate(
        [
            np.full(rows * cols, _block_scale(name, layer, net.n_layers, controller, term_scale, readout_scale))
            for name, layer, (rows, cols) in snn.param_shapes(net, controller)
        ]
    )


class SearchSpace:
    """What PGPE searches (``z``) and how it becomes the controller's θ.

    * ``synapse``: one coordinate per parameter, θ = scale ⊙ z — every synapse's
      α, β, γ, δ (or weight) searched on its own;
    * ``factored`` (plastic only): each term of a synapse is the sum of a factor of
      its post-synaptic neuron and one of its pre-synaptic neuron,
      ``c_ij = scale · (a_i + b_j) / √2``. The search has ``n_out + n_in`` coordinates
      per term and layer instead of ``n_out · n_in`` (the ant: 1 172 instead of
      18 944); what is deployed is still one α, β, γ, δ per synapse. The 1/√2 keeps
      a synapse's spread under σ equal to the ``synapse`` form's.
    """

    def __init__(
        self,
        net: NetworkConfig,
        controller: str,
        coefficients: str = "synapse",
        term_scale=None,
        readout_scale: float = 1.0,
    ):
        if term_scale is not None and (len(term_scale) != len(COEFF_NAMES) or min(term_scale) <= 0):
            raise ValueError(f"term_scale={term_scale}: four positive multipliers, of {', '.join(COEFF_NAMES)}")
        if coefficients not in COEFFICIENT_FORMS:
            raise ValueError(f"coefficients={coefficients!r}: expected one of {COEFFICIENT_FORMS}")
        if coefficients == "factored" and controller != "plastic":
            raise ValueError(
                "coefficients='factored' factors the plastic rule's coefficients; "
                f"the {controller!r} controller has none"
            )
        self.net, self.controller, self.coefficients = net, controller, coefficients
        self.term_scale = term_scale if controller == "plastic" else None
        if not 0 < readout_scale < np.inf:
            raise ValueError(f"readout_scale={readout_scale}: must be a finite number > 0")
        self.readout_scale = readout_scale if controller == "plastic" else 1.0
        self.blocks = snn.param_shapes(net, controller)
        per_block = [rows * cols if coefficients == "synapse" else rows + cols for _, _, (rows, cols) in self.blocks]
        self.dim = int(sum(per_block))
        self._offsets = np.cumsum([0, *per_block])

    def theta(self, z: np.ndarray) -> np.ndarray:
        """``(C, dim)`` → ``(C, snn.n_params)`` float32, in :func:`snn.param_shapes` order."""
        z = np.asarray(z, np.float64)
        if self.coefficients == "synapse":
            return (z * param_scale(self.net, self.controller, self.term_scale, self.readout_scale)).astype(np.float32)
        blocks = []
        for (name, layer, (rows, cols)), start in zip(self.blocks, self._offsets):
            post, pre = z[:, start : start + rows], z[:, start + rows : start + rows + cols]
            scale = _block_scale(
                name, layer, self.net.n_layers, self.controller, self.term_scale, self.readout_scale
            ) / np.sqrt(2)
            full = (post[:, :, None] + pre[:, None, :]) * scale
            blocks.append(full.reshape(len(z), rows * cols))
        return np.concatenate(blocks, axis=1).astype(np.float32)

    def block_slices(self) -> list[tuple[str, int, slice]]:
        """``(name, layer, slice of z)`` per block: what the training log's σ per term reads."""
        return [
            (name, layer, slice(int(start), int(stop)))
            for (name, layer, _), start, stop in zip(self.blocks, self._offsets[:-1], self._offsets[1:])
        ]


@dataclasses.dataclass
class RunningNorm:
    """Running mean/variance of raw observations (summed moments, merged per generation)."""

    count: float
    total: np.ndarray
    total_sq: np.ndarray

    @classmethod
    def empty(cls, size: int) -> "RunningNorm":
        return cls(0.0, np.zeros(size), np.zeros(size))

    def update(self, count, total, total_sq) -> None:
        self.count += float(count)
        self.total = self.total + np.asarray(total, np.float64)
        self.total_sq = self.total_sq + np.asarray(total_sq, np.float64)

    @property
    def mean(self) -> np.ndarray:
        return self.total / max(self.count, 1.0)

    @property
    def std(self) -> np.ndarray:
        if self.count < 2:
            return np.ones_like(self.total)
        var = self.total_sq / self.count - self.mean**2
        return np.sqrt(np.maximum(var, 1e-4))

    def to_arrays(self, prefix="norm_") -> dict:
        return {
            f"{prefix}count": np.array(self.count),
            f"{prefix}total": self.total,
            f"{prefix}total_sq": self.total_sq,
        }

    @classmethod
    def from_arrays(cls, data, prefix="norm_") -> "RunningNorm":
        """From a checkpoint's or policy's arrays; ValueError naming the array when its
        values cannot be observation statistics (NaN, complex, a negative count, a
        variance below zero), which would silently skew every normalised observation."""
        arrays = {}
        for name in ("count", "total", "total_sq"):
            array = np.asarray(data[f"{prefix}{name}"])
            if array.dtype.kind not in "iuf":
                raise ValueError(f"{prefix}{name}: dtype {array.dtype}, expected real numbers")
            if not np.isfinite(array).all():
                raise ValueError(f"{prefix}{name}: holds NaN or infinite values")
            arrays[name] = array.astype(np.float64)
        count, total, total_sq = arrays["count"], arrays["total"], arrays["total_sq"]
        if count.shape != () or count < 0:
            raise ValueError(f"{prefix}count={count.tolist()}: must be one number >= 0")
        if total.ndim != 1 or total_sq.shape != total.shape:
            raise ValueError(
                f"{prefix}total {total.shape} and {prefix}total_sq {total_sq.shape}: expected two vectors of one length"
            )
        if (total_sq < 0).any() or (count > 0 and (total_sq * count < total**2 * (1 - 1e-9) - 1e-9).any()):
            raise ValueError(f"{prefix}total_sq: below what {prefix}total allows (a negative variance)")
        return cls(float(count), total, total_sq)


def normalize(obs, mean, std, xp=np):
    return xp.clip((obs - mean) / std, -CLIP_OBS, CLIP_OBS)
