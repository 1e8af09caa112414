"""The platforms of an FMU's binaries: linux64 here, win64 with the mingw-w64 cross compiler.

``pamsim fmu build --platform linux64,win64`` asks for both; without it, the build makes
the host's binary and every one that can be cross-built here (:func:`choose_platforms`).
A platform that was asked for and cannot be built is an :class:`FMUBuildError` naming
what is missing.

The rig's win64 binary needs MuJoCo for Windows: :func:`windows_mujoco` takes
``mujoco.dll`` (and its headers and licence) from PyPI's ``mujoco-core`` wheel for
win_amd64 of the installed MuJoCo's version, fetched once with pip into the cache
folder, and makes a delay-load import library for it with mingw's dlltool (PAMRig.dll
loads the DLL from its own folder before the first MuJoCo call: fmu/model_rig.c).
"""

from __future__ import annotations

import fcntl
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError, PamsimError, notice
from .cache import cache_dir

__all__ = ["PLATFORMS", "HOST", "FOLDERS", "EXTENSIONS", "MINGW", "FMUBuildError",
           "PlatformSkipped", "parse_platforms", "choose_platforms", "missing_tools",
           "windows_mujoco", "WindowsMujoco", "windows_path"]

#: Platforms the binaries are built for.
PLATFORMS = ("linux64", "win64")
#: This machine's platform alone (builds whose FMUs are only used here).
HOST = ("linux64",)
#: The binaries/ folder of each platform in FMI 2 and FMI 3 naming.
FOLDERS = {"linux64": {2: "linux64", 3: "x86_64-linux"},
           "win64": {2: "win64", 3: "x86_64-windows"}}
#: Shared library suffix per platform.
EXTENSIONS = {"linux64": ".so", "win64": ".dll"}
#: The win64 cross compiler and the binutils the build uses beside it.
MINGW = "x86_64-w64-mingw32-gcc"
_MINGW_OBJDUMP = "x86_64-w64-mingw32-objdump"
_MINGW_DLLTOOL = "x86_64-w64-mingw32-dlltool"
#: Debian's packages that bring them.
_MINGW_PACKAGES = "Debian: apt-get install mingw-w64"
#: Longest a pip download of the MuJoCo wheel may take [s].
_FETCH_TIMEOUT_S = 600


class FMUBuildError(PamsimError, RuntimeError):
    """The C compiler failed or warned, a binary lacks an FMI function, or a platform
    cannot be built (a tool or MuJoCo's Windows library is missing)."""


class PlatformSkipped(UserWarning):
    """A platform the default build would cross-build could not be built here."""


def parse_platforms(text: str) -> tuple[str, ...]:
    """``"linux64,win64"`` -> ``("linux64", "win64")``; ConfigError for another name."""
    names = tuple(dict.fromkeys(p.strip() for p in str(text).split(",") if p.strip()))
    bad = [n for n in names if n not in PLATFORMS]
    if bad or not names:
        raise ConfigError(f"--platform must be a comma-separated list of {', '.join(PLATFORMS)}, "
                          f"got {text!r}")
    return names


def missing_tools(platform: str, rig: bool = False) -> list[str]:
    """What this machine lacks to build ``platform``'s binaries (empty: nothing)."""
    if platform == "linux64":
        return [] if sys.platform == "linux" else [f"a Linux host (this is {sys.platform})"]
    tools = [MINGW, _MINGW_OBJDUMP] + ([_MINGW_DLLTOOL] if rig else [])
    return [t for t in tools if shutil.which(t) is None]


def _missing_message(platform: str, missing: list[str]) -> str:
    if platform == "linux64":
        return f"linux64 binaries are built on Linux; {missing[0]} has none"
    return (f"win64 binaries need the mingw-w64 cross compiler: {', '.join(missing)} not found "
            f"on the PATH ({_MINGW_PACKAGES})")


def choose_platforms(requested=None, *, rig: bool = False) -> tuple[str, ...]:
    """The platforms to build: ``requested`` (names or a comma-separated string), each
    checked, or by default the host's and whatever can be cross-built here (a rig's
    win64 needs MuJoCo for Windows too; a default build that cannot get it warns
    :class:`PlatformSkipped` and leaves win64 out)."""
    if requested is None:
        out = []
        for platform in PLATFORMS:
            if missing_tools(platform, rig):
                continue
            if platform == "win64" and rig:
                try:
                    windows_mujoco()
                except FMUBuildError as exc:
                    notice(f"no win64 binary of the rig: {exc}", PlatformSkipped,
                                  stacklevel=2)
                    continue
            out.append(platform)
        if "linux64" not in out:
            raise FMUBuildError(_missing_message("linux64", missing_tools("linux64")))
        return tuple(out)
    names = parse_platforms(requested if isinstance(requested, str) else ",".join(requested))
    for platform in names:
        missing = missing_tools(platform, rig)
        if missing:
            raise FMUBuildError(_missing_message(platform, missing))
    if rig and "win64" in names:
        windows_mujoco()
    return names


def windows_path(path) -> str:
    """A path of this machine as wine sees it (drive Z: is the root)."""
    return "Z:" + str(Path(path).resolve()).replace("/", "\\")


