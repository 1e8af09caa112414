"""User code is sealed off (docs/errors.md, "User code is sealed off").

A ``python:`` law or a foreign FMU that changes its process, raises what is not an
``Exception``, breaks its own objects, prints or forks reaches no other point and no
other output: each case runs ``pamsim`` as a subprocess and checks the exit code, the
one line naming the controller, that no traceback is printed and that nothing of the
other points is lost.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from cli_helpers import cache_with_plugin, no_traceback, pamsim, wait_for
from pilaw_helpers import stage_pilaw, zip_tree

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"
LAW = DATA / "hostile_law.py"
EXAMPLE_RIG = ROOT / "examples" / "rig.toml"
FAST = ["--scenario", "sine-0.5hz", "--plant", "linear", "--cycles", "1", "--warmup-cycles", "0"]
RIG = ["rig", "run", "--config", EXAMPLE_RIG, "--scenario", "sine-0.5hz", "--dry-run",
       "--plant", "linear", "--no-pacing", "--cycles", "1", "--yes"]
MAP = "y=angle_meas,ref=angle_target,u=dp_cmd"


def _law(name: str = "Law") -> str:
    return f"python:{LAW}:{name}"


def _both(jobs, cwd, env=None):
    """``pamsim`` for each argument list, two at a time."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(lambda args: pamsim(args, cwd, env, timeout=120), jobs))


def _one_error(proc, *words) -> str:
    """The run failed with exit 1 and one error line holding ``words``; returned."""
    assert proc.returncode == 1 and no_traceback(proc.stderr), proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
    assert len(errors) == 1, proc.stderr
    for w in words:
        assert w in errors[0], proc.stderr
    assert "bug in pamsim" not in proc.stderr and "installation" not in proc.stderr
    return errors[0]


def _spec(tmp_path: Path, controllers, name="s.toml") -> Path:
    spec = tmp_path / name
    listed = ", ".join(f'"{c}"' for c in controllers)
    spec.write_text(f'[study]\nname = "s"\nplant = "linear"\ncycles = 1\nwarmup_cycles = 0\n'
                    f'scenarios = ["sine-0.5hz"]\ncontrollers = [{listed}]\n')
    return spec


def _rows(folder: Path) -> dict[str, dict]:
    from pamsim.sweeps.store import read_points

    return {r["controller"].rsplit(":", 1)[-1]: r for r in read_points(folder / "points.csv")}


# -- class: process-wide state -------------------------------------------------------
def test_a_law_that_patches_its_process_reaches_no_other_point(tmp_path):
    """Its constructor replaces pamsim's RMSTE and changes the working folder; the
    built-in points after it, in the same single worker, are scored as without it."""
    spec = _spec(tmp_path, [_law("Patch"), "dsmc", "dfismc"])
    clean = _spec(tmp_path, ["dsmc", "dfismc"], "clean.toml")
    local, ref = _both([["sweep", spec, "--out", "out", "--workers", "1"],
                        ["sweep", clean, "--out", "clean", "--workers", "1"]], tmp_path)
    assert local.returncode == 0 and no_traceback(local.stderr), local.stderr
    rows, want = _rows(tmp_path / "out"), _rows(tmp_path / "clean")
    for law in ("dsmc", "dfismc"):
        assert rows[law]["status"] == "ok" and rows[law]["rmste_deg"] > 0.1, rows
        assert rows[law]["rmste_deg"] == want[law]["rmste_deg"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clean", "clean.toml", "out",
                                                          "s.toml"]


# -- class: BaseException ------------------------------------------------------------
@pytest.mark.parametrize("mode, raised", [("base", "OwnBase: own base"),
                                          ("kbd", "KeyboardInterrupt: own")])
def test_a_base_exception_of_the_users_is_the_runs_error(tmp_path, mode, raised):
    track, rig = _both([["track", *FAST, "--controller", _law(), "--gain", f"mode={mode}",
                         "--csv", "run.csv"],
                        [*RIG, "--controller", _law(), "--gain", f"mode={mode}", "--log",
                         "rig.csv"]], tmp_path)
    for proc in (track, rig):
        _one_error(proc, _law(), "step(", raised)
    assert "interrupted" not in track.stderr  # the law's own KeyboardInterrupt is no Ctrl-C
    assert (tmp_path / "run.csv.partial.json").exists()
    meta = json.loads((tmp_path / "rig.csv.json").read_text())
    assert meta["status"].startswith("error: ") and raised in meta["status"]


