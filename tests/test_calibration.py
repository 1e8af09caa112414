"""pamsim.calibration: the fitting jobs above the plant (``plant fit --data`` as one call)."""

from __future__ import annotations

import numpy as np
import pytest

import pamsim
from pamsim.calibration import data_fit
from pamsim.calibration.record_fit import FitResult
from pamsim.identification.signals import paper_experiments
from pamsim.plant import Plant, PlantParams
from pamsim.plant.params_file import load_params


def _csv(path, name: str) -> None:
    """One of the paper's experiments recorded on the plant, as a CSV with u, y, t."""
    exp = next(e for e in paper_experiments() if e.name == name)
    plant = Plant(seed=3)
    u = exp.signal(plant.ts)
    y = np.empty(u.size)
    y[0] = plant.reset()
    for k in range(u.size - 1):
        y[k + 1] = plant.step(float(u[k]))
    np.savetxt(path, np.column_stack([np.arange(u.size) * plant.ts, u, y]), delimiter=",",
               header="time,dp,theta", comments="")


def test_the_data_fit_reads_fits_writes_and_identifies_both(tmp_path, monkeypatch):
    """The pipeline around the fit (the fit itself is tested in test_plant_calibration):
    the records read with their column names, the result written whole, eq. 4
    identified on each record and on the plant driven by it."""
    paths = [tmp_path / "a.csv", tmp_path / "b.csv"]
    _csv(paths[0], "step-0.4mpa")
    _csv(paths[1], "sine-1.0hz")
    seen = {}

    def fit(records, base, *, workers, progress, open_loop):
        seen.update(names=[r.name for r in records], workers=workers, base=base,
                    native=open_loop is data_fit.open_loop)
        progress("fitted")
        return FitResult(PlantParams(), {r.name: 0.01 for r in records}, 1)

    monkeypatch.setattr(data_fit, "fit_records", fit)
    said = []
    doc = pamsim.fit_plant_data(paths, tmp_path / "fit.toml", workers=1, progress=said.append,
                                u_col="dp", y_col="theta", t_col="time")
    assert seen == {"names": ["a.csv", "b.csv"], "workers": 1, "base": None, "native": True}
    assert said[0].startswith("2 record(s)") and said[1] == "fitted"
    assert doc["written"] == str(tmp_path / "fit.toml")
    assert load_params(tmp_path / "fit.toml") == PlantParams()
    assert "written by pamsim plant fit --data (a.csv, b.csv)" in (tmp_path / "fit.toml"
                                                                   ).read_text()
    for row in doc["records"]:
        a, b = row["recorded_model"], row["plant_model"]
        assert sorted(a) == sorted(data_fit.MODEL_KEYS) and row["rms_deg"] == 0.01
        # the record was made on the documented plant, which the fit returned
        assert abs(a["d"] - b["d"]) <= 1 and a["dc_gain"] == pytest.approx(b["dc_gain"],
                                                                         rel=0.1)
    assert set(doc["fitted"]) >= {"transport_delay_s"}
