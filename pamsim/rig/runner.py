"""Running a controller on the rig (or on the simulated plant behind the same layers).

:func:`run_rig` puts the safety layer and the crash-safe logger around any
actuator (the DAQ adapter or a paced simulated plant, :func:`build_dry_io`) and
runs the loop; :func:`calibrate` is the two-point potentiometer calibration.
"""

from __future__ import annotations

import math
import sys
import time
from datetime import UTC, datetime

import numpy as np

from ..errors import ConfigError, SafetyStop
from ..isolation import controller
from ..laws import FMU_PREFIX, is_builtin
from ..loop import SimIO, partial_record, run_loop
from ..plant.linear import LinearPlant
from ..plant.mujoco_plant import Plant
from ..protocols import as_actuator
from ..signals import Terminated
from .clock import PacedIO, SoftwareClock
from .logger import CsvLogger
from .safety import GuardedController, SafetyLayer

__all__ = ["build_controller", "build_dry_io", "dry_plant", "calibrate", "run_rig",
           "vent_outcome", "EXIT_SAFETY_STOP",
           "MIN_CALIBRATION_DV", "DEFAULT_CALIBRATION_SAMPLES", "DRY_PLANTS"]

#: Exit code of a run the safety layer stopped.
EXIT_SAFETY_STOP = 3
#: Smallest potentiometer voltage difference between the two calibration angles [V]:
#: less than this is noise or a sensor that did not move.
MIN_CALIBRATION_DV = 0.05
#: Samples averaged per calibration angle by default (1 s at 5 ms).
DEFAULT_CALIBRATION_SAMPLES = 200
#: Plants of a dry run: the physics plant, the design model, or auto (physics).
DRY_PLANTS = ("auto", "linear", "physics")


def build_controller(spec: str, cfg, params: dict | None = None, fmu_map=None,
                     period_s: float | None = None, step_timeout_s: float | None = None):
    """A controller by name (:func:`pamsim.laws.make_controller`), designed on the
    config's model and told the reference's period ``period_s``. A built-in law and one
    of pamsim's FMUs are limited to what the valves can give around the config's P0
    (unless ``params`` sets u_min, u_max); a Python controller or a mapped FMU gets its
    own ``params`` only, and the safety layer clamps what it asks for. With
    ``step_timeout_s`` a ``python:`` or ``fmu:`` controller runs in a process of its
    own (:mod:`pamsim.isolation`): its crash, exit or hang ends the run, vented."""
    span = cfg.safety.p_max_mpa - cfg.safety.p0_mpa
    name = spec.strip()
    if is_builtin(name.lower()):
        name = name.lower()
    params = dict(params or {})
    if is_builtin(name) or (name.startswith(FMU_PREFIX) and fmu_map is None):
        params = {"u_min": -span, "u_max": span, **params}
        return controller(name, cfg.model, params, p0_mpa=cfg.safety.p0_mpa,
                          period_s=period_s, step_timeout_s=step_timeout_s,
                          valve_max_mpa=cfg.safety.p_max_mpa)
    return controller(name, cfg.model, params, fmu_map=fmu_map, period_s=period_s,
                      step_timeout_s=step_timeout_s, valve_max_mpa=cfg.safety.p_max_mpa)


def dry_plant(cfg, plant: str = "auto", params=None):
    """The simulated plant of a dry run: the MuJoCo plant at the config's P0 and ``ts``
    (``"auto"``, ``"physics"``; ``params``, a :class:`~pamsim.plant.PlantParams`, sets
    its parameters) or the config's design model (``"linear"``)."""
    if plant not in DRY_PLANTS:
        raise ConfigError(f"unknown dry-run plant {plant!r}; expected {', '.join(DRY_PLANTS)}")
    if plant in ("auto", "physics"):
        return Plant(p0_mpa=cfg.safety.p0_mpa, ts=cfg.ts, params=params)
    return LinearPlant(cfg.model)


