"""DFISMC and DSMC: the printed law, the three variants, limits, bad input."""

import math
import subprocess
import sys

import numpy as np
import pytest

from controllers import (
    DEFAULT_VARIANT,
    DFISMC,
    DSMC,
    PAPER_MODEL,
    TABLE3,
    VARIANTS,
    DelayObserver,
    MeasurementError,
    PaperObserver,
    ParameterError,
    PeriodicObserver,
    StepInfo,
)
from pamsim.loop import SimIO, run_loop
from pamsim.metrics import of_record
from pamsim.plant import LinearPlant
from pamsim.trajectories import sine

D0 = PAPER_MODEL.replace(d=0)


def closed_loop(ctl, plant, traj, n):
    surfaces = []
    rec = run_loop(ctl, SimIO(plant), traj, n, record_extra=False,
                   on_step=lambda k, row: surfaces.append(row["s_k_deg"]))
    return rec, np.array(surfaces)


@pytest.mark.parametrize("cls", [DFISMC, DSMC])
def test_paper_variant_is_exact_without_dead_time(cls):
    ctl = cls(D0, variant="paper", u_min=-1e6, u_max=1e6)
    assert ctl.preview == 1 and ctl.reach == 0.0
    # the law's own limits are out of the way; so are the plant's valves
    rec, s = closed_loop(ctl, LinearPlant(D0, u_limit_mpa=1e6), sine(0.5, amplitude_deg=2.0),
                         600)
    # S_{k+1} = 0 (reaching law of eq. 21; DSMC: -K_sw sign S_k, so |S| = K_sw at most)
    bound = 1e-9 if cls is DFISMC else TABLE3["k_sw"] * (1 + 1e-9)
    assert np.max(np.abs(s[1:])) < bound
    assert np.all(np.abs(rec["u_mpa"]) < 1e6)  # never limited


def test_paper_variant_diverges_with_the_plants_dead_time():
    # the printed law on a plant with d = 22: S does not reach 0, the input pins at
    # its limits and the tracking error is large (docs/derivation.md, section 3)
    ctl = DFISMC(PAPER_MODEL, variant="paper")
    period = sine(0.5).steps(PAPER_MODEL.ts, 1)
    rec, s = closed_loop(ctl, LinearPlant(PAPER_MODEL), sine(0.5), 4 * period)
    saturated = np.mean(np.abs(rec["u_mpa"]) >= 0.7 - 1e-12)
    assert np.max(np.abs(s[period:])) > 1.0
    assert saturated > 0.5
    assert of_record(rec)["rmste_deg"] > 5.0


def test_default_is_the_repetitive_variant_with_table3_gains():
    ctl = DFISMC()
    assert ctl.model is PAPER_MODEL and ctl.variant == DEFAULT_VARIANT == "repetitive"
    assert isinstance(ctl.observer, PeriodicObserver) and ctl.observer.cells == 0
    assert (ctl.alpha, ctl.k_i) == (0.8, 0.01)
    assert ctl.preview == PAPER_MODEL.d + 1 == 23
    assert (ctl.reach, ctl.observer.beta, ctl.period_s) == (0.97, 0.99, None)
    dsmc = DSMC()
    assert (dsmc.lam, dsmc.k_sw) == (0.1, 1.5e-3)
    assert dsmc.preview == ctl.preview and dsmc.reach == ctl.reach


def test_the_three_variants_keep_their_names_and_defaults():
    assert VARIANTS == ("delay", "paper", "repetitive")  # the order of fmu/pamctl.h's enum
    delay = DFISMC(variant="delay")
    assert type(delay.observer) is DelayObserver
    assert (delay.reach, delay.observer.beta) == (0.9, 0.9)
    paper = DFISMC(variant="paper")
    assert type(paper.observer) is PaperObserver and paper.reach == 0.0
    rep = DSMC(variant="repetitive", period_s=2.0, learn=0.3)
    assert rep.observer.period == pytest.approx(400.0) and rep.observer.learn == 0.3
    # a period reaches only the repetitive variant's memory
    assert not hasattr(DFISMC(variant="delay", period_s=2.0).observer, "period")


@pytest.mark.parametrize("cls", [DFISMC, DSMC])
def test_input_never_leaves_its_limits(cls):
    ctl = cls(PAPER_MODEL, u_min=-0.3, u_max=0.5)
    rng = np.random.default_rng(2)
    for _ in range(2000):
        u = ctl.step(float(rng.normal(0, 40)), float(rng.normal(0, 40)))
        assert -0.3 <= u <= 0.5
        assert isinstance(ctl.last, StepInfo)
        assert ctl.last.u_k == u


