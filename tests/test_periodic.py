"""The repetitive variant's observer (controllers.periodic): slow offset, periodic memory."""

import math
import re

import numpy as np
import pytest

from controllers import DFISMC, DSMC, PAPER_MODEL, ParameterError, PeriodicObserver
from controllers.observer import DEFAULT_BETA
from controllers.periodic import (
    CELL_SAMPLES,
    GUARD_BETA,
    MAX_CELLS,
    MAX_PERIOD_SAMPLES,
    Q_SIDE,
    bspline_weights,
    guard_weight,
)
from controllers.smc import DEFAULT_REACH, REACH_REPETITIVE
from pamsim.plant import LinearPlant
from pamsim.resources import fmu_source_dir


def test_without_a_period_the_memory_is_off():
    ob = PeriodicObserver(PAPER_MODEL)
    assert ob.cells == 0 and ob.period is None and ob.memory(123) == 0.0
    assert ob.cell_values().size == 0
    ctl = DFISMC(PAPER_MODEL)
    assert isinstance(ctl.observer, PeriodicObserver) and ctl.observer.cells == 0


@pytest.mark.parametrize("period,cells", [(200.0, 13), (250.0, 16), (1000.0, 63),
                                          (10.0, 3), (399.5, 25), (MAX_PERIOD_SAMPLES, 256)])
def test_cells_round_half_up_and_stay_within_the_fixed_array(period, cells):
    ob = PeriodicObserver(PAPER_MODEL, period_samples=period)
    assert ob.cells == cells <= MAX_CELLS
    assert ob.width == period / cells
    assert math.floor(period / CELL_SAMPLES + 0.5) == cells or cells in (3, MAX_CELLS)


@pytest.mark.parametrize("kwargs,word", [
    ({"period_samples": 2.0}, "period"), ({"period_samples": MAX_PERIOD_SAMPLES + 1}, "period"),
    ({"period_samples": math.nan}, "period_samples"), ({"period_samples": 100, "learn": 1.5},
                                                       "learn"),
    ({"period_samples": 100, "leak": -0.1}, "leak"), ({"cell_samples": 0}, "cell_samples"),
    ({"cell_samples": 2.5}, "cell_samples")])
def test_bad_parameters_are_refused(kwargs, word):
    with pytest.raises(ParameterError, match=word):
        PeriodicObserver(PAPER_MODEL, **kwargs)


def test_the_c_core_has_the_same_constants():
    header = (fmu_source_dir() / "pamctl.h").read_text()

    def define(name):
        return float(re.search(rf"#define {name} (\S+)", header).group(1))

    assert define("PAMCTL_MAX_CELLS") == MAX_CELLS
    assert define("PAMCTL_MAX_PERIOD_SAMPLES") == MAX_PERIOD_SAMPLES
    assert define("PAMCTL_Q_SIDE") == Q_SIDE


def test_bspline_read_is_a_smooth_periodic_partition_of_unity():
    for t in np.linspace(0.0, 1.0, 11, endpoint=False):
        assert sum(bspline_weights(t)) == pytest.approx(1.0, abs=1e-15)
    ob = PeriodicObserver(PAPER_MODEL, period_samples=400)
    ob._mem[:] = [1.7] * ob.cells
    assert all(math.isclose(ob.memory(j), 1.7, rel_tol=1e-12) for j in range(-5, 405))
    ob._mem[:] = [0.0] * ob.cells
    ob._mem[3] = 1.0  # one cell raised: a smooth bump, no kink
    m = np.array([ob.memory(j) for j in range(400)])
    assert m.max() == pytest.approx(2.0 / 3.0, abs=0.01)  # the B-spline's peak weight
    assert np.max(np.abs(np.diff(m, 2))) < 4.0 / ob.width**2
    assert ob.memory(17) == ob.memory(17 + 400) == ob.memory(17 - 400)


def test_the_offset_filter_passes_almost_no_white_noise():
    # a one-sample spike of the measurement moves the offset by (1 - beta)^2 at once
    ob = PeriodicObserver(PAPER_MODEL, predictor="hold")
    ob.measure(0.0)
    ob.commit(0.0)
    ob.measure(1.0)
    assert ob.offset == pytest.approx(0.01**2)


def test_a_cell_learns_the_mean_innovation_when_the_phase_leaves_it():
    ob = PeriodicObserver(PAPER_MODEL, predictor="hold", period_samples=64, learn=0.5, leak=0.0)
    w = int(ob.width)  # 4 cells of 16 samples
    for _ in range(w + 1):  # the model stays at rest: the innovation is the measurement
        ob.measure(2.0 if ob._k else 0.0)
        ob.commit(0.0)
    # the first cell saw 0 once and then 2.0: mean 2 (w - 1) / w, half of it learnt
    assert ob.cell_values()[0] == pytest.approx(0.5 * 2.0 * (w - 1) / w)
    assert not ob.cell_values()[1:].any()


