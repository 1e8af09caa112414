"""The rig's MJCF: it compiles, keeps eq. 1, agrees with PlantParams and steps cleanly."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from xml.parsers import expat

import mujoco
import numpy as np
import pytest

from pamsim.plant import PlantParams, build_model, rig_xml, scene_xml
from pamsim.plant.mjcf_model import plugin_config
from pamsim.plant.plugin import load_plugin
from pamsim.units import DEG, MPA

SECTION_ORDER = ("compiler", "extension", "option", "default", "asset", "worldbody", "tendon",
                 "actuator", "sensor", "keyframe")


@pytest.fixture(autouse=True, scope="module")
def _plugin():
    load_plugin()  # rig.xml names pamsim's plugins


@pytest.fixture(scope="module")
def rig():
    return mujoco.MjModel.from_xml_path(str(rig_xml()))


def test_scene_compiles_with_floor_and_light():
    m = mujoco.MjModel.from_xml_path(str(scene_xml()))
    assert m.geom("floor").type == mujoco.mjtGeom.mjGEOM_PLANE
    assert m.nlight >= 1
    assert m.nu == 2


def test_named_elements_the_code_uses(rig):
    assert rig.joint("pulley").type == mujoco.mjtJoint.mjJNT_HINGE
    for body in ("base", "pulley", "link"):
        rig.body(body)
    rig.site("load")
    for name in ("anterior", "posterior"):
        assert rig.tendon(name).id >= 0
        assert rig.actuator(name).trntype == mujoco.mjtTrn.mjTRN_TENDON
    assert rig.key("home").id == 0


def test_menagerie_layout():
    text = rig_xml().read_text()
    root = ET.fromstring(text)
    order = [child.tag for child in root if child.tag in SECTION_ORDER]
    assert order == list(SECTION_ORDER)
    lines = text.splitlines()
    depth = [0]
    bad = []

    def start(name, attrs):
        line = lines[parser.CurrentLineNumber - 1]
        if len(line) - len(line.lstrip(" ")) != 2 * depth[0]:
            bad.append(line)
        depth[0] += 1

    def end(name):
        depth[0] -= 1

    parser = expat.ParserCreate()
    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.Parse(text, True)
    assert bad == [], "elements not indented by two spaces per level"
    assert "\t" not in text


def test_every_physical_number_has_a_comment():
    """Each element carrying a physical value sits under a comment (its source)."""
    text = rig_xml().read_text()
    lines = text.splitlines()
    physical = re.compile(r'\b(mass|stiffness|damping|dynprm|delay|ctrlrange|range|size)="')
    for i, line in enumerate(lines):
        if physical.search(line) and "<geom name=\"floor\"" not in line:
            context = "\n".join(lines[max(0, i - 12):i + 1])
            assert "<!--" in context, f"no source comment near line {i + 1}: {line.strip()}"


def test_eq1_holds_over_the_joint_range():
    """y_A = y_N + R theta and y_P = y_N - R theta in the compiled model (eq. 1)."""
    params = PlantParams()
    model = build_model(params)
    l0 = model.tendon_length0[0]
    data = mujoco.MjData(model)
    r, yn = params.pulley_radius_m, params.nominal_length_m
    cable = l0 - yn
    lo, hi = model.jnt_range[0]
    for theta in np.linspace(lo, hi, 41):
        data.qpos[0] = theta
        mujoco.mj_forward(model, data)
        y_a, y_p = data.ten_length - cable
        assert y_a == pytest.approx(yn + r * theta, abs=1e-9)
        assert y_p == pytest.approx(yn - r * theta, abs=1e-9)
        np.testing.assert_allclose(data.ten_J[:, 0] if data.ten_J.ndim == 2 else data.ten_J,
                                   [r, -r], atol=1e-9)


def test_eq1_holds_for_another_radius():
    params = PlantParams(pulley_radius_m=0.025)
    model = build_model(params)
    l0 = model.tendon_length0[0]
    data = mujoco.MjData(model)
    data.qpos[0] = 40 * DEG
    mujoco.mj_forward(model, data)
    assert data.ten_length[0] - l0 == pytest.approx(0.025 * 40 * DEG, abs=1e-9)
    assert data.ten_length[1] - l0 == pytest.approx(-0.025 * 40 * DEG, abs=1e-9)


def test_file_agrees_with_plant_params(rig):
    """rig.xml is usable alone: its values are PlantParams' defaults (the single source)."""
    p = PlantParams()
    built = build_model(p)
    j = rig.joint("pulley")
    assert rig.jnt_stiffness[j.id] == 0.0  # the return spring is the joint plugin's
    assert rig.dof_damping[0] == pytest.approx(p.joint_damping_nms_per_rad)
    assert rig.dof_frictionloss[0] == pytest.approx(p.joint_frictionloss_nm)
    assert built.dof_frictionloss[0] == pytest.approx(p.joint_frictionloss_nm)
    assert rig.jnt_range[j.id] == pytest.approx(built.jnt_range[j.id])
    assert rig.geom("pulley_wrap").size[0] == pytest.approx(p.pulley_radius_m)
    assert rig.geom("link_bar").size[1] * 2 == pytest.approx(p.link_length_m)
    assert rig.site("load").pos[2] == pytest.approx(-p.load_arm_m)
    np.testing.assert_allclose(rig.body_mass, built.body_mass, rtol=1e-12)
    np.testing.assert_allclose(rig.site_pos, built.site_pos, atol=1e-12)
    for name in ("anterior", "posterior"):
        a, b = rig.actuator(name), built.actuator(name)
        assert a.ctrlrange == pytest.approx([0.0, p.p_max_mpa * MPA])
        assert rig.actuator_delay[a.id] == pytest.approx(p.transport_delay_s)
        np.testing.assert_array_equal(rig.actuator_history[a.id], built.actuator_history[b.id])
        assert rig.actuator_plugin[a.id] >= 0 and rig.actuator_actnum[a.id] == 1


