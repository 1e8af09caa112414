"""Physics of the MuJoCo plant: dead time, hysteresis, statics, settling, load, robustness.

The plugin's terms are checked against the force law's own formulas in
tests/test_mujoco_plugin.py; here the plant is looked at as a whole."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from force_law import free_contraction, slip_per_pa, tondu

from pamsim.errors import ConfigError, PhysicsError
from pamsim.loop import SimIO
from pamsim.plant import STATE_KEYS, Plant, PlantParams
from pamsim.units import DEG, INCH, MPA

TS = 0.005


def quiet(**changes) -> Plant:
    """A noise-free plant with some parameters changed."""
    load = changes.pop("load_kg", 0.0)
    p0 = changes.pop("p0_mpa", 0.2)
    return Plant(load_kg=load, p0_mpa=p0, sensor_noise=False,
                 params=dataclasses.replace(PlantParams(), **changes))


def run(plant: Plant, u) -> np.ndarray:
    y = [plant.reset()]
    for v in u:
        y.append(plant.step(float(v)))
    return np.asarray(y)


# -- interface ---------------------------------------------------------------------------
def test_state_has_the_contract_keys_and_eq1_lengths():
    plant = quiet()
    plant.reset()
    for _ in range(100):
        plant.step(0.1)
    s = plant.state
    assert tuple(s) == STATE_KEYS
    assert all(isinstance(v, float) for v in s.values())
    p = plant.params
    th = s["theta_deg"] * DEG
    assert s["l_a_m"] == pytest.approx(p.nominal_length_m + p.pulley_radius_m * th, abs=1e-9)
    assert s["l_p_m"] == pytest.approx(p.nominal_length_m - p.pulley_radius_m * th, abs=1e-9)
    assert (s["p_a_cmd_mpa"], s["p_p_cmd_mpa"]) == pytest.approx((0.1, 0.3))
    assert s["f_p_n"] > s["f_a_n"] > 0


def test_simio_drives_the_plant():
    plant = quiet()
    io = SimIO(plant)
    assert io.read() == 0.0
    for _ in range(60):
        io.write(0.1, 0.3)
    assert io.read() > 1.0
    assert io.extra()["p_p_cmd_mpa"] == pytest.approx(0.3)
    assert plant.model.nu == 2 and plant.data.qpos.shape == (1,)


@pytest.mark.parametrize("p0", [0.2, 0.4])
def test_reset_fills_the_delay_line_with_p0(p0):
    """At rest the muscles hold P0: the delayed history starts full of it, not empty."""
    plant = Plant(p0_mpa=p0, sensor_noise=False)
    plant.reset()
    for _ in range(40):  # longer than the transport delay
        assert plant.step(0.0) == 0.0
        assert plant.state["p_a_mpa"] == pytest.approx(p0, abs=1e-12)
        assert plant.state["p_p_mpa"] == pytest.approx(p0, abs=1e-12)


def test_reset_is_repeatable_and_seeded():
    a, b = Plant(seed=3), Plant(seed=3)
    u = 0.1 * np.sin(np.arange(300) * 0.05)
    ya, yb = run(a, u), run(b, u)
    np.testing.assert_array_equal(ya, yb)
    np.testing.assert_array_equal(run(a, u), ya)  # reset re-seeds
    assert not np.array_equal(run(Plant(seed=4), u), ya)


def test_potentiometer_noise_and_quantisation():
    plant = Plant(seed=0)
    plant.reset()
    samples = np.array([plant.measure() for _ in range(4000)])
    p = plant.params
    lsb_deg = 2 * p.adc_range_v / 2 ** p.adc_bits / (p.pot_excitation_v / p.pot_travel_deg)
    steps = np.unique(np.round(np.diff(np.unique(samples)) / lsb_deg, 6))
    assert steps[0] == pytest.approx(1.0)  # readings are whole ADC codes apart
    noise_deg = p.adc_noise_v / (p.pot_excitation_v / p.pot_travel_deg)
    assert np.std(samples) == pytest.approx(math.hypot(noise_deg, lsb_deg / math.sqrt(12)),
                                            rel=0.1)
    assert abs(np.mean(samples)) < 3 * lsb_deg
    off = Plant(sensor_noise=False)
    assert off.reset(5.0) == pytest.approx(5.0, abs=1e-12)


# -- dynamics ----------------------------------------------------------------------------
def test_step_moves_only_after_the_dead_time_and_settles_without_oscillating():
    """Dead time as the rig sees it: the angle leaves the potentiometer's noise band
    (3 sigma) 100-120 ms after the step; physically nothing moves before the transport
    delay, and the valve lag and the stuck hysteresis elements make the start slow."""
    plant = quiet()
    p = plant.params
    k0 = 40
    u = np.r_[np.zeros(k0), np.full(600, 0.4)]
    y = run(plant, u)[1:]  # y[k] is the angle after applying u[k]
    t = (np.arange(y.size) + 1 - k0) * TS  # time since the step
    assert np.all(y[t <= p.transport_delay_s] == 0.0)
    noise_deg = p.adc_noise_v / (p.pot_excitation_v / p.pot_travel_deg)
    t_dead = t[np.argmax(np.abs(y) > 3 * noise_deg)]
    assert 0.100 <= t_dead <= 0.120, t_dead
    final = y[-1]
    assert final > 10.0
    after = y[t > 0.3]
    assert np.max(y) <= final * 1.02 + 0.05  # no overshoot to speak of
    # no oscillation: the approach is monotone once the joint is past 90 % of the final value
    tail = after[after > 0.9 * final]
    assert np.all(np.diff(tail) > -0.02)
    assert np.std(y[-100:]) < 0.01


def test_fill_is_faster_than_exhaust():
    """The valve is a first-order lag behind the transport delay, slower exhausting."""
    plant = quiet()
    n = int(plant.params.transport_delay_s / TS) + 4
    t = n * TS - plant.params.transport_delay_s  # time since the command arrived
    plant.reset()
    for _ in range(n):
        plant.step_pressures(0.4, 0.4)
    rise = plant.state["p_a_mpa"] - 0.2
    plant.reset()
    for _ in range(n):
        plant.step_pressures(0.0, 0.0)
    fall = 0.2 - plant.state["p_a_mpa"]
    tf, te = plant.params.valve_tau_fill_s, plant.params.valve_tau_exhaust_s
    assert rise / 0.2 == pytest.approx(1 - math.exp(-t / tf), abs=1e-3)
    assert fall / 0.2 == pytest.approx(1 - math.exp(-t / te), abs=1e-3)
    assert rise > fall


@pytest.mark.parametrize("delay_s", [0.082, 0.090, 0.093, 0.094])
def test_valve_fills_and_exhausts_from_the_step_the_command_arrives(delay_s):
    """One period of a fill command, then exhaust: the pressure follows the two
    first-order lags, each from the physics step at which its command arrives through
    the transport delay (MuJoCo's zero-order-held history: ceil(delay / dt) steps),
    whatever part of a control period that is."""
    plant = quiet(transport_delay_s=delay_s)
    p = plant.params
    tf, te = p.valve_tau_fill_s, p.valve_tau_exhaust_s
    arrive = math.ceil(delay_s / plant.physics_dt - 1e-9) * plant.physics_dt
    plant.reset()
    n = int(delay_s / TS) + 6
    for k in range(n):
        plant.step_pressures(*((0.4, 0.4) if k == 0 else (0.0, 0.0)))
    t = n * TS - arrive  # time since the fill command arrived
    assert t > TS
    after_fill = 0.4 + (0.2 - 0.4) * math.exp(-TS / tf)
    expected = after_fill * math.exp(-(t - TS) / te)
    assert plant.state["p_a_mpa"] == pytest.approx(expected, abs=1e-6)


def test_a_delay_between_physics_steps_is_refused():
    with pytest.raises(ConfigError, match=r"transport_delay_s=0.0905 s is not a whole number "
                                          r"of physics steps of 0.001 s"):
        quiet(transport_delay_s=0.0905)
    # with a finer physics step the same delay is whole, and it runs
    Plant(sensor_noise=False, physics_dt=0.0005,
          params=dataclasses.replace(PlantParams(), transport_delay_s=0.0905)).step(0.1)


def test_regularised_friction_is_viscous_when_slow_and_coulomb_when_fast():
    """Passive joint torque at theta = 0 (the spring's is zero there): MuJoCo's viscous
    damping and the joint plugin's -F tanh(omega / omega_s)."""
    import mujoco

    plant = quiet()
    p = plant.params
    c, f, ws = p.joint_damping_nms_per_rad, p.tanh_friction_nm, p.tanh_friction_rate_rad_s
    for w in (0.02, -0.3, 0.7, 3.0, -10.0):
        plant.reset()
        plant.data.qvel[0] = w
        mujoco.mj_forward(plant.model, plant.data)
        torque = plant.data.qfrc_passive[0]
        assert torque == pytest.approx(-c * w - f * math.tanh(w / ws), rel=1e-9, abs=1e-12)
    # slow: a viscous damper of c + F / omega_s; fast: c omega plus a constant F
    assert f * math.tanh(0.02 / ws) == pytest.approx(0.02 * f / ws, rel=1e-3)
    assert f * math.tanh(10.0 / ws) == pytest.approx(f, rel=1e-9)


@pytest.mark.parametrize("pressures", [(0.1, 0.3), (0.0, 0.6), (0.35, 0.05), (0.0, 0.9)])
def test_static_equilibrium_matches_the_torque_balance(pressures):
    """Held pressures, no hysteresis: the joint rests where the force law balances (1 %)."""
    plant = quiet(hysteresis_scale=0.0)
    plant.reset()
    for _ in range(1600):
        plant.step_pressures(*pressures)
    expected = plant.static_angle_deg(*pressures)
    assert abs(expected) > 3.0
    assert plant.state["theta_deg"] == pytest.approx(expected, rel=0.01)
    assert abs(plant.state["omega_deg_s"]) < 0.01


def test_hysteresis_holds_the_joint_short_of_the_balance_by_the_slip_band():
    """With hysteresis the rest angle sits inside the band of +-slip torque."""
    plant = quiet()
    plant.reset()
    for _ in range(800):
        plant.step_pressures(0.1, 0.3)
    theta = plant.state["theta_deg"]
    free = plant.static_angle_deg(0.1, 0.3)
    slip = slip_per_pa(plant.params) * plant.params.pulley_radius_m * 0.4 * MPA  # both muscles
    k = (plant.static_torque(free - 0.5, 0.1, 0.3) - plant.static_torque(free + 0.5, 0.1, 0.3))
    band = slip / k  # [deg] (k per degree)
    assert free - 1.05 * band <= theta < free


def test_held_pressures_settle_from_a_released_angle():
    """Released at 12 deg with both muscles at P0: the joint returns (every term either
    stores or dissipates energy: it never swings beyond where it started) and rests
    near 0, within the slip band."""
    plant = quiet()
    plant.reset(12.0)
    theta = np.array([plant.step_pressures(0.2, 0.2) for _ in range(1000)])
    assert np.max(np.abs(theta)) <= 12.0
    assert np.min(theta) > -1.0  # it does not swing through to the other side
    assert abs(plant.state["omega_deg_s"]) < 0.01
    assert abs(plant.state["theta_deg"]) < 3.0  # back near 0, within the hysteresis band


# -- the muscles' own stiffness and the slack muscle ------------------------------------
def test_the_stiffness_p0_sets_comes_from_the_muscles():
    """Held torques at dP = 0 (pamsim.plant.stiffness): the joint stiffens with P0 and
    what the empty joint keeps is a small share of it at Table 1's 0.2 MPa."""
    from pamsim.plant.stiffness import (
        joint_stiffness,
        pressure_independent_share,
        stiffness_ratio,
    )

    k = joint_stiffness(None, (0.0, 0.2, 0.4))
    assert k[0.0] < k[0.2] < k[0.4]
    assert stiffness_ratio(k) >= 1.6
    assert pressure_independent_share(k) <= 0.30
    # the empty joint's stiffness is the return spring's (a linear spring: exactly K)
    p = PlantParams()
    assert k[0.0] == pytest.approx(p.return_stiffness_nm_per_rad * DEG, rel=0.01)


def test_free_contraction_grows_with_pressure_and_table1_sits_just_short_of_it():
    p = PlantParams()
    assert p.deflated_length_m == 22 * INCH and p.nominal_length_m == 15 * INCH  # Table 1
    eps0 = (p.deflated_length_m - p.nominal_length_m) / p.deflated_length_m  # 31.8 %
    e = [free_contraction(p, x * MPA) for x in (0.0, 0.2, 0.4, 0.9)]
    assert all(a < b for a, b in zip(e, e[1:], strict=False))
    assert e[1] > eps0  # the muscles are taut at P0
    assert e[1] - eps0 < 0.01  # ... within a percent of contraction of going slack
    assert tondu(p, p.nominal_length_m, 0.2 * MPA) > 0.0


def test_a_slack_muscle_neither_pulls_nor_damps():
    """Push the joint until the anterior muscle is shorter than its free length: MuJoCo
    clamps its whole tension (force law, braid friction, damping) to zero."""
    plant = quiet()
    plant.reset()
    for _ in range(400):
        plant.step_pressures(0.2, 0.2, tau_ext=-3.0)  # theta < 0 shortens the anterior
    p = plant.params
    y_a, _ = plant.muscle_lengths()
    y0 = p.deflated_length_m
    assert y0 - y_a > y0 * free_contraction(p, 0.2 * MPA)  # shorter than free
    assert plant.data.actuator_force[0] == 0.0
    assert plant.data.actuator_force[1] < 0.0  # the posterior still pulls
    assert plant.state["f_a_n"] == 0.0


def _free_frequency(load_kg: float) -> float:
    """Natural frequency of small free oscillations, every damping (viscous, regularised
    friction, Coulomb) and hysteresis off [rad/s]."""
    plant = quiet(load_kg=load_kg, joint_damping_nms_per_rad=0.0, hysteresis_scale=0.0,
                  tanh_friction_nm=0.0, joint_frictionloss_nm=0.0,
                  muscle_damping_ns_per_m_mpa=0.0)
    plant.reset(2.0)
    theta = np.array([plant.step_pressures(0.2, 0.2) for _ in range(600)])
    up = np.flatnonzero((theta[:-1] < 0) & (theta[1:] >= 0))
    assert up.size >= 2
    return 2 * math.pi / (np.mean(np.diff(up)) * TS)


def test_load_lowers_the_natural_frequency():
    w0, w1 = _free_frequency(0.0), _free_frequency(2.5)
    p = PlantParams()
    plant = quiet()
    j0 = float(plant.data.M[0])
    # the extra inertia m r^2 at the load site lowers wn by sqrt(J0 / (J0 + m r^2))
    assert w1 < 0.9 * w0
    assert w1 / w0 == pytest.approx(math.sqrt(j0 / (j0 + 2.5 * p.load_arm_m ** 2)), rel=0.02)


def _slip_share(plant: Plant, muscle: int) -> float:
    """``sum w_i z_i`` of a muscle's Maxwell-slip elements, from the plugin's state."""
    p = plant.params
    n = len(p.hysteresis_weights)
    z = plant.data.plugin_state[muscle * (n + 2):muscle * (n + 2) + n]
    return float(np.dot(p.hysteresis_weights, z))


@pytest.mark.slow
def test_quasi_static_loop_width_grows_with_p0_as_predicted(capsys):
    """A slow triangle in dP draws a theta-dP loop; its width at dP = 0 is the model's."""
    period = 100.0
    amp = 0.5  # a swing of about 18 deg
    widths = {}
    for p0 in (0.2, 0.3, 0.4):
        plant = quiet(p0_mpa=p0)
        n = int(1.25 * period / TS)
        t = np.arange(n) * TS
        u = amp * (2 / math.pi) * np.arcsin(np.sin(2 * math.pi * t / period))  # triangle
        plant.reset()
        theta, dp_act, omega = np.empty(n), np.empty(n), np.empty(n)
        wz = np.empty((n, 2))
        for k in range(n):
            plant.step(float(u[k]))
            s = plant.state
            theta[k], omega[k] = s["theta_deg"], s["omega_deg_s"]
            dp_act[k] = 0.5 * (s["p_p_mpa"] - s["p_a_mpa"])  # the pressure the muscles see
            wz[k] = _slip_share(plant, 0), _slip_share(plant, 1)
        down = np.flatnonzero((dp_act[:-1] > 0) & (dp_act[1:] <= 0))
        up = np.flatnonzero((dp_act[:-1] < 0) & (dp_act[1:] >= 0))
        up = up[up > down[0]]
        width = theta[down[0]] - theta[up[0]]
        # prediction: at dP = 0 both muscles hold P0; the joint sits off the frictionless
        # balance by the friction torque against the motion, so the loop is twice that
        # over the static stiffness. Friction: the Maxwell-slip elements (their state
        # in the plugin: R h A0 P0 |sum w z| per muscle), the viscous torque
        # c |omega| and the regularised joint friction F tanh(|omega| / omega_s)
        k_static = (plant.static_torque(-0.5, p0, p0) - plant.static_torque(0.5, p0, p0))
        k_static /= DEG  # [N m/rad]
        p = plant.params
        torque = 0.0
        for i in (down[0], up[0]):
            w = abs(omega[i]) * DEG
            torque += (p.pulley_radius_m * slip_per_pa(p) * p0 * MPA
                       * (abs(wz[i, 0]) + abs(wz[i, 1])))
            torque += p.joint_damping_nms_per_rad * w
            # both muscles taut at dP = 0: their damping b P0 each, R^2 at the joint
            torque += p.pulley_radius_m ** 2 * p.muscle_damping_ns_per_m_mpa * 2 * p0 * w
            torque += p.tanh_friction_nm * math.tanh(w / p.tanh_friction_rate_rad_s)
        pred = torque / k_static  # (2 x the mean of the two crossings) [rad]
        widths[p0] = (float(width), float(pred / DEG))
        assert width > 0.2  # clearly nonzero [deg]
        assert width == pytest.approx(pred / DEG, rel=0.08)
    with capsys.disabled():
        print("\nloop width at dP = 0 [deg] (measured, model):",
              {k: (round(a, 3), round(b, 3)) for k, (a, b) in widths.items()})
    assert widths[0.2][0] < widths[0.3][0] < widths[0.4][0]


@pytest.mark.slow
def test_sixty_seconds_at_the_largest_excursions_stay_clean():
    plant = Plant(seed=1)
    plant.reset()
    n = int(60.0 / TS)
    t = np.arange(n) * TS
    # full-range square and sine bursts: one muscle empty, the other at 0.9 MPa
    u = np.where(np.sin(2 * math.pi * 0.25 * t) >= 0, 0.7, -0.7)
    u[n // 2:] = 0.8 * np.sin(2 * math.pi * 1.5 * t[n // 2:])
    lo, hi = plant.model.jnt_range[0] / DEG
    peak = 0.0
    for k in range(n):
        y = plant.step(float(u[k]))
        assert math.isfinite(y)
        peak = max(peak, abs(plant.state["theta_deg"]))
    assert not plant.data.warning.number.any()
    assert 20.0 < peak <= hi - 1.0


# -- bad input ---------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_commands_are_refused(bad):
    plant = quiet()
    with pytest.raises(ConfigError, match="finite"):
        plant.step(bad)
    with pytest.raises(ConfigError, match=repr(bad)):
        plant.step_pressures(0.2, bad)


@pytest.mark.parametrize("p_a, p_p", [(-0.01, 0.2), (0.2, 0.95), (1.0, 0.0)])
def test_pressures_outside_the_valve_range_are_refused(p_a, p_p):
    plant = quiet()
    with pytest.raises(ConfigError, match="valve"):
        plant.step_pressures(p_a, p_p)


@pytest.mark.parametrize("kwargs, text", [
    ({"load_kg": -1.0}, "-1.0"),
    ({"load_kg": math.nan}, "nan"),
    ({"p0_mpa": 0.95}, "0.95"),
    ({"p0_mpa": -0.1}, "-0.1"),
    ({"ts": 0.005, "physics_dt": 0.0015}, "0.0015"),
    ({"ts": -1.0}, "-1.0"),
])
def test_bad_configuration_is_refused(kwargs, text):
    with pytest.raises(ConfigError, match=text):
        Plant(sensor_noise=False, **kwargs)


def test_bad_params_are_refused():
    with pytest.raises(ConfigError, match="valve_tau_fill_s"):
        PlantParams(valve_tau_fill_s=0.0)
    with pytest.raises(ConfigError, match="transport_delay_s"):
        PlantParams(transport_delay_s=-0.01)
    with pytest.raises(ConfigError, match="one entry per element"):
        PlantParams(hysteresis_weights=(1.0,))
    with pytest.raises(ValueError):
        Plant(params=PlantParams(link_mass_kg=math.inf))


def test_a_physics_failure_raises_instead_of_returning_nan(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    plant = quiet()
    plant.reset()
    plant.data.qvel[0] = math.nan
    with pytest.raises(PhysicsError, match="MuJoCo warning|non-finite"):
        plant.step(0.0)


def test_reset_outside_the_joint_range_is_refused():
    plant = Plant(sensor_noise=False)
    with pytest.raises(ConfigError, match="joint range"):
        plant.reset(100.0)


@pytest.mark.parametrize("kwargs", [{"load_kg": "heavy"}, {"ts": None}, {"p0_mpa": None}])
def test_non_numeric_arguments_are_value_errors(kwargs):
    with pytest.raises(ConfigError):
        Plant(**kwargs)


def test_hysteresis_weights_must_be_shares():
    with pytest.raises(ConfigError, match="sum"):
        PlantParams(hysteresis_weights=(1.0, 1.0, 1.0))
