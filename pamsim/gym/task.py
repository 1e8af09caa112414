"""The tracking task both environments pose: spaces, observation, reward, episode, draws.

:class:`Task` holds what one episode is (a scenario's reference over its cycles, the
load, the plant's parameters, the reward's chattering weight); the single environment
(:mod:`.env`) and the vectorised one (:mod:`.vector`) build their observations and
rewards with the functions here, so the two cannot drift apart. docs/gym.md describes
every quantity.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from controllers import PAPER_TS

from ..errors import ConfigError, PamsimError, as_float, shown
from ..metrics import summary
from ..paper_data import TABLE2
from ..plant.capacity import max_load_kg
from ..plant.params import PlantParams
from ..pressure import P0_MPA
from ..sweeps.points import draw_table2_model
from ..trajectories import DEFAULT_CYCLES, scenario

__all__ = ["Task", "make_task", "observation", "reward", "episode_params",
           "randomized_params", "check_action", "ActionError", "WINDOW", "CHATTER_WEIGHT",
           "START_OPTIONS", "RANDOMIZATION_MODE", "METRIC_KEYS", "PHYSICS_DT_S"]

#: Samples of the reference preview and of the past commands in an observation: 32
#: periods (160 ms) cover the plant's dead time (22 periods) and three of Table 2's
#: standard deviations of it (3 periods each), so every command still in flight and
#: the reference it will meet are in view, with the plant randomised too.
WINDOW = 32
#: Weight of the chattering penalty [deg^2 per MPa/s]: each step costs
#: ``CHATTER_WEIGHT * |u_k - u_{k-1}| / ts``, so an episode's penalty is this weight
#: times the report's chattering figure (:func:`pamsim.metrics.chatter`) per step
#: (DFISMC's 1.6 MPa/s on sine-0.5hz then costs as much as 0.4 deg of RMS error).
CHATTER_WEIGHT = 0.1
#: How an episode may start: from rest (both muscles at P0 for all past time, the
#: joint at 0 deg), as the paper's runs and ``pamsim track`` start.
START_OPTIONS = ("rest",)
#: The Monte Carlo draw the randomised plant follows: the design models of the
#: ``montecarlo-dcgain`` study (:func:`pamsim.sweeps.draw_table2_model`, Table 2's
#: mean +- SD with the DC gain held).
RANDOMIZATION_MODE = "keep_dc_gain"
#: Keys of the final step's ``info``: the report's figures of the episode.
METRIC_KEYS = ("mte_deg", "rmste_deg", "chatter_mpa_s", "u_max_mpa")
#: The plant's physics step [s] (:data:`pamsim.plant.PHYSICS_SUBSTEPS` per period).
PHYSICS_DT_S = PAPER_TS / 5


class ActionError(PamsimError, ValueError):
    """An action that is no differential pressure (NaN) ended the episode."""


@dataclass(frozen=True)
class Task:
    """One episode's definition (the same for every episode of an environment).

    Parameters
    ----------
    scenario : str
        Scenario id of :data:`pamsim.trajectories.SCENARIOS`.
    load_kg : float
        Mass at the load site [kg].
    randomize : bool
        Draw the plant anew for every episode (:func:`randomized_params`).
    start : str
        One of :data:`START_OPTIONS`.
    cycles : int
        Reference cycles per episode.
    chatter_weight : float
        The reward's chattering weight [deg^2 per MPa/s].
    params : PlantParams
        The documented plant (the centre of the randomisation).
    ref : numpy.ndarray
        The reference at every period an observation can show [deg].
    n_steps : int
        Periods per episode.
    """

    scenario: str
    load_kg: float
    randomize: bool
    start: str
    cycles: int
    chatter_weight: float
    params: PlantParams
    ref: np.ndarray
    n_steps: int

    @property
    def ts(self) -> float:
        """The control period [s]."""
        return PAPER_TS

    @property
    def p0_mpa(self) -> float:
        """Nominal pressure of eq. 3 [MPa]."""
        return P0_MPA

    @property
    def u_max_mpa(self) -> float:
        """Largest differential pressure that changes a valve's output [MPa]."""
        return self.params.p_max_mpa - P0_MPA

    def ref_window(self, k) -> np.ndarray:
        """The reference at periods ``k .. k + WINDOW`` (``k`` an int or an array) [deg]."""
        return self.ref[np.asarray(k)[..., None] + np.arange(WINDOW + 1)]

    def metrics(self, y, u) -> dict[str, float]:
        """The report's figures of an episode from its measured angles and commands."""
        n = self.n_steps
        return summary(self.ref[:n], np.asarray(y)[:n], np.asarray(u)[:n], self.ts)


def _check_start(start) -> str:
    if not isinstance(start, str) or start not in START_OPTIONS:
        raise ConfigError(f"start={start!r} is not a start this environment has; expected "
                          f"one of {', '.join(map(repr, START_OPTIONS))} (from rest: both "
                          f"muscles at P0, the joint at 0 deg)")
    return start


