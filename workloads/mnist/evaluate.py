"""On-chip accuracy of a trained rule: the FP16 golden model or the accelerator
RTL (Verilator or Icarus, through the host port) runs every test image as its
own episode.

Cycles per image are the timesteps of the episode. The last layer's update of
the last timestep is not needed for the prediction and the next image's reset
drops it, so it is not counted (``fireflyp.cycles.run_cycles`` minus the drain).
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fireflyp import cycles
from fireflyp.config import HardwareConfig, NetworkConfig, board_hardware
from fireflyp.executors import check_executor, unordered
from fireflyp.cosim.backends import BACKENDS as SIMULATORS
from fireflyp.golden import Golden
from fireflyp.provenance import recorded_path

from .data import pixels_fp16, split_arrays
from .results import MnistEvaluation
from .shipped import SHIPPED, coeffs_file, load_coeffs

if TYPE_CHECKING:  # torch only when the torch engine runs
    from fireflyp.golden_torch import TorchGolden

# the golden model, or an RTL simulator of the registry (MyHDL's own: hours per image at this size)
BACKENDS = ("golden", *(name for name in SIMULATORS if name != "myhdl"))


def evaluate(
    coeffs_path=None,
    *,
    backend: str = "golden",
    split: str = "test",
    start: int = 0,
    limit: int | None = None,
    timesteps: int | None = None,
    batch: int = 32,
    plasticity: bool = True,
    engine: str = "torch",
    encoding: str = "direct",
    seed: int = 0,
    hw: HardwareConfig | None = None,
    progress: bool = True,
    workers: int = 1,
    shards: str | Path | None = None,
    state_every: int = 1,
    executor: str = "process",
    ray_address: str | None = None,
) -> MnistEvaluation:
    """Accuracy on images ``start .. start+limit`` of ``split`` (``test``, or
    ``validation`` to compare choices), with per-image predictions and the cycle
    model's frames/s for the activity actually seen. On an RTL backend, ``workers``
    processes share the images (one per core), and ``shards`` keeps every finished
    shard of :data:`SHARD_IMAGES` images there, so a stopped run resumes. Every image's
    prediction, outputs and cycle count are checked on the RTL; its final W, V and traces
    (read back over the host port, about as many cycles as the image itself) for every
    ``state_every``-th image and the last of each shard. ``executor``: ``process`` (a
    local pool of ``workers`` processes) or ``ray`` (the shards as Ray tasks on the cluster
    at ``ray_address``, else ``RAY_ADDRESS``, else a local one of ``workers`` CPUs:
    docs/scaling.md); the result and the shard files are the same either way."""
    from tqdm import tqdm

    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r}: unknown; choose from {list(BACKENDS)}")
    if workers < 1:
        raise ValueError(f"workers={workers}: must be >= 1")
    check_executor(executor)
    if state_every < 1:
        raise ValueError(f"state_every={state_every}: must be >= 1")
    if encoding not in ("direct", "bernoulli"):
        raise ValueError(f"encoding {encoding!r}: choose 'direct' or 'bernoulli'")
    if engine not in ("torch", "numpy"):
        raise ValueError(f"engine {engine!r}: choose 'torch' or 'numpy'")
    if backend == "golden" and engine == "torch":  # torch (the [mnist] extra) missing: said before any data is read
        from fireflyp.golden_torch import TorchGolden
    coeffs, meta = load_coeffs(coeffs_path)
    net = NetworkConfig.from_dict(meta["net"])
    timesteps = timesteps or meta["train"]["timesteps"]
    hw = hw or board_hardware()
    images, labels = split_arrays(split)
    stop = len(images) if limit is None else min(start + limit, len(images))
    if not 0 <= start < stop:
        raise ValueError(f"start={start}, limit={limit}: no {split} images in that range (there are {len(images)})")
    if backend != "golden":
        from fireflyp.provenance import file_digest

        # the digest, not only the path, among a shard's settings: a shard of another
        # rule kept under the same name (the shipped one, retrained) is refused on resume
        job = {
            "coeffs": None if coeffs_path is None else str(coeffs_path),
            "coeffs_digest": file_digest(coeffs_file(coeffs_path)),
            "verilog": verilog_digest(net, hw),
            "backend": backend,
            "split": split,
            "first": start,
            "stop": stop,
            "timesteps": timesteps,
            "plasticity": plasticity,
            "encoding": encoding,
            "seed": seed,
            "hw": hw.to_dict(),
            "state_every": state_every,
        }
        return _evaluate_rtl(
            job, hw, shards=shards, workers=workers, progress=progress, executor=(executor, ray_address)
        )
    model: Golden | TorchGolden
    if engine == "torch":
        model = TorchGolden(net, coeffs, plasticity=plasticity)
    else:
        model = Golden(net, coeffs, plasticity=plasticity)
    rng = np.random.default_rng(seed)
    predictions: list[int] = []
    image_cycles: list[int] = []
    began = time.time()
    for i in tqdm(range(start, stop, batch), desc=f"FP16 {engine} golden, T={timesteps}", disable=not progress):
        chunk = slice(i, min(i + batch, stop))
        x = pixels_fp16(images[chunk])
        model.reset(batch=len(x))
        total = np.zeros((len(x), net.sizes[-1]), np.float64)
        active_per_step = []
        for _ in range(timesteps):
            step_x = x if encoding == "direct" else (rng.random(x.shape) < x).astype(np.float16)
            total += model.step(step_x)
            active_per_step.append(np.stack(model.active_inputs, axis=1))
        predictions.extend(total.argmax(axis=1).tolist())
        activity = np.stack(active_per_step)  # (T, B, L)
        image_cycles.extend(_image_cycles(net, hw, activity[:, b], plasticity) for b in range(len(x)))
    hits = int((np.array(predictions) == labels[start:stop]).sum())
    mean_cycles = float(np.mean(image_cycles))
    return MnistEvaluation(
        backend=backend,
        engine=engine,
        coeffs=recorded_path(coeffs_path) if coeffs_path else "shipped",
        split=split,
        start=start,
        count=stop - start,
        correct=hits,
        timesteps=timesteps,
        plasticity=plasticity,
        encoding=encoding,
        wall_seconds=time.time() - began,
        clock_mhz=hw.clock_mhz,
        lanes=hw.lanes,
        cycles_per_image=mean_cycles,
        fps=cycles.frames_per_second(mean_cycles, hw),
        cycles_source="fireflyp.cycles model on the golden model's activity (not RTL)",
        predictions=predictions,
    )


def _image_cycles(net, hw, activity, plasticity) -> int:
    return cycles.run_cycles(net, hw, list(activity), plasticity=plasticity) - cycles.epilogue_cycles(
        net, hw, plasticity=plasticity
    )


SHARD_IMAGES = 20  # images per shard file of a sharded RTL run


def verilog_digest(net: NetworkConfig, hw: HardwareConfig) -> str:
    """sha256 of the accelerator's converted Verilog, among an RTL run's settings: a
    kept shard is taken on resume only if it ran on the same RTL, so a run that spans
    sessions never mixes two designs (an edit of the HDL that leaves the Verilog as it
    was keeps the shards). One conversion per run (~30 s for the MNIST net)."""
    from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design
    from fireflyp.hdl.design import convert
    from fireflyp.provenance import file_digest

    design = accelerator_design(AcceleratorGeometry.from_configs(net, hw))
    with tempfile.TemporaryDirectory(prefix="fireflyp-verilog-") as tmp:
        return file_digest(convert(design, tmp))


def _rtl_images(job: dict) -> list[dict]:
    """Images ``job["first"] .. job["stop"]`` on the RTL beside the numpy golden model,
    one record per image: the prediction of each, the device's cycle counter, the cycle
    model's count, and where the two first differ (outputs of a timestep, or the final
    W, V and traces), if they do. Runs in a worker process of a sharded run."""
    from fireflyp.cosim.accelerator import Accelerator
    from fireflyp.cosim.lockstep import Lockstep

    coeffs, meta = load_coeffs(job["coeffs"])
    net = NetworkConfig.from_dict(meta["net"])
    hw = HardwareConfig.from_dict(job["hw"])
    images, labels = split_arrays(job["split"])
    golden = Golden(net, coeffs, plasticity=job["plasticity"])
    records = []
    with Accelerator(net, coeffs, hw, job["backend"], plasticity=job["plasticity"]) as acc:
        lockstep = Lockstep(acc, golden, hw, plasticity=job["plasticity"])
        for i in range(job["first"], job["stop"]):
            x = pixels_fp16(images[i : i + 1])
            rng = np.random.default_rng([job["seed"], i])  # one stream per image: any sharding, same spikes
            lockstep.reset()
            total, total_golden = np.zeros(net.sizes[-1]), np.zeros(net.sizes[-1])
            for _ in range(job["timesteps"]):
                step_x = x if job["encoding"] == "direct" else (rng.random(x.shape) < x).astype(np.float16)
                total += lockstep.step(step_x)[0]
                total_golden += lockstep.golden_outputs[0]
            last = lockstep.steps[-1]  # the counts before the state is read: no drain counted
            check_state = (i - job["first"] + 1) % job["state_every"] == 0 or i == job["stop"] - 1
            if not lockstep.bit_divergences and check_state:
                lockstep.check_state()
            diverged = lockstep.bit_divergences[0] if lockstep.bit_divergences else None
            records.append(
                {
                    "image": i,
                    "label": int(labels[i]),
                    "prediction": int(total.argmax()),
                    "golden_prediction": int(total_golden.argmax()),
                    "cycles": last.cycles,
                    "model_cycles": last.model_cycles,
                    "mismatch": None if diverged is None else str(diverged),
                    "state_checked": check_state,
                }
            )
    return records


def _timed_shard(piece: dict) -> tuple[list[dict], float, dict]:
    """A worker's shard: its records, the seconds it took (the model's load included) and
    where it ran (host and CPU: a Ray worker's, not the driver's)."""
    import socket

    from fireflyp.provenance import cpu

    began = time.perf_counter()
    records = _rtl_images(piece)
    return records, time.perf_counter() - began, {"host": socket.gethostname(), "cpu": cpu()["model"]}


def _sharded(
    job: dict, shards: Path | None, workers: int, progress: bool, executor: tuple = ("process", None)
) -> tuple[list[dict], dict]:
    """Every image of ``job``'s range, in shards of :data:`SHARD_IMAGES` run by
    ``workers`` processes; with ``shards`` (a folder) each finished shard is kept
    there and a rerun with the same settings takes it instead of running it again.
    Each shard file also says how it was run (``run``: the worker's seconds, the
    commit, the CPU, the date); the second value returned sums that over the shards:
    a run resumed across sessions reports the time all of them took."""
    from datetime import datetime, timezone

    from tqdm import tqdm

    from fireflyp.paths import write_atomically
    from fireflyp.readers import read_json
    from fireflyp.provenance import git_state

    settings = {k: v for k, v in job.items() if k not in ("first", "stop")}
    pieces = [
        dict(job, first=a, stop=min(a + SHARD_IMAGES, job["stop"]))
        for a in range(job["first"], job["stop"], SHARD_IMAGES)
    ]
    done, runs, todo = {}, {}, []
    if shards is not None:
        shards.mkdir(parents=True, exist_ok=True)
    for piece in pieces:
        path = None if shards is None else shards / f"images_{piece['first']:05d}-{piece['stop']:05d}.json"
        if path is not None and path.is_file():
            kept = read_json(path, "RTL shard")
            done[piece["first"]] = _kept_records(path, kept, settings, piece)
            runs[piece["first"]] = kept.get("run") if isinstance(kept.get("run"), dict) else None
        else:
            todo.append((piece, path))
    bar = tqdm(
        total=job["stop"] - job["first"],
        initial=sum(len(r) for r in done.values()),
        desc=f"RTL ({job['backend']}), T={job['timesteps']}, {workers} worker(s)",
        unit="image",
        disable=not progress,
    )

    code = {key: git_state().get(key) for key in ("commit", "dirty")}  # the code this run started with

    def keep(piece, path, shard):
        records, seconds, where = shard
        done[piece["first"]] = records
        runs[piece["first"]] = {
            "seconds": round(seconds, 1),
            "workers": workers,
            **code,
            **where,
            "executor": executor[0],
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        }
        if path is not None:  # written whole or not at all: a run killed mid-write leaves no torn shard
            write_atomically(
                path,
                json.dumps(
                    {
                        "settings": settings,
                        "records": records,
                        "run": runs[piece["first"]],
                        "digest": shard_digest(settings, records, runs[piece["first"]]),
                    }
                ),
            )
        bar.update(len(records))

    paths = {piece["first"]: path for piece, path in todo}
    for piece, shard in unordered(
        _timed_shard, [piece for piece, _ in todo], workers=workers, executor=executor[0], address=executor[1]
    ):
        keep(piece, paths[piece["first"]], shard)
    bar.close()
    return [record for first in sorted(done) for record in done[first]], _shard_runs(list(runs.values()))


RECORD_FIELDS = {
    "image": int,
    "label": int,
    "prediction": int,
    "golden_prediction": int,
    "cycles": int,
    "model_cycles": int,
    "mismatch": str | None,
    "state_checked": bool,
}


def shard_digest(settings: dict, records: list, run) -> str:
    """sha256 of a shard's settings, records and run in canonical JSON: what a resume re-checks."""
    import hashlib

    return hashlib.sha256(
        json.dumps(
            {"settings": settings, "records": records, "run": run}, sort_keys=True, separators=(",", ":")
        ).encode()
    ).hexdigest()


