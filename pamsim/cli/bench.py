"""``pamsim bench``: speed figures, measured side by side in one run (not a test)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..checks import output_file
from ..outputs import replacing
from ..recording.files import check_recording_enabled
from ..studies import bench
from .common import add_plant_params_arg, plant_params, print_json

__all__ = ["register", "run"]


def run(args: argparse.Namespace) -> int:
    check_recording_enabled("the recording benchmark")
    if args.write:
        output_file(args.write, "--write", suffixes=(".md",), regular=True)
    res = bench.run(skip_reproduce=args.skip_reproduce, params=plant_params(args),
                    quick=args.quick)
    if args.write:
        cmd = "pamsim bench --write " + str(args.write)
        with replacing(args.write) as tmp:  # written whole
            tmp.write_text(bench.performance_markdown(res, cmd))
    doc = {k: res[k] for k in bench.JSON_KEYS}
    if args.json:
        print_json(doc)
    else:
        print(json.dumps(doc, indent=1))
    return 0


def register(sub) -> None:
    p = sub.add_parser("bench", help="benchmarks (controller, FMU, closed loop, reproduce)",
                       description=bench.__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument("--write", type=Path, metavar="FILE.md",
                   help="write the performance report (docs/performance.md)")
    p.add_argument("--skip-reproduce", action="store_true",
                   help="leave out the two reproduce runs (saves ~30 s)")
    p.add_argument("--quick", action="store_true",
                   help="leave out the 2,000-point sweeps, local and on Dask (saves ~1 min)")
    add_plant_params_arg(p)
    p.set_defaults(func=run)
