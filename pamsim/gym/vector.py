"""``pamsim/PAMJoint-v0`` vectorised: N rigs stepped in C, one call per step.

Sub-environment ``i`` is :class:`pamsim.gym.env.PAMJointEnv` reset with seed ``seed + i``
(as :class:`gymnasium.vector.SyncVectorEnv` seeds its copies): the same plant draws,
the same potentiometer noise and the same observations, rewards and ``info``; only
the stepping differs (:func:`pamsim.gym.stepper.step_rigs` on the rigs' own
``MjData``, the DAQ's model in numpy across the rigs). Autoreset follows Gymnasium's
``NEXT_STEP`` mode: a sub-environment that ended is reset by the next ``step``, which
ignores its action and gives it a zero reward.
"""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..errors import ConfigError
from ..plant.mjcf_model import build_model
from ..plant.mujoco_plant import NOISE_BLOCK, Plant, rest_at
from ..plant.params import PlantParams
from ..trajectories import DEFAULT_CYCLES
from ..units import DEG, MPA
from .env import make_spaces
from .stepper import step_rigs
from .task import (
    CHATTER_WEIGHT,
    WINDOW,
    check_action,
    episode_params,
    make_task,
    observation,
    reward,
)

__all__ = ["PAMJointVectorEnv"]


class PAMJointVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`pamsim.gym.env.PAMJointEnv` stepped together in C.

    Parameters
    ----------
    num_envs : int
        Sub-environments (rigs).
    scenario : str
        Scenario id.
    load_kg : float
        Mass at the load site [kg].
    randomize : bool
        Draw each sub-environment's plant per episode.
    start : str
        ``"rest"``.
    cycles : int
        Reference cycles per episode.
    chatter_weight : float
        Weight of the chattering penalty [deg^2 per MPa/s].
    params : PlantParams, optional
        The plant (the centre of the randomisation).
    nthread : int
        Threads the C stepper splits the rigs over (1: the calling thread only).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, scenario: str = "sine-0.5hz", load_kg: float = 0.0,
                 randomize: bool = False, start: str = "rest", cycles: int = DEFAULT_CYCLES,
                 chatter_weight: float = CHATTER_WEIGHT, params: PlantParams | None = None,
                 nthread: int = 1) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
        if isinstance(nthread, bool) or not isinstance(nthread, int) or nthread < 1:
            raise ConfigError(f"nthread must be a whole number >= 1, got {nthread!r}")
        self.task = task = make_task(scenario, load_kg, randomize, start, cycles,
                                     chatter_weight, params)
        self.num_envs, self.nthread = num_envs, nthread
        self.single_observation_space, self.single_action_space = make_spaces(task)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = None
        self._plant = Plant(task.load_kg, task.p0_mpa, task.ts, params=task.params)
        self._init_state(num_envs)

    def _init_state(self, n: int) -> None:
        task, p = self.task, self.task.params
        self._nsub = self._plant._nsub
        self._lsb = 2.0 * p.adc_range_v / 2 ** p.adc_bits
        self._v_per_deg, self._v_mid = p.pot_excitation_v / p.pot_travel_deg, \
            0.5 * p.pot_excitation_v
        self._code_max = 2 ** (p.adc_bits - 1) - 1
        self._models = [self._plant.model] * n
        self._datas: list = [None] * n
        self._params: list = [task.params] * n
        self._ptr = (np.zeros(n, dtype=np.uintp), np.zeros(n, dtype=np.uintp))
        self._rngs: list = [None] * n
        self._noise_rngs: list = [None] * n
        self._noise = np.zeros((n, NOISE_BLOCK))
        self._noise_i = np.full(n, NOISE_BLOCK)
        self._y = np.zeros(n)
        self._k = np.zeros(n, dtype=np.int64)
        self._cmds = np.zeros((n, WINDOW))
        self._y_rec = np.zeros((n, task.n_steps))
        self._u_rec = np.zeros((n, task.n_steps))
        self._autoreset = np.zeros(n, dtype=bool)
        self._ended = np.ones(n, dtype=bool)  # not reset yet, or stopped by a NaN action
        self._rows = np.arange(n)

    # -- Gymnasium's API -----------------------------------------------------------------
    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        """Reset every sub-environment (or those of ``options["reset_mask"]``); seeds
        ``seed + i`` or a list of one per sub-environment; ``(observations, infos)``."""
        super().reset(seed=None if isinstance(seed, list) else seed)
        n = self.num_envs
        if seed is None or isinstance(seed, int | np.integer):
            seeds = [None if seed is None else int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ConfigError(f"reset(seed=...) takes one seed per sub-environment "
                                  f"({n}), got {len(seeds)}")
        mask = np.ones(n, dtype=bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool).reshape(n)
        infos: dict = {}
        for i in np.flatnonzero(mask):
            infos = self._add_info(infos, self._reset_one(int(i), seeds[i]), int(i))
        self._autoreset[mask] = False  # reset now: the next step steps them
        return self._observe(), infos

    def step(self, actions):
        """One control period of every sub-environment (a reset for those that ended);
        ``(observations, rewards, terminations, truncations, infos)``."""
        task, n = self.task, self.num_envs
        u = np.asarray(actions, dtype=float).reshape(n, -1)[:, 0].copy()
        infos: dict = {}
        resetting = self._autoreset.copy()
        for i in np.flatnonzero(resetting):
            infos = self._add_info(infos, self._reset_one(int(i), None), int(i))
        active = ~resetting
        if self._ended[active].any():
            raise ConfigError("step() before reset(), or after an action ended an episode: "
                              "call reset()")
        bad = np.flatnonzero(active & np.isnan(u))
        if bad.size:
            self._ended[bad] = True
            i = int(bad[0])
            check_action(float(u[i]), int(self._k[i]), task.ts, f"sub-environment {i}: ")
        u = np.clip(u, -task.u_max_mpa, task.u_max_mpa)
        k = self._k
        du = np.where(k > 0, u - self._cmds[:, 0], 0.0)
        rewards = np.where(active, reward(task.ref[k] - self._y, du, task.chatter_weight,
                                          task.ts), 0.0)
        idx = self._rows if not resetting.any() else np.flatnonzero(active)
        self._advance(idx, u[idx])
        truncated = active & (self._k >= task.n_steps)
        for i in np.flatnonzero(truncated):
            infos = self._add_info(infos, task.metrics(self._y_rec[i], self._u_rec[i]), int(i))
        self._autoreset = truncated
        return self._observe(), rewards, np.zeros(n, dtype=bool), truncated, infos

    # -- internals -----------------------------------------------------------------------
    def _advance(self, idx: np.ndarray, u: np.ndarray) -> None:
        """Record row k of the sub-environments ``idx``, step their rigs with ``u``."""
        task = self.task
        k = self._k[idx]
        self._y_rec[idx, k] = self._y[idx]
        self._u_rec[idx, k] = u
        p0, p_max = task.p0_mpa, task.params.p_max_mpa
        ctrl = np.empty((idx.size, 2))
        ctrl[:, 0] = np.minimum(np.maximum(p0 - u, 0.0), p_max) * MPA
        ctrl[:, 1] = np.minimum(np.maximum(p0 + u, 0.0), p_max) * MPA
        if idx.size == self.num_envs:
            models, datas, ptr = self._models, self._datas, self._ptr
        else:
            models = [self._models[i] for i in idx]
            datas = [self._datas[i] for i in idx]
            ptr = (self._ptr[0][idx], self._ptr[1][idx])
        qpos = step_rigs(models, datas, ptr, ctrl, self._nsub, self.nthread)
        self._y[idx] = self._measure(idx, qpos / DEG)
        cmds = self._cmds
        cmds[idx, 1:] = cmds[idx, :-1]
        cmds[idx, 0] = u
        self._k[idx] = k + 1

    def _measure(self, idx: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """The potentiometer through the ADC for the sub-environments ``idx``, drawing
        their noise as :meth:`pamsim.plant.Plant.measure` does [deg]."""
        for i in idx[self._noise_i[idx] == NOISE_BLOCK]:
            self._noise[i] = self._noise_rngs[i].standard_normal(NOISE_BLOCK) * \
                self._params[i].adc_noise_v
            self._noise_i[i] = 0
        noise = self._noise[idx, self._noise_i[idx]]
        self._noise_i[idx] += 1
        v = self._v_mid + theta * self._v_per_deg + noise
        code = np.clip(np.rint(v / self._lsb), -self._code_max - 1, self._code_max)
        return (code * self._lsb - self._v_mid) / self._v_per_deg

    def _reset_one(self, i: int, seed) -> dict:
        """Sub-environment ``i`` from rest, as PAMJointEnv.reset(seed=seed); its info."""
        import mujoco  # heavy: kept off the import path of pamsim

        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)
        task = self.task
        params, noise_seed = episode_params(self._rngs[i], task)
        if params is not self._params[i] or self._datas[i] is None:
            model = self._plant.model if params is task.params else build_model(
                params, task.load_kg, self._plant.physics_dt)
            self._models[i], self._datas[i] = model, mujoco.MjData(model)
            self._params[i] = params
            self._ptr[0][i], self._ptr[1][i] = model._address, self._datas[i]._address
        rest_at(mujoco, self._models[i], self._datas[i], 0.0, task.p0_mpa * MPA)
        self._noise_rngs[i] = np.random.default_rng(noise_seed)
        self._noise_i[i] = NOISE_BLOCK
        idx = np.array([i])
        self._y[i] = self._measure(idx, np.array([self._datas[i].qpos[0] / DEG]))[0]
        self._k[i] = 0
        self._cmds[i] = 0.0
        self._ended[i] = False
        return {"noise_seed": noise_seed, "transport_delay_s": params.transport_delay_s,
                "link_mass_kg": params.link_mass_kg}

    def _observe(self) -> np.ndarray:
        k = np.minimum(self._k, self.task.n_steps)
        return observation(self._y, self._cmds, self.task.ref_window(k))