def _kept_records(path: Path, kept, settings: dict, piece: dict) -> list[dict]:
    """A kept shard's records, once its digest, its settings and every record check out:
    a shard edited or damaged on disk is refused by name instead of trusted."""
    if not isinstance(kept, dict):
        raise ValueError(f"{path}: not an RTL shard (a JSON {type(kept).__name__})")
    if kept.get("settings") != settings:
        given = kept.get("settings")
        theirs = given if isinstance(given, dict) else {}
        differ = sorted(k for k in {*settings, *theirs} if settings.get(k) != theirs.get(k))
        hint = (
            " (the RTL changed: if only signal names did, python -m fireflyp.verilog_equivalence "
            "on the two conversions says so)"
            if differ == ["verilog"]
            else ""
        )
        raise ValueError(
            f"{path}: a shard of a run with other settings (they differ in: {', '.join(differ)})"
            f"{hint}; use another --shards folder or remove it"
        )
    records = kept.get("records")
    if "digest" not in kept:
        raise ValueError(
            f"{path}: a shard without a digest (written before shards carried one), so it cannot be "
            "checked; remove it and it is run again"
        )
    if not isinstance(records, list) or kept["digest"] != shard_digest(settings, records, kept.get("run")):
        raise ValueError(
            f"{path}: the shard's records do not match its digest (edited or damaged on disk); "
            "remove it and it is run again"
        )
    from fireflyp.readers import conforms

    images = list(range(piece["first"], piece["stop"]))
    for n, record in enumerate(records):
        for field, kind in RECORD_FIELDS.items():
            if not isinstance(record, dict) or not conforms(record.get(field), kind):
                raise ValueError(f"{path}: records[{n}].{field} is missing or of the wrong type")
    if [record["image"] for record in records] != images:
        raise ValueError(f"{path}: records for images {[r['image'] for r in records]}, the shard is of {images}")
    return records


