"""Faster MyHDL elaboration.

MyHDL finds each block's and generator's caller with ``inspect.stack()``, which
reads the source lines of every frame on the stack: elaborating the MNIST-sized
accelerator spent >80 % of its time there (96 s for the ant config, measured with
cProfile). MyHDL only uses each record's frame and function name, so its two
modules get an ``inspect`` whose ``stack`` walks the frames without source context.
"""

from __future__ import annotations

import inspect
import sys
import types

import myhdl._block
import myhdl._instance


def _stack(context: int = 1):
    """``inspect.stack()`` without source lines: (frame, file, line, function, None, None)."""
    records = []
    frame: types.FrameType | None = sys._getframe(1)
    while frame is not None:
        code = frame.f_code
        records.append((frame, code.co_filename, frame.f_lineno, code.co_name, None, None))
        frame = frame.f_back
    return records


_inspect = types.SimpleNamespace(**{name: getattr(inspect, name) for name in dir(inspect) if not name.startswith("__")})
_inspect.stack = _stack
myhdl._block.inspect = _inspect
myhdl._instance.inspect = _inspect