def make_task(scenario_id: str = "sine-0.5hz", load_kg: float = 0.0, randomize: bool = False,
              start: str = "rest", cycles: int = DEFAULT_CYCLES,
              chatter_weight: float = CHATTER_WEIGHT, params: PlantParams | None = None
              ) -> Task:
    """The checked :class:`Task`; ConfigError naming the first value it cannot take.

    Parameters
    ----------
    scenario_id : str
        Scenario id.
    load_kg : float
        Mass at the load site [kg], up to what the rig can swing.
    randomize : bool
        Draw the plant per episode.
    start : str
        One of :data:`START_OPTIONS`.
    cycles : int
        Reference cycles per episode (the paper's ten by default).
    chatter_weight : float
        Weight of the chattering penalty [deg^2 per MPa/s], >= 0.
    params : PlantParams, optional
        The plant; the documented one by default.

    Returns
    -------
    Task
        The task.
    """
    traj = scenario(scenario_id)
    load_kg = as_float("load_kg", load_kg, "kg")
    params = PlantParams() if params is None else params
    if not isinstance(params, PlantParams):
        raise ConfigError(f"params must be a PlantParams, got {type(params).__name__}")
    if not 0.0 <= load_kg <= max_load_kg(params):
        raise ConfigError(f"load_kg must be within [0, {max_load_kg(params):.0f}] kg (the "
                          f"heaviest the rig can swing), got {load_kg!r}")
    if not isinstance(randomize, bool | np.bool_):
        raise ConfigError(f"randomize must be True or False, got {randomize!r}")
    if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 1:
        raise ConfigError(f"cycles must be a whole number >= 1, got {cycles!r}")
    weight = as_float("chatter_weight", chatter_weight, "deg^2 s/MPa")
    if not (math.isfinite(weight) and weight >= 0):
        raise ConfigError(f"chatter_weight must be a finite number >= 0, got "
                          f"{chatter_weight!r}")
    n = traj.steps(PAPER_TS, cycles)
    return Task(traj.name, load_kg, bool(randomize), _check_start(start), cycles, weight,
                params, traj.samples(PAPER_TS, n, WINDOW + 1), n)


def observation(y, commands, ref_window, out: np.ndarray | None = None) -> np.ndarray:
    """``[y_k, u_(k-1) .. u_(k-WINDOW), r_k .. r_(k+WINDOW)]`` as float32.

    Parameters
    ----------
    y : float or numpy.ndarray
        The measured angle(s) [deg].
    commands : numpy.ndarray
        The last :data:`WINDOW` commands, most recent first [MPa] (``(..., WINDOW)``).
    ref_window : numpy.ndarray
        The reference now and :data:`WINDOW` periods ahead [deg] (``(..., WINDOW + 1)``).
    out : numpy.ndarray, optional
        Where to write it (float32, ``(..., 2 WINDOW + 2)``).

    Returns
    -------
    numpy.ndarray
        The observation(s).
    """
    commands = np.asarray(commands)
    if out is None:
        out = np.empty((*commands.shape[:-1], 2 * WINDOW + 2), dtype=np.float32)
    out[..., 0] = y
    out[..., 1:WINDOW + 1] = commands
    out[..., WINDOW + 1:] = ref_window
    return out


def reward(error_deg, du_mpa, weight: float, ts: float):
    """``-e_k^2 - weight |u_k - u_(k-1)| / ts`` [deg^2]: the error the action was chosen
    on, and the chattering the action adds (zero at the first period, where the report's
    chattering has no difference either: pass ``du_mpa = 0`` there)."""
    return -(error_deg * error_deg) - weight * np.abs(du_mpa) / ts


def randomized_params(rng: np.random.Generator, base: PlantParams) -> PlantParams:
    """One plant drawn around ``base`` from the sweeps' Table 2 Monte Carlo.

    One design model is drawn as the ``montecarlo-dcgain`` study draws it
    (:func:`pamsim.sweeps.draw_table2_model` with ``mode="keep_dc_gain"``) and carried
    onto the plant relative to Table 2's mean: the dead time moves by ``d - mean(d)``
    periods (the transport delay, whole physics steps, >= 0), and the link's mass, 99.9 %
    of the unloaded joint's inertia, scales by ``mean(b1 + b2) / (b1 + b2)`` (the input
    gain per inertia that b1 + b2 measure, with the static gain held as the draw holds it).

    Parameters
    ----------
    rng : numpy.random.Generator
        The episode's generator.
    base : PlantParams
        The plant at the centre.

    Returns
    -------
    PlantParams
        The drawn plant.
    """
    drawn, _ = draw_table2_model(rng, mode=RANDOMIZATION_MODE)
    mean = TABLE2["mean"]
    steps = round((base.transport_delay_s + (drawn["d"] - mean["d"]) * PAPER_TS)
                  / PHYSICS_DT_S)
    gain = (mean["b1"] + mean["b2"]) / (drawn["b1"] + drawn["b2"])
    return dataclasses.replace(base, transport_delay_s=max(steps, 0) * PHYSICS_DT_S,
                               link_mass_kg=base.link_mass_kg * gain)


def episode_params(rng: np.random.Generator, task: Task) -> tuple[PlantParams, int]:
    """The plant of an episode and the seed of its potentiometer noise, from the
    episode's generator (in this order, in both environments)."""
    params = randomized_params(rng, task.params) if task.randomize else task.params
    return params, int(rng.integers(0, 2 ** 63 - 1))


def check_action(value: float, k: int, ts: float, where: str = "") -> None:
    """ActionError for a NaN action, naming the period (and the sub-environment)."""
    if math.isnan(value):
        raise ActionError(f"{where}action dP = {shown(value)} MPa at period {k} (t = "
                          f"{k * ts:.3f} s) is not a differential pressure; the episode is "
                          f"over, call reset()")
