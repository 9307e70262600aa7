"""A hostile user's files and command lines: nothing we read runs code, no run destroys
its inputs or another run's output, no input hangs or exhausts the machine, and what we
keep is verified. Each case ends in one line naming the file or field and a documented
exit status; every file the case started with is byte-for-byte unchanged after it."""

import json
import os
import pickle
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fireflyp.cli import EXIT_BAD_INPUT, main

MARKER = "payload-ran"


class Payload:
    """Unpickling this creates a file: proof that a loader ran code from a file."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _snapshot(folder: Path) -> dict:
    return {p: p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _shipped_coeffs(tmp: Path) -> Path:
    from fireflyp.workloads.mnist.shipped import SHIPPED

    target = tmp / "V.npz"
    target.write_bytes(SHIPPED.read_bytes())
    return target


def _rewrite_npz(source: Path, target: Path, **replace) -> Path:
    with np.load(source, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.update(replace)
    np.savez(target, **arrays)
    return target


def _policy(tmp: Path, **replace) -> Path:
    from fireflyp.workloads.control.policy_file import shipped_policy

    return _rewrite_npz(shipped_policy("ant_dir", "plastic"), tmp / "policy.npz", **replace)


def _coeffs_with_meta(tmp: Path, edit) -> Path:
    from fireflyp.workloads.mnist.shipped import SHIPPED

    with np.load(SHIPPED, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
    edit(meta)
    return _rewrite_npz(SHIPPED, tmp / "C.npz", meta=np.array(json.dumps(meta)))


def _huge_header_npz(tmp: Path) -> Path:
    """An .npz whose one member's header claims a (1 << 37)-byte float64 array (1 TiB)."""
    header = {"descr": "<f8", "fortran_order": False, "shape": (1 << 34,)}
    path = tmp / "huge.npz"
    with zipfile.ZipFile(path, "w") as archive:
        with archive.open("theta.npy", "w") as member:
            np.lib.format.write_array_header_1_0(member, header)
            member.write(b"\0" * 64)
    return path


def _planted_torch_checkpoint(tmp: Path) -> Path:
    import torch

    run = tmp / "D"
    run.mkdir()
    torch.save({"config": {}, "epoch": 1, "model": Payload(tmp / MARKER)}, run / "checkpoint.pt")
    return run


def _planted_pickle_checkpoint(tmp: Path) -> Path:
    run = tmp / "D"
    run.mkdir()
    (run / "checkpoint.pt").write_bytes(pickle.dumps(Payload(tmp / MARKER)))
    return run


def _planted_npz_checkpoint(tmp: Path) -> Path:
    run = tmp / "D"
    run.mkdir()
    np.savez(run / "checkpoint.npz", config=np.array([Payload(tmp / MARKER)], dtype=object))
    return run


def _deep_results(tmp: Path) -> Path:
    results = tmp / "results"
    results.mkdir()
    (results / "mnist_fp16_full_test.json").write_text("[" * 100_000 + "]" * 100_000)
    return results


def _typed_wrong_results(tmp: Path) -> Path:
    from fireflyp.readers import read_json

    results = tmp / "results"
    results.mkdir()
    body = read_json(Path("docs/results/mnist_fp16_full_test.json"), "result")
    body["correct"] = "all of them"
    (results / "mnist_fp16_full_test.json").write_text(json.dumps(body))
    return results


def _fifo(tmp: Path) -> Path:
    os.mkfifo(tmp / "net.fifo")
    return tmp / "net.fifo"


