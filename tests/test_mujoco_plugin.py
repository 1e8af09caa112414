"""pamsim's MuJoCo plugins on plain MuJoCo: the terms against their own formulas at chosen
states, MuJoCo's state functions, and plain MuJoCo against pamsim.Plant."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pamsim.mjcf
import pytest
from force_law import slip_per_pa, tondu

import pamsim
from pamsim.plant import Plant, PlantParams, build_model
from pamsim.plant.plugin import load_plugin, plugin_library, plugin_version
from pamsim.units import DEG, MPA


@pytest.fixture(scope="module")
def plain():
    """The rig as a MuJoCo user opens it: the library loaded, the model file as it is."""
    mujoco.mj_loadPluginLibrary(str(pamsim.mjcf.plugin_library()))
    return mujoco.MjModel.from_xml_path(str(pamsim.mjcf.path("rig.xml")))


def _at(model, theta_deg: float, p_pa, omega: float = 0.0):
    """Data at rest (slip elements relaxed) at an angle, with pressures, forwarded."""
    d = mujoco.MjData(model)
    d.qpos[0] = theta_deg * DEG
    d.qvel[0] = omega
    d.act[:] = p_pa
    mujoco.mj_forward(model, d)
    return d


def test_the_library_carries_the_installed_mujocos_version():
    assert plugin_version(plugin_library())[0] == mujoco.mj_version()
    assert load_plugin() == plugin_library()


@pytest.mark.parametrize("theta_deg, p_mpa", [(0.0, 0.2), (10.0, 0.5), (-20.0, 0.9),
                                               (25.0, 0.05)])
def test_the_muscle_force_is_the_tondu_lopez_law(plain, theta_deg, p_mpa):
    """At rest, with the slip elements relaxed: each muscle pulls A0 P (a (1 - k(P)
    eps)^2 - b) at its length of eq. 1, never pushes."""
    p = PlantParams()
    d = _at(plain, theta_deg, (p_mpa * MPA, p_mpa * MPA))
    r_theta = p.pulley_radius_m * theta_deg * DEG
    for i, y in enumerate((p.nominal_length_m + r_theta, p.nominal_length_m - r_theta)):
        want = max(tondu(p, y, p_mpa * MPA), 0.0)
        assert -d.actuator_force[i] == pytest.approx(want, rel=1e-9, abs=1e-9)
    assert max(d.actuator_force) <= 0.0


def test_the_muscles_damping_is_b_p_times_the_rate(plain):
    p = PlantParams()
    w = 0.4  # [rad/s]
    still, moving = _at(plain, 5.0, (0.5e6, 0.5e6)), _at(plain, 5.0, (0.5e6, 0.5e6), w)
    for i, sign in ((0, 1.0), (1, -1.0)):  # the anterior lengthens with theta
        extra = moving.actuator_force[i] - still.actuator_force[i]
        want = -p.muscle_damping_ns_per_m_mpa * 0.5 * sign * p.pulley_radius_m * w
        assert extra == pytest.approx(want, rel=1e-9)


def test_the_joint_plugin_is_the_spring_and_the_regularised_friction():
    p = dataclasses.replace(PlantParams(), return_linear_share=0.4, return_saturation_deg=15.0)
    model = build_model(p)
    for theta_deg, w in ((0.0, 0.3), (20.0, 0.0), (-35.0, -2.0)):
        d = _at(model, theta_deg, (0.0, 0.0), w)
        th, ts = theta_deg * DEG, p.return_saturation_deg * DEG
        spring = p.return_stiffness_nm_per_rad * (0.4 * th + 0.6 * ts * math.tanh(th / ts))
        friction = p.tanh_friction_nm * math.tanh(w / p.tanh_friction_rate_rad_s)
        damping = p.joint_damping_nms_per_rad * w
        assert d.qfrc_passive[0] == pytest.approx(-spring - friction - damping, rel=1e-12,
                                                  abs=1e-12)


def _force_loop(model, p_pa: float, amp_deg: float, n_cycles: int = 3, n: int = 400):
    """The anterior muscle's force along a slow triangle of the joint at a held pressure,
    from 0 up to +amp, down to -amp and back: the joint is placed at each angle (no
    velocity) and MuJoCo steps once."""
    d = mujoco.MjData(model)
    d.act[:] = p_pa
    d.ctrl[:] = p_pa
    k = np.arange(n_cycles * n) % n
    ang = amp_deg * np.where(k < n // 4, 4 * k / n, np.where(k < 3 * n // 4, 2 - 4 * k / n,
                                                               4 * k / n - 4))
    force = np.empty(ang.size)
    for k, a in enumerate(ang):
        d.qpos[0], d.qvel[0], d.act[:] = a * DEG, 0.0, p_pa
        mujoco.mj_step(model, d)
        force[k] = -d.actuator_force[0]
    return ang, force


@pytest.mark.parametrize("preslip, amp_deg", [((1e-3, 2e-3, 4e-3), 20.0),
                                              ((3e-3, 10e-3, 30e-3), 20.0)])
def test_a_slow_hysteresis_loop_is_as_wide_as_the_maxwell_slip_elements(preslip, amp_deg):
    """At mid-stroke (theta = 0), going up and going down, the force differs by the
    elements' slip forces, 2 h A0 P sum w_i z_i: an element whose pre-slip travel delta_i
    is shorter than the stroke's half a slips at both ends and has come back by a since,
    z_i = min(1, -1 + a / delta_i); a longer one never slips and is relaxed there."""
    p = dataclasses.replace(PlantParams(), hysteresis_preslip_m=preslip)
    p_pa = 0.4 * MPA
    n = 400
    ang, force = _force_loop(build_model(p), p_pa, amp_deg, n=n)
    up, down = 2 * n, 2 * n + n // 2  # the third cycle's 0 going up and going down
    assert ang[up] == 0.0 and ang[down] == 0.0 and ang[up + 1] > 0 > ang[down + 1]
    a = p.pulley_radius_m * amp_deg * DEG
    shares = sum(w * (min(1.0, -1.0 + a / dl) if dl < a else 0.0)
                 for w, dl in zip(p.hysteresis_weights, preslip, strict=True))
    up, down = force[up], force[down]
    assert up - down == pytest.approx(2 * slip_per_pa(p) * p_pa * shares, rel=1e-3)
    assert up - down > 0.0


@pytest.mark.parametrize("target_mpa, tau_name", [(0.7, "valve_tau_fill_s"),
                                                  (0.05, "valve_tau_exhaust_s")])
def test_a_valve_step_is_the_delay_then_the_first_order_lag(plain, target_mpa, tau_name):
    p = PlantParams()
    d = mujoco.MjData(plain)
    mujoco.mj_resetDataKeyframe(plain, d, 0)  # at rest at P0 = 0.2 MPa
    d.ctrl[:] = target_mpa * MPA
    dt, n_delay = plain.opt.timestep, round(p.transport_delay_s / plain.opt.timestep)
    pressure = []
    for _ in range(n_delay + 40):
        mujoco.mj_step(plain, d)
        pressure.append(d.act[0])
    pressure = np.asarray(pressure) / MPA
    assert np.all(pressure[:n_delay] == 0.2)  # nothing before the delay
    t = (np.arange(1, 41)) * dt  # since the command came through
    want = target_mpa + (0.2 - target_mpa) * np.exp(-t / getattr(p, tau_name))
    assert pressure[n_delay:] == pytest.approx(want, rel=1e-9)


def _steps(model, d, n: int, rng) -> np.ndarray:
    out = np.empty((n, 3))
    for k in range(n):
        d.ctrl[:] = rng.uniform(0.0, 0.9e6, 2)
        mujoco.mj_step(model, d)
        out[k] = d.qpos[0], d.act[0], d.plugin_state[0]
    return out


def test_state_functions_save_and_restore_the_plugins_state_exactly(plain):
    """mj_getState/mj_setState (with the plugin state and the command history),
    mj_copyData and mj_resetData: a run continued from a restored state is the same run."""
    d = mujoco.MjData(plain)
    mujoco.mj_resetDataKeyframe(plain, d, 0)
    _steps(plain, d, 300, np.random.default_rng(1))
    assert np.any(d.plugin_state != 0.0)
    sig = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(plain, sig))
    mujoco.mj_getState(plain, d, state, sig)
    copy = mujoco.MjData(plain)
    mujoco.mj_copyData(copy, plain, d)
    first = _steps(plain, d, 200, np.random.default_rng(2))
    mujoco.mj_setState(plain, d, state, sig)
    assert np.array_equal(_steps(plain, d, 200, np.random.default_rng(2)), first)
    assert np.array_equal(_steps(plain, copy, 200, np.random.default_rng(2)), first)
    mujoco.mj_resetData(plain, d)
    assert np.all(d.plugin_state == 0.0)


def test_plain_mujoco_with_the_plugin_is_the_plant(plain):
    """A closed-loop run of pamsim.Plant, its commanded pressures replayed on the model
    file through plain MuJoCo: the same joint angle at every period."""
    res = pamsim.track("sine-0.8hz", controller="dfismc", cycles=2, sensor_noise=False)
    rec = res.record
    d = mujoco.MjData(plain)
    mujoco.mj_resetDataKeyframe(plain, d, 0)
    theta = np.empty(len(rec["t_s"]))
    for k, (pa, pp) in enumerate(zip(rec["p_a_cmd_mpa"], rec["p_p_cmd_mpa"], strict=True)):
        theta[k] = d.qpos[0] / DEG  # the state at k, before its step (the record's)
        d.ctrl[:] = (pa * MPA, pp * MPA)
        mujoco.mj_step(plain, d, 5)
    assert np.max(np.abs(rec["theta_deg"])) > 10.0
    assert np.max(np.abs(theta - rec["theta_deg"])) < 1e-9


def test_a_bad_config_attribute_is_refused_by_the_compiler(tmp_path):
    text = pamsim.mjcf.path("rig.xml").read_text().replace(
        'key="tondu_k" value="1.0"', 'key="tondu_k" value="soft"')
    assert "soft" in text
    bad = tmp_path / "rig.xml"
    bad.write_text(text)
    load_plugin()
    with pytest.raises(ValueError, match="plugin"):
        mujoco.MjModel.from_xml_path(str(bad))


def test_the_plant_steps_the_model_it_builds():
    plant = Plant(sensor_noise=False)
    assert plant.model.nplugin == 2
    plant.reset()
    for _ in range(40):
        plant.step(0.5)
    assert plant.state["theta_deg"] > 1.0
