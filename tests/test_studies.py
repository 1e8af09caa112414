"""The paper's studies on the MuJoCo plant (pamsim.studies): track and reproduce, shortened."""

import json

import numpy as np
import pytest

from pamsim.cli import main
from pamsim.errors import ConfigError
from pamsim.laws import make_controller
from pamsim.studies.report import TARGETS, paper_row, targets
from pamsim.studies.reproduce import FIGURES
from pamsim.studies.track import TRACK_KEYS, TrackResult, TrackSpec, design_model, track


@pytest.fixture(scope="module")
def model():
    return design_model("mujoco")


def test_design_model_is_the_multisine_fit_near_table2(model):
    # the calibration's targets, on the model the controllers are designed on
    assert abs(model.d - 22) <= 3
    assert model.dc_gain == pytest.approx(37.3, rel=0.2)
    assert model.wn == pytest.approx(10.3, rel=0.2)
    assert model.zeta == pytest.approx(0.85, abs=0.15)


@pytest.mark.parametrize("controller", ["dfismc", "dsmc"])
@pytest.mark.parametrize("load", [0.0, 2.5])
def test_shortened_scenario_end_to_end(model, controller, load):
    spec = TrackSpec("sine-1.0hz", controller, load, cycles=2, model=model)
    res = track(spec)
    assert isinstance(res, TrackResult)
    doc, rec = res.document, res.record
    assert list(doc) == list(TRACK_KEYS)
    assert doc["sim_s"] == pytest.approx(2.0)
    # scored from the start, as the paper: no warm-up unless one is asked for
    assert len(rec) == 2 * 200 and rec.meta["warmup_steps"] == 0
    warm = track(spec, cycles=1, warmup_cycles=1)
    assert len(warm.record) == 2 * 200 and warm.record.meta["warmup_steps"] == 200
    # tracks: bounded error (the start-up from rest included), never beyond the limits,
    # finite everywhere
    assert 0.0 < doc["rmste_deg"] < 15.0
    assert doc["u_max_mpa"] <= 0.7 + 1e-12
    assert np.all(np.isfinite(rec["theta_deg"]))
    # the plant's true angle and the measured one differ only by the sensor
    assert np.max(np.abs(rec["theta_deg"] - rec["y_deg"])) < 0.5


def test_load_slows_the_loop(model):
    """The load's inertia costs the memoryless law accuracy (the learning law can learn
    much of it back within two cycles, so it is not the one compared)."""
    memoryless = {"variant": "delay"}
    free = track(TrackSpec("sine-0.5hz", "dfismc", 0.0, cycles=2, model=model,
                           gains=memoryless))
    loaded = track("sine-0.5hz", load_kg=2.5, cycles=2, model=model,  # the keyword form
                   gains=memoryless)
    assert loaded.rmste_deg > free.rmste_deg


@pytest.mark.parametrize("engine", ("python", "auto"))
def test_a_reused_plant_runs_as_a_new_one(model, engine):
    """Workers keep their plants (track(..., plants=)): a run on a plant an earlier run
    left behind equals the run on a new plant, noise and all."""
    first = TrackSpec("sine-1.0hz", "dsmc", 2.5, cycles=1, model=model, engine=engine,
                      gains={"variant": "delay"})
    second = TrackSpec("sine-1.0hz", "dfismc", 2.5, cycles=1, model=model, engine=engine)
    plants: dict = {}
    a = track(first, plants=plants)
    b = track(second, plants=plants)
    assert b.plant is a.plant and len(plants) == 1
    fresh = track(second)
    for name, col in fresh.record.columns.items():
        assert np.array_equal(b.record[name], col), name
    track(TrackSpec("sine-1.0hz", "dfismc", 0.0, cycles=1, model=model), plants=plants)
    assert len(plants) == 2  # another load: another plant


