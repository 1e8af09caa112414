"""Checking an FMU file before it is opened: a zip with a model description and a binary.

fmpy assumes a well-formed FMU; anything else (an empty or truncated file, a zip
without ``modelDescription.xml``, XML that does not parse, no binary for this
platform, a folder) reaches the user as one of a dozen exceptions from zipfile,
lxml or fmpy. :func:`check_fmu` finds each of these first and says what is wrong
with the file in a :class:`~pamsim.errors.ConfigError`; it reads the archive's
directory and parses the model description once per file (an unchanged file checked
again reuses them), and :func:`extract` verifies the members' checksums as it
decompresses them, the one pass over their data.

Before anything is decompressed, the archive's directory is checked against the
limits below (its size as the zip declares it, which is also all that zipfile
will ever decompress) and against the free space of the temporary folder each
process extracts it to, and its member names are checked: an absolute name, a
``..`` part or a backslash would write outside the extraction folder.
"""

from __future__ import annotations

import functools
import os
import shutil
import tempfile
import zipfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from ..checks import input_file
from ..errors import ConfigError
from ..errors import shown as show_value

__all__ = ["fmu_file", "check_archive", "check_fmu", "CheckedFMU", "extract", "binary_path",
           "MAX_FMU_BYTES", "MAX_FMU_MEMBERS", "MAX_DESCRIPTION_BYTES", "MAX_FMU_VARIABLES"]

_BUILD_HINT = "pamsim fmu build writes pamsim's controller FMUs, --plant the rig's"
#: Largest FMU, all its members uncompressed [bytes]: every process that opens it
#: (each sweep worker) extracts a copy to its temporary folder; pamsim's rig FMU, with
#: MuJoCo inside, is about 10 MB.
MAX_FMU_BYTES = 1 << 30
#: Most members an FMU may have (a binary per platform, sources, resources).
MAX_FMU_MEMBERS = 10_000
#: Largest modelDescription.xml [bytes] (pamsim's are about 30 kB).
MAX_DESCRIPTION_BYTES = 64 << 20
#: Most variables a modelDescription.xml may declare: fmpy reads and validates it
#: three times, about 40 us per variable each time, and keeps about 2 kB per variable;
#: a controller has tens of them.
MAX_FMU_VARIABLES = 100_000


def fmu_file(text: str) -> Path:
    """The path of ``fmu:PATH``: given, a regular file (not a folder or a fifo), present."""
    if not text.strip():
        raise ConfigError(f"fmu: needs the FMU's path after the colon, e.g. "
                          f"fmu:build/fmu/DFISMC.fmu ({_BUILD_HINT})")
    path = Path(text)
    try:
        folder = path.is_dir()
    except OSError:
        folder = False  # a name too long: input_file says so
    if folder:
        raise ConfigError(f"FMU {text!r} is a folder; expected a .fmu file ({_BUILD_HINT})")
    return input_file(path, "FMU file")


def binary_path(fmi_version: int, identifier: str) -> str:
    """Where an FMU keeps its binary for this platform (e.g. ``binaries/linux64/X.so``)."""
    import fmpy  # heavy: kept off the import path of pamsim

    folder = fmpy.platform if fmi_version < 3 else fmpy.platform_tuple
    return f"binaries/{folder}/{identifier}{fmpy.sharedLibraryExtension}"


def check_archive(path) -> Path:
    """ConfigError unless ``path`` is a zip archive with a ``modelDescription.xml``."""
    _names(Path(path))
    return Path(path)


def _names(path: Path) -> list[str]:
    """The archive's members, its directory and description checked (once per unchanged
    file), and its size against the temporary folder's free space now."""
    shown = str(path)
    if path.stat().st_size == 0:
        raise ConfigError(f"FMU {shown!r} is an empty file")
    names, total = _directory(_stat_key(path), shown)
    tmp = tempfile.gettempdir()
    free = shutil.disk_usage(tmp).free
    if total * 1.1 + (16 << 20) > free:
        raise ConfigError(f"FMU {shown!r} needs {_size(total * 1.1 + (16 << 20))} to be "
                          f"extracted and the temporary folder {tmp!r} has {_size(free)} free")
    return list(names)


@functools.lru_cache(maxsize=32)
def _directory(key: tuple, shown: str) -> tuple[tuple[str, ...], int]:
    """``(member names, bytes uncompressed)`` of the zip of ``key``, checked."""
    path = key[0]
    if not zipfile.is_zipfile(path):
        raise ConfigError(f"FMU {shown!r} is not an FMU: an FMU is a zip archive, and this "
                          f"file is not one (truncated, or another kind of file?)")
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            total = _check_members(shown, infos)
            names = tuple(i.filename for i in infos)
            if "modelDescription.xml" not in names:
                raise ConfigError(f"FMU {shown!r}: cannot read its modelDescription.xml: it "
                                  f"has none (a zip archive, but not an FMU)")
            _check_description(shown, zf)
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"FMU {shown!r} is a damaged zip archive: {exc}") from None
    return names, total


