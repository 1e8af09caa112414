"""Running one point of a study: a tracking run, its metrics and its status."""

from __future__ import annotations

import dataclasses
import math
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from controllers import SOPDTModel

from ..errors import ConfigError, PhysicsError, SafetyStop
from ..fmi.foreign import FMUMap
from ..fmi.native import native_library, say_fallback, unsupported
from ..laws import is_builtin, make_controller
from ..plant.params import PlantParams
from ..plugins import one_line
from ..signals import is_interruption
from ..studies.track import TrackSpec, track
from ..trajectories import scenario
from ..workers import WorkerPool
from .points import Point, code_version
from .spec import METRIC_COLUMNS, MODEL_KEYS

__all__ = ["run_point", "point_row", "check_controllers", "say_native", "user_code",
           "SATURATED_FRACTION",
           "STATUSES", "FAILED_STATUSES", "RESUMED_STATUSES", "BUILD_TIMEOUT_S"]

#: A point is "saturated" when its input sits on a limit for more than this
#: fraction of the recorded periods (a design choice of this module).
SATURATED_FRACTION = 0.5
#: A point is "diverged" when its RMSTE is no smaller than the RMS of the reference
#: itself: the loop does no better than a joint held at its 0 deg start. It is
#: "error" when the run raised, "crashed" when its worker process died (a signal or
#: an exit inside the controller's code) and "timed_out" when it outlived its time
#: limit (:func:`pamsim.sweeps.plan.point_timeout_s`).
STATUSES = ("ok", "saturated", "diverged", "error", "crashed", "timed_out")
#: The statuses of points that have no result.
FAILED_STATUSES = ("error", "crashed", "timed_out")
#: Points run again when a study resumes (the others with ``--retry-failed``): a crash
#: may have come from outside the point (the out-of-memory killer).
RESUMED_STATUSES = ("crashed",)
#: How long building one user controller before the first point may take [s].
BUILD_TIMEOUT_S = 60.0
#: The plants of this process's last points, reused by the next ones on the same plant.
_PLANTS: dict = {}


def _plant_params(values: Mapping[str, float], base_fields: Mapping[str, Any] | None = None):
    """:class:`pamsim.plant.PlantParams` with the swept ``plant.*`` values over the
    base fields, or ``None`` for the default plant.

    ``transport_delay_s`` and ``hysteresis_scale`` are fields of the same name;
    ``valve_tau_s`` sets the filling time constant ``valve_tau_fill_s`` and scales
    ``valve_tau_exhaust_s`` with it, keeping the plant's exhaust/fill ratio.
    ``load_kg`` and ``p0_mpa`` are arguments of the plant, not fields.
    """
    values = {k: v for k, v in values.items() if k not in ("load_kg", "p0_mpa")}
    if not values and not base_fields:
        return None
    base = PlantParams(**{k: tuple(v) if isinstance(v, list) else v
                          for k, v in (base_fields or {}).items()})
    mapped = {}
    for key, v in values.items():
        if key == "valve_tau_s":
            ratio = base.valve_tau_exhaust_s / base.valve_tau_fill_s
            mapped["valve_tau_fill_s"] = float(v)
            mapped["valve_tau_exhaust_s"] = float(v) * ratio
        else:
            mapped[key] = float(v)
    return dataclasses.replace(base, **mapped)


def _classify(doc: Mapping[str, float]) -> str:
    r = doc["rmste_deg"]
    if not math.isfinite(r) or r >= doc["ref_rms_deg"]:
        return "diverged"
    if doc["sat_frac"] > SATURATED_FRACTION:
        return "saturated"
    return "ok"


def _saturated(u: np.ndarray, limits) -> float:
    """Fraction of the periods on an input limit; NaN when the controller has none that
    pamsim knows (an FMU, a Python controller without u_min and u_max)."""
    if limits is None:
        return math.nan
    lo, hi = limits
    return float(np.mean((u >= hi - 1e-9) | (u <= lo + 1e-9)))


