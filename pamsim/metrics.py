"""Tracking metrics of Section 4.2: MTE, RMSTE (eq. 22), chattering, peak input."""

from __future__ import annotations

import math

import numpy as np

from .errors import DataError

__all__ = ["mte", "rmste", "chatter", "u_max", "summary", "of_record", "cycle_rmste",
           "learning_summary", "LAST_CYCLES"]

#: Cycles at the end of a run over which the learnt steady state is scored.
LAST_CYCLES = 5


def _err(ref, y) -> np.ndarray:
    ref = np.asarray(ref, dtype=float)
    y = np.asarray(y, dtype=float)
    if ref.shape != y.shape or ref.ndim != 1 or ref.size == 0:
        raise DataError(f"reference and angle must be 1-D of equal, nonzero length, got "
                        f"{ref.shape} and {y.shape}")
    return ref - y


def mte(ref, y) -> float:
    """Maximum tracking error ``max |r_k - y_k|`` [deg]."""
    return float(np.max(np.abs(_err(ref, y))))


def rmste(ref, y) -> float:
    """Root mean square tracking error, eq. 22 [deg]."""
    e = _err(ref, y)
    return float(np.sqrt(np.mean(e * e)))


def chatter(u, ts: float) -> float:
    """Sum of ``|u_k - u_{k-1}|`` divided by the duration ``len(u) ts`` [MPa/s]."""
    if not (isinstance(ts, (int, float)) and math.isfinite(ts) and ts > 0):
        raise DataError(f"ts must be a positive number of seconds, got {ts!r}")
    u = np.asarray(u, dtype=float)
    if u.size < 2:
        raise DataError(f"chattering needs at least 2 samples, got {u.size}")
    return float(np.sum(np.abs(np.diff(u))) / (u.size * ts))


def u_max(u) -> float:
    """Largest ``|u_k|`` [MPa]."""
    return float(np.max(np.abs(np.asarray(u, dtype=float))))


def summary(ref, y, u, ts: float) -> dict[str, float]:
    """The four figures as the JSON keys of ``pamsim track``."""
    return {"mte_deg": mte(ref, y), "rmste_deg": rmste(ref, y),
            "chatter_mpa_s": chatter(u, ts), "u_max_mpa": u_max(u)}


def of_record(record) -> dict[str, float]:
    """:func:`summary` of a :class:`pamsim.loop.RunRecord`, without its warm-up rows.

    The error is ``r_k - y_k`` with the *measured* angle, as on the rig.
    """
    w = int(record.meta.get("warmup_steps", 0))
    c = record.columns
    return summary(c["ref_deg"][w:], c["y_deg"][w:], c["u_mpa"][w:], record.ts)


def cycle_rmste(ref, y, steps_per_cycle: int) -> list[float]:
    """RMSTE of each whole cycle of ``steps_per_cycle`` samples, in order [deg]."""
    e = _err(ref, y)
    n = int(steps_per_cycle)
    if n < 1 or e.size < n:
        raise DataError(f"a cycle of {steps_per_cycle!r} samples does not fit in {e.size}")
    whole = e[: (e.size // n) * n].reshape(-1, n)
    return [float(v) for v in np.sqrt(np.mean(whole * whole, axis=1))]


def learning_summary(per_cycle) -> dict[str, float]:
    """The first cycle's RMSTE and the RMSTE over the last :data:`LAST_CYCLES` cycles
    (all of them if there are fewer) from the per-cycle RMSTEs [deg]."""
    c = np.asarray(per_cycle, dtype=float)
    if c.size == 0:
        raise DataError("no cycle to score")
    last = c[-LAST_CYCLES:]
    return {"rmste_first_cycle_deg": float(c[0]),
            "rmste_last5_deg": float(np.sqrt(np.mean(last * last)))}
