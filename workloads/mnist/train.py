"""Offline training of the MNIST plasticity coefficients (torch, float32).

Surrogate-gradient backpropagation through time over the closed-form model of
:mod:`.model`; cross-entropy on the summed layer-2 outputs; Adam with cosine decay
to 0 and gradient-norm clipping. The last ``fp16_finetune`` epochs see the
coefficients rounded to float16 (straight-through), so the rule that ships is the
rule that was trained. A checkpoint is written after every epoch and a killed run
resumes from the last one; every epoch appends a line to ``log.jsonl``.

Training sees the first 50 000 training images only; the float32 accuracy logged
per epoch is on the validation split (the last 10 000), where every choice is
made. The test set is not touched here.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .data import pixels_float32, split_arrays
from .model import PlasticMnist
from .network import MNIST_NET
from .shipped import save_coeffs


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    epochs: int = 5
    timesteps: int = 4
    variant: str = "full"
    seed: int = 0
    batch: int = 128
    lr: float = 1e-3
    clip: float = 1.0
    fp16_finetune: int = 1
    limit: int | None = None  # first N training images only (tests, quick runs)
    validation_limit: int | None = None  # first N validation images for the per-epoch float32 accuracy
    shift: int = 0  # augmentation: random translations by up to ±shift pixels
    warm_start: str | None = None  # a coeffs.npz whose α, β, γ, δ are the starting point
    plastic_lr_scale: float = 1.0  # α, β, γ learn at lr × this (δ at lr): a gentler start from δ only

    def __post_init__(self):
        for name in ("epochs", "timesteps", "batch"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}={value!r}: must be an integer >= 1")
        if not 0 <= self.fp16_finetune <= self.epochs:
            raise ValueError(f"fp16_finetune={self.fp16_finetune}: must be between 0 and epochs={self.epochs}")
        for name in ("limit", "validation_limit"):
            value = getattr(self, name)
            if value is not None and value < 1:
                raise ValueError(f"{name}={value}: must be >= 1")
        if isinstance(self.shift, bool) or not isinstance(self.shift, int) or not 0 <= self.shift < 14:
            raise ValueError(f"shift={self.shift!r}: must be an integer number of pixels, 0 to 13")
        for name in ("lr", "clip"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
                raise ValueError(f"{name}={value!r}: must be a finite number > 0")
        if not (isinstance(self.plastic_lr_scale, (int, float)) and 0 < self.plastic_lr_scale <= 1):
            raise ValueError(f"plastic_lr_scale={self.plastic_lr_scale!r}: must be in (0, 1]")
        if self.warm_start is not None and self.variant == "shared":
            raise ValueError(
                "warm_start: the shared variant has one coefficient per term and layer; "
                "a per-synapse rule cannot start it"
            )


def images_as_float(images: np.ndarray) -> torch.Tensor:
    """uint8 pixels ``k`` -> ``k/256`` (exact in float16), ``(N, 784)``."""
    return torch.from_numpy(pixels_float32(images))


def shifted(x: torch.Tensor, shift: int) -> torch.Tensor:
    """Each image of ``x`` ``(B, 784)`` translated by its own random ``(dy, dx)``,
    both in ``-shift .. shift``, with zeros shifted in (torch's global RNG, so a
    seeded, checkpointed run draws the same shifts when it resumes)."""
    if shift == 0:
        return x
    side = 28
    images = nn.functional.pad(x.view(-1, side, side), (shift,) * 4)
    offsets = torch.randint(0, 2 * shift + 1, (len(x), 2))
    rows = (offsets[:, :1] + torch.arange(side))[:, :, None]  # (B, 28, 1)
    cols = (offsets[:, 1:] + torch.arange(side))[:, None, :]  # (B, 1, 28)
    return images[torch.arange(len(x))[:, None, None], rows, cols].reshape(len(x), -1)


def warm_started(model: PlasticMnist, path: str | Path) -> dict:
    """Set ``model``'s four terms from the coefficient file ``path`` (float16 values,
    exactly representable in float32); returns what the metadata records of it."""
    import hashlib

    from .shipped import load_coeffs

    coeffs, meta = load_coeffs(path)
    if meta.get("net") != model.net.to_dict():
        raise ValueError(
            f"{path}: coefficients of another network ({meta.get('net', {}).get('sizes')}), not {model.net.sizes}"
        )
    with torch.no_grad():
        for l, layer in enumerate(coeffs):
            for name, values in layer.items():
                model.coeff(l, name).copy_(torch.from_numpy(values.astype(np.float32)))
    return {
        "path": str(path),
        "sha256": hashlib.sha256(Path(path).read_bytes()).hexdigest(),
        "train": meta.get("train"),
    }


def accuracy(model: PlasticMnist, x: torch.Tensor, y: torch.Tensor, timesteps: int, batch: int = 1000) -> float:
    with torch.no_grad():
        hits = sum(
            int((model(x[i : i + batch], timesteps).argmax(1) == y[i : i + batch]).sum())
            for i in range(0, len(x), batch)
        )
    return hits / len(x)


CHECKPOINT, LOG = "checkpoint.pt", "log.jsonl"


def _load_checkpoint(path: Path, config: TrainConfig) -> dict:
    """The checkpoint of this run, read with ``weights_only=True``: tensors, numbers,
    strings and containers only, so a planted file cannot run code."""
    import pickle

    try:
        state = torch.load(path, weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, OSError, AttributeError, ValueError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ValueError(
            f"{path}: not a fireflyp MNIST checkpoint, or damaged; refused without running anything in it ({first})"
        ) from None
    if not isinstance(state, dict) or not {"config", "epoch", "model"} <= set(state):
        raise ValueError(f"{path}: not a fireflyp MNIST checkpoint (no config/epoch/model)")
    # a checkpoint from before a field existed ran with that field's default
    if {**dataclasses.asdict(TrainConfig()), **state["config"]} != dataclasses.asdict(config):
        raise ValueError(
            f"{path}: checkpoint was made with {state['config']}, not {dataclasses.asdict(config)};"
            f" use another --out folder or delete the checkpoint"
        )
    return state


def _trim_log(log: Path, epochs_done: int) -> None:
    """Keep the log lines of the epochs the checkpoint covers (1 .. epochs_done)."""
    from fireflyp.paths import trim_json_lines

    trim_json_lines(log, "training log", "epoch", epochs_done + 1)


def _check_finite(model: PlasticMnist, loss: torch.Tensor, epoch: int, step: int) -> None:
    """Stop with a named error the moment training diverges, instead of writing NaN coefficients."""
    if not torch.isfinite(loss):
        raise ValueError(
            f"training diverged: the loss is {float(loss.detach())} at epoch {epoch + 1}, "
            f"batch {step + 1}; "
            "lower --lr (the last checkpoint is kept)"
        )
    for name, param in model.named_parameters():
        if not torch.isfinite(param).all():
            raise ValueError(
                f"training diverged: coefficient {name} holds non-finite values at epoch "
                f"{epoch + 1}, batch {step + 1}; lower --lr (the last checkpoint is kept)"
            )


def train(out_dir: str | Path, config: TrainConfig = TrainConfig(), progress: bool = True) -> dict:
    """Train (or resume) into ``out_dir``; return the final metadata. The folder is
    held for the run (:func:`fireflyp.paths.run_lock`): a second run on it is refused."""
    from fireflyp.paths import run_lock

    out = Path(out_dir)
    with run_lock(out, f"mnist train {config}"):  # also clears a SIGKILLed save's temporary
        return _train(out, config, progress)


def _train(out: Path, config: TrainConfig, progress: bool) -> dict:
    from tqdm import tqdm

    from fireflyp.paths import replaced_atomically

    ckpt_path, log_path = out / CHECKPOINT, out / LOG
    state = _load_checkpoint(ckpt_path, config) if ckpt_path.is_file() else None  # refused before any work
    torch.manual_seed(config.seed)
    images, labels = split_arrays("train")
    if config.limit:
        images, labels = images[: config.limit], labels[: config.limit]
    x_train, y_train = images_as_float(images), torch.from_numpy(labels.astype(np.int64))
    val_images, val_labels = split_arrays("validation")
    val_images, val_labels = val_images[: config.validation_limit], val_labels[: config.validation_limit]
    x_val, y_val = images_as_float(val_images), torch.from_numpy(val_labels.astype(np.int64))

    net = MNIST_NET
    model = PlasticMnist(net, config.variant, config.seed)
    start_point = None if config.warm_start is None else warm_started(model, config.warm_start)
    params = [p for p in model.parameters() if p.requires_grad]
    if config.plastic_lr_scale == 1.0:
        optimizer = torch.optim.Adam(params, lr=config.lr)
    else:  # δ at lr, the plasticity terms slower (one group each)
        deltas = {id(model.coeff(l, "delta")) for l in range(2)}
        groups = [
            {"params": [p for p in params if id(p) in deltas], "lr": config.lr},
            {"params": [p for p in params if id(p) not in deltas], "lr": config.lr * config.plastic_lr_scale},
        ]
        optimizer = torch.optim.Adam([g for g in groups if g["params"]])
    steps_per_epoch = math.ceil(len(x_train) / config.batch)
    schedule = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda s: 0.5 * (1 + math.cos(math.pi * min(s / (config.epochs * steps_per_epoch), 1.0)))
    )
    start_epoch, wall = 0, 0.0
    if state is not None:
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        schedule.load_state_dict(state["schedule"])
        torch.set_rng_state(state["rng"])
        start_epoch, wall = state["epoch"], state["wall_seconds"]
        print(f"resuming {out} after epoch {start_epoch}")
        if start_epoch == config.epochs and (out / "coeffs.npz").is_file():
            from .shipped import load_coeffs

            return load_coeffs(out / "coeffs.npz")[1]  # finished: the rule as it was written, unchanged
    _trim_log(log_path, start_epoch)

    loss_fn = nn.CrossEntropyLoss()
    for epoch in range(start_epoch, config.epochs):
        began = time.time()
        fp16 = epoch >= config.epochs - config.fp16_finetune
        order = torch.randperm(len(x_train))
        total, seen = 0.0, 0
        bar = tqdm(
            range(0, len(x_train), config.batch),
            desc=f"epoch {epoch + 1}/{config.epochs}" + (" (fp16 coefficients)" if fp16 else ""),
            disable=not progress,
            leave=False,
        )
        for step, i in enumerate(bar):
            idx = order[i : i + config.batch]
            batch = shifted(x_train[idx], config.shift)
            loss = loss_fn(model(batch, config.timesteps, fp16_coeffs=fp16), y_train[idx])
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(params, config.clip)
            optimizer.step()
            _check_finite(model, loss, epoch, step)
            schedule.step()
            total += float(loss.detach()) * len(idx)
            seen += len(idx)
            bar.set_postfix(loss=f"{total / seen:.4f}")
        wall += time.time() - began
        record = {
            "epoch": epoch + 1,
            "loss": total / seen,
            "fp16_coeffs": fp16,
            "validation_accuracy_float32": accuracy(model, x_val, y_val, config.timesteps),
            "epoch_seconds": time.time() - began,
        }
        with open(log_path, "a") as f:
            f.write(json.dumps(record) + "\n")
        print(json.dumps(record))
        with replaced_atomically(ckpt_path) as part:  # a kill never leaves half a checkpoint
            torch.save(
                {
                    "model": model.state_dict(),
                    "optimizer": optimizer.state_dict(),
                    "schedule": schedule.state_dict(),
                    "rng": torch.get_rng_state(),
                    "epoch": epoch + 1,
                    "wall_seconds": wall,
                    "config": dataclasses.asdict(config),
                },
                part,
            )

    meta = {
        "net": net.to_dict(),
        "train": dataclasses.asdict(config),
        "wall_seconds": wall,
        "warm_start": start_point,
        "validation_accuracy_float32": accuracy(model, x_val, y_val, config.timesteps),
        "data": "trained on MNIST training images 0-49999; validation = training images 50000-59999",
        "input": "pixels k/256 held for every timestep; class = argmax of summed layer-2 outputs",
    }
    save_coeffs(out / "coeffs.npz", model.fp16_coeffs(), meta)
    return meta
