"""A folder used by one run at a time: an advisory lock that names its holder.

:class:`FolderLock` takes an exclusive ``flock`` on ``FOLDER/.pamsim-lock`` and writes
who holds it (process id, host, start time, command); the lock file is opened without
following a link and must be a regular file. A second run on the same
folder is refused with a :class:`~pamsim.errors.ConfigError` naming the holder. The
operating system drops the lock when its process ends however it ends, so the lock
of a process that died (``kill -9``, a power cut) is taken over by the next run,
which says so. The lock is re-entrant within a process (the command line and the
API it calls may both take it).
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
from datetime import UTC, datetime
from pathlib import Path

from .checks import open_own
from .errors import ConfigError

__all__ = ["FolderLock", "LOCK_FILE"]

#: The lock file inside a locked folder.
LOCK_FILE = ".pamsim-lock"
#: Folders this process holds: [file descriptor, times taken, process id].
_HELD: dict[str, list] = {}


def _forget_in_child() -> None:
    """A forked child (a worker) closes its copies of the lock files: the lock stays the
    parent's and ends with it, not with the last of its workers."""
    for fd, *_ in _HELD.values():
        try:
            os.close(fd)
        except OSError:
            pass
    _HELD.clear()


os.register_at_fork(after_in_child=_forget_in_child)


def _holder(text: str) -> str:
    try:
        info = json.loads(text)
        return (f"pid {info['pid']} on {info['host']}, started {info['started_utc']}: "
                f"{info['command']}")
    except (ValueError, KeyError, TypeError):
        return "a process that left no description"


class FolderLock:
    """Hold ``folder`` for this run (``with FolderLock(folder, "--out"):``).

    ``what`` names the folder's option in the messages; ``notes`` receives a line when
    the lock of a dead process is taken over.
    """

    def __init__(self, folder, what: str = "the folder", notes=None) -> None:
        self.folder = Path(folder)
        self.what = what
        self.notes = notes
        self._key = str(self.folder.resolve())

    def __enter__(self) -> FolderLock:
        self._made: list[Path] = []
        held = _HELD.get(self._key)
        if held is not None:
            held[1] += 1
            return self
        self._made = []  # the folders made for the lock, innermost first
        p = self.folder.absolute()
        while not p.exists() and p != p.parent:
            self._made.append(p)
            p = p.parent
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / LOCK_FILE
        # never through a link (a planted one would truncate the file it points to)
        fd = open_own(path, os.O_RDWR | os.O_CREAT, f"{self.what}'s lock file")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            text = os.pread(fd, 4096, 0).decode(errors="replace")
            os.close(fd)
            raise ConfigError(f"{self.what} {str(self.folder)!r} is in use by another run "
                              f"({_holder(text)}); wait for it to end or use another "
                              f"folder") from None
        left = os.pread(fd, 4096, 0).decode(errors="replace").strip()
        if left and self.notes is not None:
            self.notes(f"took over the lock of {self.folder} left by a run that ended "
                       f"without releasing it ({_holder(left)})")
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
                "command": " ".join(["pamsim", *sys.argv[1:]])[:300]}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        _HELD[self._key] = [fd, 1, os.getpid()]
        return self

    def __exit__(self, *exc) -> None:
        held = _HELD.get(self._key)
        if held is None:
            return
        held[1] -= 1
        if held[1]:
            return
        fd = held[0]
        del _HELD[self._key]
        try:
            os.ftruncate(fd, 0)  # released: nothing left to take over
        finally:
            os.close(fd)  # and with it the lock
        if self._made and exc[0] is not None:
            try:  # refused before anything was written: no folder left behind
                if len(os.listdir(self.folder)) == 1:
                    (self.folder / LOCK_FILE).unlink()
                for folder in self._made:
                    folder.rmdir()
            except OSError:
                pass
