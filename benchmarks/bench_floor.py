"""The main jobs against their floor: ``pamsim reproduce`` and a sweep, measured whole.

A job's floor is what its simulations cost at the native loop's speed: the simulated
seconds of every run it makes (identification and authority included) divided by the
native loop's real-time factor (measured in the same bench run, on one core), divided
by the worker processes. ``reproduce_vs_floor`` is the wall time of ``pamsim
reproduce`` (its default workers, from the command's start to its exit) over that,
``figures_cpu_s`` the CPU time its workers spent drawing its figures;
``sweep_vs_floor`` the same for ``pamsim sweep`` of :data:`SWEEP_SPEC` (200 points, the
gait, 2 workers), beside the wall time of its points alone (``run_study``) and the
supervised pool's own cost per task; ``sweep_2000_vs_floor`` the same sweep at 2,000
points, and ``sweep_dask_vs_local`` its wall time on ``--executor dask`` (a LocalCluster
of as many worker processes) over the local executor's. Each also gives the CPU time
of its processes, which a machine shared with other work inflates less than the wall
time.

Run: ``python benchmarks/bench_floor.py [--json] [--points N] [--skip-reproduce]``
(takes the native loop's factor from benchmarks/bench_native.py).
"""

from __future__ import annotations

import argparse
import csv
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The sweep of ``sweep_vs_floor``: design models drawn from Table 2, both laws designed
#: on each and run on the nominal plant for the gait, 100 draws x 2 laws = 200 points.
SWEEP_SPEC = """\
[study]
name = "bench-gait"
plant = "mujoco"
seed = 1
n_samples = {samples}
cycles = 3
scenarios = ["gait-2.5s"]
controllers = ["dfismc", "dsmc"]
gains = "table3"

[model_draw]
source = "table2"
mode = "independent"
sd_scale = 1.0
center = "table2"
"""
#: Worker processes of the sweep.
SWEEP_WORKERS = 2
#: Points of the large sweep (``sweep_2000_vs_floor``, ``sweep_dask_vs_local``).
LARGE_POINTS = 2000


def floor_s(sim_s: float, native_rtf: float, workers: int) -> float:
    """The floor of a job that simulates ``sim_s`` [s]: that time at the native loop's
    real-time factor, shared by ``workers`` processes [s]."""
    return sim_s / native_rtf / workers


