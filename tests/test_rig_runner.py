"""``pamsim rig run`` (dry run and, on the fake Task, a real run) and ``pamsim rig calibrate``."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fake_nidaqmx import FakeRig, install

from pamsim.cli import main
from pamsim.rig.config import load_config
from pamsim.rig.logger import load_log
from pamsim.rig.runner import EXIT_SAFETY_STOP
from pamsim.rig.safety import ANGLE_LIMIT, VENTED

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "rig.toml"


def tolerant(text: str) -> str:
    """A rig file whose paced runs a loaded test machine does not stop: a scheduling
    stall of 25 ms would be five periods missed in a row (the timing stops are tested in
    tests/test_rig_faults.py)."""
    return (text.replace("max_consecutive_overruns = 5", "max_consecutive_overruns = 100000")
            .replace("max_late_s = 0.1", "max_late_s = 1.0"))


def config_file(tmp_path, extra: str = "", calibrated: bool = False) -> Path:
    text = tolerant(EXAMPLE.read_text())
    if calibrated:
        text = (text.replace("scale_deg_per_v = 68.0", "scale_deg_per_v = 20.0")
                .replace("offset_deg = -170.0", "offset_deg = -50.0")
                .replace("calibrated = false", "calibrated = true"))
    path = tmp_path / "rig.toml"
    path.write_text(text + extra)
    return path


def test_dry_run_end_to_end_through_the_cli(tmp_path, capsys):
    log = tmp_path / "dry.csv"
    rc = main(["rig", "run", "--config", str(config_file(tmp_path)), "--scenario", "sine-1.0hz",
               "--controller", "dfismc", "--cycles", "1", "--dry-run", "--plant", "linear",
               "--log", str(log)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "RMSTE" in out and "overruns" in out
    rec = load_log(log)
    assert len(rec) == 200  # one 1 s cycle at 5 ms
    assert rec.meta["status"] == "completed" and rec.meta["pacing"] == "software"
    assert rec.meta["timing"]["periods"] >= 200
    assert np.all(np.isfinite(rec["y_deg"])) and np.any(rec["y_deg"] != 0)
    for p in (rec["p_a_cmd_mpa"], rec["p_p_cmd_mpa"]):
        assert np.all((p >= 0) & (p <= 0.9))
        assert np.max(np.abs(np.diff(p))) <= 10.0 * 0.005 + 1e-9  # rate limit
    np.testing.assert_allclose(rec["t_s"], 0.005 * np.arange(200))


def test_dry_run_stops_and_vents_at_the_angle_limit(tmp_path, capsys):
    cfg = config_file(tmp_path)
    text = cfg.read_text().replace("angle_limits_deg = [-30.0, 40.0]",
                                   "angle_limits_deg = [-5.0, 5.0]")
    cfg.write_text(text)
    log = tmp_path / "stop.csv"
    rc = main(["rig", "run", "--config", str(cfg), "--scenario", "sine-0.2hz", "--cycles", "1",
               "--dry-run", "--plant", "linear", "--no-pacing", "--log", str(log)])
    assert rc == EXIT_SAFETY_STOP
    assert "SAFETY STOP" in capsys.readouterr().err
    rec = load_log(log)
    assert rec.meta["status"] == "safety_stop" and "outside its limits" in rec.meta["stop_reason"]
    assert int(rec["flags"][-1]) == ANGLE_LIMIT | VENTED
    assert rec["p_a_cmd_mpa"][-1] == rec["p_p_cmd_mpa"][-1] == 0.2  # vented to P0
    assert len(rec) < 1000


def test_real_run_on_the_fake_daq(tmp_path, monkeypatch, capsys):
    rig = install(monkeypatch, FakeRig(pot_volts=2.5))  # 0 deg through the calibration
    cfg = config_file(tmp_path, calibrated=True)
    log = tmp_path / "rig.csv"
    rc = main(["rig", "run", "--config", str(cfg), "--scenario", "sine-1.0hz", "--cycles", "1",
               "--yes", "--log", str(log)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "hardware pacing" in out
    writes = np.array(rig.ao_writes())
    assert len(writes) >= 200
    assert np.all((writes >= 0.0) & (writes <= 10.0))
    assert rig.last_ao() == [pytest.approx(0.2 / 0.9 * 10)] * 2
    assert all(t.closed for t in rig.tasks)
    rec = load_log(log)
    assert len(rec) == 200 and np.all(rec["v_pot"] == 2.5)
    assert rec.meta["pacing"] == "hardware"


@pytest.mark.parametrize("answer,rc,words", [
    (None, 2, ["standard input is closed", "--yes"]),  # no terminal: EOF at the prompt
    ("no\n", 1, ["not started"]),
])
def test_without_go_nothing_pressurises_and_the_daq_is_closed(tmp_path, monkeypatch, capsys,
                                                               answer, rc, words):
    import io

    rig = install(monkeypatch, FakeRig(pot_volts=2.5))
    cfg = config_file(tmp_path, calibrated=True)
    monkeypatch.setattr(sys, "stdin", io.StringIO(answer or ""))
    code = main(["rig", "run", "--config", str(cfg), "--scenario", "sine-1.0hz", "--cycles",
                 "1", "--log", str(tmp_path / "r.csv")])
    err = capsys.readouterr().err
    assert code == rc and all(w in err for w in words), err
    # the channels were opened (the driver checked) before asking, at the safe state only
    assert rig.tasks and all(t.closed for t in rig.tasks)
    assert {tuple(w) for w in rig.ao_writes()} == {tuple(rig.last_ao())}
    assert not (tmp_path / "r.csv").exists()


def test_ctrl_c_on_the_rig_vents_and_exits_130(tmp_path, monkeypatch):
    reads = {"n": 0}

    def pot(rig):
        reads["n"] += 1
        if reads["n"] > 30:
            raise KeyboardInterrupt
        return 2.5

    rig = install(monkeypatch, FakeRig(pot_volts=pot, hwtsp_supported=False))
    cfg = config_file(tmp_path, calibrated=True)
    log = tmp_path / "int.csv"
    rc = main(["rig", "run", "--config", str(cfg), "--scenario", "sine-1.0hz", "--cycles", "1",
               "--yes", "--log", str(log)])
    assert rc == 130
    assert rig.last_ao() == [pytest.approx(0.2 / 0.9 * 10)] * 2
    assert all(t.closed for t in rig.tasks)
    rec = load_log(log)
    assert rec.meta["status"] == "interrupted" and 20 <= len(rec) <= 30


def test_real_run_needs_a_calibration(tmp_path, monkeypatch, capsys):
    install(monkeypatch)
    rc = main(["rig", "run", "--config", str(config_file(tmp_path)), "--scenario",
               "sine-1.0hz", "--yes"])
    assert rc == 2
    assert "not calibrated" in capsys.readouterr().err


class ScriptedStdin(io.StringIO):
    """Each Enter the user presses moves the fake potentiometer to the next voltage."""

    def __init__(self, rig: FakeRig, volts: list[float]) -> None:
        super().__init__("\n" * len(volts))
        self.rig = rig
        self.volts = list(volts)

    def readline(self, *args):
        self.rig.pot_volts = self.volts.pop(0)
        return super().readline(*args)


def test_calibrate_with_scripted_stdin(tmp_path, monkeypatch, capsys):
    rig = install(monkeypatch, FakeRig(pot_volts=0.0))
    monkeypatch.setattr(sys, "stdin", ScriptedStdin(rig, [1.0, 2.5]))
    cfg = config_file(tmp_path)
    rc = main(["rig", "calibrate", "--config", str(cfg), "--angle1", "0", "--angle2", "30",
               "--samples", "5"])
    out = capsys.readouterr().out
    assert rc == 0, out
    cal = load_config(cfg).calibration
    assert cal.calibrated
    assert cal.scale_deg_per_v == pytest.approx(20.0)
    assert cal.offset_deg == pytest.approx(-20.0)
    assert rig.reads == 10
    # the valves were held at the safe state and released
    assert all(w == [pytest.approx(0.2 / 0.9 * 10)] * 2 for w in rig.ao_writes())
    assert all(t.closed for t in rig.tasks)


def test_calibrate_refuses_a_sensor_that_did_not_move(tmp_path, monkeypatch, capsys):
    rig = install(monkeypatch, FakeRig(pot_volts=2.0))
    monkeypatch.setattr(sys, "stdin", ScriptedStdin(rig, [2.0, 2.01]))
    cfg = config_file(tmp_path)
    before = cfg.read_text()
    assert main(["rig", "calibrate", "--config", str(cfg), "--samples", "3"]) == 2
    assert "moved only" in capsys.readouterr().err
    assert cfg.read_text() == before


def test_dry_run_from_a_fresh_process(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "pamsim", "rig", "run", "--config",
                           str(EXAMPLE), "--scenario", "gait-2.5s", "--controller", "dsmc",
                           "--cycles", "1", "--dry-run", "--plant", "linear", "--no-pacing"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "500 periods" in proc.stdout


def test_a_dry_run_log_feeds_identify_and_gives_back_the_model(tmp_path, capsys):
    import json

    from controllers import PAPER_MODEL

    log = tmp_path / "id.csv"
    assert main(["rig", "run", "--config", str(EXAMPLE), "--scenario", "sine-0.2hz",
                 "--cycles", "1", "--dry-run", "--plant", "linear", "--no-pacing",
                 "--log", str(log)]) == 0
    capsys.readouterr()
    assert main(["identify", "--data", str(log), "--u-col", "u_applied", "--json"]) == 0
    chosen = json.loads(capsys.readouterr().out)["chosen"]
    assert chosen["d"] == PAPER_MODEL.d
    assert chosen["dc_gain_deg_per_mpa"] == pytest.approx(PAPER_MODEL.dc_gain, rel=1e-3)


def test_a_rig_log_goes_to_rerun(tmp_path, capsys):
    pytest.importorskip("rerun")
    from pamsim.recording import log_run

    log = tmp_path / "run.csv"
    assert main(["rig", "run", "--config", str(EXAMPLE), "--scenario", "sine-1.0hz",
                 "--cycles", "1", "--dry-run", "--plant", "linear", "--no-pacing",
                 "--log", str(log)]) == 0
    out = log_run(load_log(log), path=tmp_path / "run.rrd")
    assert out is not None and Path(out).stat().st_size > 1000


@pytest.mark.fmu
def test_dry_run_with_an_fmu_controller_matches_python(tmp_path, capsys):
    from pamsim.fmi.build import build_fmu, find_compiler

    try:
        find_compiler()
    except Exception as exc:  # noqa: BLE001 - any failure means no compiler
        pytest.skip(f"no C compiler: {exc}")
    fmu = build_fmu(tmp_path / "fmu", "dfismc", 2, win64=False)
    logs = {}
    for name, spec in (("py", "dfismc"), ("fmu", f"fmu:{fmu}")):
        logs[name] = tmp_path / f"{name}.csv"
        assert main(["rig", "run", "--config", str(EXAMPLE), "--scenario", "sine-0.5hz",
                     "--controller", spec, "--cycles", "1", "--dry-run", "--plant", "linear",
                     "--no-pacing", "--log", str(logs[name])]) == 0
    py, fm = load_log(logs["py"]), load_log(logs["fmu"])
    np.testing.assert_allclose(fm["u_mpa"], py["u_mpa"], atol=1e-9)
    np.testing.assert_allclose(fm["p_a_cmd_mpa"], py["p_a_cmd_mpa"], atol=1e-9)
