"""Running the identification experiments and collecting their fits (Table 2).

:func:`run_experiments` runs the experiments of :mod:`.signals` on fresh plants
from any factory (a plant with ``ts``, ``reset(theta0_deg)`` and
``step(delta_p_mpa)``), fits eq. 4 to each record and returns the Table 2
analogue; :func:`identify` does so on pamsim's plants and :func:`identify_data`
fits one recorded experiment from a file.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controllers import MODEL_PARAMS, ParameterError

from ..errors import ConfigError, DataError
from ..fmi.native import open_loop
from ..plant.factory import DEFAULT_SEED, PlantFactory
from ..workers import WorkerPool
from .data import read_record, record_options
from .estimator import SOPDTFit, fit_sopdt
from .signals import CHOSEN_EXPERIMENT, Experiment, paper_experiments

__all__ = ["ExperimentResult", "IdentificationReport", "run_experiment", "run_experiments",
           "report_from_fits", "fit_record", "identify", "identify_data", "PARAMS",
           "JSON_KEYS"]

#: The parameters of eq. 4 that the report lists, in Table 2's order.
PARAMS = MODEL_PARAMS

#: Keys of the ``pamsim identify --json`` document (a contract).
JSON_KEYS = {
    "top": ("experiments", "mean", "sd", "chosen"),
    "experiment": ("name", *PARAMS, "fit_rmse_deg", "fit_max_err_deg"),
    "stats": PARAMS,
    "chosen": (*PARAMS, "dc_gain_deg_per_mpa", "wn_rad_s", "zeta", "fit_rmse_deg",
               "fit_max_err_deg"),
}


@dataclass(frozen=True, eq=False)
class ExperimentResult:
    """The record of one experiment and its fit."""

    name: str
    ts: float
    u: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    fit: SOPDTFit
    elapsed_s: float = 0.0  #: wall time of the run and the fit [s]
    run_s: float = 0.0  #: wall time of the run alone (plant construction and steps) [s]
    engine: str = "python"  #: what stepped the plant: the Python plant or the native rig

    @property
    def sim_s(self) -> float:
        """Simulated time of the run [s]: ``u.size - 1`` periods (``u[-1]`` is never
        applied)."""
        return (self.u.size - 1) * self.ts

    @property
    def t(self) -> np.ndarray:
        """Sample times ``k ts`` [s]."""
        return np.arange(self.u.size) * self.ts

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, **self.fit.as_dict()}


def run_experiment(plant_factory: Callable[[], Any], experiment: Experiment,
                   d_min: int = 0, d_max: int = 60) -> ExperimentResult:
    """Run one experiment on a fresh plant from ``plant_factory()`` and fit it.

    The plant is reset to 0 deg; ``y[0]`` is the reading after the reset and
    ``y[k+1] = plant.step(u[k])``, so ``u[-1]`` is never applied. The MuJoCo plant is
    stepped on the native rig when it can be (:func:`pamsim.fmi.native.open_loop`: the
    same record), any other plant through its ``step``. A plant that says what it
    applied (``u_applied``: the linear plant clips at the valves' range) has that
    recorded as the input. Top level, so that a process pool can call it with a
    picklable factory.
    """
    start = time.perf_counter()
    plant = plant_factory()
    ts = float(plant.ts)
    u = experiment.signal(ts)
    y = open_loop(plant, u)  # the native rig, when it can take this plant
    engine = "python" if y is None else "native"
    if y is None:
        y = np.empty(u.size)
        y[0] = plant.reset(0.0)
        step = plant.step
        for k in range(u.size - 1):
            y[k + 1] = step(float(u[k]))
    if hasattr(plant, "u_applied"):  # what the valves gave, not what was asked
        u = np.clip(u, -plant.u_limit_mpa, plant.u_limit_mpa)
    ran = time.perf_counter()
    fit = fit_sopdt(u, y, ts, d_min=d_min, d_max=d_max)
    end = time.perf_counter()
    return ExperimentResult(experiment.name, ts, u, y, fit, end - start, ran - start, engine)


def _call(args: tuple) -> ExperimentResult:
    return run_experiment(*args)


@dataclass(frozen=True, eq=False)
class IdentificationReport:
    """Per-experiment fits, their mean and SD (the Table 2 analogue) and the chosen model.

    Parameters
    ----------
    experiments : tuple of ExperimentResult
        Every experiment's record and fit.
    chosen : ExperimentResult
        The experiment whose model is the design model (the multisine of eq. 5).
    mean : dict
        Mean of each eq. 4 parameter over the experiments (``a1``, ``a2``, ``b1``,
        ``b2`` and ``d`` [samples]).
    sd : dict
        Their sample standard deviation (``ddof = 1``, MATLAB's ``std``), zero when
        there is only one experiment.
    """

    experiments: tuple[ExperimentResult, ...]
    chosen: ExperimentResult
    mean: dict[str, float]
    sd: dict[str, float]

    @property
    def elapsed_s(self) -> float:
        """Sum of the experiments' wall times [s]."""
        return float(sum(e.elapsed_s for e in self.experiments))

    def result(self, name: str) -> ExperimentResult:
        for e in self.experiments:
            if e.name == name:
                return e
        known = ", ".join(e.name for e in self.experiments)
        raise ConfigError(f"no experiment named {name!r}; have: {known}")

    def to_json_dict(self) -> dict[str, Any]:
        """The ``pamsim identify --json`` document (a contract: exactly these keys)."""
        m = self.chosen.fit.model
        chosen = {"a1": m.a1, "a2": m.a2, "b1": m.b1, "b2": m.b2, "d": m.d,
                  "dc_gain_deg_per_mpa": m.dc_gain, "wn_rad_s": _or_nan(lambda: m.wn),
                  "zeta": _or_nan(lambda: m.zeta),
                  "fit_rmse_deg": self.chosen.fit.fit_rmse_deg,
                  "fit_max_err_deg": self.chosen.fit.fit_max_err_deg}
        return {"experiments": [e.as_dict() for e in self.experiments],
                "mean": dict(self.mean), "sd": dict(self.sd), "chosen": chosen}


def _or_nan(f: Callable[[], float]) -> float:
    try:
        return float(f())
    except (ParameterError, ValueError, ZeroDivisionError):
        return math.nan


def report_from_fits(results: Iterable[ExperimentResult], chosen: str | None = None
                     ) -> IdentificationReport:
    """Table 2 analogue over ``results``; ``chosen`` names the design model (default:
    the multisine if present, else the first result)."""
    results = tuple(results)
    if not results:
        raise ConfigError("an identification report needs at least one experiment")
    names = [r.name for r in results]
    if chosen is None:
        chosen = CHOSEN_EXPERIMENT if CHOSEN_EXPERIMENT in names else names[0]
    if chosen not in names:
        raise ConfigError(f"chosen experiment {chosen!r} is not among {names}")
    values = {p: np.array([float(getattr(r.fit.model, p)) for r in results]) for p in PARAMS}
    mean = {p: float(np.mean(v)) for p, v in values.items()}
    ddof = 1 if len(results) > 1 else 0
    sd = {p: float(np.std(v, ddof=ddof)) for p, v in values.items()}
    return IdentificationReport(results, results[names.index(chosen)], mean, sd)


def run_experiments(plant_factory: Callable[[], Any],
                    experiments: Sequence[Experiment] | None = None, *,
                    d_min: int = 0, d_max: int = 60,
                    map_fn: Callable[..., Iterable[ExperimentResult]] = map,
                    progress: Callable[[ExperimentResult], None] | None = None
                    ) -> IdentificationReport:
    """Run the experiments of Section 2.2, each on a fresh plant, and fit every record.

    Parameters
    ----------
    plant_factory : callable
        ``plant_factory()`` returns a plant at rest with ``ts``, ``reset`` and ``step``.
        Pass a picklable one (a class or a :func:`functools.partial`) to run in a pool.
    experiments : sequence of Experiment, optional
        Default :func:`paper_experiments`.
    d_min, d_max : int
        Dead-time search range [samples].
    map_fn : callable
        ``map``-like function over argument tuples; e.g. ``executor.map`` of a
        :class:`pamsim.workers.WorkerPool` to run the experiments in parallel.
    progress : callable, optional
        Called with each result as it arrives.
    """
    if experiments is None:
        experiments = paper_experiments()
    jobs = [(plant_factory, e, d_min, d_max) for e in experiments]
    results = []
    for r in map_fn(_call, jobs):
        if progress is not None:
            progress(r)
        results.append(r)
    return report_from_fits(results)


def fit_record(name: str, u, y, ts: float, *, d_min: int = 0, d_max: int = 60,
               progress=None) -> IdentificationReport:
    """Fit one recorded experiment and wrap it as a report (sd zero, chosen = it);
    ``progress()`` is called as the fit goes (:func:`~.estimator.fit_sopdt`)."""
    start = time.perf_counter()
    fit = fit_sopdt(u, y, ts, d_min=d_min, d_max=d_max, progress=progress)
    res = ExperimentResult(name, float(ts), np.asarray(u, dtype=float),
                           np.asarray(y, dtype=float), fit, time.perf_counter() - start)
    return report_from_fits([res], chosen=name)


def identify(plant: str = "mujoco", load_kg: float = 0.0, *, params=None,
             seed: int | None = DEFAULT_SEED, noise_deg: float = 0.0, d_min: int = 0,
             d_max: int = 60, workers: int = 1,
             progress: Callable[[ExperimentResult], None] | None = None
             ) -> IdentificationReport:
    """The paper's identification (Section 2.2) on one of pamsim's plants.

    Runs every experiment of :func:`~.signals.paper_experiments` on a fresh plant and
    fits eq. 4 to each.

    Parameters
    ----------
    plant : {"mujoco", "linear"}
        The MuJoCo rig, or the Table 2 model.
    load_kg : float
        Mass at the load site of the MuJoCo plant [kg].
    params : PlantParams, optional
        The MuJoCo plant's parameters (default: the documented plant).
    seed : int, optional
        Seed of the sensor noise (the MuJoCo plant's, or the linear plant's
        measurement noise).
    noise_deg : float
        Measurement noise of the linear plant [deg rms].
    d_min, d_max : int
        Dead times searched [samples].
    workers : int
        Processes for the experiments (1: this one).
    progress : callable, optional
        Called with each :class:`ExperimentResult` as it arrives.

    Returns
    -------
    IdentificationReport
        Every experiment's fit, their mean and SD, and the chosen (multisine) model.
    """
    factory = PlantFactory(plant, float(load_kg), params, seed=seed, noise_deg=float(noise_deg))
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers!r}")
    if workers == 1:
        return run_experiments(factory, d_min=d_min, d_max=d_max, progress=progress)
    with WorkerPool(min(workers, len(paper_experiments()))) as pool:
        return run_experiments(factory, d_min=d_min, d_max=d_max, map_fn=pool.map,
                               progress=progress)


def identify_data(path, *, d_min: int = 0, d_max: int = 60, progress=None,
                  **columns) -> IdentificationReport:
    """Fit eq. 4 to one recorded experiment (``.csv`` or ``.tdms``).

    A record has at most :data:`~.data.MAX_RECORD_ROWS` rows.

    Parameters
    ----------
    path : path-like
        The record; the report is named after the file.
    d_min, d_max : int
        Dead times searched [samples].
    progress : callable, optional
        ``progress()`` as the fit goes.
    **columns
        The record's column or channel names and sample time
        (:data:`~.data.RECORD_OPTIONS`: a CSV's ``t_col``, ``u_col``, ``y_col``, a TDMS
        file's ``group``, ``u_channel``, ``y_channel``, ``t_channel``, and ``ts`` [s]);
        an unknown one is a TypeError naming it.

    Returns
    -------
    IdentificationReport
        The record's fit as the chosen model (SD zero).
    """
    path = Path(path)
    record_options(path.suffix.lower(), columns)  # an unknown option first
    if path.is_dir():
        raise DataError(f"data file {str(path)!r} is a folder; expected a .csv or .tdms file")
    if not path.is_file():
        raise DataError(f"data file {str(path)!r} does not exist")
    u, y, sample = read_record(path, **columns)
    return fit_record(path.name, u, y, sample, d_min=d_min, d_max=d_max, progress=progress)
