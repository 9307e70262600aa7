"""The shipped MNIST rule through the accelerator RTL (Verilator): the same
predictions and the same final state as the FP16 golden model, image by image,
and the device's cycles equal to the cycle model's. Slow: ~3 s per image."""

import json
from pathlib import Path

import pytest

RECORDED = Path(__file__).parent.parent / "docs" / "results" / "mnist_rtl_board.json"


@pytest.mark.slow
def test_the_first_test_images_on_the_board_rtl_reproduce_the_recorded_run():
    """docs/results/mnist_rtl_board.json, its first 40 images re-run on the board
    default: the recorded predictions, each equal to the golden model's, each
    image's cycles equal to the cycle model's, every final state bit-identical."""
    from fireflyp.config import HardwareConfig, board_hardware
    from fireflyp.workloads.mnist.evaluate import evaluate

    recorded = json.loads(RECORDED.read_text())
    assert HardwareConfig.from_dict(recorded["hardware"]) == board_hardware()
    result = evaluate(backend="verilator", limit=40, hw=board_hardware(), workers=2, progress=False)
    assert result.count == 40 and result.states_checked == 40
    assert result.predictions_match_golden and result.model_cycles_match
    assert result.state_mismatches == []
    assert result.predictions == recorded["predictions"][:40]


def _stub_images(calls):
    def run(job):
        calls.append((job["first"], job["stop"]))
        return [
            {
                "image": i,
                "label": 0,
                "prediction": i % 10,
                "golden_prediction": i % 10,
                "cycles": 100 + i,
                "model_cycles": 100 + i,
                "mismatch": None,
                "state_checked": False,
            }
            for i in range(job["first"], job["stop"])
        ]

    return run


def _job(**changes):
    return {
        "coeffs": None,
        "verilog": "sha256:0",
        "backend": "verilator",
        "split": "test",
        "first": 0,
        "stop": 7,
        "timesteps": 4,
        "plasticity": True,
        "encoding": "direct",
        "seed": 0,
        "hw": {"lanes": 8},
        **changes,
    }


def test_a_sharded_run_keeps_its_shards_and_resumes_from_them(tmp_path, monkeypatch):
    from fireflyp.workloads.mnist import evaluate

    calls = []
    monkeypatch.setattr(evaluate, "SHARD_IMAGES", 3)
    monkeypatch.setattr(evaluate, "_rtl_images", _stub_images(calls))
    records, runs = evaluate._sharded(_job(), tmp_path, workers=1, progress=False)
    assert [r["image"] for r in records] == list(range(7)) and calls == [(0, 3), (3, 6), (6, 7)]
    assert runs["shards"] == runs["timed"] == 3
    (tmp_path / "images_00003-00006.json").unlink()  # as if stopped before that shard was written
    calls.clear()
    again, _ = evaluate._sharded(_job(), tmp_path, workers=1, progress=False)
    assert again == records and calls == [(3, 6)]
    with pytest.raises(
        ValueError,
        match=r"images_00000-00003\.json: a shard of a run with other settings "
        r"\(they differ in: timesteps\)",
    ):
        evaluate._sharded(_job(timesteps=2), tmp_path, workers=1, progress=False)
    with pytest.raises(ValueError, match=r"differ in: verilog\) \(the RTL changed: .*verilog_equivalence"):
        evaluate._sharded(_job(verilog="sha256:1"), tmp_path, workers=1, progress=False)  # another RTL


def test_a_resumed_run_sums_the_time_of_every_session_that_ran_its_shards(tmp_path, monkeypatch):
    """Each shard records its worker's seconds and the commit it ran at; a shard kept
    from before shards recorded that counts as untimed, not as zero seconds."""
    from fireflyp.provenance import git_state
    from fireflyp.workloads.mnist import evaluate

    monkeypatch.setattr(evaluate, "SHARD_IMAGES", 3)
    monkeypatch.setattr(evaluate, "_rtl_images", _stub_images([]))
    evaluate._sharded(_job(), tmp_path, workers=1, progress=False)
    first = tmp_path / "images_00000-00003.json"
    kept = json.loads(first.read_text())
    assert kept["run"]["commit"] == git_state()["commit"] and kept["run"]["seconds"] >= 0
    kept["run"]["seconds"] = 1000.0  # as if a long session had run it (its digest with it)
    kept["digest"] = evaluate.shard_digest(kept["settings"], kept["records"], kept["run"])
    first.write_text(json.dumps(kept))
    older = tmp_path / "images_00003-00006.json"
    untimed = {key: value for key, value in json.loads(older.read_text()).items() if key != "run"}
    untimed["digest"] = evaluate.shard_digest(untimed["settings"], untimed["records"], None)
    older.write_text(json.dumps(untimed))
    _, runs = evaluate._sharded(_job(), tmp_path, workers=1, progress=False)
    assert runs["shards"] == 3 and runs["timed"] == 2
    assert 1000.0 <= runs["worker_seconds"] < 1100 and sum(runs["commits"].values()) == 2


