"""Augmentation by shifts, warm starts, and the δ-only-against-full-rule study."""

import dataclasses
import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from fireflyp.golden import COEFF_NAMES  # noqa: E402
from fireflyp.workloads.mnist.data import mnist_arrays  # noqa: E402
from fireflyp.workloads.mnist.model import MNIST_NET, PlasticMnist  # noqa: E402
from fireflyp.workloads.mnist.shipped import load_coeffs, save_coeffs  # noqa: E402
from fireflyp.workloads.mnist.train import TrainConfig, images_as_float, shifted, train, warm_started  # noqa: E402
from fireflyp.workloads.mnist.warm_start import (  # noqa: E402
    StudyConfig,
    best_full,
    gains,
    markdown_table,
    run_study,  # noqa: E402
    ship,
)


def test_shift_moves_each_image_by_its_own_offset_within_range():
    x = torch.zeros(200, 784)
    x.view(200, 28, 28)[:, 10, 12] = 1.0
    torch.manual_seed(0)
    y = shifted(x, 2).view(200, 28, 28)
    where = torch.stack([(image == 1).nonzero()[0] for image in y])  # one lit pixel each, moved
    offsets = where - torch.tensor([10, 12])
    assert y.sum() == 200 and offsets.abs().max() <= 2
    assert len({tuple(o) for o in offsets.tolist()}) == 25  # every (dy, dx) in -2..2 drawn
    assert torch.equal(shifted(x, 0), x)
    edge = torch.zeros(1, 784)
    edge.view(28, 28)[0, :] = 1.0  # a top row shifted up leaves the frame
    torch.manual_seed(1)
    assert shifted(edge.expand(50, 784), 1).sum(1).min() < 28  # zeros shift in, nothing wraps round


def test_train_config_refuses_bad_shift_and_shared_warm_start():
    with pytest.raises(ValueError, match="shift=-1"):
        TrainConfig(shift=-1)
    with pytest.raises(ValueError, match="shared variant"):
        TrainConfig(variant="shared", warm_start="x.npz")


def test_a_warm_started_full_rule_starts_as_the_delta_only_network(tmp_path):
    source = PlasticMnist(MNIST_NET, "delta_only", seed=1)
    coeffs = [{n: source.coeff(l, n).detach().numpy() for n in COEFF_NAMES} for l in range(2)]
    path = save_coeffs(tmp_path / "delta.npz", coeffs, {"net": MNIST_NET.to_dict(), "train": {"variant": "delta_only"}})
    full = PlasticMnist(MNIST_NET, "full", seed=7)
    record = warm_started(full, path)
    assert record["train"] == {"variant": "delta_only"} and len(record["sha256"]) == 64
    assert not full.coeff(0, "alpha").any() and full.coeff(0, "alpha").requires_grad  # zero, and free to move
    images, _ = mnist_arrays(train=False)
    x = images_as_float(images[:4])
    rounded = PlasticMnist(MNIST_NET, "delta_only", seed=1)  # the file holds float16: compare with that
    with torch.no_grad():
        for l in range(2):
            rounded.coeff(l, "delta").copy_(rounded.coeff(l, "delta").half().float())
        assert torch.equal(full(x, 4), rounded(x, 4))
    other = tmp_path / "other_net.npz"
    save_coeffs(other, [{n: np.zeros((2, 2), np.float16) for n in COEFF_NAMES}], {"net": {"sizes": [2, 2]}})
    with pytest.raises(ValueError, match="other_net.npz: coefficients of another network"):
        warm_started(PlasticMnist(MNIST_NET, "full"), other)


