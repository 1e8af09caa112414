"""Strict JSON for the ``--json`` documents: a non-finite float becomes ``null``."""

from __future__ import annotations

import json
import math
from typing import Any

__all__ = ["json_safe", "dumps"]


def json_safe(x: Any) -> Any:
    """``x`` with every non-finite float (and numpy scalar) replaced by a JSON value."""
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):  # numpy scalar
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def dumps(doc: Any) -> str:
    """One strict JSON document (``allow_nan=False``)."""
    return json.dumps(json_safe(doc), allow_nan=False)
