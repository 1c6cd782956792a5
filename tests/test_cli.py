"""The sksew command."""

import subprocess
import sys

import sksew
from sksew.cli import main


def test_version_flag_prints_version():
    result = subprocess.run(
        [sys.executable, "-m", "sksew", "--version"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert result.stdout.strip() == f"sksew {sksew.__version__}"


def test_no_command_prints_help(capsys):
    assert main([]) == 0
    assert "demo" in capsys.readouterr().out
