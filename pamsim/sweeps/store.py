"""``points.csv``: a study's results, one row per finished point, safe to resume.

The file is opened without following a link and must be a regular file (a link or
a fifo planted in the folder is refused, naming it). Each row is handed to the
operating system in one ``write`` of a whole line on a
file opened for appending (forced to disk at least every :data:`SYNC_INTERVAL_S` and
when the study ends: a killed process loses no row, a power cut at most the latest
second of them), so the file only ever ends on a whole row or on the part of one that
an interruption cut. Reading it back, every
line is checked (UTF-8, its number of cells, numbers where numbers belong, a known
status); a line that fails is named (file and line) and its point counts as not
run, so the next run runs it again. A point written twice (run again after a
failure) counts once, with its last row.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..checks import open_own, own_file
from ..errors import ConfigError, shown
from .runner import STATUSES

__all__ = ["PointLog", "read_points", "read_store", "parse_row", "rows_in_order", "fmt_cell",
           "POINTS_FILE"]

#: The results file of a study's folder.
POINTS_FILE = "points.csv"
_KEY = re.compile(r"[0-9a-f]{16}")


def fmt_cell(v) -> str:
    if isinstance(v, float):
        return repr(v)
    return " ".join(str(v).splitlines())  # one row, one line


_INT_COLUMNS = {"index", "sample", "cycles", "warmup_cycles", "seed", "model.d",
                "model_rejections"}
_STR_COLUMNS = {"key", "scenario", "controller", "plant", "code", "status", "error"}


def parse_row(row: Mapping[str, str]) -> dict[str, Any]:
    """A row's cells as numbers and strings; ValueError naming the column that is not."""
    out: dict[str, Any] = {}
    for k, v in row.items():
        try:
            if k in _STR_COLUMNS:
                out[k] = v
            elif k in _INT_COLUMNS:
                out[k] = int(float(v)) if v not in ("", "nan") else None
            else:
                out[k] = float(v) if v != "" else math.nan
        except (ValueError, OverflowError):
            raise ValueError(f"column {k!r} holds {shown(v)}, not a number") from None
    return out


def rows_in_order(points, stored: Mapping[str, Mapping[str, str]]
                  ) -> tuple[list[dict[str, Any]], list[int]]:
    """The stored rows of ``points`` in point order, each with its point's ``index`` (a
    repeated point's row at each of its places), and the indices of the points that
    have none."""
    rows, missing = [], []
    for p in points:
        if p.key in stored:
            rows.append({**parse_row(stored[p.key]), "index": p.index})
        else:
            missing.append(p.index)
    return rows, missing


def _check(cells: list[str], header: list[str]) -> dict[str, str]:
    if len(cells) != len(header):
        raise ValueError(f"{len(cells)} cells, expected {len(header)}")
    row = dict(zip(header, cells, strict=True))
    if "key" in row and not _KEY.fullmatch(row["key"]):
        raise ValueError(f"key {shown(row['key'])} is not a point's key")
    if row.get("status") not in STATUSES:
        raise ValueError(f"status {shown(row.get('status'))} is not one of "
                         f"{', '.join(STATUSES)}")
    parse_row(row)
    return row


def _read(path: Path) -> bytes:
    """The bytes of a points file, opened without following a link (ConfigError naming
    a link, a fifo or a folder)."""
    with os.fdopen(open_own(path, os.O_RDONLY, "the points file"), "rb") as f:
        return f.read()


def read_store(path: Path) -> tuple[list[str] | None, dict[str, dict[str, str]], list[str]]:
    """``(header, rows by key, problems)`` of a points file; a later row of a key
    replaces an earlier one, and every line that cannot be used is a problem naming
    the file and the line."""
    data = _read(path)
    lines = data.split(b"\n")
    cut = lines.pop() if lines else b""  # what follows the last newline
    if not lines:
        return None, {}, []
    try:
        header = next(csv.reader([lines[0].rstrip(b"\r").decode("utf-8")]))
    except (UnicodeDecodeError, csv.Error, StopIteration):
        return [], {}, [f"{path} line 1: not a header of pamsim sweep"]
    rows: dict[str, dict[str, str]] = {}
    problems = []
    for number, raw in enumerate(lines[1:], start=2):
        if not raw.strip():
            continue
        try:
            cells = next(csv.reader([raw.rstrip(b"\r").decode("utf-8")]))
            row = _check(cells, header)
        except UnicodeDecodeError:
            problems.append(f"{path} line {number}: not UTF-8 text (damaged)")
            continue
        except (ValueError, csv.Error, StopIteration) as exc:
            problems.append(f"{path} line {number}: {exc}")
            continue
        rows[row["key"]] = row
    if cut.strip():
        problems.append(f"{path} line {len(lines) + 1}: cut short (an interrupted run)")
    return header, rows, problems


#: Most time between two syncs of ``points.csv`` to the disk [s]: a row is written whole
#: (one ``write``) as its point ends, so a killed process loses none; a machine that
#: loses its power loses at most this much of the latest rows (their points run again).
SYNC_INTERVAL_S = 1.0


class PointLog:
    """``points.csv``: one row per finished point, each written whole as it arrives,
    synced to the disk at least every :data:`SYNC_INTERVAL_S` and when closed.

    ``done`` holds the usable rows by key; ``problems`` names the lines that are not
    (their points run again).
    """

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        self.done: dict[str, dict[str, str]] = {}
        self.problems: list[str] = []
        header = None
        if own_file(self.path, "the points file").exists() and self.path.stat().st_size:
            header, self.done, self.problems = read_store(self.path)
            if header is not None and header != self.columns:
                raise ConfigError(
                    f"{self.path} was written by a different study (its columns are "
                    f"{shown(header, 300)}, this study's are {shown(self.columns, 300)}); "
                    f"use another --out")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._synced = time.monotonic()
        self._fd = open_own(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND,
                            "the points file")
        try:
            if header is None:
                self._write(self._line(self.columns))
            elif not _read(self.path).endswith(b"\n"):
                self._write(b"\r\n")  # end the cut line: the next row starts afresh
        except BaseException:
            os.close(self._fd)
            raise

    @staticmethod
    def _line(cells) -> bytes:
        buf = io.StringIO()
        csv.writer(buf).writerow(cells)
        return buf.getvalue().encode()

    def _write(self, data: bytes, sync: bool = True) -> None:
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(self._fd, view):]
            if sync or time.monotonic() - self._synced >= SYNC_INTERVAL_S:
                self._sync()
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None

    def _sync(self) -> None:
        os.fsync(self._fd)
        self._synced = time.monotonic()

    def append(self, row: Mapping[str, Any]) -> None:
        self._write(self._line([fmt_cell(row.get(c, "")) for c in self.columns]), sync=False)

    def close(self) -> None:
        if self._fd is not None:
            try:
                self._sync()
            except OSError as exc:
                raise OSError(exc.errno, exc.strerror, str(self.path)) from None
            finally:
                os.close(self._fd)
                self._fd = None


def read_points(path, problems: list[str] | None = None) -> list[dict[str, Any]]:
    """The usable rows of a ``points.csv``, numbers parsed, one per point (its last);
    the lines that cannot be used are added to ``problems`` when given."""
    header, rows, found = read_store(Path(path))
    if header is None or header == []:
        raise ValueError(f"{path} has no header of pamsim sweep")
    if problems is not None:
        problems.extend(found)
    return [parse_row(r) for r in rows.values()]
