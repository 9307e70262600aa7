"""Files fireflyp writes (results, RTL shards, converted data, checkpoints) are replaced
whole or not at all: a failure or a kill mid-write leaves the previous file as it was."""

import subprocess
import sys

import numpy as np
import pytest

from fireflyp.paths import replaced_atomically, save_npz_atomically, write_atomically
from fireflyp.readers import open_npz


def test_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "result.json"
    path.write_text("old")
    write_atomically(path, "new")
    write_atomically(tmp_path / "raw", b"\x00\x01")
    assert path.read_text() == "new" and (tmp_path / "raw").read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["raw", "result.json"]


def test_a_block_that_raises_keeps_the_old_file(tmp_path):
    path = tmp_path / "shard.json"
    path.write_text("complete")
    with pytest.raises(OSError, match="disk full"):
        with replaced_atomically(path) as tmp:
            tmp.write_text("half a shard")
            raise OSError("disk full")
    assert path.read_text() == "complete" and list(tmp_path.iterdir()) == [path]


def test_a_kill_mid_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "shard.json"
    path.write_text("complete")
    killed = (
        "import os, sys; from fireflyp.paths import replaced_atomically\n"
        "with replaced_atomically(sys.argv[1]) as tmp:\n"
        "    tmp.write_text('torn')\n"
        "    os._exit(9)   # no finally, no replace: what SIGKILL does\n"
    )
    assert subprocess.run([sys.executable, "-c", killed, str(path)]).returncode == 9
    assert path.read_text() == "complete"


def test_npz_goes_through_the_same_path(tmp_path):
    path = tmp_path / "checkpoint.npz"
    save_npz_atomically(path, compressed=True, mean=np.arange(3.0))
    with open_npz(path, "checkpoint") as data:
        assert data["mean"].tolist() == [0.0, 1.0, 2.0]
    assert list(tmp_path.iterdir()) == [path]