# (id, set-up returning the value of {arg}, argv, what stderr must say)
CASES = [
    # code execution
    (
        "planted torch checkpoint",
        _planted_torch_checkpoint,
        ["mnist", "train", "--out", "{arg}", "--limit", "64"],
        "checkpoint.pt: not a fireflyp MNIST checkpoint, or damaged; refused without running anything",
    ),
    (
        "planted pickle checkpoint",
        _planted_pickle_checkpoint,
        ["mnist", "train", "--out", "{arg}", "--limit", "64"],
        "refused without running anything",
    ),
    (
        "planted npz checkpoint",
        _planted_npz_checkpoint,
        ["control", "train", "--task", "ant_dir", "--out", "{arg}", "--generations", "1"],
        "holds Python objects (a pickle), which are never loaded",
    ),
    # outputs over inputs
    (
        "json over coeffs",
        _shipped_coeffs,
        ["mnist", "eval", "--coeffs", "{arg}", "--json", "{arg}", "--limit", "1"],
        "given as --coeffs and as --json",
    ),
    (
        "json over junit",
        lambda tmp: tmp / "X",
        ["cosim", "--json", "{arg}", "--junit", "{arg}"],
        "given as --json and as --junit",
    ),
    (
        "warm start inside out",
        lambda tmp: _shipped_coeffs(tmp).parent,
        ["mnist", "train", "--out", "{arg}", "--warm-start", "{arg}/V.npz"],
        "lies inside the output folder --out",
    ),
    (
        "json over policy",
        lambda tmp: _policy(tmp),
        ["control", "eval", "--task", "ant_dir", "--policy", "{arg}", "--json", "{arg}"],
        "given as --policy and as --json",
    ),
    # silently wrong, now refused
    (
        "lr inf",
        lambda tmp: tmp / "D",
        ["mnist", "train", "--out", "{arg}", "--lr", "inf"],
        "argument --lr: inf: must be a finite number > 0",
    ),
    (
        "NaN observation statistics",
        lambda tmp: _policy(tmp, norm_total=np.full(27, np.nan)),
        ["control", "eval", "--task", "ant_dir", "--policy", "{arg}", "--targets", "0"],
        "norm_total: holds NaN",
    ),
    (
        "negative count",
        lambda tmp: _policy(tmp, norm_count=np.array(-5.0)),
        ["control", "eval", "--task", "ant_dir", "--policy", "{arg}", "--targets", "0"],
        "norm_count=-5.0: must be one",
    ),
    (
        "complex theta",
        lambda tmp: _policy(tmp, theta=np.zeros(1, np.complex64)),
        ["control", "eval", "--task", "ant_dir", "--policy", "{arg}", "--targets", "0"],
        "theta: dtype complex64",
    ),
    (
        "part with newline",
        lambda tmp: None,
        ["cosim", "--hw", '{"part": "xc7a35tcpg236-1\\n"}'],
        "part='xc7a35tcpg236-1\\n': must be a Xilinx part name",
    ),
    (
        "coefficient NaN",
        lambda tmp: _rewrite_npz(_shipped_coeffs(tmp), tmp / "N.npz", l1_delta=np.full((10, 1024), np.nan, np.float16)),
        ["mnist", "eval", "--coeffs", "{arg}", "--limit", "1"],
        "l1_delta holds 10240 NaN or infinite value(s)",
    ),
    # hangs and exhaustion
    ("net is a fifo", _fifo, ["cosim", "--net", "{arg}"], "not a regular file (a pipe, device or socket)"),
    ("net is /dev/zero", lambda tmp: "/dev/zero", ["cosim", "--net", "{arg}"], "/dev/zero: not a regular file"),
    (
        "add latency 10^6",
        lambda tmp: None,
        ["cosim", "--hw", '{"add_latency": 1000000}'],
        "add_latency=1000000: must be <= 32",
    ),
    ("lanes 10^9", lambda tmp: None, ["cosim", "--hw", '{"lanes": 1000000000}'], "lanes=1000000000: must be <= 1024"),
    (
        "convert latency 10^8",
        lambda tmp: None,
        ["convert", "add", "--latency", "100000000", "--out", "x"],
        "argument --latency: 100000000: must be from 0 to 32",
    ),
    (
        "timesteps 10^9",
        lambda tmp: _coeffs_with_meta(tmp, lambda m: m["train"].update(timesteps=10**9)),
        ["mnist", "eval", "--coeffs", "{arg}", "--limit", "1"],
        "meta.train.timesteps=1000000000: must be an integer",
    ),
    (
        "timesteps a string",
        lambda tmp: _coeffs_with_meta(tmp, lambda m: m["train"].update(timesteps="4")),
        ["mnist", "eval", "--coeffs", "{arg}", "--limit", "1"],
        "meta.train.timesteps='4'",
    ),
    (
        "npz header claims 128 GiB",
        _huge_header_npz,
        ["control", "eval", "--task", "ant_dir", "--policy", "{arg}", "--targets", "0"],
        "member theta.npy: claims",
    ),
    # tracebacks before
    ("deep --net", lambda tmp: "[" * 100_000 + "]" * 100_000, ["cosim", "--net", "{arg}"], "JSON nested more than 64"),
    ("deep results", _deep_results, ["report", "--results", "{arg}"], "JSON nested more than 64 deep"),
    (
        "wrongly typed result",
        _typed_wrong_results,
        ["report", "--results", "{arg}"],
        "correct='all of them' is not of type <class 'int'>",
    ),
    ("duplicate keys", lambda tmp: None, ["cosim", "--hw", '{"lanes": 8, "lanes": 4}'], "'lanes' given twice"),
    (
        "non-UTF-8 net",
        lambda tmp: (tmp / "n.json").write_bytes(b"\xff{") and tmp / "n.json",
        ["cosim", "--net", "{arg}"],
        "n.json: not a text file (not UTF-8 at byte 0)",
    ),
]


