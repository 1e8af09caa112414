"""The controller FMUs (pamsim.fmi): build, validation, equality with the Python laws."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from controllers import (
    DEFAULT_VARIANT,
    DFISMC,
    DSMC,
    PAPER_MODEL,
    TABLE3,
    VARIANTS,
    MeasurementError,
    ParameterError,
)
from pamsim.fmi.build import exported_functions, find_compiler, fmi_include_dir
from pamsim.fmi.description import CONTROLLERS, FMI_VERSIONS, SOURCES, variable_table
from pamsim.laws import make_controller
from pamsim.loop import SimIO, run_loop
from pamsim.plant import LinearPlant, Plant
from pamsim.pressure import P0_MPA, P_MAX_MPA
from pamsim.resources import fmu_source_dir
from pamsim.trajectories import scenario

pytestmark = pytest.mark.fmu

NAMES = {"dfismc": "DFISMC", "dsmc": "DSMC"}
PY = {"dfismc": DFISMC, "dsmc": DSMC}
TS = PAPER_MODEL.ts


def _path(built, controller="dfismc", version=2) -> Path:
    return built["paths"][controller, version]


def _extract(path: Path, dest: Path) -> Path:
    with zipfile.ZipFile(path) as zf:
        zf.extractall(dest)
    return dest


# -- raw fmpy access for the low-level checks ----------------------------------------------


class Raw:
    """One FMU instance through fmpy's low-level classes, with the log messages kept."""

    def __init__(self, path: Path, unzip: Path | None = None, name: str = "raw") -> None:
        import fmpy

        self.md = fmpy.read_model_description(str(path))
        self.version = int(self.md.fmiVersion[0])
        self.unzip = str(unzip) if unzip else fmpy.extract(str(path))
        self.own_dir = unzip is None
        self.messages: list[str] = []
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        ident = self.md.coSimulation.modelIdentifier
        if self.version == 2:
            from fmpy import calloc, free
            from fmpy.fmi2 import (
                FMU2Slave,
                fmi2CallbackAllocateMemoryTYPE,
                fmi2CallbackFreeMemoryTYPE,
                fmi2CallbackFunctions,
                fmi2CallbackLoggerTYPE,
            )

            cb = fmi2CallbackFunctions()  # no fmpy logger proxy: its pointer is process-wide
            cb.logger = fmi2CallbackLoggerTYPE(
                lambda env, inst, status, cat, msg: self.messages.append(msg.decode()))
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.cb = cb
            self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                                 modelIdentifier=ident, instanceName=name)
            self.fmu.instantiate(callbacks=cb)
        else:
            from fmpy.fmi3 import FMU3Slave

            self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                                 modelIdentifier=ident, instanceName=name)
            self.fmu.instantiate(
                logMessage=lambda env, status, cat, msg: self.messages.append(msg.decode()))

    def enter(self):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)

    def set(self, **values):
        for name, value in values.items():
            t, ref = self.types[name], [self.vr[name]]
            if t in ("Real", "Float64"):
                (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(ref, [value])
            elif t == "Enumeration":
                (self.fmu.setInteger if self.version == 2 else self.fmu.setInt64)(ref, [value])
            elif t == "Boolean":
                self.fmu.setBoolean(ref, [value])
            else:
                (self.fmu.setInteger if self.version == 2 else self.fmu.setInt32)(ref, [value])

    def get(self, *names):
        refs = [self.vr[n] for n in names]
        return (self.fmu.getReal if self.version == 2 else self.fmu.getFloat64)(refs)

    def step(self, t, h=TS):
        return self.fmu.doStep(t, h)

    def free(self):
        self.fmu.freeInstance()
        if self.own_dir:
            shutil.rmtree(self.unzip, ignore_errors=True)


def _fails(fn, *args) -> int:
    """Run an FMI call that must fail; return its status."""
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException) as info:
        fn(*args)
    return int(re.search(r"status (\d)", str(info.value)).group(1))


