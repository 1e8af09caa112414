"""Every class of bad input, path and environment, through ``python -m pamsim``.

Each test runs the real command line in a fresh process and asserts its exit code
(2: refused, 1: failed, 130: interrupted), that stderr names the offending value,
and that no traceback reaches the user. One test per class, with a case or a few
of each kind; cases that need no interpreter of their own run one after the other
in one fresh process (:func:`cli_helpers.check_batch`), the others two at a time.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path

import pytest
from cli_helpers import check_all, check_batch, no_traceback, pamsim

from controllers import ParameterError
from pamsim.errors import ConfigError, PhysicsError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_RIG = ROOT / "examples" / "rig.toml"
LAW = Path(__file__).resolve().parent / "data" / "faulty_law.py"
FAST = ["--scenario", "sine-0.5hz", "--plant", "linear", "--cycles", "1",
        "--warmup-cycles", "0"]


@pytest.fixture(scope="module")
def good_fmu(built):
    """DSMC.fmu (FMI 2) of the session's builds."""
    return built["paths"][("dsmc", 2)]


def test_malformed_fmus_are_refused_naming_what_is_wrong(tmp_path, good_fmu):
    data = good_fmu.read_bytes()
    (tmp_path / "random.fmu").write_bytes(os.urandom(2000))
    (tmp_path / "empty.fmu").write_bytes(b"")
    (tmp_path / "cut.fmu").write_bytes(data[: len(data) // 3])
    with zipfile.ZipFile(tmp_path / "nomd.fmu", "w") as z:
        z.writestr("readme.txt", "x")
    with zipfile.ZipFile(tmp_path / "badxml.fmu", "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription <<")
    with zipfile.ZipFile(good_fmu) as src, zipfile.ZipFile(tmp_path / "nobin.fmu", "w") as z:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                z.writestr(item, src.read(item))
    (tmp_path / "folder.fmu").mkdir()
    cases = [([*FAST, "--controller", f"fmu:{name}"], 2, [repr(name), why])
             for name, why in (("random.fmu", "not an FMU"), ("empty.fmu", "empty"),
                               ("cut.fmu", "not an FMU"), ("nomd.fmu", "modelDescription.xml"),
                               ("badxml.fmu", "modelDescription.xml"),
                               ("nobin.fmu", "no binary for this platform"),
                               ("folder.fmu", "is a folder"))]
    cases = [(["track", *a], c, w) for a, c, w in cases]
    cases.append((["track", *FAST, "--controller", "fmu:"], 2, ["fmu:", "path"]))
    # the same checks guard the rig FMU as a plant and the FMUs of the impedance study
    mujoco = ["track", "--scenario", "sine-0.5hz", "--cycles", "1", "--warmup-cycles", "0"]
    cases += [([*mujoco, "--plant", "fmu:random.fmu"], 2, ["'random.fmu'", "not an FMU"]),
              ([*mujoco, "--plant", "fmu:folder.fmu"], 2, ["'folder.fmu'", "is a folder"]),
              ([*mujoco, "--plant", f"fmu:{good_fmu}"], 2, ["not the pamsim rig FMU", "DSMC"]),
              (["fmu", "impedance", "--plant", "cut.fmu"], 2, ["'cut.fmu'", "not an FMU"]),
              (["fmu", "impedance", "--controller", "nomd.fmu"], 2, ["modelDescription.xml"])]
    check_batch(cases, tmp_path)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    from pamsim import track
    from pamsim.recording.files import RerunOptions

    res = track("sine-0.5hz", plant="linear", cycles=1, warmup_cycles=0)
    return RerunOptions(tmp_path_factory.mktemp("rrd") / "run.rrd").log(res.record)


def test_output_paths_are_checked_before_anything_runs(tmp_path, recording):
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "a_dir").mkdir()
    spec = tmp_path / "s.toml"
    spec.write_text('[study]\nname = "s"\nplant = "linear"\ncycles = 1\n'
                    'scenarios = ["sine-0.5hz"]\ncontrollers = ["dsmc"]\n')
    rig = ["rig", "run", "--config", EXAMPLE_RIG, "--scenario", "sine-0.5hz", "--dry-run",
           "--plant", "linear", "--no-pacing", "--cycles", "1"]
    cases = [
        (["track", *FAST, "--plot", "/proc/pamsim/a.png"], 2, ["--plot", "/proc/pamsim"]),
        (["track", *FAST, "--plot", "a_dir"], 2, ["--plot", "'a_dir' is a folder"]),
        (["track", *FAST, "--csv", "a_file/run.csv"], 2, ["--csv", "'a_file' is a file"]),
        (["reproduce", "--out", "a_file", "--cycles", "1"], 2, ["--out", "'a_file'"]),
        (["fmu", "build", "--out", "a_file"], 2, ["--out", "'a_file' is a file"]),
        (["view", recording, "--png", "a_dir"], 2, ["--png", "'a_dir' is a folder"]),
        (["sweep", spec, "--out", "a_file"], 2, ["--out", "'a_file' is a file"]),
        ([*rig, "--log", "a_dir"], 2, ["--log", "'a_dir' is a folder"]),
        ([*rig, "--log", "ok.csv", "--rerun", "/proc/pamsim/r.rrd"], 2, ["--rerun", "/proc"]),
        (["identify", "--plant", "linear", "--plot", "a_file/f.png"], 2, ["--plot", "a_file"]),
        (["bench", "--write", "a_dir"], 2, ["--write", "a_dir"]),
        (["fmu", "build", "--plant", "--out", "a_file"], 2, ["--out", "'a_file' is a file"]),
        (["fmu", "reference", "--out", "a_file"], 2, ["--out", "'a_file' is a file"]),
        (["fmu", "impedance", "--plot", "a_dir"], 2, ["--plot", "'a_dir' is a folder"]),
    ]
    check_batch(cases, tmp_path)
    # refused before the run: no log was started, no report folder left behind
    assert not (tmp_path / "ok.csv").exists() and not (tmp_path / "sweeps").exists()


def test_flags_that_do_not_go_together_are_refused_not_ignored(tmp_path):
    cases = [
        (["fmu", "build", "--native", "--out", "x"], 2, ["--native", "--out", "not apply"]),
        (["fmu", "build", "--native", "--plant"], 2, ["--plant", "not apply"]),
        (["fmu", "build", "--plant", "--controller", "dsmc"], 2, ["--controller dsmc"]),
        (["fmu", "build", "--plant-params", "p.toml"], 2, ["--plant-params", "--plant"]),
        (["identify", "--data", "r.csv", "--seed", "5", "--workers", "2"], 2,
         ["--seed, --workers apply to --plant, not to --data"]),
        (["identify", "--plant", "linear", "--t-col", "q"], 2, ["--t-col applies to --data"]),
        (["identify", "--data", "r.csv", "--group", "g"], 2, ["--group", "'r.csv' is a .csv"]),
        (["plant", "fit", "--check", "--out", "x.toml"], 2, ["--out does not apply"]),
        (["plant", "fit", "--check", "--load", "2"], 2, ["--load applies to --data"]),
        (["plant", "fit", "--data", "r.csv", "--from-params"], 2, ["--plant-params FILE"]),
        (["plant", "fit", "--data", "r.csv", "--load", "-1"], 2, ["--load must be a mass"]),
        (["plant", "fit", "--data", "r.csv", "--out", "fit.txt"], 2, ["ending in .toml"]),
    ]
    (tmp_path / "r.csv").write_text("t,u,y\n0,0,0\n0.005,0.1,0\n")
    check_batch(cases, tmp_path)
    assert not (tmp_path / "x").exists()


def test_sizes_are_counted_from_the_spec_and_refused_before_any_work(tmp_path, good_fmu):
    def spec(name, study="", grid=""):
        path = tmp_path / f"{name}.toml"
        path.write_text(f'[study]\nname = "{name}"\nplant = "linear"\n'
                        f'scenarios = ["sine-0.5hz"]\ncontrollers = ["dsmc"]\n{study}\n'
                        f"[grid]\n{grid}\n")
        return path

    huge = spec("huge", grid="gains.lam = {linspace = [0.01, 1.0, 1000000000]}")
    million = spec("million", grid="gains.lam = {linspace = [0.01, 1.0, 1000]}\n"
                                   "gains.k_sw = {linspace = [0.01, 1.0, 1000]}")
    cycles = spec("cycles", study="cycles = 1000000000")
    confirm = spec("confirm", grid="gains.lam = {linspace = [0.01, 1.0, 101]}\n"
                                   "gains.k_sw = {linspace = [0.01, 1.0, 101]}")
    small = spec("small", study="cycles = 2", grid="gains.lam = [0.05, 0.1]")
    t0 = time.perf_counter()
    results = check_batch([
        (["sweep", small, "--check"], 0, []),
        (["sweep", huge, "--check"], 2, ["1,000,000,000 points", "200,000"]),
        (["sweep", million, "--out", "m"], 2, ["1,000,000 points"]),
        (["sweep", cycles, "--check"], 2, ["study.cycles = 1000000000", "3600 s"]),
        (["sweep", confirm, "--out", "c", "--executor", "serial"], 2,
         ["10,201 points", "--yes"]),
        (["track", *FAST[:-4], "--cycles", "1000000000"], 2, ["1000000000 cycle(s)", "3600 s"]),
        (["reproduce", "--cycles", "1000000000"], 2, ["--cycles 1000000000"]),
        (["track", *FAST, "--controller", f"fmu:{good_fmu}", "--fmu-map",
          "y=y,ref=r_ahead,u=dP", "--preview", "100000000"], 2, ["preview of 100000000"]),
        (["rig", "run", "--config", EXAMPLE_RIG, "--scenario", "sine-0.5hz", "--dry-run",
          "--cycles", "100000000"], 2, ["--cycles 100000000"]),
    ], tmp_path)
    assert time.perf_counter() - t0 < 30  # counted, not expanded
    # 2 cycles of 2 s each and no warm-up (the default), at 5 ms: 800 periods a point
    assert "valid; 2 points, 1,600 control periods, under 1 s with 2 worker(s)" in results[0][1]
    assert not (tmp_path / "m").exists() and not (tmp_path / "c").exists()


def test_files_that_are_not_what_they_claim_are_named(tmp_path, recording):
    (tmp_path / "cut.rrd").write_bytes(recording.read_bytes()[:3000])
    (tmp_path / "text.tdms").write_text("hello\n")
    (tmp_path / "notes.rrd").write_text("not a recording\n")
    (tmp_path / "folder").mkdir()
    (tmp_path / "binary.toml").write_bytes(b"\x96\xff\x00" * 10)
    check_batch([
        (["identify", "--data", "folder"], 2, ["'folder' is a folder"]),
        (["identify", "--data", "text.tdms"], 2, ["'text.tdms' is not a TDMS file"]),
        (["view", "notes.rrd"], 2, ["'notes.rrd' is not a rerun recording"]),
        (["view", "notes.rrd", "--png", "x.png"], 2, ["'notes.rrd' is not a rerun"]),
        (["view", "cut.rrd", "--png", "x.png"], 2, ["'cut.rrd' cannot be read"]),
        (["rig", "run", "--config", "folder", "--scenario", "sine-0.5hz", "--dry-run"], 2,
         ["'folder' is a folder"]),
        (["rig", "run", "--config", "binary.toml", "--scenario", "sine-0.5hz", "--dry-run"],
         2, ["'binary.toml' is not UTF-8"]),
        (["sweep", "binary.toml", "--check"], 2, ["'binary.toml' is not UTF-8"]),
        (["track", *FAST[:-4], "--plant-params", "binary.toml"], 2, ["'binary.toml'"]),
        (["plant", "fit", "--data", "folder"], 2, ["'folder' is a folder"]),
    ], tmp_path)


def test_recorded_data_errors_name_the_file_the_line_and_the_column(tmp_path):
    (tmp_path / "cell.csv").write_text("t,u,y\n0,0,0\n# a comment\n0.005,abc,0\n")
    (tmp_path / "bytes.csv").write_bytes(b"t,u,y\n0,0,0\n0.005,0,\xff\xfe\n")
    (tmp_path / "ms.csv").write_text("t,u,y\n" + "".join(f"{5 * k},{k % 2},{k}\n"
                                                          for k in range(100)))
    check_batch([
        (["identify", "--data", "cell.csv"], 2, ["'cell.csv' line 4", "column 'u'", "'abc'"]),
        (["identify", "--data", "bytes.csv"], 2, ["'bytes.csv' line 3", "column 'y'"]),
        (["identify", "--data", "ms.csv"], 2, ["5.0 s", "milliseconds"]),
        (["identify", "--data", "ms.csv", "--ts", "1e-300"], 2, ["--ts", "1e-300"]),
        (["identify", "--data", "ms.csv", "--u-col", "y", "--y-col", "y"], 2,
         ["--u-col and --y-col both name 'y'"]),
    ], tmp_path)


def test_a_csv_with_a_byte_order_mark_is_read_and_odd_models_are_warned(tmp_path):
    from controllers import PAPER_MODEL
    from pamsim.identification.signals import paper_experiments

    exp = next(e for e in paper_experiments() if e.name == "multisine")
    u = exp.signal(PAPER_MODEL.ts)
    y = PAPER_MODEL.simulate(u)
    rows = "".join(f"{k * PAPER_MODEL.ts!r},{float(a)!r},{-float(b)!r}\n"
                   for k, (a, b) in enumerate(zip(u, y, strict=True)))
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbf" + f"t,u,y\n{rows}".encode())
    ((_, out, _),) = check_batch([(["identify", "--data", "bom.csv", "--d-max", "30"], 0,
                                   ["WARNING", "dc gain -37", "reversed"])], tmp_path)
    assert "chosen" in out


def test_silent_acceptance_is_refused_with_the_limit(tmp_path):
    text = EXAMPLE_RIG.read_text()
    (tmp_path / "unstable.toml").write_text(
        text + "\n[model]\na1 = -1.9139\na2 = 2.0\nb1 = 0.0472\nb2 = 0.0460\nd = 22\n")
    (tmp_path / "a_dir").mkdir()
    check_batch([
        (["track", "--scenario", "sine-0.5hz", "--load", "1e9"], 2, ["1e+09 kg", "at most"]),
        (["identify", "--plant", "mujoco", "--load", "1e9"], 2, ["1e+09 kg", "at most"]),
        (["track", *FAST, "--load", "nan"], 2, ["--load", "'nan'"]),
        (["rig", "run", "--config", "unstable.toml", "--scenario", "sine-0.5hz",
          "--dry-run"], 2, ["a2=2.0 is unstable", "poles 0.9569+1.041j"]),
        (["track", *FAST, "--plot", "a_dir"], 2, ["'a_dir' is a folder"]),
    ], tmp_path)
    assert not (tmp_path / "a_dir.png").exists()


def test_plant_parameters_beyond_physics_are_refused_or_end_in_one_line(tmp_path):
    """Values physics rules out are refused before the run naming the key; values that
    only make the simulation run away end it as a failed run (exit 1), not a crash."""
    files = {"braid": "braid_angle_deg = 89", "adc": "adc_bits = 2000",
             "delay": "transport_delay_s = 1000", "heavy": "link_mass_kg = 1e300",
             "coarse": "adc_range_v = 10.0\nadc_bits = 1", "mass": "link_mass_kg = 0\n"
             "pulley_mass_kg = 1e-12", "tondu": "tondu_k = 1e6", "sat": "return_saturation_deg "
             "= 1e-300"}
    for name, body in files.items():
        (tmp_path / f"{name}.toml").write_text(f"[plant]\n{body}\n")
    track = ["track", "--scenario", "sine-0.5hz", "--cycles", "1", "--warmup-cycles", "0"]
    check_batch([
        ([*track, "--plant-params", "braid.toml"], 2, ["braid_angle_deg", "54.74"]),
        ([*track, "--plant-params", "adc.toml"], 2, ["adc_bits", "2000"]),
        ([*track, "--plant-params", "delay.toml"], 2, ["transport_delay_s", "1000"]),
        ([*track, "--plant-params", "heavy.toml"], 2, ["cannot swing even its own link"]),
        ([*track, "--plant-params", "coarse.toml"], 2, ["resolves only", "adc_bits=1"]),
        ([*track, "--plant-params", "mass.toml"], 2, ["MuJoCo cannot build the rig"]),
        ([*track, "--plant-params", "tondu.toml"], 2, ["tondu_k=1000000.0", "slack"]),
        ([*track, "--plant-params", "sat.toml"], 0, []),  # a step-like spring: it runs
    ], tmp_path)
    # MuJoCo's own warning ended the tondu run in one line: not on stdout, not in a file
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def _fake_nidaqmx_without_driver(root: Path) -> Path:
    """A ``nidaqmx`` package that behaves like the real one on a machine without NI-DAQmx."""
    pkg = root / "nidaqmx"
    pkg.mkdir(parents=True)
    (pkg / "errors.py").write_text(textwrap.dedent("""
        class Error(Exception):
            pass
        class DaqError(Error):
            pass
        class DaqNotFoundError(Error):
            pass
        """))
    (pkg / "constants.py").write_text("")
    (pkg / "__init__.py").write_text(textwrap.dedent("""
        from . import constants, errors
        class Task:
            def __init__(self, name=""):
                raise errors.DaqNotFoundError("Could not find an installation of NI-DAQmx.")
        """))
    return root


def test_the_rig_without_ni_daqmx_says_what_to_install(tmp_path):
    calibrated = (EXAMPLE_RIG.read_text().replace("calibrated = false", "calibrated = true"))
    (tmp_path / "rig.toml").write_text(calibrated)
    env = {"PYTHONPATH": os.pathsep.join([str(_fake_nidaqmx_without_driver(tmp_path / "lib")),
                                          os.environ.get("PYTHONPATH", "")])}
    procs = check_all([
        (["rig", "calibrate", "--config", "rig.toml"], 2, ["NI-DAQmx driver is not installed"]),
        (["rig", "run", "--config", "rig.toml", "--scenario", "sine-0.5hz", "--yes",
          "--cycles", "1", "--log", "run.csv"], 2, ["NI-DAQmx driver", "--dry-run"]),
        (["rig", "calibrate", "--config", "rig.toml", "--angle1", "nan"], 2,
         ["--angle1", "'nan'"]),
    ], tmp_path, env)
    # nothing was opened, so nothing claims the valves are held
    assert all("valves held" not in p.stdout for p in procs)
    assert not (tmp_path / "run.csv").exists()


def test_rerun_turned_off_by_the_environment_is_said_before_the_run(tmp_path):
    """RERUN=off makes rerun write nothing; a recording asked for is refused, not lost."""
    check_batch([
        (["track", *FAST, "--rerun", "run.rrd"], 2, ["RERUN=off", "unset RERUN"]),
        (["bench", "--skip-reproduce"], 2, ["RERUN=off", "recording benchmark"]),
    ], tmp_path, env={"RERUN": "off"})
    assert not (tmp_path / "run.rrd").exists()


def test_sweep_options_are_checked_before_the_first_run(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('[study]\nname = "s"\nplant = "linear"\ncycles = 1\n'
                    'scenarios = ["sine-0.5hz"]\ncontrollers = ["dsmc"]\n')
    escape = tmp_path / "escape.toml"
    escape.write_text(spec.read_text().replace('"s"', '"../../escape"'))
    # controllers that cannot be built: one error at --check, not one per point
    gains = tmp_path / "gains.toml"
    gains.write_text(spec.read_text() + '[controller.dsmc]\ngain = ["nope=1"]\n')
    (tmp_path / "exits.py").write_text("import sys\nsys.exit(7)\n")
    user = tmp_path / "user.toml"
    user.write_text(spec.read_text().replace('["dsmc"]', '["python:exits.py:Law"]'))
    t0 = time.perf_counter()
    check_batch([
        (["sweep", spec, "--doc", "missing.md", "--executor", "serial"], 2,
         ["--doc", "'missing.md'"]),
        (["sweep", spec, "--report-only"], 2, ["--report-only", "points.csv"]),
        (["sweep", spec, "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9"], 2,
         ["tcp://127.0.0.1:9"]),
        (["sweep", escape, "--check"], 2, ["'../../escape'"]),
        (["sweep", spec, "--check", "--doc", "missing.md"], 2, ["--doc", "'missing.md'"]),
        (["sweep", spec, "--check", "--report-only"], 2, ["--report-only", "--check"]),
        (["sweep", gains, "--check"], 2, ["controller dsmc with", "nope"]),
        (["sweep", user, "--check"], 2, ["controller python:exits.py:Law", "sys.exit(7)"]),
    ], tmp_path)
    assert time.perf_counter() - t0 < 20  # the unreachable scheduler fails fast
    assert not (tmp_path / "sweeps").exists()


@pytest.mark.parametrize(("exc", "code", "words"), [
    (KeyError("boom"), 1, ["internal error", "KeyError", "report"]),
    (ValueError("operands could not be broadcast"), 1, ["internal error", "ValueError"]),
    (ConfigError("--x must be > 0"), 2, ["error: --x must be > 0"]),
    (ParameterError("beta must be < 1"), 2, ["error: beta must be < 1"]),
    (PhysicsError("the joint angle is not finite"), 1, ["error: the joint angle"]),
    (OSError(28, "No space left on device", "out/x.csv"), 1, ["No space left", "out/x.csv"]),
    (MemoryError(), 1, ["out of memory"]),
    (KeyboardInterrupt(), 130, ["interrupted"]),
    (ModuleNotFoundError("No module named 'mujoco'"), 2, ["mujoco", "reinstall"]),
])
def test_the_last_resort_guard_turns_anything_into_one_line(monkeypatch, capsys, exc, code,
                                                            words):
    from pamsim.cli import main, track

    def boom(args):
        raise exc

    monkeypatch.setattr(track, "run", boom)  # main() builds its parser, binding this
    monkeypatch.delenv("PAMSIM_DEBUG", raising=False)
    assert main(["track", "--scenario", "sine-0.5hz"]) == code
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    for w in words:
        assert w in err


def test_the_limits_in_docs_errors_are_the_code_s():
    from controllers.foi import MAX_MEMORY_SAMPLES
    from pamsim.checks import MAX_RUN_S, MAX_RUN_STEPS, MAX_TOML_BYTES, MAX_WORKERS_PER_CORE
    from pamsim.cli.rig import RIG_STEP_TIMEOUT_S
    from pamsim.errors import MAX_MESSAGE_CHARS, MAX_SHOWN_CHARS
    from pamsim.fmi.archive import (
        MAX_DESCRIPTION_BYTES,
        MAX_FMU_BYTES,
        MAX_FMU_MEMBERS,
        MAX_FMU_VARIABLES,
    )
    from pamsim.identification.data import MAX_RECORD_ROWS
    from pamsim.identification.plausible import DC_GAIN_RANGE_DEG_PER_MPA, TS_RANGE_S
    from pamsim.isolation import BUILD_TIMEOUT_S, DEFAULT_STEP_TIMEOUT_S
    from pamsim.plant.capacity import max_load_kg
    from pamsim.plant.params import MAX_LSB_DEG, MAX_TRANSPORT_DELAY_S
    from pamsim.sweeps.executors import CONNECT_TIMEOUT_S
    from pamsim.sweeps.plan import CONFIRM_POINTS, MAX_POINTS, MIN_TIMEOUT_S, TIMEOUT_FACTOR

    text = (ROOT / "docs" / "errors.md").read_text()
    for figure in (f"{MAX_RUN_S:g} s", f"{MAX_RUN_STEPS} periods", f"{max_load_kg():.0f} kg",
                   f"{MAX_POINTS:,} points", f"{CONFIRM_POINTS:,}", f"{CONNECT_TIMEOUT_S:g} s",
                   f"{1e3 * TS_RANGE_S[0]:g} ms to {TS_RANGE_S[1]:g} s",
                   f"{DC_GAIN_RANGE_DEG_PER_MPA[0]:.1f} or over",
                   f"{DC_GAIN_RANGE_DEG_PER_MPA[1]:.0f} deg/MPa",
                   f"at most {MAX_MEMORY_SAMPLES} samples", f"over {MAX_TRANSPORT_DELAY_S:g} s",
                   f"coarser than {MAX_LSB_DEG:g} deg",
                   f"at most {MAX_WORKERS_PER_CORE} per core", f"{MAX_FMU_BYTES >> 20} MB",
                   f"{MAX_FMU_MEMBERS:,} members", f"{MAX_DESCRIPTION_BYTES >> 20} MB",
                   f"{MAX_FMU_VARIABLES:,} variables", f"{MAX_RECORD_ROWS:,} rows",
                   f"{MAX_TOML_BYTES:,} bytes", f"{MAX_SHOWN_CHARS} characters long",
                   f"{MAX_MESSAGE_CHARS} characters", f"{DEFAULT_STEP_TIMEOUT_S:g} s",
                   f"{RIG_STEP_TIMEOUT_S:g} s", f"take {BUILD_TIMEOUT_S:g} s",
                   f"{TIMEOUT_FACTOR:g} times", f"at least {MIN_TIMEOUT_S:g} s"):
        assert figure in text, figure


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the display check is Linux's")
def test_the_viewer_without_a_display_is_refused_before_the_run(tmp_path, recording):
    check_batch([
        (["track", *FAST, "--rerun-spawn"], 2, ["--rerun-spawn", "no display"]),
        (["reproduce", "--cycles", "1", "--rerun-spawn"], 2, ["no display"]),
        (["view", recording], 2, ["no display", "--png"]),
    ], tmp_path, {"DISPLAY": "", "WAYLAND_DISPLAY": ""})
    assert not (tmp_path / "out").exists()


def _fmu_with(src: Path, path: Path, extra=(), description=None) -> Path:
    """A copy of the FMU ``src`` with members added, or its description replaced."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for item in zin.infolist():
            data = zin.read(item)
            if description is not None and item.filename == "modelDescription.xml":
                data = description(data)
            z.writestr(item, data)
        for name, data in extra:
            z.writestr(name, data)
    return path


def test_resources_are_bounded_before_any_work_starts(tmp_path, good_fmu):
    """Workers, FMU archives (member names, size, free space, variables), records and the
    length of a message: each refused, named, before anything is extracted or parsed."""
    for name, member in (("abs", "/etc/evil"), ("back", "resources\\evil.txt"),
                         ("dots", "resources/../../evil.txt")):
        _fmu_with(good_fmu, tmp_path / f"{name}.fmu", [(member, b"x")])
    _fmu_with(good_fmu, tmp_path / "many.fmu", description=lambda d: d.replace(
        b"<ModelVariables>", b"<ModelVariables><!--" + b" valueReference=" * 12 + b"-->"))
    _fmu_with(good_fmu, tmp_path / "big.fmu", [("resources/zeros.bin", bytes(30000))])
    (tmp_path / "long.csv").write_text("t,u,y\n" + "0,0,0\n" * 150 + "0.1,abc,0\n")
    (tmp_path / "wide.toml").write_text("[plant]\nhysteresis_weights = [" +
                                        ", ".join(["0.5"] * 50000) + "]\n")
    spec = tmp_path / "s.toml"
    spec.write_text('[study]\nname = "s"\nplant = "linear"\ncycles = 1\n'
                    'scenarios = ["sine-0.5hz"]\ncontrollers = ["dsmc"]\n')
    run = ["track", *FAST, "--controller"]
    with zipfile.ZipFile(good_fmu) as zf:  # big.fmu is 30 kB more than the limit allows
        limit = sum(i.file_size for i in zf.infolist()) + 10_000
    results = check_batch([
        (["sweep", spec, "--workers", "10000"], 2, ["--workers 10000", "per core"]),
        (["reproduce", "--workers", "10000"], 2, ["--workers 10000", "per core"]),
        (["identify", "--plant", "linear", "--workers", "10000"], 2, ["per core"]),
        (["validate", "--workers", "10000"], 2, ["--workers 10000", "per core"]),
        ([*run, "fmu:abs.fmu"], 2, ["member named '/etc/evil'", "outside its folder"]),
        ([*run, "fmu:back.fmu"], 2, [repr("resources\\evil.txt"), "backslash"]),
        ([*run, "fmu:dots.fmu"], 2, ["'resources/../../evil.txt'"]),
        ([*run, "fmu:big.fmu"], 2, ["'big.fmu' holds", "at most"]),
        ([*run, "fmu:many.fmu"], 2, ["declares about", "at most 40"]),
        (["identify", "--data", "long.csv"], 2, ["151 rows", "at most 100"]),
        (["track", *FAST[:-4], "--plant-params", "wide.toml"], 2, ["hysteresis_weights",
                                                                    "characters left out"]),
    ], tmp_path, patches=[("pamsim.fmi.archive", "MAX_FMU_BYTES", limit),
                          ("pamsim.fmi.archive", "MAX_FMU_VARIABLES", 40),
                          ("pamsim.identification.data", "MAX_RECORD_ROWS", 100)])
    assert all(len(err) < 2200 for _, _, err in results)  # no 70 MB line
    assert not (tmp_path / "out").exists() and not Path("/etc/evil").exists()


def test_an_fmu_larger_than_the_free_space_is_refused(good_fmu, monkeypatch):
    import shutil

    from pamsim.errors import ConfigError
    from pamsim.fmi import archive

    monkeypatch.setattr(archive.shutil, "disk_usage",
                        lambda p: shutil._ntuple_diskusage(10**9, 10**9, 1 << 20))
    with pytest.raises(ConfigError, match=r"needs \d+ MB to be extracted .* has 1 MB free"):
        archive.check_archive(good_fmu)


def test_each_small_class_of_point_8_ends_in_one_line_and_loses_nothing(tmp_path):
    (tmp_path / "fifo").unlink(missing_ok=True)
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "bom.toml").write_bytes(b"\xef\xbb\xbf" + EXAMPLE_RIG.read_bytes())
    (tmp_path / "bomspec.toml").write_bytes(
        b"\xef\xbb\xbf" + b'[study]\nname = "s"\nplant = "linear"\ncycles = 1\n'
        b'scenarios = ["sine-0.5hz"]\ncontrollers = ["dsmc"]\n')
    (tmp_path / "old.csv").write_text("an earlier run\n")
    rig = ["rig", "run", "--config", EXAMPLE_RIG, "--scenario", "sine-0.5hz", "--dry-run",
           "--plant", "linear", "--no-pacing", "--cycles", "1"]
    results = check_batch([
        (["fmu", "build", "--out", "x"], 2, ["$CC is 'no-such-cc'", "unset it"],
         {"CC": "no-such-cc"}),
        ([*rig[:3], "bom.toml", *rig[4:]], 0, []),  # a byte-order mark is fine
        (["sweep", "bomspec.toml", "--check"], 0, []),
        (["track", *FAST, "--cycles", "2"], 2, ["--cycles given twice (1 and 2)"]),
        (["track", *FAST, "--seed", "5"], 2, ["--seed", "linear plant is noise-free"]),
        (["identify", "--plant", "linear", "--seed", "5"], 2, ["--seed", "--noise-deg"]),
        (["track", "--scenario", "sine-0.5hz", "--cycles", "1", "--gain", "alpha=0.5",
          "--gain", "k_i=1e308"], 1, ["returned u = nan MPa", "k_i=1e+308"]),
        (["identify", "--data", "fifo"], 2, ["'fifo' is a named pipe (fifo)"]),
        (["view", "/dev/zero"], 2, ["'/dev/zero' is a character device"]),
        ([*rig, "--log", "old.csv"], 2, ["--log 'old.csv' exists"]),
        (["track", *FAST, "--csv", "n" * 300 + ".csv"], 2, ["304 characters long"]),
        (["track", *FAST, "--controller", f"python:{LAW}:Law", "--gain", "mode=five",
          "--json"], 0, []),
        (["track", *FAST, "--gain", "u_max=1e9"], 2, ["u_max=1000000000.0 MPa", "valves"]),
    ], tmp_path)
    assert (tmp_path / "old.csv").read_text() == "an earlier run\n" and not (tmp_path /
                                                                          "x").exists()
    import json

    assert json.loads(results[11][1])["mte_deg"] < 50  # 5 MPa clipped at the valves: 206 deg


def _file_size_limit(n_bytes: int):
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (n_bytes, n_bytes))
    return limit


def test_a_full_disk_names_the_file_and_leaves_no_cut_file(tmp_path):
    """A file-size limit stands for a full disk: writes past it fail (EFBIG)."""
    with_limit = _file_size_limit(10_000)
    outputs = ["--csv", "run.csv", "--plot", "run.png", "--rerun", "run.rrd"]
    track = pamsim(["track", *FAST, *outputs], tmp_path, preexec_fn=with_limit)
    assert track.returncode == 1 and no_traceback(track.stderr), track.stderr
    assert "File too large (run.png, run.csv, run.rrd)" in track.stderr, track.stderr
    left = sorted(p.name for p in tmp_path.rglob("*") if p.is_file())
    assert left == [], left  # no cut CSV, PNG or rrd, no .tmp


def test_an_fmu_cut_by_a_full_disk_is_not_left_behind(tmp_path, monkeypatch):
    from pamsim.fmi.build import zip_fmu

    (tmp_path / "tree").mkdir()
    for name in ("a.txt", "b.txt"):
        (tmp_path / "tree" / name).write_text("x" * 1000)
    real = zipfile.ZipFile.write

    def full(self, path, *args, **kwargs):
        if str(path).endswith("b.txt"):
            raise OSError(28, "No space left on device")
        return real(self, path, *args, **kwargs)

    monkeypatch.setattr(zipfile.ZipFile, "write", full)
    with pytest.raises(OSError) as info:
        zip_fmu(tmp_path / "tree", tmp_path, "DSMC")
    assert info.value.filename == str(tmp_path / "DSMC.fmu")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tree"]  # no .fmu, no .tmp


def test_standard_output_closed_or_a_reader_that_leaves(tmp_path):
    closed = pamsim(["track", *FAST], tmp_path, preexec_fn=lambda: os.close(1))
    assert closed.returncode == 2 and "standard output is closed" in closed.stderr
    for extra in ([], ["--json"]):  # `| head -c 10`: silent, the command's own exit code
        proc = subprocess.Popen([sys.executable, "-m", "pamsim", "track", *FAST, *extra],
                                cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        head = proc.stdout.read(10)
        proc.stdout.close()
        err = proc.stderr.read().decode()
        assert proc.wait(60) == 0 and len(head) == 10 and err == "", err
