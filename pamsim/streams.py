"""The command line's standard streams: closed, or a pipe whose reader went away.

``pamsim ... | head -c 10`` closes the pipe while pamsim may still be writing; the
usual convention is to say nothing about it. :func:`guard` wraps stdout and stderr
so that a write to a pipe without a reader sends the rest of the output to
``/dev/null``: the command finishes its work, writes its files and exits with its
own code, whether it prints text or JSON. A closed stdout (``pamsim ... >&-``) is
refused before anything runs: the command's results would have nowhere to go.

This module imports nothing heavy: the command line sets it up before anything else.
"""

from __future__ import annotations

import os
import sys

__all__ = ["guard", "PipeSafe"]


class PipeSafe:
    """A text stream whose writes and flushes go to ``/dev/null`` once its pipe broke."""

    def __init__(self, stream) -> None:
        self._stream = stream
        self.broken = False

    def _silence(self) -> None:
        self.broken = True
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError):
            pass

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._silence()
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._silence()
            try:
                self._stream.flush()  # what was pending now goes to /dev/null
            except OSError:
                pass

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def _escaping(stream) -> None:
    """Text the stream's encoding cannot hold (a non-ASCII path on an ASCII terminal, a
    path that is not UTF-8) written as backslash escapes instead of failing."""
    try:
        stream.reconfigure(errors="backslashreplace")
    except (AttributeError, ValueError, OSError):  # not a TextIOWrapper: left as it is
        pass


def guard(command: str) -> str | None:
    """Wrap stdout and stderr in :class:`PipeSafe`; the refusal to give when stdout is
    closed (None when it is open). A closed stderr is replaced by ``/dev/null``. What
    their encoding cannot hold is written as backslash escapes (:func:`_escaping`)."""
    if sys.stderr is None:
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115 - lives as long as the process
    for stream in (sys.stdout, sys.stderr):
        _escaping(stream)
    if not isinstance(sys.stderr, PipeSafe):
        sys.stderr = PipeSafe(sys.stderr)
    if sys.stdout is None:
        return (f"{command}: error: standard output is closed, and the command prints "
                f"its results there; redirect it instead (e.g. > out.txt or > /dev/null)")
    if not isinstance(sys.stdout, PipeSafe):
        sys.stdout = PipeSafe(sys.stdout)
    return None
