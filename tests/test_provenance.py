"""Every result carries where it came from: the CLI's --json files and docs/results/."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from fireflyp import provenance
from fireflyp.workloads.mnist.shipped import SHIPPED

RESULTS = Path(__file__).resolve().parent.parent / "docs" / "results"


def assert_provenance(record: dict, where: str) -> None:
    written = record.get("date") or ""  # ISO 8601 UTC: compares as text
    missing = [
        field
        for field in provenance.FIELDS
        if field not in record and written >= provenance.RECORDED_SINCE.get(field, "")
    ]
    assert not missing, f"{where}: provenance lacks {missing}"
    for name in ("numpy", "torch", "jax", "brax", "mujoco", "myhdl"):
        assert name in record["packages"], f"{where}: no {name} version"
    for name in ("verilator", "iverilog", "yosys"):
        assert name in record["tools"], f"{where}: no {name} version"


def test_mnist_eval_json_names_commit_versions_and_the_coefficients(tmp_path):
    out = tmp_path / "eval.json"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "fireflyp.cli",
            "mnist",
            "eval",
            "--limit",
            "2",
            "--split",
            "validation",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(out.read_text())
    record = result["provenance"]
    assert_provenance(record, str(out))
    assert record["inputs"] == {"coeffs": provenance.file_digest(SHIPPED)}
    assert "mnist eval --limit 2" in record["command"]
    assert len(record["commit"]) == 40 and isinstance(record["dirty"], bool)
    assert result["split"] == "validation" and result["count"] == 2


def test_a_list_result_is_wrapped_and_the_digest_follows_the_bytes(tmp_path):
    data = tmp_path / "coeffs.npz"
    data.write_bytes(b"one")
    path = provenance.write_result(tmp_path / "rows.json", [{"a": 1}], inputs={"coeffs": data})
    first = json.loads(path.read_text())
    assert first["rows"] == [{"a": 1}]
    data.write_bytes(b"two")
    second = json.loads(provenance.write_result(tmp_path / "rows.json", [], inputs={"coeffs": data}).read_text())
    assert first["provenance"]["inputs"]["coeffs"] != second["provenance"]["inputs"]["coeffs"]


def test_dirty_ignores_rewritten_results_and_docs_but_not_code(monkeypatch):
    monkeypatch.setattr(
        provenance,
        "_git",
        lambda *args: {
            ("rev-parse", "HEAD"): "abc\n",
            (
                "status",
                "--porcelain",
                "--untracked-files=no",
            ): " M docs/results/latency.json\n M docs/mnist.md\n M README.md\n M hdl/fp16.py\n",
        }[args],
    )
    provenance.git_state.cache_clear()
    state = provenance.git_state()
    provenance.git_state.cache_clear()
    assert state == {"commit": "abc", "dirty": True, "dirty_files": ["hdl/fp16.py"]}


@pytest.mark.smoke
@pytest.mark.parametrize("path", sorted(RESULTS.rglob("*.json")), ids=lambda p: str(p.relative_to(RESULTS)))
def test_every_committed_result_carries_its_provenance(path):
    assert_provenance(json.loads(path.read_text())["provenance"], str(path))


def test_the_cpu_record_names_the_model_and_the_widest_simd_extension(tmp_path):
    info = tmp_path / "cpuinfo"
    core = (
        "processor\t: {n}\nmodel name\t: Intel(R) Xeon(R) Platinum 8375C\n"
        "flags\t\t: fpu sse4_2 avx avx2 fma avx512f\n\n"
    )
    info.write_text(core.format(n=0) + core.format(n=1))
    assert provenance.cpu(info) == {"model": "Intel(R) Xeon(R) Platinum 8375C", "simd": "avx512f"}
    old = tmp_path / "cpuinfo_old"  # another file: cpu() keeps what it read (the host does not change)
    old.write_text("processor\t: 0\nflags\t\t: fpu sse2\n")
    assert provenance.cpu(old) == {"model": None, "simd": None}
    assert provenance.cpu(tmp_path / "absent") == {"model": None, "simd": None}


def test_a_file_in_the_repository_is_recorded_from_its_top_and_found_again(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a run started outside the checkout
    recorded = provenance.recorded_path(SHIPPED.resolve())
    assert not Path(recorded).is_absolute() and (provenance.REPO_ROOT / recorded).resolve() == SHIPPED.resolve()
    assert provenance.file_digest(recorded) == provenance.file_digest(SHIPPED)
    outside = tmp_path.parent / "elsewhere.npz"
    assert provenance.recorded_path(outside) == str(outside)  # neither under the repository nor here: as given
    (tmp_path / "mine.npz").write_bytes(b"x")
    assert provenance.recorded_path(tmp_path / "mine.npz") == "mine.npz"


def _repository_files_named_absolutely(value, where=""):
    """The ``policy`` and ``coeffs`` fields of a result that name a file of the repository
    by an absolute path (a machine's folder in front of a path that is in the checkout)."""
    if isinstance(value, dict):
        for key, item in value.items():
            if key in ("policy", "coeffs") and isinstance(item, str) and item.startswith("/"):
                parts = Path(item).parts[1:]
                if any((provenance.REPO_ROOT / Path(*parts[k:])).is_file() for k in range(len(parts) - 1)):
                    yield f"{where}.{key}"
            yield from _repository_files_named_absolutely(item, f"{where}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _repository_files_named_absolutely(item, f"{where}[{i}]")


def test_no_committed_result_names_a_repository_file_by_a_machine_folder():
    found = {
        str(path.relative_to(RESULTS)): fields
        for path in sorted(RESULTS.rglob("*.json"))
        if (fields := list(_repository_files_named_absolutely(json.loads(path.read_text()))))
    }
    assert not found, found