@pytest.mark.filterwarnings("ignore:Detected pickle protocol:UserWarning")  # torch, on the planted pickle
@pytest.mark.parametrize("setup, argv, message", [case[1:] for case in CASES], ids=[case[0] for case in CASES])
def test_a_hostile_input_is_refused_in_one_line_and_changes_nothing(
    setup, argv, message, tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(Path(__file__).parents[1])  # docs/results and the shipped files, as a user has them
    arg = setup(tmp_path)
    before = _snapshot(tmp_path)
    # no input makes a run work for long before it is refused: the bound is on this
    # process's own CPU time (what the refusal cost), which other load on the machine
    # does not inflate as it does the wall clock; the imports (jax, brax) are most of it
    began = time.process_time()
    try:
        status = main([a.replace("{arg}", str(arg)) for a in argv])
    except SystemExit as exit_:  # argparse's refusals
        status = exit_.code
    spent = time.process_time() - began
    assert spent < 30, f"{spent:.0f} CPU seconds before the refusal"
    err = capsys.readouterr().err
    assert status == EXIT_BAD_INPUT, err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / MARKER).exists(), "a file we read ran code"
    assert _snapshot(tmp_path) == before, "the run changed or removed a file it was given"


def _hold(folder: Path) -> subprocess.Popen:
    """Another process holding ``folder``'s run lock until killed."""
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from fireflyp.paths import run_lock\n"
            "with run_lock(sys.argv[1], 'a long training'):\n"
            "    print('held', flush=True); time.sleep(600)\n",
            str(folder),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout.readline().strip() == "held"
    return holder


@pytest.mark.parametrize(
    "argv",
    [["control", "train", "--task", "ant_dir", "--generations", "1"], ["mnist", "train", "--limit", "64"]],
    ids=["control", "mnist"],
)
def test_a_second_run_on_a_folder_is_refused_naming_the_first(argv, tmp_path, capsys):
    run = tmp_path / "D"
    holder = _hold(run)
    try:
        assert main([*argv, "--out", str(run)]) == EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert f"in use by another run (PID {holder.pid}" in err and "a long training" in err
        assert sorted(p.name for p in run.iterdir()) == [".fireflyp-run.lock"]  # nothing written
    finally:
        holder.kill()
        holder.wait()


def test_a_lock_left_by_a_killed_run_is_taken_over(tmp_path, capsys):
    from fireflyp.paths import LOCK_NAME, run_lock

    holder = _hold(tmp_path)
    holder.kill()  # SIGKILL: the lock file stays, its flock does not
    holder.wait()
    assert (tmp_path / LOCK_NAME).exists()
    with run_lock(tmp_path, "the next run"):
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert f"a stale lock of PID {holder.pid} (no longer running) taken over" in capsys.readouterr().err
    assert not (tmp_path / LOCK_NAME).exists()


def test_a_resumed_log_drops_what_the_checkpoint_does_not_cover_and_a_torn_tail(tmp_path, capsys):
    from fireflyp.workloads.control.train import _trim_log as trim_control
    from fireflyp.workloads.mnist.train import _trim_log as trim_mnist

    control, mnist = tmp_path / "control.jsonl", tmp_path / "mnist.jsonl"
    control.write_text("".join(json.dumps({"generation": g}) + "\n" for g in range(4)) + '{"generation": 4, "fit')
    mnist.write_text("".join(json.dumps({"epoch": e}) + "\n" for e in (1, 2, 3)))  # epoch 3: log, no checkpoint
    trim_control(control, 3)
    trim_mnist(mnist, 2)
    assert [json.loads(line)["generation"] for line in control.read_text().splitlines()] == [0, 1, 2]
    assert [json.loads(line)["epoch"] for line in mnist.read_text().splitlines()] == [1, 2]
    assert "dropped a torn last line" in capsys.readouterr().err


