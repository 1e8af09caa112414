"""Record limits, time limits, the environment and the native loop's library, through
``python -m pamsim`` in fresh processes (docs/errors.md).

Each class asserts the exit code, the one line on stderr naming the value or the file,
that no traceback reaches the user, and that what the command writes is in its folder
and whole.
"""

from __future__ import annotations

import os
import stat
import textwrap
import tracemalloc
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import cache_with_plugin, check_batch, no_traceback, pamsim
from conftest import have_cc

from pamsim.checks import MAX_TIMEOUT_S

ROOT = Path(__file__).resolve().parents[1]
FAST = ["--scenario", "sine-0.5hz", "--plant", "linear", "--cycles", "1",
        "--warmup-cycles", "0"]
LAW = textwrap.dedent("""
    import time

    class Law:
        ts = 0.005
        preview = 0

        def __init__(self, model=None, build_s=0.0, **kw):
            time.sleep(build_s)  # a slow constructor (an FMU loading its libraries)

        def step(self, y, r):
            return 0.0

        def reset(self):
            pass
    """)


def _rows(n: int, extra: int = 0) -> list[str]:
    t = 0.005 * np.arange(n)
    pad = "," + ",".join(["1.5"] * extra) if extra else ""
    return [f"{a:.3f},{np.sin(a):.6f},{np.cos(a):.6f}{pad}" for a in t]


def test_records_are_bounded_whatever_their_line_ends_cells_and_quotes(tmp_path):
    header = "t,u,y"
    (tmp_path / "cr.csv").write_bytes(("\r".join([header, *_rows(2000)]) + "\r").encode())
    big = [header, *_rows(50)]
    big[5] = "0.020," + "9" * 200_000 + ",1"
    (tmp_path / "big.csv").write_text("\n".join(big) + "\n")
    quote = [header, *_rows(50)]
    quote[10] = '0.045,"0.1,0.2'
    (tmp_path / "quote.csv").write_text("\n".join(quote) + "\n")
    from nptdms import ChannelObject, TdmsWriter

    with TdmsWriter(tmp_path / "strings.tdms") as w:
        w.write_segment([ChannelObject("g", "u", np.array(["a", "b", "c"])),
                         ChannelObject("g", "y", np.arange(3.0))])
    check_batch([
        (["identify", "--data", "cr.csv"], 2, ["'cr.csv' has 2,000 rows", "at most 1,000"]),
        (["identify", "--data", "big.csv"], 2, ["'big.csv' line 6", "131,072 characters"]),
        (["identify", "--data", "quote.csv"], 2, ["'quote.csv' line 11", "quote"]),
        (["identify", "--data", "strings.tdms", "--ts", "0.005"], 2,
         ["channel 'u'", "'strings.tdms'", "strings, not numbers"]),
    ], tmp_path, patches=[("pamsim.identification.data", "MAX_RECORD_ROWS", 1000)])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.csv", "cr.csv", "quote.csv",
                                                          "strings.tdms"]


