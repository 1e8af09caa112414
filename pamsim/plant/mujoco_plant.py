"""The MuJoCo plant: a pulley driven by two PAMs, with valve lag, dead time and hysteresis.

What MuJoCo carries natively (``mjcf/rig.xml``): the geometry of eq. 1 (spatial tendons
wrapping the pulley), the transport delay (actuator ``delay``), the valve lag
(``dyntype="filterexact"``, its time constant switched between filling and
exhausting once per control period), the pressure limits (``ctrlrange``/``actrange``),
the affine part of the Tondu-Lopez force law (``gaintype="affine"``), gravity, the
joint damping and the return spring's tangent stiffness. What Python adds once per
control period through ``qfrc_applied`` (:mod:`pamsim.plant.pam`): the Maxwell-slip
hysteresis, the quadratic remainder of the force law and the saturating part of the
return spring. docs/plant.md lists every parameter and where its value comes from.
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
from .pam import MaxwellSlip
from .params import PlantParams

__all__ = ["Plant", "STATE_KEYS", "PHYSICS_SUBSTEPS"]


#: Physics steps per control period by default: 1 ms with the paper's Ts = 5 ms.
PHYSICS_SUBSTEPS = 5

#: Keys of :attr:`Plant.state`, in this order (a contract with the loggers).
STATE_KEYS = ("theta_deg", "omega_deg_s", "p_a_cmd_mpa", "p_p_cmd_mpa", "p_a_mpa",
              "p_p_mpa", "f_a_n", "f_p_n", "l_a_m", "l_p_m")

#: Potentiometer noise samples drawn at a time (speed; the sequence is the same).
_NOISE_BLOCK = 4096
#: Largest argument given to cosh in the tangents [-]: beyond it 1 / cosh^2 is below
#: 1e-260, zero for the sum it enters, and cosh itself would overflow past 710.
_COSH_MAX = 300.0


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
    python_rate : {"control", "physics"}
        Evaluate the Python part of the actuator model (hysteresis, force-law
        remainder, spring saturation) once per control period and hold it over the
        physics steps (default), or at every physics step. Over a 20 s, 0.6 MPa
        sine the two differ by < 0.01 deg; "physics" costs about 50 % more time
        (tests/test_plant.py, docs/plant.md).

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
                 python_rate: str = "control") -> None:
        import mujoco  # heavy: kept off the import path of pamsim

        quiet_mujoco()  # its warnings end the run in one line, not on stdout and in a file
        self._mj = mujoco
        if python_rate not in ("control", "physics"):
            raise ConfigError(f"python_rate must be 'control' or 'physics', got {python_rate!r}")
        #: Where the Python part of the actuator model runs: once per control period
        #: (held over its physics steps, the default: see docs/plant.md) or every step.
        self.python_rate = python_rate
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
        self.model, _ = build_model(self.params, self.load_kg, self.physics_dt)
        self.data = mujoco.MjData(self.model)
        # views of the actuators' gain and bias parameters, rewritten every period
        self._gain = [self.model.actuator_gainprm[i] for i in range(2)]
        self._bias = [self.model.actuator_biasprm[i] for i in range(2)]
        self._gravity_moment: float | None = None
        p = self.params
        self._f = p.force
        self._slip = [MaxwellSlip(p.hysteresis_weights, p.hysteresis_preslip_m,
                                  p.slip_per_pa) for _ in range(2)]
        # moment arms dL/dtheta of the two tendons are +R, -R (eq. 1) over the whole range
        self._radius = p.pulley_radius_m
        # the cable of each tendon, its length beyond the muscle's (set at reset)
        self._cable = [0.0, 0.0]
        self._joint_constants(p)
        self._tau = (p.valve_tau_fill_s, p.valve_tau_exhaust_s)
        self._ring = max(int(math.ceil(p.transport_delay_s / self.ts)) + 2, 2)
        self._delay_steps(p)
        # pot + ADC: volts per degree, LSB [V]
        self._v_per_deg = p.pot_excitation_v / p.pot_travel_deg
        self._lsb = 2.0 * p.adc_range_v / 2 ** p.adc_bits
        self._code_max = 2 ** (p.adc_bits - 1) - 1
        self._v_mid = 0.5 * p.pot_excitation_v
        self.reset()

    def _delay_steps(self, p: PlantParams) -> None:
        """The delay in physics steps as MuJoCo's zero-order-held history applies it:
        whole control periods and the physics steps of the period before it arrives."""
        n_delay = round(p.transport_delay_s / self.physics_dt)
        if not math.isclose(n_delay * self.physics_dt, p.transport_delay_s, rel_tol=1e-9,
                            abs_tol=1e-12):
            raise ConfigError(f"transport_delay_s={p.transport_delay_s!r} s is not a whole "
                              f"number of physics steps of {self.physics_dt!r} s")
        self._delay_whole, self._delay_first = divmod(n_delay, self._nsub)

    def _joint_constants(self, p: PlantParams) -> None:
        """The spring's, the damping's and the friction's constants (Plant.__init__)."""
        self._k_ret = p.return_stiffness_nm_per_rad
        self._theta_sat = (None if math.isinf(p.return_saturation_deg)
                           else p.return_saturation_deg * DEG)
        self._k_lin = p.return_linear_share * self._k_ret
        self._k_sat = self._k_ret - self._k_lin
        self._tanh_f = p.tanh_friction_nm
        self._c_visc = p.joint_damping_nms_per_rad
        # the muscles' own damping per pascal of pressure [N s/m/Pa]: a velocity term of
        # the actuator's gain, so a slack muscle (clamped by forcerange) has none
        self._b_per_pa = p.muscle_damping_ns_per_m_mpa / MPA
        self._tanh_inv_w = 1.0 / p.tanh_friction_rate_rad_s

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
        mj, m, d = self._mj, self.model, self.data
        mj.mj_resetData(m, d)
        p0 = self.p0_mpa * MPA
        d.qpos[0] = theta0 * DEG
        d.ctrl[:] = p0
        d.act[:] = p0
        for i in range(2):
            n = int(m.actuator_history[i, 0])
            if n:
                mj.mj_initCtrlHistory(m, d, i, None, np.full((n, 1), p0))
            m.actuator_dynprm[i, 0] = self._tau[0]
        self._dyn_state, self._tau_ext = [0, 0], 0.0
        self._warning = d.warning.number  # a view: MuJoCo's warning counters
        mj.mj_forward(m, d)
        r_theta0 = self._radius * float(d.qpos[0])
        self._y_prev = [r_theta0, -r_theta0]  # length changes from y_N (eq. 1)
        # the tendons follow eq. 1 exactly, so the cable is a constant: tendon length
        # less muscle length
        yn = self._f.yn_m
        self._cable = [float(d.ten_length[0]) - (yn + r_theta0),
                       float(d.ten_length[1]) - (yn - r_theta0)]
        for s in self._slip:
            s.reset()
        self._apply_python_forces(d.act.tolist())
        self._cmds = [(self.p0_mpa, self.p0_mpa)] * self._ring
        self._cmd = (self.p0_mpa, self.p0_mpa)
        self._k = 0
        self._rng = np.random.default_rng(self.seed)
        self._noise_i = _NOISE_BLOCK  # noise is drawn in blocks, reproducibly per seed
        return self.measure()

    def step(self, delta_p_mpa: float, tau_ext: float = 0.0) -> float:
        """Apply ``dP`` split by eq. 3 (and an external joint torque ``tau_ext`` [N m]) for
        one period ``ts``; measured angle after it [deg]."""
        p_a, p_p = split(delta_p_mpa, self.p0_mpa, self.params.p_max_mpa)
        return self.step_pressures(p_a, p_p, tau_ext)

    def step_pressures(self, p_a_mpa: float, p_p_mpa: float, tau_ext: float = 0.0) -> float:
        """Command both muscle pressures for one period ``ts`` with ``tau_ext`` [N m] on the
        joint (added to ``qfrc_applied``); measured angle after it [deg]."""
        p_max = self.params.p_max_mpa
        p_a = _check_pressure("anterior", p_a_mpa, p_max)
        p_p = _check_pressure("posterior", p_p_mpa, p_max)
        self._tau_ext = as_float("tau_ext", tau_ext, "N m") if tau_ext else 0.0
        d = self.data
        k = self._k
        self._cmd = cmd_now = (p_a, p_p)
        self._cmds[k % self._ring] = cmd_now
        ctrl = d.ctrl
        ctrl[0] = p_a * MPA
        ctrl[1] = p_p * MPA
        # the valve's command changes where the delayed command arrives, n_first physics
        # steps into the period; each part of the period fills or exhausts by its own
        # command (the lag never changes direction inside a part: its command is fixed)
        # (the ring holds delay_whole + 2 commands or more and starts filled with P0, so
        # the slots of the periods before the first are P0)
        j = k - self._delay_whole
        cmds, ring = self._cmds, self._ring
        parts = ((self._delay_first, cmds[(j - 1) % ring]),
                 (self._nsub - self._delay_first, cmds[j % ring]))
        try:
            if self.python_rate == "control":
                self._apply_python_forces(d.act.tolist())
            for n, cmd in parts:
                if n:
                    self._step_part(n, cmd)
        except ArithmeticError as exc:  # overflow in the PAM terms: the state ran away
            raise PhysicsError(f"the simulation diverged at t = {self.time_s:.3f} s "
                               f"({type(exc).__name__}: {exc}): the plant parameters "
                               f"give a plant that cannot be simulated") from None
        self._k = k + 1
        if any(self._warning.tolist()):
            self._raise_warning()
        theta = d.qpos[0]
        if not (math.isfinite(theta) and math.isfinite(d.qvel[0])):
            raise PhysicsError(f"non-finite state at t = {self.time_s:.3f} s: "
                               f"qpos={theta!r}, qvel={d.qvel[0]!r}")
        return self.measure()

    def _step_part(self, n: int, cmd: tuple[float, float]) -> None:
        """``n`` physics steps with the valves driven towards ``cmd`` [MPa]."""
        m, d = self.model, self.data
        act = d.act.tolist()
        for i in (0, 1):
            s = 0 if cmd[i] * MPA >= act[i] else 1  # fill or exhaust
            if s != self._dyn_state[i]:
                m.actuator_dynprm[i, 0] = self._tau[s]
                self._dyn_state[i] = s
        if self.python_rate == "control":
            self._mj.mj_step(m, d, n)
        else:
            for _ in range(n):
                self._apply_python_forces(d.act.tolist())
                self._mj.mj_step(m, d, 1)

    def measure(self) -> float:
        """Sample the potentiometer through the DAQ's ADC [deg] (true angle if noise is off)."""
        theta = float(self.data.qpos[0]) / DEG
        if not self.sensor_noise:
            return theta
        i = self._noise_i
        if i == _NOISE_BLOCK:
            self._noise = (self._rng.standard_normal(_NOISE_BLOCK) * self.params.adc_noise_v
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
            if self._noise_i == _NOISE_BLOCK:
                self._noise, self._noise_i = (self._rng.standard_normal(_NOISE_BLOCK)
                                              * self.params.adc_noise_v).tolist(), 0
            i, take = self._noise_i, min(n - len(out), _NOISE_BLOCK - self._noise_i)
            out += self._noise[i:i + take]
            self._noise_i = i + take
        return np.array(out)

    @property
    def time_s(self) -> float:
        """Simulated time ``k ts`` [s] from the integer period counter."""
        return self._k * self.ts

    @property
    def state(self) -> dict[str, float]:
        """True angle and velocity, commanded and actual pressures, muscle forces and lengths."""
        d, f = self.data, self._f
        theta = float(d.qpos[0])
        r_theta = self._radius * theta
        y_a, y_p = f.yn_m + r_theta, f.yn_m - r_theta
        pa, pp = d.act.tolist()
        sa, sp = self._slip
        return {
            "theta_deg": theta / DEG,
            "omega_deg_s": float(d.qvel[0]) / DEG,
            "p_a_cmd_mpa": self._cmd[0],
            "p_p_cmd_mpa": self._cmd[1],
            "p_a_mpa": pa / MPA,
            "p_p_mpa": pp / MPA,
            "f_a_n": max(f.area_m2 * pa * f.c(y_a, pa) + sa.tension(pa), 0.0),
            "f_p_n": max(f.area_m2 * pp * f.c(y_p, pp) + sp.tension(pp), 0.0),
            "l_a_m": y_a,
            "l_p_m": y_p,
        }

    def muscle_lengths(self) -> tuple[float, float]:
        """Muscle lengths ``(y_A, y_P)`` now [m].

        Eq. 1 from the current angle: MuJoCo's ``ten_length`` is computed at the start
        of a physics step, one step behind ``qpos`` after :func:`mujoco.mj_step`, and
        tests/test_mjcf.py checks that the compiled tendons follow eq. 1 exactly.
        """
        r_theta = self.params.pulley_radius_m * float(self.data.qpos[0])
        yn = self._f.yn_m
        return yn + r_theta, yn - r_theta

    def energy(self) -> float:
        """Mechanical energy at the current pressures [J]: kinetic, gravity, return spring,
        muscles (their potential at fixed pressure) and the stuck hysteresis elements."""
        mj, m, d = self._mj, self.model, self.data
        mj.mj_energyPos(m, d)
        mj.mj_energyVel(m, d)
        theta = float(d.qpos[0])
        # MuJoCo's potential includes the joint spring with its current tangent
        # parameters; use the return spring's own energy instead
        k_tan = m.jnt_stiffness[0]
        spring_native = 0.5 * k_tan * (theta - m.qpos_spring[0]) ** 2
        e = d.energy[0] - spring_native + d.energy[1] + self.params.spring_energy(theta)
        for i, (y, s) in enumerate(zip(self.muscle_lengths(), self._slip, strict=True)):
            p = float(d.act[i])
            e += self._f.potential(p, y) + s.energy(p)
        return float(e)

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
        """Net static torque at ``theta`` with held pressures and no hysteresis [N m].

        ``R (F_P - F_A) - S(theta) - M g r sin(theta)`` with the Tondu-Lopez tensions at
        the lengths of eq. 1: the torque balance the simulation must settle on.
        """
        p, f = self.params, self._f
        th = theta_deg * DEG
        r = p.pulley_radius_m
        f_a = f.tension(p_a_mpa * MPA, f.yn_m + r * th)
        f_p = f.tension(p_p_mpa * MPA, f.yn_m - r * th)
        return r * (f_p - f_a) - p.spring_torque(th) - self.gravity_moment() * math.sin(th)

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
    def _apply_python_forces(self, act: list[float]) -> None:
        """Hysteresis, the force law's quadratic term and the spring's saturation,
        held over the coming control period (qfrc_applied), and the spring's tangent."""
        m, d, f = self.model, self.data, self._f
        theta = float(d.qpos[0])
        r_theta = self._radius * theta
        y_prev = self._y_prev
        sa, sp = self._slip
        pa, pp = act
        # eq. 1 (see muscle_lengths); the muscle's tension goes to MuJoCo's affine gain,
        # F = -(g0 + g1 L + g2 V) P with L the tendon length: the force law's tangent at
        # this length and pressure, the braid friction of the Maxwell-slip elements (held
        # over the period) and the muscle's damping; beyond the free contraction the
        # tension is negative and MuJoCo's forcerange clamps the whole of it to zero (a
        # slack muscle neither pulls nor damps nor rubs)
        dya, dyp = r_theta, -r_theta
        self._set_gain(0, f.yn_m + dya, pa, sa.update(dya - y_prev[0]) * sa.slip_per_pa)
        self._set_gain(1, f.yn_m + dyp, pp, sp.update(dyp - y_prev[1]) * sp.slip_per_pa)
        y_prev[0], y_prev[1] = dya, dyp
        tau = 0.0
        # return spring: native tangent stiffness about theta_k plus the constant offset
        if self._theta_sat is None:
            m.jnt_stiffness[0] = self._k_ret
            m.qpos_spring[0] = 0.0
        else:
            x = theta / self._theta_sat
            c = math.cosh(min(abs(x), _COSH_MAX))  # 1 / cosh^2 is 0 to double precision
            m.jnt_stiffness[0] = self._k_lin + self._k_sat / (c * c)
            m.qpos_spring[0] = theta
            tau -= self._k_lin * theta + self._k_sat * self._theta_sat * math.tanh(x)
        # joint damping: the viscous part; with the regularised friction F tanh(omega /
        # omega_s) its tangent at the current velocity is added (integrated implicitly,
        # like the spring's tangent stiffness) and the constant remainder held in
        # qfrc_applied
        c_joint = self._c_visc
        if self._tanh_f:
            w = float(d.qvel[0])
            x = w * self._tanh_inv_w
            c = math.cosh(min(abs(x), _COSH_MAX))
            c_tan = self._tanh_f * self._tanh_inv_w / (c * c)
            c_joint += c_tan
            tau -= self._tanh_f * math.tanh(x) - c_tan * w
        m.dof_damping[0] = c_joint
        d.qfrc_applied[0] = tau + self._tau_ext

    def _set_gain(self, i: int, y_m: float, p_pa: float, slip: float) -> None:
        """Actuator ``i``'s affine gain and bias: the tangent of the tension ``A0 P c(y, P)``
        in length and pressure at ``(y_m, p_pa)``, ``A0 ((c + P_k c_P) P - c_P P_k^2)``
        with its slope in length, plus the slip elements' tension per pascal ``slip``
        [N/Pa] and the muscle's damping."""
        f, g, h = self._f, self._gain[i], self._bias[i]
        c, dc, cp = f.tangent(y_m, p_pa)
        g[0] = -f.area_m2 * (c + cp * p_pa - dc * (y_m + self._cable[i])) - slip
        g[1] = -f.area_m2 * dc
        g[2] = -self._b_per_pa
        h[0] = f.area_m2 * cp * p_pa * p_pa

    def _raise_warning(self) -> None:
        for i, n in enumerate(self._warning.tolist()):
            if n:
                name = self._mj.mjtWarning(i).name
                info = self.data.warning[i].lastinfo
                raise PhysicsError(f"MuJoCo warning {name} at t = {self.time_s:.3f} s "
                                   f"(count {n}, info {info}): the simulation became "
                                   f"unstable; if the plant parameters were changed, check "
                                   f"them")
