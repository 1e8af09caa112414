"""The rig FMU (PAMRig.fmu): build, variables, equality with pamsim.Plant, FMU checks."""

from __future__ import annotations

import dataclasses
import math
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from pamsim.fmu_sources import rig_variables

from pamsim.errors import ConfigError
from pamsim.fmi.build import find_compiler, fmi_include_dir
from pamsim.fmi.plant import FMUPlant
from pamsim.fmi.rig_build import mujoco_files
from pamsim.fmi.rig_description import RIG_SOURCES
from pamsim.plant import STATE_KEYS, Plant, PlantParams
from pamsim.plant.params_file import save_params
from pamsim.resources import fmu_source_dir
from pamsim.trajectories import SCENARIOS, scenario

pytestmark = pytest.mark.fmu

TS = 0.005
#: Equality of the FMU with the Python plant, sensor noise off [deg].
TOL_DEG = 1e-6
#: Paper's dc gain [deg/MPa] (Table 2), to turn a reference into an open-loop input.
DC_GAIN = 37.3


def _path(rig_built, version=2) -> Path:
    return rig_built["paths"][version]


def _mixed_input(n: int) -> np.ndarray:
    """6 s of a 0.7 Hz, 0.3 MPa sine with steps of +0.2 MPa at 2 s and -0.4 MPa at 4 s."""
    t = np.arange(n) * TS
    return 0.3 * np.sin(2 * np.pi * 0.7 * t) + 0.2 * (t >= 2.0) - 0.4 * (t >= 4.0)


def _run_both(fmu_path, u, load_kg=0.0, tau=None, params=None):
    """y and the state of the FMU and of pamsim.Plant under the same inputs, noise off."""
    tau = np.zeros_like(u) if tau is None else tau
    with FMUPlant(fmu_path, load_kg=load_kg, sensor_noise=False, params=params) as fmu:
        py = Plant(load_kg=load_kg, sensor_noise=False, params=params)
        out = {"fmu": [], "py": [], "state_fmu": [], "state_py": []}
        for x, t in zip(u, tau, strict=True):
            out["fmu"].append(fmu.step(x, t))
            out["py"].append(py.step(x, t))
            out["state_fmu"].append([fmu.state[k] for k in STATE_KEYS])
            out["state_py"].append([py.state[k] for k in STATE_KEYS])
    return {k: np.array(v) for k, v in out.items()}


# -- build -----------------------------------------------------------------------------------


def test_build_is_warning_free_and_complete(rig_built, tmp_path):
    assert len(rig_built["log"]) == 2
    for entry in rig_built["log"]:
        assert "-Wall" in entry["cmd"] and "-Wextra" in entry["cmd"]
        assert entry["returncode"] == 0 and entry["stderr"] == "", entry["stderr"]
    for version, plat in ((2, "linux64"), (3, "x86_64-linux")):
        with zipfile.ZipFile(_path(rig_built, version)) as zf:
            names = set(zf.namelist())
        lib = mujoco_files().library.name
        assert {f"binaries/{plat}/PAMRig.so", f"binaries/{plat}/{lib}",
                "resources/PAMRig.mjb", "documentation/mujoco/LICENSE",
                "documentation/plant.toml", "modelDescription.xml"} <= names
        assert {f"sources/{n}" for n in (*RIG_SOURCES[version], "config.h",
                                          "pamrig_params.h")} <= names
        assert ("sources/buildDescription.xml" in names) == (version == 3)
    with zipfile.ZipFile(_path(rig_built, 2)) as zf:
        zf.extractall(tmp_path)
    licence = (tmp_path / "documentation" / "mujoco" / "LICENSE").read_text()
    assert "Apache License" in licence
    if shutil.which("nm"):
        names = subprocess.run(["nm", "-D", "--defined-only",
                                str(tmp_path / "binaries/linux64/PAMRig.so")],
                               capture_output=True, text=True, check=True).stdout.split()
        assert "pamrig_step" not in names and "fmi2DoStep" in names


@pytest.mark.parametrize("version", (2, 3))
def test_validate_fmu_reports_no_problems(rig_built, version):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(_path(rig_built, version))) == []


