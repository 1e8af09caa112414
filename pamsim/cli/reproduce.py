"""``pamsim reproduce``: the paper's experiments end to end, with the report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from controllers import PAPER_TS

from ..checks import (
    check_mplbackend,
    check_run_length,
    check_workers,
    output_dir,
    output_file,
    own_file,
)
from ..errors import ConfigError
from ..locks import LOCK_FILE
from ..recording.viewer import open_viewer, viewer_command
from ..studies.reproduce import DEFAULT_WORKERS, reproduce
from ..studies.track import DEFAULT_WARMUP_CYCLES
from ..trajectories import DEFAULT_CYCLES, SCENARIOS, scenario
from .common import add_plant_params_arg, add_rerun_args, check_rerun, plant_params, print_json

__all__ = ["register", "run"]


def run(args: argparse.Namespace) -> int:
    check_workers(args.workers)
    if args.cycles < 1:
        raise ConfigError(f"--cycles must be >= 1, got {args.cycles}")
    if args.warmup_cycles < 0:
        raise ConfigError(f"--warmup-cycles must be >= 0, got {args.warmup_cycles}")
    for sid in SCENARIOS:  # the longest scenario decides
        n = scenario(sid).steps(PAPER_TS, args.cycles + args.warmup_cycles)
        check_run_length(n, PAPER_TS, f"--cycles {args.cycles} of {sid}")
    check_rerun(args, many=True)
    output_dir(args.out, "--out")
    output_dir(args.out / "img", "--out")
    check_mplbackend("--out's figures")
    for name, suffix in (("results.md", ".md"), ("results.json", ".json")):
        # a folder, a link or a fifo where the report goes: refused before the run
        output_file(own_file(args.out / name, "the report"), "--out", suffixes=(suffix,),
                    regular=True)
    own_file(args.out / LOCK_FILE, "--out's lock file")

    cmd = "pamsim reproduce " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 else \
        "pamsim reproduce"
    rerun_dir = args.rerun
    if args.rerun_spawn and rerun_dir is None:
        rerun_dir = args.out / "rerun"
    doc = reproduce(args.out, workers=args.workers, cycles=args.cycles,
                    warmup_cycles=args.warmup_cycles, rerun_dir=rerun_dir,
                    progress=not args.json or sys.stderr.isatty(), command=cmd.strip(),
                    params=plant_params(args))
    if args.json:
        print_json(doc)
    else:
        print(f"wrote {args.out / 'results.md'} in {doc['wall_s']:.1f} s")
    if args.rerun_spawn:
        open_viewer(viewer_command([str(rerun_dir)]), wait=False)
    return 0


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce", help="the paper's experiments end to end, with a report",
        description="Identification (Table 2), then every scenario x load x controller "
                    "with Table 3 and retuned gains on the MuJoCo plant, and the pi-smith "
                    "baseline beside them; writes DIR/results.md with Tables 2, 4 and 5 "
                    "beside the paper's, figures in DIR/img and DIR/results.json.")
    p.add_argument("--out", type=Path, default=Path("out"), metavar="DIR",
                   help="report folder (default out; `--out docs` regenerates docs/results.md)")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.add_argument("--workers", type=int, default=DEFAULT_WORKERS, metavar="N",
                   help=f"worker processes (default {DEFAULT_WORKERS})")
    p.add_argument("--cycles", type=int, default=DEFAULT_CYCLES, help="recorded cycles per run")
    p.add_argument("--warmup-cycles", type=int, default=DEFAULT_WARMUP_CYCLES,
                   help="cycles run before the recorded ones and left out of the metrics "
                        f"(default {DEFAULT_WARMUP_CYCLES}: scored from the start, as the "
                        "paper; a warm-up is printed in the report)")
    add_plant_params_arg(p)
    add_rerun_args(p, many=True)
    p.set_defaults(func=run)
