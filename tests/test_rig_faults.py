"""The rig when its hardware fails: ``pamsim rig run`` in a fresh process on the stand-in
nidaqmx (tests/fake_nidaqmx.py through tests/data/fake_daq) with injected faults.

Each case asserts the exit code, the one line on stderr and what it names, that no
traceback reaches the user, that the DAQ's tasks were closed and the valves left where
the line says, and that the log in the run's folder is whole and honest (its footer's
``vented`` and ``vent_errors``, the last row's flags). Nothing is written outside the
run's folder.
"""

from __future__ import annotations

import json
import os
import resource
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from cli_helpers import no_traceback, pamsim
from fake_nidaqmx import FakeRig, install

from pamsim.errors import ConfigError
from pamsim.rig.config import load_config
from pamsim.rig.logger import load_log
from pamsim.rig.safety import IO_FAULT, OVERRUN, SENSOR_FAULT, VENTED

HERE = Path(__file__).resolve().parent
EXAMPLE = HERE.parent / "examples" / "rig.toml"
FAKE_DAQ = HERE / "data" / "fake_daq"
#: the stand-in's valve voltage at P0 = 0.2 MPa (0.9 MPa full scale on 0-10 V)
P0_VOLTS = 0.2 / 0.9 * 10


def _config(folder: Path, extra: dict | None = None) -> Path:
    """The example rig, calibrated so that the stand-in's 2.5 V read 0 deg."""
    text = (EXAMPLE.read_text().replace("scale_deg_per_v = 68.0", "scale_deg_per_v = 20.0")
            .replace("offset_deg = -170.0", "offset_deg = -50.0")
            .replace("calibrated = false", "calibrated = true"))
    for key, value in (extra or {}).items():
        start = text.index(f"\n{key} = ") + 1
        end = text.index("\n", start)
        text = text[:start] + f"{key} = {value}" + text[end:]
    path = folder / "rig.toml"
    path.write_text(text)
    return path


#: Timing limits a loaded test machine does not reach (a scheduling stall of 25 ms
#: would be five periods missed in a row): the cases that are not about timing use them.
TOLERANT = {"max_consecutive_overruns": 100000, "max_late_s": 1.0}


def _rig_run(folder: Path, faults: dict, *args, preexec_fn=None, config=None):
    """``pamsim rig run`` in ``folder`` on the stand-in with ``faults`` (FakeRig's
    fields) and ``config``'s keys (default :data:`TOLERANT`); ``(process, what the
    stand-in saw or None when it was never opened)``."""
    folder.mkdir(parents=True, exist_ok=True)
    _config(folder, TOLERANT if config is None else config)
    record = folder.parent / f"{folder.name}-daq.json"  # beside the folder, not in it
    env = {"PYTHONPATH": os.pathsep.join([str(FAKE_DAQ), os.environ.get("PYTHONPATH", "")]),
           "PAMSIM_TEST_DAQ": json.dumps(faults), "PAMSIM_TEST_DAQ_RECORD": str(record)}
    proc = pamsim(["rig", "run", "--config", "rig.toml", "--scenario", "sine-1.0hz",
                   "--cycles", "1", "--yes", "--log", "run.csv", *args], folder, env,
                  preexec_fn=preexec_fn)
    return proc, json.loads(record.read_text()) if record.exists() else None


def _one_line(proc, code: int, *words) -> str:
    err = proc.stderr
    assert no_traceback(err), err
    assert proc.returncode == code, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def _closed(daq) -> None:
    assert daq is not None and daq["tasks"] and all(daq["tasks"].values()), daq


def _footer(folder: Path) -> dict:
    """The log's footer, parsed as strict JSON (no NaN, no Infinity)."""
    def refuse(name):
        raise AssertionError(f"{name} in the log's footer: not JSON")
    return json.loads((folder / "run.csv.json").read_text(), parse_constant=refuse)


