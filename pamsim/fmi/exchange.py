"""The closed loop under a co-simulation master's exchange: Gauss-Seidel or Jacobi.

pamsim's own loop (:func:`pamsim.loop.run_loop`) computes u_k from y_k and applies it
over [t_k, t_(k+1)): a Gauss-Seidel master that steps the controller first and hands its
output to the plant in the same macro step does the same. A Jacobi master (every FMU
steps on the values exchanged at the last communication point; OMSimulator's default,
FMPy's SSP runner) hands the plant u_(k-1) instead: one more sample of dead time in the
loop. Its remedy is the controller's model with that sample added (``d`` + 1, so the
reference must lead by one more sample too).

:func:`cosimulate` runs a controller and a plant (Python or FMU objects) under either
exchange; :func:`exchange_study` measures the RMSTE of PAMLoop's loop each way and
with the remedy (the table of docs/fmu.md, ``pamsim fmu exchange``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers import PAPER_MODEL

from ..errors import ConfigError
from ..laws import make_controller
from ..metrics import rmste
from ..plant import Plant
from ..plant.factory import DEFAULT_SEED
from ..trajectories import SCENARIOS, scenario

__all__ = ["EXCHANGES", "cosimulate", "Exchanged", "exchange_study", "exchange_block",
           "remedy_model", "EXCHANGE_LOADS"]

#: The two ways a master exchanges values.
EXCHANGES = ("gauss-seidel", "jacobi")
#: Loads of the table [kg] (Section 4.1: without and with the 2.5 kg load).
EXCHANGE_LOADS = (0.0, 2.5)


@dataclass(frozen=True)
class Exchanged:
    """One co-simulated run: a row per macro step k."""

    ref: np.ndarray     #: r_k [deg]
    y: np.ndarray       #: measured angle y_k [deg]
    theta: np.ndarray   #: true angle theta_k [deg] (nan if the plant has no state)
    u: np.ndarray       #: the controller's u_k [MPa]

    @property
    def rmste_deg(self) -> float:
        return rmste(self.ref, self.y)


def remedy_model(model=PAPER_MODEL):
    """The design model for a Jacobi master: the exchange's sample added to the dead time."""
    return model.replace(d=model.d + 1)


def cosimulate(controller, plant, reference, n_steps: int, exchange: str = "gauss-seidel",
               *, zero_start: bool = False, theta0_deg: float = 0.0) -> Exchanged:
    """Run ``n_steps`` macro steps of ``controller`` (``step(y, r_ahead)``, ``preview``) on
    ``plant`` (``reset(theta0)`` and ``step(dP)`` returning the next measurement).

    ``exchange="gauss-seidel"`` is :func:`pamsim.loop.run_loop`'s order; ``"jacobi"`` hands
    the plant the controller's output of the previous macro step (0 at the first).
    ``zero_start`` gives the controller 0 for y and r_ahead at the first step, as a master
    does whose connections start at 0 instead of the FMUs' initial outputs (FMPy's
    ``simulate_ssp``).
    """
    if exchange not in EXCHANGES:
        raise ConfigError(f"exchange must be one of {EXCHANGES}, got {exchange!r}")
    preview = int(controller.preview)
    ref = reference.samples(controller.ts, n_steps, preview)
    out = {k: np.zeros(n_steps) for k in ("y", "theta", "u")}
    y = plant.reset(theta0_deg)
    u_prev = 0.0
    for k in range(n_steps):
        first = zero_start and k == 0
        u = controller.step(0.0 if first else y, 0.0 if first else ref[k + preview])
        out["y"][k], out["u"][k] = y, u
        state = getattr(plant, "state", None)
        out["theta"][k] = state["theta_deg"] if state else math.nan
        y = plant.step(u if exchange == "gauss-seidel" else u_prev)
        u_prev = u
    return Exchanged(ref[:n_steps], out["y"], out["theta"], out["u"])


def _run(law: str, sid: str, load_kg: float, exchange: str, model, cycles: int) -> float:
    traj = scenario(sid)
    ctl = make_controller(law, model, period_s=traj.period_s)
    plant = Plant(load_kg=load_kg, seed=DEFAULT_SEED)  # the noise of pamsim track's runs
    return cosimulate(ctl, plant, traj, traj.steps(model.ts, cycles), exchange).rmste_deg


def exchange_study(law: str = "dfismc", scenarios=None, loads=EXCHANGE_LOADS,
                   cycles: int = 10) -> list[dict]:
    """RMSTE [deg] of the loop each way, per scenario and load: ``gauss_seidel`` (pamsim's
    loop), ``jacobi`` (the same controller), ``jacobi_remedy`` (its model's d + 1).

    The controller has the FMUs' start values (the paper's model, Table 2, and gains,
    Table 3) and the scenario's period; the plant is pamsim's MuJoCo plant with its
    potentiometer noise (the seed of ``pamsim track``); ten cycles from the start, as the
    paper records them.
    """
    rows = []
    for sid in scenarios or SCENARIOS:
        for load in loads:
            row = {"scenario": sid, "load_kg": float(load)}
            for key, exchange, model in (("gauss_seidel", "gauss-seidel", PAPER_MODEL),
                                         ("jacobi", "jacobi", PAPER_MODEL),
                                         ("jacobi_remedy", "jacobi", remedy_model())):
                row[key] = _run(law, sid, load, exchange, model, cycles)
            rows.append(row)
    return rows


def exchange_block(rows: list[dict], law: str = "dfismc") -> str:
    """The markdown table of :func:`exchange_study`'s rows."""
    name = law.upper()
    out = [f"| scenario | load [kg] | {name} RMSTE, Gauss-Seidel [deg] | Jacobi [deg] | "
           f"Jacobi, d + 1 [deg] |",
           "|----------|-----------|------|------|------|"]
    for r in rows:
        extra = 100.0 * (r["jacobi"] / r["gauss_seidel"] - 1.0)
        out.append(f"| {r['scenario']} | {r['load_kg']:g} | {r['gauss_seidel']:.3f} | "
                   f"{r['jacobi']:.3f} ({extra:+.1f} %) | {r['jacobi_remedy']:.3f} |")
    return "\n".join(out)
