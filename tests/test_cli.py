import subprocess
import sys

import pytest

from fireflyp.cli import main
from fireflyp.config import ant_net


@pytest.mark.smoke
def test_every_command_has_a_help(capsys):
    """`--help` of every command and subcommand, as a user (or a CI smoke job) tries them."""
    import argparse

    from fireflyp.cli import build_parser

    def walk(parser, path):
        yield path
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield from walk(sub, path + [name])

    commands = list(walk(build_parser(), []))
    assert len(commands) > 15
    for command in commands:
        with pytest.raises(SystemExit) as exit_:
            main(command + ["--help"])
        assert exit_.value.code == 0, command
        assert "usage: fireflyp" in capsys.readouterr().out, command


@pytest.mark.smoke
def test_help_lists_the_commands(capsys):
    try:
        main(["--help"])
    except SystemExit as exit_:
        assert exit_.code == 0
    out = capsys.readouterr().out
    assert "info" in out and "demo" in out


def test_info_reports_versions_and_tools(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    for word in ("numpy", "myhdl", "mujoco", "lock", "verilator", "iverilog", "yosys", "myhdl.vpi", "cache"):
        assert word in out


def test_demo_prints_a_report():
    # Through the installed console script, as a user runs it.
    out = subprocess.run(
        [sys.executable, "-m", "fireflyp.cli", "demo", "--images", "2", "--timesteps", "2", "--rtl", "control"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert out.returncode == 0, out.stderr
    assert "Layer-2 outputs" in out.stdout and "frames/s" in out.stdout and "mean |W1|" in out.stdout
    assert "classified correctly by the learned rule" in out.stdout
    assert f"ant {ant_net().shape}, 5 timesteps: outputs, W, V, traces bit-identical" in out.stdout, out.stdout[-2000:]
    assert "= model" in out.stdout and ": True;" in out.stdout


def test_demo_rejects_bad_arguments(capsys):
    try:
        main(["demo", "--images", "0"])
    except SystemExit as exit_:
        assert exit_.code == 2
    assert "must be >= 1" in capsys.readouterr().err


def test_cosim_reports_agreement_and_writes_a_vcd(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "net.json").write_text('{"sizes": [3, 5, 2], "neurons": ["lif", "linear"]}')
    (tmp_path / "hw.json").write_text('{"lanes": 2}')
    assert (
        main(["cosim", "--net", "net.json", "--hw", "hw.json", "--backend", "myhdl", "--steps", "2", "--vcd", "wave"])
        == 0
    )
    out = capsys.readouterr().out
    assert "bit-identical to the golden model" in out and "waveform: wave.vcd" in out
    assert (tmp_path / "wave.vcd").stat().st_size > 1000


def test_building_the_command_line_imports_neither_torch_nor_jax():
    """`fireflyp --help` and every verb's parser load without the heavy packages: a
    hardware engineer's `convert` does not wait for torch (or need it installed)."""
    import subprocess
    import sys

    probe = (
        "import sys, fireflyp.cli; fireflyp.cli.build_parser(); "
        "print(sorted(m for m in ('torch', 'jax', 'brax') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
