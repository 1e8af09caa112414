"""``pamsim rig run`` and ``pamsim rig calibrate``: the real rig through NI-DAQmx."""

from __future__ import annotations

import argparse
import math
import sys
from datetime import UTC, datetime
from pathlib import Path

from ..checks import check_run_length, finite_float, input_file, output_file
from ..errors import ConfigError, PamsimError
from ..loop import partial_record
from ..metrics import mte, rmste
from ..outputs import mark
from ..rig.config import load_config, write_calibration
from ..rig.daq import DriverMissing, NIDaqIO
from ..rig.runner import (
    DEFAULT_CALIBRATION_SAMPLES,
    DRY_PLANTS,
    EXIT_SAFETY_STOP,
    build_controller,
    build_dry_io,
    calibrate,
    run_rig,
)
from ..trajectories import DEFAULT_CYCLES, SCENARIOS, scenario
from .common import (
    add_controller_arg,
    add_plant_params_arg,
    add_rerun_args,
    check_rerun,
    controller_choice,
    plant_params,
    rerun_options,
)

__all__ = ["register", "run", "run_calibrate", "RIG_STEP_TIMEOUT_S"]

#: How long one step of a user's controller may take on the rig (or a dry run) before
#: the run is ended and vented [s]: the valves hold their last command at most this
#: long. A step takes microseconds; half a second also covers a loaded machine.
RIG_STEP_TIMEOUT_S = 0.5


class RigFailure(PamsimError, RuntimeError):
    """NI-DAQmx failed while the rig was running (a run that started and failed)."""


def _open_daq(cfg, nidaqmx_module=None):
    return NIDaqIO(cfg, nidaqmx_module=nidaqmx_module)


def _is_daq_error(exc: BaseException) -> bool:
    return type(exc).__module__.split(".")[0] == "nidaqmx"


def _real_target(args, cfg):
    """The DAQ for a real run, after the checks and the operator's go."""
    if not cfg.calibration.calibrated:
        raise ConfigError(f"{cfg.source}: the potentiometer is not calibrated; run "
                          f"'pamsim rig calibrate --config {cfg.source}' first")
    # the driver and the channels first (the valves held at the safe state), so that a
    # missing driver is said before the operator is asked
    base = _open_daq(cfg)
    if not args.yes:
        try:
            answer = input(f"The valves will pressurise (P0 = {cfg.safety.p0_mpa} MPa, up "
                           f"to {cfg.safety.p_max_mpa} MPa). Type 'go' to start: ")
        except EOFError:
            base.close()
            raise ConfigError("no answer to 'Type go to start' (standard input is closed); "
                              "give --yes to start without the prompt") from None
        except BaseException:
            base.close()
            raise
        if answer.strip().lower() != "go":
            base.close()
            return None, ""
    note = f"; {base.pacing_note}" if base.pacing_note else ""
    return base, f"rig ({base.pacing} pacing{note})"


def _record_rerun(args, base, record, reason: str | None) -> None:
    """``--rerun`` of what ran: the whole run, or the periods before a stop (partial)."""
    if record is None or not len(record):
        return
    plant = getattr(getattr(base, "io", base), "plant", None)
    written = rerun_options(args).log(record, plant=plant, scenario=args.scenario)
    if args.rerun is not None and written is not None:
        mark(args.rerun, reason, record)
        print(f"rerun: {args.rerun}{' (partial)' if reason else ''}")


def _keep_partial(args, base, exc: BaseException) -> None:
    partial = partial_record(exc)
    if partial is None:
        return
    try:
        _record_rerun(args, base, partial, partial.meta.get("stop_reason", "stopped"))
    except OSError as err:
        print(f"pamsim rig run: the partial recording could not be written: "
              f"{err.strerror or err} ({err.filename})", file=sys.stderr)


