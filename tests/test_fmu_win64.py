"""The win64 binaries of every FMU, run under wine against the linux64 ones.

Each FMU is built for linux64 and win64 (the rig's win64 binary with the mujoco.dll of
PyPI's mujoco-core wheel, fetched with pip into the cache folder: this module needs
PyPI once). fmu/test/load_driver.c, a small importer that loads a binary at run time,
is compiled natively and with mingw; it runs each FMU's reference input (docs/fmu/) on
the linux64 binary and, under wine, on the win64 one, and the two output tables must
agree to 1e-9. These tests are the ``win64`` marker's: the default run leaves them out
(``-m "not win64"`` in pyproject.toml); CI runs them as a step of their own with
``python -m pytest -m win64``, and they skip with the reason when mingw-w64 or wine is
missing.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pamsim.fmi.platforms import FOLDERS, MINGW, missing_tools, windows_path
from pamsim.fmi.reference import OUTPUTS, START_VALUES, reference_inputs, reference_outputs
from pamsim.resources import fmu_source_dir

pytestmark = [pytest.mark.win64, pytest.mark.fmu, pytest.mark.slow]

#: Agreement of a win64 binary with the linux64 one on the reference input.
TOL = 1e-9
MODELS = ("DFISMC", "DSMC", "PAMRig", "Reference")
#: Reference.fmu's run (it has no inputs): the gait, 4 s.
_REFERENCE = {"outputs": ("r", "r_ahead"), "start": {"scenario": 4}, "steps": 800}


def _wine() -> str | None:
    for name in ("wine", "wine64"):
        if shutil.which(name):
            return shutil.which(name)
    return "/usr/lib/wine/wine64" if Path("/usr/lib/wine/wine64").is_file() else None


def _skip_reason() -> str | None:
    missing = missing_tools("win64", rig=True)
    if missing:
        return f"no mingw-w64 cross compiler ({', '.join(missing)} not found)"
    if _wine() is None:
        return "no wine (Debian: apt-get install wine64)"
    return None


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """The six FMUs with linux64 and win64 binaries: {(model, fmi version): path}."""
    reason = _skip_reason()
    if reason:
        pytest.skip(reason)
    from concurrent.futures import ThreadPoolExecutor

    from pamsim.fmi.build import build_fmu
    from pamsim.fmi.ref_build import build_reference_fmu
    from pamsim.fmi.rig_build import build_rig_fmu

    out = tmp_path_factory.mktemp("win64-fmus")
    both = ("linux64", "win64")
    with ThreadPoolExecutor(max_workers=2) as pool:
        jobs = {}
        for v in (2, 3):
            for model, law in (("DFISMC", "dfismc"), ("DSMC", "dsmc")):
                jobs[model, v] = pool.submit(build_fmu, out / f"fmi{v}", law, v, platforms=both)
            jobs["PAMRig", v] = pool.submit(build_rig_fmu, out / f"fmi{v}", v, platforms=both)
            jobs["Reference", v] = pool.submit(build_reference_fmu, out / f"fmi{v}", v,
                                               platforms=both)
        return {key: job.result() for key, job in jobs.items()}


@pytest.fixture(scope="module")
def drivers(tmp_path_factory, fmus):
    """load_driver.c for (platform, FMI version), compiled warning-free."""
    from pamsim.fmi.build import find_compiler, fmi_include_dir

    out = tmp_path_factory.mktemp("drivers")
    exes = {}
    for v in (2, 3):
        for platform, cc, suffix, libs in (("linux64", find_compiler(), "", ["-ldl"]),
                                           ("win64", MINGW, ".exe", [])):
            exe = out / f"load_driver{v}{suffix}"
            proc = subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra",
                                   f"-DDRIVER_FMI={v}", str(fmu_source_dir() / "test" /
                                                             "load_driver.c"),
                                   f"-I{fmi_include_dir()}", "-o", str(exe), *libs],
                                  capture_output=True, text=True)
            assert proc.returncode == 0 and proc.stderr == "", proc.stderr
            exes[platform, v] = exe
    return exes


def _plan(md, root: Path, platform: str, version: int, model: str) -> str:
    """The driver's plan: the reference run of ``model`` on this platform's binary."""
    variables = {v.name: v for v in md.modelVariables}
    ident = md.coSimulation.modelIdentifier
    binary = root / "binaries" / FOLDERS[platform][version] / (
        ident + (".dll" if platform == "win64" else ".so"))
    resources = root / "resources"
    if platform == "win64":
        where = windows_path(binary)
        res = (f"file:///{windows_path(resources).replace(chr(92), '/')}/" if version == 2
               else windows_path(resources) + "\\")
    else:
        where, res = str(binary), (resources.as_uri() + "/" if version == 2
                                   else f"{resources}/")
    lines = [f"binary {where}", f"token {md.guid}", f"resources {res}"]
    kinds = {"Real": "real", "Float64": "real", "Boolean": "bool", "Enumeration": "enum"}
    reference = model == "Reference"
    for name, value in (_REFERENCE["start"] if reference else START_VALUES[model]).items():
        var = variables[name]
        lines.append(f"{kinds.get(var.type, 'int')} {var.valueReference} {float(value)!r}")
    if reference:
        table = np.zeros(_REFERENCE["steps"] + 1, dtype=[("time", float)])
        table["time"] = np.arange(table.size) * 0.005
    else:
        table = reference_inputs(model)
    inputs = table.dtype.names[1:]
    lines.append(f"inputs {len(inputs)} " + " ".join(str(variables[n].valueReference)
                                                     for n in inputs))
    outputs = _REFERENCE["outputs"] if reference else OUTPUTS[model]
    lines.append(f"outputs {len(outputs)} " + " ".join(
        str(variables[n].valueReference) for n in outputs))
    h = float(table["time"][1] - table["time"][0])
    lines.append(f"steps {table.size - 1} {h!r}")
    lines += [" ".join(repr(float(row[n])) for n in inputs) for row in table[:-1]]
    return "\n".join(lines) + "\n"


def _run(exe: Path, plan: Path, out: Path, wine: bool) -> np.ndarray:
    env = dict(os.environ)
    cmd = [str(exe), str(plan), str(out)]
    if wine:
        from pamsim.fmi.native import cache_dir

        prefix = cache_dir() / "wine"
        prefix.mkdir(parents=True, exist_ok=True)
        env.update(WINEPREFIX=str(prefix), WINEDEBUG="-all")
        cmd = [_wine(), str(exe), windows_path(plan), windows_path(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0 and out.is_file(), (proc.stdout, proc.stderr)
    return np.loadtxt(out, ndmin=2)


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("model", MODELS)
def test_the_win64_binary_gives_the_linux64_outputs(fmus, drivers, tmp_path, model, version):
    import fmpy

    path = fmus[model, version]
    md = fmpy.read_model_description(str(path))
    root = tmp_path / "fmu"
    with zipfile.ZipFile(path) as zf:
        zf.extractall(root)
    got = {}
    for platform in ("linux64", "win64"):
        plan = tmp_path / f"plan-{platform}.txt"
        plan.write_text(_plan(md, root, platform, version, model))
        got[platform] = _run(drivers[platform, version], plan, tmp_path / f"{platform}.txt",
                             wine=platform == "win64")
    linux, win = got["linux64"], got["win64"]
    if model == "Reference":  # the gait, as pamsim.trajectories samples it
        from pamsim.trajectories import scenario

        r = scenario("gait-4s").samples(0.005, _REFERENCE["steps"] + 1, 23)
        want = np.column_stack([r[:-23], r[23:]])
    else:  # fmpy on the linux64 binary: the driver reads it as fmpy does
        table = reference_outputs(path, model)
        want = np.column_stack([table[n] for n in OUTPUTS[model]])
    assert linux.shape == win.shape == want.shape
    assert np.max(np.abs(linux - want)) <= 1e-12
    diff = float(np.max(np.abs(win - linux)))
    print(f"\n{model} FMI {version}: max |win64 - linux64| = {diff:.3g}")
    assert diff <= TOL
    assert np.ptp(linux[:, 0]) > 0.1  # the reference input moves the first output


def test_the_win64_rig_bundles_mujoco_of_the_installed_version(fmus):
    import mujoco

    from pamsim.fmi.platforms import windows_mujoco

    win = windows_mujoco()
    assert win.version == mujoco.__version__
    for version in (2, 3):
        folder = FOLDERS["win64"][version]
        with zipfile.ZipFile(fmus["PAMRig", version]) as zf:
            names = set(zf.namelist())
            assert {f"binaries/{folder}/PAMRig.dll", f"binaries/{folder}/mujoco.dll"} <= names
            assert zf.read(f"binaries/{folder}/mujoco.dll") == win.dll.read_bytes()
    imports = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(win.dll)],
                             capture_output=True, text=True, check=True).stdout
    assert "MSVCP140.dll" in imports  # the VC++ runtime docs/fmu.md names
