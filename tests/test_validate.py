"""The closed-loop validation (pamsim validate): cells, roles, targets, the command."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from pamsim import paper_data
from pamsim.studies import validate as study


def test_the_cells_are_tables_4_and_5_and_only_table_4s_dsmc_column_is_calibration():
    cells = study.CELLS
    assert len(cells) == 24 and len(set(cells)) == 24
    cal = [c for c in cells if c.role == study.CALIBRATION_ROLE]
    assert {(c.controller, c.load_kg) for c in cal} == {("dsmc", 0.0)}
    assert sorted(c.scenario for c in cal) == sorted(paper_data.TABLE4)
    assert all(c.role == study.HELD_OUT_ROLE for c in cells if c not in cal)
    c = next(c for c in cells if c.scenario == "sine-1.0hz" and c.load_kg > 0
             and c.controller == "dfismc")
    assert c.paper_rmste_deg == paper_data.TABLE5["sine-1.0hz"]["dfismc"]["rmste_deg"]


def _rows(ratio_of):
    return [{"scenario": c.scenario, "load_kg": c.load_kg, "controller": c.controller,
             "plant_rmste_deg": ratio_of(c) * c.paper_rmste_deg,
             "paper_rmste_deg": c.paper_rmste_deg, "ratio": ratio_of(c), "role": c.role}
            for c in study.CELLS]


def test_targets_count_held_out_cells_and_rank_the_laws_row_by_row():
    # DFISMC at the paper's figure everywhere, DSMC 3x off: every DSMC miss is in the
    # loaded (held-out) cells and the unloaded (calibration) ones count for nothing
    rows = _rows(lambda c: 1.0 if c.controller == "dfismc" else 3.0)
    got = {t[0]: t for t in study.targets(rows)}
    assert [t[2] for t in got.values()] == ["12 of 12", "12 of 12", "0 of 6", "12 of 12"]
    assert [t[3] for t in got.values()] == [True, True, False, True]
    # the calibration cells alone cannot spoil a held-out target
    rows = _rows(lambda c: 5.0 if c.role == study.CALIBRATION_ROLE else 1.2)
    assert study.targets(rows)[2][2] == "6 of 6"
    # one DFISMC cell at 1.6x: outside 0.67-1.5x, inside 2x
    rows = _rows(lambda c: 1.6 if (c.scenario, c.load_kg, c.controller) ==
                 ("gait-4s", 0.0, "dfismc") else 1.0)
    assert [t[2] for t in study.targets(rows)[:2]] == ["11 of 12", "12 of 12"]


def test_markdown_lists_every_cell_with_its_role():
    doc = {"cells": _rows(lambda c: 1.0), "targets": [
        {"target": n, "wanted": w, "plant": g, "met": ok}
        for n, w, g, ok in study.targets(_rows(lambda c: 1.0))]}
    text = study.markdown(doc, "img/x.png")
    assert text.count("| calibration |") == 6 and text.count("| held out |") == 18
    assert "![" in text and "missed" not in text


@pytest.mark.slow
def test_validate_command_prints_the_json_contract(tmp_path):
    png = tmp_path / "v.png"
    proc = subprocess.run([sys.executable, "-m", "pamsim", "validate", "--json", "--png",
                           str(png), "--workers", "2"], capture_output=True, text=True)
    doc = json.loads(proc.stdout)
    assert [tuple(r) for r in doc["cells"]] == [study.CELL_KEYS] * 24
    assert sum(r["role"] == "calibration" for r in doc["cells"]) == 6
    for r in doc["cells"]:
        assert r["ratio"] == pytest.approx(r["plant_rmste_deg"] / r["paper_rmste_deg"])
    assert [t["target"] for t in doc["targets"]] == [t[1] for t in study.TARGETS]
    assert proc.returncode == (0 if all(t["met"] for t in doc["targets"]) else 1)
    assert doc["protocol"] == {"variant": "delay", "gains": "table3", "cycles": 10,
                               "warmup_cycles": 0}
    assert png.stat().st_size > 10_000
