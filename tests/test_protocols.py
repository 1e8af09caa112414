"""The loop's protocols: optional members declared once, and a user's object made whole."""

from __future__ import annotations

import math

import numpy as np

from controllers import DFISMC, PAPER_MODEL, PISmith
from pamsim.loop import SimIO, run_loop
from pamsim.plant import LinearPlant
from pamsim.pressure import P0_MPA, P_MAX_MPA
from pamsim.protocols import (
    ACTUATOR_OPTIONAL,
    CONTROLLER_OPTIONAL,
    ActuatorIO,
    Controller,
    as_actuator,
    as_controller,
)
from pamsim.trajectories import sine


class BareController:
    """Only the required members: preview, ts, step, reset."""

    def __init__(self):
        self.preview, self.ts = 0, PAPER_MODEL.ts

    def step(self, y_deg, ref_ahead_deg):
        return 0.01 * (ref_ahead_deg - y_deg)

    def reset(self):
        pass


class BareIO:
    """Only the required members: ts, read, write, close."""

    def __init__(self):
        self.ts, self.closed, self.plant = PAPER_MODEL.ts, False, LinearPlant(PAPER_MODEL)
        self.y = self.plant.reset()

    def read(self):
        return self.y

    def write(self, p_a, p_p):
        self.y = self.plant.step_pressures(p_a, p_p)

    def close(self):
        self.closed = True


def test_the_built_in_laws_are_controllers_with_every_optional_member():
    for law in (DFISMC(PAPER_MODEL), PISmith(PAPER_MODEL)):
        assert isinstance(law, Controller)
        assert all(hasattr(law, m) for m in CONTROLLER_OPTIONAL)
        assert as_controller(law) is law


def test_a_bare_controller_and_actuator_get_the_declared_defaults():
    ctl, io = as_controller(BareController()), as_actuator(BareIO())
    assert ctl.last is None and ctl.name is None and ctl.u_min is None
    ctl.close()  # nothing to free
    assert (io.p0_mpa, io.p_max_mpa, io.pacing, io.timing_stats) == (P0_MPA, P_MAX_MPA,
                                                                       "none", None)
    assert io.extra() == {} and io.write_differential is None and math.isnan(io.last_late_s)
    assert all(hasattr(io, m) for m in ACTUATOR_OPTIONAL)
    assert as_actuator(SimIO(LinearPlant(PAPER_MODEL))).__class__ is SimIO


def test_the_loop_runs_bare_objects_and_keeps_what_they_have():
    bare = BareIO()
    rec = run_loop(BareController(), bare, sine(1.0), 50)
    assert len(rec) == 50 and bare.closed
    assert np.isnan(rec["e_k_deg"]).all()  # no last: those columns are NaN
    with_last = run_loop(DFISMC(PAPER_MODEL), SimIO(LinearPlant(PAPER_MODEL)), sine(1.0), 50)
    assert np.isfinite(with_last["e_k_deg"]).all()


def test_an_actuator_of_the_users_own_keeps_its_optional_members():
    class Extra(BareIO):
        p0_mpa = 0.3

        def extra(self):
            return {"theta_deg": self.y}

    io = as_actuator(Extra())
    assert isinstance(io, ActuatorIO) and io.p0_mpa == 0.3
    rec = run_loop(BareController(), io, sine(1.0), 20)
    assert rec.meta["p0_mpa"] == 0.3 and "theta_deg" in rec.columns