def build_dry_io(cfg, plant="auto", pacing: bool = True, params=None):
    """A simulated plant behind the loop protocol, paced like the rig unless told not to.

    ``plant`` is a plant, or the name of one for :func:`dry_plant` (with ``params``)."""
    io = SimIO(dry_plant(cfg, plant, params) if isinstance(plant, str) else plant)
    if pacing:
        return PacedIO(io, SoftwareClock(cfg.ts, cfg.loop.overrun_tolerance_s))
    return io


def _extra_names(io) -> list[str]:
    if io.extra_names is not None:
        return list(io.extra_names)
    try:
        return list(io.extra())
    except Exception:  # noqa: BLE001 - extras are optional
        return []


def run_rig(cfg, trajectory, controller, base_io, n_steps: int, log_path=None,
            meta: dict | None = None):
    """Run ``controller`` on ``base_io`` behind the safety layer, logging every period.

    Returns ``(record, safety, stop)`` where ``stop`` is the :class:`SafetyStop` that
    ended the run early (``record`` then holds the periods before it, marked partial),
    or None. The log must be a new file. Any other end (an exception, Ctrl-C, SIGTERM,
    a refusal before the first period) vents through the safety layer, closes
    ``base_io``, writes the log's footer (``status`` ``interrupted``, ``terminated`` or
    ``error: ...``) and raises, the vent's outcome on the exception
    (:func:`vent_outcome`). The footer says whether the valves were vented (``vented``)
    and what failed (``vent_errors``).
    """
    base_io = as_actuator(base_io)
    safety = SafetyLayer(base_io, cfg)
    logger = None
    status = "completed"
    try:
        ctl = GuardedController(controller, safety)
        info = {**_run_info(cfg, trajectory, n_steps, base_io), **(meta or {})}
        if log_path is not None:  # a new file: the log of an earlier run is never replaced
            logger = CsvLogger(log_path, extra_columns=_extra_names(base_io),
                               flush_interval_s=cfg.log.flush_interval_s,
                               fsync=cfg.log.fsync, meta=info, replace=False)
        record, stop, status = _run_logged(cfg, trajectory, ctl, safety, base_io, n_steps,
                                           info, logger)
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM / SIGHUP (Terminated)
        status = "terminated" if isinstance(exc, Terminated) else "interrupted"
        _note_vent(exc, safety, base_io)
        raise
    except BaseException as exc:
        status = f"error: {type(exc).__name__}: {exc}"
        _note_vent(exc, safety, base_io)
        raise
    finally:
        safety.close()  # vents and closes base_io, if the loop did not (idempotent)
        if logger is not None:
            _close_log(logger, safety, base_io, status)
    return record, safety, stop


def _run_logged(cfg, trajectory, ctl, safety, base_io, n_steps: int, info: dict, logger):
    """``(record, stop, status)`` of the loop run with every period logged."""
    last: dict[str, float] = {}
    ref = trajectory.samples(cfg.ts, n_steps + 1)

    def on_step(k: int, row: dict[str, float]) -> None:
        last["k"] = k
        if logger is None:
            return
        p_a, p_p = safety.last_command
        out = {"t": row["t_s"], "ref": row["ref_deg"], "y": row["y_deg"], "u": row["u_mpa"],
               "p_a": p_a, "p_p": p_p, "flags": safety.flags,
               "u_applied": 0.5 * (p_p - p_a), "e_k": row["e_k_deg"],
               "s_k": row["s_k_deg"], "p_hat": row["p_hat_deg"],
               "late_ms": 1e3 * float(base_io.last_late_s)}
        out.update(safety.extra_at_write)
        logger.append(out)

    try:
        record = run_loop(ctl, safety, trajectory, n_steps, p0_mpa=cfg.safety.p0_mpa,
                          p_max_mpa=cfg.safety.p_max_mpa, meta=info, on_step=on_step)
    except SafetyStop as exc:
        if logger is not None:
            _log_vented(logger, safety, cfg.ts, ref, last.get("k", -1) + 1)
        return partial_record(exc), exc, "safety_stop"  # the periods before the stop
    return record, None, "completed"