def _report(args, cfg, base, record, safety, stop, log_path) -> int:
    for problem in safety.vent_errors + list(getattr(base, "close_errors", [])):
        print(f"pamsim rig run: WARNING: {problem}; check the valves by hand", file=sys.stderr)
    stats = getattr(base, "timing_stats", None)
    if stats is not None and stats.n:
        t = stats.as_dict()
        print(f"timing: {t['periods']} periods, {t['overruns']} overruns, late mean "
              f"{t['mean_late_ms']:.3f} ms, max {t['max_late_ms']:.3f} ms")
    if log_path is not None:
        print(f"log: {log_path}")
    if stop is not None:
        _record_rerun(args, base, record, f"SafetyStop: {stop}")
        print(f"pamsim rig run: SAFETY STOP (vented to '{cfg.safety.safe_state}'): {stop}",
              file=sys.stderr)
        return EXIT_SAFETY_STOP
    print(f"RMSTE {rmste(record['ref_deg'], record['y_deg']):.3f} deg, "
          f"MTE {mte(record['ref_deg'], record['y_deg']):.3f} deg")
    _record_rerun(args, base, record, None)
    return 0


def _check_flags(args: argparse.Namespace) -> None:
    """ConfigError for options that do not apply to this run (nothing is ignored)."""
    if args.no_pacing and not args.dry_run:
        raise ConfigError("--no-pacing applies to --dry-run only: the rig always runs in "
                          "real time")
    if args.plant_params is not None and not args.dry_run:
        raise ConfigError("--plant-params applies to --dry-run only: the rig is the plant")
    if args.plant != "auto" and not args.dry_run:
        raise ConfigError(f"--plant {args.plant} applies to --dry-run only: the rig is the "
                          f"plant")
    if args.plant_params is not None and args.plant == "linear":
        raise ConfigError("--plant-params sets the MuJoCo plant's parameters; the linear "
                          "plant is the design model")
    if args.step_timeout is not None and not args.step_timeout > 0:
        raise ConfigError(f"--step-timeout must be > 0 s, got {args.step_timeout!r}")


def _log_path(args: argparse.Namespace) -> Path | None:
    """The log to write (a real run always has one), checked to be a new file."""
    log_path = args.log
    if log_path is None and not args.dry_run:
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
        log_path = Path("rig-logs") / f"{args.scenario}-{stamp}.csv"
    if log_path is not None:
        output_file(log_path, "--log", suffixes=(".csv",))
        if Path(log_path).exists():
            raise ConfigError(f"--log {str(log_path)!r} exists (the log of an earlier run); "
                              f"give another file name")
    return log_path


def run(args: argparse.Namespace) -> int:
    cfg = load_config(args.config)
    traj = scenario(args.scenario)
    cycles = DEFAULT_CYCLES if args.cycles is None else args.cycles
    if cycles < 1:
        raise ConfigError(f"--cycles must be >= 1, got {cycles!r}")
    n_steps = traj.steps(cfg.ts, cycles)
    check_run_length(n_steps, cfg.ts, f"--cycles {cycles} of {traj.name}")
    _check_flags(args)
    log_path = _log_path(args)
    check_rerun(args)
    params, fmu_map = controller_choice(args)
    controller = build_controller(args.controller, cfg, params, fmu_map, traj.period_s,
                                  step_timeout_s=args.step_timeout or RIG_STEP_TIMEOUT_S)
    try:
        if args.dry_run:
            base = build_dry_io(cfg, args.plant, pacing=not args.no_pacing,
                                params=plant_params(args))
            target = f"dry run on {getattr(getattr(base, 'io', base), 'plant_name', 'plant')}"
        else:
            try:
                base, target = _real_target(args, cfg)
            except DriverMissing as exc:
                raise DriverMissing(f"{exc}; or use --dry-run to run on the simulated "
                                    f"plant") from None
            if base is None:
                print("pamsim rig run: not started", file=sys.stderr)
                return 1
        meta = {"controller": args.controller, "dry_run": bool(args.dry_run),
                "target": target}
        print(f"pamsim rig run: {args.controller} on {traj.name}, {cycles} cycle(s), "
              f"{n_steps} periods of {1e3 * cfg.ts:g} ms, {target}")
        try:
            record, safety, stop = run_rig(cfg, traj, controller, base, n_steps, log_path,
                                           meta)
        except BaseException as exc:  # vented already: keep what ran, say the vent
            _keep_partial(args, base, exc)
            if _is_daq_error(exc):
                raise RigFailure(f"NI-DAQmx failed during the run: {exc}; the valves were "
                                 f"vented to '{cfg.safety.safe_state}'") from None
            if isinstance(exc, PamsimError) and not isinstance(exc, ValueError):
                raise RigFailure(f"{exc}; the valves were vented to "
                                 f"'{cfg.safety.safe_state}'") from None
            raise
    finally:
        controller.close()
    return _report(args, cfg, base, record, safety, stop, log_path)