# -- MuJoCo for Windows ------------------------------------------------------------------


@dataclass(frozen=True)
class WindowsMujoco:
    """MuJoCo's Windows library and what the rig's win64 build needs of it."""

    dll: Path          #: mujoco.dll (MSVC-built; needs the VC++ 2015-2022 runtime)
    delay_lib: Path    #: libmujoco_delay.a, mingw's delay-load import library for it
    include: Path      #: the folder holding mujoco/mujoco.h
    licences: tuple[Path, ...]
    version: str


def _installed_version() -> str:
    import mujoco  # heavy: kept off the import path of pamsim

    return mujoco.__version__


def _cache_root(version: str) -> Path:
    return cache_dir() / "mujoco-win64" / version


def _found(root: Path, version: str) -> WindowsMujoco | None:
    files = WindowsMujoco(root / "mujoco.dll", root / "libmujoco_delay.a",
                          root / "include", tuple(sorted((root / "licenses").glob("*"))),
                          version)
    if (files.dll.is_file() and files.delay_lib.is_file() and files.licences
            and (files.include / "mujoco" / "mujoco.h").is_file()):
        return files
    return None


def windows_mujoco(version: str | None = None) -> WindowsMujoco:
    """MuJoCo ``version`` (default: the installed one) for win64, from the cache folder,
    fetched there first if missing (``pip download`` of the ``mujoco-core`` wheel for
    win_amd64). FMUBuildError naming the missing piece if it cannot be had."""
    version = version or _installed_version()
    root = _cache_root(version)
    found = _found(root, version)
    if found is not None:
        return found
    missing = missing_tools("win64", rig=True)
    if missing:
        raise FMUBuildError(_missing_message("win64", missing))
    root.parent.mkdir(parents=True, exist_ok=True)
    with open(root.parent / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one fetch at a time; the others find it made
        found = _found(root, version)
        if found is None:
            with tempfile.TemporaryDirectory(dir=root.parent, prefix=f".{version}-") as tmp:
                stage = Path(tmp) / version
                _unpack(_download(version, Path(tmp) / "wheel"), stage)
                _delay_library(stage)
                if root.exists():
                    shutil.rmtree(root)  # an incomplete earlier attempt
                os.replace(stage, root)
            found = _found(root, version)
    if found is None:
        raise FMUBuildError(f"MuJoCo {version} for win64 in {root} is incomplete")
    return found


def _download(version: str, dest: Path) -> Path:
    python = f"{sys.version_info.major}.{sys.version_info.minor}"
    cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check",
           "--only-binary=:all:", "--platform", "win_amd64", "--python-version", python,
           "--no-deps", "--dest", str(dest), f"mujoco-core=={version}"]
    what = (f"MuJoCo {version}'s Windows library (mujoco.dll, in PyPI's mujoco-core {version} "
            f"wheel for win_amd64) cannot be fetched")
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=_FETCH_TIMEOUT_S,
                              check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise FMUBuildError(f"{what}: {' '.join(cmd[2:])} did not finish ({exc})") from None
    wheels = sorted(dest.glob("mujoco_core-*.whl"))
    if proc.returncode != 0 or not wheels:
        last = (proc.stderr.strip().splitlines() or ["no wheel downloaded"])[-1]
        raise FMUBuildError(f"{what}: pip download failed ({last}); the win64 rig needs it, "
                            f"or build without win64 (--platform linux64)")
    return wheels[-1]


def _unpack(wheel: Path, stage: Path) -> None:
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        if "mujoco/mujoco.dll" not in names:
            raise FMUBuildError(f"{wheel.name} has no mujoco/mujoco.dll")
        for name in names:
            if name == "mujoco/mujoco.dll" or name.startswith("mujoco/include/"):
                target = stage / name.removeprefix("mujoco/")
            elif re.search(r"\.dist-info/licenses/[^/]+$", name):
                target = stage / "licenses" / Path(name).name
            else:
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(zf.read(name))


def _delay_library(stage: Path) -> None:
    """libmujoco_delay.a from the DLL's export table (objdump), through a .def file."""
    dll = stage / "mujoco.dll"
    text = subprocess.run([_MINGW_OBJDUMP, "-p", str(dll)], capture_output=True, text=True,
                          check=True).stdout
    table = text.split("[Ordinal/Name Pointer] Table", 1)
    names = re.findall(r"^\s*\[\s*\d+\]\s+(\S+)\s*$", table[1], re.M) if len(table) == 2 else []
    if not any(n == "mj_step" for n in names):
        raise FMUBuildError(f"{dll} exports no mj_step: not MuJoCo's library")
    (stage / "mujoco.def").write_text("LIBRARY mujoco.dll\nEXPORTS\n" + "\n".join(names) + "\n")
    proc = subprocess.run([_MINGW_DLLTOOL, "--def", str(stage / "mujoco.def"), "--dllname",
                           "mujoco.dll", "--output-delaylib", str(stage / "libmujoco_delay.a")],
                          capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise FMUBuildError(f"{_MINGW_DLLTOOL} failed on mujoco.dll's exports: {proc.stderr}")