def _size(n: float) -> str:
    return f"{n / 2**20:,.0f} MB" if n >= 2**20 else f"{n / 1024:,.0f} kB"


def _check_members(shown: str, infos) -> int:
    """ConfigError for a member that would land outside the extraction folder, too many
    members, or more bytes than the limit; the bytes uncompressed."""
    if len(infos) > MAX_FMU_MEMBERS:
        raise ConfigError(f"FMU {shown!r} has {len(infos):,} members; an FMU may have at "
                          f"most {MAX_FMU_MEMBERS:,}")
    for info in infos:
        name = info.filename
        parts = PurePosixPath(name).parts
        if "\\" in name or name.startswith("/") or ".." in parts or (
                len(name) > 1 and name[1] == ":"):
            raise ConfigError(f"FMU {shown!r} has a member named {show_value(name, 120)}: an "
                              f"absolute name, a '..' or a backslash would be extracted "
                              f"outside its folder; the FMU is refused")
    total = sum(i.file_size for i in infos)
    if total > MAX_FMU_BYTES:
        raise ConfigError(f"FMU {shown!r} holds {_size(total)} uncompressed; an FMU may hold "
                          f"at most {_size(MAX_FMU_BYTES)} (each process extracts a copy)")
    return total


def _check_description(shown: str, zf: zipfile.ZipFile) -> None:
    """ConfigError for a modelDescription.xml over the size or variable-count limit,
    counted before any XML parser reads it (one linear pass over its bytes)."""
    size = zf.getinfo("modelDescription.xml").file_size
    if size > MAX_DESCRIPTION_BYTES:
        raise ConfigError(f"FMU {shown!r}: its modelDescription.xml is {_size(size)}; at most "
                          f"{_size(MAX_DESCRIPTION_BYTES)} is read")
    n = zf.read("modelDescription.xml").count(b"valueReference=")
    if n > MAX_FMU_VARIABLES:
        raise ConfigError(f"FMU {shown!r} declares about {n:,} variables; pamsim reads at "
                          f"most {MAX_FMU_VARIABLES:,} (checking each takes time and "
                          f"memory; a controller has tens)")


@dataclass(frozen=True)
class CheckedFMU:
    """An FMU file checked and its model description read (once: :func:`check_fmu`).

    Parameters
    ----------
    path : Path
        The ``.fmu`` file.
    md : fmpy.model_description.ModelDescription
        Its model description (shared: read it, do not change it).
    names : tuple of str
        The archive's members.
    remarks : tuple of str
        fmpy's validator's non-fatal remarks (an incomplete ModelStructure, naming...).
    """

    path: Path
    md: Any
    names: tuple[str, ...]
    remarks: tuple[str, ...]

    @property
    def version(self) -> int:
        """The FMI major version, 2 or 3."""
        return int(str(self.md.fmiVersion)[:1])

    @property
    def identifier(self) -> str:
        """The co-simulation model identifier."""
        return self.md.coSimulation.modelIdentifier


def _stat_key(path: Path) -> tuple:
    st = path.stat()
    return (os.path.realpath(path), st.st_size, st.st_mtime_ns, st.st_ino, st.st_dev)


@functools.lru_cache(maxsize=32)
def _parsed(key: tuple, shown: str) -> tuple[Any, tuple[str, ...], tuple[str, ...]]:
    """``(model description, schema problems, remarks)`` of the file of ``key``: the XML
    parsed once, validated against the schema and by fmpy's checks in the same pass
    (parsed a second time only to keep the description of an FMU with remarks)."""
    from fmpy.model_description import (  # heavy: kept off the import path of pamsim
        ValidationError,
        read_model_description,
    )
    from fmpy.validation import (  # heavy: kept off the import path of pamsim
        validate_model_description,
    )

    path = key[0]
    full = {"validate_variable_names": True, "validate_model_structure": True}
    try:
        return read_model_description(path, validate=True, **full), (), ()
    except ValidationError as exc:
        problems = list(exc.problems)
    except Exception as exc:  # noqa: BLE001 - lxml, fmpy and zipfile raise a dozen kinds
        raise ConfigError(f"FMU {shown!r}: cannot read its modelDescription.xml: "
                          f"{type(exc).__name__}: {' '.join(str(exc).split())}") from None
    try:
        md = read_model_description(path, validate=False)
    except Exception as exc:  # noqa: BLE001 - a variable that cannot be resolved...
        raise ConfigError(f"FMU {shown!r}: cannot read its modelDescription.xml: "
                          f"{type(exc).__name__}: {' '.join(str(exc).split())}") from None
    basic = set(validate_model_description(md, **full))
    # fmpy stops at the schema, else reports its checks: those are remarks
    schema = tuple(p for p in problems if p not in basic)
    return md, schema, () if schema else tuple(p for p in problems if p)


