"""pamsim's MuJoCo engine plugins: where the library is, building it, loading it.

``mjcf/plugin/pam.c`` holds the rig's terms (the muscles' valves, force law, braid
friction and damping, the joint's return spring and regularised friction) as two MuJoCo
plugins, ``pamsim.muscle`` and ``pamsim.joint``. ``mjcf/rig.xml`` names them, so the
library must be loaded into MuJoCo before the model is: :func:`load_plugin` does it
once per process, and every pamsim host (:class:`pamsim.plant.Plant`, the native loop,
``pamsim view --mujoco``) calls it.

:func:`plugin_library` finds the library: the one a wheel carries
(``pamsim/mjcf/plugin/``), else one built from the sources into the cache folder
(``$PAMSIM_CACHE_DIR`` or ``$XDG_CACHE_HOME/pamsim``) under a key of the sources,
MuJoCo's version and library, on first use (a few seconds, said in one line). A
library compiled against another MuJoCo than the installed one is refused before it is
loaded (its version tag is read from the file): loading it could crash the process.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from ..errors import ConfigError, notice
from ..resources import cache_dir, mjcf_dir, unsafe_to_load

__all__ = ["plugin_library", "load_plugin", "plugin_version", "PluginBuilt", "PluginError",
           "library_name", "find_compiler", "PLUGIN_SOURCES", "MUSCLE_PLUGIN", "JOINT_PLUGIN",
           "build_plugin", "plugin_abi", "plugin_source_digest", "plugin_source_dir",
           "plugin_status", "version_string", "wheel_rpath"]

#: The plugins' names in MJCF (``<plugin plugin="...">``).
MUSCLE_PLUGIN = "pamsim.muscle"
JOINT_PLUGIN = "pamsim.joint"
#: The sources, in ``mjcf/plugin/``.
PLUGIN_SOURCES = ("pam.c", "pam.h")
#: Flags: C99, warnings as a failure, no fused multiply-add (the same rounding on every
#: host), only the registration entry exported.
_CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-ffp-contract=off", "-fPIC", "-shared",
           "-fvisibility=hidden")
_TAG = re.compile(rb"pamsim-plugin mujoco=(\d+) abi=(\d+);")


class PluginError(ConfigError):
    """The plugin library is missing, cannot be built here, or does not fit this MuJoCo."""


class PluginBuilt(UserWarning):
    """The plugin library was built into the cache on first use (said once)."""


def library_name(platform: str = sys.platform) -> str:
    """The library's file name on ``platform``."""
    if platform.startswith("win"):
        return "pamsim_plugin.dll"
    return "libpamsim_plugin.dylib" if platform == "darwin" else "libpamsim_plugin.so"


def _source_dir() -> Path:
    return mjcf_dir() / "plugin"


def plugin_abi() -> int:
    """The plugins' attribute and state layout version (``PAMSIM_PLUGIN_ABI`` in pam.h)."""
    m = re.search(r"#define PAMSIM_PLUGIN_ABI (\d+)", (_source_dir() / "pam.h").read_text())
    if m is None:
        raise PluginError(f"{_source_dir() / 'pam.h'} defines no PAMSIM_PLUGIN_ABI")
    return int(m.group(1))


def plugin_version(path) -> tuple[int, int] | None:
    """``(MuJoCo version, ABI)`` a plugin library was compiled for, read from the file
    without loading it; None if it carries no tag."""
    try:
        m = _TAG.search(Path(path).read_bytes())
    except OSError:
        return None
    return (int(m.group(1)), int(m.group(2))) if m else None


def version_string(version: int) -> str:
    """MuJoCo's integer version (``mj_version()``, ``mjVERSION_HEADER``) as "4.2.0".

    >>> version_string(4002000)
    '4.2.0'
    """
    return f"{version // 1_000_000}.{version // 1000 % 1000}.{version % 1000}"


def _mujoco():
    import mujoco  # heavy: kept off the import path of pamsim

    root = Path(mujoco.__file__).resolve().parent
    libs = sorted(root.glob("libmujoco.so*")) + sorted(root.glob("libmujoco*.dylib"))
    include = root / "include"
    return mujoco, root, (libs[-1] if libs else None), include


def find_compiler(error: type[Exception] = PluginError) -> str:
    """The system C compiler: $CC when it is set (ConfigError if it is not found: it is
    never silently replaced), else cc, gcc or clang, the first found; ``error`` when
    there is none."""
    cc = os.environ.get("CC", "").strip()
    if cc:
        if shutil.which(cc.split()[0]):
            return cc.split()[0]
        raise ConfigError(f"$CC is {cc!r}, and no such compiler is found (PATH); install it, "
                          f"fix CC, or unset it to use cc, gcc or clang")
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return name
    raise error("no C compiler found (tried $CC, cc, gcc, clang)")


def plugin_source_digest() -> str:
    """SHA-256 of the plugins' sources (mjcf/plugin)."""
    h = hashlib.sha256()
    for name in PLUGIN_SOURCES:
        h.update((_source_dir() / name).read_bytes())
    return h.hexdigest()


def plugin_source_dir() -> Path:
    """The folder of the plugins' sources, pam.c and pam.h."""
    return _source_dir()


def _cache_path() -> Path:
    mujoco, _, lib, _ = _mujoco()
    h = hashlib.sha256(plugin_source_digest().encode())
    h.update(f"{mujoco.mj_version()}|{lib}|{_CFLAGS}".encode())
    return cache_dir() / "plugin" / h.hexdigest()[:16] / library_name()


