"""``pamsim track``: one scenario with one controller on the plant."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..checks import IMAGE_SUFFIXES, finite_float, nonnegative_int, output_file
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
    plant_params,
    print_json,
    rerun_options,
)

__all__ = ["register", "run"]


def run(args: argparse.Namespace) -> int:
    params, fmu_map = controller_choice(args)
    spec = TrackSpec(scenario=args.scenario, controller=args.controller, load_kg=args.load,
                     cycles=args.cycles, warmup_cycles=args.warmup_cycles, plant=args.plant,
                     seed=args.seed, gains=params, gains_name=args.gains, fmu_map=fmu_map,
                     params=plant_params(args), sensor_noise=args.sensor_noise == "on")
    spec.check()
    if args.plot:
        output_file(args.plot, "--plot", suffixes=IMAGE_SUFFIXES)
    if args.csv:
        output_file(args.csv, "--csv", suffixes=(".csv",))
    check_rerun(args)
    res = track(spec)
    if args.plot:
        plot_runs({spec.controller: res.record}, args.plot,
                  title=f"{spec.scenario}, {spec.load_kg:g} kg")
    if args.csv:
        res.record.to_csv(args.csv)
    rerun_options(args).log(res.record, plant=res.plant, scenario=spec.scenario,
                            load_kg=spec.load_kg, controller=spec.controller)
    if args.json:
        print_json(res.document)
    else:
        for k in TRACK_KEYS:
            v = res.document[k]
            print(f"{k:>14}: {v:.4g}" if isinstance(v, float) else f"{k:>14}: {v}")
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
    p.add_argument("--sensor-noise", choices=("on", "off"), default="on",
                   help="potentiometer noise and ADC quantisation of the MuJoCo plant and "
                        "the rig FMU (default: on; the linear plant is noise-free)")
    add_plant_params_arg(p)
    add_gains_arg(p)
    p.add_argument("--seed", type=nonnegative_int, default=DEFAULT_SEED,
                   help="sensor noise seed (the MuJoCo plant and the rig FMU)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument("--plot", type=Path, metavar="FILE.png", help="save a tracking figure")
    p.add_argument("--csv", type=Path, metavar="FILE.csv", help="save every control period")
    add_rerun_args(p)
    p.set_defaults(func=run)
