"""The paper's loop without a script: Reference.fmu, PAMLoop.ssp and PAMLoop.fmu.

Reference.fmu must give pamsim.trajectories' samples; FMPy's SSP runner must run
PAMLoop.ssp (FMI 2) and FMPy's container PAMLoop.fmu, and their angles must equal
pamsim's own loop with the same exchange (:func:`pamsim.fmi.exchange.cosimulate`).
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from controllers import DFISMC, PAPER_MODEL
from pamsim.fmi.exchange import cosimulate, remedy_model
from pamsim.trajectories import SCENARIOS, gait, scenario, sine

pytestmark = pytest.mark.fmu

TS = PAPER_MODEL.ts
HOST = ("linux64",)
SIDS = list(SCENARIOS)


@pytest.fixture(scope="module")
def system(tmp_path_factory, built, rig_built):
    """Reference.fmu (FMI 2 and 3) and PAMLoop.ssp / PAMLoop.fmu of the FMI 2 FMUs."""
    from pamsim.fmi.container import write_container
    from pamsim.fmi.ref_build import build_reference_fmu
    from pamsim.fmi.system import write_ssp

    out = tmp_path_factory.mktemp("system")
    ref = {v: build_reference_fmu(out / f"fmi{v}", v, platforms=HOST) for v in (2, 3)}
    fmus = {"Reference": ref[2], "DFISMC": built["paths"]["dfismc", 2],
            "PAMRig": rig_built["paths"][2]}
    kw = {"scenario_id": "sine-1.0hz", "load_kg": 2.5}
    return {"reference": ref, "fmus": fmus, "ssp": write_ssp(out, fmus, **kw),
            "container": write_container(out, fmus, exchange="jacobi", **kw)}


# -- Reference.fmu ---------------------------------------------------------------------------


@pytest.mark.parametrize("version", (2, 3))
def test_reference_fmu_validates_and_has_the_six_scenarios(system, version):
    import fmpy
    from fmpy.validation import validate_fmu

    path = system["reference"][version]
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    scen = {v.name: v for v in md.modelVariables}["scenario"]
    assert [item.name for item in scen.declaredType.items] == SIDS
    assert md.coSimulation.canHandleVariableCommunicationStepSize is True
    assert not [v for v in md.modelVariables if v.causality == "input"]


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("values,trajectory,preview", [
    *[({"scenario": i}, scenario(sid), 23) for i, sid in enumerate(SIDS)],
    ({"scenario": 1, "amplitude": 12.5, "frequency": 0.3, "preview": 5}, sine(0.3, 12.5), 5),
    ({"scenario": 4, "amplitude": 40.0, "gait_period": 3.1, "preview": 0}, gait(3.1, 40.0), 0),
])
def test_reference_fmu_gives_the_trajectories(system, version, values, trajectory, preview):
    """r and r_ahead at every sample equal Trajectory.samples to 1e-12 deg."""
    from fmpy import simulate_fmu

    res = simulate_fmu(str(system["reference"][version]), stop_time=6.0, output_interval=TS,
                       start_values=values)
    n = res.size
    want = trajectory.samples(TS, n, preview)
    assert np.max(np.abs(res["r"] - want[:n])) <= 1e-12
    assert np.max(np.abs(res["r_ahead"] - want[preview:preview + n])) <= 1e-12
    assert np.ptp(res["r"]) > 10.0


def test_the_knee_table_reaches_the_c_from_its_csv():
    """config.h holds the Fourier fit of pamsim/data/kneeflex_schwartz2008.csv, digit for
    digit, and the gait's peak it is scaled by."""
    from pamsim.fmi.description import c_number
    from pamsim.fmi.ref_build import reference_config_header
    from pamsim.trajectories import knee_fourier, knee_peak_deg

    header = reference_config_header()
    knee = ", ".join(c_number(float(c)) for c in knee_fourier())
    assert f"PAMREF_KNEE[{knee_fourier().size}] = {{{knee}}};" in header
    assert f"PAMREF_KNEE_PEAK = {c_number(knee_peak_deg())};" in header