# -- build -----------------------------------------------------------------------------------


def test_build_is_warning_free_with_wall_wextra(built):
    assert len(built["log"]) >= 4
    for entry in built["log"]:
        assert "-Wall" in entry["cmd"] and "-Wextra" in entry["cmd"]
        assert entry["returncode"] == 0
        assert entry["stderr"] == "", entry["stderr"]


@pytest.mark.parametrize("version", FMI_VERSIONS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_fmu_layout_and_exports(built, tmp_path, controller, version):
    import ctypes

    path = _path(built, controller, version)
    assert path.name == f"{NAMES[controller]}.fmu"
    root = _extract(path, tmp_path)
    plat = "linux64" if version == 2 else "x86_64-linux"
    lib = root / "binaries" / plat / f"{NAMES[controller]}.so"
    assert lib.is_file()
    for name in (*SOURCES[version], "pamctl.h", "instance.h", "config.h"):
        assert (root / "sources" / name).is_file(), name
    assert (root / "sources" / "buildDescription.xml").is_file() == (version == 3)
    dll = ctypes.CDLL(str(lib))
    functions = exported_functions(version)
    assert len(functions) > 30
    assert all(hasattr(dll, f) for f in functions)
    if shutil.which("nm"):
        names = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True,
                               text=True, check=True).stdout
        assert "pamctl_step" not in names  # the core stays hidden
    if version == 3:
        from fmpy.model_description import read_build_description

        (config,) = read_build_description(str(path))
        assert config.modelIdentifier == NAMES[controller]
        for f in config.sourceFileSets[0].sourceFiles:
            assert (root / "sources" / f).is_file()


