"""The ``fireflyp`` command line: one module per group of verbs (:mod:`.hardware`,
:mod:`.mnist`, :mod:`.control`), the argument types in :mod:`.arguments`, and one error
boundary here, in :func:`main`, with the exit statuses of :mod:`.errors`."""

from __future__ import annotations

import argparse
import sys

from .. import __version__
from . import control, hardware, mnist
from .arguments import refuse_overlapping_paths
from .errors import (
    EXIT_BAD_INPUT,
    EXIT_FILESYSTEM,
    EXIT_INTERRUPTED,
    EXIT_MISSING_EXTRA,
    EXIT_NO_DATA,
    EXIT_NO_SIMULATOR,
    EXIT_NO_VIVADO,
    EXIT_STATUS,
    describe,
    expected_failures,
    missing_extra,
)

# the exit statuses are part of the command line's interface (tests and scripts import them from here)
__all__ = [
    "main",
    "build_parser",
    "EXIT_BAD_INPUT",
    "EXIT_FILESYSTEM",
    "EXIT_INTERRUPTED",
    "EXIT_MISSING_EXTRA",
    "EXIT_NO_DATA",
    "EXIT_NO_SIMULATOR",
    "EXIT_NO_VIVADO",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fireflyp",
        description="FireFly-P: spiking networks with learned on-chip plasticity, from the FP16 golden model to RTL.",
        epilog="exit status: "
        + "; ".join(f"{code} {what}" for code, what in EXIT_STATUS.items())
        + ". --debug (or FIREFLYP_DEBUG=1) shows the traceback of an error, for bug reports.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"fireflyp {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    hardware.add_parsers(sub)
    mnist.add_parsers(sub)
    control.add_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    import os

    from ..provenance import git_state

    parser = build_parser()
    args = parser.parse_args(argv)
    git_state()  # the commit this run starts from, for the provenance of what it writes
    debug = args.debug or os.environ.get("FIREFLYP_DEBUG") == "1"
    try:
        refuse_overlapping_paths(parser, args)
        return args.func(args)
    except KeyboardInterrupt:
        if debug:
            raise
        print(f"fireflyp {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as err:  # expected failures: say what and where, not where in the code
        if debug:
            raise
        extra = missing_extra(err)
        if extra is not None:
            print(f"fireflyp {args.command}: {extra}", file=sys.stderr)
            return EXIT_MISSING_EXTRA
        for kinds, status in expected_failures():
            if isinstance(err, kinds):
                print(f"fireflyp {args.command}: {describe(err)}", file=sys.stderr)
                return status
        raise
