"""Checks at the boundary: paths a command will write or read, numbers, run lengths.

A command calls these before it starts working, so that a run is never lost to a
path it cannot write at the end, and a value that cannot be run is refused with a
message naming it. Every check raises :class:`~pamsim.errors.ConfigError`.
The probes leave nothing behind: they create no folder, and the one file each
writes to test a folder is removed at once.
"""

from __future__ import annotations

import errno
import math
import os
import stat
import tempfile
import tomllib
from pathlib import Path

from controllers import PAPER_TS

from .errors import ConfigError
from .outputs import sidecar_path

__all__ = ["output_file", "output_dir", "input_file", "read_toml", "check_run_length",
           "check_workers", "cores", "check_name", "check_timeout", "check_mplbackend",
           "MAX_TIMEOUT_S", "own_file", "open_own",
           "IMAGE_SUFFIXES", "MAX_RUN_STEPS", "MAX_RUN_S", "MAX_WORKERS_PER_CORE",
           "MAX_TOML_BYTES"]

#: File name endings matplotlib writes as images; a figure path must end in one.
IMAGE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")
#: Longest run [s] of simulated or rig time: an hour, 720 cycles of the slowest
#: scenario (the 0.2 Hz sine), far beyond the paper's 10 cycles.
MAX_RUN_S = 3600.0
#: Most control periods in one run: an hour at the paper's 5 ms. A run's record
#: keeps every period in memory (a few hundred bytes each).
MAX_RUN_STEPS = int(round(MAX_RUN_S / PAPER_TS))
#: Most worker processes a command starts per core of the machine: each is a process
#: of its own with a plant in memory (about 150 MB with MuJoCo), and the runs are
#: bound by the processor, so more than a few per core only add load.
MAX_WORKERS_PER_CORE = 4
#: Largest TOML file (a rig configuration, a study spec, plant parameters) read
#: [bytes]: written by hand or by pamsim, they are a few kB; a larger one is not one
#: of them, and parsing it would take the memory of its every value.
MAX_TOML_BYTES = 1_000_000
#: Longest time limit a command takes [s] (``--step-timeout``, a sweep's ``--timeout``):
#: a day. A run lasts at most :data:`MAX_RUN_S`; a step or a point that takes a day has
#: hung, and the operating system's clocks take no limit beyond about 9e9 s at all.
MAX_TIMEOUT_S = 86_400.0


def _where(what: str, path) -> str:
    return f"{what} {str(path)!r}"


def _limit(folder: Path, name: str, default: int) -> int:
    try:
        return int(os.pathconf(folder, name))
    except (OSError, ValueError):
        return default


def _exists(p: Path) -> bool:
    try:
        return p.exists()
    except OSError:  # a name too long for the file system
        return False


def check_name(path, what: str) -> Path:
    """ConfigError if a part of ``path`` is longer than its file system allows (255
    bytes on most) or the whole of it longer than the system's path limit."""
    path = Path(path)
    p = path.absolute()
    while not _exists(p) and p != p.parent:
        p = p.parent
    folder = p if p.is_dir() else p.parent
    name_max = _limit(folder, "PC_NAME_MAX", 255)
    for part in path.parts:
        if len(os.fsencode(part)) > name_max:
            raise ConfigError(f"{what}: the name {part[:40]!r}... is {len(part)} characters "
                              f"long; the file system of {str(folder)!r} allows "
                              f"{name_max}")
    path_max = _limit(folder, "PC_PATH_MAX", 4096)
    if len(os.fsencode(str(path.absolute()))) >= path_max:
        raise ConfigError(f"{what}: the path is {len(str(path.absolute()))} characters "
                          f"long; this system allows {path_max - 1}")
    return path


