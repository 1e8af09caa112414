"""Folders are pamsim's own (docs/errors.md, "Files pamsim names in its folders").

The files pamsim names itself inside a folder (a sweep's lock, points.csv and
summary, reproduce's results, a partial sidecar, the recordings of ``view DIR``)
and the documents ``--write`` rewrites are checked before anything runs: a planted
symbolic link is not followed, a fifo does not hang the command, a folder where a
file goes is refused. Each case runs ``pamsim`` as a subprocess and checks the exit
code, the one line naming the file, no traceback, and that nothing outside the
folder was written.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from cli_helpers import no_traceback, pamsim

FAST = ["--scenario", "sine-0.5hz", "--plant", "linear", "--cycles", "1", "--warmup-cycles", "0"]


def _spec(tmp_path: Path) -> Path:
    spec = tmp_path / "s.toml"
    spec.write_text('[study]\nname = "s"\nplant = "linear"\ncycles = 1\nwarmup_cycles = 0\n'
                    'scenarios = ["sine-0.5hz"]\ncontrollers = ["dsmc"]\n')
    return spec


def _refused(cases, cwd):
    """Each ``(args, words)`` exits 2 with one error line holding the words, in a fresh
    ``pamsim`` (two at a time); a command that hung would fail the timeout."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = list(pool.map(lambda c: pamsim(c[0], cwd, timeout=60), cases))
    for (args, words), proc in zip(cases, procs, strict=True):
        shown = f"pamsim {' '.join(map(str, args))}\n{proc.stderr}"
        assert proc.returncode == 2 and no_traceback(proc.stderr), shown
        errors = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
        assert len(errors) == 1, shown
        for w in words:
            assert w in errors[0], shown
    return procs


def test_links_planted_in_a_sweep_folder_are_not_followed(tmp_path):
    spec = _spec(tmp_path)
    victim = tmp_path / "victim.txt"
    victim.write_text("the user's own file\n")
    for name in ("lock", "summary", "points"):
        (tmp_path / name).mkdir()
    os.symlink(victim, tmp_path / "lock" / ".pamsim-lock")
    os.symlink(victim, tmp_path / "summary" / "summary.md")
    os.symlink(tmp_path / "elsewhere.csv", tmp_path / "points" / "points.csv")  # dangling
    _refused([(["sweep", spec, "--out", "lock"], ["lock/.pamsim-lock", "symbolic link"]),
              (["sweep", spec, "--out", "summary"], ["summary/summary.md", "symbolic link"]),
              (["sweep", spec, "--out", "points"], ["points/points.csv", "symbolic link"])],
             tmp_path)
    assert victim.read_text() == "the user's own file\n"
    assert not (tmp_path / "elsewhere.csv").exists()
    assert sorted(p.name for p in (tmp_path / "points").iterdir()) == ["points.csv"]
    # the lock and the store are opened without following a link even when one appears
    # after the checks (the API, without the command line's checks)
    from pamsim.errors import ConfigError
    from pamsim.locks import FolderLock
    from pamsim.sweeps.store import PointLog

    for make in (lambda: FolderLock(tmp_path / "lock").__enter__(),
                 lambda: PointLog(tmp_path / "points" / "points.csv", ["key", "status"])):
        try:
            make()
        except ConfigError as exc:
            assert "symbolic link" in str(exc)
        else:
            raise AssertionError("a link was followed")
    assert victim.read_text() == "the user's own file\n"


def test_reproduce_probes_and_locks_its_outputs(tmp_path):
    from pamsim.locks import FolderLock

    for name in ("dir", "fifo", "link", "held"):
        (tmp_path / name).mkdir()
    (tmp_path / "dir" / "results.json").mkdir()  # a folder where the report goes
    os.mkfifo(tmp_path / "fifo" / "results.md")
    os.symlink(tmp_path / "victim.md", tmp_path / "link" / "results.md")
    run = ["reproduce", "--cycles", "1", "--workers", "1", "--out"]
    with FolderLock(tmp_path / "held", "--out"):  # another reproduction holds it
        t0 = time.monotonic()
        _refused([([*run, "dir"], ["dir/results.json", "is a folder"]),
                  ([*run, "fifo"], ["fifo/results.md", "named pipe"]),
                  ([*run, "link"], ["link/results.md", "symbolic link"]),
                  ([*run, "held"], ["'held' is in use by another run", f"pid {os.getpid()}"])],
                 tmp_path)
    assert time.monotonic() - t0 < 60  # refused before the runs (minutes)
    assert not (tmp_path / "victim.md").exists()
    for name in ("dir", "fifo", "link"):
        assert not (tmp_path / name / "img").exists()  # nothing ran, nothing written


