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


def operator_latency(text: str) -> int:
    """Pipeline registers of one FP16 unit, within what the configs accept."""
    from ..config import MAX_OPERATOR_LATENCY

    value = int(text)
    if not 0 <= value <= MAX_OPERATOR_LATENCY:
        raise argparse.ArgumentTypeError(f"{text}: must be from 0 to {MAX_OPERATOR_LATENCY}")
    return value


def finite_float(text: str) -> float:
    import math

    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text}: must be a finite number")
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


def non_negative_float(text: str) -> float:
    value = float(text)
    if not 0 <= value < float("inf"):  # NaN fails too
        raise argparse.ArgumentTypeError(f"{text}: must be a finite number >= 0")
    return value


def term_scale(text: str) -> tuple:
    parts = text.split(",")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"{text}: four comma-separated multipliers (alpha,beta,gamma,delta)")
    return tuple(positive_float(part) for part in parts)


def test_images(text: str) -> int:
    from ..workloads.mnist.data import IMAGES

    value = positive(text)
    if value > IMAGES["test"]:
        raise argparse.ArgumentTypeError(f"{text}: the MNIST test set has {IMAGES['test']} images")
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


def input_file(value: str) -> str:
    """A file the command reads. Its content is checked where it is read (naming it);
    the type marks it for :func:`refuse_overlapping_paths`."""
    return value


def config_source(value: str) -> str:
    """A config given as a JSON file or as JSON text (``'{"sizes": [4, 3]}'``)."""
    return value


def _parsers_used(parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[argparse.ArgumentParser]:
    """The parsers a command line went through, the top one first (``fireflyp mnist eval``: three)."""
    chain = [parser]
    while True:
        sub = next((a for a in chain[-1]._actions if isinstance(a, argparse._SubParsersAction)), None)
        if sub is None or getattr(args, sub.dest, None) is None:
            return chain
        chain.append(sub.choices[getattr(args, sub.dest)])


def refuse_overlapping_paths(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Before any work: no output of this command line is one of its input files or
    another of its outputs, and no input file lies in an output folder
    (:func:`fireflyp.paths.refuse_overlaps`). Raises ValueError naming the options."""
    from ..config import is_json_text
    from ..paths import refuse_overlaps

    inputs, outputs, folders = {}, {}, {}
    for level in _parsers_used(parser, args):
        for action in level._actions:
            value = getattr(args, action.dest, None)
            if value is None or not action.option_strings:
                continue
            option = action.option_strings[-1]
            values = value if isinstance(value, list) else [value]
            for i, item in enumerate(values):
                name = option if len(values) == 1 else f"{option}[{i}]"
                if action.type is input_file or (action.type is config_source and not is_json_text(item)):
                    inputs[name] = Path(item)
                elif action.type is output_file:
                    outputs[name] = Path(item)
                elif action.type is output_folder:
                    folders[name] = Path(item)
    refuse_overlaps(inputs, outputs, folders)


def write_json_if_asked(args, result, write_json) -> int:
    if args.json:
        write_json(result, args.json)
        print(f"wrote {args.json}")
    return 0
