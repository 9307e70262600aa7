"""Reading and writing trained coefficients: one compressed ``.npz`` of float16
arrays (``l{layer}_{term}``) with the training metadata as JSON inside it."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from fireflyp.golden import COEFF_NAMES
from fireflyp.paths import save_npz_atomically
from fireflyp.readers import open_npz

SHIPPED_DIR = Path(__file__).parent / "trained"
MAX_TIMESTEPS = 1024  # what a coefficient file may say it was trained for: the paper runs 4
SHIPPED = SHIPPED_DIR / "coeffs_T4.npz"


def save_coeffs(path: str | Path, coeffs: list[dict], meta: dict) -> Path:
    arrays = {f"l{l}_{name}": np.asarray(c[name], np.float16) for l, c in enumerate(coeffs) for name in COEFF_NAMES}
    return save_npz_atomically(path, compressed=True, meta=np.array(json.dumps(meta)), **arrays)


def coeffs_file(path: str | Path | None = None) -> Path:
    """The coefficient file ``path`` names; ``None``: the shipped T = 4 rule."""
    return Path(path) if path is not None else SHIPPED


def load_coeffs(path: str | Path | None = None) -> tuple[list[dict], dict]:
    """``(coeffs, meta)`` from ``path`` (default: the shipped T = 4 rule)."""
    from fireflyp.config import NetworkConfig
    from fireflyp.readers import loads

    path = coeffs_file(path)
    with open_npz(path, "coefficient file") as data:  # names the file when it is missing or damaged
        try:
            meta = loads(str(data["meta"]), f"{path}: meta", "coefficient file's metadata")
            if not isinstance(meta, dict):
                raise ValueError(f"{path}: meta is a JSON {type(meta).__name__}, not an object")
            net = NetworkConfig.from_dict(meta.get("net"), where=f"{path}: meta.net")
            coeffs = [{name: data[f"l{l}_{name}"] for name in COEFF_NAMES} for l in range(net.n_layers)]
        except (KeyError, OSError, TypeError, zipfile.BadZipFile) as err:
            raise ValueError(f"{path}: not a fireflyp coefficient file ({type(err).__name__}: {err})") from None
    train = meta.get("train")
    if train is not None and not isinstance(train, dict):
        raise ValueError(f"{path}: meta.train is a JSON {type(train).__name__}, not an object")
    timesteps = (train or {}).get("timesteps")
    if timesteps is not None and (
        isinstance(timesteps, bool) or not isinstance(timesteps, int) or not 1 <= timesteps <= MAX_TIMESTEPS
    ):
        raise ValueError(f"{path}: meta.train.timesteps={timesteps!r}: must be an integer from 1 to {MAX_TIMESTEPS}")
    for l, c in enumerate(coeffs):
        for name, array in c.items():
            if array.dtype != np.float16:
                raise ValueError(f"{path}: l{l}_{name} has dtype {array.dtype}, expected float16")
            if array.shape != net.layer_shape(l):
                raise ValueError(f"{path}: l{l}_{name} has shape {array.shape}, the net needs {net.layer_shape(l)}")
            if not np.isfinite(array).all():
                raise ValueError(
                    f"{path}: l{l}_{name} holds {int((~np.isfinite(array)).sum())} NaN or infinite "
                    "value(s); a rule is finite"
                )
    return coeffs, meta
