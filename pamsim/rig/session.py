"""A whole rig run as one call: ``pamsim rig run`` without the command line.

:func:`run_on_rig` reads the rig's configuration, builds the controller (a user's in a
process of its own), opens the target (the NI-DAQmx rig after the operator's go, or a
dry run on a simulated plant), runs it behind the safety layer and the crash-safe log
(:func:`~pamsim.rig.runner.run_rig`) and returns what happened, the metrics included.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..checks import check_run_length, check_timeout
from ..errors import ConfigError, PamsimError
from ..loop import RunRecord, attach_partial, partial_record
from ..metrics import mte, rmste
from ..trajectories import DEFAULT_CYCLES, scenario
from .config import RigConfig, load_config
from .daq import NIDaqIO
from .runner import DRY_PLANTS, build_controller, build_dry_io, dry_plant, run_rig, vent_outcome

__all__ = ["run_on_rig", "RigResult", "DryRun", "RigFailure", "RIG_STEP_TIMEOUT_S",
           "vent_said"]

#: How long one step of a user's controller may take on the rig (or a dry run) before
#: the run is ended and vented [s]: the valves hold their last command at most this
#: long. A step takes microseconds; half a second also covers a loaded machine.
RIG_STEP_TIMEOUT_S = 0.5


class RigFailure(PamsimError, RuntimeError):
    """The run started and failed (NI-DAQmx or pamsim during the run); the valves were
    vented first."""


@dataclass(frozen=True)
class DryRun:
    """A dry run: the whole loop, configuration and safety included, on a simulated
    plant instead of the DAQ.

    Parameters
    ----------
    plant : {"auto", "physics", "linear"}
        The MuJoCo plant (auto, physics) or the design model.
    params : PlantParams, optional
        The MuJoCo plant's parameters.
    pacing : bool
        Run in real time, as the rig does.
    """

    plant: str = "auto"
    params: Any = None
    pacing: bool = True

    def __post_init__(self) -> None:
        if self.plant not in DRY_PLANTS:
            raise ConfigError(f"unknown dry-run plant {self.plant!r}; expected "
                              f"{', '.join(DRY_PLANTS)}")
        if self.params is not None and self.plant == "linear":
            raise ConfigError("plant parameters set the MuJoCo plant; the linear plant is "
                              "the design model")


@dataclass(frozen=True)
class RigResult:
    """What :func:`run_on_rig` did.

    Parameters
    ----------
    record : RunRecord
        Every period run (those before a safety stop, marked partial, after one).
    stop : SafetyStop or None
        The stop that ended the run early, or None.
    target : str
        What ran: ``"rig (software pacing)"``, ``"dry run on Plant"``...
    log_path : Path or None
        The log written.
    warnings : list of str
        Problems met venting or closing (check the valves by hand).
    timing : dict or None
        The run's timing (periods, overruns, late mean and max [ms]), None unpaced.
    plant : object or None
        The simulated plant of a dry run (for a recording's 3D scene).
    safe_state : str
        What the valves were vented to.
    vented : bool
        Whether the valves' last vent succeeded (False: they may still be pressurised).
    """

    record: RunRecord
    stop: Any
    target: str
    log_path: Path | None
    warnings: list[str] = field(default_factory=list)
    timing: dict[str, Any] | None = None
    plant: Any = None
    safe_state: str = ""
    vented: bool = True

    @property
    def rmste_deg(self) -> float:
        """The run's RMSTE [deg] (Section 4.1)."""
        return rmste(self.record["ref_deg"], self.record["y_deg"])

    @property
    def mte_deg(self) -> float:
        """The run's MTE [deg] (Section 4.1)."""
        return mte(self.record["ref_deg"], self.record["y_deg"])


def _open(cfg: RigConfig, dry_run: DryRun | None, confirm):
    """``(io, target, plant)``, or None when the operator said no."""
    if dry_run is not None:
        plant = dry_plant(cfg, dry_run.plant, dry_run.params)
        io = build_dry_io(cfg, plant, pacing=dry_run.pacing)
        return io, f"dry run on {type(plant).__name__}", plant
    if not cfg.calibration.calibrated:
        raise ConfigError(f"{cfg.source}: the potentiometer is not calibrated; run "
                          f"'pamsim rig calibrate --config {cfg.source}' first")
    # the driver and the channels first (the valves held at the safe state), so that a
    # missing driver is said before the operator is asked
    base = NIDaqIO(cfg)
    try:
        go = confirm is None or confirm(cfg)
    except BaseException:
        base.close()
        raise
    if not go:
        base.close()
        return None
    note = f"; {base.pacing_note}" if base.pacing_note else ""
    return base, f"rig ({base.pacing} pacing{note})", None


def _is_daq_error(exc: BaseException) -> bool:
    return type(exc).__module__.split(".")[0] == "nidaqmx"


def vent_said(safe_state: str, vented: bool, errors: list[str]) -> str:
    """What a run's end says of the valves: vented to ``safe_state``, or NOT vented
    (with the last of ``errors``)."""
    if vented:
        return f"the valves were vented to '{safe_state}'"
    why = f" ({errors[-1]})" if errors else ""
    return (f"the valves could NOT be vented{why}: they may still be pressurised; check "
            f"them by hand and close the supply")


def _failure(exc: BaseException, cfg: RigConfig, plant) -> BaseException | None:
    """The :class:`RigFailure` a run's exception becomes (the partial record and the
    plant kept on it), or None when it stays itself (input, Ctrl-C, a safety stop)."""
    vent = vent_said(cfg.safety.safe_state, *vent_outcome(exc))
    if _is_daq_error(exc):
        new = RigFailure(f"NI-DAQmx failed during the run: {exc}; {vent}")
    elif isinstance(exc, PamsimError) and not isinstance(exc, ValueError):
        new = RigFailure(f"{exc}; {vent}")
    elif isinstance(exc, OSError) and exc.filename:  # the log's disk is full
        new = RigFailure(f"writing {exc.filename} failed: {exc.strerror or exc} (it "
                         f"holds the whole rows before the failure); the run was ended "
                         f"and {vent}")
    else:
        attach_partial(exc, plant=plant)
        return None
    attach_partial(new, partial_record(exc), plant)
    return new


def _periods(cfg: RigConfig, traj, cycles: int | None) -> tuple[int, int]:
    """``(cycles, periods)`` of a run; ConfigError for a count below 1 or a run too long."""
    cycles = DEFAULT_CYCLES if cycles is None else cycles
    if cycles < 1:
        raise ConfigError(f"cycles must be >= 1, got {cycles!r}")
    n_steps = traj.steps(cfg.ts, cycles)
    check_run_length(n_steps, cfg.ts, f"{cycles} cycle(s) of {traj.name}")
    return cycles, n_steps


def _quiet(text: str) -> None:
    """No announcement."""


@contextmanager
def _as_rig_failure(cfg: RigConfig, plant):
    """An exception that ends the run raised as its :class:`RigFailure` (when it is one)."""
    try:
        yield
    except BaseException as exc:
        failure = _failure(exc, cfg, plant)
        if failure is None:
            raise
        raise failure from None


def run_on_rig(config, scenario_id: str, controller: str = "dfismc", *,
               params: dict | None = None, fmu_map=None, cycles: int | None = None,
               dry_run: DryRun | None = None, log_path=None,
               step_timeout_s: float = RIG_STEP_TIMEOUT_S,
               confirm: Callable[[RigConfig], bool] | None = None,
               on_start: Callable[[str], None] | None = None) -> RigResult | None:
    """Run a controller on the rig, or a dry run, behind the safety layer and the log.

    Parameters
    ----------
    config : RigConfig or path-like
        The rig's configuration (a TOML file, examples/rig.toml).
    scenario_id : str
        The reference (:data:`pamsim.trajectories.SCENARIOS`).
    controller : str
        A built-in law, ``python:MODULE:NAME`` or ``fmu:PATH``
        (:func:`~pamsim.rig.runner.build_controller`).
    params : dict, optional
        The controller's keyword parameters (or a mapped FMU's parameters).
    fmu_map : FMUMap, optional
        A foreign FMU's variables.
    cycles : int, optional
        Reference cycles to run (default 10, Section 4.1).
    dry_run : DryRun, optional
        Run on a simulated plant instead of the DAQ.
    log_path : path-like, optional
        The crash-safe log, a new file (a real run should always keep one).
    step_timeout_s : float
        The longest a step of a ``python:`` or ``fmu:`` controller may take, in a
        process of its own, before the run is vented and ended [s].
    confirm : callable, optional
        ``confirm(cfg) -> bool``, asked on a real run once the DAQ is open and the
        valves held at the safe state; False leaves without pressurising (None: go).
    on_start : callable, optional
        ``on_start(text)`` with what is about to run, just before it does.

    Returns
    -------
    RigResult or None
        What the run did; None when ``confirm`` said no. NI-DAQmx's and pamsim's run
        errors end it vented, as a :class:`RigFailure` with the periods before it.
    """
    cfg, traj, cycles, n_steps = _run_of(config, scenario_id, cycles, step_timeout_s)
    ctl = build_controller(controller, cfg, params, fmu_map, traj.period_s,
                           step_timeout_s=step_timeout_s)
    try:
        _check_controller(ctl, cfg, n_steps)  # what needs no hardware, before it opens
        opened = _open(cfg, dry_run, confirm)
        if opened is None:
            return None
        io, target, plant = opened
        with _closing(io), _as_rig_failure(cfg, plant):  # every exit closes the tasks
            (on_start or _quiet)(f"{controller} on {traj.name}, {cycles} cycle(s), "
                                 f"{n_steps} periods of {1e3 * cfg.ts:g} ms, {target}")
            meta = {"controller": controller, "dry_run": dry_run is not None,
                    "target": target}
            record, safety, stop = run_rig(cfg, traj, ctl, io, n_steps, log_path, meta)
    finally:
        ctl.close()
    return _result(cfg, io, (record, safety, stop), target, log_path, plant)


def _run_of(config, scenario_id: str, cycles, step_timeout_s: float):
    """``(cfg, trajectory, cycles, periods)`` of a run, its arguments checked."""
    cfg = config if isinstance(config, RigConfig) else load_config(config)
    check_timeout(step_timeout_s, "step_timeout_s")
    traj = scenario(scenario_id)
    return (cfg, traj, *_periods(cfg, traj, cycles))


def _check_controller(ctl, cfg: RigConfig, n_steps: int) -> None:
    """ConfigError for a controller the run cannot take (its period, its preview with
    the run too long), said before the DAQ opens."""
    if not math.isclose(float(ctl.ts), cfg.ts, rel_tol=1e-9):
        raise ConfigError(f"the controller's ts={ctl.ts!r} s does not match the rig's "
                          f"[loop].ts_s={cfg.ts!r} s")
    preview = int(ctl.preview)
    check_run_length(n_steps + preview, cfg.ts, f"{n_steps} periods and the controller's "
                                                f"preview of {preview}")


@contextmanager
def _closing(io):
    """``io`` closed (vented, its tasks released) when the block raises; idempotent."""
    try:
        yield
    except BaseException:
        io.close()
        raise


def _result(cfg: RigConfig, io, ran, target: str, log_path, plant) -> RigResult:
    """The :class:`RigResult` of a run that ended (``ran``: what :func:`run_rig` gave)."""
    record, safety, stop = ran
    stats = io.timing_stats
    return RigResult(record, stop, target, None if log_path is None else Path(log_path),
                     safety.vent_errors + list(getattr(io, "close_errors", [])),
                     stats.as_dict() if stats is not None and stats.n else None, plant,
                     cfg.safety.safe_state, safety.vented)