@pytest.mark.parametrize("version", (2, 3))
def test_no_start_value_or_output_is_infinite(rig_built, version):
    """Importers refuse infinite values (OMSimulator: "getReal returned +/-inf"): every
    start value is finite, and so is every output before, at and after initialisation."""
    import fmpy

    md = fmpy.read_model_description(str(_path(rig_built, version)))
    for v in md.modelVariables:
        if v.start is not None and v.type in ("Real", "Float64"):
            assert math.isfinite(float(v.start)), v.name
    res = fmpy.simulate_fmu(str(_path(rig_built, version)), stop_time=0.5,
                            output_interval=TS, start_values={"dP": 0.3})
    for name in res.dtype.names:
        assert np.all(np.isfinite(res[name])), name


@pytest.mark.parametrize("version", (2, 3))
def test_parameters_are_plantparams_fields_with_description_and_unit(rig_built, version):
    import fmpy

    md = fmpy.read_model_description(str(_path(rig_built, version)))
    got = {v.name: v for v in md.modelVariables}
    defaults = PlantParams()
    for f in dataclasses.fields(PlantParams):
        value = getattr(defaults, f.name)
        names = ([f"{f.name}_{i + 1}" for i in range(len(value))] if isinstance(value, tuple)
                 else [f.name])
        for i, name in enumerate(names):
            v = got[name]
            assert v.causality == "parameter" and v.description, name
            want = value[i] if isinstance(value, tuple) else value
            assert float(v.start) == want, name
            if v.type in ("Real", "Float64"):
                assert v.unit == rig_variables.unit_of(f.name), name
    for name in ("dP", "tau_ext", "load_kg", "sensor_noise", "seed", "P0", "y", "theta",
                 "omega", "P_A_cmd", "P_P_cmd", "P_A", "P_P", "F_A", "F_P", "L_A", "L_P"):
        v = got[name]
        assert v.description
        assert v.unit or v.type in ("Boolean", "Integer", "Int32"), name
    assert got["sensor_noise"].type == "Boolean" and got["sensor_noise"].start in (True, "true")
    assert got["tau_ext"].unit == "N.m" and got["dP"].causality == "input"
    assert float(md.defaultExperiment.stepSize) == TS


def test_plant_params_file_sets_start_values_and_the_model(tmp_path):
    params = dataclasses.replace(PlantParams(), hysteresis_scale=0.5, link_mass_kg=12.0,
                                 hysteresis_weights=(0.6, 0.4), hysteresis_preslip_m=(5e-4, 2e-3))
    toml = save_params(params, tmp_path / "plant.toml")
    from pamsim.cli import main

    assert main(["fmu", "build", "--plant", "--fmi", "3", "--out", str(tmp_path),
                 "--plant-params", str(toml)]) == 0
    import fmpy

    path = tmp_path / "PAMRig.fmu"
    starts = {v.name: v.start for v in fmpy.read_model_description(str(path)).modelVariables}
    assert float(starts["hysteresis_scale"]) == 0.5 and float(starts["link_mass_kg"]) == 12.0
    assert "hysteresis_weights_3" not in starts
    out = _run_both(path, _mixed_input(600), params=params)
    assert np.max(np.abs(out["fmu"] - out["py"])) <= TOL_DEG
    assert np.ptp(out["py"]) > 5.0


# -- equality with the Python plant ------------------------------------------------------------


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("load_kg", (0.0, 2.5))
def test_equals_the_python_plant_on_a_mixed_input(rig_built, version, load_kg):
    n = int(round(6.0 / TS))
    u = _mixed_input(n)
    tau = 1.5 * np.sin(2 * np.pi * 0.3 * np.arange(n) * TS) * (version == 3)
    out = _run_both(_path(rig_built, version), u, load_kg, tau)
    assert np.max(np.abs(out["fmu"] - out["py"])) <= TOL_DEG
    assert np.allclose(out["state_fmu"], out["state_py"], rtol=1e-9, atol=1e-9)
    assert np.ptp(out["py"]) > 10.0  # the input moves the joint


@pytest.mark.parametrize("load_kg", (0.0, 2.5))
def test_equals_the_python_plant_on_every_scenarios_open_loop_input(rig_built, load_kg):
    """The reference over the paper's dc gain, clipped to the controllers' limits, as dP."""
    worst = 0.0
    for sid in SCENARIOS:
        traj = scenario(sid)
        n = traj.steps(TS, 2)
        u = np.clip(traj.samples(TS, n) / DC_GAIN, -0.7, 0.7)
        out = _run_both(_path(rig_built, 2), u, load_kg)
        worst = max(worst, float(np.max(np.abs(out["fmu"] - out["py"]))))
    assert worst <= TOL_DEG


