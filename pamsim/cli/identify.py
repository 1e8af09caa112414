"""``pamsim identify``: SOPDT identification on the plant or from recorded data.

``pamsim identify --plant mujoco|linear [--load KG]`` runs the experiments of
Section 2.2 (steps, sines, the multisine of eq. 5) on fresh plants and fits eq. 4 to
each; ``pamsim identify --data FILE`` fits one record from a CSV (columns t, u, y) or
a LabVIEW TDMS file. ``--json`` prints exactly one JSON document on stdout::

    {"experiments": [{"name", "a1", "a2", "b1", "b2", "d", "fit_rmse_deg",
                      "fit_max_err_deg"}, ...],
     "mean": {"a1", "a2", "b1", "b2", "d"}, "sd": {...},
     "chosen": {"a1", "a2", "b1", "b2", "d", "dc_gain_deg_per_mpa", "wn_rad_s", "zeta",
                "fit_rmse_deg", "fit_max_err_deg"}}

Progress and timing go to stderr.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..checks import IMAGE_SUFFIXES, check_workers, input_file, output_file
from ..errors import ConfigError
from ..identification.plausible import model_warnings
from ..identification.report import plot_fits, table2_markdown, text_table
from ..identification.runner import identify, identify_data
from ..identification.signals import paper_experiments
from ..plant.factory import DEFAULT_SEED, PLANT_KINDS
from ..progress import bar
from .common import (
    add_plant_params_arg,
    add_record_options,
    finite_float,
    given_flags,
    listed,
    nonnegative_int,
    options_of,
    plant_params,
    print_json,
    record_columns,
)

__all__ = ["register", "run"]


def _line(result) -> str:
    f = result.fit
    return (f"identify: {result.name:<12} d={f.model.d:>3d}  rmse={f.fit_rmse_deg:.3f} deg  "
            f"max={f.fit_max_err_deg:.3f} deg  (run {result.run_s:.2f} s, fit "
            f"{result.elapsed_s - result.run_s:.2f} s)")


#: Options of one source only: the plant's experiments, or a recorded file.
_PLANT_ONLY = ("load", "plant_params", "seed", "noise_deg", "workers")
_CSV_ONLY = options_of(".csv")
_TDMS_ONLY = options_of(".tdms")
_DATA_ONLY = (*_CSV_ONLY, *_TDMS_ONLY, *options_of(None))


def _check_flags(args: argparse.Namespace) -> None:
    """ConfigError for options the chosen source does not use (none is ignored)."""
    if args.data is not None and args.plant is not None:
        raise ConfigError("give either --plant or --data, not both")
    wrong = given_flags(args, _PLANT_ONLY if args.data is not None else _DATA_ONLY)
    if wrong:
        src, other = ("--data", "--plant") if args.data is not None else ("--plant", "--data")
        raise ConfigError(f"{listed(wrong, 'applies', 'apply')} to {other}, not to {src}")
    if args.data is not None:
        kind = args.data.suffix.lower()
        wrong = (given_flags(args, _TDMS_ONLY) if kind == ".csv"
                 else given_flags(args, _CSV_ONLY) if kind == ".tdms" else [])
        if wrong:
            what = "a TDMS channel or group" if kind == ".csv" else "a CSV column"
            raise ConfigError(f"{listed(wrong, 'names', 'name')} {what}; {str(args.data)!r} "
                              f"is a {kind} file")
    if args.workers is not None:
        check_workers(args.workers)
    if args.plant == "linear" and args.seed is not None and not args.noise_deg:
        raise ConfigError("--seed seeds the linear plant's measurement noise, and there is "
                          "none without --noise-deg (the MuJoCo plant's sensor noise is "
                          "seeded with --plant mujoco)")


def run(args: argparse.Namespace) -> int:
    _check_flags(args)
    if args.plot is not None:
        output_file(args.plot, "--plot", suffixes=IMAGE_SUFFIXES)
    params = plant_params(args)
    start = time.perf_counter()
    if args.data is not None:
        columns = record_columns(args)
        input_file(args.data, "--data")
        with bar(None, "identify: fitting", unit="step", delay=2.0) as pbar:  # long records
            report = identify_data(args.data, d_min=args.d_min, d_max=args.d_max,
                                   progress=lambda: pbar.update(1), **columns)
        print(_line(report.chosen), file=sys.stderr)
    else:
        with bar(len(paper_experiments()), "identify", unit="experiment") as pbar:
            def progress(result) -> None:
                pbar.write(_line(result), file=sys.stderr)
                pbar.update(1)

            report = identify(args.plant or "mujoco", args.load or 0.0, params=params,
                              seed=DEFAULT_SEED if args.seed is None else args.seed,
                              noise_deg=args.noise_deg or 0.0, d_min=args.d_min,
                              d_max=args.d_max, workers=args.workers or 1, progress=progress)
    for warning in model_warnings(report.chosen.fit.model, args.d_max):
        print(f"identify: WARNING: {report.chosen.name}: {warning}", file=sys.stderr)
    wall = time.perf_counter() - start
    print(f"identify: {len(report.experiments)} experiment(s) in {wall:.2f} s wall "
          f"({report.elapsed_s:.2f} s of runs and fits)", file=sys.stderr)
    if args.plot is not None:
        plot_fits(report, args.plot)
        print(f"identify: wrote {args.plot}", file=sys.stderr)
    if args.json:
        print_json(report.to_json_dict())
    elif args.markdown:
        sys.stdout.write(table2_markdown(report))
    else:
        sys.stdout.write(text_table(report))
    return 0


def register(sub) -> None:
    p = sub.add_parser(
        "identify", help="identify the SOPDT model (eq. 4) on the plant or from recorded data",
        description="Identify a1, a2, b1, b2 and the dead time d of eq. 4 (n = m = 2): on the "
                    "plant from the experiments of Section 2.2 (steps, sines, the multisine "
                    "of eq. 5), or from one recorded experiment (--data).")
    src = p.add_argument_group("source (one of)")
    src.add_argument("--plant", choices=PLANT_KINDS, default=None,
                     help="run the experiments on this plant (default mujoco; linear is the "
                          "paper's Table 2 model)")
    src.add_argument("--data", type=Path, metavar="FILE",
                     help="fit a recorded experiment, .csv or .tdms")
    p.add_argument("--load", type=finite_float, default=None, metavar="KG",
                   help="load mass on the MuJoCo plant [kg] (default 0)")
    add_plant_params_arg(p)
    p.add_argument("--seed", type=nonnegative_int, default=None,
                   help=f"sensor noise seed (default {DEFAULT_SEED})")
    p.add_argument("--noise-deg", type=finite_float, default=None, metavar="DEG",
                   help="measurement noise of --plant linear [deg rms] (default 0)")
    p.add_argument("--workers", type=int, default=None,
                   help="processes for the experiments (default 1)")
    p.add_argument("--d-min", type=int, default=0, metavar="N",
                   help="smallest dead time searched [samples]")
    p.add_argument("--d-max", type=int, default=60, metavar="N",
                   help="largest dead time searched [samples]")
    add_record_options({".csv": p.add_argument_group("CSV columns (--data FILE.csv)"),
                        ".tdms": p.add_argument_group("TDMS channels (--data FILE.tdms)"),
                        None: p})
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true",
                     help="print exactly one JSON document on stdout")
    out.add_argument("--markdown", action="store_true",
                     help="print the Table 2 analogue beside the paper's as Markdown")
    p.add_argument("--plot", type=Path, metavar="FILE.png",
                   help="save a Figure-2-like plot of measured and simulated angle")
    p.set_defaults(func=run)
