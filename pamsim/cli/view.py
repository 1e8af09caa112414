"""``pamsim view``: open saved rerun recordings (or draw them without a display), or the
rig itself, live, in MuJoCo's own viewer (``--mujoco``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..checks import output_file
from ..errors import ConfigError
from ..isolation import DEFAULT_STEP_TIMEOUT_S
from ..laws import LAW_NAMES
from ..recording.files import plot_recording
from ..recording.viewer import open_viewer, recording_files, screenshot, viewer_command
from ..studies.live import check_live, view_live
from ..studies.track import TRACK_KEYS, TrackSpec
from ..trajectories import DEFAULT_CYCLES, SCENARIOS
from .common import (
    add_controller_options,
    add_gains_arg,
    add_plant_params_arg,
    controller_choice,
    finite_float,
    given_flags,
    listed,
    need_display,
    plant_params,
)

__all__ = ["register", "run"]

#: Options of the recordings, and of the live rig (``--mujoco``) with a scenario.
_RECORDING_FLAGS = ("png", "screenshot", "at", "print_command")
_SCENARIO_FLAGS = ("controller", "cycles", "fmu_map", "preview")


def _check_flags(args: argparse.Namespace) -> None:
    """Each option belongs to recordings or to ``--mujoco``; ConfigError naming a mix."""
    loop = given_flags(args, _SCENARIO_FLAGS) + [f for f, v in (
        ("--gain", args.gain), ("--fmu-param", args.fmu_param)) if v]
    if not args.mujoco:
        live = loop + given_flags(args, ("scenario", "load", "plant_params"))
        if live:
            raise ConfigError(f"{listed(live, 'applies', 'apply')} to the live rig: add "
                              f"--mujoco (pamsim view --mujoco --scenario ID ...)")
        return
    if args.files:
        raise ConfigError(f"--mujoco opens the rig itself, not recordings; give either "
                          f"FILE.rrd ({len(args.files)} given) or --mujoco")
    rec = given_flags(args, _RECORDING_FLAGS)
    if rec:
        raise ConfigError(f"{listed(rec, 'applies', 'apply')} to recordings, not to --mujoco")
    if loop and args.scenario is None:
        raise ConfigError(f"{listed(loop, 'needs', 'need')} a closed loop: add --scenario ID "
                          f"(without one the viewer's sliders set the pressures)")


def _spec(args: argparse.Namespace, params) -> TrackSpec | None:
    """The closed loop of ``--scenario`` (as ``pamsim track`` builds it), or None."""
    if args.scenario is None:
        return None
    args.controller = args.controller or LAW_NAMES[0]
    gains, fmu_map = controller_choice(args)
    spec = TrackSpec(scenario=args.scenario, controller=args.controller,
                     load_kg=args.load or 0.0,
                     cycles=DEFAULT_CYCLES if args.cycles is None else args.cycles,
                     gains=gains, gains_name=args.gains, fmu_map=fmu_map,
                     params=params, step_timeout_s=DEFAULT_STEP_TIMEOUT_S)
    return check_live(spec)


def _opened(spec: TrackSpec | None):
    what = ("the viewer's Control panel sets the muscles' pressures [Pa]" if spec is None
            else f"{spec.controller} tracks {spec.scenario}, {spec.cycles} cycle(s)")
    return lambda handle: print(f"pamsim view: MuJoCo's viewer is open: {what}; close the "
                                f"window or press Ctrl-C to end", flush=True)


def _run_mujoco(args: argparse.Namespace) -> int:
    params = plant_params(args)
    spec = _spec(args, params)
    if spec is None:
        check_live(None, args.load or 0.0, params)
    need_display("pamsim view --mujoco", "run it on a desktop, or under Xvfb (docs/plant.md)",
                 viewer="MuJoCo's viewer")
    res = view_live(spec, load_kg=args.load or 0.0, params=params,
                    on_open=_opened(spec))
    if res.document is None:
        print(f"pamsim view: the window was closed after {res.sim_s:.3f} s of simulated "
              f"time in {res.wall_s:.3f} s")
        return 0
    for k in TRACK_KEYS:
        v = res.document[k]
        print(f"{k:>14}: {v:.4g}" if isinstance(v, float) else f"{k:>14}: {v}")
    return 0


def run(args: argparse.Namespace) -> int:
    _check_flags(args)
    if args.mujoco:
        return _run_mujoco(args)
    if not args.files:
        raise ConfigError("give at least one .rrd file or folder, or --mujoco for the rig")
    files = recording_files(args.files)
    if args.png is not None or args.screenshot is not None:
        for flag, path in (("--png", args.png), ("--screenshot", args.screenshot)):
            if path is not None:
                output_file(path, flag, suffixes=(".png",))
        if len(files) != 1:
            raise ConfigError(f"--png and --screenshot take one recording, got {len(files)}")
        if args.png is not None:
            print(plot_recording(files[0], args.png))
        if args.screenshot is not None:
            print(screenshot(files[0], args.screenshot, at_s=args.at))
        return 0
    cmd = viewer_command(files)
    if args.print_command:
        print(" ".join(cmd))
        return 0
    need_display("pamsim view", "draw the recording with --png FILE.png instead")
    return open_viewer(cmd)


def _add_mujoco_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("the live rig (--mujoco)")
    g.add_argument("--mujoco", action="store_true",
                   help="open MuJoCo's own viewer on the rig (mjcf/scene.xml, pamsim's "
                        "plugin loaded) and run it in real time: its Control panel's "
                        "sliders set the pressures, or with --scenario the closed loop "
                        "runs live; prints one line once the window is open")
    g.add_argument("--scenario", choices=list(SCENARIOS), metavar="ID",
                   help="run this scenario's closed loop live (one of: "
                        + ", ".join(SCENARIOS) + ")")
    g.add_argument("--controller", default=None,
                   help=f"the controller, as pamsim track takes it (default {LAW_NAMES[0]})")
    add_controller_options(g)
    add_gains_arg(g)
    g.add_argument("--load", type=finite_float, default=None, metavar="KG",
                   help="load mass [kg] (default 0)")
    g.add_argument("--cycles", type=int, default=None,
                   help=f"cycles of the scenario (default {DEFAULT_CYCLES})")
    add_plant_params_arg(g)


def register(sub) -> None:
    p = sub.add_parser("view", help="open saved rerun recordings, or the rig live in "
                                    "MuJoCo's viewer",
                       description="Open the rerun viewer on saved .rrd recordings (files, or "
                                   "folders of them as written by `reproduce --rerun DIR`). "
                                   "Opening a file needs no network; to keep rerun's usage "
                                   "analytics off run `rerun analytics disable` once "
                                   "(docs/recording.md). With --mujoco, MuJoCo's own "
                                   "interactive viewer on the rig instead (docs/plant.md).")
    p.add_argument("files", nargs="*", metavar="FILE.rrd", type=Path)
    p.add_argument("--print-command", action="store_true",
                   help="print the viewer command instead of running it")
    p.add_argument("--png", type=Path, metavar="FILE.png",
                   help="render the recording's time series to FILE.png (no viewer, "
                        "no display needed) instead of opening the viewer")
    p.add_argument("--screenshot", type=Path, metavar="FILE.png",
                   help="save a screenshot of rerun's headless viewer (needs a Vulkan "
                        "adapter, e.g. Mesa's software one) instead of opening a window")
    p.add_argument("--at", type=finite_float, metavar="SECONDS",
                   help="time shown by --screenshot [s] (default: the end of the run)")
    _add_mujoco_args(p)
    p.set_defaults(func=run)
