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


class TorchGolden(Golden):
    """:class:`Golden` on torch float16 tensors (CPU); identical results."""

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

    def _publish(self) -> None:
        self.weights = [w.numpy() for w in self._w]
        self.v = [v.numpy() for v in self._v]
        self.traces = [s.numpy() for s in self._s]

    def step(self, x: np.ndarray) -> np.ndarray:
        a = torch.from_numpy(check_array("x", x, (self.batch, self.net.sizes[0])))
        net = self.net
        self._s[0] = self._t_lam * self._s[0] + a
        for l in range(net.n_layers):
            self.active_inputs[l] = (a != 0).sum(dim=1).numpy().astype(np.int64)
            current = _psum(self._w[l], a)
            if net.neurons[l] == "lif":
                v = (self._v[l] + current) * torch.tensor(0.5, dtype=HALF)
                fired = v >= self._t_v_th
                a = fired.to(HALF)
                self._v[l] = torch.where(fired, self._t_v_reset, v)
            else:
                a = current
            self._s[l + 1] = self._t_lam * self._s[l + 1] + a
            if self.plasticity and net.plastic[l]:
                self._plasticity(l)
        self._publish()
        return a.numpy()

    def _plasticity(self, l: int) -> None:
        c, w = self._coeffs[l], self._w[l]
        pre, post = self._s[l][:, None, :], self._s[l + 1][:, :, None]
        left = post * pre  # p = S_j · S_i
        left = c["alpha"] * left
        left += c["beta"] * pre  # (α·p) + (β·S_j)
        right = c["gamma"] * post + c["delta"]  # (γ·S_i) + δ
        left += right
        w += left
        if self._t_w_max is not None:
            torch.clamp_(w, -self._t_w_max, self._t_w_max)
