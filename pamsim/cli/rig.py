"""``pamsim rig run`` and ``pamsim rig calibrate``: the real rig through NI-DAQmx."""

from __future__ import annotations

import argparse
import math
import sys
from datetime import UTC, datetime
from pathlib import Path

from ..checks import check_run_length, check_timeout, input_file, output_file
from ..errors import ConfigError
from ..loop import partial_plant, partial_record
from ..outputs import mark
from ..rig.config import load_config, write_calibration
from ..rig.daq import DriverMissing, NIDaqIO
from ..rig.runner import DEFAULT_CALIBRATION_SAMPLES, DRY_PLANTS, EXIT_SAFETY_STOP, calibrate
from ..rig.session import RIG_STEP_TIMEOUT_S, DryRun, run_on_rig, vent_said
from ..trajectories import DEFAULT_CYCLES, SCENARIOS, scenario
from .common import (
    add_controller_arg,
    add_plant_params_arg,
    add_rerun_args,
    check_rerun,
    controller_choice,
    finite_float,
    plant_params,
    rerun_options,
)

__all__ = ["register", "run", "run_calibrate", "RIG_STEP_TIMEOUT_S"]


def _ask_go(cfg) -> bool:
    """The operator's go before the valves pressurise (the DAQ is open, the valves held
    at the safe state)."""
    try:
        answer = input(f"The valves will pressurise (P0 = {cfg.safety.p0_mpa} MPa, up "
                       f"to {cfg.safety.p_max_mpa} MPa). Type 'go' to start: ")
    except EOFError:
        raise ConfigError("no answer to 'Type go to start' (standard input is closed); "
                          "give --yes to start without the prompt") from None
    return answer.strip().lower() == "go"


def _record_rerun(args, plant, record, reason: str | None) -> None:
    """``--rerun`` of what ran: the whole run, or the periods before a stop (partial)."""
    if record is None or not len(record):
        return
    written = rerun_options(args).log(record, plant=plant, scenario=args.scenario)
    if args.rerun is not None and written is not None:
        mark(args.rerun, reason, record)
        print(f"rerun: {args.rerun}{' (partial)' if reason else ''}")


def _keep_partial(args, exc: BaseException) -> None:
    partial = partial_record(exc)
    if partial is None:
        return
    try:
        _record_rerun(args, partial_plant(exc), partial,
                      partial.meta.get("stop_reason", "stopped"))
    except OSError as err:
        print(f"pamsim rig run: the partial recording could not be written: "
              f"{err.strerror or err} ({err.filename})", file=sys.stderr)


def _report(args, result) -> int:
    if result.vented:  # else the last line says the valves could not be vented, and why
        for problem in result.warnings:
            print(f"pamsim rig run: WARNING: {problem}; check the valves by hand",
                  file=sys.stderr)
    t = result.timing
    if t is not None:
        print(f"timing: {t['periods']} periods, {t['overruns']} overruns, late mean "
              f"{t['mean_late_ms']:.3f} ms, max {t['max_late_ms']:.3f} ms")
    if result.log_path is not None:
        print(f"log: {result.log_path}")
    if result.stop is not None:
        _record_rerun(args, result.plant, result.record, f"SafetyStop: {result.stop}")
        if result.vented:
            print(f"pamsim rig run: SAFETY STOP (vented to '{result.safe_state}'): "
                  f"{result.stop}", file=sys.stderr)
        else:
            print(f"pamsim rig run: SAFETY STOP: {result.stop}; the valves could NOT be "
                  f"vented: they may still be pressurised; check them by hand and close "
                  f"the supply", file=sys.stderr)
        return EXIT_SAFETY_STOP
    print(f"RMSTE {result.rmste_deg:.3f} deg, MTE {result.mte_deg:.3f} deg")
    _record_rerun(args, result.plant, result.record, None)
    if not result.vented:  # the run completed, and its closing vent failed
        print(f"pamsim rig run: error: the run completed, but "
              f"{vent_said(result.safe_state, False, result.warnings)}", file=sys.stderr)
        return 1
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
    if args.step_timeout is not None:
        check_timeout(args.step_timeout, "--step-timeout")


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
    check_run_length(traj.steps(cfg.ts, cycles), cfg.ts, f"--cycles {cycles} of {traj.name}")
    _check_flags(args)
    log_path = _log_path(args)
    check_rerun(args)
    params, fmu_map = controller_choice(args)
    dry = (DryRun(args.plant, plant_params(args), pacing=not args.no_pacing) if args.dry_run
           else None)
    try:
        result = run_on_rig(cfg, args.scenario, args.controller, params=params,
                            fmu_map=fmu_map, cycles=cycles, dry_run=dry, log_path=log_path,
                            step_timeout_s=args.step_timeout or RIG_STEP_TIMEOUT_S,
                            confirm=None if args.yes else _ask_go,
                            on_start=lambda text: print(f"pamsim rig run: {text}"))
    except DriverMissing as exc:
        raise DriverMissing(f"{exc}; or use --dry-run to run on the simulated "
                            f"plant") from None
    except BaseException as exc:  # vented already: keep what ran
        _keep_partial(args, exc)
        raise
    if result is None:
        print("pamsim rig run: not started", file=sys.stderr)
        return 1
    return _report(args, result)


def run_calibrate(args: argparse.Namespace, nidaqmx_module=None) -> int:
    input_file(args.config, "--config", writable=True)
    cfg = load_config(args.config)
    if math.isclose(args.angle1, args.angle2):
        raise ConfigError(f"--angle1 {args.angle1:g} and --angle2 {args.angle2:g}: the two "
                          f"calibration angles must differ")
    if args.samples < 1:
        raise ConfigError(f"--samples must be >= 1, got {args.samples!r}")
    io = NIDaqIO(cfg, nidaqmx_module=nidaqmx_module)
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
