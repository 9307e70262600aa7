"""Bounded reading of the files a user hands us: configs, result JSON, JSON-lines logs,
``.npz`` archives. Every reader here refuses, with one line naming the file, what would
hang, exhaust the machine or run code:

* only regular files are read (a FIFO would block forever, ``/dev/zero`` never ends);
* a size limit per kind of file, checked before the read;
* JSON: a nesting-depth limit (Python's parser would raise RecursionError), duplicate
  keys rejected (the last one would silently win), bytes that are not UTF-8 named;
* ``.npz``: no pickles (``allow_pickle=False``) and every member's header read first,
  so an array that claims more memory than :data:`MAX_ARRAY_BYTES` is refused before
  numpy allocates it.
"""

from __future__ import annotations

import json
import stat
import zipfile
from pathlib import Path

MAX_CONFIG_BYTES = 1 << 20  # a NetworkConfig/HardwareConfig: a few hundred bytes in practice
MAX_JSON_BYTES = 256 << 20  # results, shards, logs: the whole-test-set MNIST result is ~1 MB
MAX_JSON_DEPTH = 64  # our files nest 5 deep at most
MAX_ARRAY_BYTES = 4 << 30  # one member of an .npz: the MNIST coefficients are 13 MB in all


def regular_file(path: str | Path, what: str, *, max_bytes: int) -> Path:
    """``path`` if it is a regular file of at most ``max_bytes``; else a ValueError naming it."""
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise ValueError(f"{path}: {what} not found") from None
    except OSError as err:
        raise ValueError(f"{path}: cannot read the {what} ({err.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise ValueError(f"{path}: is a folder, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise ValueError(f"{path}: not a regular file (a pipe, device or socket), so not a {what}")
    if info.st_size > max_bytes:
        raise ValueError(f"{path}: {info.st_size} bytes, more than a {what} can be ({max_bytes} at most)")
    return path


def read_text(path: str | Path, what: str, *, max_bytes: int = MAX_JSON_BYTES) -> str:
    """The UTF-8 text of a regular file, bounded; non-UTF-8 bytes are named by offset."""
    path = regular_file(path, what, max_bytes=max_bytes)
    data = path.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not a text file (not UTF-8 at byte {err.start}), so not a {what}") from None


def _unique_keys(pairs: list) -> dict:
    keys = [key for key, _ in pairs]
    if len(set(keys)) != len(keys):
        twice = sorted({key for key in keys if keys.count(key) > 1})
        raise _DuplicateKey(twice)
    return dict(pairs)


class _DuplicateKey(ValueError):
    def __init__(self, keys):
        super().__init__(keys)
        self.keys = keys


def _depth(value) -> int:
    """Nesting depth of parsed JSON, iteratively (no recursion limit to hit)."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, (dict, list)):
            deepest = max(deepest, depth)
            children = item.values() if isinstance(item, dict) else item
            stack.extend((child, depth + 1) for child in children)
    return deepest


def loads(text: str, where: str, what: str):
    """Parse JSON text strictly: errors name ``where`` (a file or "--net") with the line and column."""
    too_deep = f"{where}: JSON nested more than {MAX_JSON_DEPTH} deep, so not a {what}"
    try:
        value = json.loads(text, object_pairs_hook=_unique_keys)
    except RecursionError:  # deeper than the parser goes (hundreds of levels)
        raise ValueError(too_deep) from None
    except _DuplicateKey as err:
        raise ValueError(f"{where}: key(s) {', '.join(map(repr, err.keys))} given twice in this {what}") from None
    except json.JSONDecodeError as err:
        empty = " (the file is empty)" if not text.strip() else ""
        raise ValueError(
            f"{where}:{err.lineno}:{err.colno}: not valid JSON{empty}: {err.msg} (a damaged or truncated {what}?)"
        ) from None
    if _depth(value) > MAX_JSON_DEPTH:
        raise ValueError(too_deep)
    return value


def read_json(path: str | Path, what: str, *, max_bytes: int = MAX_JSON_BYTES):
    """A JSON file (results, summaries, shards), bounded and strict (see :func:`loads`)."""
    return loads(read_text(path, what, max_bytes=max_bytes), str(path), what)


def read_json_lines(path: str | Path, what: str, *, torn_tail: str = "error") -> list[dict]:
    """A JSON-lines log (one object a line; blank lines skipped); a bad line is named by number.

    ``torn_tail="drop"``: a last line that does not parse (a run killed mid-append) is
    dropped with a warning on stderr instead of failing; a bad line before it still fails."""
    import sys

    path = Path(path)
    lines = [(n, line) for n, line in enumerate(read_text(path, what).splitlines(), 1) if line.strip()]
    rows = []
    for index, (number, line) in enumerate(lines):
        try:
            row = loads(line, f"{path}:{number}", what)
        except ValueError as err:
            if torn_tail == "drop" and index == len(lines) - 1:
                print(
                    f"warning: {path}:{number}: dropped a torn last line of this {what} "
                    "(a run stopped while writing it)",
                    file=sys.stderr,
                )
                break
            raise ValueError(f"{path}:{number}: not a JSON line in this {what} ({err})") from None
        if not isinstance(row, dict):
            raise ValueError(f"{path}:{number}: expected a JSON object in this {what}, got {type(row).__name__}")
        rows.append(row)
    return rows


def _member_bytes(archive: zipfile.ZipFile, name: str) -> int:
    """The bytes an ``.npy`` member of an archive says it holds, from its header alone."""
    import numpy as np

    with archive.open(name) as member:
        version = np.lib.format.read_magic(member)
        reader = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
        if version not in reader:
            raise ValueError(f"member {name}: .npy format version {version} is not read here")
        shape, _, dtype = reader[version](member)
    if dtype.hasobject:
        raise ValueError(f"member {name}: holds Python objects (a pickle), which are never loaded")
    count = 1
    for n in shape:
        count *= int(n)
    return count * dtype.itemsize


def open_npz(path: str | Path, what: str):
    """``numpy.load`` of a ``.npz`` archive, with errors that name the file and say
    what is wrong with it (missing, empty, not an archive, truncated or damaged, a
    pickle, an array too large) instead of numpy's ``EOFError`` or MemoryError.

    ``what`` names the kind of file for the messages ("coefficient file")."""
    import numpy as np

    path = regular_file(path, what, max_bytes=MAX_ARRAY_BYTES)
    size = path.stat().st_size
    if size == 0:
        raise ValueError(f"{path}: {what} is empty (0 bytes): an interrupted copy or download?")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path}: not a .npz archive ({size} bytes): damaged, truncated, or not a {what}")
    try:
        with zipfile.ZipFile(path) as archive:
            for name in archive.namelist():
                claimed = _member_bytes(archive, name)
                if claimed > MAX_ARRAY_BYTES:
                    raise ValueError(
                        f"member {name}: claims {claimed} bytes, more than {MAX_ARRAY_BYTES} a {what} can hold"
                    )
        return np.load(path, allow_pickle=False)
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, KeyError) as err:
        raise ValueError(f"{path}: damaged {what} ({type(err).__name__}: {err})") from None


def conforms(value, hint) -> bool:
    """Whether parsed JSON ``value`` has the type ``hint`` (int, float, str, bool, list[..],
    dict[..], X | None): JSON's int is a float too; a bool is never a number."""
    import types
    import typing

    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return any(conforms(value, option) for option in typing.get_args(hint))
    if hint is type(None):
        return value is None
    if hint is typing.Any:
        return True
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if origin is list or hint is list:
        (item,) = typing.get_args(hint) or (typing.Any,)
        return isinstance(value, list) and all(conforms(v, item) for v in value)
    if origin is dict or hint is dict:
        return isinstance(value, dict)
    return True  # a hint this checker does not know: the record's own checks apply


def typed_fields(cls, data, source: str, what: str) -> dict:
    """The fields of dataclass ``cls`` that ``data`` (parsed JSON) holds, each checked
    against its annotation: a wrongly typed result file is a ValueError naming the file
    and the field, not a TypeError deep in a report."""
    import dataclasses
    import typing

    if not isinstance(data, dict):
        raise ValueError(f"{source}: not {what} (a JSON {type(data).__name__}, expected an object)")
    hints = typing.get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls)}
    for name in fields & set(data):
        if not conforms(data[name], hints[name]):
            shown = repr(data[name])
            shown = shown if len(shown) < 60 else shown[:57] + "..."
            raise ValueError(f"{source}: {name}={shown} is not of type {hints[name]} in this {what}")
    return {name: data[name] for name in fields & set(data)}
