"""The MuJoCo plugin library as pamsim ships it: its version tag, the refusal of one
built for another MuJoCo, what ``pamsim doctor`` says about it, and the wheel's build
hook (setup.py)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import have_cc

from pamsim.cli import doctor
from pamsim.plant import plugin

ROOT = Path(__file__).resolve().parents[1]

#: Runs the command line in this process, then says whether a planted library was
#: mapped into it (``/proc/self/maps``), and exits with the command's code.
_RUN_AND_LOOK = """
import sys
from pamsim.__main__ import entry
planted, sys.argv = sys.argv[1], ["pamsim", *sys.argv[2:]]
try:
    rc = entry()
except SystemExit as exc:
    rc = exc.code
with open("/proc/self/maps") as maps:
    mapped = planted in maps.read()
print(f"MAPPED={mapped}")
sys.exit(rc)
"""


@pytest.fixture(scope="module")
def real_library():
    """The plugin library for the installed MuJoCo (the one the tests load)."""
    if not have_cc() and plugin.plugin_status()["source"] == "missing":
        pytest.skip("no C compiler to build the plugin library")
    return plugin.plugin_library()


def _other_version() -> int:
    import mujoco

    v = mujoco.mj_version()
    return v + 1000 if len(str(v + 1000)) == len(str(v)) else v - 1000


def _plant(real: Path, cache: Path, monkeypatch) -> Path:
    """A copy of the real library, its tag naming another MuJoCo, where the cache keeps
    the library for the installed one; its path."""
    import mujoco

    monkeypatch.setenv("PAMSIM_CACHE_DIR", str(cache))
    target = Path(plugin.plugin_status()["path"])
    assert target.is_relative_to(cache)  # the test's cache: nothing else is touched
    old = f"pamsim-plugin mujoco={mujoco.mj_version()} ".encode()
    new = f"pamsim-plugin mujoco={_other_version()} ".encode()
    data = real.read_bytes()
    assert data.count(old) == 1
    target.parent.mkdir(parents=True)
    target.write_bytes(data.replace(old, new))
    return target


def test_version_tag_is_read_from_the_file_and_names_the_installed_mujoco(real_library):
    import mujoco

    assert plugin.plugin_version(real_library) == (mujoco.mj_version(), plugin.plugin_abi())
    assert plugin.version_string(mujoco.mj_version()) == mujoco.mj_versionString()


def test_another_mujocos_plugin_is_refused_in_one_line_and_never_loaded(
        real_library, tmp_path, monkeypatch):
    import mujoco

    planted = _plant(real_library, tmp_path / "cache", monkeypatch)
    env = {**os.environ, "PAMSIM_CACHE_DIR": str(tmp_path / "cache"), "PAMSIM_NATIVE": "0"}
    cmd = [sys.executable, "-c", _RUN_AND_LOOK, str(planted), "track", "--scenario",
           "sine-0.5hz", "--cycles", "1"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env,
                          cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert str(planted) in lines[0]
    assert plugin.version_string(_other_version()) in lines[0]
    assert mujoco.mj_versionString() in lines[0]
    assert "MAPPED=False" in proc.stdout, proc.stdout
    # the same script sees a library that fits once it is loaded: the check can fail
    shutil.copy(real_library, planted)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "MAPPED=True" in proc.stdout, proc.stdout


def test_doctor_names_the_plugin_its_mujoco_version_and_a_mismatch(
        real_library, tmp_path, monkeypatch):
    import mujoco

    monkeypatch.setenv("PAMSIM_CACHE_DIR", str(tmp_path / "empty"))
    doc = doctor.diagnose(build=False)
    mp = doc["mujoco_plugin"]
    assert mp["source"] == "missing" and mp["ok"] is False and mp["mujoco_version"] is None
    assert not any("plugin" in p for p in doc["problems"])  # built on first use

    planted = _plant(real_library, tmp_path / "cache", monkeypatch)
    doc = doctor.diagnose(build=False)
    mp = doc["mujoco_plugin"]
    assert mp["path"] == str(planted) and mp["source"] == "cache" and mp["ok"] is False
    assert mp["mujoco_version"] == plugin.version_string(_other_version())
    assert mp["installed_mujoco"] == mujoco.mj_versionString()
    said = [p for p in doc["problems"] if str(planted) in p]
    assert len(said) == 1 and mp["mujoco_version"] in said[0], doc["problems"]
    report = doctor.text_report(doc)
    assert sum(str(planted) in line for line in report.splitlines()) == 2  # status, problem

    shutil.copy(real_library, planted)
    proc = subprocess.run([sys.executable, "-m", "pamsim", "doctor", "--json", "--no-build"],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PAMSIM_CACHE_DIR": str(tmp_path / "cache")})
    mp = json.loads(proc.stdout)["mujoco_plugin"]
    assert {k: mp[k] for k in ("path", "source", "mujoco_version", "ok")} == {
        "path": str(planted), "source": "cache", "mujoco_version": mujoco.mj_versionString(),
        "ok": True}


def test_a_wheel_build_without_mujoco_stops_in_one_line(tmp_path):
    """setup.py's hook, run by a Python that cannot import mujoco (``-S``: no site
    packages; setuptools comes in by its own path)."""
    import setuptools

    site = str(Path(setuptools.__file__).resolve().parents[1])
    hidden = tmp_path / "site"
    hidden.mkdir()
    for name in ("setuptools", "_distutils_hack", "pkg_resources"):
        if (Path(site) / name).exists():
            (hidden / name).symlink_to(Path(site) / name)
    code = ("import pathlib, runpy, sys; ns = runpy.run_path('setup.py', run_name='setup'); "
            "ns['build_plugin_into'](pathlib.Path(sys.argv[1]))")
    proc = subprocess.run([sys.executable, "-S", "-c", code, str(tmp_path / "lib")],
                          capture_output=True, text=True, timeout=120, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(hidden)})
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "mujoco is not importable" in lines[0], proc.stderr
    assert "--no-build-isolation" in lines[0]
    assert not (tmp_path / "lib").exists()
