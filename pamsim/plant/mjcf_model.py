"""The rig's MJCF compiled with a set of plant parameters.

``mjcf/rig.xml`` is the model file; :func:`build_model` loads it as an ``MjSpec``,
writes the parameters into it (geometry, masses, damping, delay, the valve range and
the config attributes of the ``pamsim.muscle`` and ``pamsim.joint`` plugins, which
carry the rest of the physics) and compiles it. :class:`pamsim.plant.Plant` and the
rig FMU's build both start from it; the model needs nothing from Python to step.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import ConfigError
from ..resources import RIG_XML_NAME, SCENE_XML_NAME, mjcf_dir
from ..units import MPA
from .params import PlantParams
from .plugin import JOINT_PLUGIN, MUSCLE_PLUGIN, load_plugin

__all__ = ["rig_xml", "scene_xml", "build_model", "plugin_config", "MUSCLE_FIELDS",
           "JOINT_FIELDS"]


def rig_xml() -> Path:
    """The rig's MJCF (the model file)."""
    return mjcf_dir() / RIG_XML_NAME


def scene_xml() -> Path:
    """The scene that includes the rig (floor, light, a camera on the rig)."""
    return mjcf_dir() / SCENE_XML_NAME


#: Gap between the tendon attachment sites and the wrap cylinder [m] (rig.xml: MuJoCo
#: needs a wrapped tendon's sites outside the cylinder).
_SITE_GAP_M = 1.0e-4

#: PlantParams fields that are config attributes of the muscles' plugin instance.
MUSCLE_FIELDS = ("muscle_diameter_m", "braid_angle_deg", "tondu_k", "tondu_k_rise",
                 "tondu_k_pressure_mpa", "deflated_length_m", "nominal_length_m",
                 "valve_tau_fill_s", "valve_tau_exhaust_s", "hysteresis_frac",
                 "hysteresis_scale", "hysteresis_weights", "hysteresis_preslip_m",
                 "muscle_damping_ns_per_m_mpa")
#: PlantParams fields that are config attributes of the joint's plugin instance.
JOINT_FIELDS = ("return_stiffness_nm_per_rad", "return_linear_share", "return_saturation_deg",
                "tanh_friction_nm", "tanh_friction_rate_rad_s")


def _text(value) -> str:
    """A config attribute's text: the shortest repr that reads back as the same double."""
    if isinstance(value, tuple):
        return " ".join(repr(float(v)) for v in value)
    return repr(float(value))


def plugin_config(params: PlantParams) -> dict[str, dict[str, str]]:
    """The plugins' config attributes for ``params``: plugin name -> key -> text."""
    return {MUSCLE_PLUGIN: {k: _text(getattr(params, k)) for k in MUSCLE_FIELDS},
            JOINT_PLUGIN: {"joint": "pulley",
                           **{k: _text(getattr(params, k)) for k in JOINT_FIELDS}}}


def _nsample(delay_s: float, dt: float) -> int:
    return 0 if delay_s == 0 else int(math.ceil(delay_s / dt - 1e-9)) + 2


def _geometry(spec, params: PlantParams, load_kg: float) -> None:
    import mujoco  # heavy: kept off the import path of pamsim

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


def build_model(params: PlantParams, load_kg: float = 0.0, physics_dt: float = 0.001,
                xml: Path | None = None):
    """Compile ``mjcf/rig.xml`` (or ``xml``, a file that includes it) with ``params`` and a
    load of ``load_kg`` at the load site; the ``MjModel``."""
    import mujoco  # heavy: kept off the import path of pamsim

    load_plugin()
    spec = mujoco.MjSpec.from_file(str(xml if xml is not None else rig_xml()))
    spec.option.timestep = physics_dt
    spec.option.gravity = [0.0, 0.0, -params.gravity_m_s2]
    _geometry(spec, params, load_kg)
    joint = spec.joint("pulley")
    joint.stiffness = [0.0, 0.0, 0.0]  # the return spring is the joint plugin's
    joint.damping = [params.joint_damping_nms_per_rad, 0.0, 0.0]
    joint.frictionloss = params.joint_frictionloss_nm
    config = plugin_config(params)
    for plugin in spec.plugins:
        if plugin.plugin_name in config:
            plugin.config = {**plugin.config, **config[plugin.plugin_name]}
    p_max = params.p_max_mpa * MPA
    for name in ("anterior", "posterior"):
        act = spec.actuator(name)
        act.ctrlrange = [0.0, p_max]
        act.delay = params.transport_delay_s
        act.nsample = _nsample(params.transport_delay_s, physics_dt)
    try:
        return spec.compile()
    except ValueError as exc:  # MuJoCo refuses the geometry or the masses
        raise ConfigError(f"MuJoCo cannot build the rig from these plant parameters: "
                          f"{' '.join(str(exc).split())}") from None