def test_a_sweep_goes_on_past_base_exceptions_and_a_resume_finishes(tmp_path):
    spec = _spec(tmp_path, [_law("Base"), "dsmc", _law("Kbd"), "pi-smith"])
    run = ["sweep", spec, "--out", "out", "--workers", "2"]
    first = pamsim(run, tmp_path, timeout=120)
    assert first.returncode == 1 and no_traceback(first.stderr), first.stderr
    assert "2 of 4 point(s) failed (2 error)" in first.stderr, first.stderr
    rows = _rows(tmp_path / "out")
    assert {k: r["status"] for k, r in rows.items()} == {
        "Base": "error", "dsmc": "ok", "Kbd": "error", "pi-smith": "ok"}
    assert "OwnBase: own base" in rows["Base"]["error"]
    again = pamsim(run, tmp_path, timeout=120)  # one after the other: the folder's lock
    retried = pamsim([*run, "--retry-failed"], tmp_path, timeout=120)
    for proc, words in ((again, "0 to run"), (retried, "2 to run")):
        assert proc.returncode == 1 and no_traceback(proc.stderr), proc.stderr
        assert words in proc.stderr and "2 of 4 point(s) failed" in proc.stderr


def test_on_dask_base_exceptions_are_errors_and_the_timeout_holds(tmp_path):
    """A real LocalCluster: a law's BaseException is its point's error, a hung law is
    timed out under --timeout, the other points are run."""
    spec = _spec(tmp_path, [_law("Base"), "dsmc", f"python:{DATA / 'faulty_law.py'}:Hang"])
    proc = pamsim(["sweep", spec, "--out", "out", "--executor", "dask", "--workers", "2",
                   "--timeout", "3"], tmp_path, timeout=120)
    assert proc.returncode == 1 and no_traceback(proc.stderr), proc.stderr
    rows = _rows(tmp_path / "out")
    assert {k: r["status"] for k, r in rows.items()} == {
        "Base": "error", "dsmc": "ok", "Hang": "timed_out"}, rows
    assert "did not finish within 3 s" in rows["Hang"]["error"]


# -- class: user code misdiagnosed ---------------------------------------------------
def test_the_users_warnings_and_faulty_objects_are_named_as_the_users(tmp_path):
    warned, rig_warned, last, text = _both(
        [["track", *FAST, "--controller", _law(), "--gain", "mode=warn"],
         [*RIG, "--controller", _law(), "--gain", "mode=warn"],
         ["track", *FAST, "--controller", _law(), "--gain", "mode=last"],
         ["track", *FAST, "--controller", _law(), "--gain", "mode=str"]], tmp_path)
    for proc in (warned, rig_warned):
        assert proc.returncode == 0 and no_traceback(proc.stderr), proc.stderr
        notes = [ln for ln in proc.stderr.splitlines() if "warning:" in ln]
        assert len(notes) == 1 and "OwnWarning: a remark of the user's own" in notes[0]
        assert "installation" not in proc.stderr
    _one_error(last, _law(), "last.e_k holds 'a'; expected a number")
    _one_error(text, _law(), "raised BadStr (its text could not be read")


@pytest.fixture(scope="module")
def pilaws(tmp_path_factory):
    """PILaw.fmu built two ways: its fmi2CancelStep not exported, and its doStep behind
    tests/data/faulty_fmu/fault.c (``PAMSIM_TEST_FAULT=print`` prints from the C)."""
    root = tmp_path_factory.mktemp("pilaws")
    tree, cc, headers = stage_pilaw(root)
    objcopy = shutil.which("objcopy")
    if objcopy is None:
        pytest.skip("no objcopy")
    flags = ["-fPIC", "-std=c99", "-O1", "-I", str(headers)]
    lib = tree / "binaries" / "linux64" / "PILaw.so"
    obj = str(root / "pilaw.o")
    out = {}
    for name, edit, extra in (("nocancel", ["--localize-symbol", "fmi2CancelStep"], []),
                              ("printing", ["--redefine-sym", "fmi2DoStep=pilaw_doStep"],
                               [str(DATA / "faulty_fmu" / "fault.c")])):
        for cmd in ([cc, *flags, "-c", str(DATA / "pilaw_fmu" / "pilaw.c"), "-o", obj],
                    [objcopy, *edit, obj], [cc, *flags, "-shared", obj, *extra, "-o", lib]):
            done = subprocess.run(cmd, capture_output=True, text=True)
            assert done.returncode == 0, done.stderr
        out[name] = zip_tree(tree, root / f"{name}.fmu")
    md = tree / "modelDescription.xml"  # dp_cmd given the valueReference of angle_meas
    md.write_text(md.read_text().replace('name="dp_cmd" valueReference="3"',
                                         'name="dp_cmd" valueReference="1"'))
    out["aliased"] = zip_tree(tree, root / "aliased.fmu")
    return out


