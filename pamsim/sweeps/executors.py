"""Running a study's points: a local process pool, a Dask cluster or this process."""

from __future__ import annotations

import contextlib
import functools
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from controllers import PAPER_TS

from ..checks import check_workers, own_file
from ..errors import ConfigError
from ..locks import FolderLock
from ..plugins import one_line
from ..progress import bar
from ..trajectories import scenario
from ..workers import WorkerPool
from .cluster import CONNECT_TIMEOUT_S, DASK_LOG, logs_to, probe
from .plan import check_plan, plan, point_timeout_s
from .points import Point, expand
from .runner import (
    FAILED_STATUSES,
    RESUMED_STATUSES,
    check_controllers,
    point_row,
    run_point,
    say_native,
    user_code,
)
from .spec import Study, load_spec
from .store import POINTS_FILE, PointLog, fmt_cell, read_store, rows_in_order

__all__ = ["StudyResult", "run_study", "read_sweep", "EXECUTORS", "CONNECT_TIMEOUT_S"]

#: Where points run.
EXECUTORS = ("local", "dask", "serial")


@dataclass
class StudyResult:
    """What :func:`run_study` did: the rows of this study's points, in point order."""

    rows: list[dict[str, Any]]
    computed: int
    skipped: int
    path: Path


def _periods(p: Point) -> int:
    return scenario(p.scenario).steps(PAPER_TS, p.cycles + p.warmup_cycles)


def _limit(p: Point, timeout_s: float | None) -> float:
    """A point's time limit [s]: ``--timeout``, else its estimate's."""
    return timeout_s if timeout_s is not None else point_timeout_s(p.plant, _periods(p))


def _result(out) -> dict:
    """A point's result from its task's :class:`~pamsim.workers.Outcome`."""
    if out.status == "done":
        return out.value
    if out.status == "raised":  # a worker ignores Ctrl-C: whatever it raised is the point's
        return {"status": "error", "error": one_line(out.error)}
    return {"status": out.status, "error": f"its worker process {out.detail}"}


def _local(points, runner, workers, timeout_s):
    """Points in worker processes; a worker that dies or hangs costs its point only, and
    a worker that ran user code is not used again (what the code did to its process
    reaches no other point)."""
    with WorkerPool(min(workers, max(len(points), 1))) as pool:
        for i, out in pool.imap_unordered(runner, points,
                                          timeout_s=lambda p: _limit(p, timeout_s),
                                          retire=user_code):
            yield points[i], _result(out)


def _in_child(point: Point, runner, timeout_s: float | None) -> dict:
    """``runner(point)`` on a Dask worker: a point with user code runs in a process of its
    own there (forked, ended with what it started), under its time limit."""
    if not user_code(point):
        return runner(point)
    with WorkerPool(1) as pool:
        for _, out in pool.imap_unordered(runner, [point], retire=user_code,
                                          timeout_s=_limit(point, timeout_s)):
            return _result(out)
    return {"status": "error", "error": "its process gave no result"}


#: Tasks per Dask worker a study's points are cut into (at least): enough for the workers
#: to share the last ones out, few enough that a task's own cost is spread over many
#: points.
TASKS_PER_WORKER = 4
#: Most points of one Dask task.
MAX_POINTS_PER_TASK = 25