def test_external_torque_acts_like_on_the_python_plant(rig_built):
    """A 3 N m step torque moves both plants alike; it is what tau_ext adds to the joint."""
    n = 600
    tau = 3.0 * (np.arange(n) >= 100)
    out = _run_both(_path(rig_built, 3), np.zeros(n), 0.0, tau)
    assert np.max(np.abs(out["fmu"] - out["py"])) <= TOL_DEG
    assert out["py"][-1] > 1.5  # about tau / stiffness


# -- noise ---------------------------------------------------------------------------------------


def test_noise_has_the_python_plants_distribution(rig_built):
    """At rest the measured angle is the potentiometer noise through the ADC: Gaussian of
    adc_noise_v rms, quantised to the same codes, in both plants."""
    from scipy import stats

    n = 20000
    with FMUPlant(_path(rig_built, 2), seed=11) as fmu:
        y_fmu = np.array([fmu.step(0.0) for _ in range(n)])
        fmu.reset()
        again = np.array([fmu.step(0.0) for _ in range(50)])
    py = Plant(seed=11)
    y_py = np.array([py.step(0.0) for _ in range(n)])
    p = PlantParams()
    v_per_deg, lsb_v = p.pot_excitation_v / p.pot_travel_deg, 2 * p.adc_range_v / 2 ** p.adc_bits
    lsb_deg, sd_deg = lsb_v / v_per_deg, p.adc_noise_v / v_per_deg
    assert np.array_equal(again, y_fmu[:50])  # reproducible per seed
    for y in (y_fmu, y_py):
        codes = (y * v_per_deg + 0.5 * p.pot_excitation_v) / lsb_v
        assert np.max(np.abs(codes - np.round(codes))) < 1e-6  # on the ADC's grid
        assert abs(np.mean(y)) < 4 * sd_deg / math.sqrt(n)
        assert np.std(y) == pytest.approx(math.sqrt(sd_deg ** 2 + lsb_deg ** 2 / 12), rel=0.03)
    values, counts = np.unique(np.concatenate([y_fmu, y_py]), return_counts=True)
    keep = values[counts >= 20]
    table = [[np.sum(np.isclose(y, v, rtol=0, atol=lsb_deg / 4)) for v in keep]
             for y in (y_fmu, y_py)]
    assert stats.chi2_contingency(table).pvalue > 1e-3
    with FMUPlant(_path(rig_built, 2), seed=12) as other:
        assert not np.array_equal([other.step(0.0) for _ in range(50)], y_fmu[:50])


# -- FMU checks ----------------------------------------------------------------------------------


def _fails(fn, *args) -> int:
    """Run an FMI call that must fail; return its status."""
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException) as info:
        fn(*args)
    return int(re.search(r"status (\d)", str(info.value)).group(1))


def test_simulate_fmu_runs_it_from_an_input_table(rig_built):
    """fmpy.simulate_fmu drives both versions from a table; y equals pamsim.Plant's."""
    from fmpy import simulate_fmu

    n = 400
    t = np.arange(n + 1) * TS
    u = _mixed_input(n + 1)
    table = np.array(list(zip(t, u, np.zeros_like(t), strict=True)),
                     dtype=[("time", np.float64), ("dP", np.float64), ("tau_ext", np.float64)])
    py = Plant(sensor_noise=False)
    y_py = np.array([py.step(x) for x in u[:n]])
    for version in (2, 3):
        res = simulate_fmu(str(_path(rig_built, version)), stop_time=n * TS, input=table,
                           output=["y", "theta", "P_A_cmd"],
                           start_values={"sensor_noise": False})
        assert res.size == n + 1
        assert np.max(np.abs(res["y"][1:] - y_py)) <= TOL_DEG  # output after the step from t_k
        assert res["y"][0] == 0.0


