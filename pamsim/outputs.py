"""Output files written whole or not at all, and the runs they hold marked partial.

:func:`replacing` writes a file through a temporary one beside it, renamed over the
target only once it is complete: a full disk or a file-size limit leaves the old
file (or none), never a cut one, and no ``.tmp`` behind; the error names the file.

A run that fails or is stopped after it started still writes what it did
(:func:`pamsim.loop.partial_record`); each output file of such a run gets a sidecar
``FILE.partial.json`` saying that it is partial and why (:func:`mark`), and a later
complete run over the same path removes the stale sidecar.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import stat
from collections.abc import Iterator
from pathlib import Path

__all__ = ["replacing", "mark", "sidecar_path", "SIDECAR_SUFFIX"]

#: What a partial output's sidecar adds to its name.
SIDECAR_SUFFIX = ".partial.json"


def _regular_or_missing(path: Path) -> bool:
    try:
        return stat.S_ISREG(path.stat().st_mode)
    except FileNotFoundError:
        return True
    except OSError:
        return False


def _regular_or_missing_here(path: Path) -> bool:
    """Like :func:`_regular_or_missing`, without following a link."""
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except FileNotFoundError:
        return True
    except OSError:
        return False


@contextlib.contextmanager
def replacing(path) -> Iterator[Path]:
    """``with replacing(path) as tmp:`` write ``tmp``; it becomes ``path`` when the block
    ends without an exception, and is removed when it does not. The temporary name
    keeps the file's ending (matplotlib reads the format from it). An OSError names
    ``path``. A target that is not a regular file (``/dev/stdout``, a fifo) is written
    directly."""
    path = Path(path)
    if not _regular_or_missing(path):
        yield path
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem[:100]}.{os.getpid()}.tmp{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if exc.filename in (None, str(tmp), tmp):
            raise OSError(exc.errno, exc.strerror, str(path)) from None
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def sidecar_path(path) -> Path:
    """``run.csv`` -> ``run.csv.partial.json``."""
    path = Path(path)
    return path.with_name(path.name + SIDECAR_SUFFIX)


def mark(path, reason: str | None, record=None) -> None:
    """Say beside ``path`` that it holds a partial run and why (``reason``), or, when
    ``reason`` is None, that it is complete (a stale sidecar is removed)."""
    side = sidecar_path(path)
    if reason is None:
        side.unlink(missing_ok=True)
        return
    if not _regular_or_missing_here(side):  # a link or a fifo planted where it goes
        raise OSError(errno.EEXIST, "not a regular file, left as it is (the partial "
                      "sidecar)", str(side))
    doc = {"partial": True, "reason": reason, "file": Path(path).name}
    if record is not None:
        doc.update(periods=len(record), planned_periods=record.meta.get("n_steps"),
                   ts_s=record.meta.get("ts"),
                   ended_at_s=len(record) * float(record.meta.get("ts", 0.0)))
    with replacing(side) as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n")
