"""Foreign controller FMUs through a variable map (pamsim.fmi.foreign).

The foreign FMU is tests/data/pilaw_fmu: a PI law in hand-written C with a
hand-written modelDescription.xml (another generator than pamsim's, with an
incomplete ModelStructure), compiled here; the same law as a Python class is
pilaw.py beside it. FMI 3 goes through the map with pamsim's own DSMC.fmu.
"""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from pilaw_helpers import stage_pilaw, zip_tree

from controllers import PAPER_MODEL
from pamsim.cli import main
from pamsim.errors import ConfigError, MeasurementError
from pamsim.fmi.foreign import FMUMap, FMURemark, MappedFMUController, inspect_fmu
from pamsim.studies.track import track

SRC = Path(__file__).resolve().parent / "data" / "pilaw_fmu"
PYLAW = f"python:{SRC / 'pilaw.py'}:PILaw"
MAP = "y=angle_meas,ref=angle_target,u=dp_cmd"


@pytest.fixture(scope="module")
def pilaw(tmp_path_factory):
    """PILaw.fmu, compiled from pilaw.c with the warnings pamsim's own C must avoid."""
    root = tmp_path_factory.mktemp("pilaw")
    tree, cc, headers = stage_pilaw(root)
    out = subprocess.run([cc, "-shared", "-fPIC", "-std=c99", "-O2", "-Wall", "-Wextra",
                          "-ffp-contract=off", "-I", str(headers), str(SRC / "pilaw.c"), "-o",
                          str(tree / "binaries" / "linux64" / "PILaw.so")],
                         capture_output=True, text=True)
    assert out.returncode == 0 and out.stderr == "", out.stderr
    return zip_tree(tree, root / "PILaw.fmu")


def _variant(pilaw: Path, tmp_path: Path, name: str, edit=None, drop=None) -> Path:
    """A copy of PILaw.fmu with its modelDescription.xml edited or a file left out."""
    tree = tmp_path / name
    with zipfile.ZipFile(pilaw) as zf:
        zf.extractall(tree)
    if edit is not None:
        md = tree / "modelDescription.xml"
        md.write_text(edit(md.read_text()))
    if drop is not None:
        (tree / drop).unlink()
    return zip_tree(tree, tmp_path / f"{name}.fmu")


@pytest.mark.fmu
def test_a_foreign_fmu_matches_the_same_law_in_python_in_the_loop(pilaw):
    """Through the map on the MuJoCo plant: the FMU gives the Python class's inputs."""
    gains = {"kp": 0.02, "ti": 0.4, "preview": 23}
    with pytest.warns(FMURemark, match="InitialUnknowns"):
        fmu = track("sine-0.5hz", controller=f"fmu:{pilaw}", cycles=1,
                    fmu_map=FMUMap.parse(MAP, preview=23), gains={"Kp": "0.02", "Ti": "0.4"})
    py = track("sine-0.5hz", controller=PYLAW, cycles=1, gains=gains)
    u_fmu, u_py = fmu.record["u_mpa"], py.record["u_mpa"]
    assert fmu.record.meta["preview"] == py.record.meta["preview"] == 23
    assert np.max(np.abs(u_fmu - u_py)) <= 1e-9
    assert np.max(np.abs(u_py)) > 0.05  # the law did something
    assert np.array_equal(fmu.record["y_deg"], py.record["y_deg"]) or \
        np.max(np.abs(fmu.record["y_deg"] - py.record["y_deg"])) <= 1e-9
    # a foreign FMU's internals are not known: the record says so with NaN
    assert np.all(np.isnan(fmu.record["s_k_deg"]))


