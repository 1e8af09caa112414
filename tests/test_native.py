"""The native closed loop (pamsim.fmi.native): built into a cache, equal to the Python loop,
used by reproduce and sweep when it is built."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from controllers import PAPER_MODEL
from pamsim.errors import ConfigError
from pamsim.fmi import native
from pamsim.plant import PlantParams
from pamsim.studies.track import TrackSpec, track

pytestmark = pytest.mark.fmu

#: Equality of the native loop with the Python loop [deg] (sensor noise off).
TOL_DEG = 1e-6


@pytest.fixture(scope="module")
def built_native(tmp_path_factory):
    """libpamloop.so built once into a throw-away cache; the environment restored after."""
    from conftest import have_cc

    if not have_cc():
        pytest.skip("no C compiler")
    old = os.environ.get("PAMSIM_CACHE_DIR")
    os.environ["PAMSIM_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))
    native.native_library.cache_clear()
    log: list[dict] = []
    path = native.build_native(log)
    yield {"path": path, "log": log}
    if old is None:
        del os.environ["PAMSIM_CACHE_DIR"]
    else:
        os.environ["PAMSIM_CACHE_DIR"] = old
    native.native_library.cache_clear()


def _pair(**fields):
    """The same run through the Python loop and through the native loop."""
    spec = TrackSpec(model=PAPER_MODEL if "model" not in fields else fields.pop("model"),
                     **fields)
    py = track(dataclasses.replace(spec, engine="python"))
    nat = track(dataclasses.replace(spec, engine="native"))
    return py, nat


def test_build_is_warning_free_and_cached(built_native):
    (entry,) = built_native["log"]
    assert "-Wall" in entry["cmd"] and "-Wextra" in entry["cmd"]
    assert entry["returncode"] == 0 and entry["stderr"] == ""
    assert built_native["path"].parent.parent == native.cache_dir() / "native"
    assert native.build_native() == built_native["path"]  # nothing to rebuild


@pytest.mark.parametrize("controller", ("dfismc", "dsmc", "pi-smith"))
@pytest.mark.parametrize("load_kg", (0.0, 2.5))
def test_native_loop_equals_the_python_loop(built_native, controller, load_kg):
    for sid in ("sine-0.5hz", "gait-2.5s"):
        py, nat = _pair(scenario=sid, controller=controller, load_kg=load_kg, cycles=1,
                        sensor_noise=False)
        assert nat.record.meta["engine"] == "native" and "engine" not in py.record.meta
        assert list(nat.record.columns) == list(py.record.columns)
        assert np.max(np.abs(nat.record["y_deg"] - py.record["y_deg"])) <= TOL_DEG
        for name, col in py.record.columns.items():  # PI-Smith has no surface: NaN
            assert np.allclose(nat.record[name], col, rtol=1e-9, atol=1e-9, equal_nan=True), name
        assert nat.document["rmste_deg"] == pytest.approx(py.document["rmste_deg"], abs=1e-6)


def test_every_law_reproduce_runs_has_a_native_path_equal_to_python(built_native):
    """Each role of reproduce (both laws in every variant, with and without the
    disturbance observer, the retuned gains, PI-Smith) goes native, within 1e-10 deg."""
    from pamsim.laws import gains
    from pamsim.studies.reproduce import ROLES

    for gain_set, laws in ROLES.values():
        for law, extra in laws.items():
            py, nat = _pair(scenario="gait-2.5s", controller=law, load_kg=2.5, cycles=1,
                            sensor_noise=False, gains={**gains(law, gain_set), **extra})
            assert nat.record.meta["engine"] == "native", (law, extra)
            assert np.max(np.abs(nat.record["y_deg"] - py.record["y_deg"])) <= 1e-10, (
                gain_set, law, extra)


def test_native_loop_equals_the_python_loop_with_noise_and_other_parameters(built_native):
    """The noise is the Python plant's own draw, so noise on repeats too; the plant's
    parameters reach C field by field."""
    params = dataclasses.replace(PlantParams(), hysteresis_scale=0.4,
                                 return_saturation_deg=25.0, return_linear_share=0.5,
                                 hysteresis_weights=(0.7, 0.3),
                                 hysteresis_preslip_m=(5e-4, 2e-3))
    for fields in ({"sensor_noise": True, "seed": 7}, {"params": params, "sensor_noise": False}):
        py, nat = _pair(scenario="sine-1.0hz", controller="dfismc", cycles=2, **fields)
        assert np.max(np.abs(nat.record["y_deg"] - py.record["y_deg"])) <= TOL_DEG
        assert np.ptp(py.record["y_deg"]) > 10.0


def test_gains_and_variant_reach_the_c_core(built_native):
    py, nat = _pair(scenario="sine-0.5hz", controller="dfismc", cycles=1, sensor_noise=False,
                    gains={"alpha": 0.6, "k_i": 0.05, "predictor": "hold", "reach": 0.5})
    assert np.max(np.abs(nat.record["u_mpa"] - py.record["u_mpa"])) <= 1e-9
    py, nat = _pair(scenario="sine-0.5hz", controller="dsmc", cycles=1, sensor_noise=False,
                    gains={"lam": 0.3, "k_sw": 0.02})
    assert np.max(np.abs(nat.record["u_mpa"] - py.record["u_mpa"])) <= 1e-9
    # the paper's DSMC column: the delay law without its disturbance observer
    py, nat = _pair(scenario="sine-1.0hz", controller="dsmc", load_kg=2.5, cycles=2,
                    gains={"variant": "delay", "disturbance_observer": False})
    assert np.max(np.abs(nat.record["u_mpa"] - py.record["u_mpa"])) <= 1e-9
    assert np.max(np.abs(nat.record["y_deg"] - py.record["y_deg"])) <= TOL_DEG
    assert not np.any(nat.record["p_hat_deg"])  # no estimate
    with_obs = track("sine-1.0hz", controller="dsmc", load_kg=2.5, cycles=2, warmup_cycles=0,
                     gains={"variant": "delay"}, model=PAPER_MODEL, engine="native")
    assert abs(with_obs.rmste_deg - nat.rmste_deg) > 0.1


def test_engines_choose_and_refuse(built_native, monkeypatch):
    import warnings

    auto = track("sine-0.5hz", cycles=1, warmup_cycles=0, model=PAPER_MODEL, engine="auto")
    assert auto.record.meta["engine"] == "native"
    lin = track("sine-0.5hz", cycles=1, warmup_cycles=0, plant="linear", engine="auto")
    assert "engine" not in lin.record.meta  # the native loop has the MuJoCo plant only
    with pytest.raises(ConfigError, match="MuJoCo plant"):
        track("sine-0.5hz", cycles=1, plant="linear", engine="native")
    with pytest.raises(ConfigError, match="callback"):
        track("sine-0.5hz", cycles=1, model=PAPER_MODEL, engine="native",
              on_step=lambda k, row: None)
    # no compiler: the Python loop, and one line that says why; PAMSIM_NATIVE=0: silent
    for env, why, refused in ((("CC", "no-such-cc"),
                               "the native loop cannot be built here ($CC is 'no-such-cc'",
                               "not available here"),
                              (("PAMSIM_NATIVE", "0"), None, "PAMSIM_NATIVE")):
        monkeypatch.setenv(*env)
        native.native_library.cache_clear()
        native._SAID.clear()
        try:
            with warnings.catch_warnings(record=True) as said:
                warnings.simplefilter("always")
                assert native.native_library() is None
                fallback = track("sine-0.5hz", cycles=1, warmup_cycles=0, model=PAPER_MODEL,
                                 engine="auto")
            assert "engine" not in fallback.record.meta
            notes = [str(w.message) for w in said if issubclass(w.category, UserWarning)]
            assert (notes == []) if why is None else (len(notes) == 1 and why in notes[0]), notes
            with pytest.raises(ConfigError, match=refused):
                track("sine-0.5hz", cycles=1, model=PAPER_MODEL, engine="native")
        finally:
            monkeypatch.undo()
            native.native_library.cache_clear()


def test_the_native_loop_is_built_on_first_use_said_once(tmp_path, monkeypatch):
    """A fresh cache: the first run that can go native builds the library (one line),
    the next finds it."""
    import warnings

    from conftest import have_cc

    if not have_cc():
        pytest.skip("no C compiler")
    monkeypatch.setenv("PAMSIM_CACHE_DIR", str(tmp_path))
    native.native_library.cache_clear()
    try:
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always")
            first = track("sine-0.5hz", cycles=1, warmup_cycles=0, model=PAPER_MODEL,
                          engine="auto")
            native.native_library.cache_clear()
            assert native.native_library() is not None
        assert first.record.meta["engine"] == "native"
        notes = [str(w.message) for w in said if issubclass(w.category, UserWarning)]
        assert len(notes) == 1 and notes[0].startswith("built the native loop into "
                                                       f"{tmp_path}"), notes
        assert native._verified(native.native_path())
    finally:
        native.native_library.cache_clear()


_BUILD_AT_ONCE = """
import sys, warnings
from pamsim.fmi.native import native_library
with warnings.catch_warnings(record=True) as said:
    warnings.simplefilter("always")
    ok = native_library() is not None
