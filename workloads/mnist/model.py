r"""The MNIST plastic SNN in torch (float32), for training the coefficients.

Each image is one episode: W = 0, V = 0, traces = 0; the image ``x`` (pixels
``k/256``) is the input at every one of ``T`` timesteps; layer 1 is LIF, layer 2 is
``linear`` and the class is the argmax of layer 2's outputs summed over timesteps.
Semantics are those of docs/design.md §3 (the golden model), in float32.

Because the input is constant, the input trace is :math:`S_0(t) = c_t x` with
:math:`c_t = \sum_{k<t} \lambda^k`, and since :math:`\Delta w` does not depend on
:math:`w`, layer 1's current needs no per-image weight tensor:

.. math::

    I_1(t) = A \odot \sum_{\tau<t} c_\tau S_1(\tau) + B \sum_{\tau<t} c_\tau
             + G \odot \sum_{\tau<t} S_1(\tau) + (t-1) D

with the four projections :math:`A = \alpha (x^2)`, :math:`B = \beta (x^2)`,
:math:`G = \gamma x`, :math:`D = \delta x`. Layer 2 (10 x 1024) keeps its per-image
weights literally. The spike uses a fast-sigmoid surrogate
:math:`1 / (1 + 10|V - v_{th}|)^2`; the reset is kept out of the gradient.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from fireflyp.config import NetworkConfig
from fireflyp.golden import COEFF_NAMES

from .network import MNIST_NET  # noqa: F401  (re-exported)

MNIST_SIZES = (784, 1024, 10)
# Initial scales per layer and term (alpha, beta, gamma, delta): docs/design.md §7
INIT_SCALES = ((0.01, 0.05, 0.01, 0.05), (1e-3, 0.01, 1e-3, 0.01))
VARIANTS = ("full", "delta_only", "shared")


class _FastSigmoidSpike(torch.autograd.Function):
    @staticmethod
    def forward(ctx, u):
        ctx.save_for_backward(u)
        return (u >= 0).to(u.dtype)

    @staticmethod
    def backward(ctx, grad):
        (u,) = ctx.saved_tensors
        return grad / (1 + 10 * u.abs()) ** 2


spike = _FastSigmoidSpike.apply


class PlasticMnist(nn.Module):
    """Learnable α, β, γ, δ per synapse (``variant="full"``), δ only (a static
    network whose weights ramp as ``(t-1)·δ``) or one scalar per term and layer
    (``"shared"``)."""

    def __init__(self, net: NetworkConfig, variant: str = "full", seed: int = 0):
        super().__init__()
        if variant not in VARIANTS:
            raise ValueError(f"variant={variant!r}: choose from {list(VARIANTS)}")
        if tuple(net.sizes) != MNIST_SIZES or net.neurons != ("lif", "linear"):
            raise ValueError(f"net: the MNIST model is {MNIST_SIZES} with neurons (lif, linear), got {net.sizes}")
        self.net, self.variant = net, variant
        gen = torch.Generator().manual_seed(seed)
        self.terms = nn.ParameterList()
        for l, scales in enumerate(INIT_SCALES):
            shape = net.layer_shape(l) if variant != "shared" else (1, 1)
            for name, scale in zip(COEFF_NAMES, scales):
                trainable = variant != "delta_only" or name == "delta"
                value = torch.randn(shape, generator=gen) * scale if trainable else torch.zeros(shape)
                self.terms.append(nn.Parameter(value, requires_grad=trainable))

    def coeff(self, layer: int, name: str) -> torch.Tensor:
        return self.terms[4 * layer + COEFF_NAMES.index(name)]

    def forward(self, x: torch.Tensor, timesteps: int, fp16_coeffs: bool = False) -> torch.Tensor:
        """Summed layer-2 outputs ``(B, 10)`` for images ``x`` ``(B, 784)``.

        ``fp16_coeffs``: use the coefficients rounded to float16 (straight-through
        gradient), for FP16-aware fine-tuning.
        """
        c = {(l, n): self.coeff(l, n) for l in range(2) for n in COEFF_NAMES}
        if fp16_coeffs:
            c = {k: v + (v.half().float() - v).detach() for k, v in c.items()}
        if self.variant == "shared":
            c = {(l, n): v.expand(self.net.layer_shape(l)) for (l, n), v in c.items()}
        lam, v_th, v_reset = self.net.lam, self.net.v_th, self.net.v_reset
        batch = x.shape[0]
        xx = x * x
        proj_a, proj_b = xx @ c[0, "alpha"].T, xx @ c[0, "beta"].T
        proj_g, proj_d = x @ c[0, "gamma"].T, x @ c[0, "delta"].T
        v1 = x.new_zeros(batch, 1024)
        s1 = x.new_zeros(batch, 1024)
        sum_cs, sum_s, sum_c = torch.zeros_like(s1), torch.zeros_like(s1), 0.0
        w2 = x.new_zeros(batch, 10, 1024)
        s2 = x.new_zeros(batch, 10)
        out = x.new_zeros(batch, 10)
        c_t = 0.0
        for t in range(1, timesteps + 1):
            c_t = 1.0 + lam * c_t if t > 1 else 1.0  # S0(t) = c_t · x
            current = proj_a * sum_cs + proj_b * sum_c + proj_g * sum_s + (t - 1) * proj_d
            v1 = (v1 + current) * 0.5
            fired = spike(v1 - v_th)
            v1 = torch.where(fired.detach() > 0, torch.full_like(v1, v_reset), v1)
            s1 = lam * s1 + fired
            sum_cs, sum_s, sum_c = sum_cs + c_t * s1, sum_s + s1, sum_c + c_t
            current2 = torch.einsum("bki,bi->bk", w2, fired)
            out = out + current2
            s2 = lam * s2 + current2
            pre, post = s1[:, None, :], s2[:, :, None]
            w2 = w2 + (c[1, "alpha"] * (pre * post) + c[1, "beta"] * pre + c[1, "gamma"] * post + c[1, "delta"])
        return out

    def fp16_coeffs(self) -> list[dict[str, np.ndarray]]:
        """The coefficients as the golden model and the accelerator take them."""
        result = []
        for l in range(2):
            shape = self.net.layer_shape(l)
            result.append({n: self.coeff(l, n).detach().expand(shape).numpy().astype(np.float16) for n in COEFF_NAMES})
        return result