def points_per_task(n: int, workers: int) -> int:
    """Points of each Dask task for ``n`` points on ``workers`` workers: one task costs
    the scheduler, the network and the serialisation of its arguments and result
    (milliseconds), a point a few tens of them, so points go to the workers in batches.

    >>> points_per_task(2000, 2), points_per_task(6, 2), points_per_task(100, 2)
    (25, 1, 13)
    """
    return max(1, min(MAX_POINTS_PER_TASK, -(-n // (max(1, workers) * TASKS_PER_WORKER))))


def _in_batch(points: list[Point], runner, timeout_s: float | None) -> list[dict]:
    """:func:`_in_child` of each of ``points`` (a Dask task), their results in order."""
    return [_in_child(p, runner, timeout_s) for p in points]


def _serial(points, runner):
    for p in points:
        yield p, runner(p)


def _reach(address: str) -> None:
    """Fail fast on a TCP scheduler address nothing listens on, that does not answer
    within :data:`CONNECT_TIMEOUT_S` or that is not a Dask scheduler (or is malformed)."""
    url = urlsplit(address if "://" in address else f"tcp://{address}")
    if url.scheme != "tcp":
        return  # tls://, ucx://, inproc://: left to distributed
    try:
        host, port = url.hostname, url.port
    except ValueError:
        host, port = None, None
    if not host or port is None:
        raise ConfigError(f"--scheduler {address!r}: expected tcp://HOST:PORT, e.g. "
                          f"tcp://10.0.0.5:8786")
    probe(address, host, port)


def _dask(points, runner, workers, scheduler, processes=True, timeout_s=None):
    try:
        from distributed import Client, LocalCluster  # the cluster extra: imported on use
        from distributed import as_completed as dask_completed  # the same
    except ImportError:
        raise ConfigError("--executor dask needs dask.distributed: pip install "
                          "'pamsim[cluster]'") from None
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"the Dask scheduler at {scheduler!r} did not answer within "
                              f"{CONNECT_TIMEOUT_S:g} s ({type(exc).__name__}: {exc}); is "
                              f"it running? Without --scheduler a local cluster is "
                              f"started") from None
    else:
        # tcp on the loopback only, no dashboard: nothing listens beyond this machine
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=processes,
                               protocol="tcp://", host="127.0.0.1", scheduler_port=0,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        yield from _batches_on(client, dask_completed, points, runner, workers, timeout_s)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _batches_on(client, dask_completed, points, runner, workers: int, timeout_s):
    """The points on ``client`` in tasks of :func:`points_per_task` points each, every
    point with its result as its task ends. A task whose worker died (KilledWorker)
    has each of its points crashed (run again on resume), one that failed otherwise
    each in error."""
    size = points_per_task(len(points), workers)
    batches = [points[i:i + size] for i in range(0, len(points), size)]
    futures = client.map(functools.partial(_in_batch, runner=runner, timeout_s=timeout_s),
                         batches, key=[f"pamsim-points-{b[0].key}-{b[0].index}-{len(b)}"
                                       for b in batches], pure=False)
    by_key = {f.key: b for f, b in zip(futures, batches, strict=True)}
    for fut in dask_completed(futures):
        batch = by_key[fut.key]
        try:
            results = fut.result()
        except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker
            # a worker that died in the task (KilledWorker) is a crash, not a result
            status = "crashed" if type(exc).__name__ == "KilledWorker" else "error"
            results = [{"status": status, "error": f"{type(exc).__name__}: {exc}"}] * len(batch)
        yield from zip(batch, results, strict=True)
        fut.release()


def _stream(executor, points, runner, workers, scheduler, dask_processes, timeout_s):
    if executor == "serial":
        return _serial(points, runner)
    if executor == "local":
        return _local(points, runner, workers, timeout_s)
    return _dask(points, runner, workers, scheduler, dask_processes, timeout_s)


def run_study(study: Study | str | Path, out, *, executor: str = "local",
              workers: int | None = None, scheduler: str | None = None,
              runner: Callable[[Point], dict] | None = None, retry_failed: bool = False,
              points: Sequence[Point] | None = None, dask_processes: bool = True,
              progress: Callable[[str], None] | None = None, bar_enabled: bool = True,
              base_params=None, timeout_s: float | None = None,
              last_points: Callable[[], None] | None = None) -> StudyResult:
    """Run the points of ``study`` that ``out/points.csv`` does not have yet.

    Parameters
    ----------
    study : Study or path
        A validated study, or the path of its TOML spec (:func:`~.spec.load_spec`).
    out : path
        Folder of ``points.csv`` (created); a study run again on it resumes. The
        folder is locked while the study runs (:class:`pamsim.locks.FolderLock`).
    executor : str
        ``"local"`` (worker processes that survive a crashed or hung point), ``"dask"``
        (``scheduler`` address, or a LocalCluster on 127.0.0.1 with ``workers`` workers
        and no dashboard) or ``"serial"`` (this process, for debugging).
    workers : int, optional
        Local processes or LocalCluster workers (default: the CPU count; at most
        :data:`pamsim.checks.MAX_WORKERS_PER_CORE` per core).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``), with ``executor="dask"``.
    runner : callable, optional
        ``runner(point) -> result dict``; default :func:`~.runner.run_point`.
    retry_failed : bool
        Run again the points recorded as failed (``error``, ``timed_out``); ``crashed``
        points are run again on every resume.
    points : sequence of Point, optional
        The study's points if already expanded (:func:`~.points.expand`).
    dask_processes : bool
        The LocalCluster's workers are processes (default) or threads.
    progress : callable, optional
        ``progress(message)`` for what happens (failed points, totals, damaged rows).
    bar_enabled : bool
        Show a progress bar on a terminal.
    base_params : PlantParams, optional
        The MuJoCo plant of every point (default: the default plant).
    timeout_s : float, optional
        A point's time limit [s] (default :func:`~.plan.point_timeout_s`): with the local
        executor, and on Dask for the points that run user code (each in a process of
        its own on its worker).
    last_points : callable, optional
        Called once as the last points run (no more left than workers): the report's
        start overlaps them.

    Returns
    -------
    StudyResult
        The rows of the study's points in point order, how many were run and reused.
    """
    study, workers, runner, pts = _prepared(study, executor, workers, scheduler, runner,
                                            points, base_params)
    say = progress or (lambda s: None)
    how = (executor, runner, workers, scheduler, dask_processes, timeout_s, last_points)
    done, todo, unique, path = _run_locked(study, out, pts, how, retry_failed, bar_enabled, say)
    return StudyResult(rows=rows_in_order(pts, done)[0], computed=len(unique),
                       skipped=len(pts) - len(todo), path=path)


def _run_locked(study: Study, out, pts, how: tuple, retry_failed: bool, bar_enabled: bool,
                say):
    """:func:`run_study`'s points run with ``out`` locked: the rows by key, the points
    still to run when it started, the distinct ones run, and the store's path. ``how``
    is (executor, runner, workers, scheduler, dask_processes, timeout_s, last_points)."""
    executor, runner, workers, scheduler, dask_processes, timeout_s, last_points = how
    with FolderLock(out, "--out", notes=say):
        log = PointLog(Path(out) / POINTS_FILE, study.columns())
        try:
            done, todo, unique = _todo(log, pts, retry_failed, say)
            say(f"{len(pts)} points, {len(pts) - len(todo)} already in {log.path}, "
                f"{len(unique)} to run ({executor})")
            quiet = (logs_to(Path(out) / DASK_LOG, say) if executor == "dask" and unique
                     else contextlib.nullcontext())
            with quiet:  # distributed's logging in a file, off the terminal
                stream = _stream(executor, unique, runner, workers, scheduler,
                                 dask_processes, timeout_s)
                _record(stream, log, done, len(unique), f"sweep {study.name}", bar_enabled,
                        say, (workers, last_points))
        finally:
            log.close()
    return done, todo, unique, log.path


def _prepared(study, executor: str, workers, scheduler, runner, points, base_params):
    """:func:`run_study`'s inputs checked before points.csv is opened: the study, the
    workers, the runner and the points (ConfigError naming the first that cannot run)."""
    if not isinstance(study, Study):
        study = load_spec(study)
    if executor not in EXECUTORS:
        raise ConfigError(f"unknown executor {executor!r}; expected {', '.join(EXECUTORS)}")
    workers = check_workers(workers, "workers") if workers is not None else os.cpu_count() or 1
    check_plan(study, plan(study, workers), yes=True)
    if executor == "dask" and scheduler:
        _reach(scheduler)  # before any point is drawn
    runner = runner or run_point
    pts = list(points) if points is not None else expand(study, base_params=base_params)
    if runner is run_point:
        check_controllers(pts)  # one clear error before points.csv is opened
        say_native(pts)  # said once here, not by every worker
    return study, workers, runner, pts


def _todo(log: PointLog, pts, retry_failed: bool, say):
    """``(done rows by key, points to run, the distinct ones)``; damaged rows said."""
    for problem in log.problems:
        say(f"{problem}; its point runs again")
    again = FAILED_STATUSES if retry_failed else RESUMED_STATUSES
    done = {k: r for k, r in log.done.items() if r["status"] not in again}
    todo = [p for p in pts if p.key not in done]
    # two points with the same parameters (a repeated draw) run once
    return done, todo, list({p.key: p for p in todo}.values())


def _record(stream, log: PointLog, done: dict, n: int, label: str, bar_enabled: bool,
            say, tail: tuple = (0, None)) -> None:
    """The rows of ``stream`` into ``log`` and ``done``; ``tail`` is (workers, a callable
    called once when no more than that many points are left)."""
    t0 = time.perf_counter()
    left, (workers, last_points) = n, tail
    with bar(n, label, enabled=bar_enabled, unit="point") as pbar:
        for p, result in stream:
            left -= 1
            if last_points is not None and left <= workers:
                last_points()
                last_points = None
            row = point_row(p, result)
            log.append(row)
            done[p.key] = {c: fmt_cell(row.get(c, "")) for c in log.columns}
            if row["status"] in FAILED_STATUSES:
                say(f"point {p.index} ({p.controller}, {p.scenario}) "
                    f"{row['status'].replace('_', ' ')}: {row['error']}")
            pbar.update(1)
    say(f"{n} point(s) run in {time.perf_counter() - t0:.0f} s")


def read_sweep(study: Study | str | Path, out, *, base_params=None,
                progress: Callable[[str], None] | None = None) -> StudyResult:
    """The rows ``out/points.csv`` holds of the study's points, running none (a report of
    what ran so far).

    Parameters
    ----------
    study : Study or path
        A validated study, or the path of its TOML spec.
    out : path
        The study's folder.
    base_params : PlantParams, optional
        The MuJoCo plant the points were run on (part of each point's key).
    progress : callable, optional
        ``progress(message)`` for damaged lines and points not run yet.

    Returns
    -------
    StudyResult
        One row per point found, in point order (none computed); a ConfigError when the
        folder has no points file, or none of this study's points.
    """
    if not isinstance(study, Study):
        study = load_spec(study)
    say = progress or (lambda message: None)
    path = own_file(Path(out) / POINTS_FILE, "the points file")
    if not path.is_file():
        raise ConfigError(f"no {path} to report on; run the study first")
    header, stored, problems = read_store(path)
    if header != study.columns():
        raise ConfigError(f"{path} is not a points file of this study (its columns "
                          f"differ); run the study")
    for problem in problems:
        say(f"warning: {problem}; its point is left out until the study runs again")
    rows, missing = rows_in_order(expand(study, base_params=base_params), stored)
    if not rows:
        raise ConfigError(f"{path} has no point of this study (its points are of another "
                          f"study or of other sources); run the study")
    if missing:
        say(f"warning: {len(missing)} of {len(rows) + len(missing)} points are not in "
            f"{path} (point {', '.join(map(str, missing[:5]))}"
            f"{', ...' if len(missing) > 5 else ''}); the report covers the "
            f"{len(rows)} that are: run the study to complete it")
    return StudyResult(rows, 0, len(rows), path)

