"""pamsim doctor: versions, compiler, FMU builds, NI-DAQmx, rerun's analytics setting."""

from __future__ import annotations

import json
import subprocess
import sys
import types

import pytest
from conftest import RERUN_ANALYTICS_CONFIG

from pamsim.cli import doctor


def test_report_keys_and_rerun_setting_read_from_its_file(monkeypatch):
    monkeypatch.delenv("FORCE_RERUN_ANALYTICS", raising=False)
    doc = doctor.diagnose(build=False)
    assert list(doc) == list(doctor.DOCTOR_KEYS)
    assert doc["fmu_builds"] == []
    assert doc["packages"]["numpy"] and doc["packages"]["mujoco"]
    assert doc["resources"]["mjcf"] and doc["resources"]["fmu_sources"]
    ra = doc["rerun_analytics"]
    assert ra["config"] == str(RERUN_ANALYTICS_CONFIG)
    assert ra["enabled"] is False and ra["source"] == "configuration file"
    monkeypatch.setenv("FORCE_RERUN_ANALYTICS", "1")
    assert doctor.diagnose(build=False)["rerun_analytics"]["enabled"] is True


def test_rerun_default_is_on_when_there_is_no_file(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    monkeypatch.delenv("FORCE_RERUN_ANALYTICS", raising=False)
    doc = doctor.diagnose(build=False)
    assert doc["rerun_analytics"]["enabled"] is True
    assert any("rerun analytics disable" in n for n in doc["notes"])


def _fake_nidaqmx(monkeypatch, system):
    mod = types.ModuleType("nidaqmx")
    sysmod = types.ModuleType("nidaqmx.system")
    sysmod.System = types.SimpleNamespace(local=system)
    mod.system = sysmod
    monkeypatch.setitem(sys.modules, "nidaqmx", mod)
    monkeypatch.setitem(sys.modules, "nidaqmx.system", sysmod)


def test_ni_daqmx_driver_and_devices(monkeypatch):
    class DaqNotFoundError(Exception):
        pass

    def missing():
        raise DaqNotFoundError("Could not find an installation of NI-DAQmx.")

    _fake_nidaqmx(monkeypatch, missing)
    notes: list[str] = []
    out = doctor._nidaqmx(True, notes)
    assert out["driver"] is None and "driver" in notes[0] and "--dry-run" in notes[0]

    version = types.SimpleNamespace(major_version=2024, minor_version=1, update_version=0)
    dev = types.SimpleNamespace(name="cDAQ1Mod1", product_type="NI 9215")
    _fake_nidaqmx(monkeypatch, lambda: types.SimpleNamespace(driver_version=version,
                                                             devices=[dev]))
    out = doctor._nidaqmx(True, [])
    assert out == {"package": True, "driver": "2024.1.0", "devices": ["cDAQ1Mod1 (NI 9215)"]}


@pytest.mark.fmu
def test_the_command_builds_every_fmu_and_prints_one_json_document():
    proc = subprocess.run([sys.executable, "-m", "pamsim", "doctor", "--json"],
                          capture_output=True, text=True, timeout=120)
    doc = json.loads(proc.stdout)
    assert proc.returncode == (1 if doc["problems"] else 0), proc.stderr
    assert {(b["controller"], b["fmi"]) for b in doc["fmu_builds"]} == {
        ("dfismc", 2), ("dsmc", 2), ("dfismc", 3), ("dsmc", 3)}
    assert all(b["ok"] for b in doc["fmu_builds"]), doc["fmu_builds"]
    assert doc["compiler"]["path"]