def test_sources_rebuild_from_the_fmu_alone(built, tmp_path):
    """The sources/ folder compiles on its own with the FMI headers, warning-free."""
    root = _extract(_path(built, "dsmc", 3), tmp_path)
    src = root / "sources"
    proc = subprocess.run([find_compiler(), "-std=c99", "-Wall", "-Wextra", "-shared", "-fPIC",
                           f"-I{src}", f"-I{fmi_include_dir()}",
                           *[str(src / name) for name in SOURCES[3]], "-o",
                           str(tmp_path / "x.so"), "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
@pytest.mark.parametrize("controller,version", [("dfismc", 2), ("dsmc", 3)])
def test_fmpy_compiles_the_source_fmu_into_the_same_controller(built, tmp_path, controller,
                                                                version):
    """A source FMU: a copy without binaries/, compiled by fmpy (CMake, from
    <SourceFiles> in FMI 2, sources/buildDescription.xml in FMI 3) in a fresh folder,
    gives the shipped binary's outputs."""
    from fmpy import simulate_fmu
    from fmpy.build import build_platform_binary

    shipped = _path(built, controller, version)
    root = _extract(shipped, tmp_path / "unzipped")
    shutil.rmtree(root / "binaries")
    (tmp_path / "cmake-build").mkdir()
    build_platform_binary(root, tmp_path / "cmake-build")
    plat = "linux64" if version == 2 else "x86_64-linux"
    assert (root / "binaries" / plat / f"{NAMES[controller]}.so").is_file()
    t = np.arange(201) * TS
    table = np.array(list(zip(t, np.sin(3 * t), np.full_like(t, 2.0), strict=True)),
                     dtype=[("time", np.float64), ("y", np.float64), ("r_ahead", np.float64)])
    outputs = ["dP", "S", "p_hat", "e"]
    rebuilt = simulate_fmu(str(root), stop_time=1.0, input=table, output=outputs)
    original = simulate_fmu(str(shipped), stop_time=1.0, input=table, output=outputs)
    assert np.ptp(original["dP"]) > 0.01
    for name in outputs:
        assert np.max(np.abs(rebuilt[name] - original[name])) <= 1e-12, name


def test_cli_builds_one_controller(built, tmp_path):
    """(``built`` only for its skip without a compiler.)"""
    from pamsim.cli import main

    assert main(["fmu", "build", "--out", str(tmp_path), "--fmi", "3", "--controller",
                 "dsmc"]) == 0
    assert (tmp_path / "DSMC.fmu").is_file()
    assert not (tmp_path / "DFISMC.fmu").exists()


# -- model description -------------------------------------------------------------------


@pytest.mark.parametrize("version", FMI_VERSIONS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_validate_fmu_reports_no_problems(built, controller, version):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(_path(built, controller, version))) == []


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_model_description_follows_the_table(built, version):
    import fmpy

    table = variable_table()
    for controller in CONTROLLERS:
        md = fmpy.read_model_description(str(_path(built, controller, version)))
        got = {v.name: v for v in md.modelVariables}
        want = [v for v in table.VARIABLES if controller in v["laws"]]
        assert list(got) == [v["name"] for v in want]
        for v in want:
            assert got[v["name"]].valueReference == v["vr"]
            assert got[v["name"]].causality == v["causality"]
            if v["type"] == "bool":
                assert got[v["name"]].start == ("true" if v["start"] else "false")
            elif v["start"] is not None:
                assert float(got[v["name"]].start) == pytest.approx(v["start"], abs=0)
        assert float(md.defaultExperiment.stepSize) == PAPER_MODEL.ts
        assert md.coSimulation.canHandleVariableCommunicationStepSize is True
    md = fmpy.read_model_description(str(_path(built, "dfismc", version)))
    starts = {v.name: v.start for v in md.modelVariables}
    assert float(starts["alpha"]) == TABLE3["alpha"] and float(starts["K_I"]) == TABLE3["k_i"]
    assert int(starts["d"]) == PAPER_MODEL.d and float(starts["P0"]) == P0_MPA
    assert "lambda" not in starts
    with open(fmu_source_dir() / "pamctl.h") as f:  # the enum values of the table are the C ones
        header = f.read()
    assert ("PAMCTL_VARIANT_DELAY = 0, PAMCTL_VARIANT_PAPER = 1, PAMCTL_VARIANT_REPETITIVE = 2"
            in header)
    assert [item[0] for item in table.ENUMERATIONS["Variant"]] == list(VARIANTS)
    assert int(starts["variant"]) == VARIANTS.index(DEFAULT_VARIANT)
    assert float(starts["period"]) == 0.0 and float(starts["beta"]) == -1.0


# -- equality with the Python laws ---------------------------------------------------------


def _compare(rec_py, rec_fmu):
    for col in ("u_mpa", "e_k_deg", "s_k_deg", "p_hat_deg", "y_deg"):
        diff = np.max(np.abs(rec_py[col] - rec_fmu[col]))
        assert diff <= 1e-9, (col, diff)
    assert np.all(np.isfinite(rec_fmu["u_mpa"]))


@pytest.mark.parametrize("version", FMI_VERSIONS)
@pytest.mark.parametrize("controller,kw", [
    ("dfismc", {}),
    ("dsmc", {}),
    ("dfismc", {"period_s": 2.0}),
    ("dsmc", {"period_s": 2.0, "learn": 0.8, "beta": 0.9, "reach": 0.9}),
    ("dfismc", {"period_s": 1.9975, "predictor": "hold"}),  # a period of 399.5 samples
    ("dfismc", {"variant": "delay"}),
    ("dsmc", {"variant": "delay", "beta": 0.8}),
    ("dfismc", {"variant": "paper"}),
    ("dsmc", {"variant": "paper", "lam": 0.2}),
    ("dsmc", {"variant": "delay", "disturbance_observer": False}),  # the paper's DSMC column
    ("dfismc", {"variant": "paper", "disturbance_observer": False}),
    ("dfismc", {"variant": "delay", "alpha": 0.5, "k_i": 0.05, "memory_s": 0.5,
                "predictor": "hold", "reach": 0.5}),
])
def test_u_equals_python_on_linear_plant(built, controller, version, kw):
    from pamsim.fmi.controller import FMUController

    traj = scenario("sine-0.5hz")
    n = traj.steps(TS)  # ten cycles
    recs = []
    fmu_ctl = FMUController(_path(built, controller, version), PAPER_MODEL, **kw)
    try:
        for ctl in (PY[controller](PAPER_MODEL, **kw), fmu_ctl):
            plant = LinearPlant(PAPER_MODEL, gain=0.8, d=24, noise_deg=0.05, seed=3)
            recs.append(run_loop(ctl, SimIO(plant), traj, n))
        assert fmu_ctl.preview == PY[controller](PAPER_MODEL, **kw).preview
    finally:
        fmu_ctl.close()
    assert len(recs[1]) == n == 4000
    _compare(*recs)


@pytest.mark.parametrize("controller,version", [("dfismc", 2), ("dsmc", 3)])
def test_u_equals_python_with_another_design_model(built, controller, version):
    """Every model parameter reaches the FMU: another d, ts and coefficients."""
    from pamsim.fmi.controller import FMUController

    model = PAPER_MODEL.replace(a1=-1.8, a2=0.82, b1=0.09, b2=0.085, d=3, ts=0.01)
    traj = scenario("gait-2.5s")
    kw = {"memory_s": 0.5} if controller == "dfismc" else {"k_sw": 0.01}
    kw["period_s"] = traj.period_s
    recs = []
    with FMUController(_path(built, controller, version), model, **kw) as fmu_ctl:
        assert fmu_ctl.preview == 4 and fmu_ctl.ts == 0.01
        for ctl in (PY[controller](model, **kw), fmu_ctl):
            plant = LinearPlant(model, gain=1.2, noise_deg=0.05, seed=11)
            recs.append(run_loop(ctl, SimIO(plant), traj, traj.steps(model.ts, 2)))
    _compare(*recs)


MUJOCO_CASES = [("dfismc", 2, "sine-0.5hz", 0.0), ("dsmc", 3, "sine-0.5hz", 0.0),
                ("dfismc", 3, "gait-2.5s", 2.5), ("dsmc", 2, "sine-1.0hz", 2.5)]


@pytest.mark.parametrize("controller,version,sid,load", MUJOCO_CASES)
def test_u_equals_python_on_mujoco_plant(built, controller, version, sid, load):
    """The default law with its memory, over a whole scenario (warm-up and ten cycles)."""
    from pamsim.fmi.controller import FMUController

    traj = scenario(sid)
    n = traj.steps(TS, 11)
    recs = []
    kw = {"period_s": traj.period_s}
    with FMUController(_path(built, controller, version), PAPER_MODEL, **kw) as fmu_ctl:
        for ctl in (PY[controller](PAPER_MODEL, **kw), fmu_ctl):
            recs.append(run_loop(ctl, SimIO(Plant(load_kg=load, seed=5)), traj, n))
    diff = np.max(np.abs(recs[0]["u_mpa"] - recs[1]["u_mpa"]))
    print(f"\n{controller} FMI {version} {sid} {load:g} kg: max |u_py - u_fmu| = {diff:.3g} MPa")
    _compare(*recs)


def test_track_command_builds_an_fmu_controller(built):
    """``pamsim track --controller fmu:PATH`` goes through make_controller."""
    from pamsim.fmi.controller import FMUController

    for controller in CONTROLLERS:
        ctl = make_controller(f"fmu:{_path(built, controller, 2)}", PAPER_MODEL)
        try:
            assert isinstance(ctl, FMUController)
            assert ctl.name == NAMES[controller] and ctl.preview == PAPER_MODEL.d + 1
        finally:
            ctl.close()


def test_simulate_fmu_standalone_with_an_input_table(built):
    """fmpy.simulate_fmu drives the FMU from a table; its dP is the Python law's u."""
    from fmpy import simulate_fmu

    n = 400
    k = np.arange(n + 1)
    t = k * TS
    y = 5.0 * np.sin(2 * math.pi * 0.5 * t) + 0.3 * np.cos(7.0 * t)
    ctl = DFISMC(PAPER_MODEL)
    r = 20.0 * np.sin(2 * math.pi * 0.5 * (k + ctl.preview) * TS)
    table = np.array(list(zip(t, y, r, strict=True)),
                     dtype=[("time", np.float64), ("y", np.float64), ("r_ahead", np.float64)])
    res = simulate_fmu(str(_path(built, "dfismc", 2)), stop_time=n * TS, input=table,
                       output=["dP", "P_A", "P_P", "S", "p_hat", "e"])
    assert res.size == n + 1
    u_py = np.array(ctl.run(y[:n], r[:n]))
    # the output after the step from t_k is u_k
    assert np.max(np.abs(res["dP"][1:] - u_py)) <= 1e-9
    assert res["dP"][0] == 0.0 and res["P_A"][0] == P0_MPA
    np.testing.assert_allclose(res["P_A"], np.clip(P0_MPA - res["dP"], 0, P_MAX_MPA), atol=0)
    np.testing.assert_allclose(res["P_P"], np.clip(P0_MPA + res["dP"], 0, P_MAX_MPA), atol=0)
    res3 = simulate_fmu(str(_path(built, "dfismc", 3)), stop_time=n * TS, input=table,
                        output=["dP"])
    assert np.max(np.abs(res3["dP"][1:] - u_py)) <= 1e-9


# -- robustness ------------------------------------------------------------------------------

INVALID = [
    ("dfismc", {"alpha": 1.5}, "alpha"),
    ("dfismc", {"alpha": 0.0}, "alpha"),
    ("dfismc", {"ts": 0.0}, "ts"),
    ("dfismc", {"ts": -0.005}, "ts"),
    ("dsmc", {"b1": 0.05, "b2": -0.05}, "b1 + b2"),
    ("dfismc", {"memory": 0.001}, "memory"),
    ("dsmc", {"lambda": -1.0}, "lambda"),
    ("dfismc", {"u_min": 0.5, "u_max": 0.5}, "u_min"),
    ("dfismc", {"P0": 1.0}, "P0"),
    ("dfismc", {"period": -2.0}, "period"),
    ("dsmc", {"period": 0.01}, "period must be 3 to 20000 samples"),
    ("dfismc", {"period": 101.0}, "period must be 3 to 20000 samples"),
    ("dfismc", {"learn": 1.5}, "learn"),
    ("dsmc", {"learn": -0.1}, "learn"),
    ("dsmc", {"beta": 1.0}, "beta"),
    ("dfismc", {"disturbance_observer": False}, "repetitive variant's memory"),
]


@pytest.mark.parametrize("version", FMI_VERSIONS)
@pytest.mark.parametrize("controller,values,word", INVALID)
def test_invalid_parameter_is_an_error_with_a_message(built, controller, version, values,
                                                      word):
    raw = Raw(_path(built, controller, version))
    try:
        raw.enter()
        raw.set(**values)
        status = _fails(raw.fmu.exitInitializationMode)
        assert status == 3  # fmi2Error / fmi3Error
        assert any(word in m for m in raw.messages), raw.messages
        # still alive: fix the value and go on
        starts = {v.name: v.start == "true" if v.type == "Boolean" else float(v.start)
                  for v in raw.md.modelVariables if v.start is not None}
        raw.set(**{name: starts[name] for name in values})
        raw.fmu.exitInitializationMode()
        raw.set(y=0.0, r_ahead=1.0)
        raw.step(0.0)
        assert all(math.isfinite(v) for v in raw.get("dP", "S", "e"))
    finally:
        raw.free()


def test_invalid_parameter_through_fmucontroller(built):
    from pamsim.fmi.controller import FMUController

    with pytest.raises(ParameterError, match=r"alpha must be in \(0, 1\], got 1\.5"):
        FMUController(_path(built, "dfismc", 2), PAPER_MODEL, alpha=1.5)
    with pytest.raises(ParameterError, match="memory must be at least one sample"):
        FMUController(_path(built, "dfismc", 3), PAPER_MODEL, memory_s=0.001)
    with pytest.raises(ParameterError, match="DSMC.fmu has no parameter 'alpha'"):
        FMUController(_path(built, "dsmc", 2), PAPER_MODEL, alpha=0.5)
    with pytest.raises(ParameterError, match=r"reach must be in \[0, 1\), got -0.5"):
        FMUController(_path(built, "dfismc", 2), PAPER_MODEL, reach=-0.5)
    with pytest.raises(ParameterError, match="variant must be one of"):
        FMUController(_path(built, "dsmc", 2), PAPER_MODEL, variant="literal")
    with pytest.raises(ParameterError, match=r"beta must be in \[0, 1\), got -0.5"):
        FMUController(_path(built, "dsmc", 3), PAPER_MODEL, beta=-0.5)
    with pytest.raises(ParameterError, match=r"period_s must be > 0"):
        FMUController(_path(built, "dfismc", 2), PAPER_MODEL, period_s=0.0)
    with pytest.raises(ParameterError, match="learn must be in"):
        FMUController(_path(built, "dfismc", 3), PAPER_MODEL, period_s=2.0, learn=2.0)
    with pytest.raises(ParameterError, match="period must be 3 to 20000 samples"):
        FMUController(_path(built, "dsmc", 2), PAPER_MODEL, period_s=0.005)


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_nan_input_is_an_error_and_outputs_stay_finite(built, version):
    raw = Raw(_path(built, "dfismc", version))
    try:
        raw.enter()
        raw.set(period=2.0)  # with the disturbance memory
        raw.fmu.exitInitializationMode()
        raw.set(y=0.0, r_ahead=1.0)
        raw.step(0.0)
        before = raw.get("dP", "P_A", "P_P", "S", "p_hat", "e")
        setter = raw.fmu.setReal if version == 2 else raw.fmu.setFloat64
        assert _fails(setter, [raw.vr["y"]], [math.nan]) == 3
        assert any("y must be finite" in m for m in raw.messages)
        assert _fails(setter, [raw.vr["r_ahead"]], [math.inf]) == 3
        raw.step(TS)  # the last finite inputs are kept
        after = raw.get("dP", "P_A", "P_P", "S", "p_hat", "e")
        assert all(math.isfinite(v) for v in before + after)
        # an input so large that the law overflows: error, outputs and state unchanged
        raw.set(y=1e308, r_ahead=-1e308)
        assert _fails(raw.step, 2 * TS) == 3
        assert raw.get("dP", "P_A", "P_P", "S", "p_hat", "e") == after
    finally:
        raw.free()


@pytest.mark.parametrize("controller,version", [("dfismc", 2), ("dsmc", 3)])
def test_an_overflowing_step_leaves_the_memory_as_it_was(built, controller, version):
    """The step that overflows is undone whole, the disturbance memory with it: the run
    goes on exactly as the same run without that step (a period of 10 samples writes a
    memory cell every few steps)."""
    outs = []
    for overflow in (False, True):
        raw = Raw(_path(built, controller, version), name=f"run{overflow}")
        try:
            raw.enter()
            raw.set(period=0.05, learn=1.0)
            raw.fmu.exitInitializationMode()
            got = []
            for k in range(60):
                if overflow and k in (17, 31):
                    raw.set(y=1e308, r_ahead=-1e308)
                    assert _fails(raw.step, k * TS) == 3
                raw.set(y=3.0 * math.sin(0.2 * k), r_ahead=5.0 * math.sin(0.2 * (k + 23)))
                raw.step(k * TS)
                got.append(raw.get("dP", "S", "p_hat", "e", "y_pred"))
            outs.append(got)
        finally:
            raw.free()
    assert outs[0] == outs[1]


@pytest.mark.parametrize("version", FMI_VERSIONS)
@pytest.mark.parametrize("kw", [{}, {"period_s": 0.5}, {"variant": "delay"}])
def test_nan_through_fmucontroller_matches_python(built, version, kw):
    """The FMU refuses a NaN and keeps its state, like DFISMC.step raising MeasurementError."""
    from pamsim.fmi.controller import FMUController

    ys = [0.0, 0.5, math.nan, 1.0, 1.5, 2.0] + [math.sin(0.1 * k) for k in range(300)]
    outs = []
    with FMUController(_path(built, "dfismc", version), PAPER_MODEL, **kw) as fmu_ctl:
        for ctl in (DFISMC(PAPER_MODEL, **kw), fmu_ctl):
            u = []
            for y in ys:
                try:
                    u.append(ctl.step(y, 3.0))
                except MeasurementError:
                    u.append(None)
            outs.append(u)
    assert outs[1][2] is None and outs[0][2] is None
    assert all((a is None) == (b is None) for a, b in zip(*outs, strict=True))
    assert max(abs(a - b) for a, b in zip(*outs, strict=True) if a is not None) <= 1e-9


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_wrong_step_size_or_time_is_an_error(built, version):
    raw = Raw(_path(built, "dsmc", version))
    try:
        raw.enter()
        raw.fmu.exitInitializationMode()
        assert _fails(raw.step, 0.0, -TS) == 3
        assert any("communicationStepSize must be >= 0 s and finite, got -0.005" in m
                   for m in raw.messages), raw.messages
        assert _fails(raw.step, 0.0, math.nan) == 3
        raw.step(0.0)
        assert _fails(raw.step, 2 * TS) == 3  # a skipped step
        assert any("currentCommunicationPoint must be where the previous step ended, 0.005"
                   in m for m in raw.messages), raw.messages
        raw.step(TS * (1 + 1e-12), TS * (1 - 1e-12))  # rounding of the master's grid is fine
        assert raw.get("time") == [2 * TS]  # start + n ts from the counter
    finally:
        raw.free()


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_reset_then_initialise_again_gives_the_same_run(built, version):
    from pamsim.fmi.controller import FMUController

    traj = scenario("sine-1.0hz")
    runs = []
    with FMUController(_path(built, "dfismc", version), PAPER_MODEL, alpha=0.6) as ctl:
        for _ in range(2):
            plant = LinearPlant(PAPER_MODEL, noise_deg=0.1, seed=7)
            runs.append(run_loop(ctl, SimIO(plant), traj, 600)["u_mpa"])
            ctl.reset()
        assert ctl.last is None
    assert np.array_equal(runs[0], runs[1])
    assert np.ptp(runs[0]) > 0.1


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_two_instances_of_one_library_are_independent(built, tmp_path, version):
    path = _path(built, "dfismc", version)
    unzip = _extract(path, tmp_path)
    a, b = Raw(path, unzip, "a"), Raw(path, unzip, "b")
    try:
        for raw, alpha in ((a, 0.5), (b, TABLE3["alpha"])):
            raw.enter()
            raw.set(alpha=alpha)
            raw.fmu.exitInitializationMode()
        py_a, py_b = DFISMC(PAPER_MODEL, alpha=0.5), DFISMC(PAPER_MODEL)
        for k in range(300):
            ya, yb = math.sin(0.05 * k), 2.0 * math.cos(0.03 * k)
            a.set(y=ya, r_ahead=1.0)
            b.set(y=yb, r_ahead=-1.0)
            a.step(k * TS)
            b.step(k * TS)
            assert a.get("dP")[0] == pytest.approx(py_a.step(ya, 1.0), abs=1e-12)
            assert b.get("dP")[0] == pytest.approx(py_b.step(yb, -1.0), abs=1e-12)
    finally:
        a.free()
        b.free()


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_wrong_token_or_interface_refused(built, version):
    import fmpy

    path = _path(built, "dfismc", version)
    md = fmpy.read_model_description(str(path))
    unzip = fmpy.extract(str(path))
    try:
        if version == 2:
            from fmpy.fmi2 import FMU2Slave

            fmu = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzip,
                            modelIdentifier="DFISMC")
        else:
            from fmpy.fmi3 import FMU3Slave

            fmu = FMU3Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzip,
                            modelIdentifier="DFISMC")
        with pytest.raises(Exception, match="[Ff]ailed to instantiate"):
            fmu.instantiate()
        fmu.freeLibrary()
        assert md.guid.startswith("{")
    finally:
        shutil.rmtree(unzip, ignore_errors=True)


