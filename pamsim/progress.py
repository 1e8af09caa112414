"""Progress bars for long work (reproduce, identify, sweeps, tuning, calibration).

A bar is drawn by tqdm on stderr, and only when stderr is a terminal: logs,
pipes and ``--json`` output never receive one.
"""

from __future__ import annotations

import sys

from tqdm import tqdm

__all__ = ["bar"]


def bar(total: int | None, desc: str, *, enabled: bool = True, unit: str = "run",
        delay: float = 0.0) -> tqdm:
    """A tqdm bar of ``total`` items on stderr; a silent one off a terminal or if not
    ``enabled``; shown only after ``delay`` seconds when given. Use ``update(1)`` per
    item and ``close()`` (or ``with``)."""
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=False,
                dynamic_ncols=True, disable=not (enabled and sys.stderr.isatty()),
                delay=delay)
