"""The control loop shared by simulation and the real rig.

An actuator is anything with the small :class:`ActuatorIO` protocol: read the
measured angle, write the two muscle pressures (which also advances time by one
control period: the physics steps, or the DAQ waits for its next sample clock),
close. :class:`SimIO` gives a plant that protocol; the DAQ adapter in
``pamsim.rig`` is the other implementation. :func:`run_loop` drives any
:class:`Controller` (``preview``, ``ts``, ``step(y, ref_ahead)``, ``reset``, and the
optional ``last``) through it; both protocols are declared in :mod:`pamsim.protocols`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .checks import check_run_length
from .errors import ConfigError, PamsimError, shown
from .outputs import replacing
from .pressure import P0_MPA, P_MAX_MPA, split
from .protocols import ActuatorIO, Controller, as_actuator, as_controller
from .trajectories import Trajectory

__all__ = ["ActuatorIO", "Controller", "SimIO", "RunRecord", "run_loop", "CORE_COLUMNS",
           "attach_partial", "partial_record", "partial_plant", "NonFiniteOutput"]

#: Columns every run records, in this order (units in the names' suffixes).
CORE_COLUMNS = ("t_s", "ref_deg", "y_deg", "u_mpa", "p_a_cmd_mpa", "p_p_cmd_mpa",
                "e_k_deg", "s_k_deg", "p_hat_deg")


class NonFiniteOutput(PamsimError, RuntimeError):
    """A controller returned something other than a finite differential pressure."""

    def __init__(self, controller, k: int, ts: float, y: float, ref: float, u) -> None:
        name = controller.name or type(controller).__name__
        super().__init__(f"the controller {name} returned u = {shown(u)} MPa at period {k} "
                         f"(t = {k * ts:.6g} s, y = {y:.6g} deg, reference {ref:.6g} deg), "
                         f"not a finite differential pressure: its arithmetic overflowed "
                         f"(a gain near the float range, 1.8e308, does this)")


class SimIO(ActuatorIO):
    """:class:`ActuatorIO` over a plant with ``reset``, ``measure``/``step_pressures``.

    ``extra()`` returns the plant's ``state`` (true angle, pressures, forces...) for
    logging; the rig has only what its sensors give.

    Parameters
    ----------
    plant : Plant, LinearPlant or FMUPlant
        The plant (``ts``, ``reset(theta0_deg)``, ``step_pressures(p_a, p_p)``,
        ``state``; ``p0_mpa`` and ``p_max_mpa`` if it has them).
    theta0_deg : float
        The angle the plant is reset to [deg].
    """

    def __init__(self, plant, theta0_deg: float = 0.0) -> None:
        self.plant = plant
        self.ts = plant.ts
        self.p0_mpa = getattr(plant, "p0_mpa", P0_MPA)
        self.p_max_mpa = getattr(plant, "p_max_mpa", P_MAX_MPA)
        self._y = plant.reset(theta0_deg)

    def read(self) -> float:
        return self._y

    def write(self, p_anterior_mpa: float, p_posterior_mpa: float) -> None:
        self._y = self.plant.step_pressures(p_anterior_mpa, p_posterior_mpa)

    def extra(self) -> dict[str, float]:
        return self.plant.state  # a new dict every call

    def close(self) -> None:
        pass


@dataclass
class RunRecord:
    """One closed-loop run: a column per signal, one row per control period.

    Parameters
    ----------
    columns : dict of str to numpy.ndarray
        The signals, units in their names' suffixes (:data:`CORE_COLUMNS` first).
    meta : dict
        What the run was (``ts`` [s], ``preview``, ``n_steps``, the scenario...).
    """

    columns: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.columns["t_s"].size)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def ts(self) -> float:
        """The control period [s]."""
        return float(self.meta["ts"])

    def to_csv(self, path) -> None:
        """Every column, one row per period; written whole or not at all."""
        names = list(self.columns)
        data = np.column_stack([self.columns[n] for n in names])
        with replacing(path) as tmp:
            np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="",
                       fmt="%.10g")

    def head(self, n: int, reason: str) -> RunRecord:
        """The first ``n`` periods, marked partial with ``reason`` in ``meta``."""
        meta = {**self.meta, "partial": True, "stop_reason": reason, "periods_done": n}
        return RunRecord({k: v[:n].copy() for k, v in self.columns.items()}, meta)


def _describe(exc: BaseException) -> str:
    if isinstance(exc, KeyboardInterrupt):
        return f"stopped by {exc.args[0]}" if exc.args else "interrupted (Ctrl-C)"
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def attach_partial(exc: BaseException, record: RunRecord | None = None,
                   plant=None) -> None:
    """Keep what a failed or stopped run did on its exception: the record of the periods
    it finished (made partial, with the exception as its reason) and the plant."""
    try:
        if record is not None and getattr(exc, "pamsim_partial", None) is None:
            exc.pamsim_partial = record
        if plant is not None:
            exc.pamsim_plant = plant
    except AttributeError:  # an exception type without attributes: nothing kept
        pass


def partial_record(exc: BaseException) -> RunRecord | None:
    """The periods a run finished before ``exc`` ended it (None if it kept none)."""
    return getattr(exc, "pamsim_partial", None)


def partial_plant(exc: BaseException):
    """The plant of the run ``exc`` ended (for a recording's 3D scene), or None."""
    return getattr(exc, "pamsim_plant", None)


def _check_run(controller, io, n_steps: int, warmup_steps: int, p0_mpa, p_max_mpa):
    """The run's arguments checked; ``(p0, p_max, write_differential or None)``."""
    if not math.isclose(controller.ts, io.ts, rel_tol=1e-9):
        raise ConfigError(f"controller ts={controller.ts!r} s does not match the actuator's "
                          f"ts={io.ts!r} s")
    if n_steps < 1:
        raise ConfigError(f"n_steps must be >= 1, got {n_steps!r}")
    if not 0 <= warmup_steps < n_steps:
        raise ConfigError(f"warmup_steps must be in [0, n_steps={n_steps}), got {warmup_steps!r}")
    if p0_mpa is None:
        p0_mpa = io.p0_mpa
    if p_max_mpa is None:
        p_max_mpa = io.p_max_mpa
    split(0.0, p0_mpa, p_max_mpa)  # P0 and the range checked once, not every period
    write_u = io.write_differential
    if write_u is not None and (p0_mpa, p_max_mpa) != (io.p0_mpa, io.p_max_mpa):
        raise ConfigError(f"this actuator splits eq. 3 itself with P0 = {io.p0_mpa!r} MPa and "
                          f"range {io.p_max_mpa!r} MPa; the loop's are {p0_mpa!r}, "
                          f"{p_max_mpa!r} MPa")
    return p0_mpa, p_max_mpa, write_u


def run_loop(controller: Controller, io: ActuatorIO, reference: Trajectory, n_steps: int,
             *, p0_mpa: float | None = None, p_max_mpa: float | None = None,
             warmup_steps: int = 0, meta: dict[str, Any] | None = None,
             on_step: Callable[[int, dict[str, float]], None] | None = None,
             record_extra: bool = True) -> RunRecord:
    """Run ``n_steps`` control periods and record them.

    At period k the loop reads ``y_k``, gives the controller ``r_{k+preview}``,
    splits ``u_k`` by eq. 3 and writes the pressures, which brings the actuator to
    k+1. Row k of the record holds ``y_k``, ``r_k`` and ``u_k``; ``e = r_k - y_k`` is
    the tracking error the metrics use.

    An exception from ``on_step`` or from the controller ends the run, ``io.close()``
    is always called, and the periods finished before it stay on the exception
    (:func:`partial_record`). An actuator that splits eq. 3 itself (the rig FMU's
    ``write_differential``) gets ``u_k`` instead, with its own P0 and range.

    Parameters
    ----------
    controller : Controller
        ``preview``, ``ts`` and ``step(y_deg, ref_ahead_deg)``; its ``last``
        (:class:`controllers.StepInfo`) fills the e, S and p_hat columns.
    io : ActuatorIO
        The actuator, simulated or real; its ``ts`` must equal the controller's.
    reference : Trajectory
        The reference, sampled at ``io.ts``.
    n_steps : int
        Control periods to run.
    p0_mpa : float, optional
        Nominal pressure of eq. 3 [MPa] (default the actuator's own, else Table 1's).
    p_max_mpa : float, optional
        The valves' upper pressure [MPa] (default the actuator's own, else the valve's
        range).
    warmup_steps : int
        The first rows, recorded but marked in ``meta`` so that the metrics leave
        them out (:func:`pamsim.metrics.of_record`).
    meta : dict, optional
        Added to the record's ``meta``.
    on_step : callable, optional
        ``on_step(k, row)`` after each period (the rig's logger and safety checks hook
        in there).
    record_extra : bool
        Record the actuator's ``extra()`` columns too.

    Returns
    -------
    RunRecord
        One row per period, ``meta`` with ``ts``, ``preview``, ``n_steps``, ``sim_s``
        and ``wall_s``.
    """
    controller, io = as_controller(controller), as_actuator(io)
    eq3, ref, head, run_meta = _prepare(controller, io, reference, n_steps, warmup_steps,
                                        p0_mpa, p_max_mpa, meta)
    extra_fn = io.extra if record_extra else None
    return _record(controller, io, ref, n_steps, eq3, extra_fn, on_step, head, run_meta)


def _record(controller, io, ref, n_steps: int, eq3, extra_fn, on_step, head: dict,
            run_meta: dict) -> RunRecord:
    """The periods run and recorded; ``io`` closed whatever happens, and an exception
    carries the periods finished before it (:func:`partial_record`)."""
    rows: list[tuple] = []
    extras: list[dict] = []
    wall0 = time.perf_counter()
    at = [0]  # the period an exception ended the run in
    try:
        _periods(controller, io, ref, n_steps, eq3, rows, extras, extra_fn, on_step, at)
    except BaseException as exc:  # the periods before it are kept, marked partial
        whole = RunRecord(_columns(rows[:at[0]], extras[:at[0]], ref, n_steps, io.ts),
                          {**head, **run_meta})
        attach_partial(exc, whole.head(at[0], _describe(exc)))
        raise
    finally:
        io.close()
    info = {**head, "sim_s": n_steps * io.ts, "wall_s": time.perf_counter() - wall0,
            **run_meta}
    return RunRecord(_columns(rows, extras, ref, n_steps, io.ts), info)


def _prepare(controller, io, reference: Trajectory, n_steps: int, warmup_steps: int,
             p0_mpa, p_max_mpa, meta):
    """:func:`run_loop`'s inputs checked: eq. 3's (P0, p_max, write_u), the reference's
    samples, the record's first ``meta`` keys and the run's own."""
    p0_mpa, p_max_mpa, write_u = _check_run(controller, io, n_steps, warmup_steps, p0_mpa,
                                            p_max_mpa)
    ts, preview = io.ts, int(controller.preview)
    check_run_length(n_steps + preview, ts, f"{n_steps} periods and a preview of {preview}")
    ref = reference.samples(ts, n_steps, preview)
    run_meta = {"warmup_steps": warmup_steps, "p0_mpa": p0_mpa, "p_max_mpa": p_max_mpa,
                "reference": reference.name, **(meta or {})}
    head = {"ts": ts, "preview": preview, "n_steps": n_steps}
    return (p0_mpa, p_max_mpa, write_u), ref, head, run_meta


#: The per-period columns of a row, in the order :func:`_periods` records them.
_ROW = ("y_deg", "u_mpa", "p_a_cmd_mpa", "p_p_cmd_mpa", "e_k_deg", "s_k_deg", "p_hat_deg")


def _periods(controller, io, ref, n_steps: int, eq3, rows: list, extras: list, extra_fn,
             on_step, at: list) -> None:
    """The loop itself: one row per period appended to ``rows`` (the plant's state
    before its step to ``extras``); rows are tuples, made into columns once at the end
    (cheaper than writing ten arrays every period). ``at[0]`` is the period an exception
    ended the loop in: the periods before it are the finished ones."""
    p0, p_max, write_u = eq3
    ts, preview, nan = io.ts, int(controller.preview), math.nan
    read, write, step = io.read, io.write, controller.step
    append, keep = rows.append, extras.append
    ref_list = ref.tolist()
    k = 0
    try:
        for k in range(n_steps):
            y = read()
            u = step(y, ref_list[k + preview])
            if type(u) is float and u - u == 0.0:  # a finite float: eq. 3 as pressure.split
                p_a = min(max(p0 - u, 0.0), p_max)
                p_p = min(max(p0 + u, 0.0), p_max)
            else:
                try:
                    p_a, p_p = split(u, p0, p_max)
                except ConfigError:  # u is not a finite number: say whose and when
                    raise NonFiniteOutput(controller, k, ts, y, ref_list[k + preview],
                                          u) from None
                u = float(u)  # a numpy scalar or a 0-d array: recorded as its value
            info = controller.last
            if info is not None:
                append((y, u, p_a, p_p, info.e_k, info.S_k, info.p_hat_k))
            else:
                append((y, u, p_a, p_p, nan, nan, nan))
            if extra_fn is not None:  # the plant's state at k, before the pressures act
                keep(extra_fn())
            if write_u is None:
                write(p_a, p_p)
            else:
                write_u(u)
            if on_step is not None:
                on_step(k, _row(k, ts, ref_list[k], rows[-1]))
    except BaseException:
        at[0] = k
        raise


def _row(k: int, ts: float, ref: float, row: tuple) -> dict[str, float]:
    """Period ``k`` as ``on_step`` gets it: the core columns as floats."""
    return {"t_s": k * ts, "ref_deg": float(ref),
            **{name: float(np.float64(v)) for name, v in zip(_ROW, row, strict=True)}}


def _columns(rows: list, extras: list, ref, n_steps: int, ts: float) -> dict:
    """The record's columns from the rows of the periods run (zeros after them, as a
    run that stopped leaves them), then the actuator's extra ones."""
    cols = {"t_s": np.arange(n_steps) * ts, "ref_deg": np.array(ref[:n_steps], dtype=float)}
    table = np.zeros((n_steps, len(_ROW)))
    if rows:
        table[:len(rows)] = rows
    cols.update({name: table[:, i].copy() for i, name in enumerate(_ROW)})
    return _merged(cols, _extra_columns(extras, n_steps))


def _extra_columns(extras: list, n_steps: int) -> dict[str, np.ndarray]:
    """The actuator's extra columns (NaN where a period did not give a value)."""
    if not extras:
        return {}
    keys = tuple(extras[0])
    if all(tuple(values) == keys for values in extras):  # the plant's: the same every period
        table = np.full((n_steps, len(keys)), math.nan)
        table[:len(extras)] = [tuple(values.values()) for values in extras]
        return {key: table[:, i].copy() for i, key in enumerate(keys)}
    extra_cols: dict[str, np.ndarray] = {}
    for k, values in enumerate(extras):
        _record_extra(extra_cols, values, k, n_steps)
    return extra_cols


def _record_extra(extra_cols: dict, values: dict, k: int, n_steps: int) -> None:
    for key, value in values.items():
        col = extra_cols.get(key)
        if col is None:
            col = extra_cols[key] = np.full(n_steps, math.nan)
        col[k] = value


def _merged(cols: dict, extra_cols: dict) -> dict:
    """The loop's columns, then the actuator's extra ones (the plant's own view of the
    command lags the loop's by a period: the loop's are kept)."""
    cols.update({k: v for k, v in extra_cols.items() if k not in cols})
    return cols