def test_track_json_contract(capsys):
    rc = main(["track", "--scenario", "sine-1.0hz", "--controller", "dsmc", "--cycles", "1",
               "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == set(TRACK_KEYS)
    assert doc["scenario"] == "sine-1.0hz" and doc["controller"] == "dsmc"
    assert doc["cycles"] == 1


def test_track_plot_and_csv(tmp_path):
    png, csv = tmp_path / "t.png", tmp_path / "t.csv"
    assert main(["track", "--scenario", "gait-2.5s", "--cycles", "1", "--plot", str(png),
                 "--csv", str(csv)]) == 0
    assert png.stat().st_size > 10_000
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert data.size == 500  # one cycle, scored from the start


def test_bad_controller_and_gains(model):
    with pytest.raises(ConfigError, match="pid"):
        make_controller("pid", model)
    with pytest.raises(ConfigError, match="lam"):
        make_controller("dfismc", model, {"lam": 0.1})
    with pytest.raises(ConfigError, match="does not exist"):
        make_controller("fmu:/nonexistent/DFISMC.fmu", model)
    with pytest.raises(ConfigError, match="load"):
        TrackSpec("sine-0.5hz", load_kg=-1.0).check()


def test_paper_rows_and_targets():
    assert paper_row("sine-1.0hz", "dfismc", 0.0) == {"paper_mte_deg": 8.67,
                                                      "paper_rmste_deg": 1.43}
    assert paper_row("gait-2.5s", "dsmc", 2.5) == {"paper_mte_deg": 5.23,
                                                   "paper_rmste_deg": 1.68}
    rows = []
    for sid, f_rms, s_rms in (("sine-0.2hz", 1.0, 2.0), ("gait-4s", 3.0, 2.0)):
        for ctl, rms in (("dfismc", f_rms), ("dsmc", s_rms)):
            rows.append({"scenario": sid, "controller": ctl, "load_kg": 0.0, "rmste_deg": rms,
                         "chatter_mpa_s": rms, **paper_row(sid, ctl, 0.0)})
    t = targets(rows)
    assert t["rmste_le_dsmc"] == [True, False]
    assert t["rmste_le_2x_paper"] == [True, False]
    assert t["rmste_le_1_5x_paper"] == [True, False]  # 1.0 <= 1.5 x 0.98, 3.0 > 1.5 x 1.04
    assert set(t) == {"pairs", *(key for key, *_ in TARGETS)}
    # the thresholds of the report: of the twelve rows, 10 within 2x, 6 within 1.5x,
    # 10 at most DSMC's RMSTE, 10 below its chattering
    assert [k for _, _, k, _ in TARGETS] == [10, 6, 10, 10]


ROW_KEYS = {"variant", "disturbance_observer", "gains", "cycles", "warmup_cycles",
            "rmste_first_cycle_deg", "rmste_last5_deg", "rmste_cycles_deg"}


@pytest.mark.slow
def test_reproduce_json_contract(tmp_path, capsys):
    rc = main(["reproduce", "--out", str(tmp_path), "--cycles", "2", "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"identification", "rows", "beyond_rows", "wall_s", "sim_s", "runs",
                        "figures"}
    # every figure the report shows, with what drawing it cost (one file each)
    assert sorted(f["name"] for f in doc["figures"]) == sorted(
        [*FIGURES.values(), "fig_validation.png"])
    assert all(f["cpu_s"] > 0 and (tmp_path / "img" / f["name"]).is_file()
               for f in doc["figures"])
    assert set(doc["identification"]) == {"experiments", "mean", "sd", "chosen"}
    # every run it made, with its simulated time: 9 experiments, 120 runs, 2 authorities
    # (and the validation's 24 cells of ten cycles: no 2-cycle run can stand for one)
    assert [sum(r["kind"] == k for r in doc["runs"]) for k in
            ("identification", "tracking", "authority", "validation")] == [9, 120, 2, 24]
    assert doc["sim_s"] == pytest.approx(sum(r["sim_s"] for r in doc["runs"]))
    assert all(r["sim_s"] > 0 and r["engine"] in ("native", "python") for r in doc["runs"])
    # the paper's columns: DFISMC delay with its observer, DSMC delay without one
    assert len(doc["rows"]) == 24
    for row in doc["rows"]:
        assert set(row) == set(TRACK_KEYS) | ROW_KEYS | {"paper_mte_deg", "paper_rmste_deg"}
        assert (row["variant"], row["cycles"], row["warmup_cycles"]) == ("delay", 2, 0)
        assert row["disturbance_observer"] is (row["controller"] == "dfismc")
        assert len(row["rmste_cycles_deg"]) == 2
    # beyond the paper: the learning law beside its memoryless law, and PI-Smith
    beyond = doc["beyond_rows"]
    assert len(beyond) == 36
    assert {(r["controller"], r["variant"]) for r in beyond} == {
        ("dfismc", "repetitive"), ("dsmc", "repetitive"), ("pi-smith", None)}
    for row in beyond:
        assert ROW_KEYS <= set(row) and row["warmup_cycles"] == 0
        assert row["rmste_first_cycle_deg"] == row["rmste_cycles_deg"][0]
        if row["controller"] != "pi-smith":
            paper = next(r for r in doc["rows"] if r["scenario"] == row["scenario"]
                         and r["load_kg"] == row["load_kg"] and r["controller"] == "dfismc")
            if row["controller"] == "dfismc":  # its memoryless law is the paper's column
                assert row["memoryless_rmste_deg"] == paper["rmste_deg"]
    text = (tmp_path / "results.md").read_text()
    assert "Table 4" in text and "Table 5" in text and "Table 2" in text
    assert "scored over 2 cycles (the paper: ten) from the start" in text
    paper_part, beyond_part = text.split("## Beyond the paper", 1)
    assert "PI-Smith" not in paper_part and "PI-Smith" in beyond_part
    full = json.loads((tmp_path / "results.json").read_text())
    assert {(r["controller"], r["variant"], r["disturbance_observer"])
            for r in full["variant_rows"]} == {("dfismc", "paper", True), ("dsmc", "paper", True),
                                               ("dsmc", "delay", True)}
    assert all(ROW_KEYS <= set(r) for r in full["variant_rows"] + full["retuned_rows"])
    for name in ("fig2_identification", "fig4_sines_noload", "fig9_metrics_load",
                 "figv_errors_load", "figv_bars_noload", "figl_learning_curves",
                 "figl_traces_load"):
        assert (tmp_path / "img" / f"{name}.png").stat().st_size > 10_000


def _rows(value=1.0):
    """Rows per role as reproduce collects them, with made-up numbers."""
    from pamsim.studies import beyond
    from pamsim.studies.reproduce import ROLES
    from pamsim.studies.track import LOADS_KG
    from pamsim.trajectories import SCENARIOS

    rows = {}
    for i, (role, (_, laws)) in enumerate(ROLES.items()):
        rows[role] = []
        for s in SCENARIOS:
            for ld in LOADS_KG:
                for c, extra in laws.items():
                    rms = value * (1 + i)
                    row = {"scenario": s, "controller": c, "load_kg": ld, "mte_deg": 2 * rms,
                           "rmste_deg": rms, "chatter_mpa_s": 0.5, "rmste_first_cycle_deg": rms,
                           "rmste_last5_deg": rms, "rmste_cycles_deg": [rms] * 10,
                           "variant": extra.get("variant", "repetitive")}
                    if c != "pi-smith":
                        row.update(paper_row(s, c, ld))
                    rows[role].append(row)
    rows["beyond"] = beyond.beyond_rows(rows)
    return rows


def test_the_printed_law_stands_beside_the_papers_columns():
    from pamsim.studies import variants

    rows = _rows()
    figures = {k: f"{k}.png" for k in variants.FIGURES}
    md = variants.markdown(rows, figures)
    tables = [ln for ln in md.splitlines() if ln.startswith("| scenario |")]
    assert len(tables) == 6  # MTE, RMSTE and chattering, per load
    cols = [c.strip() for c in tables[1].strip("|").split("|")]
    assert cols == ["scenario", "DSMC paper", "DSMC printed", "DSMC delay, no observer",
                    "DSMC delay + observer", "DFISMC paper", "DFISMC printed", "DFISMC delay"]
    first = [ln for ln in md.splitlines() if ln.startswith("| sine-0.2hz |")][1]
    # the roles' made-up RMSTEs: paper 1, observer 2, printed 3
    assert first.split("|")[3:6] == [" 3.00 ", " 1.00 ", " 2.00 "]
    assert "repetitive" not in md  # the learning law is beyond the paper
    assert all(f"({name})" in md for name in figures.values())


def test_the_report_keeps_the_paper_columns_and_what_is_beyond_apart():
    from pamsim.studies.report import results_markdown

    rows = _rows()
    tuned = {"description": "", "dfismc": {"alpha": 0.8}, "dsmc": {"lam": 0.1}}
    meta = {"command": "test", "version": "0", "wall_s": 0.0, "workers": 1, "cycles": 10,
            "warmup_cycles": 0}
    figures = {k: f"{k}.png" for k in FIGURES}
    md = results_markdown("ident", rows, tuned, meta, figures)
    assert "scored over 10 cycles from the start" in md and "warm-up" not in md.split("##")[0]
    paper_part, beyond_part = md.split("## Beyond the paper", 1)
    assert "PI-Smith" not in paper_part and "PI-SMITH" not in paper_part
    assert "`disturbance_observer=False`" in paper_part
    tables = [ln for ln in paper_part.splitlines() if ln.startswith("| scenario | MTE DSMC")]
    assert len(tables) == 2 and tables[0].endswith("chatter DSMC + observer [MPa/s] |")
    # the learning law's table: learning / memoryless / ratio per law, then PI-Smith
    head = next(ln for ln in beyond_part.splitlines() if ln.startswith("| scenario |"))
    assert [c.strip() for c in head.strip("|").split("|")] == [
        "scenario", "DFISMC learning", "DFISMC memoryless", "ratio", "DSMC learning",
        "DSMC memoryless", "ratio", "PI-Smith"]
    line = next(ln for ln in beyond_part.splitlines() if ln.startswith("| sine-0.2hz |"))
    # learning 4 against memoryless 1 (DFISMC's is the paper's column), PI-Smith 5
    assert line.startswith("| sine-0.2hz | 4.00 / 4.00 / 4.00 | 1.00 / 1.00 / 1.00 | "
                           "4.00 / 4.00 |")
    assert line.endswith("| 5.00 / 5.00 / 5.00 |")
    assert "| RMSTE <= the memoryless law's in >= 12 of 12 | 0 of 12 | missed |" in beyond_part
    warm = results_markdown("ident", rows, tuned, {**meta, "warmup_cycles": 1}, figures)
    assert "1 warm-up cycle(s)" in warm and "not the paper's protocol" in warm


def test_learning_targets_count_against_the_memoryless_law():
    from pamsim.studies.beyond import LEARNING_TARGETS, learning_targets

    rows = _rows()
    beyond = rows["beyond"]
    for r in beyond:
        if r["controller"] == "dfismc":
            r["rmste_deg"] = 0.5 * r["memoryless_rmste_deg"]
            r["rmste_last5_deg"] = 0.3 * r["memoryless_rmste_last5_deg"]
    beyond[0]["rmste_deg"] = 1.1 * beyond[0]["memoryless_rmste_deg"]  # one row worse
    t = learning_targets(beyond, "dfismc")
    assert [need for _, _, need in LEARNING_TARGETS] == [12, 10, 10]
    assert sum(t["never_worse"]) == 11 and sum(t["rmste_le_0_6x"]) == 11
    assert sum(t["last5_le_0_35x"]) == 12


def test_no_warm_up_by_default_anywhere():
    import inspect

    from pamsim.cli import build_parser
    from pamsim.studies.reproduce import reproduce
    from pamsim.studies.track import DEFAULT_WARMUP_CYCLES
    from pamsim.sweeps.spec import Study, parse_spec

    assert DEFAULT_WARMUP_CYCLES == 0
    assert TrackSpec("sine-0.5hz").warmup_cycles == 0
    assert inspect.signature(reproduce).parameters["warmup_cycles"].default == 0
    parser = build_parser()
    for argv in (["track", "--scenario", "sine-0.5hz"], ["reproduce"]):
        assert parser.parse_args(argv).warmup_cycles == 0
    assert Study.__dataclass_fields__["warmup_cycles"].default == 0
    study = parse_spec({"study": {"name": "w", "plant": "linear", "scenarios": ["sine-0.5hz"]}})
    assert study.warmup_cycles == 0
