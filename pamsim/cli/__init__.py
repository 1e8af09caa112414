"""The ``pamsim`` command line: one thin layer over the public API.

Each command module parses its arguments (``register(subparsers)``) and calls the
API (``run(args)``); the domain modules know nothing of the command line. Every
error ends the command with one line on stderr, never a traceback: exit code 2
for input that was refused (a value, a file, a path, a missing driver), 1 for a
run that started and failed, 3 for a rig run the safety layer stopped, 130 for
Ctrl-C. Anything else is a bug, reported as an internal error with exit code 1
(``PAMSIM_DEBUG=1`` shows its traceback).
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
import warnings
from pathlib import Path

from .. import __version__
from ..errors import PamsimError
from . import (
    bench,
    doctor,
    fmu,
    identify,
    plant,
    reproduce,
    rig,
    studies,
    sweep,
    track,
    validate,
    view,
)

__all__ = ["main", "build_parser", "COMMANDS", "EXIT_REFUSED", "EXIT_FAILED",
           "EXIT_INTERRUPTED"]

#: Command modules, in the order ``--help`` lists them.
COMMANDS = (identify, track, reproduce, validate, fmu, view, rig, sweep, plant, studies, bench,
            doctor)
#: Exit codes: input refused before anything ran, a run that failed, Ctrl-C.
EXIT_REFUSED, EXIT_FAILED, EXIT_INTERRUPTED = 2, 1, 130


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pamsim",
        description="Testbed for PAM actuators: identification, DFISMC/DSMC tracking on a "
                    "MuJoCo plant, FMUs and a real-rig adapter.",
    )
    parser.add_argument("--version", action="version", version=f"pamsim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMANDS:
        module.register(sub)
    return parser


def _where(exc: BaseException) -> str:
    """``file.py:line`` of the innermost frame of an exception."""
    tb = traceback.extract_tb(exc.__traceback__)
    return f"{Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else "?"


def _silence_stdout() -> None:
    """After a broken pipe (``pamsim ... | head``), send what is left to /dev/null."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _name(args) -> str:
    """``pamsim rig run``: the command and its subcommand, for messages."""
    sub = next((getattr(args, k) for k in vars(args)
                if k.endswith("_command") and getattr(args, k)), None)
    return f"pamsim {args.command}" + (f" {sub}" if sub else "")


def _run(args) -> int:
    name = _name(args)
    try:
        rc = int(args.func(args) or 0)
        sys.stdout.flush()
        return rc
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_FAILED
    except ValueError as exc:  # ConfigError, DataError and the laws' ParameterError
        print(f"{name}: error: {exc}", file=sys.stderr)
        return EXIT_REFUSED
    except PamsimError as exc:  # the run kinds: PhysicsError, FMUError, FMUBuildError...
        print(f"{name}: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except ImportError as exc:  # a package pamsim needs is missing or broken
        print(f"{name}: error: {exc}: pamsim's installation is incomplete; reinstall it "
              f"(pip install --force-reinstall pamsim) and see `pamsim doctor`",
              file=sys.stderr)
        return EXIT_REFUSED
    except MemoryError:
        print(f"{name}: error: out of memory; make the run smaller", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:  # the disk or the system refused during the run
        target = f" ({exc.filename})" if exc.filename else ""
        print(f"{name}: error: {exc.strerror or exc}{target}", file=sys.stderr)
        return EXIT_FAILED
    except Exception as exc:  # noqa: BLE001 - the last resort: a bug, not a traceback
        if os.environ.get("PAMSIM_DEBUG"):
            raise
        print(f"{name}: internal error: {type(exc).__name__}: {exc} (at {_where(exc)}). "
              f"This is a bug in pamsim; please report it with the command line and the "
              f"output of `pamsim doctor` (PAMSIM_DEBUG=1 shows the traceback)",
              file=sys.stderr)
        return EXIT_FAILED
def _one_line_warning(command: str):
    """Warnings (a foreign FMU's validator remarks...) as one line on stderr."""
    def show(message, category, filename, lineno, file=None, line=None):
        print(f"pamsim {command}: warning: {message}", file=sys.stderr)
    return show


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_REFUSED
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning(args.command)
        return _run(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
