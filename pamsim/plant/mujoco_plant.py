"""The MuJoCo plant: a pulley driven by two PAMs, with valve lag, dead time and hysteresis.

The whole plant is the MuJoCo model ``mjcf/rig.xml`` compiled with the plant's
parameters (:func:`pamsim.plant.build_model`): the geometry of eq. 1 (spatial tendons
wrapping the pulley), the transport delay (the actuators' ``delay``), gravity and the
joint's viscous damping are MuJoCo's own; the muscles' valves, Tondu-Lopez force,
Maxwell-slip braid friction and damping, the return spring and the regularised
friction are the ``pamsim.muscle`` and ``pamsim.joint`` engine plugins
(``mjcf/plugin/pam.c``), evaluated by MuJoCo at every physics step. :class:`Plant`
writes the commanded pressures into ``data.ctrl``, calls ``mj_step`` and reads the
potentiometer through the DAQ's ADC, so plain MuJoCo driven with the same pressures
follows the same trajectory. docs/plant.md lists every parameter and its source.
"""

from __future__ import annotations

import math

import numpy as np

from controllers import PAPER_TS

from ..errors import ConfigError, PhysicsError, as_float
from ..mujoco_log import quiet as quiet_mujoco
from ..pressure import P0_MPA, split
from ..units import DEG, MPA
from .mjcf_model import build_model
from .params import PlantParams

__all__ = ["Plant", "STATE_KEYS", "PHYSICS_SUBSTEPS", "NOISE_BLOCK", "rest_at"]


#: Physics steps per control period by default: 1 ms with the paper's Ts = 5 ms.
PHYSICS_SUBSTEPS = 5

#: Keys of :attr:`Plant.state`, in this order (a contract with the loggers).
STATE_KEYS = ("theta_deg", "omega_deg_s", "p_a_cmd_mpa", "p_p_cmd_mpa", "p_a_mpa",
              "p_p_mpa", "f_a_n", "f_p_n", "l_a_m", "l_p_m")

#: Largest magnitude of a dP taken by the inline eq. 3 (anything finite) [MPa].
_BIG = 1.0e308

#: Potentiometer noise samples drawn at a time (speed; the sequence is the same).
NOISE_BLOCK = 4096


def _check_pressure(name: str, p_mpa: float, p_max_mpa: float) -> float:
    p = as_float(f"{name} pressure", p_mpa, "MPa")
    if not 0.0 <= p <= p_max_mpa:
        raise ConfigError(f"{name} pressure must be within the valve's range [0, "
                          f"{p_max_mpa}] MPa, got {p_mpa!r}")
    return p


def _checked_rates(load_kg, p0_mpa, ts, physics_dt, p_max: float):
    """The load [kg], P0 [MPa], the control period and the physics step [s] as floats and
    the physics steps per period; ConfigError naming the first that cannot be run."""
    load_kg = as_float("load_kg", load_kg, "kg")
    p0_mpa = as_float("P0", p0_mpa, "MPa")
    ts = as_float("ts", ts, "s")
    if not load_kg >= 0:
        raise ConfigError(f"load_kg must be a mass >= 0 kg, got {load_kg!r}")
    if not (math.isfinite(p0_mpa) and 0.0 <= p0_mpa <= p_max):
        raise ConfigError(f"P0 must be within the valve's range [0, {p_max}] MPa, "
                          f"got {p0_mpa!r}")
    if not (math.isfinite(ts) and ts > 0):
        raise ConfigError(f"ts must be > 0 s, got {ts!r}")
    if physics_dt is None:
        physics_dt = ts / PHYSICS_SUBSTEPS
    if not (math.isfinite(physics_dt) and 0 < physics_dt <= ts):
        raise ConfigError(f"physics_dt must be in (0, ts={ts!r}] s, got {physics_dt!r}")
    nsub = round(ts / physics_dt)
    if not np.isclose(nsub * physics_dt, ts, rtol=1e-9, atol=0.0):
        raise ConfigError(f"ts={ts!r} s is not a whole multiple of physics_dt="
                          f"{physics_dt!r} s")
    return load_kg, p0_mpa, ts, physics_dt, nsub


