"""``pamsim sweep``: a study (grid / Monte Carlo) of closed-loop runs."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .. import sweeps
from ..checks import (
    check_mplbackend,
    check_timeout,
    check_workers,
    input_file,
    output_dir,
    own_file,
)
from ..docblocks import read_block
from ..errors import ConfigError
from ..locks import LOCK_FILE, FolderLock
from ..plotting import warmed
from ..sweeps.cluster import DASK_LOG
from ..sweeps.executors import EXECUTORS, read_sweep, run_study
from ..sweeps.plan import CONFIRM_POINTS, MIN_TIMEOUT_S, TIMEOUT_FACTOR, check_plan, plan
from ..sweeps.points import expand
from ..sweeps.report import REPORT_BLOCK, check_report_files, md_table, write_report
from ..sweeps.runner import FAILED_STATUSES, check_controllers
from ..sweeps.spec import load_spec
from ..sweeps.store import POINTS_FILE
from .common import add_plant_params_arg, finite_float, plant_params

__all__ = ["register", "run"]


def _say(msg: str) -> None:
    print(f"pamsim sweep: {msg}", file=sys.stderr)


def _failures(rows) -> int:
    """Say which points failed and why; their number."""
    failed = [r for r in rows if r["status"] in FAILED_STATUSES]
    if failed:
        kinds = ", ".join(f"{n} {k.replace('_', ' ')}" for k in FAILED_STATUSES
                          if (n := sum(r["status"] == k for r in failed)))
        _say(f"{len(failed)} of {len(rows)} point(s) failed ({kinds}):")
        for r in failed[:10]:
            _say(f"  point {r['index']} ({r['controller']}, {r['scenario']}) "
                 f"{r['status'].replace('_', ' ')}: {r['error']}")
        if len(failed) > 10:
            _say(f"  ... and {len(failed) - 10} more (points.csv has every one)")
    return len(failed)


def _check_outputs(args, out: Path, study) -> None:
    output_dir(out, "--out")
    for name, what in ((LOCK_FILE, "--out's lock file"), (POINTS_FILE, "the points file"),
                       (DASK_LOG, "Dask's log")):
        own_file(out / name, what)  # a link or a fifo planted in the folder: refused
    check_report_files(study, out, args.fig_dir)
    if args.fig_dir:
        output_dir(args.fig_dir, "--fig-dir")
        check_mplbackend("--fig-dir")
    if args.doc:
        input_file(args.doc, "--doc", writable=True)
        read_block(args.doc, REPORT_BLOCK, study.name)  # the block to replace is there


def run(args: argparse.Namespace) -> int:
    study = load_spec(args.spec)
    params = plant_params(args)
    out = args.out or Path("sweeps") / study.name
    if args.scheduler and args.executor != "dask":
        raise ConfigError(f"--scheduler {args.scheduler!r} needs --executor dask")
    if args.workers is not None:
        check_workers(args.workers)
    if args.timeout is not None:
        check_timeout(args.timeout, "--timeout")
    if args.report_only and (args.check or args.retry_failed):
        raise ConfigError(f"--report-only writes the report of the points already run; "
                          f"{'--check' if args.check else '--retry-failed'} does not go "
                          f"with it")
    size = plan(study, 1 if args.executor == "serial" else args.workers or os.cpu_count() or 1)
    if args.check:
        check_plan(study, size, yes=True)
        _check_outputs(args, out, study)  # what a run would refuse, --check refuses
        if size.points <= CONFIRM_POINTS:
            # draws the models and builds each controller once: they must succeed
            check_controllers(expand(study, base_params=params))
        print(f"{study.source}: valid; {size.line()}")
        return 0
    _check_outputs(args, out, study)
    if not args.report_only:
        check_plan(study, size, yes=args.yes)
    with FolderLock(out, "--out", notes=_say):  # one run (or report) at a time
        return _run_locked(args, study, out, params, size)


def _run_locked(args, study, out: Path, params, size) -> int:
    if args.report_only:
        try:
            result = read_sweep(study, out, base_params=params, progress=_say)
        except ConfigError as exc:
            raise ConfigError(f"--report-only: {exc}") from None
    else:
        _say(f"planned: {size.line()}")
        result = run_study(study, out, executor=args.executor, workers=args.workers,
                           scheduler=args.scheduler, retry_failed=args.retry_failed,
                           progress=_say, base_params=params, timeout_s=args.timeout,
                           last_points=warmed)  # matplotlib ready as the last points run
    command = "pamsim sweep " + " ".join(
        [str(args.spec), "--out", str(out)]
        + (["--fig-dir", str(args.fig_dir)] if args.fig_dir else [])
        + (["--doc", str(args.doc)] if args.doc else []))
    rep = write_report(study, result.rows, out, fig_dir=args.fig_dir, doc=args.doc,
                       command=command)
    print(md_table(rep["summary"]))
    _say(f"{result.computed} points run, {result.skipped} reused; results in {result.path}")
    return 1 if _failures(result.rows) else 0


def register(sub) -> None:
    p = sub.add_parser("sweep", help="run a study (grid / Monte Carlo) of closed-loop runs",
                       description=sweeps.__doc__.split("\n\n")[1].replace("\n", " "))
    p.add_argument("spec", type=Path, metavar="SPEC.toml", help="the study (docs/sweeps.md)")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local process pool (default), a Dask cluster, or this process")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786); without it a "
                        "LocalCluster on 127.0.0.1 is started")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local processes or LocalCluster workers (default: CPU count)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="results folder (default sweeps/<study name>); run again to resume")
    p.add_argument("--fig-dir", type=Path, metavar="DIR",
                   help="where the figures go (default: --out)")
    p.add_argument("--doc", type=Path, metavar="FILE.md",
                   help="replace the study's sweep-report block in this markdown file")
    add_plant_params_arg(p)
    p.add_argument("--retry-failed", action="store_true",
                   help="run again the points recorded as failed (error, timed_out); "
                        "crashed points run again on every resume")
    p.add_argument("--timeout", type=finite_float, metavar="S",
                   help=f"a point's time limit with the local executor [s] (default "
                        f"{TIMEOUT_FACTOR:g} x its estimated time, at least "
                        f"{MIN_TIMEOUT_S:g} s); a point over it is timed_out")
    p.add_argument("--check", action="store_true",
                   help="validate the spec, print the number of points and stop")
    p.add_argument("--report-only", action="store_true",
                   help="write the report from points.csv without running anything")
    p.add_argument("--yes", action="store_true",
                   help=f"run a study above {CONFIRM_POINTS:,} points or an estimated hour "
                        f"(otherwise refused, with its size)")
    p.set_defaults(func=run)