@pytest.mark.parametrize("cls", [DFISMC, DSMC])
def test_nonfinite_measurement_raises_and_keeps_state(cls):
    a, b = cls(PAPER_MODEL), cls(PAPER_MODEL)
    for k in range(50):
        a.step(0.1 * k, 0.2 * k)
        b.step(0.1 * k, 0.2 * k)
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(MeasurementError, match="finite"):
            a.step(bad, 1.0)
    for bad in (None, "x", [1.0]):
        with pytest.raises(MeasurementError, match="numbers"):
            a.step(bad, 1.0)
        with pytest.raises(MeasurementError, match="reference"):
            a.step(1.0, bad)
    assert a.step(5.0, 6.0) == b.step(5.0, 6.0)


@pytest.mark.parametrize("cls", [DFISMC, DSMC])
def test_reset_repeats_the_run(cls):
    ctl = cls(PAPER_MODEL)
    seq = [(math.sin(0.01 * k), 2 * math.sin(0.01 * (k + 23))) for k in range(300)]
    first = ctl.run(*zip(*seq, strict=True))
    ctl.reset()
    assert ctl.run(*zip(*seq, strict=True)) == first


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"alpha": 0.0}, "alpha"), ({"alpha": 1.5}, "alpha"), ({"memory_s": 0.001}, "memory_s"),
     ({"k_i": -1.0}, "k_i"), ({"u_min": 1.0, "u_max": 0.0}, "u_min"), ({"variant": "x"}, "variant"),
     ({"reach": 1.0}, "reach"), ({"k_i": math.nan}, "k_i"), ({"period_s": 0.0}, "period_s"),
     ({"period_s": -1.0}, "period_s"), ({"period_s": 0.01}, "period"),
     ({"period_s": math.inf}, "period_s"), ({"learn": 1.5}, "learn"),
     ({"learn": -0.1}, "learn")],
)
def test_dfismc_bad_parameters(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        DFISMC(PAPER_MODEL, **kwargs)


@pytest.mark.parametrize(("kwargs", "name"), [({"k_sw": -1e-3}, "k_sw"), ({"lam": -2.0}, "lam"),
                                               ({"period_s": 200.0}, "period"),
                                               ({"learn": math.nan}, "learn")])
def test_dsmc_bad_parameters(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        DSMC(PAPER_MODEL, **kwargs)


def test_controllers_import_numpy_only():
    code = ("import sys, controllers; bad = [m for m in ('mujoco', 'fmpy', 'scipy', 'rerun', "
            "'pamsim') if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_without_the_disturbance_observer_the_delay_law_regulates_the_smith_prediction():
    """The conventional DSMC of the paper's comparison: no estimate, no p_hat."""
    # the plant's input gain is 0.8 times the model's: a mismatch for both to handle
    plant_model = PAPER_MODEL.replace(b1=0.8 * PAPER_MODEL.b1, b2=0.8 * PAPER_MODEL.b2)
    us = {}
    for flag in (True, False):
        ctl = DSMC(PAPER_MODEL, variant="delay", disturbance_observer=flag)
        assert ctl.disturbance_observer is flag and ctl.preview == PAPER_MODEL.d + 1
        plant, y, us[flag] = LinearPlant(plant_model, seed=0), 0.0, []
        for k in range(800):
            u = ctl.step(y, 5.0 * math.sin(2 * math.pi * (k + ctl.preview) / 400))
            us[flag].append(u)
            if not flag:
                ob = ctl.observer
                assert ctl.last.p_hat_k == 0.0 and ob.theta == 0.0
                # the model output corrected by the mismatch as measured (after the
                # commit the model output of this step is ob.ym.before)
                assert ctl.last.y_pred_k == (ob.ym.before + ob.offset) + ob._y0
            y = plant.step(u)
    assert np.max(np.abs(np.subtract(us[True], us[False]))) > 1e-3


@pytest.mark.parametrize("variant", ["delay", "paper"])
def test_the_observer_switch_changes_the_law(variant):
    runs = {}
    for flag in (True, False):
        ctl = DFISMC(PAPER_MODEL, variant=variant, disturbance_observer=flag)
        runs[flag] = [ctl.step(0.1 * k + (0.5 if k > 50 else 0.0), 1.0) for k in range(200)]
    assert runs[True] != runs[False]


def test_the_repetitive_variant_needs_its_observer():
    with pytest.raises(ParameterError, match="repetitive variant's memory"):
        DSMC(PAPER_MODEL, disturbance_observer=False)
    with pytest.raises(ParameterError, match="disturbance_observer must be True or False"):
        DSMC(PAPER_MODEL, variant="delay", disturbance_observer=0)
