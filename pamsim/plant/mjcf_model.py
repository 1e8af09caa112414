"""The rig's MJCF compiled with a set of plant parameters.

``mjcf/rig.xml`` is the model file; :func:`build_model` loads it as an ``MjSpec``,
writes the parameters into it (geometry, masses, damping, spring, valve lag, delay,
the affine part of the force law) and compiles it. :class:`pamsim.plant.Plant` and
the rig FMU's build both start from it.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import ConfigError
from ..pressure import P0_MPA
from ..resources import RIG_XML_NAME, SCENE_XML_NAME, mjcf_dir
from ..units import MPA
from .params import PlantParams

__all__ = ["rig_xml", "scene_xml", "build_model"]


def rig_xml() -> Path:
    """The rig's MJCF (the model file)."""
    return mjcf_dir() / RIG_XML_NAME


def scene_xml() -> Path:
    """The scene that includes the rig (floor and light)."""
    return mjcf_dir() / SCENE_XML_NAME


#: Gap between the tendon attachment sites and the wrap cylinder [m] (rig.xml: MuJoCo
#: needs a wrapped tendon's sites outside the cylinder).
_SITE_GAP_M = 1.0e-4

def _nsample(delay_s: float, dt: float) -> int:
    return 0 if delay_s == 0 else int(math.ceil(delay_s / dt - 1e-9)) + 2


def build_model(params: PlantParams, load_kg: float = 0.0, physics_dt: float = 0.001):
    """Compile ``mjcf/rig.xml`` with ``params`` and a load of ``load_kg`` at the load site.

    Returns ``(model, tendon_length_at_zero_m)``; the actuator gains are set for the
    compiled geometry (the tendons' length at theta = 0 is y_N plus the cable).
    """
    import mujoco  # heavy: kept off the import path of pamsim

    spec = mujoco.MjSpec.from_file(str(rig_xml()))
    spec.option.timestep = physics_dt
    spec.option.gravity = [0.0, 0.0, -params.gravity_m_s2]
    r = params.pulley_radius_m
    spec.geom("pulley_disc").size = [r, 0.025, 0.0]
    spec.geom("pulley_wrap").size = [r, 0.03, 0.0]
    spec.geom("pulley_disc").mass = params.pulley_mass_kg
    anchor_z = params.nominal_length_m + params.cable_length_m
    for name, sx in (("anterior", 1.0), ("posterior", -1.0)):
        y = spec.site(f"{name}_anchor").pos[1]
        spec.site(f"{name}_anchor").pos = [sx * r, y, anchor_z]
        spec.site(f"{name}_attach").pos = [0.0, y, -(r + _SITE_GAP_M)]
    bar = spec.geom("link_bar")
    bar.fromto = [0.0, 0.0, 0.0, 0.0, 0.0, -params.link_length_m]
    bar.mass = params.link_mass_kg
    spec.site("load").pos = [0.0, 0.0, -params.load_arm_m]
    if load_kg > 0:
        body = spec.body("link").add_body(name="load_mass", pos=[0.0, 0.0, -params.load_arm_m])
        body.add_geom(name="load_mass", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.04, 0, 0],
                      mass=load_kg, group=2, contype=0, conaffinity=0, material="load")
    joint = spec.joint("pulley")
    joint.stiffness = [params.return_stiffness_nm_per_rad, 0.0, 0.0]
    joint.damping = [params.joint_damping_nms_per_rad, 0.0, 0.0]
    joint.frictionloss = params.joint_frictionloss_nm
    p_max = params.p_max_mpa * MPA
    for name in ("anterior", "posterior"):
        act = spec.actuator(name)
        act.dynprm[0] = params.valve_tau_fill_s
        act.ctrlrange = [0.0, p_max]
        act.actrange = [0.0, p_max]
        act.delay = params.transport_delay_s
        act.nsample = _nsample(params.transport_delay_s, physics_dt)
    try:
        model = spec.compile()
    except ValueError as exc:  # MuJoCo refuses the geometry or the masses
        raise ConfigError(f"MuJoCo cannot build the rig from these plant parameters: "
                          f"{' '.join(str(exc).split())}") from None
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    l_ten0 = float(data.ten_length[0])
    f = params.force
    # F = -(g0 + g1 L) P + bias, the tangent of the tension A0 P c(y, P) in length and
    # pressure at y_N and Table 1's P0 (the plant replaces it with the tangent at the
    # current length and pressure every period)
    p0 = P0_MPA * MPA
    c, dc, cp = f.c(f.yn_m, p0), f.dc_dy(f.yn_m, p0), f.dc_dp(f.yn_m, p0)
    for i in range(2):
        model.actuator_gainprm[i, 0] = -f.area_m2 * (c + cp * p0 - dc * l_ten0)
        model.actuator_gainprm[i, 1] = -f.area_m2 * dc
        model.actuator_biasprm[i, 0] = f.area_m2 * cp * p0 * p0
    return model, l_ten0
