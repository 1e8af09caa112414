"""``pamsim plant fit``: calibrate the MuJoCo plant to the paper's identification and the
rig's authority, or to recorded experiments."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..calibration import check_plant, fit_plant, fit_plant_data
from ..calibration.data_fit import DEFAULT_WORKERS
from ..calibration.evidence import check_markdown
from ..calibration.paper_fit import CALIBRATION_EVALUATIONS
from ..checks import check_workers, input_file, output_file
from ..errors import ConfigError
from ..identification.data import RECORD_OPTIONS
from ..plant.capacity import check_load
from ..plant.factory import DEFAULT_SEED
from ..plant.params import PlantParams
from ..progress import bar
from .common import (
    add_plant_params_arg,
    add_record_options,
    finite_float,
    given_flags,
    listed,
    plant_params,
    print_json,
    record_columns,
)

__all__ = ["register", "run_fit"]

#: Defaults of ``pamsim plant fit``.
DEFAULT_OUT = Path("plant-params.toml")


def _print(check, args, written) -> None:
    rows = check.rows
    if args.json:
        print_json(check.document(written))
    elif args.markdown:
        print(check_markdown(rows))
    else:
        width = max(len(r[0]) for r in rows)
        for name, want, got, ok in rows:
            print(f"{name:<{width}}  {want:>22}  {got:>12}  {'ok' if ok else 'MISSED'}")


def _fit(args, base: PlantParams | None):
    with bar(CALIBRATION_EVALUATIONS, "plant fit", unit="evaluation") as pbar:
        def progress(n: int, best: float, improved) -> None:
            pbar.set_postfix_str(f"cost {best:.4g}")
            pbar.update(1)

        return fit_plant(args.out, base=base, from_base=args.from_params, seed=args.seed,
                         progress=progress)


def _fit_data(args, base: PlantParams | None) -> int:
    """``--data``: the plant fitted to recorded experiments."""
    doc = fit_plant_data(args.data, args.out, base=base, load_kg=args.load or 0.0,
                         workers=args.workers or DEFAULT_WORKERS,
                         progress=lambda msg: print(f"pamsim plant fit: {msg}", file=sys.stderr),
                         **record_columns(args))
    if args.json:
        print_json(doc)
        return 0
    for row in doc["records"]:
        line = f"{row['record']:<24} rms {row['rms_deg']:.3f} deg"
        if row["recorded_model"]:
            a, b = row["recorded_model"], row["plant_model"]
            line += (f"  record: d {a['d']}, dc {a['dc_gain']:.1f}, wn {a['wn']:.2f}, "
                     f"zeta {a['zeta']:.3f}  plant: d {b['d']}, dc {b['dc_gain']:.1f}, "
                     f"wn {b['wn']:.2f}, zeta {b['zeta']:.3f}")
        print(line)
    print(f"pamsim plant fit: wrote {doc['written']}", file=sys.stderr)
    return 0


_DATA_ONLY = ("load", "workers", *RECORD_OPTIONS)


def _check_flags(args: argparse.Namespace) -> None:
    """ConfigError for flags that do not apply (nothing is ignored silently)."""
    given = given_flags(args, _DATA_ONLY)
    if args.data and args.check:
        raise ConfigError("--check evaluates the paper's targets; it does not take --data")
    if not args.data and given:
        raise ConfigError(f"{listed(given, 'applies', 'apply')} to --data (recorded "
                          f"experiments) only")
    if args.check and args.out is not None:
        raise ConfigError("--check fits nothing and writes no parameters; --out does not "
                          "apply")
    if args.from_params and args.plant_params is None:
        raise ConfigError("--from-params starts the fit from --plant-params FILE; give one")
    if args.data and args.write is not None:
        raise ConfigError("--write replaces the evidence block of the paper's targets; it "
                          "does not apply to --data")
    if args.load is not None:
        check_load(args.load, what="--load")
    if args.workers is not None:
        check_workers(args.workers)
    if args.write is not None:
        input_file(args.write, "--write", writable=True)
    if not args.check:
        args.out = output_file(args.out or DEFAULT_OUT, "--out", suffixes=(".toml",))


def run_fit(args: argparse.Namespace) -> int:
    _check_flags(args)
    base = plant_params(args)
    if args.data:
        return _fit_data(args, base)
    params, written = (base, None) if args.check else _fit(args, base)
    check = check_plant(params, seed=args.seed, write=args.write)
    _print(check, args, written)
    if written is not None:
        print(f"pamsim plant fit: wrote {written}", file=sys.stderr)
    return 0 if check.met else 1


def register(sub) -> None:
    plant = sub.add_parser("plant", help="calibrate the MuJoCo plant",
                           description="The MuJoCo plant's calibration (docs/plant.md).")
    psub = plant.add_subparsers(dest="plant_command", metavar="SUBCOMMAND")
    plant.set_defaults(func=lambda args: (plant.print_help(), 2)[1])
    f = psub.add_parser(
        "fit", help="fit the plant to the paper's identification and the rig's authority",
        description="Fit the plant's fitted parameters so that the paper's identification "
                    "(the nine experiments of Section 2.2, as `pamsim identify --plant "
                    "mujoco` runs them) and the open-loop authority meet their targets; "
                    "writes the parameters to a TOML file. --check only evaluates. Exit "
                    "code 1 when a target is missed. With --data, the same parameters are "
                    "fitted to recorded experiments instead (docs/plant.md).")
    f.add_argument("--check", action="store_true",
                   help="evaluate the plant (the defaults, or --plant-params) and fit nothing")
    add_plant_params_arg(f)
    f.add_argument("--from-params", action="store_true",
                   help="start the fit from --plant-params instead of the documented start")
    f.add_argument("--out", type=Path, default=None, metavar="FILE.toml",
                   help=f"where the fitted parameters go (default {DEFAULT_OUT})")
    f.add_argument("--seed", type=int, default=DEFAULT_SEED, help="sensor noise seed")
    f.add_argument("--write", type=Path, metavar="FILE.md",
                   help="also replace the evidence block of this document (docs/plant.md)")
    data = f.add_argument_group("recorded experiments (--data)")
    data.add_argument("--data", type=Path, nargs="+", metavar="FILE",
                      help="fit the plant to these records instead: CSV or TDMS experiments "
                           "(as `pamsim identify --data` reads them) or `pamsim rig run` logs")
    data.add_argument("--load", type=finite_float, default=None, metavar="KG",
                      help="the load the records were made with [kg] (default 0)")
    data.add_argument("--workers", type=int, default=None, metavar="N",
                      help=f"processes for the fit's Jacobian (default {DEFAULT_WORKERS})")
    add_record_options(dict.fromkeys((".csv", ".tdms", None), data),
                       note="; as for pamsim identify")
    out = f.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print one JSON document")
    out.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    f.set_defaults(func=run_fit)
