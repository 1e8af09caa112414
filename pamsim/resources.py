"""Where the files that ship with pamsim are: the rig's MJCF, the FMU sources, data.

``mjcf/`` and ``fmu/`` sit at the top of the repository and are installed as the
packages ``pamsim.mjcf`` and ``pamsim.fmu_sources`` (pyproject.toml maps them), so
the same lookup works in a source checkout, an editable install and a wheel.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from .errors import ConfigError

__all__ = ["mjcf_dir", "fmu_source_dir", "data_file", "cache_dir", "unsafe_to_load",
           "RIG_XML_NAME", "SCENE_XML_NAME"]

#: File names of the rig model and of the scene that includes it.
RIG_XML_NAME = "rig.xml"
SCENE_XML_NAME = "scene.xml"


def _package_dir(package: str, marker: str) -> Path:
    try:
        root = resources.files(package)
    except ModuleNotFoundError:
        root = None
    # a regular package (it has an __init__.py) on the file system: a pathlib.Path
    if not isinstance(root, Path) or not (root / marker).is_file():
        raise ConfigError(f"pamsim is installed without its {package} files (no {marker}); "
                          f"reinstall it: pip install --force-reinstall pamsim")
    return root


def mjcf_dir() -> Path:
    """Folder of ``rig.xml`` and ``scene.xml``."""
    return _package_dir("pamsim.mjcf", RIG_XML_NAME)


def fmu_source_dir() -> Path:
    """Folder of the FMUs' C sources and their variable table."""
    return _package_dir("pamsim.fmu_sources", "variables.py")


def data_file(name: str) -> Path:
    """A file of ``pamsim/data`` (the knee gait table, the tuned gains...)."""
    path = _package_dir("pamsim.data", "__init__.py") / name
    if not path.is_file():
        raise ConfigError(f"pamsim/data has no {name}")
    return path


def cache_dir() -> Path:
    """Where built native code lives: $PAMSIM_CACHE_DIR, else $XDG_CACHE_HOME/pamsim."""
    env = os.environ.get("PAMSIM_CACHE_DIR")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "pamsim"


def unsafe_to_load(path: Path) -> str | None:
    """Why the native library at ``path`` is not safe to load (None: it is): it or its
    folder belongs to another user or may be written by others."""
    for p in (path, path.parent):
        try:
            st = p.stat()
        except OSError as exc:
            return f"{p} cannot be checked ({exc.strerror or exc})"
        if st.st_uid != os.getuid():
            return f"{p} belongs to user {st.st_uid}, not to this user ({os.getuid()})"
        if st.st_mode & 0o022:
            return f"{p} may be written by others (mode {st.st_mode & 0o777:o})"
    return None