def test_a_torn_line_before_the_last_is_still_an_error(tmp_path):
    from fireflyp.readers import read_json_lines

    log = tmp_path / "log.jsonl"
    log.write_text('{"generation": 0}\n{"gen\n{"generation": 2}\n')
    with pytest.raises(ValueError, match=r"log.jsonl:2: not a JSON line"):
        read_json_lines(log, "training log", torn_tail="drop")


def _fake_shard(piece: dict):
    records = [
        {
            "image": i,
            "label": i % 10,
            "prediction": i % 10,
            "golden_prediction": i % 10,
            "cycles": 100,
            "model_cycles": 100,
            "mismatch": None,
            "state_checked": True,
        }
        for i in range(piece["first"], piece["stop"])
    ]
    return records, 0.01, {"host": "test", "cpu": "test"}


@pytest.mark.parametrize(
    "tamper, message",
    [
        (lambda shard: shard["records"][0].update(prediction=3), "do not match its digest"),
        (lambda shard: shard.pop("digest"), "a shard without a digest"),
        (lambda shard: shard["run"].update(seconds="fast"), "do not match its digest"),
    ],
)
def test_a_shard_edited_on_disk_is_refused_on_resume(tamper, message, tmp_path, monkeypatch):
    from fireflyp.workloads.mnist import evaluate

    monkeypatch.setattr(evaluate, "_timed_shard", _fake_shard)
    job = {"coeffs": None, "backend": "verilator", "first": 0, "stop": 25, "timesteps": 4, "seed": 0}
    first, _ = evaluate._sharded(job, tmp_path, 1, progress=False)
    again, _ = evaluate._sharded(job, tmp_path, 1, progress=False)  # untouched: taken as kept
    assert again == first
    path = tmp_path / "images_00000-00020.json"
    shard = json.loads(path.read_text())
    tamper(shard)
    path.write_text(json.dumps(shard))
    with pytest.raises(ValueError, match=message):
        evaluate._sharded(job, tmp_path, 1, progress=False)


def test_training_that_diverges_stops_with_a_named_error(tmp_path):
    from fireflyp.workloads.mnist.train import TrainConfig, train

    with pytest.raises(ValueError, match="training diverged"):
        train(tmp_path / "D", TrainConfig(epochs=1, limit=256, batch=128, lr=1e30, clip=1e30), progress=False)
    assert not (tmp_path / "D" / "coeffs.npz").exists()


@pytest.mark.parametrize("field, value", [("lr", float("nan")), ("lr", float("inf")), ("clip", -1.0)])
def test_non_finite_hyper_parameters_are_refused(field, value):
    from fireflyp.workloads.mnist.train import TrainConfig

    with pytest.raises(ValueError, match=f"{field}="):
        TrainConfig(**{field: value})


# random bytes into each reader: a result or one ValueError naming the file, never another exception
def _read_net(path):
    from fireflyp.config import NetworkConfig

    return NetworkConfig.from_json(path)


def _read_result(path):
    from fireflyp.readers import read_json
    from fireflyp.workloads.mnist.results import MnistEvaluation

    return MnistEvaluation.from_dict(read_json(path, "result file"), str(path))


def _read_policy(path):
    from fireflyp.workloads.control.policy_file import load_policy

    return load_policy(path)


def _read_log(path):
    from fireflyp.readers import read_json_lines

    return read_json_lines(path, "training log", torn_tail="drop")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    reader=st.sampled_from([_read_net, _read_result, _read_policy, _read_log]),
    data=st.binary(max_size=200)
    | st.text(max_size=200).map(str.encode)
    | st.sampled_from([b"[" * 5000, b'{"a": 1, "a": 2}', b"PK\x03\x04" + b"\0" * 40]),
)
def test_random_bytes_never_give_a_traceback(reader, data, tmp_path):
    path = tmp_path / "input"
    path.write_bytes(data)
    try:
        reader(path)
    except ValueError as err:
        assert str(path) in str(err)
