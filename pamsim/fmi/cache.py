"""The cache folder of built and fetched native code (the native loop, MuJoCo for Windows)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_dir"]


def cache_dir() -> Path:
    """Where built native code lives: $PAMSIM_CACHE_DIR, else $XDG_CACHE_HOME/pamsim."""
    env = os.environ.get("PAMSIM_CACHE_DIR")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "pamsim"
