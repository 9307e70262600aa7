"""On-chip accuracy of a trained rule: the FP16 golden model or the accelerator
RTL (Verilator or Icarus, through the host port) runs every test image as its
own episode.

Cycles per image are the timesteps of the episode. The last layer's update of
the last timestep is not needed for the prediction and the next image's reset
drops it, so it is not counted (``fireflyp.cycles.run_cycles`` minus the drain).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from fireflyp import cycles
from fireflyp.config import HardwareConfig, NetworkConfig
from fireflyp.cosim.backends import BACKENDS as SIMULATORS
from fireflyp.golden import Golden

from .data import pixels_fp16, split_arrays
from .shipped import SHIPPED, load_coeffs

# the golden model, or an RTL simulator of the registry (MyHDL's own: hours per image at this size)
BACKENDS = ("golden", *(name for name in SIMULATORS if name != "myhdl"))


def evaluate(coeffs_path=None, *, backend: str = "golden", split: str = "test", start: int = 0,
             limit: int | None = None,
             timesteps: int | None = None, batch: int = 32, plasticity: bool = True, engine: str = "torch",
             encoding: str = "direct", seed: int = 0, hw: HardwareConfig | None = None,
             progress: bool = True) -> dict:
    """Accuracy on images ``start .. start+limit`` of ``split`` (``test``, or
    ``validation`` to compare choices), with per-image predictions and the cycle
    model's frames/s for the activity actually seen."""
    from tqdm import tqdm

    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r}: unknown; choose from {list(BACKENDS)}")
    if encoding not in ("direct", "bernoulli"):
        raise ValueError(f"encoding {encoding!r}: choose 'direct' or 'bernoulli'")
    coeffs, meta = load_coeffs(coeffs_path)
    net = NetworkConfig.from_dict(meta["net"])
    timesteps = timesteps or meta["train"]["timesteps"]
    hw = hw or HardwareConfig()
    images, labels = split_arrays(split)
    stop = len(images) if limit is None else min(start + limit, len(images))
    if not 0 <= start < stop:
        raise ValueError(f"start={start}, limit={limit}: no {split} images in that range (there are {len(images)})")
    if backend != "golden":
        return _evaluate_rtl(net, coeffs, hw, backend, images, labels, start, stop, timesteps, plasticity,
                             encoding, rng=np.random.default_rng(seed), progress=progress,
                             coeffs_name=str(coeffs_path or "shipped"), split=split)
    if engine == "torch":
        from fireflyp.golden_torch import TorchGolden as Model
    elif engine == "numpy":
        Model = Golden
    else:
        raise ValueError(f"engine {engine!r}: choose 'torch' or 'numpy'")
    model = Model(net, coeffs, plasticity=plasticity)
    rng = np.random.default_rng(seed)
    predictions, image_cycles = [], []
    began = time.time()
    for i in tqdm(range(start, stop, batch), desc=f"FP16 {engine} golden, T={timesteps}", disable=not progress):
        chunk = slice(i, min(i + batch, stop))
        x = pixels_fp16(images[chunk])
        model.reset(batch=len(x))
        total = np.zeros((len(x), net.sizes[-1]), np.float64)
        activity = []
        for _ in range(timesteps):
            step_x = x if encoding == "direct" else (rng.random(x.shape) < x).astype(np.float16)
            total += model.step(step_x)
            activity.append(np.stack(model.active_inputs, axis=1))
        predictions.extend(total.argmax(axis=1).tolist())
        activity = np.stack(activity)  # (T, B, L)
        image_cycles.extend(_image_cycles(net, hw, activity[:, b], plasticity) for b in range(len(x)))
    predictions = np.array(predictions)
    hits = int((predictions == labels[start:stop]).sum())
    mean_cycles = float(np.mean(image_cycles))
    return {"backend": backend, "engine": engine, "coeffs": str(coeffs_path or "shipped"), "split": split,
            "start": start,
            "count": stop - start, "correct": hits, "accuracy": hits / (stop - start), "timesteps": timesteps,
            "plasticity": plasticity, "encoding": encoding, "wall_seconds": time.time() - began,
            "predicted_cycles_per_image": mean_cycles,
            "predicted_fps": cycles.frames_per_second(mean_cycles, hw), "clock_mhz": hw.clock_mhz,
            "lanes": hw.lanes, "cycles_source": "fireflyp.cycles model on the golden model's activity (not RTL)",
            "predictions": predictions.tolist()}