def check_fmu(path, identifiers: tuple[str, ...] = (), required: tuple[str, ...] = (),
              kind: str | None = None, *, foreign: bool = False) -> CheckedFMU:
    """Check an FMU file and read its model description; ConfigError naming what is wrong.

    The archive (:func:`check_archive`) and the description are checked once per file:
    a second check of an unchanged file reuses the first's reading. Its members'
    checksums are verified when it is extracted (:func:`extract`).

    Parameters
    ----------
    path : path-like
        The ``.fmu`` file.
    identifiers : tuple of str
        The model identifiers accepted (any, if empty).
    required : tuple of str
        Variables the FMU must have.
    kind : str, optional
        What the FMU should be, for the messages (default: one of pamsim's controller
        FMUs).
    foreign : bool
        An FMU of another tool: fmpy's non-fatal remarks are kept in ``remarks`` (for
        one of pamsim's own FMUs they are fatal).

    Returns
    -------
    CheckedFMU
        The file, its description, its members and the remarks.
    """
    path = Path(path)
    names = tuple(_names(path))
    shown = str(path)
    md, schema, remarks = _parsed(_stat_key(path), shown)
    version = str(md.fmiVersion)
    if not version.startswith(("2.", "3.")):
        raise ConfigError(f"FMU {shown!r} is FMI {version}, which is not supported; expected "
                          f"FMI 2 or 3")
    if schema:
        more = f" (and {len(schema) - 1} more)" if len(schema) > 1 else ""
        raise ConfigError(f"FMU {shown!r}: modelDescription.xml does not follow the FMI "
                          f"{version[0]} schema: {schema[0]}{more}")
    if md.coSimulation is None:
        raise ConfigError(f"FMU {shown!r} has no co-simulation interface (a model-exchange "
                          f"FMU needs a solver; export it for co-simulation)")
    counts = Counter(v.name for v in md.modelVariables)  # linear in the variables
    twice = sorted(n for n, c in counts.items() if c > 1)
    if twice:
        raise ConfigError(f"FMU {shown!r}: variable name(s) {', '.join(twice)} used more "
                          f"than once")
    if remarks and not foreign:
        raise ConfigError(f"FMU {shown!r}: fmpy's validator: {' '.join(remarks[0].split())}")
    checked = CheckedFMU(path, md, names, remarks)
    _check_kind(checked, identifiers, required, kind, foreign)
    return checked


def _check_kind(checked: CheckedFMU, identifiers, required, kind, foreign: bool) -> None:
    """ConfigError unless the FMU has the identifier, the binary and the variables asked."""
    path, ident = str(checked.path), checked.identifier
    if identifiers and ident not in identifiers:
        expected = f"model identifier {ident!r}, expected {' or '.join(identifiers)}"
        if kind is not None:
            raise ConfigError(f"{path} is not {kind} ({expected})")
        raise ConfigError(f"{path} is not a pamsim controller FMU ({expected}); any other "
                          f"co-simulation FMU runs with --fmu-map y=IN,ref=IN,u=OUT "
                          f"(docs/fmu.md)")
    binary = binary_path(checked.version, ident)
    if binary not in checked.names:
        found = sorted({n.split("/")[1] for n in checked.names
                        if n.startswith("binaries/") and n.count("/") >= 2})
        hint = "" if foreign else f": build it on this machine ({_BUILD_HINT})"
        raise ConfigError(f"FMU {path!r} has no binary for this platform ({binary}); it "
                          f"has {', '.join(found) or 'no binaries at all'}{hint}")
    have = {v.name for v in checked.md.modelVariables}
    missing = [n for n in required if n not in have]
    if missing:
        raise ConfigError(f"FMU {path!r} lacks the variable(s) {missing}: it is not "
                          f"{kind or 'one of pamsim' + chr(39) + 's controller FMUs'} "
                          f"({_BUILD_HINT})")


def extract(path) -> Path:
    """The FMU extracted to a new temporary folder, every member's checksum verified as it
    is read (the one pass over the archive's data); ConfigError naming a damaged member
    (the folder is removed)."""
    target = Path(tempfile.mkdtemp(prefix="pamsim-fmu-"))
    try:
        with zipfile.ZipFile(path) as zf:
            zf.extractall(target)
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        shutil.rmtree(target, ignore_errors=True)
        if isinstance(exc, OSError) and not isinstance(exc, zipfile.BadZipFile):
            raise
        raise ConfigError(f"FMU {str(path)!r} is damaged: {exc}") from None
    return target