@pytest.mark.fmu
def test_the_cli_runs_a_foreign_fmu_and_a_python_class_alike(pilaw, capsys):
    import json

    args = ["track", "--scenario", "sine-1.0hz", "--plant", "linear", "--cycles", "1",
            "--json"]
    assert main([*args, "--controller", f"fmu:{pilaw}", "--fmu-map", MAP,
                 "--fmu-param", "Kp=0.02", "--fmu-param", "enabled=true",
                 "--preview", "5"]) == 0
    captured = capsys.readouterr()
    fmu = json.loads(captured.out)
    assert "warning:" in captured.err and "InitialUnknowns" in captured.err
    assert main([*args, "--controller", PYLAW, "--gain", "kp=0.02", "--gain",
                 "preview=5"]) == 0
    py = json.loads(capsys.readouterr().out)
    assert fmu["rmste_deg"] == pytest.approx(py["rmste_deg"], abs=1e-9)
    assert fmu["chatter_mpa_s"] == pytest.approx(py["chatter_mpa_s"], abs=1e-9)


@pytest.mark.fmu
def test_parameters_reset_and_closed_instances(pilaw):
    with pytest.warns(FMURemark):
        ctl = MappedFMUController(pilaw, FMUMap.parse(MAP), {"Kp": "0.5", "umax": "0.3",
                                                            "mode": "2"}, ts=0.005)
    with ctl:
        first = [ctl.step(0.0, 1.0) for _ in range(3)]
        assert first[0] == pytest.approx(0.3)  # clamped at umax = 0.3
        ctl.reset()
        assert [ctl.step(0.0, 1.0) for _ in range(3)] == first
        with pytest.raises(MeasurementError, match="finite"):
            ctl.step(float("nan"), 0.0)
    with pytest.warns(FMURemark):
        off = MappedFMUController(pilaw, FMUMap.parse(MAP), {"enabled": "false"}, ts=0.005)
    assert off.step(0.0, 5.0) == 0.0
    off.close()


@pytest.mark.fmu
@pytest.mark.parametrize("text,params,match", [
    ("y=angle,ref=angle_target,u=dp_cmd", {},
     r"y='angle' is not a variable of the FMU \(its inputs: angle_meas, angle_target\)"),
    ("y=angle_meas,ref=Kp,u=dp_cmd", {}, "ref='Kp' has causality parameter, expected input"),
    ("y=angle_meas,ref=angle_target,u=angle_meas", {},
     "u='angle_meas' has causality input, expected output"),
    ("y=angle_meas,ref=angle_target,u=mode", {}, r"u='mode' is Integer, expected a real"),
    (MAP, {"K": "1"}, "--fmu-param K is not a variable of the FMU"),
    (MAP, {"dp_cmd": "1"}, r"--fmu-param dp_cmd: 'dp_cmd' \(output, Real\) is not a parameter"),
    (MAP, {"Kp": "fast"}, "--fmu-param Kp='fast': Real: expected a number"),
    (MAP, {"mode": "1.5"}, "--fmu-param mode='1.5': Integer: expected a whole number"),
    (MAP, {"enabled": "maybe"}, "Boolean: expected true or false"),
])
def test_the_map_is_checked_against_the_model_description(pilaw, text, params, match):
    with pytest.raises(ConfigError, match=match) as info:
        MappedFMUController(pilaw, FMUMap.parse(text), params, ts=0.005)
    assert "\n" not in str(info.value)


def test_the_map_text_is_checked():
    for text, match in (("y=a,ref=b", "u missing"), ("y=a,ref=b,u=c,v=d", "unknown key 'v'"),
                        ("y=a,y=b,ref=c,u=d", "y is given twice"), ("y=a,ref=a,u=c", "two inputs"),
                        ("y:a,ref=b,u=c", "takes y=IN,ref=IN,u=OUT")):
        with pytest.raises(ConfigError, match=match):
            FMUMap.parse(text)
    with pytest.raises(ConfigError, match="--preview must be a whole number"):
        FMUMap.parse("y=a,ref=b,u=c", preview=-1)


