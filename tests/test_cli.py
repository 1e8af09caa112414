"""The pamsim console script."""

import subprocess
import sys

import pytest

from pamsim import __version__
from pamsim.cli import COMMANDS, build_parser, main


def test_help_and_version():
    out = subprocess.run([sys.executable, "-m", "pamsim", "--help"], capture_output=True,
                         text=True, check=True)
    assert "COMMAND" in out.stdout
    out = subprocess.run([sys.executable, "-m", "pamsim", "--version"], capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == f"pamsim {__version__}"


def test_every_command_module_registers():
    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices  # noqa: SLF001
    assert set(commands) == {"identify", "track", "reproduce", "fmu", "view", "rig", "bench",
                             "sweep", "plant", "tune", "robustness", "doctor", "validate"}
    assert len(COMMANDS) == 12
    fmu = {"build", "impedance", "reference", "system", "exchange", "versions"}
    for cmd, subs in (("fmu", fmu), ("rig", {"run", "calibrate"}),
                      ("plant", {"fit"})):
        sub_parser = commands[cmd]
        assert set(sub_parser._subparsers._group_actions[0].choices) == subs  # noqa: SLF001


def test_bad_value_is_a_clear_error(capsys):
    rc = main(["track", "--scenario", "sine-0.5hz", "--plant", "linear", "--cycles", "0"])
    assert rc == 2
    assert "cycles" in capsys.readouterr().err


def test_unknown_scenario_is_rejected_by_argparse(capsys):
    with pytest.raises(SystemExit):
        main(["track", "--scenario", "sine-9hz"])
    assert "sine-0.5hz" in capsys.readouterr().err
