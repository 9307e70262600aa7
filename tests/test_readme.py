"""The README's Python examples run as a reader pastes them, in order, in one namespace
(the first co-simulation builds the ant net's Verilator model, cached after the first build)."""

from pathlib import Path

from fireflyp.app import tutorials

README = Path(__file__).parents[1] / "README.md"


def test_every_python_example_of_the_readme_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert len(tutorials.blocks(README)) >= 2
    namespace = tutorials.run(README)
    assert namespace["same"] is True  # what the first co-simulation prints
    assert namespace["rtl"].cycles > 0
    assert namespace["y"].shape == (1, 8) and namespace["g"].weights[0].shape == (4, 128, 29)
