"""Calibration of the plant from recorded experiments: the rig owner's path.

:func:`fit_records` fits the same physical parameters as the calibration against
the paper's evidence (:data:`~pamsim.calibration.evidence.FITTED` and the transport
delay), but to the records themselves: the plant, driven by each record's input
from rest, must reproduce the record's angle. The fit is an output-error least
squares over every sample of every record (scipy's trust-region reflective
method on the parameters' logarithms, finite-difference Jacobians, optionally in
worker processes), with the transport delay searched in whole physics steps.
The simulated angle is the noise-free one: the records' sensor noise averages out
in the fit.

A record is a Section 2.2-style experiment (a CSV or TDMS file as
``pamsim identify --data`` reads it, input ``u`` = differential pressure) or a
``pamsim rig run`` log (whose commanded muscle pressures are replayed as they were
sent). Records must start at rest, share the plant's control period and move the
joint: :func:`check_records` refuses them otherwise, before any fitting.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controllers import PAPER_TS

from ..checks import input_file
from ..errors import DataError
from ..identification.data import load_csv, load_tdms, record_options
from ..plant.mujoco_plant import PHYSICS_SUBSTEPS, Plant
from ..plant.params import PlantParams
from ..rig.logger import LOG_COLUMNS, load_log
from ..workers import WorkerPool
from .evidence import FITTED, PRESLIP_RATIOS

__all__ = ["Record", "load_record", "check_records", "simulate", "fit_records", "FitResult",
           "MIN_RECORD_S", "MIN_INPUT_SPAN_MPA", "MIN_ANGLE_SPAN_DEG"]

#: Shortest record accepted [s]: a step must show its dead time and settle (the paper's
#: model settles in about 0.5 s).
MIN_RECORD_S = 2.0
#: Smallest input span [MPa] and angle span [deg] a record must have: below these
#: the joint barely leaves its friction and the sensor's noise (0.03 deg rms).
MIN_INPUT_SPAN_MPA = 0.02
MIN_ANGLE_SPAN_DEG = 0.5
#: Samples at the start of a record that fix its rest angle.
_REST_SAMPLES = 20
#: Relative step of the finite-difference Jacobian in the log coordinates.
_DIFF_STEP = 1e-3


@dataclass(frozen=True, eq=False)
class Record:
    """One recorded experiment.

    ``u`` is the differential pressure [MPa] applied at each period, or ``None`` when
    ``p_a``/``p_p`` (the commanded muscle pressures [MPa]) are given instead; ``y`` the
    measured angle [deg]; ``load_kg`` and ``p0_mpa`` describe the rig it was made on.
    """

    name: str
    ts: float
    y: np.ndarray = field(repr=False)
    u: np.ndarray | None = field(default=None, repr=False)
    p_a: np.ndarray | None = field(default=None, repr=False)
    p_p: np.ndarray | None = field(default=None, repr=False)
    load_kg: float = 0.0
    p0_mpa: float | None = None

    @property
    def n(self) -> int:
        return int(self.y.size)

    @property
    def input_span_mpa(self) -> float:
        if self.u is not None:
            return float(np.ptp(self.u))
        return float(0.5 * np.ptp(self.p_p - self.p_a))

    @property
    def rest_deg(self) -> float:
        """The angle before the input first changes (the mean of the first samples)."""
        return float(np.mean(self.y[:min(_REST_SAMPLES, self.n)]))


def load_record(path, *, load_kg: float = 0.0, **columns) -> Record:
    """A record from a CSV, TDMS or rig-log file (the rig log by its header)."""
    path = Path(path)
    if path.is_dir():
        raise DataError(f"record {str(path)!r} is a folder; expected a .csv or .tdms file")
    input_file(path, "record")  # a fifo, a device or a missing file, named
    suffix = path.suffix.lower()
    record_options(suffix, columns)  # an unknown keyword is refused, naming it
    if suffix == ".csv" and _is_rig_log(path):
        rec = load_log(path)
        p0 = rec.meta.get("p0_mpa")
        return Record(path.name, float(rec.meta["ts"]), rec["y_deg"],
                      p_a=rec["p_a_cmd_mpa"], p_p=rec["p_p_cmd_mpa"], load_kg=load_kg,
                      p0_mpa=float(p0) if p0 is not None else None)
    if suffix == ".csv":
        u, y, ts = load_csv(path, **record_options(suffix, columns))
    elif suffix == ".tdms":
        u, y, ts = load_tdms(path, **record_options(suffix, columns))
    else:
        raise DataError(f"unknown record format {suffix!r} of {str(path)!r}; expected .csv "
                        f"(an experiment or a rig log) or .tdms")
    return Record(path.name, float(ts), y, u=u, load_kg=load_kg)


def _is_rig_log(path: Path) -> bool:
    try:
        with path.open(encoding="utf-8-sig") as f:
            header = [h.strip() for h in f.readline().split(",")]
    except (OSError, UnicodeDecodeError):
        return False
    return header[:len(LOG_COLUMNS)] == list(LOG_COLUMNS)


def check_records(records: Sequence[Record], ts: float = PAPER_TS) -> None:
    """DataError naming the record and the figure when a record cannot be fitted:
    another sample time than the plant's, too short, too little excitation, a joint
    that does not move, or non-finite samples."""
    if not records:
        raise DataError("no records to fit")
    for r in records:
        if not math.isclose(r.ts, ts, rel_tol=1e-6):
            raise DataError(f"record {r.name!r} is sampled every {r.ts!r} s; the plant runs "
                            f"at {ts!r} s (resample the record or give the plant's period)")
        arrays = [r.y] + [a for a in (r.u, r.p_a, r.p_p) if a is not None]
        if any(a.shape != r.y.shape for a in arrays):
            raise DataError(f"record {r.name!r}: its columns differ in length")
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise DataError(f"record {r.name!r} has non-finite samples")
        if r.n * r.ts < MIN_RECORD_S:
            raise DataError(f"record {r.name!r} lasts {r.n * r.ts:.3g} s; at least "
                            f"{MIN_RECORD_S:g} s are needed (the dead time and the settling)")
        if r.input_span_mpa < MIN_INPUT_SPAN_MPA:
            raise DataError(f"record {r.name!r} has too little excitation: its input spans "
                            f"{r.input_span_mpa:.3g} MPa, at least {MIN_INPUT_SPAN_MPA:g} "
                            f"MPa are needed")
        span = float(np.ptp(r.y))
        if span < MIN_ANGLE_SPAN_DEG:
            raise DataError(f"record {r.name!r}: the joint moved only {span:.3g} deg; at "
                            f"least {MIN_ANGLE_SPAN_DEG:g} deg are needed to fit the plant")


def simulate(params: PlantParams, record: Record, open_loop: Callable | None = None
             ) -> np.ndarray:
    """The noise-free angle [deg] of the plant driven by the record's input from rest,
    relative to the rest angle (``y[0] = 0``).

    ``open_loop(plant, u)``, if given (:func:`pamsim.fmi.native.open_loop`), steps a
    record of differential pressures on the native rig (the same angles); where it
    returns None, or the record has two pressures, the plant is stepped here."""
    kwargs = {} if record.p0_mpa is None else {"p0_mpa": record.p0_mpa}
    plant = Plant(load_kg=record.load_kg, sensor_noise=False, params=params, ts=record.ts,
                  **kwargs)
    y = None if open_loop is None or record.u is None else open_loop(plant, record.u)
    if y is not None:
        return y
    out = np.empty(record.n)
    out[0] = plant.reset(0.0)
    if record.u is not None:
        step, u = plant.step, record.u
        for k in range(record.n - 1):
            out[k + 1] = step(float(u[k]))
    else:
        step, pa, pp = plant.step_pressures, record.p_a, record.p_p
        for k in range(record.n - 1):
            out[k + 1] = step(float(pa[k]), float(pp[k]))
    return out


def _residual_of(params: PlantParams, records: Sequence[Record],
                 open_loop: Callable | None = None) -> np.ndarray:
    """Simulated minus recorded angle, each record weighted by 1/sqrt(its length).

    A transport delay between two physics steps is simulated at both and the outputs
    interpolated linearly: the fit then sees a smooth function of the delay and can
    move it together with the dynamics it trades against (inertia, lag)."""
    dt = records[0].ts / PHYSICS_SUBSTEPS  # the plant's physics step (all records share ts)
    steps = params.transport_delay_s / dt
    lo = math.floor(steps + 1e-9)
    frac = steps - lo
    weights = [(lo, 1.0 - frac)] + ([(lo + 1, frac)] if frac > 1e-9 else [])
    parts = []
    for r in records:
        sim = np.zeros(r.n)
        for k, w in weights:
            try:
                sim += w * simulate(dataclasses.replace(params, transport_delay_s=k * dt), r,
                                    open_loop)
            except (ValueError, RuntimeError):  # a plant the physics cannot run
                sim += w * 1e3
        parts.append((sim - (r.y - r.rest_deg)) / math.sqrt(r.n))
    return np.concatenate(parts)


#: The fitted coordinates: the calibration's parameters, then the transport delay.
_COORDS = (*FITTED, ("transport_delay_s", "log", 0.05))


def _to_x(params: PlantParams) -> np.ndarray:
    out = []
    for name, kind, _ in _COORDS:
        v = getattr(params, name)
        v = float(v[0] if isinstance(v, tuple) else v)
        out.append(math.log(v) if kind == "log" else math.log(v / (1.0 - v)))
    return np.array(out)


def _from_x(base: PlantParams, x: np.ndarray) -> PlantParams:
    ch = {}
    for (name, kind, _), v in zip(_COORDS, x, strict=True):
        ch[name] = math.exp(v) if kind == "log" else 1.0 / (1.0 + math.exp(-v))
    if "hysteresis_preslip_m" in ch:  # the first element's, the others in proportion
        first = ch["hysteresis_preslip_m"]
        ch["hysteresis_preslip_m"] = tuple(first * r for r in PRESLIP_RATIOS)
    return dataclasses.replace(base, **ch)


def _job(args) -> np.ndarray:
    base, x, records, open_loop = args
    try:
        params = _from_x(base, x)
    except (ArithmeticError, ValueError):  # a step of the search out of any plant's range
        return np.concatenate([np.full(r.n, 1e3 / math.sqrt(r.n)) for r in records])
    return _residual_of(params, records, open_loop)


@dataclass(frozen=True)
class FitResult:
    """The fitted parameters and how well they reproduce the records."""

    params: PlantParams
    rms_deg: dict[str, float]  #: per record, the rms of simulated minus recorded angle
    evaluations: int


def fit_records(records: Sequence[Record], base: PlantParams | None = None, *,
                workers: int = 1, progress: Callable[[str], None] | None = None,
                open_loop: Callable | None = None) -> FitResult:
    """Fit :data:`~pamsim.calibration.evidence.FITTED` and the transport delay to records.

    ``base`` gives the starting values and every parameter not fitted. All are fitted
    together, the delay through the interpolation of :func:`_residual_of`; the delay is
    then rounded to whole physics steps and the others polished at it. ``open_loop``
    steps the evaluations on the native rig where it can (:func:`simulate`).
    """
    from scipy.optimize import least_squares  # heavy: kept off the import path of pamsim

    base = base or PlantParams()
    check_records(records, ts=records[0].ts)
    say = progress or (lambda s: None)
    count = [0]
    dt = records[0].ts / PHYSICS_SUBSTEPS
    pool = WorkerPool(workers) if workers > 1 else None

    def resid_many(jobs):
        count[0] += len(jobs)
        if pool is None:
            return [_job(j) for j in jobs]
        return list(pool.map(_job, jobs))

    def fit(p0: PlantParams, free: int, max_nfev: int) -> PlantParams:
        """Least squares over the first ``free`` coordinates, the rest held."""
        x_all = _to_x(p0)

        def full(xf):
            return np.concatenate([xf, x_all[free:]])

        def fun(xf):
            return resid_many([(p0, full(xf), records, open_loop)])[0]

        def jac(xf):
            h = _DIFF_STEP * np.maximum(1.0, np.abs(xf))
            jobs = [(p0, full(xf + h[i] * np.eye(free)[i]), records, open_loop)
                    for i in range(free)]
            cols = resid_many([(p0, full(xf), records, open_loop)] + jobs)
            return np.column_stack([(c - cols[0]) / h[i] for i, c in enumerate(cols[1:])])

        res = least_squares(fun, x_all[:free], jac=jac, method="trf", x_scale="jac",
                            xtol=1e-6, ftol=1e-9, max_nfev=max_nfev)
        say(f"fit: cost {2 * res.cost:.4g} after {res.nfev} iterations")
        return _from_x(p0, full(res.x))

    try:
        p = fit(base, len(_COORDS), 60)
        whole = max(round(p.transport_delay_s / dt), 0) * dt
        say(f"delay: {whole * 1e3:.0f} ms")
        p = fit(dataclasses.replace(p, transport_delay_s=whole), len(FITTED), 30)
    finally:
        if pool is not None:
            pool.close()
    rms = {}
    for r in records:
        e = simulate(p, r, open_loop) - (r.y - r.rest_deg)
        rms[r.name] = float(np.sqrt(np.mean(e * e)))
    return FitResult(p, rms, count[0])
