"""Recorded identification experiments from files: CSV, and LabVIEW TDMS."""

from __future__ import annotations

import csv
import inspect
from array import array
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from nptdms import TdmsFile

from ..errors import DataError, shown
from .plausible import check_sample_time

__all__ = ["load_csv", "load_tdms", "read_record", "record_options", "option_default",
           "RECORD_OPTIONS", "RECORD_SUFFIXES", "MAX_RECORD_ROWS"]

#: Most rows (samples) a record may have: the fit takes about 150 us a row, so a million
#: rows are a few minutes (with a progress bar); that is 83 minutes at the paper's 5 ms,
#: where an identification experiment lasts tens of seconds. Reading keeps 8 bytes a
#: cell of the columns used (a CSV is read one row at a time, whatever else it holds).
MAX_RECORD_ROWS = 1_000_000

#: Relative spread of the time steps accepted as uniform sampling.
_TS_RTOL = 0.01
#: The first four bytes of every TDMS file (its lead-in's tag).
TDMS_TAG = b"TDSm"
#: The record formats, by file name suffix.
RECORD_SUFFIXES = (".csv", ".tdms")
#: Every option naming a record's columns (CSV) or channels (TDMS): keyword -> (the
#: format whose reader takes it, None for both; what it names). The readers' keywords,
#: ``identify_data``'s, ``load_record``'s and the command line's ``--t-col`` ... ``--ts``
#: are these (the defaults are the readers').
RECORD_OPTIONS = {
    "t_col": (".csv", "time column [s]"),
    "u_col": (".csv", "input column [MPa]"),
    "y_col": (".csv", "angle column [deg]"),
    "group": (".tdms", "group name (needed if the file has several)"),
    "u_channel": (".tdms", "input channel [MPa]"),
    "y_channel": (".tdms", "angle channel [deg]"),
    "t_channel": (".tdms", "time channel [s] (without one: wf_increment)"),
    "ts": (None, "sample time [s], overriding the time column or channel"),
}


def _ts_from_time(t: np.ndarray, what: str) -> float:
    if t.size < 2:
        raise DataError(f"{what} needs at least 2 samples to give a sample time, got {t.size}")
    if not np.all(np.isfinite(t)):
        raise DataError(f"{what} has non-finite values")
    dt = np.diff(t)
    ts = float(np.median(dt))
    if not ts > 0:
        raise DataError(f"{what} must increase, got a median step of {ts!r} s")
    if np.any(np.abs(dt - ts) > _TS_RTOL * ts):
        raise DataError(f"{what} is not uniformly sampled: steps from {dt.min():.6g} to "
                        f"{dt.max():.6g} s around {ts:.6g} s (tolerance {_TS_RTOL:.0%})")
    return ts


def _distinct(path: Path, names: dict[str, str]) -> None:
    """DataError if two of the options name the same column or channel."""
    seen: dict[str, str] = {}
    for option, name in names.items():
        if name in seen:
            raise DataError(f"{str(path)!r}: {seen[name]} and {option} both name {name!r}; "
                            f"input, angle and time must be different columns")
        seen[name] = option


def _line_ends(raw: bytes, end: int) -> int:
    """Line ends (``\\n``, ``\\r\\n`` or a lone ``\\r``) in ``raw[:end]``."""
    return (raw.count(b"\n", 0, end) + raw.count(b"\r", 0, end)
            - raw.count(b"\r\n", 0, end))


def _not_utf8(path: Path, exc: UnicodeDecodeError) -> DataError:
    """The DataError naming the line and field of the first byte that is not UTF-8."""
    with path.open("rb") as f:
        raw = f.read()
    try:
        raw.decode("utf-8-sig")
    except UnicodeDecodeError as first:
        exc = first
    else:  # pragma: no cover - the stream said otherwise
        raise DataError(f"{str(path)!r} is not UTF-8 text; save the file as UTF-8 CSV")
    line_start = max(raw.rfind(b"\n", 0, exc.start), raw.rfind(b"\r", 0, exc.start)) + 1
    line = _line_ends(raw, exc.start) + 1
    field = raw.count(b",", line_start, exc.start) + 1
    first_line = raw.replace(b"\r", b"\n").split(b"\n", 1)[0]
    header = first_line.decode("utf-8-sig", "replace").split(",")
    column = f" (column {header[field - 1].strip()!r})" if field <= len(header) else ""
    return DataError(f"{str(path)!r} line {line}, field {field}{column}: byte "
                     f"{raw[exc.start:exc.start + 1]!r} is not UTF-8 text; save the file "
                     f"as UTF-8 CSV")