@pytest.mark.parametrize("values,word", [({"frequency": 0.0}, "frequency must be > 0 Hz"),
                                         ({"gait_period": 0.0}, "gait_period must be > 0 s"),
                                         ({"ts": -1.0}, "ts must be > 0 s")])
def test_reference_fmu_refuses_bad_parameters(system, values, word):
    from pamsim.errors import ConfigError
    from pamsim.fmi.slave import Slave

    slave = Slave(system["reference"][3], ("Reference",), "Reference.fmu")
    try:
        with pytest.raises(ConfigError, match=word):
            slave.initialize(values, error=ConfigError)
    finally:
        slave.close()


# -- PAMLoop.ssp --------------------------------------------------------------------------------


def test_the_ssp_holds_the_three_fmus_and_a_set_per_scenario_load_and_exchange(system):
    from fmpy.ssp.ssd import read_ssd, read_ssv

    ssp = system["ssp"]
    ssd = read_ssd(str(ssp))  # validated against SSP 1.0's schema
    assert [e.name for e in ssd.system.elements] == ["Reference", "DFISMC", "PAMRig"]
    assert len(ssd.system.connections) == 3 + 4  # the loop and the system's four outputs
    (binding,) = ssd.system.parameterBindings
    assert binding.source == "resources/sine-1.0hz_2.5kg.ssv"
    with zipfile.ZipFile(ssp) as zf:
        sets = sorted(n for n in zf.namelist() if n.endswith(".ssv"))
    assert len(sets) == len(SIDS) * 2 * 2  # 0 and 2.5 kg, Gauss-Seidel and Jacobi
    values = {p.name: p.value for p in read_ssv(str(ssp), "resources/gait-4s_0kg_jacobi.ssv")
              .parameters}
    assert values == {"Reference.scenario": "gait-4s", "Reference.preview": "24",
                      "DFISMC.d": "23", "DFISMC.period": "4.0", "PAMRig.load_kg": "0.0"}


def _ssp_run(system, stop_time, extra=()):
    from fmpy.ssp.simulation import simulate_ssp

    from pamsim.fmi.system import ssp_parameters

    params = ssp_parameters(system["ssp"])
    params.parameters += list(extra)
    return simulate_ssp(str(system["ssp"]), stop_time=stop_time, step_size=TS,
                        parameter_set=params)


def test_fmpy_runs_the_ssp_as_pamsims_loop_with_its_exchange(system):
    """FMPy's simulate_ssp is a Jacobi master whose connections start at 0: pamsim's loop
    of the Python law and plant with that exchange gives its angle to 1e-9 deg (sensor
    noise off, so that the two plants' noise generators do not matter)."""
    from fmpy.ssp.ssd import Parameter

    from pamsim.plant import Plant

    res = _ssp_run(system, 3.0, [Parameter(name="PAMRig.sensor_noise", type="Boolean",
                                           value=0.0)])
    traj = scenario("sine-1.0hz")
    ctl = DFISMC(PAPER_MODEL, period_s=traj.period_s)
    ref = cosimulate(ctl, Plant(load_kg=2.5, sensor_noise=False), traj, res.size, "jacobi",
                     zero_start=True)
    # row k of simulate_ssp: time t_k with the outputs of the step from t_k (y_(k+1), u_k)
    assert np.max(np.abs(res["theta"][:-1] - ref.theta[1:])) <= 1e-9
    assert np.max(np.abs(res["y"][:-1] - ref.y[1:])) <= 1e-9
    assert np.max(np.abs(res["u"] - ref.u)) <= 1e-9
    assert np.ptp(res["theta"]) > 20.0


def test_the_ssp_with_noise_is_pamsims_loop_of_the_fmus(system):
    """With the rig's own noise (its start values): pamsim's loop of the same FMUs."""
    from pamsim.fmi.controller import FMUController
    from pamsim.fmi.plant import FMUPlant

    res = _ssp_run(system, 2.0)
    traj = scenario("sine-1.0hz")
    with (FMUController(system["fmus"]["DFISMC"], PAPER_MODEL, period_s=1.0) as ctl,
          FMUPlant(system["fmus"]["PAMRig"], load_kg=2.5) as plant):
        ref = cosimulate(ctl, plant, traj, res.size, "jacobi", zero_start=True)
    assert np.array_equal(res["y"][:-1], ref.y[1:])