def run_calibrate(args: argparse.Namespace, nidaqmx_module=None) -> int:
    input_file(args.config, "--config", writable=True)
    cfg = load_config(args.config)
    if math.isclose(args.angle1, args.angle2):
        raise ConfigError(f"--angle1 {args.angle1:g} and --angle2 {args.angle2:g}: the two "
                          f"calibration angles must differ")
    if args.samples < 1:
        raise ConfigError(f"--samples must be >= 1, got {args.samples!r}")
    io = _open_daq(cfg, nidaqmx_module)
    print(f"pamsim rig calibrate: valves held at the safe state "
          f"('{cfg.safety.safe_state}') while you move the joint")
    try:
        scale, offset, _ = calibrate(io, (args.angle1, args.angle2), args.samples)
    finally:
        io.close()
    new = write_calibration(args.config, scale, offset)
    lo, hi = cfg.sensor.valid_v
    print(f"scale {scale:.6g} deg/V, offset {offset:.6g} deg written to {args.config}; "
          f"valid range {lo}-{hi} V covers {new.calibration.angle(lo):.1f} to "
          f"{new.calibration.angle(hi):.1f} deg")
    return 0


def register(sub) -> None:
    rig = sub.add_parser("rig", help="run a controller on the NI cDAQ rig, or a dry run",
                         description="The real-rig adapter: NI cDAQ through nidaqmx, paced "
                                     "200 Hz loop, safety layer and crash-safe logging "
                                     "(docs/rig.md).")
    rsub = rig.add_subparsers(dest="rig_command", metavar="RIG_COMMAND")
    rig.set_defaults(func=lambda args: (rig.print_help(), 2)[1])

    r = rsub.add_parser("run", help="track a scenario on the rig (or --dry-run on a plant)")
    r.add_argument("--config", required=True, help="rig TOML file (see examples/rig.toml)")
    r.add_argument("--scenario", required=True, help="scenario id: " + ", ".join(SCENARIOS))
    add_controller_arg(r)
    r.add_argument("--cycles", type=int, default=None,
                   help=f"reference cycles to run (default {DEFAULT_CYCLES}, Section 4.1)")
    r.add_argument("--log", default=None,
                   help="CSV log (default for real runs: rig-logs/<scenario>-<UTC>.csv)")
    r.add_argument("--dry-run", action="store_true",
                   help="run the whole loop, config and safety included, on the simulated "
                        "plant instead of the DAQ")
    r.add_argument("--plant", choices=DRY_PLANTS, default="auto",
                   help="dry-run plant: physics (pamsim.plant.Plant), linear (the design "
                        "model) or auto (physics)")
    add_plant_params_arg(r)
    r.add_argument("--no-pacing", action="store_true",
                   help="dry run only: do not pace in real time")
    r.add_argument("--yes", action="store_true",
                   help="real run: do not ask for confirmation before pressurising")
    r.add_argument("--step-timeout", type=finite_float, metavar="S", default=None,
                   help=f"a python: or fmu: controller runs in a process of its own; a "
                        f"step of it longer than this vents and ends the run [s] (default "
                        f"{RIG_STEP_TIMEOUT_S:g})")
    add_rerun_args(r)
    r.set_defaults(func=run)

    cal = rsub.add_parser("calibrate",
                          help="record the potentiometer at two known angles and store the "
                               "scaling in the config")
    cal.add_argument("--config", required=True, help="rig TOML file to update")
    cal.add_argument("--angle1", type=finite_float, default=0.0,
                     help="first angle [deg] (default 0)")
    cal.add_argument("--angle2", type=finite_float, default=30.0,
                     help="second angle [deg] (default 30)")
    cal.add_argument("--samples", type=int, default=DEFAULT_CALIBRATION_SAMPLES,
                     help=f"samples averaged per angle (default {DEFAULT_CALIBRATION_SAMPLES})")
    cal.set_defaults(func=run_calibrate)
