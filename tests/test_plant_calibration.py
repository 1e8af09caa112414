"""Calibration of the plant (pamsim.calibration.evidence, record_fit, params_file): against the
paper's evidence, from recorded experiments, and the parameter file's checks."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from pamsim.calibration.evidence import FITTED
from pamsim.calibration.record_fit import Record, check_records, fit_records, simulate
from pamsim.errors import ConfigError, DataError
from pamsim.fmi.native import native_library, open_loop
from pamsim.identification.estimator import fit_sopdt
from pamsim.identification.signals import paper_experiments, sine_input
from pamsim.plant import Plant, PlantParams
from pamsim.plant.params_file import load_params, save_params

#: How the round trip moves each fitted parameter (up to +-20 %), and the delay.
#: k's rise moves the muscles' free contraction steeply (1 % is about 0.6 deg of slack
#: at P0), so it and its pressure scale move less than the others.
PERTURBATION = {"tondu_k_rise": 1.01, "tondu_k_pressure_mpa": 1.05,
                "return_stiffness_nm_per_rad": 1.15, "link_mass_kg": 0.82,
                "joint_damping_nms_per_rad": 1.18, "muscle_damping_ns_per_m_mpa": 0.85,
                "tanh_friction_nm": 0.85, "hysteresis_frac": 1.2}
PERTURBED_DELAY_S = 0.105  # from 98 ms: +7 %, a whole number of 1 ms steps


def _perturbed() -> PlantParams:
    base = PlantParams()
    ch = {"transport_delay_s": PERTURBED_DELAY_S}
    for k, f in PERTURBATION.items():
        v = getattr(base, k)
        ch[k] = tuple(e * f for e in v) if isinstance(v, tuple) else v * f
    return dataclasses.replace(base, **ch)


def _record(params: PlantParams, name: str, u: np.ndarray, seed: int = 7) -> Record:
    plant = Plant(params=params, seed=seed)  # sensor noise on
    y = open_loop(plant, u)  # the native rig, equal to the loop below (test_native)
    if y is None:
        y = np.empty(u.size)
        y[0] = plant.reset()
        for k in range(u.size - 1):
            y[k + 1] = plant.step(float(u[k]))
    return Record(name, plant.ts, y, u=u)


def _records(params: PlantParams) -> list[Record]:
    """Section 2.2-style records: two steps, a 0.2 MPa sine, the multisine, and one
    larger sine that reaches the speeds where the joint friction is Coulomb-like."""
    ts = Plant().ts
    exps = {e.name: e for e in paper_experiments()}
    out = [_record(params, n, exps[n].signal(ts))
           for n in ("step-0.4mpa", "step-0.8mpa", "sine-1.0hz", "multisine")]
    out.append(_record(params, "sine-0.8hz-0.5mpa", sine_input(ts, 5.0, 0.8, amplitude_mpa=0.5)))
    return out


@pytest.mark.slow
def test_records_of_a_perturbed_plant_are_fitted_back():
    native_library()  # records and evaluations on the native rig where it is built (here)
    true = _perturbed()
    records = _records(true)
    result = fit_records(records, PlantParams(), workers=2, open_loop=open_loop)
    for name in (*PERTURBATION, "transport_delay_s"):
        got, want = getattr(result.params, name), getattr(true, name)
        got, want = (got[0], want[0]) if isinstance(got, tuple) else (got, want)
        print(f"{name}: fitted {got:.5g}, true {want:.5g} ({100 * (got / want - 1):+.2f} %)")
        assert got == pytest.approx(want, rel=0.05), name
    for r in records:
        assert result.rms_deg[r.name] < 0.05  # the sensor's noise, about 0.034 deg rms
        rec = fit_sopdt(r.u, r.y, r.ts).model
        sim = fit_sopdt(r.u, simulate(result.params, r, open_loop), r.ts).model
        assert abs(sim.d - rec.d) <= 1, r.name
        assert sim.dc_gain == pytest.approx(rec.dc_gain, rel=0.03), r.name
        assert sim.wn == pytest.approx(rec.wn, rel=0.05), r.name
        assert sim.zeta == pytest.approx(rec.zeta, abs=0.05), r.name


def _fake(name="r", n=800, ts=0.005, u_amp=0.2, y_amp=5.0) -> Record:
    k = np.arange(n)
    return Record(name, ts, y_amp * np.sin(0.02 * k), u=u_amp * np.sin(0.02 * k))


@pytest.mark.parametrize("record,match", [
    (_fake(ts=0.001), r"sampled every 0.001 s; the plant runs at 0.005 s"),
    (_fake(n=100), r"lasts 0.5 s; at least 2 s"),
    (_fake(u_amp=0.005), r"too little excitation: its input spans 0.01 MPa"),
    (_fake(y_amp=0.1), r"the joint moved only 0.2 deg"),
])
def test_unusable_records_are_refused_before_fitting(record, match):
    with pytest.raises(DataError, match=match):
        check_records([_fake("good"), record])


def test_bad_records_through_the_command_line(tmp_path):
    path = tmp_path / "short.csv"
    t = np.arange(100) * 0.005
    np.savetxt(path, np.column_stack([t, 0.1 * np.sin(t), np.sin(t)]), delimiter=",",
               header="t,u,y", comments="")
    proc = subprocess.run([sys.executable, "-m", "pamsim", "plant", "fit", "--data", str(path),
                           "--out", str(tmp_path / "p.toml")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "record 'short.csv' lasts 0.5 s" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "p.toml").exists()


def test_a_rig_log_is_a_record_its_pressures_replayed(tmp_path):
    """A dry-run log of pamsim rig run: replaying its commanded pressures on the same
    plant gives its angle back to the sensor's noise."""
    from pathlib import Path

    from pamsim.calibration.record_fit import load_record

    log = tmp_path / "run.csv"
    examples = Path(__file__).resolve().parent.parent / "examples"
    proc = subprocess.run([sys.executable, "-m", "pamsim", "rig", "run", "--config",
                           str(examples / "rig.toml"), "--scenario", "sine-1.0hz",
                           "--cycles", "2", "--dry-run", "--no-pacing", "--plant", "physics",
                           "--log", str(log)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rec = load_record(log)
    assert rec.u is None and rec.p_a is not None and rec.n == 400
    check_records([rec])
    err = simulate(PlantParams(), rec) - (rec.y - rec.rest_deg)
    assert np.sqrt(np.mean(err ** 2)) < 0.1


@pytest.mark.parametrize("line,match", [
    ("link_mas_kg = 9.0", r"unknown plant parameter 'link_mas_kg' = 9.0 \(did you mean "
                          r"'link_mass_kg'\?\)"),
    ("link_mass_kg = -1.0", r"link_mass_kg must be >= 0, got -1.0"),
    ("tanh_friction_nm = -0.5", r"tanh_friction_nm must be >= 0, got -0.5"),
    ("joint_damping_nms_per_rad = -2", r"joint_damping_nms_per_rad must be >= 0"),
    ("joint_damping_nms_per_rad = nan", r"joint_damping_nms_per_rad must be finite, got nan"),
    ('link_mass_kg = "heavy"', r"link_mass_kg must be a number, got 'heavy'"),
    ("transport_delay_s = 0.0905", r"transport_delay_s = 0.0905 s is not a whole number of "
                                   r"physics steps"),
    ("return_linear_share = 1.5", r"return_linear_share is a share of the spring"),
    ("hysteresis_preslip_m = 0.001", r"hysteresis_preslip_m must be a non-empty list"),
])
def test_a_bad_parameter_file_names_the_key_and_the_value(tmp_path, line, match):
    path = tmp_path / "p.toml"
    path.write_text(f"[plant]\n{line}\n")
    with pytest.raises(ConfigError, match=match):
        load_params(path)


def test_parameter_file_round_trip(tmp_path):
    p = _perturbed()
    keys = [*(f[0] for f in FITTED), "transport_delay_s"]
    back = load_params(save_params(p, tmp_path / "p.toml", keys=keys, header="a test"))
    assert back == p
    assert (tmp_path / "p.toml").read_text().startswith("# a test\n[plant]\n")


@pytest.mark.slow
def test_plant_fit_check_meets_every_target_on_the_defaults():
    proc = subprocess.run([sys.executable, "-m", "pamsim", "plant", "fit", "--check"],
                          capture_output=True, text=True)
    print(proc.stdout)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "MISSED" not in proc.stdout and proc.stdout.count(" ok") == 24
