"""SIGTERM and SIGHUP handled like Ctrl-C, and the signal set-up of child processes.

A command line that is killed (``kill PID``, a closed ssh session) must leave what
Ctrl-C leaves: the rig vented and its log footer written, worker processes ended,
temporary folders removed, one line. :func:`install` makes SIGTERM and SIGHUP raise
:class:`Terminated`, a :class:`KeyboardInterrupt`, so that every ``finally`` block
and every handler of an interruption runs for them too; the command line ends
with :func:`exit_code` (143 for SIGTERM, 129 for SIGHUP, 130 for Ctrl-C).

Child processes (pool workers, a user's controller) call :func:`child_setup` right
after the fork: they ignore Ctrl-C (the parent decides and ends them), a SIGTERM
ends them through the same :class:`Terminated`, and on Linux they are sent SIGTERM
when their parent dies, however it dies (``prctl(PR_SET_PDEATHSIG)``).

This module imports nothing heavy: the command line installs it before anything else.
"""

from __future__ import annotations

import ctypes
import faulthandler
import os
import signal
import sys

__all__ = ["Terminated", "Interrupted", "install", "exit_code", "signal_name", "child_setup",
           "ignore_signals", "is_interruption", "TERMINATING"]

#: The signals that end a command like Ctrl-C does.
TERMINATING = (signal.SIGTERM, signal.SIGHUP)


class Terminated(KeyboardInterrupt):  # noqa: N818 - it is an interruption, like its base
    """The process was asked to end by a signal (SIGTERM, SIGHUP).

    A :class:`KeyboardInterrupt`, so that whatever cleans up after Ctrl-C cleans up
    after it too; ``signum`` says which signal.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal_name(signum))
        self.signum = int(signum)

    def __reduce__(self):
        return type(self), (self.signum,)


class Interrupted(KeyboardInterrupt):  # noqa: N818 - it is Ctrl-C, like its base
    """Ctrl-C that reached the command line (SIGINT, while :func:`install`'s handler is
    in place): told apart from a ``KeyboardInterrupt`` a user's code raises itself."""


def is_interruption(exc: BaseException) -> bool:
    """``exc`` is a signal that asks the process to end (Ctrl-C, SIGTERM, SIGHUP), not
    an exception user code raised: a :class:`Terminated` or :class:`Interrupted`, or a
    plain ``KeyboardInterrupt`` where Python's own Ctrl-C handler is in place (a
    program using the API). In a child process, which ignores Ctrl-C, and under the
    command line, a plain ``KeyboardInterrupt`` is the user code's own."""
    if isinstance(exc, (Terminated, Interrupted)):
        return True
    return (isinstance(exc, KeyboardInterrupt)
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler)


def signal_name(signum: int) -> str:
    """``SIGTERM`` for 15 (``signal 99`` for a number without a name)."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def _raise(signum, frame) -> None:
    raise Terminated(signum)


def _interrupt(signum, frame) -> None:
    raise Interrupted()


def install(*, interrupt: bool = True) -> None:
    """Make SIGTERM and SIGHUP raise :class:`Terminated` in the main thread, and Ctrl-C
    :class:`Interrupted` (``interrupt=False`` leaves Ctrl-C's handler alone)."""
    for sig in TERMINATING:
        signal.signal(sig, _raise)
    if interrupt and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _interrupt)


def ignore_signals() -> None:
    """Ignore Ctrl-C and the terminating signals from here on (a process that is
    already exiting: a second signal must not interrupt its clean-up)."""
    for sig in (signal.SIGINT, *TERMINATING):
        try:
            signal.signal(sig, signal.SIG_IGN)
        except (OSError, ValueError):  # not the main thread
            pass


def exit_code(exc: BaseException) -> int:
    """The exit code of a command ended by ``exc``: 128 + the signal (130 for Ctrl-C)."""
    return 128 + (exc.signum if isinstance(exc, Terminated) else signal.SIGINT)


def _die_with_parent() -> None:
    """Ask Linux to send this process SIGTERM when its parent dies."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def child_setup(parent_pid: int) -> None:
    """Signal handling of a freshly forked child of ``parent_pid``: Ctrl-C ignored,
    SIGTERM and SIGHUP raise :class:`Terminated`, SIGTERM when the parent dies, and no
    Python traceback dumped on a crash (``faulthandler``, e.g. PYTHONFAULTHANDLER): the
    parent says in one line how the child ended."""
    faulthandler.disable()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    install(interrupt=False)
    _die_with_parent()
    if os.getppid() != parent_pid:  # the parent died before the request was made
        raise Terminated(signal.SIGTERM)
