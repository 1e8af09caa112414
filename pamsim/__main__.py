"""``python -m pamsim`` and the ``pamsim`` command: the command line, one line on any
interruption from its first instruction on.

The signal handlers are installed before the command line's modules load (they take a
good part of a second), so that Ctrl-C, SIGTERM or SIGHUP while they load ends the
command like it does later: one line and exit code 130, 143 or 129, no traceback.
"""

import importlib
import sys

from . import signals, streams  # light: only the standard library


def _command() -> str:
    words = [w for w in sys.argv[1:3] if not w.startswith("-")]
    return " ".join(["pamsim", *words[:1]])


def entry() -> int:
    """Run the command line (``pamsim.cli.main``) and return its exit code."""
    signals.install()
    refused = streams.guard(_command())
    if refused:
        print(refused, file=sys.stderr)
        return 2
    try:
        # the command line's modules (numpy and the rest) load after the handlers, so an
        # interruption while they load is one line too; import_module keeps that order
        return importlib.import_module("pamsim.cli").main()
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM or SIGHUP outside a command's run
        signals.ignore_signals()
        how = (f"terminated by {signals.signal_name(exc.signum)}"
               if isinstance(exc, signals.Terminated) else "interrupted")
        print(f"{_command()}: {how}", file=sys.stderr)
        return signals.exit_code(exc)
    finally:
        signals.ignore_signals()  # the exit's own clean-up is not interrupted


if __name__ == "__main__":
    sys.exit(entry())
