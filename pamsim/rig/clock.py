"""Pacing of the control loop: a software clock with measured jitter and overruns.

Deadlines are absolute, ``t0 + k ts`` from an integer counter, so sleep errors do not
accumulate. After each wait the clock knows how late it woke (the jitter) and whether
the period had already ended before the wait began (an overrun). When a period is
missed entirely the counter skips forward instead of bursting to catch up.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import ConfigError
from ..protocols import ActuatorIO, as_actuator

__all__ = ["SoftwareClock", "ClockStats", "PacedIO", "IntervalMeter"]

#: The last stretch before a deadline is busy-waited instead of slept [s]: a general
#: purpose OS wakes a sleeping thread up to about a millisecond late, much more than
#: a 5 ms loop can absorb.
DEFAULT_SPIN_S = 0.001


@dataclass
class ClockStats:
    """Running statistics of the lateness of each period's end [s]."""

    n: int = 0
    overruns: int = 0
    missed_periods: int = 0
    max_late_s: float = 0.0
    _mean: float = 0.0
    _m2: float = 0.0

    def add(self, late_s: float, overrun: bool, missed: int = 0) -> None:
        self.n += 1
        self.overruns += int(overrun)
        self.missed_periods += missed
        self.max_late_s = max(self.max_late_s, late_s)
        delta = late_s - self._mean
        self._mean += delta / self.n
        self._m2 += delta * (late_s - self._mean)

    @property
    def mean_late_s(self) -> float:
        return self._mean if self.n else math.nan

    @property
    def std_late_s(self) -> float:
        return math.sqrt(self._m2 / (self.n - 1)) if self.n > 1 else math.nan

    def as_dict(self) -> dict[str, float]:
        return {"periods": self.n, "overruns": self.overruns,
                "missed_periods": self.missed_periods, "max_late_ms": 1e3 * self.max_late_s,
                "mean_late_ms": 1e3 * self.mean_late_s, "std_late_ms": 1e3 * self.std_late_s}


class SoftwareClock:
    """Wait for ``t0 + k ts`` on :func:`time.perf_counter`.

    Parameters
    ----------
    ts : float
        Period [s].
    overrun_tolerance_s : float
        A period whose deadline had passed by more than this [s] when :meth:`wait`
        was called is an overrun.
    spin_s : float
        Busy-wait this long before each deadline [s] (0 sleeps all the way).
    """

    def __init__(self, ts: float, overrun_tolerance_s: float | None = None,
                 spin_s: float = DEFAULT_SPIN_S,
                 now: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if not (ts > 0 and math.isfinite(ts)):
            raise ConfigError(f"ts must be a positive number of seconds, got {ts!r}")
        self.ts = float(ts)
        self.tolerance = 0.5 * ts if overrun_tolerance_s is None else float(overrun_tolerance_s)
        self.spin_s = float(spin_s)
        self._now = now
        self._sleep = sleep
        self._t0: float | None = None
        self.k = 0
        self.stats = ClockStats()
        self.last_late_s = 0.0
        self.last_overrun = False

    def start(self) -> None:
        """Period 0 begins now."""
        self._t0 = self._now()
        self.k = 0

    def wait(self) -> float:
        """Wait for the end of the current period; return how late it was noticed [s]."""
        if self._t0 is None:
            self.start()
        self.k += 1
        deadline = self._t0 + self.k * self.ts
        now = self._now()
        overrun = now - deadline > self.tolerance
        missed = 0
        if now < deadline:
            if deadline - now > self.spin_s:
                self._sleep(deadline - now - self.spin_s)
            while (now := self._now()) < deadline:
                pass
        elif now - deadline >= self.ts:
            # whole periods lost: start the next one now rather than running several
            # periods back to back
            missed = int((now - deadline) // self.ts)
            self.k += missed
        late = now - deadline
        self.last_late_s = late
        self.last_overrun = overrun
        self.stats.add(late, overrun, missed)
        return late

    @property
    def elapsed_s(self) -> float:
        return 0.0 if self._t0 is None else self._now() - self._t0


class IntervalMeter:
    """Jitter and overruns of a loop paced by someone else (the DAQ's sample clock).

    Call :meth:`tick` when a clocked sample has been returned and :meth:`busy_end`
    when the loop hands back to the clock: the period overran if its work took
    longer than ``ts - tolerance`` or the tick came more than the tolerance after
    the expected one.
    """

    def __init__(self, ts: float, overrun_tolerance_s: float,
                 now: Callable[[], float] = time.perf_counter) -> None:
        self.ts = float(ts)
        self.tolerance = float(overrun_tolerance_s)
        self._now = now
        self._last_tick: float | None = None
        self._work_start: float | None = None
        self._work_s = 0.0
        self.stats = ClockStats()
        self.last_late_s = 0.0
        self.last_overrun = False

    def tick(self) -> None:
        """The clocked sample of a new period has just been returned."""
        now = self._now()
        if self._last_tick is not None:
            late = (now - self._last_tick) - self.ts
            missed = max(0, int(round((now - self._last_tick) / self.ts)) - 1)
            overrun = self._work_s > self.ts - self.tolerance or late > self.tolerance
            self.last_late_s = max(late, 0.0)
            self.last_overrun = overrun
            self.stats.add(self.last_late_s, overrun, missed)
        self._last_tick = now

    def busy_end(self) -> None:
        if self._last_tick is not None:
            self._work_s = self._now() - self._last_tick


class PacedIO(ActuatorIO):
    """An :class:`~pamsim.loop.ActuatorIO` whose ``write`` also waits on a clock.

    Used by ``pamsim rig run --dry-run`` so the simulated plant runs in real time
    and the jitter and overrun checks see the same loop as on the rig.
    """

    def __init__(self, io, clock: SoftwareClock) -> None:
        self.io = io = as_actuator(io)
        self.ts = io.ts
        self.clock = clock
        self.p0_mpa, self.p_max_mpa = io.p0_mpa, io.p_max_mpa
        self.pacing = "software"

    @property
    def last_late_s(self) -> float:
        return self.clock.last_late_s

    @property
    def last_overrun(self) -> bool:
        return self.clock.last_overrun

    @property
    def timing_stats(self) -> ClockStats:
        return self.clock.stats

    def read(self) -> float:
        if self.clock._t0 is None:
            self.clock.start()
        return self.io.read()

    def write(self, p_anterior_mpa: float, p_posterior_mpa: float) -> None:
        self.io.write(p_anterior_mpa, p_posterior_mpa)
        self.clock.wait()

    def write_now(self, p_anterior_mpa: float, p_posterior_mpa: float) -> None:
        """Write now, without waiting for the clock (the safety layer's vent)."""
        self.io.write_now(p_anterior_mpa, p_posterior_mpa)

    def extra(self) -> dict[str, float]:
        return self.io.extra()

    def close(self) -> None:
        self.io.close()