@pytest.mark.fmu
def test_fatal_validator_problems_refuse_the_fmu(pilaw, tmp_path):
    cases = [
        ("schema", lambda t: t.replace('generationTool="handwritten"',
                                       'generationTool="handwritten" madeUp="1"'), None,
         "does not follow the FMI 2 schema: .*madeUp"),
        ("broken", lambda t: t.replace(' valueReference="5"', ""), None,
         "cannot read its modelDescription.xml"),
        ("no-cs", lambda t: t.replace(
            '<CoSimulation modelIdentifier="PILaw" canHandleVariableCommunicationStepSize='
            '"true"/>', '<ModelExchange modelIdentifier="PILaw"/>'), None,
         "has no co-simulation interface"),
        ("twice", lambda t: t.replace('name="Ti"', 'name="Kp"'), None,
         "variable name\\(s\\) Kp used more than once"),
        ("no-binary", None, "binaries/linux64/PILaw.so",
         r"has no binary for this platform \(binaries/linux64/PILaw.so\)"),
        ("no-md", None, "modelDescription.xml", "cannot read its modelDescription.xml"),
    ]
    for name, edit, drop, match in cases:
        bad = _variant(pilaw, tmp_path, name, edit, drop)
        with pytest.raises(ConfigError, match=match):
            inspect_fmu(bad)
        with pytest.raises(ConfigError, match=match):
            MappedFMUController(bad, FMUMap.parse(MAP), ts=0.005)
    # the non-fatal remark alone is tolerated
    md, remarks = inspect_fmu(pilaw)
    assert md.coSimulation.modelIdentifier == "PILaw"
    assert len(remarks) == 1 and "InitialUnknowns" in remarks[0]


@pytest.mark.fmu
def test_an_fmi3_fmu_through_the_map_matches_its_law(tmp_path):
    """pamsim's own DSMC.fmu (FMI 3) driven as a foreign FMU: its variable names through
    the map, the model through --fmu-param, the lead through --preview."""
    from pamsim.fmi.build import build_fmu, find_compiler

    try:
        find_compiler()
    except Exception as exc:  # noqa: BLE001 - any failure means no compiler
        pytest.skip(f"no C compiler: {exc}")
    fmu = build_fmu(tmp_path / "fmu", "dsmc", 3, win64=False)
    model = PAPER_MODEL.replace(d=20)
    params = {"a1": model.a1, "a2": model.a2, "b1": model.b1, "b2": model.b2, "d": "20",
              "lambda": "0.2", "predictor": "hold", "period": "2.0"}  # told the period
    mapped = track("sine-0.5hz", controller=f"fmu:{fmu}", plant="linear", cycles=1,
                   model=model, fmu_map=FMUMap.parse("y=y,ref=r_ahead,u=dP", preview=21),
                   gains=params)
    py = track("sine-0.5hz", controller="dsmc", plant="linear", cycles=1, model=model,
               gains={"lam": 0.2, "predictor": "hold"})
    assert np.max(np.abs(mapped.record["u_mpa"] - py.record["u_mpa"])) <= 1e-9


@pytest.mark.fmu
def test_a_sweep_spec_names_a_mapped_fmu_as_the_command_line_does(pilaw):
    from pamsim import sweeps

    fmu = f"fmu:{pilaw}"
    doc = {"study": {"name": "foreign", "plant": "linear", "cycles": 1, "warmup_cycles": 0,
                     "scenarios": ["sine-0.5hz"], "controllers": [fmu, PYLAW]},
           "controller": {fmu: {"fmu-map": MAP, "fmu-param": {"Kp": 0.02}, "preview": 3},
                          PYLAW: {"gain": ["kp=0.02", "preview=3"]}}}
    pts = sweeps.expand(sweeps.parse_spec(doc, source="foreign.toml"))
    assert pts[0].fmu_map == {"y": "angle_meas", "ref": "angle_target", "u": "dp_cmd",
                              "preview": 3}
    with pytest.warns(FMURemark):
        a = sweeps.run_point(pts[0])
    b = sweeps.run_point(pts[1])
    assert a["status"] == b["status"] == "ok", (a, b)
    assert a["rmste_deg"] == pytest.approx(b["rmste_deg"], abs=1e-9)
    assert np.isnan(a["sat_frac"])  # a foreign FMU does not say its limits
    bad = {**doc, "controller": {fmu: {"fmu-map": MAP, "gain": ["Kp=1"]}}}
    with pytest.raises(ConfigError, match="a mapped FMU takes its parameters with "
                                          "--fmu-param"):
        sweeps.parse_spec(bad, source="foreign.toml")
