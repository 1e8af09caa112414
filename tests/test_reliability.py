"""Nothing is lost when user code, signals, disks or neighbours misbehave (docs/errors.md).

A user's law or FMU that crashes, exits or hangs ends its run (or its sweep point)
with one line, the rest going on and what ran kept, marked partial; SIGTERM and
SIGHUP do what Ctrl-C does; a sweep folder is used by one run at a time and a
damaged store is named and repaired. Processes are waited for by what they do
(a log line, a lock, a child process), never for a fixed time.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from cli_helpers import children, no_traceback, pamsim, run_here, wait_for
from pilaw_helpers import stage_pilaw, zip_tree

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"
LAW = DATA / "faulty_law.py"
EXAMPLE_RIG = ROOT / "examples" / "rig.toml"
FAST = ["--scenario", "sine-0.5hz", "--plant", "linear", "--cycles", "1", "--warmup-cycles", "0"]
MAP = "y=angle_meas,ref=angle_target,u=dp_cmd"


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory):
    """PILaw.fmu whose doStep misbehaves at its 20th call as $PAMSIM_TEST_FAULT says."""
    root = tmp_path_factory.mktemp("faulty")
    tree, cc, headers = stage_pilaw(root)
    flags = ["-fPIC", "-std=c99", "-O1", "-I", str(headers)]
    objcopy = shutil.which("objcopy")
    if objcopy is None:
        pytest.skip("no objcopy")
    obj = str(root / "pilaw.o")
    for cmd in ([cc, *flags, "-c", str(DATA / "pilaw_fmu" / "pilaw.c"), "-o", obj],
                [objcopy, "--redefine-sym", "fmi2DoStep=pilaw_doStep", obj],
                [cc, *flags, "-shared", obj,
                 str(DATA / "faulty_fmu" / "fault.c"), "-o",
                 str(tree / "binaries" / "linux64" / "PILaw.so")]):
        out = subprocess.run(cmd, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
    return zip_tree(tree, root / "Faulty.fmu")


def _partial(csv: Path, periods: int, *words) -> None:
    """``csv`` holds the periods before the fault, and its sidecar says why."""
    assert len(csv.read_text().splitlines()) == periods + 1  # the header, then the rows
    side = json.loads(csv.with_name(csv.name + ".partial.json").read_text())
    assert side["partial"] is True and side["periods"] == periods
    for w in words:
        assert w in side["reason"], side


def test_a_user_law_that_crashes_exits_or_hangs_ends_the_run_in_one_line(tmp_path):
    ctl = f"python:{LAW}:Law"
    cases = [(mode, extra, words) for mode, extra, words in (
        ("segv", [], ["killed by signal 11 (SIGSEGV)", "during step 19"]),
        ("exit", [], ["exited with code 0", "during step 19"]),
        ("hang", ["--step-timeout", "1"], ["step 19 (t = 0.095 s) did not return within 1 s"]),
        ("huge", [], ["returned an integer of about 401 digits"]))]
    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = list(pool.map(lambda c: pamsim(
            ["track", *FAST, "--controller", ctl, "--gain", f"mode={c[0]}", "--csv",
             f"{c[0]}.csv", *c[1]], tmp_path), cases))
    for (mode, _, words), proc in zip(cases, procs, strict=True):
        assert proc.returncode == 1 and no_traceback(proc.stderr), proc.stderr
        error = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
        assert len(error) == 1 and ctl in error[0], proc.stderr
        for w in words:
            assert w in error[0], proc.stderr
        _partial(tmp_path / f"{mode}.csv", 19, ctl)  # nothing of what ran is lost


@pytest.mark.fmu
def test_a_foreign_fmu_that_crashes_exits_or_hangs_ends_the_run_in_one_line(tmp_path,
                                                                            faulty_fmu):
    run = ["track", *FAST, "--controller", f"fmu:{faulty_fmu}", "--fmu-map", MAP,
           "--step-timeout", "1"]
    cases = (("segv", "killed by signal 11 (SIGSEGV)"), ("abort", "signal 6 (SIGABRT)"),
             ("exit", "exited with code 0"), ("hang", "did not return within 1 s"))
    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = list(pool.map(lambda c: pamsim([*run, "--csv", f"{c[0]}.csv"], tmp_path,
                                               env={"PAMSIM_TEST_FAULT": c[0]}), cases))
    for (fault, words), proc in zip(cases, procs, strict=True):
        assert proc.returncode == 1 and no_traceback(proc.stderr), proc.stderr
        assert f"fmu:{faulty_fmu}" in proc.stderr and words in proc.stderr, proc.stderr
        _partial(tmp_path / f"{fault}.csv", 19, words)
    assert not list(tmp_path.glob("**/*.tmp*"))


def test_the_rig_vents_before_it_says_a_user_law_crashed(tmp_path):
    from pamsim.rig.logger import load_log

    rig = ["rig", "run", "--config", EXAMPLE_RIG, "--scenario", "sine-0.5hz", "--dry-run",
           "--plant", "linear", "--no-pacing", "--cycles", "1"]
    proc = pamsim([*rig, "--controller", f"python:{LAW}:Law", "--gain", "mode=segv", "--log",
                   "run.csv", "--rerun", "run.rrd"], tmp_path)
    assert proc.returncode == 1 and no_traceback(proc.stderr), proc.stderr
    assert "SIGSEGV" in proc.stderr and "the valves were vented to 'p0'" in proc.stderr
    meta = load_log(tmp_path / "run.csv").meta
    assert meta["status"].startswith("error: ") and meta["vent_count"] >= 1
    assert "ended_utc" in meta
    side = json.loads((tmp_path / "run.rrd.partial.json").read_text())
    assert side["periods"] == 19 and (tmp_path / "run.rrd").stat().st_size > 1000
    # a safety stop keeps its recording too, marked partial (exit 3)
    cfg = tmp_path / "tight.toml"
    cfg.write_text(EXAMPLE_RIG.read_text().replace("angle_limits_deg = [-30.0, 40.0]",
                                                   "angle_limits_deg = [-5.0, 5.0]"))
    rc, _, err = run_here([*rig[:3], cfg, *rig[4:], "--log", "stop.csv", "--rerun",
                           "stop.rrd"], tmp_path)
    assert rc == 3 and "SAFETY STOP" in err
    assert "SafetyStop" in json.loads((tmp_path / "stop.rrd.partial.json").read_text())["reason"]


def test_a_sweep_survives_points_that_crash_exit_or_hang(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(f'[study]\nname = "s"\nplant = "linear"\ncycles = 1\nwarmup_cycles = 0\n'
                    f'scenarios = ["sine-0.5hz"]\ncontrollers = ["dsmc", "python:{LAW}:Segv", '
                    f'"python:{LAW}:Exit", "python:{LAW}:Hang"]\n')
    args = ["sweep", spec, "--out", "out", "--timeout", "2", "--workers", "2"]
    rc, out, err = run_here(args, tmp_path)
    assert rc == 1 and no_traceback(err), err
    assert "3 of 4 point(s) failed (2 crashed, 1 timed out)" in err, err
    for words in ("killed by signal 11 (SIGSEGV)", "exited with code 0",
                  "did not finish within 2 s"):
        assert words in err, err
    from pamsim.sweeps.store import read_points

    status = {r["controller"].rsplit(":", 1)[-1]: r["status"]
              for r in read_points(tmp_path / "out" / "points.csv")}
    assert status == {"dsmc": "ok", "Segv": "crashed", "Exit": "crashed", "Hang": "timed_out"}
    assert "| sine-0.5hz | DSMC | 1 |" in out
    # a resume runs the crashed points again (a crash may come from outside the point)
    rc, _, err = run_here(args, tmp_path)
    assert rc == 1 and "2 to run" in err and "2 points run, 2 reused" in err, err


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_signals_while_loading_and_while_running_end_in_one_line(tmp_path):
    def started(args, *, importtime=False):
        flags = ["-X", "importtime"] if importtime else []
        # Ctrl-C as a terminal gives it: a test run in the background (where SIGINT is
        # ignored and a child inherits that) must not leave the command deaf to it
        proc = subprocess.Popen([sys.executable, *flags, "-m", "pamsim", *map(str, args)],
                                cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, preexec_fn=_default_sigint)
        # a small pipe: the process cannot run more than a page of output ahead of the
        # line read here, so "numpy was imported" means it is still loading
        fcntl.fcntl(proc.stderr.fileno(), fcntl.F_SETPIPE_SZ, 4096)
        return proc

    def line_of(proc, module):  # read stderr until ``module`` has been imported
        def imported():  # every line there is (one per poll waited 20 ms for each)
            for line in iter(proc.stderr.readline, ""):
                if line.split("|")[-1].strip() == module:
                    return True
            return False  # the process ended without importing it

        return wait_for(imported, 60, module)

    # Ctrl-C while the command line loads (numpy imported, the rest on its way)
    early = started(["track", *FAST], importtime=True)
    line_of(early, "numpy")
    early.send_signal(signal.SIGINT)
    # SIGTERM in a run: track imports MuJoCo when it builds the plant
    track = started(["track", "--scenario", "sine-0.2hz", "--cycles", "500"], importtime=True)
    line_of(track, "mujoco")
    track.send_signal(signal.SIGTERM)
    # SIGTERM on the rig, once its log has rows: vented, the footer written
    log = tmp_path / "run.csv"
    rig = started(["rig", "run", "--config", EXAMPLE_RIG, "--scenario", "sine-0.5hz",
                   "--dry-run", "--plant", "linear", "--no-pacing", "--cycles", "1500",
                   "--log", log])
    wait_for(lambda: log.exists() and len(log.read_text().splitlines()) > 3, 60, "rows")
    rig.send_signal(signal.SIGHUP)
    for proc, code, words in ((early, 130, "interrupted"), (track, 143, "SIGTERM"),
                              (rig, 129, "SIGHUP")):
        _, err = proc.communicate(timeout=60)
        lines = [ln for ln in err.splitlines() if not ln.startswith("import time:")]
        assert proc.returncode == code and no_traceback(err), err
        assert len(lines) == 1 and words in lines[0], err
    meta = json.loads((tmp_path / "run.csv.json").read_text())
    assert meta["status"] == "terminated" and meta["vent_count"] >= 1 and meta["ended_utc"]


@pytest.mark.fmu
def test_a_terminated_sweep_ends_its_workers_and_removes_their_extractions(tmp_path, built):
    fmu = built["paths"][("dsmc", 2)]
    spec = tmp_path / "s.toml"
    spec.write_text(f'[study]\nname = "s"\nplant = "linear"\ncycles = 20\nn_samples = 8\n'
                    f'scenarios = ["sine-0.2hz"]\ncontrollers = ["fmu:{fmu}"]\n'
                    f'[random]\nmodel.d = {{choice = [20, 21, 22, 23]}}\n')
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "pamsim", "sweep", spec, "--out", "out",
                             "--workers", "2"], cwd=tmp_path, stderr=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, text=True,
                            env={**os.environ, "TMPDIR": str(tmp)})
    # the workers run points: each has extracted the FMU into its own folder
    wait_for(lambda: len(list(tmp.glob("pamsim-worker-*/*/binaries"))) >= 1, 60,
             "an extraction")
    workers = children(proc.pid)
    assert workers
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and no_traceback(err), err
    assert "terminated by SIGTERM" in err.splitlines()[-1]
    wait_for(lambda: not any(Path(f"/proc/{p}").exists() for p in workers), 30, "the end")
    assert list(tmp.iterdir()) == []  # no worker folder, no extraction left


def test_a_sweep_folder_is_used_by_one_run_at_a_time(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(f'[study]\nname = "s"\nplant = "linear"\ncycles = 1\nwarmup_cycles = 0\n'
                    f'scenarios = ["sine-0.5hz"]\ncontrollers = ["dsmc", "python:{LAW}:Hang"]\n')
    lock = tmp_path / "out" / ".pamsim-lock"
    first = subprocess.Popen([sys.executable, "-m", "pamsim", "sweep", spec, "--out", "out",
                              "--timeout", "60"], cwd=tmp_path, stderr=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL)
    wait_for(lambda: lock.exists() and lock.stat().st_size, 60, "the lock")
    second = pamsim(["sweep", spec, "--out", "out"], tmp_path)
    assert second.returncode == 2 and no_traceback(second.stderr), second.stderr
    assert "'out' is in use by another run" in second.stderr
    assert f"pid {first.pid}" in second.stderr
    first.kill()  # a holder that dies without releasing the lock
    first.wait(30)
    rc, _, err = run_here(["sweep", spec, "--out", "out", "--timeout", "1"], tmp_path)
    assert "took over the lock" in err and f"pid {first.pid}" in err, err
    assert rc == 1 and "1 timed out" in err  # and the study ran


def test_a_damaged_points_file_is_named_and_its_points_run_again(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('[study]\nname = "s"\nplant = "linear"\ncycles = 1\nwarmup_cycles = 0\n'
                    'scenarios = ["sine-0.5hz"]\ncontrollers = ["dfismc", "dsmc"]\n'
                    '[grid]\ngains.alpha = [0.6, 0.9]\ngains.k_i = [0.01, 1.0]\n'
                    'gains.lam = [0.1, 0.3]\n')
    run = ["sweep", spec, "--out", "out", "--executor", "serial"]
    assert run_here(run, tmp_path)[0] == 0
    store = tmp_path / "out" / "points.csv"
    lines = store.read_bytes().split(b"\n")  # header, 6 rows, ""
    rmste = lines[0].split(b",").index(b"rmste_deg")
    cells = lines[2].split(b",")
    cells[rmste] = b"abc"  # a number that is not one
    lines[2] = b",".join(cells)
    lines[3] = lines[3][:20] + b"\xff\xfe\x00" + lines[3][23:]  # binary bytes
    # the first row twice, and a last line cut short
    store.write_bytes(b"\n".join(lines[:7] + [lines[1], lines[4][:30]]))
    rc, out, err = run_here(run, tmp_path)
    assert rc == 0 and no_traceback(err), err
    for words in ("out/points.csv line 3: column", "not a number",
                  "out/points.csv line 4: not UTF-8",
                  "cut short", "its point runs again", "2 to run"):
        assert words in err, err
    # the report counts every point once: 4 DFISMC and 2 DSMC points
    rc, out, err = run_here(["sweep", spec, "--out", "out", "--report-only"], tmp_path)
    assert rc == 0 and "| sine-0.5hz | DFISMC | 4 |" in out and "| DSMC | 2 |" in out, out
    keep = [ln for ln in store.read_text(errors="replace").splitlines() if ",dsmc," not in ln
            or ",0.3," not in ln]
    store.write_text("\n".join(keep) + "\n")
    rc, out, err = run_here(["sweep", spec, "--out", "out", "--report-only"], tmp_path)
    assert rc == 0 and "1 of 6 points are not in" in err and "| DSMC | 1 |" in out, err


def _listeners(pids: set[int]) -> list[tuple[str, str]]:
    """``(table, local address)`` of every TCP socket in LISTEN state the processes hold."""
    inodes = set()
    for pid in pids:
        for fd in Path(f"/proc/{pid}/fd").glob("*"):
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    out = []
    for table in ("tcp", "tcp6"):
        for line in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
            f = line.split()
            if f[3] == "0A" and f[9] in inodes:
                out.append((table, f[1]))
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads Linux's /proc")
def test_the_screenshot_viewer_listens_on_the_loopback_only_and_is_its_own(tmp_path):
    import socket

    from pamsim.recording.viewer import ViewerError, _family, _stop, spawn_headless_viewer

    squatter = socket.socket()  # something else on rerun's usual port is left alone
    squatter.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        squatter.bind(("127.0.0.1", 9877))
        squatter.listen()
    except OSError:
        pass
    try:
        proc, port = spawn_headless_viewer(tmp_path / "viewer.log")
    except ViewerError as exc:  # no Vulkan adapter here: the refusal is one line
        squatter.close()
        pytest.skip(f"no headless viewer on this machine: {exc}")
    try:
        found = _listeners(_family(proc.pid))
        assert found and port != 9877
        assert all(t == "tcp" and a.startswith("0100007F:") for t, a in found), found
        assert (f"0100007F:{port:04X}") in {a for _, a in found}
    finally:
        _stop(proc)
        squatter.setblocking(False)
        with pytest.raises(BlockingIOError):
            squatter.accept()  # nobody spoke to it
        squatter.close()