_FULL_DISK = """
import json, resource, signal, sys, types
from pamsim.studies import reproduce as r
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails (EFBIG)
resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))
r.results_markdown = lambda *a: "# results\\n"
r.table2_markdown = lambda ident: ""
r.validate = types.SimpleNamespace(section=lambda doc: "")
ident = types.SimpleNamespace(to_json_dict=lambda: {})
rows = {k: [] for k in ("paper", "beyond", "printed", "observer", "retuned")}
try:
    r._write(r.Path(sys.argv[1]), ident, rows, {k: {} for k in r.PAPER_LAW_NAMES},
             {"wall_s": 0.0}, None, {"cells": "x" * 400_000}, [])
except OSError as exc:
    print(json.dumps([exc.strerror, exc.filename]))
"""


def test_reproduce_writes_its_results_whole(tmp_path):
    """A disk that fills up while results.json is written leaves the last complete one,
    no temporary file, and an error naming it."""
    import json
    import subprocess
    import sys

    old = '{"the last": "complete results"}\n'
    (tmp_path / "results.json").write_text(old)
    done = subprocess.run([sys.executable, "-c", _FULL_DISK, str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and no_traceback(done.stderr), done.stderr
    strerror, filename = json.loads(done.stdout)
    assert filename == str(tmp_path / "results.json") and strerror, done.stdout
    assert (tmp_path / "results.json").read_text() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json", "results.md"]


def test_fifos_where_pamsim_reads_or_writes_its_own_files_are_refused(tmp_path):
    spec = _spec(tmp_path)
    for name in ("rec", "pts", "sum", "docs"):
        (tmp_path / name).mkdir()
    os.mkfifo(tmp_path / "rec" / "b.rrd")
    (tmp_path / "rec" / "a.rrd").write_bytes(b"RRF2" + bytes(64))
    os.mkfifo(tmp_path / "pts" / "points.csv")
    os.mkfifo(tmp_path / "sum" / "summary.md")
    os.mkfifo(tmp_path / "run.csv.partial.json")
    for name in ("versions.md", "bench.md", "exchange.md"):
        os.mkfifo(tmp_path / "docs" / name)
    (tmp_path / "docs" / "plain.md").write_text("# no block here\n")
    t0 = time.monotonic()
    _refused([(["view", "rec", "--png", "v.png"], ["rec/b.rrd", "named pipe"]),
              (["sweep", spec, "--out", "pts"], ["pts/points.csv", "named pipe"]),
              (["sweep", spec, "--out", "sum"], ["sum/summary.md", "named pipe"]),
              (["track", *FAST, "--csv", "run.csv"], ["run.csv.partial.json", "named pipe"]),
              (["fmu", "versions", "--write", "docs/versions.md"], ["docs/versions.md",
                                                                    "named pipe"]),
              (["bench", "--write", "docs/bench.md"], ["docs/bench.md", "named pipe"]),
              (["fmu", "exchange", "--write", "docs/exchange.md"], ["docs/exchange.md",
                                                                    "named pipe"]),
              (["fmu", "exchange", "--write", "docs/plain.md"], ["docs/plain.md",
                                                                 "no block"])], tmp_path)
    assert time.monotonic() - t0 < 60  # each refused before its run (exchange: 9 s)
    assert not (tmp_path / "run.csv").exists() and not (tmp_path / "v.png").exists()
    assert (tmp_path / "docs" / "plain.md").read_text() == "# no block here\n"
