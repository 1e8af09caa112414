"""Tests of pamsim.sweeps: spec validation, expansion and seeds, executors, resume, report."""

from __future__ import annotations

import csv
import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pamsim import sweeps as sweep
from pamsim.errors import ConfigError, PhysicsError
from pamsim.paper_data import TABLE2
from pamsim.sweeps import report as sweep_report
from pamsim.sweeps import runner as sweep_runner
from pamsim.sweeps.executors import points_per_task

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

#: A small Monte Carlo on the linear plant: 3 draws x 1 scenario x 2 controllers.
MC = {
    "study": {"name": "mc-small", "plant": "linear", "seed": 11, "n_samples": 3, "cycles": 1,
              "warmup_cycles": 0, "scenarios": ["sine-0.5hz"],
              "controllers": ["dfismc", "dsmc"]},
    "model_draw": {"source": "table2"},
}
#: A small gain grid on the linear plant: 2 x 2 DFISMC points and 2 DSMC points.
GRID = {
    "study": {"name": "grid-small", "plant": "linear", "cycles": 1, "warmup_cycles": 0,
              "scenarios": ["sine-0.5hz"], "controllers": ["dfismc", "dsmc"]},
    "grid": {"gains": {"alpha": [0.6, 0.9], "k_i": [0.01, 1.0], "lam": [0.1, 0.3]}},
}


def _study(doc=MC, **study):
    doc = {k: (dict(v) if isinstance(v, dict) else v) for k, v in doc.items()}
    doc["study"] = {**doc["study"], **study}
    return sweep.parse_spec(doc, source="test")


def _strip(rows):
    """Rows without the one column that may differ between two runs (wall time), NaN as
    a string so that equal rows compare equal."""
    return [{k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
             for k, v in r.items() if k != "wall_s"} for r in rows]


# -- validation ------------------------------------------------------------------------
BAD = [
    ({"study": {"scenarios": ["sine-0.5hz"], "cyclez": 3}}, "study.cyclez"),
    ({"study": {"scenarios": ["sine-0.5hz"]}, "gird": {}}, "gird"),
    ({"study": {"scenarios": ["sine-9hz"]}}, "sine-9hz"),
    ({"study": {"scenarios": ["sine-0.5hz"], "controllers": ["pid"]}}, "pid"),
    ({"study": {"scenarios": ["sine-0.5hz"], "plant": "fem"}}, "fem"),
    ({"study": {"scenarios": ["sine-0.5hz"], "cycles": 0}}, "study.cycles"),
    ({"study": {"scenarios": []}}, "study.scenarios"),
    ({"study": {"scenarios": ["sine-0.5hz"]}, "grid": {"gains": {"alpha": []}}},
     "gains.alpha"),
    ({"study": {"scenarios": ["sine-0.5hz"]}, "grid": {"gains": {"k_i": [0.1, -0.5]}}},
     "-0.5"),
    ({"study": {"scenarios": ["sine-0.5hz"], "n_samples": 2},
      "random": {"gains": {"k_sw": {"uniform": [-1e-3, 1e-3]}}}}, "gains.k_sw"),
    ({"study": {"scenarios": ["sine-0.5hz"], "n_samples": 2},
      "random": {"gains": {"lam": {"uniform": [0.2, 0.2]}}}}, "empty range"),
    ({"study": {"scenarios": ["sine-0.5hz"]},
      "grid": {"gains": {"k_i": {"logspace": [0.01, 10.0, 0]}}}}, "empty range"),
    ({"study": {"scenarios": ["sine-0.5hz"]}, "grid": {"gains": {"alpha": [0.5, 1.5]}}},
     "alpha"),
    ({"study": {"scenarios": ["sine-0.5hz"]}, "grid": {"gains": {"beta": [0.5]}}},
     "gains.beta"),
    ({"study": {"scenarios": ["sine-0.5hz"], "controllers": ["dfismc"]},
      "grid": {"gains": {"lam": [0.1]}}}, "gains.lam"),
    ({"study": {"scenarios": ["sine-0.5hz"], "plant": "linear"},
      "grid": {"plant": {"load_kg": [0.0, 2.5]}}}, "plant.load_kg"),
    ({"study": {"scenarios": ["sine-0.5hz"]}, "grid": {"plant": {"valve_tau_s": [0.0]}}},
     "plant.valve_tau_s"),
    ({"study": {"scenarios": ["sine-0.5hz"]}, "grid": {"plant": {"p0_mpa": [1.5]}}},
     "plant.p0_mpa"),
    ({"study": {"scenarios": ["sine-0.5hz"], "n_samples": 2},
      "grid": {"gains": {"alpha": [0.5]}}, "random": {"gains": {"alpha": {"uniform": [0.5,
                                                                                    1.0]}}}},
     "gains.alpha"),
    ({"study": {"scenarios": ["sine-0.5hz"], "n_samples": 2},
      "random": {"gains": {"k_i": {"normal": [0.1, 0.1]}}}}, "gains.k_i"),
    ({"study": {"scenarios": ["sine-0.5hz"]}, "random": {"gains": {"k_i": {"uniform": [0.1,
                                                                                      1.0]}}}},
     "n_samples"),
    ({"study": {"scenarios": ["sine-0.5hz"], "n_samples": 2}, "model_draw": {"sd": 1.0}},
     "model_draw.sd"),
    ({"study": {"scenarios": ["sine-0.5hz"], "n_samples": 2}, "model_draw": {},
      "grid": {"model": {"d": [20, 22]}}}, "model.d"),
]