def _check_rows(n: int, path: Path) -> None:
    if n > MAX_RECORD_ROWS:
        raise DataError(f"{str(path)!r} has {n:,} rows; a record may have at most "
                        f"{MAX_RECORD_ROWS:,} (the fit takes about 150 us a row: "
                        f"{MAX_RECORD_ROWS:,} rows are about {MAX_RECORD_ROWS * 150e-6 / 60:.1f} "
                        f"minutes); cut it into experiments")


def _count_lines(path: Path) -> int:
    """Lines of ``path`` whatever their ends (``\\n``, ``\\r\\n``, a lone ``\\r``),
    counted in one pass of 1 MB reads."""
    n, last = 0, b""
    with path.open("rb") as f:
        while chunk := f.read(1 << 20):
            n += chunk.count(b"\n") + chunk.count(b"\r") - chunk.count(b"\r\n")
            if last == b"\r" and chunk[:1] == b"\n":  # a CRLF cut between two reads
                n -= 1
            last = chunk[-1:]
    return n + (1 if last not in (b"", b"\n", b"\r") else 0)


def _rows(path: Path):
    """``(first line, last line, cells)`` of each row of the CSV that is not a comment,
    read as a stream (one row in memory at a time). DataError naming the line: a cell
    over the parser's limit, a quote that is not closed (at the line it opened)."""
    with path.open("r", encoding="utf-8-sig", newline="") as f:
        reader = csv.reader(f)
        start = 1
        try:
            for cells in reader:
                end = reader.line_num
                if cells and not cells[0].lstrip().startswith("#"):
                    yield start, end, cells
                start = end + 1
        except UnicodeDecodeError as exc:
            raise _not_utf8(path, exc) from None
        except csv.Error as exc:
            limit = csv.field_size_limit()
            if "field larger than field limit" in str(exc):
                raise DataError(f"{str(path)!r} line {start}: a cell is longer than "
                                f"{limit:,} characters, the most a cell of a record may "
                                f"hold (is it a CSV of numbers?)") from None
            raise DataError(f"{str(path)!r} line {start}: {exc} (a quote opened there is "
                            f"not closed?)") from None


def _quoted_across(path: Path, start: int, end: int, name: str, cell: str) -> DataError:
    """The DataError for a cell that is not a number, at the line its row began; a row
    that runs over several lines has an open quote there."""
    if end > start:
        return DataError(f"{str(path)!r} line {start}, column {name!r}: a quote opened "
                         f"there is closed only on line {end} (a quote that is not "
                         f"closed?); the cell is not a number: {shown(cell, 40)}")
    return DataError(f"{str(path)!r} line {start}, column {name!r}: not a number: "
                     f"{cell!r}")


