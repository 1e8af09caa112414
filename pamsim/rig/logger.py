"""Crash-safe CSV logging of every control period, and reading such logs back.

The header is written and flushed when the file is opened. Rows are collected in
memory and handed to the OS in one ``os.write`` of whole lines at least every
``flush_interval_s`` (and on close), so after ``kill -9`` the file ends on a whole
line and at most that interval of samples is lost; with ``fsync=True`` each flush is
also forced to disk (survives a power cut, costs a few ms). :func:`load_log` drops a
trailing partial line anyway, in case the file was copied while being written.

Columns (units: s, deg, MPa): ``t, ref, y, u, p_a, p_p, flags`` first, which is what
``pamsim identify --data`` reads (``t, u, y``), then ``u_applied, e_k, s_k, p_hat,
late_ms`` and any extra signals. ``u`` is the controller's output; ``p_a, p_p`` are
the pressures actually commanded, after the eq. 3 split and the safety layer, and
``u_applied = (p_p - p_a) / 2`` is the differential pressure they amount to (fit
models to that one, ``--u-col u_applied``, when limits were active). ``flags`` is
the bit set of :mod:`pamsim.rig.safety`; ``late_ms`` how late the period ended.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, DataError
from ..loop import RunRecord
from ..outputs import replacing

__all__ = ["CsvLogger", "load_log", "LOG_COLUMNS", "RECORD_NAMES", "meta_path"]

#: Columns every rig log starts with, in this order.
LOG_COLUMNS = ("t", "ref", "y", "u", "p_a", "p_p", "flags", "u_applied", "e_k", "s_k", "p_hat",
               "late_ms")

#: Log column -> :class:`~pamsim.loop.RunRecord` column.
RECORD_NAMES = {"t": "t_s", "ref": "ref_deg", "y": "y_deg", "u": "u_mpa",
                "p_a": "p_a_cmd_mpa", "p_p": "p_p_cmd_mpa", "e_k": "e_k_deg",
                "s_k": "s_k_deg", "p_hat": "p_hat_deg"}


def meta_path(path) -> Path:
    """The JSON file beside a log that holds its metadata (``run.csv.json``)."""
    path = Path(path)
    return path.with_name(path.name + ".json")


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    x = float(value)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.10g}"


def _finite(value):
    """``value`` with every float that is not finite, at any depth, made None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