def _image_cycles(net, hw, activity, plasticity) -> int:
    return (cycles.run_cycles(net, hw, list(activity), plasticity=plasticity)
            - cycles.epilogue_cycles(net, hw, plasticity=plasticity))


def _evaluate_rtl(net, coeffs, hw, backend, images, labels, start, stop, timesteps, plasticity, encoding, *, rng,
                  progress, coeffs_name, split) -> dict:
    """The RTL beside the numpy golden model, one image at a time: predictions,
    the device's cycle counter per image, and whether the outputs of every
    timestep and the final state (W, V, traces) are bit-identical."""
    from tqdm import tqdm

    from fireflyp.cosim.accelerator import Accelerator
    from fireflyp.cosim.accelerator_check import _state_divergence, first_difference

    golden = Golden(net, coeffs, plasticity=plasticity)
    predictions, golden_predictions, image_cycles, model_cycles, mismatches = [], [], [], [], []
    began = time.time()
    with Accelerator(net, coeffs, hw, backend, plasticity=plasticity) as acc:
        for i in tqdm(range(start, stop), desc=f"RTL ({backend}), T={timesteps}", disable=not progress):
            x = pixels_fp16(images[i:i + 1])
            acc.reset()
            golden.reset()
            total, total_golden, activity, diverged = np.zeros(net.sizes[-1]), np.zeros(net.sizes[-1]), [], None
            for t in range(timesteps):
                step_x = x if encoding == "direct" else (rng.random(x.shape) < x).astype(np.float16)
                y, y_golden = acc.step(step_x), golden.step(step_x)
                total += y[0]
                total_golden += y_golden[0]
                activity.append([int(a[0]) for a in golden.active_inputs])
                if diverged is None and first_difference(y, y_golden) is not None:
                    diverged = f"outputs at timestep {t}"
            image_cycles.append(acc.cycles)       # read before the state: no drain counted
            model_cycles.append(_image_cycles(net, hw, activity, plasticity))
            if diverged is None:
                state = _state_divergence(timesteps - 1, acc, golden)
                diverged = None if state is None else str(state)
            if diverged is not None:
                mismatches.append({"image": i, "where": diverged})
            predictions.append(int(total.argmax()))
            golden_predictions.append(int(total_golden.argmax()))
    predictions = np.array(predictions)
    hits = int((predictions == labels[start:stop]).sum())
    mean_cycles = float(np.mean(image_cycles))
    return {"backend": backend, "engine": "rtl", "coeffs": coeffs_name, "split": split, "start": start,
            "count": stop - start,
            "correct": hits, "accuracy": hits / (stop - start), "timesteps": timesteps, "plasticity": plasticity,
            "encoding": encoding, "wall_seconds": time.time() - began,
            "rtl_cycles_per_image": mean_cycles, "rtl_fps": cycles.frames_per_second(mean_cycles, hw),
            "model_cycles_match": image_cycles == model_cycles, "clock_mhz": hw.clock_mhz, "lanes": hw.lanes,
            "cycles_source": f"the RTL's cycle counter ({backend} simulation)",
            "predictions_match_golden": predictions.tolist() == golden_predictions,
            "state_mismatches": mismatches, "predictions": predictions.tolist()}


def write_json(result: dict, path: str | Path) -> Path:
    """The result with its provenance, the coefficient file's digest among it."""
    from fireflyp.provenance import write_result

    coeffs = SHIPPED if result["coeffs"] == "shipped" else Path(result["coeffs"])
    return write_result(path, result, inputs={"coeffs": coeffs})