def load_csv(path, *, t_col: str = "t", u_col: str = "u", y_col: str = "y",
             ts: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Read ``u`` [MPa], ``y`` [deg] and the sample time [s] from a CSV file with a header.

    Columns other than the three named ones are ignored (never kept: the file is read as
    a stream, one row at a time, and only the named columns are stored); lines starting
    with ``#`` are comments. The sample time is ``ts`` if given (then the time column is
    optional), else the step of the time column, which must be uniform to 1 %.
    """
    path = Path(path)
    try:
        _check_rows(_count_lines(path) - 1, path)  # counted before anything is parsed
        rows = _rows(path)
        first = next(rows, None)
        if first is None:
            raise DataError(f"{str(path)!r} has no header line")
        header = [h.strip() for h in first[2]]
        wanted = {"u": u_col, "y": y_col}
        if ts is None:
            wanted["t"] = t_col
        _distinct(path, {f"--{k}-col": v for k, v in wanted.items()})
        missing = [c for c in wanted.values() if c not in header]
        if missing:
            raise DataError(f"{str(path)!r} has no column(s) {missing}; it has {header}")
        cols = _columns(path, rows, {key: (name, header.index(name))
                                     for key, name in wanted.items()})
    except OSError as exc:
        raise DataError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    sample = float(ts) if ts is not None else _ts_from_time(cols["t"], f"column {t_col!r}")
    what = "--ts" if ts is not None else f"column {t_col!r}"
    return cols["u"], cols["y"], check_sample_time(sample, f"{str(path)!r}, {what}")


def _columns(path: Path, rows, wanted: dict[str, tuple[str, int]]) -> dict[str, np.ndarray]:
    """The named columns of the remaining ``rows`` as numbers (8 bytes a cell kept)."""
    values = {key: array("d") for key in wanted}
    for start, end, cells in rows:
        for key, (name, j) in wanted.items():
            cell = cells[j].strip() if j < len(cells) else ""
            try:
                values[key].append(float(cell))
            except ValueError:
                raise _quoted_across(path, start, end, name, cell) from None
    return {key: np.frombuffer(v, dtype=float).copy() if len(v) else np.empty(0)
            for key, v in values.items()}


def _read_tdms(path: Path):
    """The TDMS file, or DataError if it is not one or cannot be read."""
    try:
        with path.open("rb") as f:
            lead = f.read(4)
    except OSError as exc:
        raise DataError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    if lead != TDMS_TAG:
        raise DataError(f"{str(path)!r} is not a TDMS file: it starts with {lead!r}, a TDMS "
                        f"file with {TDMS_TAG!r} (a CSV needs the name .csv)")
    try:
        return TdmsFile.read(str(path))
    except (OSError, ValueError, KeyError, IndexError, EOFError) as exc:
        raise DataError(f"cannot read {str(path)!r} as TDMS (damaged or truncated?): "
                        f"{type(exc).__name__}: {exc}") from None


def _tdms_group(tdms, path: Path, group: str | None):
    """The group named ``group``, or the only one when ``group`` is None."""
    groups = [g.name for g in tdms.groups()]
    if not groups:
        raise DataError(f"{str(path)!r} holds no data (no TDMS group): empty or truncated?")
    if group is None:
        if len(groups) != 1:
            raise DataError(f"{str(path)!r} has {len(groups)} groups {groups}; choose one "
                            f"with --group")
        group = groups[0]
    if group not in groups:
        raise DataError(f"{str(path)!r} has no group {group!r}; it has {groups}")
    return tdms[group]


def _tdms_channel(grp, path: Path, name: str):
    names = [c.name for c in grp.channels()]
    if name not in names:
        raise DataError(f"group {grp.name!r} of {str(path)!r} has no channel {name!r}; it "
                        f"has {names}")
    return grp[name]


def _tdms_numbers(ch, grp, path: Path) -> np.ndarray:
    """The channel's samples as floats; DataError naming the channel when they are not
    numbers (strings, timestamps)."""
    data = np.asarray(ch[:])
    if data.dtype.kind not in "biuf":
        raise DataError(f"channel {ch.name!r} of group {grp.name!r} of {str(path)!r} holds "
                        f"{data.dtype.name if data.dtype.kind != 'O' else 'strings'}, not "
                        f"numbers; name a channel of numbers")
    return data.astype(float)


def _tdms_sample_time(grp, path: Path, u_ch, y_ch, t_channel: str | None,
                      ts: float | None) -> float:
    """``ts``; else the step of ``t_channel``; else the channels' ``wf_increment`` [s]."""
    if ts is not None:
        sample, what = float(ts), "--ts"
    elif t_channel is not None:
        sample = _ts_from_time(_tdms_numbers(_tdms_channel(grp, path, t_channel), grp, path),
                               f"channel {t_channel!r}")
        what = f"channel {t_channel!r}"
    else:
        inc = u_ch.properties.get("wf_increment", y_ch.properties.get("wf_increment"))
        if inc is None:
            raise DataError(f"no sample time in {str(path)!r}: channels {u_ch.name!r} and "
                            f"{y_ch.name!r} have no wf_increment; give --t-channel or --ts")
        sample, what = float(inc), "wf_increment"
    return check_sample_time(sample, f"{str(path)!r}, {what}")