def test_reset_clears_the_memory():
    ob = PeriodicObserver(PAPER_MODEL, period_samples=100)
    ob._mem[:] = [3.0] * ob.cells
    ob.reset()
    assert not ob.cell_values().any() and ob._k == 0 and ob._cell == -1


class _DisturbedPlant:
    """The design model as a plant, with a periodic output disturbance on top."""

    def __init__(self, period, amp=3.0):
        self.lin = LinearPlant(PAPER_MODEL, seed=0)
        self.period, self.amp, self.k = period, amp, 0

    def step(self, u):
        y = self.lin.step(u)
        self.k += 1
        w = 2 * math.pi * self.k / self.period
        return y + self.amp * (math.sin(3 * w) + 0.5 * math.cos(2 * w))


def _last_cycle_rmste(ctl, period, cycles=10):
    plant = _DisturbedPlant(period)
    y, err = 0.0, []
    for k in range(cycles * period):
        u = ctl.step(y, 20 * math.sin(2 * math.pi * (k + ctl.preview) / period))
        err.append(20 * math.sin(2 * math.pi * k / period) - y)
        y = plant.step(u)
    e = np.array(err[-period:])
    return float(np.sqrt(np.mean(e * e)))


@pytest.mark.parametrize("cls", [DFISMC, DSMC])
def test_memory_carries_a_periodic_disturbance_across_the_dead_time(cls):
    period = 400  # 0.5 Hz: the disturbance has 1.0 and 1.5 Hz components
    held = _last_cycle_rmste(cls(PAPER_MODEL, variant="delay"), period)
    slow = _last_cycle_rmste(cls(PAPER_MODEL), period)  # the memory off: the slow offset
    learned = _last_cycle_rmste(cls(PAPER_MODEL, period_s=period * PAPER_MODEL.ts), period)
    print(f"\n{cls.__name__}: held {held:.3f}, slow offset {slow:.3f}, memory {learned:.3f} deg")
    rms = 3.0 * math.sqrt(1.25 / 2.0)  # of the disturbance itself
    # held over 110 ms a 1-1.5 Hz disturbance comes back larger than it is; the slow
    # offset leaves it about as it is; the memory removes most of it (the leak and the
    # smoothing, 0.95 x 0.87-0.94 per rewrite at 1-1.5 Hz, leave a fifth to a third)
    assert held > 1.2 * rms
    assert slow == pytest.approx(rms, rel=0.1)
    assert learned < 0.3 * rms < 0.25 * held


def test_the_guard_weight_holds_one_period_then_fades_over_the_second():
    assert guard_weight(0, None) == guard_weight(10**6, None) == 0.0
    assert [guard_weight(k, 100.0) for k in (0, 99, 100, 150, 200, 10**6)] == [
        1.0, 1.0, 1.0, 0.5, 0.0, 0.0]


def test_while_the_memory_is_empty_the_fast_offset_and_the_delay_reach_stand_in():
    period = 100
    ob = PeriodicObserver(PAPER_MODEL, predictor="hold", period_samples=period)
    assert ob.guard == 1.0 and GUARD_BETA == DEFAULT_BETA
    for k in range(3 * period):  # the model at rest, the angle up by 0.3 deg
        ob.measure(0.0 if k == 0 else 0.3)
        w = guard_weight(k, float(period))
        assert ob.guard == w
        blend = w * ob._fast + (1 - w) * ob.offset
        assert ob.p_hat == pytest.approx(blend + ob.memory(k + ob.model.d), abs=1e-12)
        if k == 30:  # the fast offset has followed the 0.3 deg, the slow one not yet
            assert ob._fast == pytest.approx(0.3 * (1 - GUARD_BETA**30), rel=0.2)
            assert ob._fast > 0.25 > 10 * ob.offset
        ob.commit(0.0)
    rep = DFISMC(PAPER_MODEL, period_s=period * PAPER_MODEL.ts)
    for k in range(3 * period):  # the law blends its reaching factor with the same weight
        rep.step(0.0, 1.0)
        w = guard_weight(k, float(period))
        assert rep._rho == w * DEFAULT_REACH + (1 - w) * REACH_REPETITIVE
    assert rep._rho == REACH_REPETITIVE
    # without a period there is no memory to stand in for, and no guard
    assert DFISMC(PAPER_MODEL).observer.guard == 0.0
