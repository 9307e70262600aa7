"""The closed-form training model equals the golden model's step run literally per image
(its step functions, in float64), and training learns."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from fireflyp.golden import COEFF_NAMES, lif_neuron, plasticity_update, trace_update  # noqa: E402
from fireflyp.workloads.mnist.data import mnist_arrays  # noqa: E402
from fireflyp.workloads.mnist.model import MNIST_NET, PlasticMnist  # noqa: E402
from fireflyp.workloads.mnist.shipped import load_coeffs, save_coeffs  # noqa: E402
from fireflyp.workloads.mnist.train import TrainConfig, images_as_float, train  # noqa: E402


def literal(coeffs, x, timesteps, lam=0.5, v_th=0.5, v_reset=0.0):
    """The golden model's timestep (``Golden._step``'s order) in float64 with its own step
    functions — ``trace_update``, ``lif_neuron``, ``plasticity_update`` (the rule's adder
    tree) — and explicit per-image weight matrices; the psum is a float64 product (the
    golden model's accumulates in float16, the numeric contract, which the float training
    model does not follow)."""
    c = [{n: coeffs[l][n].astype(np.float64) for n in COEFF_NAMES} for l in range(2)]
    lam, v_th, v_reset = np.float64(lam), np.float64(v_th), np.float64(v_reset)
    w = [np.zeros((1, 1024, 784)), np.zeros((1, 10, 1024))]
    v1, s = np.zeros((1, 1024)), [np.zeros((1, 784)), np.zeros((1, 1024)), np.zeros((1, 10))]
    out = np.zeros(10)
    for _ in range(timesteps):
        a = x[None]
        s[0] = trace_update(s[0], a, lam)
        for l in range(2):
            current = np.einsum("bij,bj->bi", w[l], a)
            a, v1 = lif_neuron(v1, current, v_th, v_reset) if l == 0 else (current, v1)
            s[l + 1] = trace_update(s[l + 1], a, lam)
            plasticity_update(w[l], s[l], s[l + 1], c[l], None)
        out += a[0]
    return out


def test_closed_form_equals_literal_simulation():
    model = PlasticMnist(MNIST_NET, "full", seed=3).double()
    images, _ = mnist_arrays(train=False)
    x = images_as_float(images[:3]).double()
    coeffs = [{n: model.coeff(l, n).detach().numpy() for n in COEFF_NAMES} for l in range(2)]
    with torch.no_grad():
        fast = model(x, timesteps=4).numpy()
    for b in range(3):
        np.testing.assert_allclose(fast[b], literal(coeffs, x[b].numpy(), 4), rtol=1e-9, atol=1e-9)


def test_variants_tie_coefficients_as_documented():
    delta_only = PlasticMnist(MNIST_NET, "delta_only")
    assert not delta_only.coeff(0, "alpha").requires_grad and not delta_only.coeff(0, "alpha").any()
    assert delta_only.coeff(0, "delta").requires_grad
    shared = PlasticMnist(MNIST_NET, "shared")
    assert sum(p.numel() for p in shared.parameters()) == 8
    with pytest.raises(ValueError, match="variant='hebb'"):
        PlasticMnist(MNIST_NET, "hebb")


def test_tiny_training_reduces_the_loss_and_resumes(tmp_path, capsys):
    config = TrainConfig(epochs=2, timesteps=2, limit=512, batch=64, fp16_finetune=1, validation_limit=500)
    meta = train(tmp_path, config, progress=False)
    log = [json.loads(line) for line in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in log] == [1, 2]
    assert log[1]["loss"] < log[0]["loss"] < np.log(10) + 0.5
    assert meta["validation_accuracy_float32"] > 0.5  # 512 images, 2 epochs: well above chance
    coeffs, saved = load_coeffs(tmp_path / "coeffs.npz")
    assert coeffs[0]["alpha"].shape == (1024, 784) and coeffs[0]["alpha"].dtype == np.float16
    assert saved["train"]["timesteps"] == 2
    train(tmp_path, config, progress=False)  # already finished: resumes after epoch 2, trains nothing more
    assert "resuming" in capsys.readouterr().out
    assert len((tmp_path / "log.jsonl").read_text().splitlines()) == 2
    with pytest.raises(ValueError, match="checkpoint was made with"):
        train(tmp_path, TrainConfig(epochs=3, timesteps=2, limit=512, batch=64, validation_limit=500), progress=False)


def test_coefficient_files_are_validated(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        load_coeffs(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz: not a .npz archive"):
        load_coeffs(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))  # an archive, but not ours
    with pytest.raises(ValueError, match="other.npz: not a fireflyp coefficient file .KeyError"):
        load_coeffs(tmp_path / "other.npz")
    coeffs = [{n: np.zeros(MNIST_NET.layer_shape(l), np.float32) for n in COEFF_NAMES} for l in range(2)]
    path = save_coeffs(tmp_path / "c.npz", coeffs, {"net": MNIST_NET.to_dict(), "train": {"timesteps": 4}})
    assert load_coeffs(path)[0][1]["delta"].dtype == np.float16  # saved as float16


ABLATION_ROWS = [
    {
        "run": "full_T4",
        "variant": "full",
        "timesteps": 4,
        "gate": "on",
        "float32_validation_accuracy": 0.9812,
        "fp16_validation_accuracy": 0.975,
        "fp16_images": 2000,
        "train_seconds": 214.0,
    },
    {
        "run": "full_T4_gate_off",
        "variant": "full",
        "timesteps": 4,
        "gate": "off",
        "float32_validation_accuracy": None,
        "fp16_validation_accuracy": 0.0875,
        "fp16_images": 2000,
        "train_seconds": 0.0,
    },
    {
        "run": "delta_only_T4",
        "variant": "delta_only",
        "timesteps": 4,
        "gate": "on",
        "float32_validation_accuracy": 0.99,
        "fp16_validation_accuracy": 0.99,
        "fp16_images": 2000,
        "train_seconds": 20.0,
    },
    {
        "run": "full_T8",
        "variant": "full",
        "timesteps": 8,
        "gate": "on",
        "float32_validation_accuracy": 0.97,
        "fp16_validation_accuracy": 0.97,
        "fp16_images": 2000,
        "train_seconds": 400.0,
    },
]


def test_ablation_table_lists_every_run():
    from fireflyp.workloads.mnist.ablations import markdown_table

    lines = markdown_table(ABLATION_ROWS).splitlines()
    assert len(lines) == 6 and "| full_T4 | full | 4 | on | 98.12 % | 97.50 % (2000) | 214 |" in lines
    assert "| — | 8.75 % (2000) |" in lines[3]


def test_the_shipped_run_is_the_best_full_rule_on_validation():
    from fireflyp.workloads.mnist.ablations import chosen

    assert chosen(ABLATION_ROWS)["run"] == "full_T4"  # not delta_only (an ablation), not gate off