def run_point(point: Point) -> dict[str, Any]:
    """Run one point; return its row (metrics, status and error).

    Never raises for a failing run: the exception is recorded (``status="error"``,
    or ``"diverged"`` when the physics blew up or the safety layer stopped the loop)
    and the study goes on.
    """
    row: dict[str, Any] = {"key": point.key}
    try:
        if point.code and point.code != code_version():
            raise ConfigError(f"this worker's sources (code {code_version()}) differ from "
                              f"the ones the study was expanded with ({point.code}); "
                              f"install the same pamsim on the workers")
        model = SOPDTModel(**point.model)
        fmu_map = FMUMap(**point.fmu_map) if point.fmu_map else None
        spec = TrackSpec(scenario=point.scenario, controller=point.controller,
                         load_kg=float(point.plant_params.get("load_kg", 0.0)),
                         cycles=point.cycles, warmup_cycles=point.warmup_cycles,
                         plant=point.plant,
                         params=_plant_params(point.plant_params, point.base_params),
                         seed=point.seed, gains=dict(point.gains), gains_name="sweep",
                         model=model, p0_mpa=point.plant_params.get("p0_mpa"),
                         fmu_map=fmu_map, engine="auto")
        res = track(spec, plants=_PLANTS)
        doc, rec = res.document, res.record
        w = int(rec.meta["warmup_steps"])
        u = rec["u_mpa"][w:]
        ref = rec["ref_deg"][w:]
        row.update({k: float(doc[k]) for k in METRIC_COLUMNS[:6]})
        row["sat_frac"] = _saturated(u, rec.meta.get("u_limits_mpa"))
        row["ref_rms_deg"] = float(np.sqrt(np.mean(ref * ref)))
        row["status"] = _classify(row)
        row["error"] = ""
    except (PhysicsError, SafetyStop) as exc:
        row.update(status="diverged", error=f"{type(exc).__name__}: {exc}")
    except BaseException as exc:  # noqa: BLE001 - a failed point is data, the study goes on
        if is_interruption(exc):  # Ctrl-C or a signal, not the point's own exception
            raise
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" ({Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
        row.update(status="error", error=f"{one_line(exc)}{where}")
    return row


def user_code(point: Point) -> bool:
    """The point runs code pamsim did not write (a ``python:`` law, a foreign FMU): its
    process is not used for another point after it."""
    return not is_builtin(point.controller)


def say_native(points) -> None:
    """Say once, before the workers start, when the native loop cannot take the plant
    of the study's points (they then run on the Python loop, and the workers, forked
    after this, do not say it again)."""
    p = next((p for p in points if p.plant == "mujoco" and is_builtin(p.controller)), None)
    if p is None or native_library() is None:
        return
    reason = unsupported(_plant_params(p.plant_params, p.base_params) or PlantParams())
    if reason:
        say_fallback(reason)


def check_controllers(points) -> int:
    """Build each distinct controller of ``points`` once (its name, gains and FMU map,
    on the point's design model and period): ConfigError naming the first that cannot
    be built, before any point runs. Returns how many were checked.

    A bad gain, a ``python:`` module that does not import or an FMU that does not open
    is then one error at the start, not the same error in every point.
    """
    seen: dict[str, Point] = {}
    for p in points:
        key = repr((p.controller, sorted(p.gains.items()), sorted(p.fmu_map.items())))
        seen.setdefault(key, p)
    builtin = [p for p in seen.values() if is_builtin(p.controller)]
    user = [p for p in seen.values() if not is_builtin(p.controller)]
    for p in builtin:
        _build_one(p)
    if user:  # user code: in a worker process each, where a crash or a hang is said
        with WorkerPool(1) as pool:
            for i, out in pool.imap_unordered(_build_one, user, timeout_s=BUILD_TIMEOUT_S,
                                              retire=lambda p: True):
                if out.status == "raised":
                    raise out.error
                if out.status != "done":
                    raise ConfigError(f"controller {user[i].controller}: building it, its "
                                      f"process {out.detail}")
    return len(seen)


def _build_one(p: Point) -> None:
    """Build (and close) the controller of ``p``; ConfigError naming it if it fails."""
    fmu_map = FMUMap(**p.fmu_map) if p.fmu_map else None
    gains = ", ".join(f"{k}={v!r}" for k, v in p.gains.items())
    try:
        ctl = make_controller(p.controller, SOPDTModel(**p.model), dict(p.gains),
                              fmu_map=fmu_map, period_s=scenario(p.scenario).period_s)
    except ValueError as exc:  # ConfigError, ParameterError
        text = str(exc)
        if text.startswith(f"{p.controller}: "):  # a python: error names it already
            text = text[len(p.controller) + 2:]
        raise ConfigError(f"controller {p.controller}"
                          f"{f' with {gains}' if gains else ''}: {text}") from None
    close = getattr(ctl, "close", None)
    if callable(close):
        close()


def point_row(point: Point, result: Mapping[str, Any]) -> dict[str, Any]:
    """The CSV row of a point and its result."""
    row = {"key": point.key, "index": point.index, "sample": point.sample,
           "scenario": point.scenario, "controller": point.controller,
           "plant": point.plant, "code": point.code, "cycles": point.cycles,
           "warmup_cycles": point.warmup_cycles, "seed": point.seed}
    row.update(point.axes)
    for k in MODEL_KEYS:
        row[f"model.{k}"] = point.model[k]
    try:
        row["model.dc_gain"] = SOPDTModel(**point.model).dc_gain
    except ValueError:
        row["model.dc_gain"] = math.nan
    row["model_rejections"] = point.model_rejections
    for k in METRIC_COLUMNS:
        row[k] = result.get(k, math.nan)
    row["status"] = result.get("status", "error")
    row["error"] = result.get("error", "")
    return row
