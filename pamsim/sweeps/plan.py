"""How big a study is, counted from its spec before any point is drawn.

:func:`plan` counts the points (samples x scenarios x the grid of each
controller), the control periods of each and of all, and estimates the wall
time; :func:`check_plan` refuses a study that cannot run (a run longer than
:data:`~pamsim.checks.MAX_RUN_S`, more than :data:`MAX_POINTS` points) and one
that is large enough to need a yes (more than :data:`CONFIRM_POINTS` points or
an estimated :data:`CONFIRM_S`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controllers import PAPER_TS

from ..checks import check_run_length
from ..errors import ConfigError
from ..trajectories import scenario
from .spec import GAIN_KEYS, Axis, Study

__all__ = ["Plan", "plan", "check_plan", "axis_size", "count_points", "point_timeout_s",
           "MAX_POINTS", "CONFIRM_POINTS", "CONFIRM_S", "PERIODS_PER_S", "POINT_OVERHEAD_S",
           "TIMEOUT_FACTOR", "MIN_TIMEOUT_S"]

#: Most points a study may have: every point is drawn and held in memory before
#: the first one runs (about 2 kB each), and points.csv gets a line per point.
MAX_POINTS = 200_000
#: Above this many points a study runs only when confirmed (``--yes``).
CONFIRM_POINTS = 10_000
#: Above this estimated wall time [s] a study runs only when confirmed.
CONFIRM_S = 3600.0
#: Control periods one worker runs per second, by plant, rounded down from
#: docs/performance.md (the MuJoCo closed loop at 157x real time is 31,000 periods/s;
#: the linear plant is bounded by the controller step, 6-8 us).
PERIODS_PER_S = {"mujoco": 20_000, "linear": 50_000}
#: Cost of a point besides its periods [s]: building the plant and the controller.
POINT_OVERHEAD_S = 0.05
#: A point's time limit is this many times its estimated time, and at least
#: :data:`MIN_TIMEOUT_S`: room for a machine busy with other work and for a user's
#: controller a hundred times slower than the built-in laws, while a point that hangs
#: is stopped within minutes, not never.
TIMEOUT_FACTOR = 20.0
#: The shortest time limit of a point [s].
MIN_TIMEOUT_S = 120.0


def axis_size(axis: Axis) -> int:
    """Number of values of a grid axis, from its spec (nothing is expanded)."""
    return int(axis.args[2]) if axis.form in ("linspace", "logspace") else len(axis.args)


def count_points(study: Study) -> int:
    """Points of a study: samples x scenarios x, per controller, its grid's size.

    Equal to ``len(expand(study))`` without drawing anything.
    """
    per_sample = 0
    for ctl in study.controllers:
        grid = [a for a in study.grid if a.group != "gains" or GAIN_KEYS[a.key] == ctl]
        per_sample += math.prod(axis_size(a) for a in grid)
    return study.n_samples * len(study.scenarios) * per_sample


@dataclass(frozen=True)
class Plan:
    """The size of a study: points, control periods, estimated wall time [s]."""

    points: int
    longest_run: int
    periods: int
    estimate_s: float
    workers: int

    def line(self) -> str:
        """``6 points, 7,200 control periods, about 2 s with 2 worker(s)``."""
        return (f"{self.points:,} points, {self.periods:,} control periods, "
                f"{_duration(self.estimate_s)} with {self.workers} worker(s)")


def _duration(s: float) -> str:
    if s < 1:
        return "under 1 s"
    if s < 90:
        return f"about {s:.0f} s"
    if s < 5400:
        return f"about {s / 60:.0f} min"
    return f"about {s / 3600:.1f} h"


def plan(study: Study, workers: int = 1) -> Plan:
    """Count a study's points and periods and estimate its wall time on ``workers``."""
    runs = {sid: scenario(sid).steps(PAPER_TS, study.cycles + study.warmup_cycles)
            for sid in study.scenarios}
    points = count_points(study)
    per_scenario = points // len(study.scenarios)
    periods = per_scenario * sum(runs.values())
    workers = max(int(workers), 1)
    estimate = (periods / PERIODS_PER_S[study.plant] + points * POINT_OVERHEAD_S) / workers
    return Plan(points, max(runs.values()), periods, estimate, workers)


def point_timeout_s(plant: str, periods: int) -> float:
    """The time limit [s] of one point of ``periods`` control periods on ``plant``."""
    estimate = periods / PERIODS_PER_S.get(plant, PERIODS_PER_S["mujoco"]) + POINT_OVERHEAD_S
    return max(MIN_TIMEOUT_S, TIMEOUT_FACTOR * estimate)


def check_plan(study: Study, p: Plan, yes: bool = False) -> None:
    """ConfigError for a study that cannot run, or that needs ``yes`` and did not get it."""
    check_run_length(p.longest_run, PAPER_TS,
                     f"{study.source}: study.cycles = {study.cycles} (+ "
                     f"{study.warmup_cycles} warm-up) of the longest scenario")
    if p.points > MAX_POINTS:
        raise ConfigError(f"{study.source}: {p.points:,} points is more than a study may "
                          f"have ({MAX_POINTS:,}; each is drawn and held in memory before "
                          f"the first runs): split the study or use fewer values")
    if not yes and (p.points > CONFIRM_POINTS or p.estimate_s > CONFIRM_S):
        raise ConfigError(f"{study.source}: {p.line()}; that is more than "
                          f"{CONFIRM_POINTS:,} points or {CONFIRM_S / 3600:g} h: run it "
                          f"with --yes if that is what you want")
