"""``pamsim tune`` and ``pamsim robustness``: the two studies behind documented figures."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..checks import check_workers, input_file, output_file
from ..docblocks import read_block, replace_block
from ..errors import ConfigError
from ..laws import TUNED_FILE
from ..resources import data_file
from ..studies import robustness, tune
from ..trajectories import DEFAULT_CYCLES
from .common import add_plant_params_arg, plant_params

__all__ = ["register", "run_tune", "run_robustness"]


def run_tune(args: argparse.Namespace) -> int:
    out = args.out or data_file(TUNED_FILE)
    output_file(out, "--out", suffixes=(".json",))
    check_workers(args.workers)
    doc = tune.search(args.workers, params=plant_params(args))
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(doc, indent=1) + "\n")
    for law in tune.GRID:
        print(f"{law}: {doc[law]}", file=sys.stderr)
    print(f"wrote {out}", file=sys.stderr)
    return 0


def run_robustness(args: argparse.Namespace) -> int:
    if args.write:
        input_file(args.write, "--write", writable=True)
        read_block(args.write, robustness.BLOCK)  # the block to replace is there
    if args.cycles < 1:
        raise ConfigError(f"--cycles must be >= 1, got {args.cycles}")
    text = robustness.markdown(robustness.study(cycles=args.cycles))
    sys.stdout.write(text)
    if args.write:
        replace_block(args.write, robustness.BLOCK, text)
    return 0


def register(sub) -> None:
    t = sub.add_parser("tune", help="search the retuned gains of both laws (minutes)",
                       description=tune.__doc__.split("\n\n")[1].replace("\n", " "))
    t.add_argument("--workers", type=int, default=2, metavar="N", help="worker processes")
    t.add_argument("--out", type=Path, metavar="FILE.json",
                   help=f"where to write the result (default: pamsim/data/{TUNED_FILE})")
    add_plant_params_arg(t)
    t.set_defaults(func=run_tune)
    r = sub.add_parser("robustness",
                       help="the laws on their own design model, nominal and mismatched",
                       description=robustness.__doc__.split("\n\n")[1].replace("\n", " "))
    r.add_argument("--write", type=Path, metavar="FILE.md",
                   help="replace the robustness block of this document (docs/derivation.md)")
    r.add_argument("--cycles", type=int, default=DEFAULT_CYCLES,
                   help="recorded cycles per run")
    r.set_defaults(func=run_robustness)