def _shard_runs(runs: list[dict | None]) -> dict:
    """What the shards say about how they were run: how many, the worker seconds of
    those that recorded them, and the commits and CPUs they ran on (shard counts)."""
    from collections import Counter

    timed = [run for run in runs if run is not None]
    return {
        "shards": len(runs),
        "timed": len(timed),
        "worker_seconds": round(sum(run["seconds"] for run in timed), 1),
        "commits": dict(Counter(run["commit"] for run in timed)),
        "cpus": dict(Counter(run["cpu"] for run in timed)),
        "hosts": dict(Counter(run.get("host", "not recorded") for run in timed)),
    }


def _evaluate_rtl(
    job: dict, hw: HardwareConfig, *, shards, workers, progress, executor: tuple = ("process", None)
) -> MnistEvaluation:
    """The RTL beside the golden model, image by image (see :func:`_rtl_images`)."""
    began = time.time()
    if shards is None:
        records, shard_runs = _sharded(job, None, workers, progress, executor)
    else:
        from fireflyp.paths import run_lock

        with run_lock(shards, f"mnist eval --shards {shards}"):  # two runs never write one shard folder
            records, shard_runs = _sharded(job, Path(shards), workers, progress, executor)
    hits = sum(r["prediction"] == r["label"] for r in records)
    mean_cycles = float(np.mean([r["cycles"] for r in records]))
    return MnistEvaluation(
        backend=job["backend"],
        engine="rtl",
        coeffs=recorded_path(job["coeffs"]) if job["coeffs"] else "shipped",
        split=job["split"],
        start=job["first"],
        count=len(records),
        correct=hits,
        timesteps=job["timesteps"],
        plasticity=job["plasticity"],
        encoding=job["encoding"],
        wall_seconds=time.time() - began,
        clock_mhz=hw.clock_mhz,
        lanes=hw.lanes,
        cycles_per_image=mean_cycles,
        fps=cycles.frames_per_second(mean_cycles, hw),
        cycles_source=f"the RTL's cycle counter ({job['backend']} simulation)",
        predictions=[r["prediction"] for r in records],
        workers=workers,
        hardware=hw.to_dict(),
        predictions_match_golden=all(r["prediction"] == r["golden_prediction"] for r in records),
        model_cycles_match=all(r["cycles"] == r["model_cycles"] for r in records),
        state_mismatches=[{"image": r["image"], "where": r["mismatch"]} for r in records if r["mismatch"]],
        states_checked=sum(r["state_checked"] for r in records),
        shard_runs=shard_runs,
    )


def write_json(result: MnistEvaluation, path: str | Path) -> Path:
    """The result with its provenance, the coefficient file's digest among it."""
    from fireflyp.provenance import write_result

    coeffs = SHIPPED if result.coeffs == "shipped" else Path(result.coeffs)
    return write_result(path, result.to_dict(), inputs={"coeffs": coeffs})
