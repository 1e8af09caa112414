"""The rig FMU's variable table (PAMRig.fmu): the one source of its modelDescription.xml
and config.h.

The run's own variables (inputs, outputs, load, noise switch, seed, P0) are written out
below; the plant parameters are not: :func:`variables` makes one parameter per field
of :class:`pamsim.plant.PlantParams` (a tuple field gives one per element,
``name_1``, ``name_2``, ...), with the field's ``#:`` comment as description, its unit
from the suffix of its name (:data:`UNIT_SUFFIXES`) and its value in the given
``PlantParams`` as start value. A field added to ``PlantParams`` becomes an FMU
parameter without an edit here.

Each entry has the keys of ``fmu/variables.py`` (``name``, ``vr``, ``type``,
``causality``, ``variability``, ``start``, ``unit``, ``field``, ``description``) plus

``state``     for outputs: the key of :data:`pamsim.plant.STATE_KEYS` it carries;
``compiled``  for plant parameters: the field is compiled into the rig's MuJoCo model
              (resources/), so the value cannot change without a rebuild;
``element``   for tuple fields: the element's index.
"""

from __future__ import annotations

import dataclasses
import inspect
import re

from controllers import PAPER_TS
from pamsim.errors import ConfigError
from pamsim.plant.factory import DEFAULT_SEED
from pamsim.plant.params import PlantParams
from pamsim.pressure import P0_MPA
from pamsim.units import DEG

__all__ = ["MODEL_NAME", "UNITS", "UNIT_SUFFIXES", "RUN_VARIABLES", "PARAM_VR0", "variables",
           "field_docs", "unit_of", "ENUMERATIONS"]

#: Model identifier: file name of the FMU and of its binaries.
MODEL_NAME = "PAMRig"
#: The rig has no enumerations.
ENUMERATIONS: dict = {}
#: Value reference of the first plant parameter; the others follow in field order.
PARAM_VR0 = 100

#: Units: name -> (SI base unit exponents, factor), for UnitDefinitions.
UNITS = {
    "1": ({}, 1.0),
    "s": ({"s": 1}, 1.0),
    "m": ({"m": 1}, 1.0),
    "kg": ({"kg": 1}, 1.0),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, 1.0),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0),
    "m/s2": ({"m": 1, "s": -2}, 1.0),
    "rad/s": ({"rad": 1, "s": -1}, 1.0),
    "Hz": ({"s": -1}, 1.0),
    "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, 1.0),
    "deg": ({"rad": 1}, DEG),
    "deg/s": ({"rad": 1, "s": -1}, DEG),
    "MPa": ({"kg": 1, "m": -1, "s": -2}, 1.0e6),
}
#: Unit of a PlantParams field from the end of its name (the first match wins);
#: a field with none of these suffixes is dimensionless ("1").
UNIT_SUFFIXES = (("_nms_per_rad", "N.m.s/rad"), ("_nm_per_rad", "N.m/rad"), ("_m_s2", "m/s2"),
                 ("_rad_s", "rad/s"), ("_nm", "N.m"), ("_mpa", "MPa"), ("_deg", "deg"),
                 ("_kg", "kg"), ("_hz", "Hz"), ("_m", "m"), ("_s", "s"), ("_v", "V"),
                 ("_n", "N"))


def _v(name, vr, type_, causality, variability, start, unit, field, description, **extra):
    return {"name": name, "vr": vr, "type": type_, "causality": causality,
            "variability": variability, "start": start, "unit": unit, "field": field,
            "description": description, **extra}


