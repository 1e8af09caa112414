"""Reference trajectories of the paper's experiments (Section 4.1), with preview.

Scenario ids (a contract used by the CLI and the reports):
``sine-0.2hz``, ``sine-0.5hz``, ``sine-0.8hz``, ``sine-1.0hz``, ``gait-4s``, ``gait-2.5s``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from .errors import ConfigError

__all__ = ["Trajectory", "sine", "gait", "scenario", "SCENARIOS", "knee_fourier", "knee_peak_deg",
           "SINE_AMPLITUDE_DEG", "SINE_FREQS_HZ", "GAIT_CYCLES_S", "GAIT_PEAK_DEG",
           "DEFAULT_CYCLES"]

#: Sine amplitude of the tracking experiments [deg] (Section 4.1).
SINE_AMPLITUDE_DEG = 20.0
#: Sine frequencies of the tracking experiments [Hz] (Section 4.1).
SINE_FREQS_HZ = (0.2, 0.5, 0.8, 1.0)
#: Maximum flexion the paper scales its knee pattern to [deg] (Section 4.1).
GAIT_PEAK_DEG = 28.0
#: Cycles recorded per experiment (Section 4.1: "recorded for ten cycles").
DEFAULT_CYCLES = 10
#: Harmonics of the knee-angle fit: 6 reproduce the data to about 0.1 deg rms
#: (pamsim/data/README.md; checked in tests/test_trajectories.py).
KNEE_HARMONICS = 6


@dataclass(frozen=True)
class Trajectory:
    """A periodic reference ``r(t)`` [deg].

    Parameters
    ----------
    name : str
        Scenario id.
    period_s : float
        Period [s].
    coeffs : numpy.ndarray
        Fourier coefficients ``[c0, a1, b1, a2, b2, ...]`` of
        ``c0 + sum a_h cos(2 pi h t / T) + b_h sin(2 pi h t / T)``.
    """

    name: str
    period_s: float
    coeffs: np.ndarray

    def __call__(self, t) -> np.ndarray:
        """Angle at times ``t`` [s] -> [deg]."""
        t = np.asarray(t, dtype=float)
        w = 2.0 * math.pi / self.period_s
        out = np.full(t.shape, self.coeffs[0], dtype=float)
        for h in range(1, (self.coeffs.size - 1) // 2 + 1):
            a, b = self.coeffs[2 * h - 1], self.coeffs[2 * h]
            out += a * np.cos(h * w * t) + b * np.sin(h * w * t)
        return out

    def velocity(self, t) -> np.ndarray:
        """Angular velocity at times ``t`` [deg/s]."""
        t = np.asarray(t, dtype=float)
        w = 2.0 * math.pi / self.period_s
        out = np.zeros(t.shape, dtype=float)
        for h in range(1, (self.coeffs.size - 1) // 2 + 1):
            a, b = self.coeffs[2 * h - 1], self.coeffs[2 * h]
            out += h * w * (-a * np.sin(h * w * t) + b * np.cos(h * w * t))
        return out

    def duration(self, cycles: int = DEFAULT_CYCLES) -> float:
        return cycles * self.period_s

    def samples(self, ts: float, n: int, preview: int = 0) -> np.ndarray:
        """``r(k ts)`` for k = 0 .. n + preview - 1, from one integer counter."""
        if ts <= 0 or not math.isfinite(ts):
            raise ConfigError(f"ts must be a positive number of seconds, got {ts!r}")
        if n < 0 or preview < 0:
            raise ConfigError(f"n and preview must be >= 0, got n={n!r}, preview={preview!r}")
        return self(np.arange(n + preview) * ts)

    def steps(self, ts: float, cycles: int = DEFAULT_CYCLES) -> int:
        """Number of control periods in ``cycles`` periods."""
        return int(round(cycles * self.period_s / ts))


def sine(freq_hz: float, amplitude_deg: float = SINE_AMPLITUDE_DEG) -> Trajectory:
    """``amplitude sin(2 pi f t)``, starting at 0 deg."""
    if not (freq_hz > 0 and math.isfinite(freq_hz)):
        raise ConfigError(f"sine frequency must be > 0 Hz, got {freq_hz!r}")
    return Trajectory(f"sine-{freq_hz:.1f}hz", 1.0 / freq_hz,
                      np.array([0.0, 0.0, float(amplitude_deg)]))


@lru_cache(maxsize=1)
def _knee_data() -> tuple[np.ndarray, np.ndarray]:
    with resources.files("pamsim.data").joinpath("kneeflex_schwartz2008.csv").open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["t"]) for r in rows])
    y = np.array([float(r["y"]) for r in rows])
    return t, y


@lru_cache(maxsize=4)
def knee_fourier(harmonics: int = KNEE_HARMONICS) -> np.ndarray:
    """Least-squares Fourier fit of the normal-gait knee flexion (Schwartz et al. 2008).

    The table covers one cycle with both ends (t = 0 and t = 1); the last sample is
    dropped so the fit sees each phase once. Returns ``[c0, a1, b1, ...]`` in deg
    for a unit period.
    """
    t, y = _knee_data()
    t, y = t[:-1], y[:-1]
    cols = [np.ones_like(t)]
    for h in range(1, harmonics + 1):
        cols += [np.cos(2 * math.pi * h * t), np.sin(2 * math.pi * h * t)]
    coeffs, *_ = np.linalg.lstsq(np.column_stack(cols), y, rcond=None)
    return coeffs


def gait(cycle_s: float, peak_deg: float = GAIT_PEAK_DEG) -> Trajectory:
    """Knee gait pattern with period ``cycle_s``, scaled so its maximum is ``peak_deg``.

    The fitted normal-gait curve (peak 60.5 deg at 72 % of the cycle) is multiplied
    by ``peak_deg / max``: the shape and the zero are kept, so at heel strike the
    reference is about 2.5 deg. The series is smooth and periodic, hence continuous
    in angle and velocity across cycles.
    """
    if not (cycle_s > 0 and math.isfinite(cycle_s)):
        raise ConfigError(f"gait cycle time must be > 0 s, got {cycle_s!r}")
    name = f"gait-{cycle_s:g}s"
    return Trajectory(name, float(cycle_s), knee_fourier() * (peak_deg / knee_peak_deg()))


@lru_cache(maxsize=1)
def knee_peak_deg() -> float:
    """Maximum of the fitted knee curve (:func:`knee_fourier`) over one cycle [deg], on a
    grid of 100 001 phases (grid error < 1e-8 deg): the gait's scale is peak / this."""
    unit = Trajectory("unit", 1.0, knee_fourier())
    return float(np.max(unit(np.linspace(0.0, 1.0, 100_001))))


#: Gait-cycle times of the knee pattern [s] (Section 4.1).
GAIT_CYCLES_S = (4.0, 2.5)

SCENARIOS: dict[str, Trajectory] = {
    t.name: t for t in [*map(sine, SINE_FREQS_HZ), *map(gait, GAIT_CYCLES_S)]
}


def scenario(scenario_id: str) -> Trajectory:
    """The trajectory of a scenario id; ConfigError naming the known ids otherwise."""
    try:
        return SCENARIOS[scenario_id]
    except KeyError:
        known = ", ".join(SCENARIOS)
        raise ConfigError(f"unknown scenario {scenario_id!r}; expected one of: {known}") from None