def _timed(cmd: list[str]) -> tuple[float, float, subprocess.CompletedProcess]:
    """``(wall [s], CPU of the command and its workers [s], the finished process)``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc


def reproduce_run(workers: int | None = None) -> dict:
    """A whole ``pamsim reproduce`` in a fresh process (``workers`` None: its default):
    its wall and CPU time [s] and its ``--json`` document."""
    extra = [] if workers is None else ["--workers", str(workers)]
    with tempfile.TemporaryDirectory() as tmp:
        wall, cpu, proc = _timed([sys.executable, "-m", "pamsim", "reproduce", "--out", tmp,
                                  *extra, "--json"])
    return {"wall_s": wall, "cpu_s": cpu, "document": json.loads(proc.stdout)}


def reproduce(native_rtf: float) -> dict:
    """``pamsim reproduce`` (default workers) against its floor."""
    from pamsim.studies.reproduce import DEFAULT_WORKERS

    run = reproduce_run()
    doc = run["document"]
    floor = floor_s(doc["sim_s"], native_rtf, DEFAULT_WORKERS)
    engines = [r["engine"] for r in doc["runs"]]
    return {"reproduce_vs_floor": run["wall_s"] / floor, "wall_s": run["wall_s"],
            "cpu_s": run["cpu_s"], "own_wall_s": doc["wall_s"], "floor_s": floor,
            "figures_cpu_s": sum(f["cpu_s"] for f in doc["figures"]),
            "figures": len(doc["figures"]),
            "floor_cpu_s": doc["sim_s"] / native_rtf, "sim_s": doc["sim_s"],
            "workers": DEFAULT_WORKERS, "runs": len(engines),
            "python_runs": engines.count("python")}


def _row(x):
    """A row like a sweep point's, for the pool's own cost."""
    return {f"column_{i}": float(x) + i for i in range(30)}


def pool_cost_ms(tasks: int = 400, workers: int = SWEEP_WORKERS) -> float:
    """Wall time of the supervised pool per task that does nothing but return a row
    [ms], times the workers: what each point of a sweep pays for its isolation."""
    from pamsim.workers import WorkerPool

    with WorkerPool(workers) as pool:
        list(pool.imap_unordered(_row, range(workers)))  # the workers started
        t0 = time.perf_counter()
        for _ in pool.imap_unordered(_row, range(tasks)):
            pass
        return (time.perf_counter() - t0) / tasks * workers * 1e3


def _points_wall_s(spec: Path, out: Path) -> tuple[float, float]:
    """``run_study`` alone on the study (this process, its imports made): the points'
    wall time [s] and their simulated seconds."""
    from pamsim.sweeps.executors import run_study

    t0 = time.perf_counter()
    res = run_study(spec, out, workers=SWEEP_WORKERS, bar_enabled=False)
    return time.perf_counter() - t0, float(sum(r["sim_s"] for r in res.rows))


def _sweep_command(spec: Path, out: Path, *extra: str) -> tuple[float, float, float, list]:
    """``pamsim sweep`` of ``spec`` into ``out`` on :data:`SWEEP_WORKERS` workers: its
    wall and CPU time [s], the simulated seconds of its points and its rows."""
    wall, cpu, _ = _timed([sys.executable, "-m", "pamsim", "sweep", str(spec), "--out",
                           str(out), "--workers", str(SWEEP_WORKERS), "--yes", *extra])
    with (out / "points.csv").open() as f:
        rows = sorted(csv.DictReader(f), key=lambda r: int(r["index"]))
    return wall, cpu, sum(float(r["sim_s"]) for r in rows), rows


def large_sweep(native_rtf: float, points: int = LARGE_POINTS, dask: bool = True) -> dict:
    """The sweep of :data:`SWEEP_SPEC` at ``points`` points, on the local executor against
    its floor (``sweep_2000_vs_floor``) and, with ``dask``, on a LocalCluster of as many
    worker processes (``sweep_dask_vs_local``: its wall time over the local one's; the
    rows of both the same)."""
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "bench-gait.toml"
        spec.write_text(SWEEP_SPEC.format(samples=points // 2))
        wall, cpu, sim_s, rows = _sweep_command(spec, Path(tmp) / "local")
        out = {"sweep_2000_vs_floor": wall / floor_s(sim_s, native_rtf, SWEEP_WORKERS),
               "points": len(rows), "wall_s": wall, "cpu_s": cpu, "sim_s": sim_s,
               "floor_s": floor_s(sim_s, native_rtf, SWEEP_WORKERS)}
        if dask:
            d_wall, d_cpu, _, d_rows = _sweep_command(spec, Path(tmp) / "dask",
                                                      "--executor", "dask")
            same = [{k: v for k, v in r.items() if k != "wall_s"} for r in rows] == \
                [{k: v for k, v in r.items() if k != "wall_s"} for r in d_rows]
            out.update(sweep_dask_vs_local=d_wall / wall, dask_wall_s=d_wall,
                       dask_cpu_s=d_cpu, dask_rows_same=same)
    return out


def sweep(native_rtf: float) -> dict:
    """``pamsim sweep`` of :data:`SWEEP_SPEC` with :data:`SWEEP_WORKERS` workers against
    its floor; the points alone and the pool's cost per task beside it."""
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "bench-gait.toml"
        spec.write_text(SWEEP_SPEC.format(samples=100))
        wall, cpu, sim_s, _ = _sweep_command(spec, Path(tmp) / "cmd")
        points_wall, _ = _points_wall_s(spec, Path(tmp) / "api")
    floor = floor_s(sim_s, native_rtf, SWEEP_WORKERS)
    return {"sweep_vs_floor": wall / floor, "points_vs_floor": points_wall / floor,
            "wall_s": wall, "cpu_s": cpu, "points_wall_s": points_wall, "floor_s": floor,
            "floor_cpu_s": sim_s / native_rtf, "sim_s": sim_s, "points": 200,
            "workers": SWEEP_WORKERS, "pool_ms_per_task": pool_cost_ms()}


def measure(native_rtf: float | None = None, reproduce_too: bool = True,
            large_points: int | None = LARGE_POINTS) -> dict:
    """Both jobs against their floor (``native_rtf`` measured here if not given), and
    the large sweep of ``large_points`` points (None: left out)."""
    if native_rtf is None:
        from pamsim.benchmarks.bench_native import measure as native

        native_rtf = native(repeat=5)["native_loop_rtf"]
    out = {"native_loop_rtf": native_rtf, "sweep": sweep(native_rtf)}
    if large_points:
        out["large_sweep"] = large_sweep(native_rtf, large_points)
    if reproduce_too:
        out["reproduce"] = reproduce(native_rtf)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    ap.add_argument("--points", type=int, default=LARGE_POINTS,
                    help=f"points of the large sweep (default {LARGE_POINTS}; 0 leaves it out)")
    ap.add_argument("--skip-reproduce", action="store_true", help="leave out reproduce")
    args = ap.parse_args(argv)
    r = measure(reproduce_too=not args.skip_reproduce, large_points=args.points or None)
    if args.json:
        print(json.dumps(r))
    else:
        for job in ("reproduce", "sweep"):
            if job not in r:
                continue
            j = r[job]
            print(f"{job}: {j['wall_s']:.1f} s wall, {j['cpu_s']:.1f} s CPU; floor "
                  f"{j['floor_s']:.1f} s ({j['sim_s']:.0f} simulated s at "
                  f"{r['native_loop_rtf']:.0f}x over {j['workers']} workers): "
                  f"{j[f'{job}_vs_floor']:.2f}")
        if "large_sweep" in r:
            j = r["large_sweep"]
            print(f"sweep of {j['points']} points: {j['wall_s']:.1f} s wall, floor "
                  f"{j['floor_s']:.1f} s: {j['sweep_2000_vs_floor']:.2f}; on Dask "
                  f"{j['dask_wall_s']:.1f} s: {j['sweep_dask_vs_local']:.2f} of the local "
                  f"executor's (rows {'the same' if j['dask_rows_same'] else 'DIFFERENT'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
