"""``pamsim plant fit``: calibrate the MuJoCo plant to the paper's identification and the
rig's authority, or to recorded experiments."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..checks import check_workers, finite_float, input_file, output_file
from ..docblocks import replace_block
from ..errors import ConfigError
from ..fmi.native import native_library, open_loop
from ..identification.estimator import fit_sopdt
from ..plant.calibration import (
    CAL_START,
    EVIDENCE_BLOCK,
    FITTED,
    calibrate,
    check_markdown,
    check_table,
    evaluate,
    evidence_markdown,
    fitted_values,
    rounded,
)
from ..plant.capacity import check_load
from ..plant.factory import DEFAULT_SEED
from ..plant.params import PlantParams
from ..plant.params_file import save_params
from ..plant.record_fit import check_records, fit_records, load_record, simulate
from ..plant.stiffness import FIGURE as STIFFNESS_FIGURE
from ..plant.stiffness import plot_stiffness, stiffness_summary
from ..progress import bar
from ..studies.validate import calibration_rmste
from .common import add_plant_params_arg, given_flags, listed, plant_params, print_json

__all__ = ["register", "run_fit"]

#: Evaluations the calibration makes: the simplex, the delay search, the polish.
_EVALUATIONS = 300 + 6 + 60
#: Defaults of ``pamsim plant fit``.
DEFAULT_OUT = Path("plant-params.toml")
DEFAULT_WORKERS = 2


def _print(rows, args, doc_extra: dict) -> None:
    if args.json:
        print_json({"targets": [{"target": n, "wanted": w, "plant": g, "met": ok}
                                for n, w, g, ok in rows], **doc_extra})
    elif args.markdown:
        print(check_markdown(rows))
    else:
        width = max(len(r[0]) for r in rows)
        for name, want, got, ok in rows:
            print(f"{name:<{width}}  {want:>22}  {got:>12}  {'ok' if ok else 'MISSED'}")


def _fit(args, base: PlantParams | None) -> PlantParams:
    with bar(_EVALUATIONS, "plant fit", unit="evaluation") as pbar:
        def progress(n: int, best: float, improved) -> None:
            pbar.set_postfix_str(f"cost {best:.4g}")
            pbar.update(1)

        start = None if args.from_params else CAL_START
        return rounded(calibrate(base, start=start, seed=args.seed, progress=progress,
                                 closed_loop=calibration_rmste))


def _model_figures(u_or_record, y, ts) -> dict:
    m = fit_sopdt(u_or_record, y, ts).model
    return {"d": m.d, "dc_gain": m.dc_gain, "wn": m.wn, "zeta": m.zeta}


def _fit_data(args, base: PlantParams | None) -> int:
    """``--data``: the plant fitted to recorded experiments."""
    columns = {k: getattr(args, k) for k in ("t_col", "u_col", "y_col", "group", "u_channel",
                                             "y_channel", "t_channel", "ts")
               if getattr(args, k) is not None}
    records = [load_record(path, load_kg=args.load or 0.0, **columns) for path in args.data]
    check_records(records, ts=records[0].ts)
    print(f"pamsim plant fit: {len(records)} record(s), {sum(r.n for r in records)} samples",
          file=sys.stderr)
    native_library()  # built (and said) once here, before the fit's workers fork
    result = fit_records(records, base, workers=args.workers or DEFAULT_WORKERS,
                         progress=lambda msg: print(f"pamsim plant fit: {msg}", file=sys.stderr),
                         open_loop=open_loop)
    written = save_params(result.params, args.out,
                          keys=[*(f[0] for f in FITTED), "transport_delay_s"],
                          header=f"written by pamsim plant fit --data "
                                 f"({', '.join(r.name for r in records)})")
    rows = []
    for r in records:
        recorded = (_model_figures(r.u, r.y, r.ts) if r.u is not None else None)
        plant = (_model_figures(r.u, simulate(result.params, r, open_loop), r.ts)
                 if r.u is not None else None)
        rows.append({"record": r.name, "rms_deg": result.rms_deg[r.name],
                     "recorded_model": recorded, "plant_model": plant})
    doc = {"fitted": fitted_values(result.params), "records": rows, "written": str(written)}
    if args.json:
        print_json(doc)
    else:
        for row in rows:
            line = f"{row['record']:<24} rms {row['rms_deg']:.3f} deg"
            if row["recorded_model"]:
                a, b = row["recorded_model"], row["plant_model"]
                line += (f"  record: d {a['d']}, dc {a['dc_gain']:.1f}, wn {a['wn']:.2f}, "
                         f"zeta {a['zeta']:.3f}  plant: d {b['d']}, dc {b['dc_gain']:.1f}, "
                         f"wn {b['wn']:.2f}, zeta {b['zeta']:.3f}")
            print(line)
        print(f"pamsim plant fit: wrote {written}", file=sys.stderr)
    return 0


_DATA_ONLY = ("load", "workers", "t_col", "u_col", "y_col", "group", "u_channel", "y_channel",
              "t_channel", "ts")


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
    if args.check:
        params = base if base is not None else PlantParams()
        written = None
    else:
        params = _fit(args, base)
        written = save_params(params, args.out, keys=[*(f[0] for f in FITTED),
                                                      "transport_delay_s", "hysteresis_frac"],
                              header="written by pamsim plant fit (docs/plant.md)")
    ev = evaluate(params, seed=args.seed)
    rows = check_table(ev)
    if args.write is not None:
        replace_block(args.write, EVIDENCE_BLOCK, evidence_markdown(ev))
        img = Path(args.write).parent / "img"
        img.mkdir(exist_ok=True)
        plot_stiffness(ev.stiffness, img / STIFFNESS_FIGURE)
    _print(rows, args, {"fitted": fitted_values(params),
                        "written": str(written) if written else None,
                        **stiffness_summary(ev.stiffness)})
    if written is not None:
        print(f"pamsim plant fit: wrote {written}", file=sys.stderr)
    return 0 if all(r[3] for r in rows) else 1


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
    for flag, what in (("--t-col", "time column"), ("--u-col", "input column [MPa]"),
                       ("--y-col", "angle column [deg]"), ("--group", "TDMS group"),
                       ("--u-channel", "TDMS input channel"),
                       ("--y-channel", "TDMS angle channel"),
                       ("--t-channel", "TDMS time channel")):
        data.add_argument(flag, default=None, help=f"{what} (as for pamsim identify)")
    data.add_argument("--ts", type=float, default=None, metavar="S",
                      help="sample time of the records [s], overriding their time column")
    out = f.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print one JSON document")
    out.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    f.set_defaults(func=run_fit)
