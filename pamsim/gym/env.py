"""``pamsim/PAMJoint-v0``: the rig as one Gymnasium environment, on :class:`pamsim.plant.Plant`."""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from ..errors import ConfigError
from ..plant.mujoco_plant import Plant
from ..plant.params import PlantParams
from ..trajectories import DEFAULT_CYCLES
from .task import (
    CHATTER_WEIGHT,
    WINDOW,
    check_action,
    episode_params,
    make_task,
    observation,
    reward,
)

__all__ = ["PAMJointEnv", "make_spaces"]


def make_spaces(task) -> tuple[spaces.Box, spaces.Box]:
    """The observation and action spaces of a task.

    Parameters
    ----------
    task : Task
        The task (its plant's ADC and valve range set the bounds).

    Returns
    -------
    tuple of gymnasium.spaces.Box
        The observation space (angles within what the DAQ can read [deg], commands
        within the valves' range [MPa]) and the action space (dP [MPa]).
    """
    p = task.params
    lsb = 2.0 * p.adc_range_v / 2 ** p.adc_bits
    v_per_deg, v_mid = p.pot_excitation_v / p.pot_travel_deg, 0.5 * p.pot_excitation_v
    code_max = 2 ** (p.adc_bits - 1) - 1
    lo = ((-code_max - 1) * lsb - v_mid) / v_per_deg
    hi = (code_max * lsb - v_mid) / v_per_deg
    u = task.u_max_mpa
    low = np.concatenate([[lo], np.full(WINDOW, -u), np.full(WINDOW + 1, lo)])
    high = np.concatenate([[hi], np.full(WINDOW, u), np.full(WINDOW + 1, hi)])
    obs = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
    act = spaces.Box(np.float32(-u), np.float32(u), shape=(1,), dtype=np.float32)
    return obs, act


class PAMJointEnv(gymnasium.Env):
    """The antagonistic PAM joint tracking a scenario's reference (docs/gym.md).

    Observation: the angle as the DAQ reads it, the last :data:`~pamsim.gym.WINDOW`
    commands and the reference now and :data:`~pamsim.gym.WINDOW` periods ahead
    (:func:`pamsim.gym.task.observation`). Action: dP [MPa], clipped to the valves'
    range. Reward: ``-e_k^2 - chatter_weight |u_k - u_(k-1)| / ts``. An episode is the
    scenario's cycles from rest and ends truncated; its last ``info`` holds the
    report's MTE, RMSTE, chattering and peak input.

    Parameters
    ----------
    scenario : str
        Scenario id (``pamsim.trajectories.SCENARIOS``).
    load_kg : float
        Mass at the load site [kg].
    randomize : bool
        Draw the plant per episode from the sweeps' Table 2 spread; off: the documented
        plant.
    start : str
        ``"rest"``, the only start there is.
    cycles : int
        Reference cycles per episode (ten, the paper's, by default).
    chatter_weight : float
        Weight of the chattering penalty [deg^2 per MPa/s].
    params : PlantParams, optional
        The plant (the centre of the randomisation); the documented one by default.
    render_mode : None
        No rendering (``pamsim view`` shows a run).
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: str = "sine-0.5hz", load_kg: float = 0.0,
                 randomize: bool = False, start: str = "rest", cycles: int = DEFAULT_CYCLES,
                 chatter_weight: float = CHATTER_WEIGHT, params: PlantParams | None = None,
                 render_mode: str | None = None) -> None:
        if render_mode is not None:
            raise ConfigError(f"render_mode={render_mode!r}: this environment does not "
                              f"render (pamsim view shows a run)")
        self.task = make_task(scenario, load_kg, randomize, start, cycles, chatter_weight,
                              params)
        self.observation_space, self.action_space = make_spaces(self.task)
        self.render_mode = None
        self.plant: Plant | None = None
        self._k: int | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode from rest; ``(observation, info)``, ``info`` with the noise
        seed and the drawn plant's dead time and link mass."""
        super().reset(seed=seed)
        task = self.task
        params, noise_seed = episode_params(self.np_random, task)
        if self.plant is None or self.plant.params is not params:
            self.plant = Plant(task.load_kg, task.p0_mpa, task.ts, seed=noise_seed,
                               params=params)
        self.plant.seed = noise_seed
        self._y = self.plant.reset()
        self._k = 0
        self._cmds = np.zeros(WINDOW)
        self._y_rec = np.zeros(task.n_steps)
        self._u_rec = np.zeros(task.n_steps)
        info = {"noise_seed": noise_seed, "transport_delay_s": params.transport_delay_s,
                "link_mass_kg": params.link_mass_kg}
        return self._observe(), info

    def step(self, action):
        """One control period; ``(observation, reward, terminated, truncated, info)``."""
        k = self._k
        if k is None:
            raise ConfigError("step() before reset(), or after the episode ended: call "
                              "reset()")
        task = self.task
        u = float(np.asarray(action, dtype=float).reshape(-1)[0])
        if u != u:
            self._k = None
            check_action(u, k, task.ts)
        u = min(max(u, -task.u_max_mpa), task.u_max_mpa)
        r = float(reward(task.ref[k] - self._y, u - self._cmds[0] if k else 0.0,
                         task.chatter_weight, task.ts))
        self._y_rec[k], self._u_rec[k] = self._y, u
        self._y = self.plant.step(u)
        self._cmds[1:] = self._cmds[:-1]
        self._cmds[0] = u
        self._k = k + 1
        truncated = self._k >= task.n_steps
        info = {}
        if truncated:
            info = task.metrics(self._y_rec, self._u_rec)
            self._k = None
        obs = observation(self._y, self._cmds, task.ref_window(k + 1))
        return obs, r, False, truncated, info

    def _observe(self) -> np.ndarray:
        return observation(self._y, self._cmds, self.task.ref_window(self._k))