INVALID = [
    ({"load_kg": -1.0}, "load_kg must be a mass >= 0 kg"),
    ({"P0": 1.0}, "P0 must be within the valve's range"),
    ({"hysteresis_frac": -0.1}, "hysteresis_frac must be >= 0"),
    ({"valve_tau_exhaust_s": 0.0}, "valve_tau_exhaust_s must be > 0"),
    ({"hysteresis_weights_1": 0.7}, "hysteresis_weights_1 is compiled into the model"),
    ({"adc_bits": 40}, "adc_bits must be"),
    ({"return_linear_share": 1.5}, r"return_linear_share must be .*<= 1.0, got 1.5"),
    ({"link_mass_kg": 10.0}, "link_mass_kg is compiled into the model"),
    ({"ts": 0.01}, "ts is compiled into the model"),
    ({"theta0": 80.0}, "theta0 must be within the joint range"),
]


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("values,words", INVALID)
def test_invalid_parameter_is_an_error_with_a_message(rig_built, version, values, words):
    """ExitInitializationMode refuses it, naming the value; corrected, the run goes on."""
    from pamsim.fmi.slave import Slave

    slave = Slave(_path(rig_built, version), ("PAMRig",), "the rig")
    try:
        with pytest.raises(ConfigError, match=words):
            slave.initialize(values, error=ConfigError)
        starts = {v.name: v.start for v in slave.md.modelVariables}
        slave.set_values({name: float(starts[name]) for name in values})
        slave.call("exitInitializationMode", slave.fmu.exitInitializationMode)
        slave.fmu.doStep(0.0, TS)
    finally:
        slave.close()


@pytest.mark.parametrize("version", (2, 3))
def test_nan_input_wrong_step_and_blown_physics_are_errors(rig_built, version, tmp_path,
                                                           monkeypatch):
    from pamsim.fmi.slave import Slave

    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT here

    slave = Slave(_path(rig_built, version), ("PAMRig",), "the rig")
    try:
        slave.initialize({"sensor_noise": False})
        two = version == 2
        setter = slave.fmu.setReal if two else slave.fmu.setFloat64
        getter = slave.fmu.getReal if two else slave.fmu.getFloat64
        vr = {n: slave.vr(n) for n in ("dP", "tau_ext", "y", "theta")}
        assert _fails(setter, [vr["dP"]], [math.nan]) == 3
        assert any("dP must be finite" in m for m in slave.messages)
        assert _fails(setter, [vr["tau_ext"]], [math.inf]) == 3
        assert _fails(slave.fmu.doStep, 0.0, -2 * TS) == 3
        assert any("communicationStepSize must be >= 0 s and finite" in m
                   for m in slave.messages)
        setter([vr["dP"]], [5.0])  # beyond the valves: clipped by eq. 3
        slave.fmu.doStep(0.0, TS)
        assert _fails(slave.fmu.doStep, 3 * TS, TS) == 3  # a skipped step
        assert any("currentCommunicationPoint" in m for m in slave.messages)
        setter([vr["tau_ext"]], [1e12])  # a torque no joint survives
        status = None
        for k in range(1, 20):
            try:
                slave.fmu.doStep(k * TS, TS)
            except Exception:  # noqa: BLE001 - the status is read below
                status = _fails(slave.fmu.doStep, (k + 1) * TS, TS)
                break
        assert status == 3
        assert any("reset" in m for m in slave.messages), slave.messages
        assert all(math.isfinite(v) for v in getter([vr["y"], vr["theta"]]))
    finally:
        slave.close()


_QUIET_PROBE = """
import ctypes, glob, os, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
unzip = extract(path)
lib = ctypes.CDLL(glob.glob(os.path.join(unzip, "binaries", "linux64", "libmujoco.so*"))[0])
hook = ctypes.c_void_p.in_dll(lib, "mju_user_warning")
slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="PAMRig",
                  instanceName="rig")
slave.instantiate(loggingOn=True)
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
print("hook while running:", hook.value is not None)
slave.setReal([vr["tau_ext"]], [1e12])
try:
    for k in range(20):
        slave.doStep(k * 0.005, 0.005)
except Exception as exc:
    print("step failed:", exc)
slave.terminate()
slave.freeInstance()
print("hook after free:", hook.value is not None)
"""