class CsvLogger:
    """Append rows to a CSV file, flushing whole lines at least every ``flush_interval_s``.

    Parameters
    ----------
    path : path-like
        The log; replaced if it exists, unless ``replace`` is False (then an existing
        file is a ConfigError, and the log is never created twice at once).
    extra_columns : iterable of str
        Columns after :data:`LOG_COLUMNS` (missing values are written as ``nan``).
    flush_interval_s : float
        Longest time rows stay in memory [s].
    fsync : bool
        Also ``os.fsync`` at each flush.
    meta : mapping, optional
        Written to :func:`meta_path` now; :meth:`close` adds to it.
    """

    def __init__(self, path, extra_columns: Iterable[str] = (), flush_interval_s: float = 0.25,
                 fsync: bool = False, meta: Mapping[str, Any] | None = None,
                 clock=time.monotonic, replace: bool = True) -> None:
        if not 0 < flush_interval_s <= 1.0:
            raise ConfigError(f"flush_interval_s must be in (0, 1] s, got {flush_interval_s!r}")
        self.path = Path(path)
        self.columns = tuple(LOG_COLUMNS) + tuple(c for c in extra_columns
                                                  if c not in LOG_COLUMNS)
        self.flush_interval_s = float(flush_interval_s)
        self.fsync = bool(fsync)
        self._clock = clock
        self._pending: list[str] = []
        self.rows = 0
        self.meta: dict[str, Any] = dict(meta or {})
        #: the first write that failed (its footer says so), or None
        self.write_error: OSError | None = None
        self._written = 0  # rows in the file (the header not counted)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        flags = os.O_WRONLY | os.O_CREAT | os.O_APPEND | (os.O_TRUNC if replace else os.O_EXCL)
        try:
            self._fd = os.open(self.path, flags, 0o644)
        except FileExistsError:
            raise ConfigError(f"log {str(self.path)!r} exists (the log of an earlier run); "
                              f"give another file name") from None
        self._write_all((",".join(self.columns) + "\n").encode())
        self._last_flush = self._clock()
        self._write_meta()

    def _write_all(self, data: bytes) -> int:
        """Write ``data``, whole lines, and return the lines written; on a failure (a
        full disk takes part of a write) cut the file back to its last whole line and
        raise naming the file: no row is left cut mid-number."""
        start, done = None, 0
        try:
            start = os.fstat(self._fd).st_size
            while done < len(data):
                done += os.write(self._fd, data[done:])
            if self.fsync:
                os.fsync(self._fd)
        except OSError as exc:  # a full disk: say which file
            keep = data.rfind(b"\n", 0, done) + 1
            if start is not None:
                try:
                    os.ftruncate(self._fd, start + keep)
                except OSError:
                    pass
            self._written += data.count(b"\n", 0, keep)
            error = OSError(exc.errno, exc.strerror, str(self.path))
            if self.write_error is None:
                self.write_error = error
            raise error from None
        return data.count(b"\n")

    def _write_meta(self) -> None:
        # valid JSON: a number that is not finite (a mean of no periods) is null
        text = json.dumps(_finite(self.meta), indent=1, sort_keys=True, default=str,
                          allow_nan=False)
        with replacing(meta_path(self.path)) as tmp:
            tmp.write_text(text)

    def append(self, row: Mapping[str, Any]) -> None:
        """Add one row (a mapping from column name to value)."""
        if self._fd is None:
            raise ValueError(f"log {str(self.path)!r} is closed")
        self._pending.append(",".join(_fmt(row.get(c, math.nan)) for c in self.columns) + "\n")
        self.rows += 1
        if self._clock() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def flush(self) -> None:
        """Hand every pending row to the OS in one write of whole lines."""
        if self._pending and self._fd is not None:
            data = "".join(self._pending).encode()
            self._pending.clear()
            self._written += self._write_all(data)
        self._last_flush = self._clock()

    def close(self, footer: Mapping[str, Any] | None = None) -> None:
        """Flush, close, and add ``footer`` (how the run ended, its timing...) to the
        metadata file (also when the last flush fails, a full disk: the footer says so,
        then the error is raised)."""
        if self._fd is None:
            return
        error = None
        try:
            self.flush()
        except OSError as exc:
            error = exc
        finally:
            os.close(self._fd)
            self._fd = None
        self.meta.update(footer or {})
        self.meta["rows"] = self._written
        failed = self.write_error
        if failed is not None:
            self.meta["write_error"] = f"{failed.strerror or failed} ({failed.filename})"
        self._write_meta()
        if error is not None:
            raise error

    def __enter__(self) -> CsvLogger:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def load_log(path) -> RunRecord:
    """Read a rig log into a :class:`~pamsim.loop.RunRecord`.

    Columns are renamed to the record's (``t`` -> ``t_s``, ``y`` -> ``y_deg``...; see
    :data:`RECORD_NAMES`), others are kept by name. A trailing partial line (a log
    copied while it was being written) is dropped. ``meta`` holds the metadata file
    when there is one; ``ts`` falls back to the median spacing of ``t``.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise DataError(f"rig log {str(path)!r} does not exist") from None
    lines = text.split("\n")
    if text.endswith("\n"):
        lines = lines[:-1]
    elif lines:
        lines = lines[:-1]  # the last line was cut short
    if not lines or not lines[0].strip():
        raise DataError(f"rig log {str(path)!r} has no header")
    header = [h.strip() for h in lines[0].split(",")]
    missing = [c for c in ("t", "u", "y") if c not in header]
    if missing:
        raise DataError(f"rig log {str(path)!r} lacks columns {missing}; header is {header}")
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        parts = line.split(",")
        if len(parts) != len(header):
            raise DataError(f"rig log {str(path)!r} line {number}: {len(parts)} fields, "
                            f"expected {len(header)}")
        try:
            rows.append([float(x) for x in parts])
        except ValueError as exc:
            raise DataError(f"rig log {str(path)!r} line {number}: {exc}") from None
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    columns: dict[str, np.ndarray] = {}
    for i, name in enumerate(header):  # the log's own columns first ...
        if name in RECORD_NAMES:
            columns[RECORD_NAMES[name]] = data[:, i].copy()
    for i, name in enumerate(header):  # ... then extras, which never replace them
        if name not in RECORD_NAMES:
            columns.setdefault(name if name not in columns else f"extra_{name}",
                               data[:, i].copy())
    meta: dict[str, Any] = {}
    mp = meta_path(path)
    if mp.exists():
        try:
            meta.update(json.loads(mp.read_text()))
        except json.JSONDecodeError:
            meta["meta_error"] = f"{mp.name} is not valid JSON"
    if "ts" not in meta:
        t = columns["t_s"]
        if t.size < 2:
            raise DataError(f"rig log {str(path)!r} has {t.size} rows; cannot infer ts")
        meta["ts"] = float(np.median(np.diff(t)))
    meta.setdefault("source", str(path))
    for name in ("ref_deg", "p_a_cmd_mpa", "p_p_cmd_mpa", "e_k_deg", "s_k_deg", "p_hat_deg"):
        columns.setdefault(name, np.full(data.shape[0], math.nan))
    return RunRecord(columns, meta)
