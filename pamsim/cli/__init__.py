"""The ``pamsim`` command line: one thin layer over the public API.

Each command module parses its arguments (``register(subparsers)``) and calls the
API (``run(args)``); the domain modules know nothing of the command line. Every
error ends the command with one line on stderr, never a traceback: exit code 2
for input that was refused (pamsim's own input errors,
:func:`pamsim.errors.is_input_error`: a value, a file, a path, a missing driver), 1
for a run that started and failed, 3 for a rig run the safety layer stopped, 130 for
Ctrl-C, 143 and 129 for SIGTERM and SIGHUP (handled like Ctrl-C,
:mod:`pamsim.signals`). An option that takes a value may be given once. Anything
else is a bug, reported as an internal error with exit code 1 (``PAMSIM_DEBUG=1``
shows its traceback).
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
import warnings
from pathlib import Path

from .. import __version__
from ..errors import MeasurementError, PamsimError, ParameterError, is_input_error, shorten
from ..signals import Terminated, exit_code, signal_name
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
    _refuse_repeats(parser)
    return parser


class _StoreOnce(argparse._StoreAction):
    """``store``, refusing a second value: ``--cycles 1 --cycles 2`` is an error, not a
    silent win of the last one."""

    def __call__(self, parser, namespace, values, option_string=None):
        given = namespace.__dict__.setdefault("_pamsim_given", set())
        if option_string is not None and self.dest in given:
            parser.error(f"{option_string} given twice ({getattr(namespace, self.dest)!r} "
                         f"and {values!r}); give it once")
        given.add(self.dest)
        super().__call__(parser, namespace, values, option_string)


def _refuse_repeats(parser: argparse.ArgumentParser) -> None:
    """Every option of ``parser`` and its subcommands that stores one value refuses a
    second one (flags without a value and repeatable options are left alone)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in {id(p): p for p in action.choices.values()}.values():
                _refuse_repeats(child)
        elif type(action) is argparse._StoreAction and action.option_strings:
            action.__class__ = _StoreOnce


def _where(exc: BaseException) -> str:
    """``file.py:line`` of the innermost frame of an exception."""
    tb = traceback.extract_tb(exc.__traceback__)
    return f"{Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else "?"


def _name(args) -> str:
    """``pamsim rig run``: the command and its subcommand, for messages."""
    sub = next((getattr(args, k) for k in vars(args)
                if k.endswith("_command") and getattr(args, k)), None)
    return f"pamsim {args.command}" + (f" {sub}" if sub else "")


def _say(name: str, text) -> None:
    """One line on stderr; a message longer than a screenful is shortened in the middle
    (a value of ten million elements must not make a 70 MB line)."""
    line = " ".join(str(text).splitlines())
    print(f"{name}: {shorten(line)}", file=sys.stderr)


def _run(args) -> int:
    name = _name(args)
    try:
        rc = int(args.func(args) or 0)
        sys.stdout.flush()
        return rc
    except KeyboardInterrupt as exc:  # Ctrl-C, and SIGTERM or SIGHUP (Terminated)
        how = (f"terminated by {signal_name(exc.signum)}" if isinstance(exc, Terminated)
               else "interrupted")
        _say(name, how)
        return exit_code(exc)
    except (PamsimError, ParameterError, MeasurementError) as exc:
        _say(name, f"error: {exc}")  # input: ConfigError, DataError, the laws' ParameterError
        return EXIT_REFUSED if is_input_error(exc) else EXIT_FAILED  # else PhysicsError...
    except ImportError as exc:  # a package pamsim needs is missing or broken
        _say(name, f"error: {exc}: pamsim's installation is incomplete; reinstall it "
                   f"(pip install --force-reinstall pamsim) and see `pamsim doctor`")
        return EXIT_REFUSED
    except MemoryError:
        _say(name, "error: out of memory; make the run smaller")
        return EXIT_FAILED
    except OSError as exc:  # the disk or the system refused during the run
        target = f" ({exc.filename})" if exc.filename else ""
        if exc.filename2:  # a copy: the file written is the second
            target = f" (writing {exc.filename2}, a copy of {exc.filename})"
        _say(name, f"error: {exc.strerror or exc}{target}")
        return EXIT_FAILED
    except Exception as exc:  # noqa: BLE001 - the last resort: a bug, not a traceback
        if os.environ.get("PAMSIM_DEBUG"):
            raise
        _say(name, f"internal error: {type(exc).__name__}: {exc} (at {_where(exc)}). "
                   f"This is a bug in pamsim; please report it with the command line and "
                   f"the output of `pamsim doctor` (PAMSIM_DEBUG=1 shows the traceback)")
        return EXIT_FAILED
def _one_line_warning(command: str):
    """Warnings (a foreign FMU's validator remarks...) as one line on stderr."""
    def show(message, category, filename, lineno, file=None, line=None):
        _say(f"pamsim {command}", f"warning: {message}")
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