def test_mujoco_warnings_stay_out_of_the_importers_terminal_and_folder(rig_built, tmp_path):
    """An importer that has no MuJoCo of its own (plain fmpy here): the rig's blown
    physics is the FMU's error, MuJoCo prints nothing and writes no MUJOCO_LOG.TXT into
    the working folder, and the handler that keeps its text goes with the instance."""
    probe = tmp_path / "probe.py"
    probe.write_text(_QUIET_PROBE)
    run = subprocess.run([sys.executable, str(probe), str(_path(rig_built, 2))],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "hook while running: True" in run.stdout
    assert "step failed: fmi2DoStep failed with status 3" in run.stdout
    assert "hook after free: False" in run.stdout
    assert "WARNING" not in run.stdout + run.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize("version", (2, 3))
def test_two_instances_of_one_library_are_independent_and_reset_repeats(rig_built, tmp_path,
                                                                       version):
    unzip = tmp_path / "x"
    with zipfile.ZipFile(_path(rig_built, version)) as zf:
        zf.extractall(unzip)
    u = _mixed_input(300)
    a = FMUPlant(_path(rig_built, version), seed=3, unzip_dir=unzip)
    b = FMUPlant(_path(rig_built, version), load_kg=2.5, seed=4, unzip_dir=unzip)
    try:
        alone = FMUPlant(_path(rig_built, version), seed=3)
        y_alone = [alone.step(x) for x in u]
        alone.close()
        y_a, y_b = [], []
        for x in u:
            y_a.append(a.step(x))
            y_b.append(b.step(-x))
        assert y_a == y_alone
        assert y_a != y_b
        a.reset()
        assert [a.step(x) for x in u] == y_a  # reset and initialise again: the same run
    finally:
        a.close()
        b.close()


# -- C driver: no Python in the process --------------------------------------------------------


def _driver(rig_built, tmp_path, version, *, debug=False) -> tuple[Path, Path]:
    root = tmp_path / f"x{version}"
    with zipfile.ZipFile(_path(rig_built, version)) as zf:
        zf.extractall(root)
    src, mj = root / "sources", mujoco_files()
    exe = tmp_path / f"rig_driver{version}"
    proc = subprocess.run([find_compiler(), "-std=c99", *(["-O1", "-g"] if debug else ["-O2"]),
                           "-Wall", "-Wextra", "-ffp-contract=off", f"-DDRIVER_FMI={version}",
                           str(fmu_source_dir() / "test" / "rig_driver.c"),
                           *[str(src / n) for n in RIG_SOURCES[version]], f"-I{src}",
                           f"-I{fmi_include_dir()}", f"-I{mj.include}", "-o", str(exe),
                           f"-L{mj.library.parent}", f"-l:{mj.library.name}",
                           f"-Wl,-rpath,{mj.library.parent}", "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    return exe, root / "resources"


def _parse(stdout: str) -> dict[str, float]:
    return {k: float(v) for k, v in (item.split("=") for item in stdout.split())}


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs /proc (Linux)")
def test_1e5_dosteps_keep_memory_flat(rig_built, tmp_path):
    exe, resources = _driver(rig_built, tmp_path, 2)
    # two instances x 50 000 doSteps = 10^5 doSteps (and 400 more around the reset)
    proc = subprocess.run([str(exe), str(resources), "50000", "1"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = _parse(proc.stdout)
    assert out["independent"] == 1 and out["repeat"] == 1 and math.isfinite(out["y_last"])
    assert out["rss_kb_last"] - out["rss_kb_first"] <= 256, out


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
@pytest.mark.parametrize("version", (2, 3))
def test_short_run_is_clean_under_valgrind(rig_built, tmp_path, version):
    exe, resources = _driver(rig_built, tmp_path, version, debug=True)
    proc = subprocess.run(["valgrind", "-q", "--error-exitcode=3", "--leak-check=full",
                           "--errors-for-leak-kinds=definite,indirect,possible",
                           "--show-leak-kinds=definite,indirect,possible", str(exe),
                           str(resources), "300", "1"], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert _parse(proc.stdout)["repeat"] == 1


def test_docs_name_every_run_variable():
    text = (Path(__file__).resolve().parent.parent / "docs" / "fmu.md").read_text()
    for v in rig_variables.RUN_VARIABLES:
        assert f"`{v['name']}`" in text, v["name"]


# -- co-simulation of two FMUs --------------------------------------------------------------------


@pytest.mark.parametrize("law,version", [("dfismc", 2), ("dsmc", 3)])
def test_two_fmus_cosimulated_equal_the_python_loop(rig_built, built, law, version):
    """``pamsim track --plant fmu:PATH --controller fmu:PATH`` (fmpy the master) against the
    Python loop with the Python law on pamsim.Plant, sensor noise off."""
    from controllers import PAPER_MODEL
    from pamsim.studies.track import TrackSpec, track

    plant = f"fmu:{_path(rig_built, version)}"
    controller = f"fmu:{built['paths'][law, version]}"
    base = TrackSpec("gait-2.5s", law, 2.5, cycles=2, sensor_noise=False, model=PAPER_MODEL)
    ref = track(base).record
    for spec in (dataclasses.replace(base, plant=plant, controller=controller),
                 dataclasses.replace(base, plant=plant)):
        rec = track(spec).record
        assert np.max(np.abs(rec["y_deg"] - ref["y_deg"])) <= TOL_DEG, spec.controller
        assert np.max(np.abs(rec["theta_deg"] - ref["theta_deg"])) <= TOL_DEG
        assert np.allclose(rec["f_a_n"], ref["f_a_n"], rtol=1e-9, atol=1e-9)


def test_track_command_takes_a_plant_fmu_and_the_noise_switch(rig_built, built, capsys):
    import json

    from pamsim.cli import main

    args = ["track", "--scenario", "sine-1.0hz", "--cycles", "1", "--warmup-cycles", "0",
            "--json", "--sensor-noise", "off"]
    assert main([*args, "--plant", f"fmu:{_path(rig_built, 2)}", "--controller",
                 f"fmu:{built['paths']['dfismc', 2]}"]) == 0
    fmus = json.loads(capsys.readouterr().out)
    assert main(args) == 0
    python = json.loads(capsys.readouterr().out)
    assert fmus["rmste_deg"] == pytest.approx(python["rmste_deg"], abs=1e-6)
    assert main(["track", "--scenario", "sine-1.0hz", "--plant", "fmu:/no/such.fmu"]) == 2


# -- what docs/fmu.md ships -----------------------------------------------------------------------

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_reference_csvs_are_what_the_fmus_give_now(rig_built, built):
    from pamsim.fmi.reference import reference_inputs, reference_outputs

    fmus = {"PAMRig": _path(rig_built, 2), "DFISMC": built["paths"]["dfismc", 2],
            "DSMC": built["paths"]["dsmc", 2]}
    for model, path in fmus.items():
        for suffix, table in (("in", reference_inputs(model)),
                              ("ref", reference_outputs(path, model))):
            committed = np.genfromtxt(DOCS / "fmu" / f"{model}_{suffix}.csv", delimiter=",",
                                      names=True)
            assert committed.dtype.names == table.dtype.names, (model, suffix)
            for name in table.dtype.names:
                assert np.allclose(committed[name], table[name], rtol=1e-10, atol=1e-10), \
                    f"docs/fmu/{model}_{suffix}.csv is stale ({name}): run pamsim fmu reference"
    assert np.ptp(committed["dP"]) > 0.1


def test_the_30_line_master_of_the_docs_couples_the_two_fmus(rig_built, built, tmp_path):
    import sys

    from controllers import PAPER_MODEL
    from pamsim.studies.track import track

    text = (DOCS / "fmu.md").read_text()
    code = text.split("### A master in 30 lines", 1)[1].split("```python\n", 1)[1]
    code = code.split("```", 1)[0]
    assert len(code.splitlines()) <= 40
    (tmp_path / "master.py").write_text(code)
    out = subprocess.run([sys.executable, str(tmp_path / "master.py"), str(_path(rig_built, 2)),
                          str(built["paths"]["dfismc", 2])], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    rec = track("sine-0.5hz", model=PAPER_MODEL, cycles=5, warmup_cycles=0,
                sensor_noise=False).record
    want = float(np.sqrt(np.mean((rec["ref_deg"] - rec["y_deg"]) ** 2)))
    got = float(out.strip().split("=")[1])
    assert got == pytest.approx(want, abs=1e-6)
    assert f"rmse_deg={want:.9f}" in text


def test_impedance_study_runs_through_the_two_fmus(rig_built, built, tmp_path):
    from pamsim.studies.impedance import CASES, STEP_TORQUE_NM, impedance_study, plot_impedance

    study = impedance_study(_path(rig_built, 2), built["paths"]["dfismc", 2], cycles=2)
    recs = study["records"]
    assert set(recs) == set(CASES)
    w = recs["step"].meta["warmup_steps"]
    assert np.array_equal(recs["free"]["y_deg"][:w + 800], recs["step"]["y_deg"][:w + 800])
    assert recs["step"]["tau_ext_nm"][-1] == STEP_TORQUE_NM
    assert np.mean(recs["spring"]["tau_ext_nm"][w:] < 0) > 0.8  # resists the (positive) gait
    doc = study["document"]
    assert doc["spring"]["rmste_deg"] > doc["free"]["rmste_deg"]
    assert plot_impedance(study, tmp_path / "imp.png").stat().st_size > 10_000
