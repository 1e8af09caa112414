"""Checking an FMU file before it is opened: a zip with a model description and a binary.

fmpy assumes a well-formed FMU; anything else (an empty or truncated file, a zip
without ``modelDescription.xml``, XML that does not parse, no binary for this
platform, a folder) reaches the user as one of a dozen exceptions from zipfile,
lxml or fmpy. :func:`read_description` finds each of these first and says what
is wrong with the file in a :class:`~pamsim.errors.ConfigError`.

Before anything is decompressed, the archive's directory is checked against the
limits below (its size as the zip declares it, which is also all that zipfile
will ever decompress) and against the free space of the temporary folder each
process extracts it to, and its member names are checked: an absolute name, a
``..`` part or a backslash would write outside the extraction folder.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from ..checks import input_file
from ..errors import ConfigError
from ..errors import shown as show_value

__all__ = ["fmu_file", "check_archive", "read_description", "binary_path",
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
    shown = str(path)
    if path.stat().st_size == 0:
        raise ConfigError(f"FMU {shown!r} is an empty file")
    if not zipfile.is_zipfile(path):
        raise ConfigError(f"FMU {shown!r} is not an FMU: an FMU is a zip archive, and this "
                          f"file is not one (truncated, or another kind of file?)")
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            _check_members(shown, infos)
            names = [i.filename for i in infos]
            if "modelDescription.xml" not in names:
                raise ConfigError(f"FMU {shown!r} has no modelDescription.xml: it is a zip "
                                  f"archive but not an FMU")
            _check_description(shown, zf)
            bad = zf.testzip()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"FMU {shown!r} is a damaged zip archive: {exc}") from None
    if bad is not None:
        raise ConfigError(f"FMU {shown!r} is damaged: {bad!r} does not match its checksum")
    return names


def _size(n: float) -> str:
    return f"{n / 2**20:,.0f} MB" if n >= 2**20 else f"{n / 1024:,.0f} kB"


def _check_members(shown: str, infos) -> None:
    """ConfigError for a member that would land outside the extraction folder, too many
    members, or more bytes than the limit or the temporary folder's free space."""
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
    tmp = tempfile.gettempdir()
    free = shutil.disk_usage(tmp).free
    if total * 1.1 + (16 << 20) > free:
        raise ConfigError(f"FMU {shown!r} needs {_size(total * 1.1 + (16 << 20))} to be "
                          f"extracted and the temporary folder {tmp!r} has {_size(free)} free")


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


def read_description(path, identifiers: tuple[str, ...] = (), required: tuple[str, ...] = (),
                     kind: str | None = None):
    """fmpy's model description of a checked FMU file; ConfigError naming what is wrong.

    ``identifiers`` are the model identifiers accepted (any, if empty); ``required``
    names variables the FMU must have; ``kind`` says what the FMU should be, for the
    messages (default: one of pamsim's controller FMUs).
    """
    import fmpy  # heavy: kept off the import path of pamsim

    path = Path(path)
    names = _names(path)
    try:
        md = fmpy.read_model_description(str(path))
    except Exception as exc:  # noqa: BLE001 - lxml, fmpy and zipfile raise a dozen kinds
        raise ConfigError(f"FMU {str(path)!r} has an unreadable modelDescription.xml: "
                          f"{type(exc).__name__}: {exc}") from None
    if md.coSimulation is None:
        raise ConfigError(f"{path} has no Co-Simulation interface")
    version = int(str(md.fmiVersion)[:1] or 0)
    if version not in (2, 3):
        raise ConfigError(f"FMU {str(path)!r} is FMI {md.fmiVersion}; expected FMI 2 or 3")
    ident = md.coSimulation.modelIdentifier
    if identifiers and ident not in identifiers:
        expected = f"model identifier {ident!r}, expected {' or '.join(identifiers)}"
        if kind is not None:
            raise ConfigError(f"{path} is not {kind} ({expected})")
        raise ConfigError(f"{path} is not a pamsim controller FMU ({expected}); any other "
                          f"co-simulation FMU runs with --fmu-map y=IN,ref=IN,u=OUT "
                          f"(docs/fmu.md)")
    binary = binary_path(version, ident)
    if binary not in names:
        found = sorted({n.split("/")[1] for n in names
                        if n.startswith("binaries/") and n.count("/") >= 2})
        raise ConfigError(f"FMU {str(path)!r} has no binary for this platform ({binary}); it "
                          f"has {', '.join(found) or 'no binaries at all'}: build it on this "
                          f"machine ({_BUILD_HINT})")
    have = {v.name for v in md.modelVariables}
    missing = [n for n in required if n not in have]
    if missing:
        raise ConfigError(f"FMU {str(path)!r} lacks the variable(s) {missing}: it is not "
                          f"{kind or 'one of pamsim' + chr(39) + 's controller FMUs'} "
                          f"({_BUILD_HINT})")
    return md