@pytest.mark.parametrize(("doc", "named"), BAD)
def test_bad_spec_is_a_config_error_naming_the_key(doc, named):
    with pytest.raises(ConfigError) as info:
        sweep.parse_spec(doc, source="bad.toml")
    assert named in str(info.value)
    assert "bad.toml" in str(info.value)


def test_bad_spec_stops_the_command_before_any_run(tmp_path, monkeypatch, capsys):
    from pamsim.cli import main

    calls = []
    monkeypatch.setattr(sweep, "run_point", lambda p: calls.append(p) or {})
    spec = tmp_path / "bad.toml"
    spec.write_text('[study]\nscenarios = ["sine-0.5hz"]\n[grid]\ngains.k_i = [-1.0]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--executor", "serial"]) == 2
    err = capsys.readouterr().err
    assert "gains.k_i" in err and "-1.0" in err
    assert calls == [] and not out.exists()


def test_examples_are_valid_specs():
    for name in ("sweep_montecarlo.toml", "sweep_gains.toml", "sweep_pi_smith.toml"):
        study = sweep.load_spec(EXAMPLES / name)
        assert study.plant == "mujoco"
    ps = sweep.load_spec(EXAMPLES / "sweep_pi_smith.toml")
    assert ps.controllers == ("dfismc", "pi-smith")
    assert ps.options["pi-smith"] == ({"feedforward": 1.0}, {})
    mc = sweep.load_spec(EXAMPLES / "sweep_montecarlo.toml")
    assert set(mc.scenarios) == {"sine-0.5hz", "gait-2.5s"}
    assert set(mc.controllers) == {"dfismc", "dsmc"} and mc.model_draw is not None


# -- draws, expansion, keys ------------------------------------------------------------
def test_table2_draws_are_stable_and_spread_like_table2():
    rng = np.random.default_rng(5)
    draws = [sweep.draw_table2_model(rng) for _ in range(400)]
    models = [m for m, _ in draws]
    for m in models:
        assert abs(m["a2"]) < 1 and abs(m["a1"]) < 1 + m["a2"]
        assert m["b1"] + m["b2"] > 0 and isinstance(m["d"], int) and m["d"] >= 0
    # a1 + a2 sits close to -1 (1 + a1 + a2 = 0.0025), so about half the raw draws
    # are unstable and rejected
    rejected = sum(r for _, r in draws)
    assert 0.3 < rejected / (rejected + len(draws)) < 0.7
    # the kept b1 and d keep Table 2's centre and spread (the a's are cut by the rule)
    b1 = np.array([m["b1"] for m in models])
    assert abs(b1.mean() - TABLE2["mean"]["b1"]) < 3 * TABLE2["sd"]["b1"] / 20
    assert 0.8 < b1.std() / TABLE2["sd"]["b1"] < 1.2
    d = np.array([m["d"] for m in models])
    assert abs(d.mean() - TABLE2["mean"]["d"]) < 0.5


def test_draws_that_keep_the_dc_gain_reproduce_table2s_a2_spread():
    rng = np.random.default_rng(6)
    dc = (TABLE2["mean"]["b1"] + TABLE2["mean"]["b2"]) / (
        1 + TABLE2["mean"]["a1"] + TABLE2["mean"]["a2"])
    draws = [sweep.draw_table2_model(rng, mode="keep_dc_gain") for _ in range(400)]
    from controllers import SOPDTModel

    for m, _ in draws:
        assert math.isclose(SOPDTModel(**m).dc_gain, dc, rel_tol=1e-6)
    a2 = np.array([m["a2"] for m, _ in draws])
    assert 0.8 < a2.std() / TABLE2["sd"]["a2"] < 1.2
    assert sum(r for _, r in draws) < 40  # few rejections: the DC gain stays put
    with pytest.raises(ConfigError, match="mode"):
        sweep.draw_table2_model(rng, mode="copula")


def test_zero_spread_draws_the_mean():
    m, rejected = sweep.draw_table2_model(np.random.default_rng(0), sd_scale=0.0)
    assert rejected == 0
    assert {k: m[k] for k in sweep.MODEL_KEYS} == TABLE2["mean"]


def test_expansion_counts_and_pairs_controllers():
    study = _study(GRID)
    pts = sweep.expand(study)
    # DFISMC crosses alpha x k_i, DSMC only lam
    assert [p.controller for p in pts].count("dfismc") == 4
    assert [p.controller for p in pts].count("dsmc") == 2
    assert all("gains.lam" not in p.axes for p in pts if p.controller == "dfismc")
    assert {p.gains["lam"] for p in pts if p.controller == "dsmc"} == {0.1, 0.3}
    assert len({p.key for p in pts}) == len(pts)
    mc = sweep.expand(_study(MC))
    for i in range(3):
        a, b = (p for p in mc if p.sample == i)
        assert a.model == b.model and a.seed == b.seed and a.controller != b.controller


def test_samples_do_not_depend_on_n_samples_and_keys_are_stable():
    few = sweep.expand(_study(MC, n_samples=2))
    more = sweep.expand(_study(MC, n_samples=5))
    assert [p.key for p in few] == [p.key for p in more[:len(few)]]
    assert len({p.seed for p in more}) == 5
    other_seed = sweep.expand(_study(MC, seed=12))
    assert not {p.key for p in other_seed} & {p.key for p in more}
    p = few[0]
    assert dataclasses.replace(p, index=99).key == p.key
    assert dataclasses.replace(p, gains={**p.gains, "k_i": 0.02}).key != p.key
    assert p.code == sweep.code_version() and len(p.code) == 12
    assert dataclasses.replace(p, code="0" * 12).key != p.key


def test_a_worker_with_other_sources_refuses_the_point():
    p = dataclasses.replace(sweep.expand(_study(MC, n_samples=1))[0], code="0" * 12)
    row = sweep.run_point(p)
    assert row["status"] == "error" and "differ" in row["error"]


def test_random_axes_stay_inside_their_ranges():
    doc = {"study": {"name": "r", "plant": "linear", "n_samples": 50,
                     "scenarios": ["sine-0.5hz"], "controllers": ["dfismc"]},
           "random": {"gains": {"alpha": {"uniform": [0.5, 0.9]},
                                "k_i": {"loguniform": [0.001, 1.0]}},
                      "model": {"d": {"choice": [20, 22, 24]}}}}
    pts = sweep.expand(sweep.parse_spec(doc))
    alpha = np.array([p.gains["alpha"] for p in pts])
    k_i = np.array([p.gains["k_i"] for p in pts])
    assert alpha.min() >= 0.5 and alpha.max() <= 0.9 and np.ptp(alpha) > 0.2
    assert k_i.min() >= 0.001 and k_i.max() <= 1.0
    assert {p.model["d"] for p in pts} == {20, 22, 24}


# -- running ---------------------------------------------------------------------------
def test_local_dask_and_serial_give_identical_results(tmp_path):
    study = _study(MC)
    serial = sweep.run_study(study, tmp_path / "serial", executor="serial")
    local = sweep.run_study(study, tmp_path / "local", executor="local", workers=2)
    threads = sweep.run_study(study, tmp_path / "dask-threads", executor="dask", workers=2,
                              dask_processes=False)
    procs = sweep.run_study(study, tmp_path / "dask-procs", executor="dask", workers=1)
    assert serial.computed == local.computed == threads.computed == procs.computed == 6
    # the worker process's tasks held two points each, their rows in point order all the same
    assert points_per_task(6, 1) == 2
    ref = _strip(serial.rows)
    assert ref == _strip(local.rows) == _strip(threads.rows) == _strip(procs.rows)
    assert all(r["status"] != "error" for r in ref)
    assert all(math.isfinite(r["rmste_deg"]) for r in ref)
    # and the file holds what was returned
    back = {r["key"]: r for r in sweep.read_points(local.path)}
    assert _strip([back[r["key"]] for r in local.rows]) == ref


class _Interrupt:
    """Runner that counts its calls and interrupts the study after ``stop`` of them."""

    def __init__(self, stop=None):
        self.calls = 0
        self.stop = stop

    def __call__(self, point):
        if self.stop is not None and self.calls == self.stop:
            raise KeyboardInterrupt
        self.calls += 1
        return sweep.run_point(point)


def test_resume_after_an_interruption_skips_finished_points(tmp_path):
    study = _study(GRID)
    n = len(sweep.expand(study))
    first = _Interrupt(stop=2)
    with pytest.raises(KeyboardInterrupt):
        sweep.run_study(study, tmp_path, executor="serial", runner=first)
    assert first.calls == 2
    assert len(sweep.read_points(tmp_path / sweep.POINTS_FILE)) == 2
    # a line cut short by the interruption is ignored and its point run again
    with (tmp_path / sweep.POINTS_FILE).open("a") as f:
        f.write("deadbeef,7,0,sine-0.5hz,dfi")
    again = _Interrupt()
    result = sweep.run_study(study, tmp_path, executor="serial", runner=again)
    assert again.calls == n - 2 and result.computed == n - 2 and result.skipped == 2
    fresh = sweep.run_study(study, tmp_path / "fresh", executor="serial")
    assert _strip(result.rows) == _strip(fresh.rows)
    # a third run has nothing left to do
    idle = _Interrupt()
    sweep.run_study(study, tmp_path, executor="serial", runner=idle)
    assert idle.calls == 0
    with (tmp_path / sweep.POINTS_FILE).open() as f:
        assert sum(1 for _ in csv.reader(f)) == 1 + n + 1  # header, points, the cut line


def test_extending_a_study_runs_only_the_new_draws(tmp_path):
    sweep.run_study(_study(MC, n_samples=2), tmp_path, executor="local", workers=2)
    more = sweep.run_study(_study(MC, n_samples=3), tmp_path, executor="local", workers=2)
    assert (more.skipped, more.computed) == (4, 2)


def test_a_failing_point_is_recorded_and_the_rest_finish(tmp_path, monkeypatch):
    real = sweep_runner.track

    def flaky(spec, **kw):
        if spec.controller == "dsmc" and spec.gains["lam"] == 0.3:
            raise RuntimeError("valve stuck")
        if spec.controller == "dfismc" and spec.gains["k_i"] == 1.0 and \
                spec.gains["alpha"] == 0.9:
            raise PhysicsError("joint angle is not finite")
        return real(spec, **kw)

    monkeypatch.setattr(sweep_runner, "track", flaky)  # inherited by the forked workers
    study = _study(GRID)
    result = sweep.run_study(study, tmp_path, executor="local", workers=2)
    by = {r["status"]: [] for r in result.rows}
    for r in result.rows:
        by[r["status"]].append(r)
    assert len(by["error"]) == 1 and "RuntimeError: valve stuck" in by["error"][0]["error"]
    assert math.isnan(by["error"][0]["rmste_deg"])
    assert any("PhysicsError" in r["error"] for r in by["diverged"])
    assert sum(math.isfinite(r["rmste_deg"]) for r in result.rows) == len(result.rows) - 2
    # errors are final unless asked: a resume skips them, --retry-failed runs them again
    monkeypatch.setattr(sweep_runner, "track", real)
    again = _Interrupt()
    sweep.run_study(study, tmp_path, executor="serial", runner=again)
    assert again.calls == 0
    retry = sweep.run_study(study, tmp_path, executor="serial", runner=again,
                            retry_failed=True)
    assert again.calls == 1
    assert [r["status"] for r in retry.rows].count("error") == 0


def test_a_results_file_of_another_study_is_refused(tmp_path):
    sweep.run_study(_study(MC, n_samples=1), tmp_path, executor="serial")
    with pytest.raises(ConfigError, match="different study"):
        sweep.run_study(_study(GRID), tmp_path, executor="serial")


def test_status_rules():
    ok = {"rmste_deg": 1.0, "ref_rms_deg": 14.1, "sat_frac": 0.1}
    assert sweep_runner._classify(ok) == "ok"
    assert sweep_runner._classify({**ok, "sat_frac": 0.9}) == "saturated"
    assert sweep_runner._classify({**ok, "rmste_deg": 15.0, "sat_frac": 0.9}) == "diverged"
    assert sweep_runner._classify({**ok, "rmste_deg": math.nan}) == "diverged"


def test_plant_parameters_reach_the_plant():
    pytest.importorskip("mujoco")
    params = sweep_runner._plant_params({"load_kg": 2.5, "p0_mpa": 0.3, "transport_delay_s": 0.05,
                                  "valve_tau_s": 0.02, "hysteresis_scale": 0.0})
    from pamsim.plant import PlantParams

    base = PlantParams()
    assert params.transport_delay_s == 0.05 and params.hysteresis_scale == 0.0
    assert params.valve_tau_fill_s == 0.02
    assert math.isclose(params.valve_tau_exhaust_s / params.valve_tau_fill_s,
                        base.valve_tau_exhaust_s / base.valve_tau_fill_s)
    assert sweep_runner._plant_params({"load_kg": 1.0}) is None


def test_one_cycle_on_the_mujoco_plant_with_swept_plant_parameters():
    pytest.importorskip("mujoco")
    from controllers import PAPER_MODEL

    doc = {"study": {"name": "mj", "plant": "mujoco", "cycles": 1, "warmup_cycles": 0,
                     "scenarios": ["sine-0.5hz"], "controllers": ["dfismc"]},
           "grid": {"plant": {"p0_mpa": [0.2, 0.4], "load_kg": [2.5]}}}
    pts = sweep.expand(sweep.parse_spec(doc), nominal_model=PAPER_MODEL)
    rows = [sweep.run_point(p) for p in pts]
    assert [r["status"] for r in rows] != ["error"] * 2, rows[0]["error"]
    assert all(r["error"] == "" for r in rows)
    assert rows[0]["rmste_deg"] != rows[1]["rmste_deg"]  # P0 made a difference


# -- report ----------------------------------------------------------------------------
def test_summary_statistics():
    rows = [{"scenario": "s", "controller": "dfismc", "rmste_deg": float(v), "mte_deg": 2.0 * v,
             "status": st} for v, st in zip(range(1, 11), ["ok"] * 8 + ["diverged", "error"],
                                            strict=True)]
    rows[-1]["rmste_deg"] = math.nan
    (s,) = sweep.summarize(rows)
    assert s["n"] == 10 and s["n_error"] == 1
    assert s["rmste_median_deg"] == 5.0  # median of 1..9
    assert math.isclose(s["rmste_p90_deg"], np.percentile(np.arange(1, 10), 90))
    assert s["frac_diverged"] == 0.1 and s["frac_saturated"] == 0.0


def test_report_figures_and_doc_block(tmp_path):
    study = _study(GRID)
    result = sweep.run_study(study, tmp_path / "grid", executor="serial")
    doc = tmp_path / "doc.md"
    doc.write_text("intro\n<!-- sweep-report:begin grid-small -->\nold\n"
                   "<!-- sweep-report:end grid-small -->\nafter\n")
    rep = sweep.write_report(study, result.rows, tmp_path / "grid", fig_dir=tmp_path / "img",
                             doc=doc, command="pamsim sweep x")
    assert set(rep["figures"]) == {"rmste", "stability"}  # no pairs: gains differ per law
    for p in rep["figures"].values():
        assert p.stat().st_size > 10_000 and p.parent == tmp_path / "img"
    text = doc.read_text()
    assert text.startswith("intro\n") and text.endswith("after\n") and "old" not in text
    assert "| sine-0.5hz | DFISMC | 4 |" in text and "img/grid-small_stability.png" in text
    assert (tmp_path / "grid" / "summary.csv").exists()

    mc = _study(MC)
    res = sweep.run_study(mc, tmp_path / "mc", executor="serial")
    rep = sweep.write_report(mc, res.rows, tmp_path / "mc")
    assert set(rep["figures"]) == {"rmste", "pairs"}
    assert len(sweep_report._pairs(mc, res.rows)) == 3
    assert "design models drawn from Table 2" in (tmp_path / "mc" / "summary.md").read_text()


def test_command_runs_resumes_and_checks(tmp_path, capsys):
    from pamsim.cli import main

    spec = tmp_path / "s.toml"
    spec.write_text(tomllib_dump(MC))
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--executor", "serial"]) == 0
    captured = capsys.readouterr()
    assert "| sine-0.5hz | DFISMC | 3 |" in captured.out and "6 points run" in captured.err
    assert main(["sweep", str(spec), "--out", str(out), "--executor", "serial"]) == 0
    assert "0 points run, 6 reused" in capsys.readouterr().err
    assert main(["sweep", str(spec), "--check"]) == 0
    assert "6 points" in capsys.readouterr().out


def tomllib_dump(doc) -> str:
    import tomli_w

    text = tomli_w.dumps(doc)
    assert tomllib.loads(text) == doc
    return text


def test_report_of_a_study_where_every_point_failed(tmp_path):
    study = _study(MC, n_samples=2)
    result = sweep.run_study(study, tmp_path, executor="serial",
                             runner=lambda p: {"status": "error", "error": "boom"})
    rep = sweep.write_report(study, result.rows, tmp_path)
    assert [s["n_error"] for s in rep["summary"]] == [2, 2]
    assert "4 point(s) failed; first: `boom`" in (tmp_path / "summary.md").read_text()


# -- the controller forms ----------------------------------------------------------------
#: pi-smith's gain on a grid, DSMC as a Python class with its options in a table
FORMS = {
    "study": {"name": "forms", "plant": "linear", "cycles": 1, "warmup_cycles": 0,
              "scenarios": ["sine-0.5hz"],
              "controllers": ["dsmc", "pi-smith", "python:controllers:DSMC"]},
    "grid": {"gains": {"kp": [0.02, 0.04]}},
    "controller": {"python:controllers:DSMC": {"gain": ["lam=0.1"]},
                   "dsmc": {"gain": {"lam": 0.1}}},
}


def test_a_study_names_controllers_as_the_command_line_does():
    study = sweep.parse_spec(FORMS, source="forms.toml")
    assert study.controllers == ("dsmc", "pi-smith", "python:controllers:DSMC")
    assert sweep.GAIN_KEYS["kp"] == "pi-smith" and sweep.GAIN_KEYS["tau_c_s"] == "pi-smith"
    pts = sweep.expand(study)
    assert [p.controller for p in pts].count("pi-smith") == 2  # only pi-smith crosses kp
    assert {p.gains["kp"] for p in pts if p.controller == "pi-smith"} == {0.02, 0.04}
    py = next(p for p in pts if p.controller.startswith("python:"))
    assert py.gains == {"lam": 0.1} and py.fmu_map == {}
    rows = {p.controller + str(p.gains.get("kp", "")): sweep.run_point(p) for p in pts}
    assert all(r["status"] == "ok" for r in rows.values()), rows
    # the Python class is the built-in law: the same run
    assert rows["python:controllers:DSMC"]["rmste_deg"] == rows["dsmc"]["rmste_deg"]
    # the limits are known for both (a Python law's own u_min, u_max, passed through)
    assert 0.0 <= rows["pi-smith0.02"]["sat_frac"] < 0.05
    assert rows["python:controllers:DSMC"]["sat_frac"] == rows["dsmc"]["sat_frac"]


@pytest.mark.parametrize(("change", "named"), [
    ({"controller": {"dfismc": {"gain": ["alpha=0.5"]}}}, "not in study.controllers"),
    ({"controller": {"dsmc": {"gains": ["lam=0.5"]}}}, "takes gain, fmu-map, fmu-param"),
    ({"controller": {"dsmc": {"preview": 3}}}, "--preview is the reference lead"),
    ({"controller": {"dsmc": {"fmu-map": "y=a,ref=b,u=c"}}}, "--fmu-map applies to fmu:PATH"),
    ({"controller": {"python:controllers:DSMC": {"gain": ["lam"]}}}, "--gain takes KEY=VALUE"),
    ({"grid": {"gains": {"ti_s": [0.0, 0.1]}}}, "ti_s must be > 0"),
    ({"grid": {"gains": {"feedforward": [0.5, 2.0]}}}, "feedforward must be in [0, 1]"),
])
def test_bad_controller_options_name_the_controller(change, named):
    doc = {**FORMS, **change}
    with pytest.raises(ConfigError) as info:
        sweep.parse_spec(doc, source="forms.toml")
    assert named in str(info.value) and "forms.toml" in str(info.value)


def test_only_the_papers_laws_have_retuned_gains_in_a_study():
    with pytest.raises(ConfigError, match="controller 'pi-smith': retuned gains need a "
                                          "built-in law of the paper"):
        _study(FORMS, gains="retuned")


def test_the_plan_counts_the_points_without_drawing_them():
    from controllers import PAPER_MODEL
    from pamsim.sweeps.plan import CONFIRM_POINTS, check_plan, count_points, plan

    studies = [sweep.load_spec(EXAMPLES / name)
               for name in ("sweep_montecarlo.toml", "sweep_gains.toml")]
    for study in [*studies, _study(GRID), _study(MC)]:
        assert count_points(study) == len(sweep.expand(study, nominal_model=PAPER_MODEL))
    big = _study({"study": {"name": "big", "plant": "linear", "scenarios": ["sine-0.5hz"],
                            "controllers": ["dsmc"]},
                  "grid": {"gains": {"lam": {"linspace": [0.01, 1.0, CONFIRM_POINTS + 1]}}}})
    p = plan(big, 2)
    assert p.points == CONFIRM_POINTS + 1 and p.periods == p.points * p.longest_run
    with pytest.raises(ConfigError, match="--yes"):
        check_plan(big, p)
    check_plan(big, p, yes=True)


def test_the_design_model_is_identified_once_per_plant_and_read_back(tmp_path, monkeypatch):
    from controllers import PAPER_MODEL
    from pamsim.plant.params import PlantParams
    from pamsim.sweeps import points

    calls = []

    def identify(kind, params):
        calls.append(params)
        return dataclasses.replace(PAPER_MODEL, d=20 + len(calls))

    monkeypatch.setenv("PAMSIM_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(points, "design_model", identify)
    first = points.design_model_cached("mujoco", None)
    assert points.design_model_cached("mujoco", None) == first and len(calls) == 1
    other = points.design_model_cached("mujoco", PlantParams(transport_delay_s=0.1))
    assert other != first and len(calls) == 2  # another plant: identified on its own
    for f in (tmp_path / "design").iterdir():  # a file others may write is not trusted
        f.chmod(0o666)
    assert points.design_model_cached("mujoco", None).d == 23 and len(calls) == 3
    assert points.design_model_cached("mujoco", None).d == 23 and len(calls) == 3
