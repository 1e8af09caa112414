"""A plant that is the SOPDT model itself (eq. 4), with optional mismatch and noise.

It has the step interface of :class:`pamsim.plant.Plant`, so the control laws can be
checked against their own design model before they meet the physics.
"""

from __future__ import annotations

import math

import numpy as np

from controllers import SOPDTModel

from ..errors import ConfigError
from ..pressure import P0_MPA, P_MAX_MPA, differential, split

__all__ = ["LinearPlant", "U_LIMIT_MPA"]

#: The largest differential pressure the valves give around P0 [MPa] (eq. 3 with
#: Table 1's P0 and the valves' 0.9 MPa): beyond it one muscle is full and the other
#: empty, so a larger command changes nothing.
U_LIMIT_MPA = P_MAX_MPA - P0_MPA


class LinearPlant:
    """Eq. 4 as a plant: ``theta[k+1] = -a1 theta[k] - a2 theta[k-1] + gain (b1 u[k-d] + ...)``.

    Parameters
    ----------
    model : SOPDTModel
        The plant's coefficients; ``model.d`` is its dead time unless ``d`` is given.
    gain : float
        Multiplier on the input gain (``b1, b2``), to model a mismatch.
    d : int, optional
        Dead time of the plant [samples], overriding ``model.d``.
    noise_deg : float
        Standard deviation of white measurement noise [deg].
    seed : int, optional
        Seed of the noise generator.
    p0_mpa, p_max_mpa : float
        Nominal pressure and ceiling [MPa] used when the loop splits ``u`` by eq. 3. The
        model knows only the differential pressure, so the defaults (10 and 20 MPa)
        are chosen so that the split never clips for ``|u| <= 10`` MPa and
        :meth:`step_pressures` hands the plant exactly the controller's ``u``.
    u_limit_mpa : float
        The valves' range: the plant applies ``u`` clipped to ``[-u_limit, u_limit]``
        [MPa] (default :data:`U_LIMIT_MPA`), as the rig's valves do; ``u_applied`` is
        the last one applied.
    """

    def __init__(self, model: SOPDTModel, gain: float = 1.0, d: int | None = None,
                 noise_deg: float = 0.0, seed: int | None = None, p0_mpa: float = 10.0,
                 p_max_mpa: float = 20.0, u_limit_mpa: float = U_LIMIT_MPA) -> None:
        if not (math.isfinite(gain) and gain > 0):
            raise ConfigError(f"gain must be > 0, got {gain!r}")
        if noise_deg < 0 or not math.isfinite(noise_deg):
            raise ConfigError(f"noise_deg must be >= 0, got {noise_deg!r}")
        if not (math.isfinite(u_limit_mpa) and u_limit_mpa > 0):
            raise ConfigError(f"u_limit_mpa must be > 0, got {u_limit_mpa!r}")
        self.u_limit_mpa = float(u_limit_mpa)
        self.u_applied = 0.0
        self.model = model if d is None else model.replace(d=d)
        self.gain = float(gain)
        # the plant's own coefficients: the model's with the input gain scaled
        self._plant_model = self.model.replace(b1=self.gain * self.model.b1,
                                               b2=self.gain * self.model.b2)
        self.noise_deg = float(noise_deg)
        self.ts = model.ts
        self.p0_mpa = p0_mpa
        self.p_max_mpa = p_max_mpa
        self._seed = seed
        self._u = np.zeros(self.model.d + 2)
        self.reset()

    def reset(self, theta0_deg: float = 0.0) -> float:
        self._rng = np.random.default_rng(self._seed)
        self._u[:] = 0.0  # ring of u[k-d-1] .. u[k]
        self._pos = 0
        self._y = float(theta0_deg)
        self._y1 = float(theta0_deg)
        self.k = 0
        self.theta_deg = self._y
        return self.measure()

    def measure(self) -> float:
        """Measured angle [deg] (true angle plus noise)."""
        if self.noise_deg:
            return self._y + self.noise_deg * float(self._rng.standard_normal())
        return self._y

    def step(self, delta_p_mpa: float) -> float:
        """Apply ``u_k``, clipped to the valves' range, for one period; return the
        measured angle at k+1 [deg]."""
        u = float(delta_p_mpa)
        if not math.isfinite(u):
            raise ConfigError(f"differential pressure must be finite, got {delta_p_mpa!r} MPa")
        u = min(max(u, -self.u_limit_mpa), self.u_limit_mpa)
        self.u_applied = u
        m, n = self._plant_model, self._u.size
        self._u[self._pos] = u
        u_d = self._u[(self._pos - m.d) % n]
        u_d1 = self._u[(self._pos - m.d - 1) % n]
        self._pos = (self._pos + 1) % n
        y_next = m.next_output(self._y, self._y1, u_d, u_d1)
        self._y1, self._y = self._y, y_next
        self.k += 1
        self.theta_deg = y_next
        return self.measure()

    def step_pressures(self, p_a_mpa: float, p_p_mpa: float) -> float:
        """The same, from the two muscle pressures (inverse of eq. 3)."""
        return self.step(differential(p_a_mpa, p_p_mpa))

    def split(self, delta_p_mpa: float) -> tuple[float, float]:
        return split(delta_p_mpa, self.p0_mpa, self.p_max_mpa)

    @property
    def state(self) -> dict[str, float]:
        """The plant's own view for logging: its angle ``theta_deg`` [deg]."""
        return {"theta_deg": self._y}