# -- C drivers: a million doSteps, valgrind ---------------------------------------------------


def _driver(built, tmp_path, controller, version, *, debug=False) -> Path:
    root = _extract(_path(built, controller, version), tmp_path / f"x{version}{controller}")
    src = root / "sources"
    exe = tmp_path / f"driver{version}{controller}"
    flags = ["-O1", "-g"] if debug else ["-O2"]
    proc = subprocess.run([find_compiler(), "-std=c99", *flags, "-Wall", "-Wextra",
                           "-ffp-contract=off", f"-DDRIVER_FMI={version}",
                           str(fmu_source_dir() / "test" / "driver.c"),
                           *[str(src / name) for name in SOURCES[version]], f"-I{src}",
                           f"-I{fmi_include_dir()}", "-o", str(exe), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    return exe


def _parse(stdout: str) -> dict[str, float]:
    return {k: float(v) for k, v in (item.split("=") for item in stdout.split())}


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs /proc (Linux)")
@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_a_million_dosteps_keep_memory_flat(built, tmp_path, version):
    exe = _driver(built, tmp_path, "dfismc", version)
    # FMI 2: two instances x 250 000 steps x 2 cycles (instantiate ... free twice) = 10^6
    # doSteps; FMI 3 shares instance.c and the core, a fifth of that suffices there
    steps = "250000" if version == 2 else "50000"
    proc = subprocess.run([str(exe), steps, "2"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    out = _parse(proc.stdout)
    assert out["equal"] == 1 and math.isfinite(out["u_last"])
    assert out["rss_kb_first"] > 0
    # page-granular noise of the allocator is a few tens of kB; a leak of one byte per
    # doStep would add about 1000 kB
    assert out["rss_kb_last"] - out["rss_kb_first"] <= 256, out


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_short_cosimulation_is_clean_under_valgrind(built, tmp_path, version):
    exe = _driver(built, tmp_path, "dsmc" if version == 3 else "dfismc", version, debug=True)
    proc = subprocess.run(["valgrind", "-q", "--error-exitcode=3", "--leak-check=full",
                           "--errors-for-leak-kinds=definite,indirect,possible",
                           "--show-leak-kinds=definite,indirect,possible", str(exe), "1000",
                           "2"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "ERROR SUMMARY" not in proc.stderr or "0 errors" in proc.stderr
    assert _parse(proc.stdout)["equal"] == 1


def test_docs_name_every_variable():
    text = (Path(__file__).resolve().parent.parent / "docs" / "fmu.md").read_text()
    for v in variable_table().VARIABLES:
        assert f"`{v['name']}`" in text, v["name"]


def test_bench_core_runs_the_default_law(tmp_path):
    """benchmarks/bench_fmu.py times the FMU's own parameters: its executable, built
    with DFISMC.fmu's config.h, ends where the Python default law ends on its loop."""
    from pamsim.benchmarks.bench_fmu import build_core, run_core

    steps = 600  # past the dead time, the memory's first period and the saturation
    fields = run_core(build_core(tmp_path), steps, 1, period=2.0)
    assert fields["n"] == 200
    ctl = DFISMC(PAPER_MODEL, period_s=2.0)
    y = u = 0.0
    for k in range(steps):
        u = ctl.step(y, 20.0 * math.sin(2.0 * math.pi * 0.5 * k * PAPER_MODEL.ts))
        y = 0.95 * y + 0.05 * 30.0 * u
    assert abs(u) > 1e-3
    assert fields["u"] == pytest.approx(u, abs=2e-6)  # printed with six decimals
