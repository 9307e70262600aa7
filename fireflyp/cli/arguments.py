"""Argument types of the command line: each checks its value before any work starts and
says what is allowed (argparse turns the message into exit status 2)."""

from __future__ import annotations

import argparse
from pathlib import Path


def positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text}: must be >= 1")
    return value


def non_negative(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text}: must be >= 0")
    return value


def step_count(text: str) -> int:
    """A count that may be written as 3e7."""
    value = float(text)
    if not (1 <= value < float("inf") and value == int(value)):
        raise argparse.ArgumentTypeError(f"{text}: must be a whole number >= 1 (3e7 is fine)")
    return int(value)


def positive_float(text: str) -> float:
    value = float(text)
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text}: must be a finite number > 0")
    return value


def term_scale(text: str) -> tuple:
    parts = text.split(",")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"{text}: four comma-separated multipliers (alpha,beta,gamma,delta)")
    return tuple(positive_float(part) for part in parts)


def test_images(text: str) -> int:
    from ..workloads.mnist.data import SIZES

    value = positive(text)
    if value > SIZES[False]:
        raise argparse.ArgumentTypeError(f"{text}: the MNIST test set has {SIZES[False]} images")
    return value


def population(text: str) -> int:
    """PGPE samples antithetic pairs: an even population, refused before the set-up."""
    value = positive(text)
    if value < 2 or value % 2:
        raise argparse.ArgumentTypeError(f"{text}: must be an even number >= 2 (antithetic pairs)")
    return value


def check_creatable(value: str, folder) -> str:
    """``folder``, or the nearest of its parents that exists, must be a writable folder."""
    import os

    base = folder.absolute()
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise argparse.ArgumentTypeError(f"{value}: {base} is a file, not a folder")
    if not os.access(base, os.W_OK):
        raise argparse.ArgumentTypeError(f"{value}: {base} is not writable")
    return value


def output_file(value: str) -> str:
    """An output file, checked before any work: not a folder, and its folder can be made and written."""
    path = Path(value)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{value}: is a folder; give a file name")
    return check_creatable(value, path.parent)


def output_folder(value: str) -> str:
    """An output folder, checked before any work: not an existing file, and creatable and writable."""
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{value}: is a file; give a folder")
    return check_creatable(value, path)


def write_json_if_asked(args, result, write_json) -> int:
    if args.json:
        write_json(result, args.json)
        print(f"wrote {args.json}")
    return 0