def load_tdms(path, *, group: str | None = None, u_channel: str = "u", y_channel: str = "y",
              t_channel: str | None = None, ts: float | None = None
              ) -> tuple[np.ndarray, np.ndarray, float]:
    """Read ``u`` [MPa], ``y`` [deg] and the sample time [s] from a LabVIEW TDMS file.

    ``group`` may be omitted when the file has one group. The sample time is, in order:
    ``ts``; the step of ``t_channel``; the ``wf_increment`` property of the ``u`` channel
    (LabVIEW waveforms), else of the ``y`` channel.
    """
    path = Path(path)
    _distinct(path, {"--u-channel": u_channel, "--y-channel": y_channel,
                     **({"--t-channel": t_channel} if t_channel is not None else {})})
    grp = _tdms_group(_read_tdms(path), path, group)
    u_ch, y_ch = _tdms_channel(grp, path, u_channel), _tdms_channel(grp, path, y_channel)
    _check_rows(max(len(u_ch), len(y_ch)), path)
    u, y = _tdms_numbers(u_ch, grp, path), _tdms_numbers(y_ch, grp, path)
    if u.size != y.size:
        raise DataError(f"{str(path)!r}: channel {u_channel!r} has {u.size} samples and "
                        f"{y_channel!r} {y.size}: a record has both at every sample "
                        f"(truncated file?)")
    return u, y, _tdms_sample_time(grp, path, u_ch, y_ch, t_channel, ts)


def record_options(suffix: str, options: Mapping) -> dict:
    """The ``options`` the reader of ``suffix`` (``".csv"``, ``".tdms"``) takes.

    Parameters
    ----------
    suffix : str
        The record's format.
    options : mapping
        Options of :data:`RECORD_OPTIONS` (those of the other format are left out).

    Returns
    -------
    dict
        The keywords for :func:`load_csv` or :func:`load_tdms`; a TypeError names an
        option that is not in :data:`RECORD_OPTIONS`.
    """
    unknown = sorted(set(options) - set(RECORD_OPTIONS))
    if unknown:
        raise TypeError(f"unknown record option(s) {', '.join(unknown)}; expected some of "
                        f"{', '.join(RECORD_OPTIONS)}")
    return {k: v for k, v in options.items() if RECORD_OPTIONS[k][0] in (suffix, None)}


def option_default(name: str):
    """The default of a record option: its reader's (``"t"`` for ``t_col``...)."""
    reader = load_tdms if RECORD_OPTIONS[name][0] == ".tdms" else load_csv
    return inspect.signature(reader).parameters[name].default


def read_record(path, **options) -> tuple[np.ndarray, np.ndarray, float]:
    """``u`` [MPa], ``y`` [deg] and the sample time [s] of a ``.csv`` or ``.tdms`` record.

    Parameters
    ----------
    path : path-like
        The record; its suffix says the format.
    **options
        Column or channel names of :data:`RECORD_OPTIONS` (those of the other format
        are left out; an unknown one is a TypeError naming it).

    Returns
    -------
    tuple of (numpy.ndarray, numpy.ndarray, float)
        The input [MPa], the angle [deg] and the sample time [s].
    """
    path = Path(path)
    suffix = path.suffix.lower()
    kwargs = record_options(suffix, options)
    if suffix == ".csv":
        return load_csv(path, **kwargs)
    if suffix == ".tdms":
        return load_tdms(path, **kwargs)
    raise DataError(f"unknown data format {suffix!r} of {str(path)!r}; expected "
                    f"{' or '.join(RECORD_SUFFIXES)}")
