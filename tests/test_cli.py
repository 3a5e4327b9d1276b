"""The console script ``abs-gym``: every command runs its module's main, ``--help`` on each."""

import subprocess
import sys

import pytest

from agents import cli


def test_usage_lists_every_command(capsys):
    assert cli.main([]) == 0
    out = capsys.readouterr().out
    for name in cli.COMMANDS:
        assert f"  {name}" in out


@pytest.mark.parametrize("name", sorted(cli.COMMANDS))
def test_help_of_each_command(name, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([name, "--help"])
    assert exc.value.code == 0
    assert "usage:" in capsys.readouterr().out


def test_unknown_command_names_the_closest(capsys):
    assert cli.main(["trian"]) == 2
    err = capsys.readouterr().err
    assert "unknown command 'trian'" in err and "did you mean 'train'" in err


def test_train_forwards_its_arguments(capsys):
    """``abs-gym train`` is train.py: a bad option value is train's own error (exit 2)."""
    assert cli.main(["train", "--config", "no/such/config.yaml"]) == 2
    assert "no/such/config.yaml" in capsys.readouterr().err


def test_console_script_is_installed():
    """The installed ``abs-gym`` script (pyproject [project.scripts]) runs the dispatcher."""
    import shutil

    exe = shutil.which("abs-gym")
    if exe is None:
        pytest.skip("abs-gym not on PATH (package not installed with its scripts)")
    r = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "commands:" in r.stdout
    r = subprocess.run(
        [sys.executable, "-m", "agents.cli", "bench", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0 and "startup" in r.stdout


def test_readme_commands_are_commands_of_the_script():
    """The README's ``abs-gym WORD`` commands are commands of the script (``--help`` on each:
    test_help_of_each_command), and ``python train.py`` stays its main command."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    used = set(re.findall(r"abs-gym\s+([a-z][a-z0-9]*)\b", text)) - {"COMMAND"}
    assert {"train", "paper", "r13h", "evaluate", "benchmark", "bench"} <= used
    assert used <= set(cli.COMMANDS), f"README names unknown commands {used - set(cli.COMMANDS)}"
    assert "python train.py" in text
