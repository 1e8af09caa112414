"""The plant's large-signal authority: how far it moves, open loop, with the whole input."""

from __future__ import annotations

import numpy as np

from controllers import DEFAULT_LIMITS_MPA, PAPER_TS

from ..trajectories import SINE_FREQS_HZ
from .mujoco_plant import Plant

__all__ = ["authority", "authority_sim_s"]


def authority(load_kg: float, freqs_hz=SINE_FREQS_HZ, u_mpa: float = DEFAULT_LIMITS_MPA[1],
              cycles: int = 6, params=None, open_loop=None) -> dict[float, float]:
    """Largest angle amplitude [deg] the MuJoCo plant reaches, open loop, with the whole
    input range: ``u = u_mpa sin(2 pi f t)``, measured over the second half of the run.

    It bounds what any controller can track: a 20 deg sine at a frequency where this
    is below 20 deg cannot be followed without saturating. ``open_loop(plant, u)``, if
    given, runs each sine (:func:`pamsim.fmi.native.open_loop`: the native rig, the same
    angles; None when it cannot take the plant), else the plant steps in Python.
    """
    out = {}
    for f in freqs_hz:
        plant = Plant(load_kg=load_kg, sensor_noise=False, params=params)
        n = _periods(f, cycles, plant.ts)
        w = 2.0 * np.pi * f * plant.ts
        u = [u_mpa * np.sin(w * k) for k in range(n)]
        y = None if open_loop is None else open_loop(plant, [*u, 0.0])  # y[0]: at rest
        if y is None:
            plant.reset(0.0)
            y = np.array([plant.step(v) for v in u])
        else:
            y = y[1:]
        half = y[n // 2:]
        out[f] = float(0.5 * (half.max() - half.min()))
    return out


def _periods(f_hz: float, cycles: int, ts: float) -> int:
    return int(round(cycles / f_hz / ts))


def authority_sim_s(freqs_hz=SINE_FREQS_HZ, cycles: int = 6, ts: float = PAPER_TS) -> float:
    """Simulated time of one :func:`authority` [s] (for the speed figures)."""
    return float(sum(_periods(f, cycles, ts) for f in freqs_hz) * ts)