print(ok, sum(str(w.message).startswith("built the native loop") for w in said))
"""


def test_two_processes_building_at_once_build_it_once_and_say_it_once(tmp_path):
    """Two commands started together on a fresh cache (two test workers, two shells):
    one compiles, the other waits for it and says nothing."""
    import subprocess
    import sys

    from conftest import have_cc

    if not have_cc():
        pytest.skip("no C compiler")
    env = {**os.environ, "PAMSIM_CACHE_DIR": str(tmp_path)}
    procs = [subprocess.Popen([sys.executable, "-c", _BUILD_AT_ONCE], env=env, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for _ in range(2)]
    outs = [proc.communicate(timeout=120) for proc in procs]
    assert all(proc.returncode == 0 for proc in procs), outs
    said = sorted(out.split() for out, _ in outs)
    assert said == [["True", "0"], ["True", "1"]], outs


def test_reproduce_and_sweep_take_the_native_loop_when_it_is_built(built_native, monkeypatch):
    from pamsim.studies import reproduce
    from pamsim.sweeps import runner
    from pamsim.sweeps.points import Point

    assert {s.engine for _, s in reproduce._specs(PAPER_MODEL, 1, 0, None)} == {"auto"}
    seen = []
    real_track = runner.track
    monkeypatch.setattr(runner, "track",
                        lambda spec, **kw: seen.append(real_track(spec, **kw)) or seen[-1])
    point = Point(index=0, sample=0, scenario="sine-0.5hz", controller="dsmc", plant="mujoco",
                  cycles=1, warmup_cycles=0, seed=0, gains={"lam": 0.2, "k_sw": 0.01},
                  model=dataclasses.asdict(PAPER_MODEL))
    row = runner.run_point(point)
    assert row["status"] != "error", row["error"]
    assert seen[0].record.meta["engine"] == "native"


def test_more_slip_elements_than_the_plugin_holds_are_refused_before_any_run():
    """The muscle plugin holds 8 Maxwell-slip elements: 20 are refused with the plant's
    parameters, naming the limit, on every loop alike."""
    with pytest.raises(ConfigError, match="hysteresis_weights has 20 elements; the muscle "
                                          "plugin holds at most 8"):
        dataclasses.replace(PlantParams(), hysteresis_weights=(0.05,) * 20,
                            hysteresis_preslip_m=tuple(1e-5 * (i + 1) for i in range(20)))


def test_a_damaged_cached_library_is_built_again_not_loaded(built_native, tmp_path):
    import subprocess
    import sys

    path = built_native["path"]
    whole = path.read_bytes()
    cut = path.with_suffix(".cut")
    cut.write_bytes(whole[: len(whole) // 2])
    os.replace(cut, path)  # a new file: this process's loaded copy is left alone
    code = ("import warnings; warnings.simplefilter('always');"
            "from controllers import PAPER_MODEL; from pamsim.studies.track import track;"
            "r = track('sine-0.5hz', cycles=1, warmup_cycles=0, model=PAPER_MODEL, "
            "engine='auto'); print(r.record.meta.get('engine'))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, env={**os.environ})
    assert proc.returncode == 0, proc.stderr  # no bus error
    assert proc.stdout.strip() == "native" and "did not match its recorded digest" in proc.stderr
    assert path.read_bytes() == whole and native._verified(path)


def test_the_open_loop_on_the_native_rig_equals_the_python_plant(built_native):
    """Identification's experiments and the authority: the same angles, noise on."""
    from pamsim.identification.runner import run_experiment
    from pamsim.identification.signals import paper_experiments
    from pamsim.plant import Plant, PlantFactory, authority

    exp = next(e for e in paper_experiments() if e.name == "step-0.4mpa")
    for load in (0.0, 2.5):
        u = exp.signal(0.005)
        plant = Plant(load_kg=load, seed=3)
        y_py = [plant.reset(0.0)] + [plant.step(float(v)) for v in u[:-1]]
        y_nat = native.open_loop(Plant(load_kg=load, seed=3), u)
        assert np.ptp(y_py) > 5.0 and np.array_equal(y_nat, y_py)
    assert run_experiment(PlantFactory("mujoco"), exp).engine == "native"
    assert native.open_loop(PlantFactory("linear")(), u) is None  # not the MuJoCo rig
    fast = authority(2.5, freqs_hz=(1.0,), cycles=2, open_loop=native.open_loop)
    assert fast == authority(2.5, freqs_hz=(1.0,), cycles=2)
