"""What several commands share: the rerun flags, the gain and controller options, JSON out."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any

from ..checks import output_dir, output_file
from ..errors import ConfigError
from ..identification.data import RECORD_OPTIONS, option_default
from ..laws import CONTROLLER_FORMS, GAIN_SETS, LAW_NAMES, controller_options
from ..plant.params_file import load_params
from ..recording.files import RerunOptions, check_recording_enabled
from .jsonio import dumps

__all__ = ["add_rerun_args", "rerun_options", "check_rerun", "need_display",
           "add_controller_arg", "add_gains_arg", "add_controller_options", "controller_choice",
           "add_plant_params_arg", "plant_params", "print_json", "given_flags", "listed",
           "Once", "add_record_options", "record_columns", "options_of", "finite_float",
           "nonnegative_int"]


def add_rerun_args(parser: argparse.ArgumentParser, *, many: bool = False) -> None:
    """Add ``--rerun PATH`` and ``--rerun-spawn`` to a command's parser.

    ``many=True`` for commands that make several runs (``reproduce``): there the
    path is a folder receiving one file per run.
    """
    if many:
        parser.add_argument("--rerun", metavar="DIR", type=Path, default=None,
                            help="save one rerun recording per run in DIR, named "
                                 "<scenario>_<load>kg_<controller>.rrd")
    else:
        parser.add_argument("--rerun", metavar="FILE.rrd", type=Path, default=None,
                            help="save a rerun recording of the run to FILE.rrd")
    parser.add_argument("--rerun-spawn", action="store_true",
                        help="open the rerun viewer and stream the recording to it")


def rerun_options(args: argparse.Namespace) -> RerunOptions:
    """The :class:`RerunOptions` of parsed arguments (flags from :func:`add_rerun_args`)."""
    return RerunOptions(path=getattr(args, "rerun", None),
                        spawn=bool(getattr(args, "rerun_spawn", False)))


def need_display(what: str, instead: str, viewer: str = "rerun's viewer") -> None:
    """ConfigError if ``viewer`` cannot open a window here (Linux without a display)."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError(f"{what} opens {viewer}, and there is no display (DISPLAY "
                          f"and WAYLAND_DISPLAY are unset): {instead}")


def check_rerun(args: argparse.Namespace, *, many: bool = False) -> None:
    """Check before a run that ``--rerun`` can be written (a ``.rrd`` file, else a
    folder; always a folder with ``many``, as in :func:`add_rerun_args`) and that
    ``--rerun-spawn`` has a display to open the viewer on."""
    if getattr(args, "rerun_spawn", False):
        need_display("--rerun-spawn", "save the recording with --rerun FILE.rrd and "
                                      "draw it with pamsim view FILE.rrd --png FILE.png")
    path = getattr(args, "rerun", None)
    if path is None and not getattr(args, "rerun_spawn", False):
        return
    check_recording_enabled("--rerun" if path is not None else "--rerun-spawn")
    if path is None:
        return
    if Path(path).suffix == ".rrd" and not many:
        output_file(path, "--rerun", suffixes=(".rrd",))
    else:
        output_dir(path, "--rerun")


def add_controller_arg(parser: argparse.ArgumentParser) -> None:
    """``--controller``: a built-in law, ``python:MODULE:NAME`` or ``fmu:PATH``, and the
    options that go with it (:func:`add_controller_options`)."""
    parser.add_argument("--controller", default=LAW_NAMES[0],
                        help=f"{CONTROLLER_FORMS} (default {LAW_NAMES[0]}); fmu:PATH without "
                             f"--fmu-map is DFISMC.fmu / DSMC.fmu of pamsim fmu build")
    add_controller_options(parser)


def given_flags(args: argparse.Namespace, names) -> list[str]:
    """The options among ``names`` (argparse destinations) that were given, as flags:
    a value other than None or False (so the options checked need a None default)."""
    return [f"--{k.replace('_', '-')}" for k in names
            if getattr(args, k) is not None and getattr(args, k) is not False]


def listed(flags: list[str], verb: str, verb_many: str) -> str:
    """``"--a, --b apply"``: the flags and the verb agreeing with their number."""
    return f"{', '.join(flags)} {verb if len(flags) == 1 else verb_many}"


