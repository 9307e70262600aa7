"""The golden model executed by torch's CPU float16 kernels.

Same contract, same API and the same bits as :class:`fireflyp.golden.Golden`, about
ten times faster on large layers: torch computes each float16 ``+`` and ``*`` in
float32 and rounds once, like numpy, but with vectorised kernels. Used where many
FP16 timesteps are needed (evaluating MNIST on the full test set); the numpy model
stays the specification, and ``tests/test_golden_torch.py`` holds the two equal bit
for bit. State is kept in torch tensors; ``weights``, ``v`` and ``traces`` are numpy
views of them.
"""

from __future__ import annotations

import numpy as np
import torch

from .golden import Golden, check_array

HALF = torch.float16


def _psum(w: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
    batch, n_out, _ = w.shape
    acc = torch.zeros((batch, n_out), dtype=HALF)
    active = a != 0
    columns = w.transpose(1, 2).contiguous()  # (B, n_in, n_out): column j is contiguous
    # With finite weights, adding the product of a zero input changes nothing: it is
    # ±0, and a sum that starts at +0 is never -0. So the skip needs no mask then.
    masked = not bool(torch.isfinite(columns).all())
    for j in torch.nonzero(active.any(dim=0)).flatten().tolist():
        term = columns[:, j, :] * a[:, j, None]
        rows = active[:, j]
        if masked and not bool(rows.all()):
            acc = torch.where(rows[:, None], acc + term, acc)  # episodes whose input j is zero keep their sum
        else:
            acc += term
    return acc


def _lif_neuron(v: torch.Tensor, current: torch.Tensor, v_th, v_reset) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`fireflyp.golden.lif_neuron` on tensors."""
    v = (v + current) * torch.tensor(0.5, dtype=HALF)
    fired = v >= v_th
    return fired.to(HALF), torch.where(fired, v_reset, v)


def _plasticity_update(w: torch.Tensor, pre: torch.Tensor, post: torch.Tensor, coeffs, w_max) -> torch.Tensor:
    """:func:`fireflyp.golden.plasticity_update` on tensors: the same adder tree, in place."""
    pre, post = pre[:, None, :], post[:, :, None]
    left = post * pre  # p = S_j · S_i
    left = coeffs["alpha"] * left
    left += coeffs["beta"] * pre  # (α·p) + (β·S_j)
    right = coeffs["gamma"] * post + coeffs["delta"]  # (γ·S_i) + δ
    left += right
    w += left
    if w_max is not None:
        torch.clamp_(w, -w_max, w_max)
    return w


class TorchGolden(Golden):
    """:class:`Golden` on torch float16 tensors (CPU); identical results. It shares
    Golden's timestep (``_step``) and gives its own step functions (the trace update,
    operators only, is Golden's own), state and constants."""

    _psum = staticmethod(_psum)
    _lif_neuron = staticmethod(_lif_neuron)
    _plasticity_update = staticmethod(_plasticity_update)

    def __init__(self, net, coeffs, *, plasticity: bool = True):
        super().__init__(net, coeffs, plasticity=plasticity)
        self._coeffs = [{k: torch.from_numpy(v) for k, v in c.items()} for c in self.coeffs]
        scalar = lambda x: torch.tensor(float(x), dtype=HALF)  # noqa: E731
        self._t_lam, self._t_v_th, self._t_v_reset = scalar(net.lam), scalar(net.v_th), scalar(net.v_reset)
        self._t_w_max = None if net.w_max is None else float(net.w_max)

    def reset(self, batch: int = 1) -> None:
        super().reset(batch)  # validates and builds numpy zeros; keep torch views of them
        self._w = [torch.from_numpy(w) for w in self.weights]
        self._v = [torch.from_numpy(v) for v in self.v]
        self._s = [torch.from_numpy(s) for s in self.traces]

    def _state(self) -> tuple[list, list, list]:
        return self._w, self._v, self._s

    def _constants(self) -> tuple:
        return self._t_lam, self._t_v_th, self._t_v_reset, self._t_w_max

    def _layer_coeffs(self, layer: int):
        return self._coeffs[layer]

    @staticmethod
    def _count_active(a) -> np.ndarray:
        return (a != 0).sum(dim=1).numpy().astype(np.int64)

    def _publish(self) -> None:
        self.weights = [w.numpy() for w in self._w]
        self.v = [v.numpy() for v in self._v]
        self.traces = [s.numpy() for s in self._s]

    def step(self, x: np.ndarray) -> np.ndarray:
        a = torch.from_numpy(check_array("x", x, (self.batch, self.net.sizes[0])))
        out = self._step(a)
        self._publish()
        return out.numpy()