def test_a_record_s_memory_is_bounded_by_the_columns_used(tmp_path):
    """203 columns a row, three used: about 24 bytes a row kept, not the row's cells."""
    from pamsim.identification.data import load_csv

    path = tmp_path / "wide.csv"
    rows = _rows(4000, extra=200)
    path.write_text("\n".join(["t,u,y," + ",".join(f"x{i}" for i in range(200)), *rows])
                    + "\n")
    tracemalloc.start()
    try:
        u, y, ts = load_csv(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert u.size == 4000 and ts == pytest.approx(0.005)
    assert peak < 8_000_000, peak  # 1 MB reads; the rows' cells would be about 50 MB


def test_time_limits_over_a_day_are_refused_naming_the_option(tmp_path):
    (tmp_path / "law.py").write_text(LAW)
    (tmp_path / "spec.toml").write_text('[study]\nname = "s"\nplant = "linear"\ncycles = 1\n'
                                        'scenarios = ["sine-0.5hz"]\ncontrollers = ["dsmc"]\n')
    law = ["--controller", "python:law.py:Law"]
    check_batch([
        (["track", *FAST, *law, "--step-timeout", "1e10"], 2,
         ["--step-timeout", f"at most {MAX_TIMEOUT_S:g} s", "10000000000.0"]),
        (["sweep", "spec.toml", "--out", "out", "--timeout", "1e10"], 2,
         ["--timeout", f"at most {MAX_TIMEOUT_S:g} s"]),
        (["rig", "run", "--config", ROOT / "examples" / "rig.toml", "--scenario",
          "sine-0.5hz", "--dry-run", "--plant", "linear", "--no-pacing", *law,
          "--step-timeout", "86401"], 2, ["--step-timeout", "86401.0"]),
        (["track", *FAST, *law, "--step-timeout", f"{MAX_TIMEOUT_S:g}"], 0, []),
    ], tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["law.py", "spec.toml"]


def _two(*runs):
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(lambda r: pamsim(*r[:2], env=r[2] if len(r) > 2 else None),
                             runs))


def test_the_environment_never_makes_a_pamsim_bug(tmp_path):
    """PYTHONWARNINGS=error with pamsim's notices (the native loop built into a fresh
    cache, or said unavailable), a bad MPLBACKEND, an ASCII stdout with a non-ASCII path,
    and paths that are not UTF-8."""
    odd, bad = tmp_path / "é", Path(os.fsdecode(bytes(tmp_path) + b"/bad\xff"))
    for folder in (odd, bad):
        folder.mkdir()
        (folder / "law.py").write_text(LAW)
    warned, backend, ascii_, undecodable = _two(
        (["track", "--scenario", "sine-0.5hz", "--cycles", "1"], tmp_path,
         {"PYTHONWARNINGS": "error",
          "PAMSIM_CACHE_DIR": str(cache_with_plugin(tmp_path / "cache"))}),
        (["track", *FAST, "--plot", "run.png"], tmp_path, {"MPLBACKEND": "nonsense"}),
        (["track", *FAST, "--controller", "python:é/law.py:Law", "--csv", "é/run.csv"],
         tmp_path, {"PYTHONIOENCODING": "ascii"}),
        (["track", *FAST, "--controller", f"python:{bad}/law.py:Law", "--csv",
          bad / "run.csv", "--plot", bad / "run.png", "--json"], tmp_path))
    for proc in (warned, backend, ascii_, undecodable):
        assert no_traceback(proc.stderr) and "bug in pamsim" not in proc.stderr, proc.stderr
    assert warned.returncode == 0 and len(warned.stderr.splitlines()) <= 1, warned.stderr
    assert "native loop" in warned.stderr and "rmste_deg" in warned.stdout
    assert backend.returncode == 2 and backend.stderr.count("\n") == 1
    assert "MPLBACKEND='nonsense'" in backend.stderr and "--plot" in backend.stderr
    assert not (tmp_path / "run.png").exists()
    assert ascii_.returncode == 0 and "rmste_deg" in ascii_.stdout, ascii_.stderr
    assert (odd / "run.csv").stat().st_size > 0
    assert undecodable.returncode == 0, undecodable.stderr
    assert '"rmste_deg"' in undecodable.stdout
    assert (bad / "run.csv").stat().st_size > 0 and (bad / "run.png").stat().st_size > 0


def test_a_controller_s_build_may_take_the_step_s_limit(tmp_path):
    """The build's limit is the step's when that is longer (here against a build limit
    made 0.3 s): a constructor of 0.8 s builds under --step-timeout 5 and is stopped,
    naming the limit, under --step-timeout 0.1."""
    (tmp_path / "law.py").write_text(LAW)
    slow = ["--controller", "python:law.py:Law", "--gain", "build_s=0.8"]
    check_batch([
        (["track", *FAST, *slow, "--step-timeout", "5"], 0, []),
        (["track", *FAST, *slow, "--step-timeout", "0.1"], 1,
         ["being built did not return within 0.3 s"]),
    ], tmp_path, patches=[("pamsim.isolation", "BUILD_TIMEOUT_S", 0.3)])


def test_unstable_parameters_on_the_native_loop_get_the_python_loop_s_hint(tmp_path):
    (tmp_path / "stiff.toml").write_text("[plant]\nreturn_stiffness_nm_per_rad = 1e9\n")
    run = ["track", "--scenario", "sine-0.5hz", "--cycles", "1", "--warmup-cycles", "0",
           "--plant-params", "stiff.toml"]
    native, python = _two((run, tmp_path), (run, tmp_path, {"PAMSIM_NATIVE": "0"}))
    for proc in (native, python):
        assert proc.returncode == 1 and no_traceback(proc.stderr), proc.stderr
        assert proc.stderr.splitlines()[-1].endswith(
            "the simulation became unstable; if the plant parameters were changed, check "
            "them"), proc.stderr
    if have_cc():
        assert "native" in native.stderr  # the native loop ran it, and said the hint


@pytest.mark.skipif(not have_cc(), reason="the native loop needs a C compiler")
def test_the_native_library_has_a_fixed_mode_and_is_checked_before_it_is_loaded(tmp_path):
    env = {"PAMSIM_CACHE_DIR": str(tmp_path / "cache")}
    run = ["track", "--scenario", "sine-0.5hz", "--cycles", "1", "--warmup-cycles", "0",
           "--json"]
    built = pamsim(run, tmp_path, env, preexec_fn=lambda: os.umask(0))
    assert built.returncode == 0 and "built the native loop" in built.stderr, built.stderr
    (lib,) = (tmp_path / "cache").rglob("libpamloop.so")
    assert stat.S_IMODE(lib.stat().st_mode) == 0o755
    assert stat.S_IMODE(lib.with_name(lib.name + ".sha256").stat().st_mode) == 0o644
    assert not stat.S_IMODE(lib.parent.stat().st_mode) & 0o022
    lib.chmod(0o777)  # writable by anyone: never loaded
    refused = pamsim(run, tmp_path, env)
    assert refused.returncode == 0 and no_traceback(refused.stderr), refused.stderr
    (line,) = refused.stderr.splitlines()
    assert str(lib) in line and "may be written by others (mode 777)" in line
    assert "Python loop" in line
    import json  # the same run, on the Python loop

    assert json.loads(refused.stdout)["rmste_deg"] == pytest.approx(
        json.loads(built.stdout)["rmste_deg"], abs=1e-9)


def test_the_new_limits_in_the_docs_are_the_code_s():
    import csv

    from pamsim.rig.config import MAX_LATE_S, LoopConfig

    errors = (ROOT / "docs" / "errors.md").read_text()
    rig = (ROOT / "docs" / "rig.md").read_text()
    for figure in (f"a day,\n{MAX_TIMEOUT_S:g} s", f"({csv.field_size_limit():,} characters)",
                   f"({LoopConfig().max_late_s:g} s by default, at most {MAX_LATE_S:g} s"):
        assert figure in errors, figure
    assert f"({LoopConfig().max_late_s:g} s by default, at most {MAX_LATE_S:g} s)" in rig
    assert f"max_late_s = {LoopConfig().max_late_s:g}" in (ROOT / "examples" /
                                                          "rig.toml").read_text()
