"""The cache folder of built and fetched native code (the native loop, MuJoCo for Windows)."""

from __future__ import annotations

from ..resources import cache_dir

__all__ = ["cache_dir"]