def test_study_trains_both_arms_from_one_base_and_pairs_them_by_seed(tmp_path, monkeypatch):
    study = StudyConfig(
        seeds=(0, 1),
        arms=("delta_only", "full"),
        base_epochs=1,
        tune_epochs=1,
        shift=1,
        eval_limit=40,
        limit=256,
        validation_limit=200,
    )
    result = run_study(tmp_path, study)
    assert [(r["seed"], r["arm"]) for r in result["rows"]] == [
        (0, "delta_only"),
        (0, "full"),
        (1, "delta_only"),
        (1, "full"),
    ]
    for r in result["rows"]:
        meta = load_coeffs(r["coeffs"])[1]
        assert meta["warm_start"]["path"].endswith(f"delta_only_shift1_s{r['seed']}/coeffs.npz")
        assert meta["train"]["variant"] == r["arm"] and meta["train"]["lr"] == study.tune_lr
        assert r["epochs"] == 2
    delta_arm = load_coeffs(result["rows"][0]["coeffs"])[0]
    assert not delta_arm[0]["alpha"].any() and load_coeffs(result["rows"][1]["coeffs"])[0][0]["alpha"].any()
    gain = result["gain"]["full"]["fp16_validation_accuracy"]
    rows = result["rows"]
    assert gain["per_seed"] == [
        rows[1]["fp16_validation_accuracy"] - rows[0]["fp16_validation_accuracy"],
        rows[3]["fp16_validation_accuracy"] - rows[2]["fp16_validation_accuracy"],
    ]
    assert best_full(result)["arm"] == "full"
    saved = json.loads((tmp_path / "study.json").read_text())
    assert saved["rows"] == rows and (tmp_path / "study.png").stat().st_size > 0
    assert len(markdown_table(result).splitlines()) == 6
    kept = sorted((tmp_path / result["rows"][1]["run"]).glob("fp16_validation_*.json"))
    assert [p.name for p in kept] == ["fp16_validation_40.json"]
    from fireflyp.workloads.mnist import evaluate

    def no_evaluation(*args, **kwargs):
        raise AssertionError("a kept FP16 score was evaluated again")

    digests = {r["coeffs"]: (tmp_path / r["coeffs"]).read_bytes() for r in rows}
    monkeypatch.setattr(evaluate, "evaluate", no_evaluation)
    again = run_study(tmp_path, study)  # every run and score kept: nothing redone
    assert again["rows"] == rows
    assert all((tmp_path / c).read_bytes() == b for c, b in digests.items())  # finished rules not rewritten
    with pytest.raises(ValueError, match="arms=.*choose from"):
        run_study(tmp_path, dataclasses.replace(study, arms=("full",)))
    shipped = ship(result, into=tmp_path)
    assert shipped.read_bytes() == (tmp_path / best_full(result)["coeffs"]).read_bytes()
    log = [json.loads(line) for line in (tmp_path / "train_log_T4.jsonl").read_text().splitlines()]
    assert [(r["stage"], r["epoch"]) for r in log] == [("delta_only base", 1), (best_full(result)["arm"], 1)]


def test_a_gentle_arm_moves_the_plasticity_terms_slower(tmp_path):
    from fireflyp.workloads.mnist.warm_start import ARM_SETTINGS

    assert ARM_SETTINGS["full_gentle"] == {"variant": "full", "plastic_lr_scale": 0.1}
    study = StudyConfig(seeds=(0,), base_epochs=1, tune_epochs=1, limit=256, validation_limit=100, eval_limit=20)
    _, base = study.base(0)
    train(tmp_path / "base", base, progress=False)
    moved = {}
    for arm in ("full", "full_gentle"):
        _, config = study.arm(tmp_path, 0, arm)
        config = dataclasses.replace(config, warm_start=str(tmp_path / "base" / "coeffs.npz"))
        train(tmp_path / arm, config, progress=False)
        moved[arm] = float(np.abs(load_coeffs(tmp_path / arm / "coeffs.npz")[0][0]["alpha"].astype(np.float32)).mean())
    assert 0 < moved["full_gentle"] < 0.5 * moved["full"]
    with pytest.raises(ValueError, match="plastic_lr_scale=0"):
        TrainConfig(plastic_lr_scale=0)


def test_gains_are_paired_differences_with_a_sample_spread():
    rows = [
        {"seed": s, "arm": a, "float32_validation_accuracy": f, "fp16_validation_accuracy": f}
        for s, (d, u) in enumerate([(0.98, 0.985), (0.97, 0.971), (0.99, 0.987)])
        for a, f in (("delta_only", d), ("full", u))
    ]
    g = gains(rows)["full"]["fp16_validation_accuracy"]
    np.testing.assert_allclose(g["per_seed"], [0.005, 0.001, -0.003], atol=1e-12)
    np.testing.assert_allclose([g["mean"], g["std"]], [0.001, 0.004], atol=1e-12)