def test_the_plugins_config_in_the_file_is_plant_params():
    """Every config attribute of the two plugin instances in rig.xml is the PlantParams
    default of the field it is named after (the same doubles), and nothing is missing."""
    spec = mujoco.MjSpec.from_file(str(rig_xml()))
    got = {pl.plugin_name: pl.config for pl in spec.plugins}
    for plugin, config in plugin_config(PlantParams()).items():
        assert set(got[plugin]) == set(config), plugin
        for key, text in config.items():
            want = [float(v) for v in text.split()] if key != "joint" else text
            value = [float(v) for v in got[plugin][key].split()] if key != "joint" else \
                got[plugin][key]
            assert value == want, (plugin, key)


def test_load_is_added_at_the_load_site():
    p = PlantParams()
    bare = build_model(p, load_kg=0.0)
    loaded = build_model(p, load_kg=2.5)
    assert loaded.body_subtreemass[loaded.body("pulley").id] == pytest.approx(
        bare.body_subtreemass[bare.body("pulley").id] + 2.5)
    d0, d1 = mujoco.MjData(bare), mujoco.MjData(loaded)
    for m, d in ((bare, d0), (loaded, d1)):
        mujoco.mj_forward(m, d)
    # the joint-space inertia grows by m r^2 plus the sphere's own (radius 4 cm)
    extra = d1.M[0] - d0.M[0]
    assert extra == pytest.approx(2.5 * (p.load_arm_m ** 2 + 0.4 * 0.04 ** 2), rel=1e-6)


def test_scene_steps_with_control_noise_without_warnings():
    m = mujoco.MjModel.from_xml_path(str(scene_xml()))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    for _ in range(3000):
        d.ctrl[:] = np.clip(d.ctrl + rng.normal(0, 0.02 * hi), lo, hi)
        mujoco.mj_step(m, d)
    assert not d.warning.number.any()
    assert math.isfinite(d.qpos[0]) and abs(d.qpos[0]) <= m.jnt_range[0, 1] + 0.05
