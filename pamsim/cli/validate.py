"""``pamsim validate``: the paper's laws on the plant against Tables 4 and 5.

Both laws without learning (``variant="delay"``, Table 3 gains), designed on the
plant's own multisine model, every scenario with and without the load, ten cycles
from the start; each cell beside the paper's RMSTE, marked calibration (Table 4's
DSMC column, which ``pamsim plant fit`` may use) or held out. ``--json`` prints one
document::

    {"cells": [{"scenario", "load_kg", "controller", "plant_rmste_deg",
                "paper_rmste_deg", "ratio", "role"}, ...],
     "targets": [{"target", "wanted", "plant", "met"}, ...],
     "design_model": {...}, "protocol": {...}}

Exit code 1 when a target on the held-out cells is missed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..checks import IMAGE_SUFFIXES, check_workers, output_file
from ..plant.capacity import check_load
from ..studies import validate as study
from .common import add_plant_params_arg, plant_params, print_json

__all__ = ["register", "run"]


def _print(doc) -> None:
    print(f"{'scenario':<11} {'load':>6} {'law':<7} {'plant':>6} {'paper':>6} {'ratio':>6}  role")
    for r in doc["cells"]:
        print(f"{r['scenario']:<11} {r['load_kg']:>4g}kg {r['controller']:<7} "
              f"{r['plant_rmste_deg']:>6.2f} {r['paper_rmste_deg']:>6.2f} {r['ratio']:>6.2f}  "
              f"{r['role']}")
    print()
    width = max(len(t["target"]) for t in doc["targets"])
    for t in doc["targets"]:
        print(f"{t['target']:<{width}}  {t['wanted']:>12}  {t['plant']:>9}  "
              f"{'ok' if t['met'] else 'MISSED'}")


def run(args: argparse.Namespace) -> int:
    check_workers(args.workers)
    if args.png is not None:
        output_file(args.png, "--png", suffixes=IMAGE_SUFFIXES)
    params = plant_params(args)
    check_load(max(study.LOADS_KG), params)
    doc = study.validate(params, workers=args.workers, png=args.png)
    if args.json:
        print_json(doc)
    else:
        _print(doc)
    return 0 if all(t["met"] for t in doc["targets"]) else 1


def register(sub) -> None:
    p = sub.add_parser(
        "validate", help="the paper's laws on the plant beside Tables 4 and 5",
        description="Both laws without learning (the delay variant, Table 3 gains), "
                    "designed on the plant's own multisine model, on every scenario with "
                    "and without the load, ten cycles from the start: each cell's RMSTE "
                    "beside the paper's, marked calibration (Table 4's DSMC column) or "
                    "held out, and the targets on the held-out cells (docs/plant.md). "
                    "Exit code 1 when a target is missed.")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.add_argument("--png", type=Path, default=None, metavar="FILE.png",
                   help="also draw plant against paper RMSTE for every cell")
    p.add_argument("--workers", type=int, default=2, metavar="N", help="worker processes")
    add_plant_params_arg(p)
    p.set_defaults(func=run)
