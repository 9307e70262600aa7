"""Brax control with PGPE-optimized plasticity: ant directions, half-cheetah velocities,
UR5e reaching (docs/tutorials/04-control.md)."""

import dataclasses
import os

# XLA compiles the physics for the widest vector unit of the host, and float32 sums
# vectorized another way differ in their last bits; over an episode the contacts amplify
# them (the shipped ant rule's 100-step return: 14.09283 with AVX2, 14.09274 with AVX
# only, on one host). Capped here, before any JAX computation can start XLA, at AVX2,
# which every x86 server of the last decade has, so that a result recorded on one host
# should reproduce on another (not verified across hosts: docs/control.md). An XLA_FLAGS
# that names its own cap keeps it.
XLA_CPU_MAX_ISA = "AVX2"
if "xla_cpu_max_isa" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} --xla_cpu_max_isa={XLA_CPU_MAX_ISA}".strip()

BACKENDS = ("spring", "generalized", "positional", "mjx")
CONTROLLERS = ("plastic", "weights")
COEFFICIENT_FORMS = ("synapse", "factored")  # how PGPE searches the rule: policy.SearchSpace
# Task versions (tasks.py says what each holds): 1, what the first campaigns trained on
# (cheetah v* in [1, 10) m/s, the target as plain numbers); 2, the cheetah's reachable
# [0, 3] m/s and the target as a population code. The encoding can be chosen apart from
# the version (a paired experiment's baseline: the plain code on version 2's targets).
TASK_VERSIONS = (1, 2)
LATEST_TASK_VERSION = 2
ENCODINGS = ("plain", "population")
VERSION_ENCODING = {1: "plain", 2: "population"}
TARGET_UNITS = 8  # population code: tuning curves per target (von Mises for a direction, Gaussian for a speed)


@dataclasses.dataclass(frozen=True)
class TaskInfo:
    """What the command line and the policy files need of a task without importing JAX
    or Brax: its Brax backend by default and how many target features it appends to the
    observation under each encoding. ``tasks.py`` holds the task itself, registered under
    the same name."""

    name: str
    default_backend: str
    features: dict  # encoding -> target features


TASK_INFO = {
    info.name: info
    for info in (
        # the direction as (cos θ, sin θ), or a population code of it and its norm
        TaskInfo("ant_dir", "spring", {"plain": 2, "population": TARGET_UNITS + 1}),
        TaskInfo("halfcheetah_vel", "spring", {"plain": 1, "population": TARGET_UNITS + 1}),
        # the goal's position, and its distance (the arm: see ur5e.py for the backend)
        TaskInfo("ur5e_reach", "generalized", {"plain": 3, "population": 3 + 1}),
    )
}
TASKS = tuple(TASK_INFO)


def task_info(task: str) -> TaskInfo:
    """The registry's entry of ``task``; an unknown name is a ValueError naming the known ones."""
    if task not in TASK_INFO:
        raise ValueError(f"task={task!r}: expected one of {TASKS}")
    return TASK_INFO[task]


def feature_size(task: str, encoding: str) -> int:
    """How many target features ``task`` appends to the observation under ``encoding``."""
    if encoding not in ENCODINGS:
        raise ValueError(f"encoding={encoding!r}: expected one of {ENCODINGS}")
    return task_info(task).features[encoding]


# The search's defaults, here so the command line shows them without importing JAX: at the
# first campaigns' population 32 and ClipUp step 0.15 the PGPE mean walked as far as noise
# alone walks it (docs/control.md, "What moves the plastic rule"); the readout's rule terms
# at this fraction of the hidden layer's scales (policy.py says why; 0.03, the point-mass
# pilot's, left the cheetah's mean policy standing still: docs/control.md, "The paired experiment").
POPULATION = 256
MAX_SPEED = 0.02
READOUT_SCALE = 0.1
ENVS_PER_CALL = 128