class Once(argparse.Action):
    """An option that may be given once: a second value is an error, not a silent win."""

    def __call__(self, parser, namespace, values, option_string=None):
        if getattr(namespace, self.dest, None) is not None:
            parser.error(f"{option_string} given twice ({getattr(namespace, self.dest)!r} "
                         f"and {values!r}); give it once")
        setattr(namespace, self.dest, values)


def add_controller_options(parser: argparse.ArgumentParser) -> None:
    """``--gain``, ``--fmu-map``, ``--fmu-param`` and ``--preview``."""
    parser.add_argument("--gain", action="append", default=[], metavar="KEY=VALUE",
                        help="a keyword of the law, of the python: class or factory, or of "
                             "pamsim's FMU (repeatable; over the --gains set)")
    parser.add_argument("--fmu-map", action=Once, metavar="y=IN,ref=IN,u=OUT",
                        help="fmu:PATH is any co-simulation FMU: its input for the measured "
                             "angle, its input for the reference and its output of the "
                             "differential pressure (docs/fmu.md)")
    parser.add_argument("--fmu-param", action="append", default=[], metavar="NAME=VALUE",
                        help="a parameter of the mapped FMU (repeatable)")
    parser.add_argument("--preview", type=int, action=Once, metavar="N",
                        help="samples ahead the mapped FMU gets the reference (default 0)")


def controller_choice(args: argparse.Namespace) -> tuple[dict, object]:
    """``(params, fmu_map)`` of parsed controller options (:func:`controller_options`)."""
    return controller_options(args.controller, getattr(args, "gains", GAIN_SETS[0]),
                              args.gain, args.fmu_map, args.fmu_param, args.preview)


def add_gains_arg(parser: argparse.ArgumentParser) -> None:
    """``--gains``: a named gain set."""
    parser.add_argument("--gains", choices=GAIN_SETS, default=GAIN_SETS[0],
                        help="Table 3 gains or the retuned pair (docs/results.md)")


def add_plant_params_arg(parser: argparse.ArgumentParser) -> None:
    """``--plant-params FILE``: the MuJoCo plant's parameters from a TOML file."""
    parser.add_argument("--plant-params", type=Path, metavar="FILE.toml", default=None,
                        help="MuJoCo plant parameters (a [plant] table, as `pamsim plant "
                             "fit` writes; missing keys keep the defaults)")


def plant_params(args: argparse.Namespace):
    """The :class:`~pamsim.plant.PlantParams` of ``--plant-params``, or None."""
    path = getattr(args, "plant_params", None)
    return None if path is None else load_params(path)


def print_json(doc: Any) -> None:
    """Exactly one strict JSON document on stdout."""
    sys.stdout.write(dumps(doc) + "\n")


def options_of(suffix) -> tuple[str, ...]:
    """The record options (argparse destinations) of one format, ``None`` for both."""
    return tuple(k for k, (kind, _) in RECORD_OPTIONS.items() if kind == suffix)


def add_record_options(groups: dict, note: str = "") -> None:
    """``--t-col`` ... ``--ts`` of :data:`~pamsim.identification.data.RECORD_OPTIONS`, in
    ``groups[".csv"]``, ``groups[".tdms"]`` and ``groups[None]`` (parsers or argument
    groups); ``note`` ends each help text."""
    for name, (kind, what) in RECORD_OPTIONS.items():
        flag = "--" + name.replace("_", "-")
        default = option_default(name)
        said = f" (default {default})" if default is not None else ""
        if name == "ts":
            groups[kind].add_argument(flag, type=float, default=None, metavar="S",
                                      help=f"{what}{note}")
        else:
            groups[kind].add_argument(flag, default=None, help=f"{what}{said}{note}")


def record_columns(args: argparse.Namespace) -> dict:
    """The record options given on the command line, as keywords of the readers."""
    return {k: getattr(args, k) for k in RECORD_OPTIONS if getattr(args, k) is not None}


def finite_float(text: str) -> float:
    """An argparse ``type``: a finite number (``nan`` and ``inf`` are refused)."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return x


def nonnegative_int(text: str) -> int:
    """An argparse ``type``: a whole number >= 0 (a seed, a count)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return n