@pytest.mark.fmu
def test_faults_of_foreign_fmus_and_of_the_native_cache_are_named(tmp_path, pilaws):
    from pamsim.fmi.native import native_path

    cache = cache_with_plugin(tmp_path / "cache")
    env = {"PAMSIM_CACHE_DIR": str(cache)}
    os.environ["PAMSIM_CACHE_DIR"] = str(cache)
    try:
        lib = native_path()
    finally:
        del os.environ["PAMSIM_CACHE_DIR"]
    lib.parent.mkdir(parents=True)
    src = tmp_path / "other.c"
    src.write_text("int pamloop_other(void) { return 0; }\n")
    cc = shutil.which("cc") or shutil.which("gcc")
    subprocess.run([cc, "-shared", "-fPIC", str(src), "-o", str(lib)], check=True)
    import hashlib

    lib.with_name(lib.name + ".sha256").write_text(hashlib.sha256(lib.read_bytes())
                                                   .hexdigest())
    cancel, aliased, native = _both(
        [["track", *FAST, "--controller", f"fmu:{pilaws['nocancel']}", "--fmu-map", MAP],
         ["track", *FAST, "--controller", f"fmu:{pilaws['aliased']}", "--fmu-map", MAP],
         ["track", "--scenario", "sine-0.5hz", "--cycles", "1", "--json"]], tmp_path, env)
    for proc, words in ((cancel, ["nocancel.fmu", "does not export fmi2CancelStep"]),
                        (aliased, ["aliased.fmu", "u='dp_cmd' shares valueReference 1",
                                   "y='angle_meas'"])):
        assert proc.returncode == 2 and no_traceback(proc.stderr), proc.stderr
        errors = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
        assert len(errors) == 1 and all(w in errors[0] for w in words), proc.stderr
        assert "internal error" not in proc.stderr
    assert native.returncode == 0 and no_traceback(native.stderr), native.stderr
    assert json.loads(native.stdout)["rmste_deg"] > 0
    notes = [ln for ln in native.stderr.splitlines() if "warning:" in ln]
    assert len(notes) == 1 and str(lib) in notes[0] and "pamloop_run" in notes[0], notes


# -- class: output under --json ------------------------------------------------------
@pytest.mark.fmu
def test_what_user_code_prints_never_reaches_stdout_under_json(tmp_path, pilaws):
    law, fmu = _both([["track", *FAST, "--controller", _law("Print"), "--json"],
                      ["track", *FAST, "--controller", f"fmu:{pilaws['printing']}",
                       "--fmu-map", MAP, "--json"]], tmp_path,
                     {"PAMSIM_TEST_FAULT": "print"})
    for proc, said in ((law, "a line from the user's law"), (fmu, "a line from the FMU")):
        assert proc.returncode == 0 and no_traceback(proc.stderr), proc.stderr
        doc = json.loads(proc.stdout)  # the document alone
        assert doc["controller"].endswith(("Print", ".fmu")) and doc["rmste_deg"] > 0
        assert said in proc.stderr


# -- class: processes user code starts -----------------------------------------------
def _gone(pid: int) -> bool:
    """The process has ended (a zombie waiting for its reaper has ended too)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state in ("Z", "X")


def test_processes_a_law_forks_end_with_the_run(tmp_path):
    pids = tmp_path / "pids"
    spec = _spec(tmp_path, [_law("Fork"), "dsmc"])
    track, swept = _both([["track", *FAST, "--controller", _law("Fork"), "--json"],
                          ["sweep", spec, "--out", "out", "--workers", "1"]], tmp_path,
                         {"HOSTILE_PIDS": str(pids)})
    for proc in (track, swept):
        assert proc.returncode == 0 and no_traceback(proc.stderr), proc.stderr
    assert json.loads(track.stdout)["rmste_deg"] > 0
    forked = [int(p) for p in pids.read_text().split()]
    assert len(forked) >= 3  # the track's law, the sweep's check and its point
    for pid in forked:
        wait_for(lambda pid=pid: _gone(pid), 10, f"the end of process {pid}")
