"""The crash-safe CSV log: flushing, reading back, and surviving kill -9."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from pamsim.errors import DataError
from pamsim.loop import RunRecord
from pamsim.rig.logger import LOG_COLUMNS, CsvLogger, load_log


class Ticks:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def rows(n: int, ts: float = 0.005):
    for k in range(n):
        yield {"t": k * ts, "ref": math.sin(k * ts), "y": 0.5 * k, "u": 0.01 * k,
               "p_a": 0.2, "p_p": 0.3, "flags": k % 4, "late_ms": 0.01}


def test_header_first_then_flush_by_time(tmp_path):
    path = tmp_path / "run.csv"
    clock = Ticks()
    log = CsvLogger(path, extra_columns=["theta_deg"], flush_interval_s=0.5, clock=clock)
    assert path.read_text() == ",".join(LOG_COLUMNS + ("theta_deg",)) + "\n"
    it = rows(10)
    log.append(next(it))
    assert path.read_text().count("\n") == 1  # still in memory
    clock.t = 0.6
    log.append(next(it))
    text = path.read_text()
    assert text.count("\n") == 3 and text.endswith("\n")
    for row in it:
        log.append(row)
    log.close({"status": "completed"})
    rec = load_log(path)
    assert isinstance(rec, RunRecord) and len(rec) == 10
    assert rec.ts == pytest.approx(0.005)
    np.testing.assert_allclose(rec["y_deg"], 0.5 * np.arange(10))
    np.testing.assert_array_equal(rec["flags"], np.arange(10) % 4)
    assert np.all(np.isnan(rec["theta_deg"]))
    assert rec.meta["status"] == "completed" and rec.meta["rows"] == 10


def test_partial_last_line_is_dropped_and_bad_files_are_refused(tmp_path):
    path = tmp_path / "cut.csv"
    path.write_text("t,ref,y,u\n0,0,0,0\n0.005,0,1,0.1\n0.01,0,")
    rec = load_log(path)
    assert len(rec) == 2 and rec["y_deg"][-1] == 1.0
    (tmp_path / "nocols.csv").write_text("a,b\n1,2\n")
    with pytest.raises(DataError, match="lacks columns"):
        load_log(tmp_path / "nocols.csv")
    (tmp_path / "ragged.csv").write_text("t,u,y\n0,0,0\n1,2\n2,0,0\n")
    with pytest.raises(DataError, match="line 3"):
        load_log(tmp_path / "ragged.csv")


def test_the_log_reads_with_the_standard_csv_tools(tmp_path):
    path = tmp_path / "run.csv"
    with CsvLogger(path) as log:
        for row in rows(5):
            log.append(row)
    data = np.genfromtxt(path, delimiter=",", names=True)
    assert set(("t", "u", "y")) <= set(data.dtype.names)
    np.testing.assert_allclose(data["u"], 0.01 * np.arange(5))


WRITER = textwrap.dedent("""
    import sys, time
    from pamsim.rig.logger import CsvLogger
    log = CsvLogger(sys.argv[1], extra_columns=["wall"])
    print("ready", flush=True)
    k = 0
    t0 = time.perf_counter()
    while True:
        log.append({"t": k * 0.005, "ref": 0.0, "y": 1.0, "u": 0.0, "p_a": 0.2,
                    "p_p": 0.2, "flags": 0, "wall": time.time()})
        k += 1
        time.sleep(max(0.0, t0 + k * 0.005 - time.perf_counter()))
""")


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs POSIX kill -9")
def test_log_survives_kill_9_losing_at_most_one_second(tmp_path):
    path = tmp_path / "killed.csv"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(1.5)
        os.kill(proc.pid, signal.SIGKILL)
        # taken after the kill, so the loss below can only be overestimated
        killed_by = time.time()
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    text = path.read_text()
    assert text.endswith("\n")  # whole lines only
    rec = load_log(path)
    assert len(rec) > 100  # more than one flush reached the file
    lost_s = killed_by - rec["wall"][-1]
    assert lost_s <= 1.0
    assert np.all(np.diff(rec["t_s"]) > 0)


def test_extra_columns_never_replace_the_logged_commands(tmp_path):
    path = tmp_path / "clash.csv"
    with CsvLogger(path, extra_columns=["p_a_cmd_mpa"]) as log:
        log.append({"t": 0.0, "u": 0.0, "y": 0.0, "p_a": 0.1, "p_a_cmd_mpa": 0.5})
        log.append({"t": 0.005, "u": 0.0, "y": 0.0, "p_a": 0.1, "p_a_cmd_mpa": 0.5})
    rec = load_log(path)
    np.testing.assert_array_equal(rec["p_a_cmd_mpa"], [0.1, 0.1])
    np.testing.assert_array_equal(rec["extra_p_a_cmd_mpa"], [0.5, 0.5])