def _probe_dir(folder: Path, what: str, shown) -> None:
    """Check that ``folder`` is, or can be made, a folder to write in.

    The nearest folder that exists is probed with a temporary file, removed again:
    nothing is created for good, and two commands probing the same path at once
    cannot trip over each other's probes.
    """
    p = folder
    while not p.exists() and p != p.parent:
        p = p.parent
    if not p.is_dir():
        raise ConfigError(f"{_where(what, shown)}: {str(p)!r} is a file, not a folder")
    try:
        fd, tmp = tempfile.mkstemp(dir=p, prefix=".pamsim-write-test-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        verb = "write in" if p == folder else f"create {str(folder)!r} in"
        raise ConfigError(f"{_where(what, shown)}: cannot {verb} {str(p)!r}: "
                          f"{exc.strerror or exc}") from None


def output_file(path, what: str, *, suffixes: tuple[str, ...] | None = None,
                regular: bool = False) -> Path:
    """Check that ``path`` can be written as a file; returns it as a Path.

    Refused: an existing folder, a name without one of ``suffixes`` (when given),
    a parent that is a file or cannot be created or written, an existing file that
    cannot be opened for writing, a fifo nothing reads (writing it would block), and
    with ``regular`` anything but a regular file (a document pamsim rewrites);
    the sidecar pamsim may write beside it (``FILE.partial.json``) must be a regular
    file or missing. Nothing is created: the writer makes a missing parent folder when
    it writes.

    >>> output_file("out/fig.png", "--plot", suffixes=IMAGE_SUFFIXES).name
    'fig.png'
    """
    path = check_name(path, what)
    if path.is_dir():
        raise ConfigError(f"{_where(what, path)} is a folder; give a file name, e.g. "
                          f"{str(path / ('run' + (suffixes[0] if suffixes else '.out')))!r}")
    if suffixes and path.suffix.lower() not in suffixes:
        raise ConfigError(f"{_where(what, path)}: expected a file name ending in "
                          f"{' or '.join(suffixes)}")
    if suffixes is IMAGE_SUFFIXES:  # a figure: matplotlib must import
        check_mplbackend(what)
    _probe_dir(path.parent, what, path)
    own_file(sidecar_path(path), f"{what}'s partial sidecar")
    if path.exists():
        kind = path.stat().st_mode
        if regular and not stat.S_ISREG(kind):
            raise ConfigError(f"{_where(what, path)} is {_kind(kind)}, not a regular file")
        try:  # without blocking: a fifo nothing reads is refused, not waited on
            os.close(os.open(path, os.O_WRONLY | os.O_APPEND | os.O_NONBLOCK))
        except OSError as exc:
            why = ("a named pipe (fifo) that nothing reads" if exc.errno == errno.ENXIO
                   else f"cannot be written: {exc.strerror or exc}")
            raise ConfigError(f"{_where(what, path)}: {why}") from None
    return path


def output_dir(path, what: str) -> Path:
    """Check that ``path`` is, or can be made, a folder that can be written in."""
    path = check_name(path, what)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{_where(what, path)} is a file; expected a folder")
    _probe_dir(path, what, path)
    return path


_KINDS = ((stat.S_ISFIFO, "a named pipe (fifo)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def input_file(path, what: str, *, writable: bool = False,
               max_bytes: int | None = None) -> Path:
    """Check that ``path`` is a regular file that can be read (and written, if asked),
    of at most ``max_bytes`` when given. A fifo or a device is refused before it is
    opened (reading one would block, or never end)."""
    path = check_name(path, what)
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise ConfigError(f"{_where(what, path)} does not exist") from None
    except OSError as exc:
        if exc.errno == errno.ENOTDIR:
            raise ConfigError(f"{_where(what, path)} does not exist (a part of it is a "
                              f"file)") from None
        raise ConfigError(f"{_where(what, path)} cannot be read: "
                          f"{exc.strerror or exc}") from None
    if stat.S_ISDIR(mode):
        raise ConfigError(f"{_where(what, path)} is a folder; expected a file")
    for test, kind in _KINDS:
        if test(mode):
            raise ConfigError(f"{_where(what, path)} is {kind}, not a regular file")
    size = path.stat().st_size
    if max_bytes is not None and size > max_bytes:
        raise ConfigError(f"{_where(what, path)} is {size:,} bytes; a file of this kind "
                          f"is at most {max_bytes:,} bytes")
    try:
        with path.open("r+b" if writable else "rb"):
            pass
    except OSError as exc:
        verb = "written" if writable else "read"
        raise ConfigError(f"{_where(what, path)} cannot be {verb}: "
                          f"{exc.strerror or exc}") from None
    return path


def _kind(mode: int) -> str:
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    if stat.S_ISDIR(mode):
        return "a folder"
    return next((kind for test, kind in _KINDS if test(mode)), "not a regular file")


def _not_own(path, what: str, kind: str) -> ConfigError:
    return ConfigError(f"{what} {str(path)!r} is {kind}, not a regular file: pamsim reads "
                       f"and writes the files it names in its folders itself, and follows "
                       f"no link and opens no pipe there; remove it")


def own_file(path, what: str) -> Path:
    """``path``, a file pamsim names itself inside a folder (a lock, a store, a summary,
    a sidecar), if it is a regular file or is missing; a ConfigError naming it if it is
    a symbolic link, a folder, a fifo, a device or a socket (a link would write
    elsewhere, a fifo would block)."""
    path = Path(path)
    try:
        mode = os.lstat(path).st_mode
    except OSError:  # missing (or its folder is): the writer makes it
        return path
    if not stat.S_ISREG(mode):
        raise _not_own(path, what, _kind(mode))
    return path


def open_own(path, flags: int, what: str, mode: int = 0o644) -> int:
    """``os.open(path, flags)`` of a file pamsim names itself inside a folder, without
    following a link (``O_NOFOLLOW``) and without blocking on a fifo; a ConfigError naming
    it when it is not a regular file (:func:`own_file`). Returns the descriptor."""
    extra = getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | os.O_CLOEXEC
    try:
        fd = os.open(path, flags | extra, mode)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise _not_own(path, what, "a symbolic link") from None
        if exc.errno in (errno.ENXIO, errno.EISDIR):  # a fifo without a reader, a folder
            own_file(path, what)
        raise
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise _not_own(path, what, _kind(st.st_mode))
    if extra & getattr(os, "O_NONBLOCK", 0):
        os.set_blocking(fd, True)
    return fd


def read_toml(path, what: str) -> dict:
    """The TOML document of ``path`` (checked by :func:`input_file`, at most
    :data:`MAX_TOML_BYTES`); a byte-order mark at its start is fine. ConfigError naming
    the file for anything else: not UTF-8, not TOML (with the line)."""
    path = input_file(path, what, max_bytes=MAX_TOML_BYTES)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{_where(what, path)} is not UTF-8 text (byte {exc.start}): is "
                          f"it a TOML file?") from None
    except OSError as exc:
        raise ConfigError(f"{_where(what, path)} cannot be read: "
                          f"{exc.strerror or exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{_where(what, path)} is not valid TOML: {exc}") from None


def cores() -> int:
    """The processor cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def check_workers(n, what: str = "--workers") -> int:
    """``n`` if it is a number of worker processes this machine can take: 1 to
    :data:`MAX_WORKERS_PER_CORE` per core; ConfigError naming ``what`` otherwise."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"{what} must be a whole number >= 1, got {n!r}")
    limit = MAX_WORKERS_PER_CORE * cores()
    if n > limit:
        raise ConfigError(f"{what} {n} is more than this machine takes: at most "
                          f"{MAX_WORKERS_PER_CORE} worker processes per core, {limit} on "
                          f"its {cores()} core(s)")
    return n


def check_run_length(n_steps: int, ts: float, what: str = "the run") -> None:
    """ConfigError if a run of ``n_steps`` periods of ``ts`` [s] is longer than
    :data:`MAX_RUN_S` or :data:`MAX_RUN_STEPS` (its record would not fit in memory,
    or it would take hours)."""
    if n_steps > MAX_RUN_STEPS or n_steps * ts > MAX_RUN_S * (1 + 1e-9):
        raise ConfigError(f"{what} would last {n_steps * ts:.6g} s ({n_steps} control "
                          f"periods of {1e3 * ts:g} ms), more than a run may last "
                          f"({MAX_RUN_S:g} s, {MAX_RUN_STEPS} periods); run fewer cycles")


def check_timeout(value, what: str) -> float:
    """``value`` if it is a time limit [s] pamsim can wait for: a number above 0 and at
    most :data:`MAX_TIMEOUT_S`; ConfigError naming ``what`` otherwise."""
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        x = math.nan
    if not 0 < x <= MAX_TIMEOUT_S:
        raise ConfigError(f"{what} must be more than 0 s and at most {MAX_TIMEOUT_S:g} s "
                          f"(a day: a step or a point that takes longer has hung), got "
                          f"{value!r}")
    return x


def check_mplbackend(what: str = "the figures") -> None:
    """ConfigError if ``$MPLBACKEND`` names no matplotlib backend: matplotlib would not
    import, and the figures (``what``) would be lost after the run. pamsim draws on Agg
    whatever the variable says; a valid one is left alone."""
    name = os.environ.get("MPLBACKEND")
    if name is None:
        return
    del os.environ["MPLBACKEND"]  # so that matplotlib imports whatever it says
    try:
        from matplotlib import rcsetup  # heavy: only when the variable is set

        rcsetup.validate_backend(name)
    except ValueError:
        raise ConfigError(f"{what}: the environment's MPLBACKEND={name!r} is not a "
                          f"matplotlib backend (pamsim draws its figures on 'agg'); unset "
                          f"it or give a valid one such as 'agg'") from None
    finally:
        os.environ["MPLBACKEND"] = name