#: The run's variables (plant parameters follow from PARAM_VR0). ``field`` of an output
#: is its pamrig state index (fmu/pamrig.h), of a run parameter its pamrig_config member.
RUN_VARIABLES = [
    _v("time", 0, "real", "independent", "continuous", None, "s", None,
       "Simulation time: the end of the last communication step (start + n * ts, from "
       "the sample counter, at a sample instant)"),
    _v("ts", 1, "real", "parameter", "fixed", PAPER_TS, "s", "ts",
       "Control period: the rig takes dP and tau_ext at every instant start + n * ts "
       "and holds them for one period (any communication step size; the physics step is "
       "ts / 5, compiled into resources/)", compiled=True),
    _v("load_kg", 2, "real", "parameter", "fixed", 0.0, "kg", "load_kg",
       "Mass at the load site on the link (Section 4.1: 0 or 2.5 kg), >= 0"),
    _v("P0", 3, "real", "parameter", "fixed", P0_MPA, "MPa", "p0_mpa",
       "Nominal pressure of both muscles (eq. 3), in [0, p_max_mpa]"),
    _v("sensor_noise", 4, "bool", "parameter", "fixed", True, None, "sensor_noise",
       "Potentiometer noise and ADC quantisation on y (true), or y = theta (false)"),
    _v("seed", 5, "int", "parameter", "fixed", DEFAULT_SEED, None, "seed",
       "Seed of the potentiometer noise (xoshiro256** seeded by splitmix64)",
       min=0, max=2 ** 31 - 1),
    _v("theta0", 6, "real", "parameter", "fixed", 0.0, "deg", "theta0_deg",
       "Joint angle at the start, released at rest with both muscles at P0"),
    _v("dP", 10, "real", "input", "continuous", 0.0, "MPa", None,
       "Differential pressure over the coming step; P_A = P0 - dP, P_P = P0 + dP, each "
       "clipped to [0, p_max_mpa] (eq. 3)"),
    _v("tau_ext", 11, "real", "input", "continuous", 0.0, "N.m", None,
       "External torque on the joint over the coming step (a leg that resists or helps), "
       "positive in the direction of theta"),
    _v("y", 20, "real", "output", "discrete", None, "deg", None,
       "Measured joint angle at the end of the step: potentiometer through the ADC"),
    _v("theta", 21, "real", "output", "discrete", None, "deg", "theta_deg",
       "True joint angle at the end of the step", state="theta_deg"),
    _v("omega", 22, "real", "output", "discrete", None, "deg/s", "omega_deg_s",
       "Joint angular velocity at the end of the step", state="omega_deg_s"),
    _v("P_A_cmd", 23, "real", "output", "discrete", None, "MPa", "p_a_cmd_mpa",
       "Anterior pressure commanded over the step just taken (eq. 3)", state="p_a_cmd_mpa"),
    _v("P_P_cmd", 24, "real", "output", "discrete", None, "MPa", "p_p_cmd_mpa",
       "Posterior pressure commanded over the step just taken (eq. 3)", state="p_p_cmd_mpa"),
    _v("P_A", 25, "real", "output", "discrete", None, "MPa", "p_a_mpa",
       "Anterior muscle pressure at the end of the step (behind delay and valve lag)",
       state="p_a_mpa"),
    _v("P_P", 26, "real", "output", "discrete", None, "MPa", "p_p_mpa",
       "Posterior muscle pressure at the end of the step (behind delay and valve lag)",
       state="p_p_mpa"),
    _v("F_A", 27, "real", "output", "discrete", None, "N", "f_a_n",
       "Anterior muscle tension over the last physics step of the period (force law, "
       "braid friction, damping; 0 when slack)",
       state="f_a_n"),
    _v("F_P", 28, "real", "output", "discrete", None, "N", "f_p_n",
       "Posterior muscle tension over the last physics step of the period (force law, "
       "braid friction, damping; 0 when slack)",
       state="f_p_n"),
    _v("L_A", 29, "real", "output", "discrete", None, "m", "l_a_m",
       "Anterior muscle length at the end of the step (eq. 1)", state="l_a_m"),
    _v("L_P", 30, "real", "output", "discrete", None, "m", "l_p_m",
       "Posterior muscle length at the end of the step (eq. 1)", state="l_p_m"),
]


def unit_of(field_name: str) -> str:
    """The unit of a PlantParams field, from the suffix of its name."""
    for suffix, unit in UNIT_SUFFIXES:
        if field_name.endswith(suffix):
            return unit
    return "1"


def field_docs(cls=PlantParams) -> dict[str, str]:
    """The ``#:`` comment above each field of a dataclass, as one line of text."""
    docs, pending = {}, []
    for line in inspect.getsource(cls).splitlines():
        text = line.strip()
        if text.startswith("#:"):
            pending.append(text[2:].strip())
            continue
        m = re.match(r"(\w+)\s*:\s*[^=]+=", text)
        if m and pending:
            docs[m.group(1)] = " ".join(pending)
        pending = []
    return docs


def _kind(name: str, value) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "real"
    if isinstance(value, tuple) and value and all(isinstance(v, float) for v in value):
        return "tuple"
    raise ConfigError(f"PlantParams field {name} = {value!r} has a kind the rig FMU does "
                      f"not map (float, int, bool or a tuple of floats)")


def variables(params: PlantParams | None = None, compiled=frozenset(),
              bounds: dict | None = None) -> list[dict]:
    """The rig FMU's variables: :data:`RUN_VARIABLES` and one parameter per PlantParams
    field (element) with ``params``' values as start values.

    ``compiled`` names the fields compiled into the model; ``bounds`` maps a field to
    the ``(lowest, inclusive, inf_allowed, highest)`` values its checks accept (the build
    probes PlantParams for them), kept on the variable as ``bounds``.
    """
    params = params if params is not None else PlantParams()
    docs = field_docs()
    out = [dict(v) for v in RUN_VARIABLES]
    vr = PARAM_VR0
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        kind = _kind(f.name, value)
        text = docs.get(f.name, f.name.replace("_", " "))
        extra = {"compiled": f.name in compiled}
        if bounds and f.name in bounds:
            extra["bounds"] = bounds[f.name]
        if extra["compiled"]:
            text += (" Compiled into the model in resources/: set it with pamsim fmu build "
                     "--plant --plant-params FILE.")
        if kind == "tuple":
            for i, element in enumerate(value):
                out.append(_v(f"{f.name}_{i + 1}", vr, "real", "parameter", "fixed", element,
                              unit_of(f.name), f.name,
                              f"{text} (element {i + 1} of {len(value)})", element=i, **extra))
                vr += 1
            continue
        limits = {}
        if kind == "int":
            lo, inclusive = extra.get("bounds", (0, True))[:2]
            limits = {"min": max(0, int(lo) + (0 if inclusive else 1)), "max": 2 ** 31 - 1}
        out.append(_v(f.name, vr, kind, "parameter", "fixed", value,
                      None if kind == "int" else unit_of(f.name), f.name, text,
                      **extra, **limits))
        vr += 1
    return out