# -- PAMLoop.fmu -------------------------------------------------------------------------------


def test_the_container_fmu_runs_as_pamsims_loop_with_its_exchange(system):
    """FMPy's container exchanges like a Jacobi master that starts from the FMUs' initial
    outputs; its parameters start at the Jacobi set (d + 1), the remedy."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    from pamsim.fmi.controller import FMUController
    from pamsim.fmi.plant import FMUPlant

    path = system["container"]
    assert validate_fmu(str(path)) == []
    res = simulate_fmu(str(path), stop_time=2.0, output_interval=TS)
    traj = scenario("sine-1.0hz")
    with (FMUController(system["fmus"]["DFISMC"], remedy_model(), period_s=1.0) as ctl,
          FMUPlant(system["fmus"]["PAMRig"], load_kg=2.5) as plant):
        assert ctl.preview == 24
        ref = cosimulate(ctl, plant, traj, res.size, "jacobi")
    assert np.array_equal(res["y"], ref.y) and np.array_equal(res["theta"], ref.theta)
    assert np.array_equal(res["u"][1:], ref.u[:-1])
    assert np.max(np.abs(res["r"] - ref.ref)) <= 1e-12


def test_the_system_command_checks_its_input_first(tmp_path, capsys):
    """Bad input: exit 2, one line, nothing built (the wheel smoke, .ci/wheel-smoke,
    runs the command to the end and both files through FMPy)."""
    from pamsim.cli import main

    assert main(["fmu", "system", "--out", str(tmp_path), "--load", "-1"]) == 2
    assert "load must be a mass >= 0 kg" in capsys.readouterr().err
    assert main(["fmu", "system", "--out", str(tmp_path), "--platform", "mac"]) == 2
    assert list(tmp_path.iterdir()) == []


# -- FMI 3 -------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def system3(tmp_path_factory, system, built, rig_built):
    from pamsim.fmi.container import write_container
    from pamsim.fmi.system import write_ssp

    out = tmp_path_factory.mktemp("system3")
    fmus = {"Reference": system["reference"][3], "DSMC": built["paths"]["dsmc", 3],
            "PAMRig": rig_built["paths"][3]}
    kw = {"scenario_id": "gait-2.5s", "load_kg": 0.0}
    return {"fmus": fmus, "ssp": write_ssp(out, fmus, exchange="jacobi", **kw),
            "container": write_container(out, fmus, exchange="jacobi", **kw)}


def _jacobi_master(ssp, n: int) -> dict:
    """A reader of the SSD and a Jacobi master for FMI 3 FMUs (FMPy's SSP runner takes
    FMI 2 only): the bound set, the connections, the FMUs' initial outputs first."""
    import fmpy
    from fmpy.fmi3 import FMU3Slave
    from fmpy.ssp.ssd import get_connections, read_ssd

    from pamsim.fmi.system import ssp_parameters

    ssd = read_ssd(str(ssp))
    params = {p.name: p.value for p in ssp_parameters(ssp).parameters}
    with zipfile.ZipFile(ssp) as zf:
        comps = {}
        for c in ssd.system.elements:
            md = fmpy.read_model_description(zf.open(c.source))
            folder = fmpy.extract(zf.open(c.source))
            fmu = FMU3Slave(guid=md.guid, unzipDirectory=folder,
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=c.name)
            fmu.instantiate()
            fmu.enterInitializationMode(startTime=0.0)
            var = {v.name: v for v in md.modelVariables}
            for name, value in params.items():
                if name.startswith(c.name + "."):
                    v = var[name.split(".", 1)[1]]
                    setter = {"Float64": fmu.setFloat64, "Int32": fmu.setInt32}.get(v.type,
                                                                                     fmu.setInt64)
                    setter([v.valueReference], [float(value) if v.type == "Float64"
                                                else int(value)])
            fmu.exitInitializationMode()
            comps[c.name] = (fmu, var)
    links = [(a.parent.name, a.name, b.parent.name, b.name) for a, b in get_connections(ssd.system)]

    def value(comp, name):
        fmu, var = comps[comp]
        return fmu.getFloat64([var[name].valueReference])[0]

    out = {"y": [], "u": []}
    for k in range(n):
        values = [value(a, x) for a, x, _, _ in links]  # the exchange at t_k, then every step
        for (_, _, b, x), v in zip(links, values, strict=True):
            if b in comps:
                fmu, var = comps[b]
                fmu.setFloat64([var[x].valueReference], [v])
        out["y"].append(value("PAMRig", "y"))
        for fmu, _ in comps.values():
            fmu.doStep(k * TS, TS)
        out["u"].append(value("DSMC", "dP"))
    for fmu, _ in comps.values():
        fmu.terminate()
        fmu.freeInstance()
    return {k: np.array(v) for k, v in out.items()}