class Plant:
    """The MuJoCo rig with the interface of :class:`pamsim.plant.LinearPlant`.

    Parameters
    ----------
    load_kg : float
        Mass at the load site [kg] (Section 4.1: 0 or 2.5 kg).
    p0_mpa : float
        Nominal pressure of eq. 3 [MPa] (Table 1: 0.2 MPa).
    ts : float
        Control period [s] (Section 4.1: 5 ms).
    physics_dt : float, optional
        Physics time step [s]; ``ts / 5`` by default. ``ts`` must be a whole multiple.
    seed : int, optional
        Seed of the potentiometer noise (re-applied by :meth:`reset`).
    sensor_noise : bool
        Model the potentiometer's noise and the ADC's quantisation (default), or
        return the true angle.
    params : PlantParams, optional
        Physical parameters; :class:`PlantParams` defaults if omitted.
    xml : path, optional
        The model file: ``mjcf/rig.xml`` by default, or a file that includes it (the
        scene, ``mjcf/scene.xml``, for a viewer: the same physics on a floor).

    Examples
    --------
    >>> plant = Plant(seed=1)
    >>> round(plant.reset(), 1)
    0.0
    >>> y = [plant.step(0.1) for _ in range(200)]   # 1 s of a 0.1 MPa step
    >>> 2.0 < y[-1] < 6.0
    True
    """

    def __init__(self, load_kg: float = 0.0, p0_mpa: float = P0_MPA, ts: float = PAPER_TS,
                 physics_dt: float | None = None, seed: int | None = None,
                 sensor_noise: bool = True, params: PlantParams | None = None,
                 xml=None) -> None:
        import mujoco  # heavy: kept off the import path of pamsim

        quiet_mujoco()  # its warnings end the run in one line, not on stdout and in a file
        self._mj = mujoco
        self.params = params if params is not None else PlantParams()
        if not isinstance(self.params, PlantParams):
            raise ConfigError(f"params must be a PlantParams, got {type(params).__name__}")
        load_kg, p0_mpa, ts, physics_dt, nsub = _checked_rates(
            load_kg, p0_mpa, ts, physics_dt, self.params.p_max_mpa)
        self.load_kg = float(load_kg)
        self.p0_mpa = float(p0_mpa)
        self.ts = float(ts)
        self.physics_dt = float(physics_dt)
        self.seed = seed
        self.sensor_noise = bool(sensor_noise)
        self._nsub = int(nsub)
        p = self.params
        n_delay = round(p.transport_delay_s / self.physics_dt)
        if not math.isclose(n_delay * self.physics_dt, p.transport_delay_s, rel_tol=1e-9,
                            abs_tol=1e-12):
            raise ConfigError(f"transport_delay_s={p.transport_delay_s!r} s is not a whole "
                              f"number of physics steps of {self.physics_dt!r} s")
        self.model = build_model(p, self.load_kg, self.physics_dt, xml=xml)
        self.data = mujoco.MjData(self.model)
        # numpy views of the data's arrays, made once (each attribute access makes one)
        self._views = _Views(self.data)
        self._gravity_moment: float | None = None
        self._scratch = None
        self._radius, self._yn = p.pulley_radius_m, p.nominal_length_m
        # pot + ADC: volts per degree, LSB [V]
        self._v_per_deg = p.pot_excitation_v / p.pot_travel_deg
        self._lsb = 2.0 * p.adc_range_v / 2 ** p.adc_bits
        self._code_max = 2 ** (p.adc_bits - 1) - 1
        self._v_mid = 0.5 * p.pot_excitation_v
        self.reset()

    # -- public API --------------------------------------------------------------------
    def reset(self, theta0_deg: float = 0.0) -> float:
        """Rest at ``theta0_deg`` with both muscles at P0 for all past time; measured angle.

        The link is released there (it is not held), the hysteresis elements are
        relaxed and the noise generator is re-seeded.
        """
        theta0 = as_float("theta0", theta0_deg, "deg")
        lo, hi = (float(x) / DEG for x in self.model.jnt_range[0])
        if not lo <= theta0 <= hi:
            raise ConfigError(f"theta0 must be within the joint range [{lo:g}, {hi:g}] deg, "
                              f"got {theta0_deg!r}")
        rest_at(self._mj, self.model, self.data, theta0 * DEG, self.p0_mpa * MPA)
        self._warning = self.data.warning.number  # a view: MuJoCo's warning counters
        self._cmd = (self.p0_mpa, self.p0_mpa)
        self._k = 0
        self._rng = np.random.default_rng(self.seed)
        self._noise_i = NOISE_BLOCK  # noise is drawn in blocks, reproducibly per seed
        return self.measure()

    def step(self, delta_p_mpa: float, tau_ext: float = 0.0) -> float:
        """Apply ``dP`` split by eq. 3 (and an external joint torque ``tau_ext`` [N m]) for
        one period ``ts``; measured angle after it [deg]."""
        dp = delta_p_mpa
        if type(dp) is float and -_BIG < dp < _BIG:  # eq. 3 of a finite float, inline
            p0, p_max = self.p0_mpa, self.params.p_max_mpa
            return self._advance(min(max(p0 - dp, 0.0), p_max), min(max(p0 + dp, 0.0), p_max),
                                 tau_ext)
        p_a, p_p = split(delta_p_mpa, self.p0_mpa, self.params.p_max_mpa)
        return self.step_pressures(p_a, p_p, tau_ext)

    def step_pressures(self, p_a_mpa: float, p_p_mpa: float, tau_ext: float = 0.0) -> float:
        """Command both muscle pressures for one period ``ts`` with ``tau_ext`` [N m] on the
        joint (``qfrc_applied``); measured angle after it [deg]."""
        p_max = self.params.p_max_mpa
        if not (type(p_a_mpa) is float and 0.0 <= p_a_mpa <= p_max
                and type(p_p_mpa) is float and 0.0 <= p_p_mpa <= p_max):  # else: say which
            p_a_mpa = _check_pressure("anterior", p_a_mpa, p_max)
            p_p_mpa = _check_pressure("posterior", p_p_mpa, p_max)
        return self._advance(p_a_mpa, p_p_mpa, tau_ext)

    def _advance(self, p_a: float, p_p: float, tau_ext) -> float:
        """One period with checked pressures [MPa]; the measured angle after it."""
        v = self._views
        v.qfrc_applied[0] = as_float("tau_ext", tau_ext, "N m") if tau_ext else 0.0
        self._cmd = (p_a, p_p)
        ctrl = v.ctrl
        ctrl[0] = p_a * MPA
        ctrl[1] = p_p * MPA
        self._mj.mj_step(self.model, self.data, self._nsub)
        self._k += 1
        if any(self._warning.tolist()):
            self._raise_warning()
        theta, omega = v.qpos[0].item(), v.qvel[0].item()
        if not (math.isfinite(theta) and math.isfinite(omega)):
            raise PhysicsError(f"non-finite state at t = {self.time_s:.3f} s: "
                               f"qpos={theta!r}, qvel={omega!r}")
        return self.measure()

    def measure(self) -> float:
        """Sample the potentiometer through the DAQ's ADC [deg] (true angle if noise is off)."""
        theta = self._views.qpos[0].item() / DEG
        if not self.sensor_noise:
            return theta
        i = self._noise_i
        if i == NOISE_BLOCK:
            self._noise = (self._rng.standard_normal(NOISE_BLOCK) * self.params.adc_noise_v
                           ).tolist()
            i = 0
        self._noise_i = i + 1
        v = self._v_mid + theta * self._v_per_deg + self._noise[i]
        code = round(v / self._lsb)
        if code > self._code_max:
            code = self._code_max
        elif code < -self._code_max - 1:
            code = -self._code_max - 1
        return (code * self._lsb - self._v_mid) / self._v_per_deg

    def draw_noise_v(self, n: int) -> np.ndarray:
        """The next ``n`` noise samples [V], as ``n`` :meth:`measure` calls would draw them."""
        out: list[float] = []
        while len(out) < n:
            if self._noise_i == NOISE_BLOCK:
                self._noise, self._noise_i = (self._rng.standard_normal(NOISE_BLOCK)
                                              * self.params.adc_noise_v).tolist(), 0
            i, take = self._noise_i, min(n - len(out), NOISE_BLOCK - self._noise_i)
            out += self._noise[i:i + take]
            self._noise_i = i + take
        return np.array(out)

    @property
    def time_s(self) -> float:
        """Simulated time ``k ts`` [s] from the integer period counter."""
        return self._k * self.ts

    @property
    def state(self) -> dict[str, float]:
        """True angle and velocity, commanded and actual pressures, the muscles' tensions
        over the last physics step and their lengths (eq. 1)."""
        v = self._views
        theta, omega = v.qpos[0].item(), v.qvel[0].item()
        r_theta = self._radius * theta
        y_a, y_p = self._yn + r_theta, self._yn - r_theta  # eq. 1 (muscle_lengths)
        pa, pp = v.act.tolist()
        fa, fp = v.actuator_force.tolist()
        return {
            "theta_deg": theta / DEG,
            "omega_deg_s": omega / DEG,
            "p_a_cmd_mpa": self._cmd[0],
            "p_p_cmd_mpa": self._cmd[1],
            "p_a_mpa": pa / MPA,
            "p_p_mpa": pp / MPA,
            "f_a_n": -fa,
            "f_p_n": -fp,
            "l_a_m": y_a,
            "l_p_m": y_p,
        }

    def muscle_lengths(self) -> tuple[float, float]:
        """Muscle lengths ``(y_A, y_P)`` now [m], eq. 1 from the current angle."""
        r_theta = self._radius * float(self.data.qpos[0])
        return self._yn + r_theta, self._yn - r_theta

    def gravity_moment(self) -> float:
        """``M g r`` of everything that swings, so gravity's torque is ``-M g r sin(theta)``
        [N m] (zero for the flat-mounted rig; kept so a vertical variant balances too)."""
        if self._gravity_moment is None:
            mj, m = self._mj, self.model
            d = mj.MjData(m)
            mj.mj_forward(m, d)
            b = m.body("pulley").id
            r = float(d.xpos[b][2] - d.subtree_com[b][2])
            self._gravity_moment = float(m.body_subtreemass[b]) * self.params.gravity_m_s2 * r
        return self._gravity_moment

    def static_torque(self, theta_deg: float, p_a_mpa: float, p_p_mpa: float) -> float:
        """Net torque on the joint at rest at ``theta`` with the muscles at the given
        pressures and their slip elements relaxed [N m].

        The model itself answers, on a copy of its data: the plugins' muscle tensions
        through the tendons, the return spring and gravity (``mj_forward`` at zero
        velocity): the torque balance the simulation must settle on.
        """
        mj, m = self._mj, self.model
        if self._scratch is None:
            self._scratch = mj.MjData(m)
        d = self._scratch
        mj.mj_resetData(m, d)
        d.qpos[0] = theta_deg * DEG
        d.act[:] = (p_a_mpa * MPA, p_p_mpa * MPA)
        mj.mj_forward(m, d)
        return float(d.qfrc_actuator[0] + d.qfrc_passive[0] - d.qfrc_bias[0])

    def static_angle_deg(self, p_a_mpa: float, p_p_mpa: float) -> float:
        """Equilibrium angle of :meth:`static_torque` for held pressures [deg]."""
        from scipy.optimize import brentq  # heavy: kept off the import path of pamsim

        lo, hi = (float(v) / DEG for v in self.model.jnt_range[0])
        t_lo = self.static_torque(lo, p_a_mpa, p_p_mpa)
        t_hi = self.static_torque(hi, p_a_mpa, p_p_mpa)
        if t_lo * t_hi > 0:
            raise PhysicsError(f"no static equilibrium within the joint range [{lo:.1f}, "
                               f"{hi:.1f}] deg for P_A={p_a_mpa!r}, P_P={p_p_mpa!r} MPa: "
                               f"the joint rests on its limit")
        return float(brentq(self.static_torque, lo, hi, args=(p_a_mpa, p_p_mpa), xtol=1e-10))

    # -- internals ---------------------------------------------------------------------
    def _raise_warning(self) -> None:
        for i, n in enumerate(self._warning.tolist()):
            if n:
                name = self._mj.mjtWarning(i).name
                info = self.data.warning[i].lastinfo
                raise PhysicsError(f"MuJoCo warning {name} at t = {self.time_s:.3f} s "
                                   f"(count {n}, info {info}): the simulation became "
                                   f"unstable; if the plant parameters were changed, check "
                                   f"them")


class _Views:
    """The data's arrays a period reads and writes, as views made once."""

    __slots__ = ("qpos", "qvel", "ctrl", "act", "actuator_force", "qfrc_applied")

    def __init__(self, d) -> None:
        for name in self.__slots__:
            setattr(self, name, getattr(d, name))


def rest_at(mj, m, d, theta_rad: float, p0_pa: float) -> None:
    """What :meth:`Plant.reset` does to MuJoCo's data, for hosts that step the model
    themselves: ``d`` at rest at ``theta_rad`` with both muscles at ``p0_pa`` and the slip elements
    relaxed, forwarded (the keyframe ``home`` of rig.xml at Table 1's P0: the valves hold
    that pressure until the first command has come through the delay)."""
    mj.mj_resetData(m, d)
    d.qpos[0] = theta_rad
    d.ctrl[:] = p0_pa
    d.act[:] = p0_pa
    mj.mj_forward(m, d)
