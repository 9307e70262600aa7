"""Trained controllers on disk: one ``.npz`` with θ (float32), the observation
statistics and the run's metadata as JSON (task, controller, net, budget, command)."""

from __future__ import annotations

import dataclasses
import json
import zipfile
from pathlib import Path

import numpy as np

from fireflyp.config import NetworkConfig
from fireflyp.golden import F16
from fireflyp.paths import save_npz_atomically
from fireflyp.readers import loads, open_npz

from . import CONTROLLERS, ENCODINGS, TASK_VERSIONS, TASKS, VERSION_ENCODING, feature_size, snn
from .policy import RunningNorm

SHIPPED_DIR = Path(__file__).parent / "trained"


@dataclasses.dataclass
class Policy:
    task: str
    controller: str
    net: NetworkConfig
    theta: np.ndarray  # float32, snn.param_shapes order (θ = scale ⊙ z, already scaled)
    norm: RunningNorm
    meta: dict

    @property
    def task_version(self) -> int:
        """The task version it was trained on (:mod:`.tasks`); policies from before versions were 1."""
        return int(self.meta.get("training", {}).get("task_version", 1))

    @property
    def encoding(self) -> str:
        """How it sees its target (:mod:`.tasks`); by default its task version's encoding."""
        return self.meta.get("training", {}).get("target_encoding") or VERSION_ENCODING[self.task_version]

    def layers16(self) -> list[dict]:
        """Per layer float16 arrays: ``{alpha, beta, gamma, delta}`` or ``{weight}``."""
        layers = snn.unflatten(self.net, self.controller, self.theta.astype(F16))
        for l, layer in enumerate(layers):
            for name, array in layer.items():
                if not np.isfinite(array).all():
                    raise ValueError(f"{self.meta.get('path', 'policy')}: layer {l} {name} overflows float16")
        return layers


def save_policy(path, policy: Policy) -> Path:
    meta = {**policy.meta, "task": policy.task, "controller": policy.controller, "net": policy.net.to_dict()}
    return save_npz_atomically(
        path,
        compressed=True,
        theta=policy.theta.astype(np.float32),
        meta=np.array(json.dumps(meta)),
        **policy.norm.to_arrays(),
    )


def load_policy(path) -> Policy:
    path = Path(path)
    with open_npz(path, "policy file") as data:  # names the file when it is missing or damaged
        try:
            meta = loads(str(data["meta"]), f"{path}: meta", "policy's metadata")
            theta = np.asarray(data["theta"])
            if theta.dtype.kind not in "iuf":
                raise ValueError(f"theta: dtype {theta.dtype}, expected real numbers")
            theta = theta.astype(np.float32)
            norm = RunningNorm.from_arrays(data)
            task, controller, net_dict = meta["task"], meta["controller"], meta["net"]
        except (KeyError, OSError, ValueError, TypeError, zipfile.BadZipFile) as err:
            raise ValueError(f"{path}: not a fireflyp control policy ({type(err).__name__}: {err})") from None
    if isinstance(net_dict, dict) and "dense_input" not in net_dict:
        # a file from before the field: its net is a control net, whose observations are
        # dense (control_net); the field changes how the accelerator is fed, not a number
        net_dict = {**net_dict, "dense_input": True}
    net = NetworkConfig.from_dict(net_dict, where=f"{path}: meta.net")
    if not isinstance(controller, str) or controller not in CONTROLLERS:
        raise ValueError(f"{path}: controller={controller!r}, expected one of {CONTROLLERS}")
    expected = snn.n_params(net, controller)
    if theta.shape != (expected,):
        raise ValueError(
            f"{path}: theta has shape {theta.shape}, the {controller} controller of {net.sizes} needs ({expected},)"
        )
    if not np.isfinite(theta).all():
        raise ValueError(f"{path}: theta holds {int((~np.isfinite(theta)).sum())} NaN or infinite value(s)")
    if not isinstance(task, str) or task not in TASKS:
        raise ValueError(f"{path}: task={task!r}, expected one of {TASKS}")
    policy = Policy(task, controller, net, theta, norm, {**meta, "path": str(path)})
    training = meta.get("training", {})
    if not isinstance(training, dict):
        raise ValueError(f"{path}: meta.training is a {type(training).__name__}, expected an object")
    version, encoding = training.get("task_version", 1), training.get("target_encoding")
    if isinstance(version, bool) or version not in TASK_VERSIONS:
        raise ValueError(f"{path}: meta.training.task_version={version!r}, expected one of {TASK_VERSIONS}")
    if encoding is not None and encoding not in ENCODINGS:
        raise ValueError(f"{path}: meta.training.target_encoding={encoding!r}, expected one of {ENCODINGS}")
    features = feature_size(task, policy.encoding)
    if norm.total.shape != (net.sizes[0] - features,):
        raise ValueError(
            f"{path}: observation statistics of size {norm.total.shape} do not fit the net "
            f"({net.sizes[0]} inputs, {features} of them the target's {policy.encoding} code)"
        )
    return policy


def shipped_policy(task: str, controller: str) -> Path:
    return SHIPPED_DIR / f"{task}_{controller}.npz"