def test_a_resumed_run_refuses_shards_of_another_rule_kept_under_the_same_file(tmp_path, monkeypatch):
    """The shard settings hold the coefficient file's digest: a rule retrained in place
    (the shipped one, say) does not silently inherit the old rule's shards."""
    from fireflyp.workloads.mnist import evaluate
    from fireflyp.workloads.mnist.shipped import load_coeffs, save_coeffs

    monkeypatch.setattr(evaluate, "_rtl_images", _stub_images([]))
    monkeypatch.setattr(evaluate, "verilog_digest", lambda net, hw: "sha256:0")  # the MNIST top's: ~30 s
    coeffs, meta = load_coeffs()
    rule = save_coeffs(tmp_path / "rule.npz", coeffs, meta)
    first = evaluate.evaluate(rule, backend="verilator", limit=3, shards=tmp_path / "shards", progress=False)
    assert first.count == 3 and first.shard_runs["timed"] == 1
    coeffs[0]["alpha"] = coeffs[0]["alpha"] * 2  # the same file name, another rule
    save_coeffs(rule, coeffs, meta)
    with pytest.raises(ValueError, match=r"images_00000-00003\.json: a shard of a run with other settings"):
        evaluate.evaluate(rule, backend="verilator", limit=3, shards=tmp_path / "shards", progress=False)


def test_the_verilog_digest_is_that_of_the_converted_top_and_follows_the_hardware(tmp_path):
    import hashlib

    from fireflyp.config import HardwareConfig, NetworkConfig
    from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design
    from fireflyp.hdl.design import convert
    from fireflyp.workloads.mnist.evaluate import verilog_digest

    net, hw = NetworkConfig(sizes=[6, 4, 3], neurons=["lif", "linear"]), HardwareConfig(lanes=2, plasticity_pairs=1)
    text = convert(accelerator_design(AcceleratorGeometry.from_configs(net, hw)), tmp_path).read_bytes()
    assert verilog_digest(net, hw) == "sha256:" + hashlib.sha256(text).hexdigest()
    assert verilog_digest(net, HardwareConfig(lanes=4, plasticity_pairs=1)) != verilog_digest(net, hw)


@pytest.mark.slow
def test_two_workers_give_what_one_process_gives(tmp_path, monkeypatch):
    from fireflyp.config import board_hardware
    from fireflyp.workloads.mnist import evaluate

    monkeypatch.setattr(evaluate, "SHARD_IMAGES", 2)  # 4 images: two shards, one per worker
    one = evaluate.evaluate(backend="verilator", limit=4, hw=board_hardware(), progress=False)
    two = evaluate.evaluate(
        backend="verilator", limit=4, hw=board_hardware(), progress=False, workers=2, shards=tmp_path, state_every=2
    )
    for key in ("predictions", "cycles_per_image", "state_mismatches", "model_cycles_match"):
        assert getattr(one, key) == getattr(two, key), key
    assert sorted(p.name for p in tmp_path.iterdir()) == ["images_00000-00002.json", "images_00002-00004.json"]
    # every image's state read back in one; in the other every 2nd and each shard's last: images 1 and 3
    assert one.states_checked == 4 and two.states_checked == 2


@pytest.mark.slow
def test_ray_tasks_give_what_the_process_pool_gives(tmp_path, monkeypatch):
    """The shards as Ray tasks on a local instance (2 CPUs): the same records (predictions,
    outputs' verdicts, cycles, states checked) as the process pool, and each shard says
    where it ran."""
    pytest.importorskip("ray")
    from fireflyp.config import board_hardware
    from fireflyp.readers import read_json
    from fireflyp.workloads.mnist import evaluate

    monkeypatch.setattr(evaluate, "SHARD_IMAGES", 2)  # 4 images: two shards
    runs = {}
    for executor in ("process", "ray"):
        folder = tmp_path / executor
        runs[executor] = evaluate.evaluate(
            backend="verilator",
            limit=4,
            hw=board_hardware(),
            progress=False,
            workers=2,
            shards=folder,
            state_every=2,
            executor=executor,
        )
    pool, ray = runs["process"], runs["ray"]
    for key in (
        "predictions",
        "cycles_per_image",
        "state_mismatches",
        "model_cycles_match",
        "states_checked",
        "predictions_match_golden",
    ):
        assert getattr(pool, key) == getattr(ray, key), key
    for name in ("images_00000-00002.json", "images_00002-00004.json"):
        a, b = (read_json(tmp_path / executor / name, "shard") for executor in ("process", "ray"))
        assert a["records"] == b["records"] and a["settings"] == b["settings"]
        assert b["run"]["executor"] == "ray" and b["run"]["host"] and b["run"]["cpu"]
    assert ray.shard_runs["hosts"] and sum(ray.shard_runs["hosts"].values()) == 2