def _mismatch(path: Path) -> str:
    """Why ``path`` does not fit the installed MuJoCo and these sources, in one line;
    empty if it fits."""
    tag = plugin_version(path)
    want = (_mujoco()[0].mj_version(), plugin_abi())
    if tag == want:
        return ""
    if tag is None:
        return (f"the MuJoCo plugin {path} carries no version tag, and MuJoCo "
                f"{version_string(want[0])} is installed: it is not loaded; reinstall pamsim")
    fix = (f"install mujoco=={version_string(tag[0])}, or a pamsim wheel built with MuJoCo "
           f"{version_string(want[0])}" if path == _packaged_path()
           else "delete it: it is built again on first use")
    return (f"the MuJoCo plugin {path} was compiled for MuJoCo {version_string(tag[0])} "
            f"(plugin ABI {tag[1]}), but MuJoCo {version_string(want[0])} (plugin ABI "
            f"{want[1]}) is installed: it is not loaded; {fix}")


def _check(path: Path) -> Path:
    """``path``, if it was compiled for the installed MuJoCo and these sources' ABI."""
    why = _mismatch(path)
    if why:
        raise PluginError(why)
    return path


def _packaged_path() -> Path:
    return _source_dir() / library_name()


def wheel_rpath(platform: str = sys.platform) -> str:
    """Where a library inside a wheel (``pamsim/mjcf/plugin/``) finds libmujoco: the
    mujoco package beside pamsim in the same site-packages."""
    return ("@loader_path" if platform == "darwin" else "$ORIGIN") + "/../../../mujoco"


def build_plugin(target: Path, log: list | None = None, *, sources: Path | None = None,
                 rpath: str | None = None) -> Path:
    """Compile the plugin library to ``target`` (written whole: a half-written library is
    never seen) against the installed MuJoCo. ``log`` receives the compiler's command,
    stderr and return code; ``sources`` is the folder of pam.c and pam.h (default: the
    installed ones); ``rpath`` where the library finds libmujoco (default: the installed
    mujoco's folder; a wheel's library takes :func:`wheel_rpath`)."""
    _, root, lib, include = _mujoco()
    src = _source_dir() if sources is None else Path(sources)
    if lib is None or not (include / "mujoco" / "mujoco.h").is_file():
        raise PluginError(f"the mujoco wheel at {root} has no libmujoco or no include/ "
                          f"folder; the plugin needs both")
    cc = find_compiler()
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="pamsim-plugin-", dir=target.parent) as tmp:
        out = Path(tmp) / target.name
        cmd = [cc, *_CFLAGS, f"-I{include}", f"-I{src}", str(src / "pam.c"), "-o", str(out),
               f"-L{lib.parent}", f"-l:{lib.name}", f"-Wl,-rpath,{rpath or lib.parent}", "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if log is not None:
            log.append({"cmd": cmd, "stderr": proc.stderr, "returncode": proc.returncode})
        if proc.returncode != 0 or proc.stderr.strip():
            raise PluginError(f"{cc} could not build the MuJoCo plugin ({proc.returncode}): "
                              f"{' '.join(proc.stderr.split())[:600]}")
        os.chmod(out, 0o755)
        os.replace(out, target)
    return target


def _cached(target: Path) -> Path:
    why = unsafe_to_load(target)
    if why is not None:
        raise PluginError(f"the cached MuJoCo plugin {target} is not loaded: {why}; remove "
                          f"it and run again to build it afresh")
    return _check(target)


def plugin_library() -> Path:
    """Path of pamsim's MuJoCo plugin library for the installed MuJoCo.

    The library a wheel carries, else the one built from ``mjcf/plugin`` into the cache
    (built on first use: a C compiler is needed then). PluginError names what is
    missing, or the version of a library that does not fit the installed MuJoCo.
    """
    packaged = _packaged_path()
    if packaged.is_file():
        return _check(packaged)
    target = _cache_path()
    if target.is_file():
        return _cached(target)
    target.parent.mkdir(mode=0o755, parents=True, exist_ok=True)
    with open(target.parent / ".build-lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not target.is_file():  # another process may have built it meanwhile
            try:
                build_plugin(target)
            except PluginError as exc:
                raise PluginError(f"pamsim's MuJoCo plugin (the rig's physics) is not built "
                                  f"for this MuJoCo and cannot be built here: {exc}; install "
                                  f"a C compiler, or pamsim from a wheel, which carries it"
                                  ) from None
            notice(f"built pamsim's MuJoCo plugin into {target} (once for these sources and "
                   f"this MuJoCo)", PluginBuilt, stacklevel=2)
    return _cached(target)


def plugin_status() -> dict:
    """Which plugin library :func:`plugin_library` would take, looked at without building
    or loading anything: ``path`` (where it is, or where it would be built), ``source``
    ("packaged": the wheel's; "cache": built on first use; "missing": not built yet),
    ``mujoco_version`` and ``abi`` it was compiled for (None when missing or untagged),
    ``installed_mujoco``, ``ok`` (it is there and fits) and ``error`` (one line, or "")."""
    mujoco = _mujoco()[0]
    path, source = _packaged_path(), "packaged"
    if not path.is_file():
        path, source = _cache_path(), "cache"
    if not path.is_file():
        source = "missing"
    tag = plugin_version(path) if source != "missing" else None
    error = _mismatch(path) if source != "missing" else ""
    return {"path": str(path), "source": source,
            "mujoco_version": version_string(tag[0]) if tag else None,
            "abi": tag[1] if tag else None,
            "installed_mujoco": version_string(mujoco.mj_version()),
            "ok": source != "missing" and not error, "error": error}


_LOADED: list[Path] = []


def load_plugin() -> Path:
    """Load the plugin library into MuJoCo (once per process); its path."""
    if _LOADED:
        return _LOADED[0]
    path = plugin_library()
    mujoco = _mujoco()[0]
    mujoco.mj_loadPluginLibrary(str(path))
    _LOADED.append(path)
    return path