def test_fmi3_ssp_and_container_run_as_pamsims_loop_with_their_exchange(system3):
    """FMI 3: the SSP through a Jacobi master that reads the SSD, and the container FMU,
    each equal to pamsim's loop of the same FMUs with a Jacobi exchange (the d + 1 set)."""
    from fmpy import simulate_fmu

    from pamsim.fmi.controller import FMUController
    from pamsim.fmi.plant import FMUPlant

    traj = scenario("gait-2.5s")
    got = _jacobi_master(system3["ssp"], 300)
    box = simulate_fmu(str(system3["container"]), stop_time=299 * TS, output_interval=TS)
    with (FMUController(system3["fmus"]["DSMC"], remedy_model(), period_s=2.5) as ctl,
          FMUPlant(system3["fmus"]["PAMRig"]) as plant):
        ref = cosimulate(ctl, plant, traj, 300, "jacobi")
    assert np.array_equal(got["y"], ref.y) and np.array_equal(got["u"], ref.u)
    assert np.array_equal(box["y"], ref.y)
    assert np.ptp(ref.y) > 5.0


# -- docs/fmu.md -------------------------------------------------------------------------------


def test_the_exchange_table_of_the_docs_is_current():
    """Two rows of docs/fmu.md's table computed again (pamsim fmu exchange --write)."""
    from pathlib import Path

    from pamsim.docblocks import read_block
    from pamsim.fmi.exchange import exchange_block, exchange_study

    doc = Path(__file__).resolve().parent.parent / "docs" / "fmu.md"
    lines = read_block(doc, "fmu-exchange").splitlines()
    for row in exchange_block(exchange_study(scenarios=["sine-1.0hz"])).splitlines()[2:]:
        assert row in lines, f"docs/fmu.md's exchange table is stale: {row}"


def test_the_versions_the_docs_name_are_those_of_the_build():
    """docs/fmu.md names versions only in its generated table, and the table is this
    installation's (pamsim fmu versions --write docs/fmu.md)."""
    import re
    from pathlib import Path

    from pamsim.docblocks import read_block
    from pamsim.fmi.system_build import versions_block

    doc = Path(__file__).resolve().parent.parent / "docs" / "fmu.md"
    assert read_block(doc, "fmu-versions") == versions_block()
    text = doc.read_text()
    outside = text.replace(read_block(doc, "fmu-versions"), "")
    assert not re.search(r"libmujoco\.so\.\d|MuJoCo \d|mujoco-core \d|FMPy \d", outside)


def test_the_docs_name_every_variable_of_reference_fmu():
    from pathlib import Path

    from pamsim.fmu_sources import ref_variables

    text = (Path(__file__).resolve().parent.parent / "docs" / "fmu.md").read_text()
    for v in ref_variables.VARIABLES:
        assert f"`{v['name']}`" in text, v["name"]
    for sid in SIDS:
        assert f"`{sid}`" in text, sid
