"""``pamsim track``: one scenario with one controller on the plant."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..checks import IMAGE_SUFFIXES, check_timeout, output_file
from ..errors import ConfigError
from ..isolation import DEFAULT_STEP_TIMEOUT_S
from ..loop import partial_plant, partial_record
from ..outputs import mark, replacing
from ..plant.factory import DEFAULT_SEED, PLANT_KINDS
from ..studies.report import plot_runs
from ..studies.track import DEFAULT_WARMUP_CYCLES, TRACK_KEYS, TrackSpec, track
from ..trajectories import DEFAULT_CYCLES, SCENARIOS
from .common import (
    add_controller_arg,
    add_gains_arg,
    add_plant_params_arg,
    add_rerun_args,
    check_rerun,
    controller_choice,
    finite_float,
    nonnegative_int,
    plant_params,
    print_json,
    rerun_options,
)

__all__ = ["register", "run"]


def _check_noise_flags(args: argparse.Namespace) -> None:
    """The sensor's options apply to the plants that have a sensor model."""
    if args.plant == "linear":
        given = [f for f, v in (("--seed", args.seed), ("--sensor-noise", args.sensor_noise))
                 if v is not None]
        if given:
            raise ConfigError(f"{' and '.join(given)} set{'s' if len(given) == 1 else ''} "
                              f"the sensor noise of the MuJoCo plant and the rig FMU; the "
                              f"linear plant is noise-free")
    if args.step_timeout is not None:
        check_timeout(args.step_timeout, "--step-timeout")


def _write(args, spec, record, plant, reason: str | None) -> list[Path]:
    """Write --plot, --csv and --rerun of ``record`` (partial when ``reason`` is given,
    each marked so); every output is tried, the first failure raised after."""
    title = f"{spec.scenario}, {spec.load_kg:g} kg" + (f" (partial: {reason})" if reason
                                                        else "")
    written, failed = [], []

    def plot(path):
        with replacing(path) as tmp:
            plot_runs({spec.controller: record}, tmp, title=title)

    def rerun(_):
        return rerun_options(args).log(record, plant=plant, scenario=spec.scenario,
                                       load_kg=spec.load_kg, controller=spec.controller)

    for path, write in ((args.plot, plot), (args.csv, record.to_csv), (args.rerun, rerun)):
        if path is None and not (write is rerun and args.rerun_spawn):
            continue
        try:
            write(path)
        except OSError as exc:
            failed.append(exc)
            continue
        if path is not None:
            mark(path, reason, record)
            written.append(path)
    if failed:  # each file that could not be written is named
        first = failed[0]
        raise OSError(first.errno, first.strerror,
                      ", ".join(str(e.filename) for e in failed)) from None
    return written


def _keep_partial(args, spec, exc: BaseException) -> None:
    """Write the outputs of the periods a failed or stopped run finished, marked partial."""
    partial = partial_record(exc)
    if partial is None or not len(partial) or not (args.plot or args.csv or args.rerun):
        return
    try:
        kept = _write(args, spec, partial, partial_plant(exc), partial.meta["stop_reason"])
    except OSError as err:
        print(f"pamsim track: the partial outputs could not be written: "
              f"{err.strerror or err} ({err.filename})", file=sys.stderr)
        return
    if kept:
        print(f"pamsim track: the {len(partial)} period(s) run before it are in "
              f"{', '.join(map(str, kept))} (partial: see {kept[0].name}.partial.json)",
              file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    _check_noise_flags(args)
    params, fmu_map = controller_choice(args)
    spec = TrackSpec(scenario=args.scenario, controller=args.controller, load_kg=args.load,
                     cycles=args.cycles, warmup_cycles=args.warmup_cycles, plant=args.plant,
                     seed=DEFAULT_SEED if args.seed is None else args.seed, gains=params,
                     gains_name=args.gains, fmu_map=fmu_map, params=plant_params(args),
                     sensor_noise=args.sensor_noise != "off",
                     step_timeout_s=args.step_timeout or DEFAULT_STEP_TIMEOUT_S)
    spec.check()
    if args.plot:
        output_file(args.plot, "--plot", suffixes=IMAGE_SUFFIXES)
    if args.csv:
        output_file(args.csv, "--csv", suffixes=(".csv",))
    check_rerun(args)
    try:
        res = track(spec)
    except BaseException as exc:  # what ran before it is written, marked partial
        _keep_partial(args, spec, exc)
        raise
    if args.json:  # the metrics first: an output that fails after them loses nothing else
        print_json(res.document)
    else:
        for k in TRACK_KEYS:
            v = res.document[k]
            print(f"{k:>14}: {v:.4g}" if isinstance(v, float) else f"{k:>14}: {v}")
    sys.stdout.flush()
    _write(args, spec, res.record, res.plant, None)
    return 0


def register(sub) -> None:
    # the paragraph of pamsim.studies.track on what is recorded
    recording = sys.modules[TrackSpec.__module__].__doc__.split("\n\n")[2].replace("\n", " ")
    p = sub.add_parser("track", help="track one scenario with one controller on the plant",
                       description="Track one scenario with one controller on the plant. "
                                   + recording)
    p.add_argument("--scenario", required=True, choices=list(SCENARIOS), metavar="ID",
                   help="one of: " + ", ".join(SCENARIOS))
    add_controller_arg(p)
    p.add_argument("--load", type=finite_float, default=0.0, metavar="KG", help="load mass [kg]")
    p.add_argument("--cycles", type=int, default=DEFAULT_CYCLES, help="recorded cycles")
    p.add_argument("--warmup-cycles", type=int, default=DEFAULT_WARMUP_CYCLES,
                   help="cycles run before the recording, left out of the metrics "
                        f"(default {DEFAULT_WARMUP_CYCLES}: scored from the start, as the "
                        "paper)")
    p.add_argument("--plant", default="mujoco", metavar="|".join((*PLANT_KINDS, "fmu:PATH")),
                   help="the MuJoCo rig (default), the paper's model, or the rig as an FMU "
                        "(PAMRig.fmu, co-simulated through fmpy)")
    p.add_argument("--sensor-noise", choices=("on", "off"), default=None,
                   help="potentiometer noise and ADC quantisation of the MuJoCo plant and "
                        "the rig FMU (default: on; the linear plant is noise-free)")
    add_plant_params_arg(p)
    add_gains_arg(p)
    p.add_argument("--seed", type=nonnegative_int, default=None,
                   help=f"sensor noise seed (the MuJoCo plant and the rig FMU; default "
                        f"{DEFAULT_SEED})")
    p.add_argument("--step-timeout", type=finite_float, metavar="S", default=None,
                   help=f"a python: or fmu: controller runs in a process of its own; a "
                        f"step of it longer than this ends the run [s] (default "
                        f"{DEFAULT_STEP_TIMEOUT_S:g})")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument("--plot", type=Path, metavar="FILE.png", help="save a tracking figure")
    p.add_argument("--csv", type=Path, metavar="FILE.csv", help="save every control period")
    add_rerun_args(p)
    p.set_defaults(func=run)