def _only(folder: Path, *names) -> None:
    assert sorted(p.name for p in folder.iterdir()) == sorted(["rig.toml", *names])


def _both(*cases):
    """``(folder, faults[, config])`` cases run two at a time."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(lambda c: _rig_run(c[0], c[1], config=c[2] if len(c) > 2
                                                else None), cases))


def test_a_failed_vent_is_never_reported_as_a_vent(tmp_path):
    """A dead USB link (every write from the 50th on fails) and a removed chassis:
    exit 3, and the line says the valves could NOT be vented."""
    (dead, dead_daq), (gone, gone_daq) = _both(
        (tmp_path / "dead", {"fail_write_after": 50}),
        (tmp_path / "gone", {"removed_after": 60}))
    for proc, daq, folder in ((dead, dead_daq, tmp_path / "dead"),
                              (gone, gone_daq, tmp_path / "gone")):
        line = _one_line(proc, 3, "SAFETY STOP", "writing the valves failed",
                         "could NOT be vented", "check them by hand")
        assert "vented to" not in line
        _closed(daq)
        assert daq["last_writes"][-1] != [pytest.approx(P0_VOLTS)] * 2  # truly not vented
        footer = _footer(folder)
        assert footer["vented"] is False and footer["vent_errors"], footer
        assert footer["status"] == "safety_stop"
        rec = load_log(folder / "run.csv")
        assert int(rec["flags"][-1]) == IO_FAULT  # not 128: no vent write succeeded
        assert not any(int(f) & VENTED for f in rec["flags"])
        _only(folder, "run.csv", "run.csv.json")


def test_a_read_failure_is_said_as_one_and_vents(tmp_path):
    """Hardware pacing (the read ends the period inside the write) and software pacing."""
    (hw, hw_daq), (sw, sw_daq) = _both(
        (tmp_path / "hw", {"fail_read_after": 50}),
        (tmp_path / "sw", {"fail_read_after": 50, "hwtsp_supported": False}))
    for proc, daq, folder in ((hw, hw_daq, tmp_path / "hw"), (sw, sw_daq, tmp_path / "sw")):
        line = _one_line(proc, 3, "vented to 'p0'", "reading the sensor failed",
                         "DaqError")
        assert "writing" not in line
        _closed(daq)
        assert daq["last_writes"][-1] == [pytest.approx(P0_VOLTS)] * 2
        footer = _footer(folder)
        assert footer["vented"] is True and footer["vent_errors"] == []
        assert int(load_log(folder / "run.csv")["flags"][-1]) == IO_FAULT | VENTED


def test_a_stalled_daq_vents_and_stops(tmp_path):
    """One read that blocks: beyond [loop].max_late_s (0.1 s) it is one late period too
    many; with the bound raised to 1 s, the periods it missed count as overruns in a
    row (beyond max_consecutive_overruns = 5)."""
    (late, late_daq), (missed, missed_daq) = _both(
        (tmp_path / "late", {"stall_at_read": 40, "stall_s": 0.3, "hwtsp_supported": False},
         {"max_consecutive_overruns": 100000}),
        (tmp_path / "missed", {"stall_at_read": 40, "stall_s": 0.08,
                               "hwtsp_supported": False}, {"max_late_s": 1.0}))
    _one_line(late, 3, "vented to 'p0'", "ms late", "[loop].max_late_s = 100 ms",
              "the valves held their last command")
    _one_line(missed, 3, "vented to 'p0'", "consecutive periods overran or were missed",
              "max_consecutive_overruns = 5")
    # more than 100 ms late is 19 periods missed or more; five in a row stop the other
    # run (the stall's, or a loaded machine's own stall before it)
    for daq, folder, missed_at_least in ((late_daq, tmp_path / "late", 19),
                                         (missed_daq, tmp_path / "missed", 4)):
        _closed(daq)
        assert daq["last_writes"][-1] == [pytest.approx(P0_VOLTS)] * 2
        footer = _footer(folder)
        assert footer["status"] == "safety_stop" and footer["vented"] is True
        assert footer["timing"]["missed_periods"] >= missed_at_least, footer["timing"]
        assert int(load_log(folder / "run.csv")["flags"][-1]) == OVERRUN | VENTED


def test_a_hardware_paced_stall_stops_too(tmp_path):
    proc, daq = _rig_run(tmp_path, {"stall_at_read": 40, "stall_s": 0.3},
                         config={"max_consecutive_overruns": 100000})
    _one_line(proc, 3, "vented to 'p0'", "ms late", "max_late_s")
    _closed(daq)


def _file_size_limit(n_bytes: int):
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (n_bytes, n_bytes))
    return limit


def test_a_full_disk_ends_the_run_with_the_log_on_a_whole_line(tmp_path):
    """A file-size limit stands for a full disk: the log's flush at 0.25 s fails in the
    middle of a row."""
    proc, daq = _rig_run(tmp_path, {}, preexec_fn=_file_size_limit(3001))
    _one_line(proc, 1, "writing run.csv failed: File too large", "the run was ended",
              "vented to 'p0'")
    _closed(daq)
    assert daq["last_writes"][-1] == [pytest.approx(P0_VOLTS)] * 2
    assert daq["n_writes"] < 150  # the run did not go on unlogged to its 200 periods
    text = (tmp_path / "run.csv").read_text()
    lines = text.splitlines()
    assert text.endswith("\n") and all(line.count(",") == lines[0].count(",")
                                       for line in lines)
    footer = _footer(tmp_path)
    assert footer["rows"] == len(lines) - 1 > 0
    assert footer["write_error"] == "File too large (run.csv)"
    _only(tmp_path, "run.csv", "run.csv.json")


def test_a_stop_before_any_period_ends_has_a_valid_footer(tmp_path):
    proc, daq = _rig_run(tmp_path, {"pot_volts": 0.0})  # a broken wire at the first read
    _one_line(proc, 3, "vented to 'p0'", "potentiometer voltage 0.0 V")
    _closed(daq)
    footer = _footer(tmp_path)
    assert footer["timing"]["periods"] == 0 and footer["timing"]["mean_late_ms"] is None
    assert footer["stop_flags"] == SENSOR_FAULT | VENTED and footer["vented"] is True


def test_checks_that_need_no_hardware_run_before_the_daq_opens(tmp_path):
    """A law's preview of 10^9 samples: refused before a channel opens, no log made."""
    (tmp_path / "law.py").write_text(
        "class Law:\n    ts = 0.005\n\n    def __init__(self, model=None, **kw):\n"
        "        self.preview = 10**9\n\n    def step(self, y, r):\n        return 0.0\n\n"
        "    def reset(self):\n        pass\n")
    proc, daq = _rig_run(tmp_path, {}, "--controller", "python:law.py:Law")
    _one_line(proc, 2, "preview of 1000000000", "3600 s")
    assert daq is None  # nidaqmx was never imported: no task was opened
    _only(tmp_path, "law.py")


def test_every_exit_after_the_daq_opens_closes_its_tasks(tmp_path, monkeypatch):
    """A refusal inside the run (its log cannot be made) after the tasks started."""
    from pamsim.rig.session import run_on_rig

    rig = install(monkeypatch, FakeRig(pot_volts=2.5))
    cfg = load_config(_config(tmp_path))
    (tmp_path / "old.csv").write_text("an earlier run\n")
    with pytest.raises(ConfigError, match="old.csv' exists"):
        run_on_rig(cfg, "sine-1.0hz", cycles=1, log_path=tmp_path / "old.csv")
    assert rig.tasks and all(t.closed for t in rig.tasks)
    assert rig.last_ao() == [pytest.approx(P0_VOLTS)] * 2
    assert (tmp_path / "old.csv").read_text() == "an earlier run\n"