def vent_outcome(exc: BaseException) -> tuple[bool, list[str]]:
    """``(vented, errors)`` of the rig run ``exc`` ended: whether the valves' last vent
    succeeded and what failed venting or closing (``(True, [])`` when not said)."""
    return getattr(exc, "pamsim_vented", True), list(getattr(exc, "pamsim_vent_errors", []))


def _vent_errors(safety, base_io) -> list[str]:
    return list(safety.vent_errors) + list(getattr(base_io, "close_errors", []))


def _note_vent(exc: BaseException, safety, base_io) -> None:
    """The vent's outcome on ``exc`` (:func:`vent_outcome`), the valves vented first."""
    safety.close()
    try:
        exc.pamsim_vented = safety.vented
        exc.pamsim_vent_errors = _vent_errors(safety, base_io)
    except AttributeError:  # an exception type without attributes: nothing kept
        pass


def _run_info(cfg, trajectory, n_steps: int, base_io) -> dict:
    """The run's description for the log's header and the record's meta."""
    return {"ts": cfg.ts, "reference": trajectory.name, "n_steps": n_steps,
            "config": cfg.source, "p0_mpa": cfg.safety.p0_mpa,
            "p_max_mpa": cfg.safety.p_max_mpa, "safe_state": cfg.safety.safe_state,
            "pacing": base_io.pacing,
            "started_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")}


def _log_vented(logger, safety, ts: float, ref, k: int) -> None:
    """The log's row of period ``k``, the state after a safety stop (when the last
    measurement is finite and the reference has the period): the vented state, or the
    last command when the vent failed (the flags then lack ``vented``)."""
    if math.isfinite(safety.last_y) and k < ref.size:
        p_a, p_p = safety.last_command
        # what the valves hold: the vented state is the same pressure in both, u = 0
        logger.append({"t": k * ts, "ref": ref[k], "y": safety.last_y, "u": 0.5 * (p_p - p_a),
                       "p_a": p_a, "p_p": p_p, "flags": safety.stop_flags,
                       "u_applied": 0.5 * (p_p - p_a)})


def _close_log(logger, safety, base_io, status: str) -> None:
    """The log's footer: how the run ended, the safety layer's stop and the timing."""
    stats = base_io.timing_stats
    logger.close({"status": status, "stop_reason": safety.stop_reason,
                  "stop_flags": safety.stop_flags, "vent_count": safety.vent_count,
                  "vented": safety.vented, "vent_errors": _vent_errors(safety, base_io),
                  "timing": stats.as_dict() if stats is not None else {},
                  "ended_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")})


def calibrate(io, angles: tuple[float, float], samples: int, prompt=input,
              out=sys.stdout) -> tuple[float, float, tuple[float, float]]:
    """Two-point calibration: ``(scale_deg_per_v, offset_deg, (v1, v2))``.

    For each angle, ``prompt`` asks the user to hold the joint there, then
    ``samples`` potentiometer readings are averaged.
    """
    if samples < 1:
        raise ConfigError(f"--samples must be >= 1, got {samples!r}")
    a1, a2 = angles
    if math.isclose(a1, a2):
        raise ConfigError(f"the two calibration angles must differ, got {a1!r} and {a2!r}")
    volts = []
    for angle in angles:
        prompt(f"Move the joint to {angle:g} deg, hold it, and press Enter: ")
        v = []
        for _ in range(samples):
            v.append(io.read_volts())
            time.sleep(io.ts)
        v = np.asarray(v)
        if not np.all(np.isfinite(v)):
            raise ConfigError(f"non-finite potentiometer readings at {angle:g} deg")
        print(f"  {angle:g} deg: {v.mean():.5f} V (std {v.std():.5f} V, {samples} samples)",
              file=out)
        volts.append(float(v.mean()))
    v1, v2 = volts
    if abs(v2 - v1) < MIN_CALIBRATION_DV:
        raise ConfigError(f"the potentiometer moved only {abs(v2 - v1):.4f} V between "
                          f"{a1:g} and {a2:g} deg (< {MIN_CALIBRATION_DV} V): is it wired "
                          f"and coupled to the joint?")
    scale = (a2 - a1) / (v2 - v1)
    offset = a1 - scale * v1
    return scale, offset, (v1, v2)
