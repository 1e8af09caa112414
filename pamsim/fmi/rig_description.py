"""The rig FMU's generated files (PAMRig.fmu): pamrig_params.h, config.h, modelDescription.xml.

Everything comes from :class:`pamsim.plant.PlantParams` and the Python plant, so new
plant fields flow through without an edit:

- :func:`compiled_fields`: the fields ``build_model`` reads, found by handing it a
  stand-in that notes every field read. They are compiled into the model the FMU
  carries in resources/, so they are fixed at build time;
- :func:`field_bounds`: what each field's own checks in ``PlantParams.__post_init__``
  accept (zero? negative? infinite?), probed, so the C side refuses what Python
  refuses;
- :func:`params_header`: ``pamrig_params.h``, the C struct with one member per field
  under its Python name (and the force coefficients and the state keys), which the
  rig's C terms (fmu/pamrig.c) and the native loop's ctypes mirror share;
- :func:`load_body`: the body ``build_model`` adds for a load, found by comparing the
  models with and without one.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import struct
import uuid
from pathlib import Path

from .. import units
from ..errors import ConfigError
from ..fmu_sources import rig_variables
from ..plant.mjcf_model import build_model
from ..plant.mujoco_plant import PHYSICS_SUBSTEPS, STATE_KEYS
from ..plant.params import MAX_ELEMENTS as PARAMS_MAX_ELEMENTS
from ..plant.params import PlantParams
from ..plant.plugin import plugin_source_digest
from .description import FMI_LAYER, c_number, config_preamble, description_xml, source_hash

__all__ = ["rig_build_description", "compiled_fields", "field_bounds", "params_header",
           "rig_variables_for", "struct_layout", "rig_token", "rig_model_description",
           "rig_config_header", "load_body", "compile_model", "MODEL_FILE", "REF_LOAD_KG",
           "MAX_ELEMENTS", "RIG_SOURCES", "RIG_HEADERS", "CORE_SOURCES", "PLUGIN_FILES",
           "save_model"]

#: The compiled model in resources/ (MuJoCo's binary format: the model exactly as
#: build_model compiles it; its plugin instances are bound to this process's plugin
#: slots when the FMU loads it).
MODEL_FILE = "PAMRig.mjb"
#: Load compiled into the model [kg]; the FMU scales the body to its load_kg.
REF_LOAD_KG = 1.0
#: Elements a tuple field may have (the C arrays' size: the plugin's, which PlantParams
#: holds the plant to).
MAX_ELEMENTS = PARAMS_MAX_ELEMENTS
#: The rig's host side, shared by the FMU and the native loop.
CORE_SOURCES = ("pamrig.c",)
#: The MuJoCo plugins' source and header (mjcf/plugin): compiled into the rig FMU, which
#: registers them itself (PAMSIM_PLUGIN_NO_LIB_INIT).
PLUGIN_FILES = ("pam.c", "pam.h")
#: The rig FMU's sources per FMI version, and its headers (besides the generated ones).
RIG_SOURCES = {v: ("pam.c", "pamrig.c", "model_rig.c", "instance.c", f"fmi{v}.c")
               for v in (2, 3)}
RIG_HEADERS = ("pamrig.h", "instance.h")
#: A value far beyond any physical one, to find a field's upper bound.
_HUGE = 1e300
#: pamrig_config members that run variables fill (pamrig.h).
_CONFIG_MEMBERS = ("ts", "p0_mpa", "sensor_noise", "seed")


class _Reads:
    """Stands in for a PlantParams and notes which fields are read (also through its
    properties and methods, which run against the stand-in)."""

    def __init__(self, params: PlantParams) -> None:
        object.__setattr__(self, "_params", params)
        object.__setattr__(self, "read", set())

    def __getattr__(self, name):
        params = object.__getattribute__(self, "_params")
        attr = getattr(type(params), name, None)
        if isinstance(attr, property):
            return attr.fget(self)
        if callable(attr):
            return functools.partial(attr, self)
        if name in params.__dataclass_fields__:
            self.read.add(name)
        return getattr(params, name)


def compile_model(params: PlantParams, ts: float, load_kg: float = REF_LOAD_KG):
    """``build_model`` for the FMU: the load body at ``REF_LOAD_KG``, physics step ts / 5."""
    return build_model(params, load_kg, ts / PHYSICS_SUBSTEPS)


#: Stand-ins for the plugin slots in the saved model, found again in its bytes.
_SLOT_MARK = 0x5A5A0000


def save_model(model, path) -> tuple[int, tuple[int, ...]]:
    """Save ``model`` in MuJoCo's binary format to ``path``; ``(offset, roles)``.

    A plugin instance is stored as the slot its plugin has in this process's plugin
    table, and a model whose slots are not those of the loading process is refused by
    ``mj_loadModel``. So the slots are saved as marks, ``offset`` is the byte offset of
    the model's ``plugin`` array in the file, and ``roles`` says per instance which of
    pamsim's plugins it is (0: the muscles, the instance the actuators name; 1: the
    joint): the FMU writes its own process's slots there before it loads the model."""
    import mujoco  # heavy: kept off the import path of pamsim

    n = model.nplugin
    driven = set(int(i) for i in model.actuator_plugin if i >= 0)
    roles = tuple(0 if i in driven else 1 for i in range(n))
    model.plugin[:] = [_SLOT_MARK + i for i in range(n)]
    mujoco.mj_saveModel(model, str(path), None)
    data = Path(path).read_bytes()
    mark = struct.pack(f"<{n}i", *(_SLOT_MARK + i for i in range(n)))
    offset = data.find(mark)
    if n == 0 or offset < 0 or data.find(mark, offset + 1) >= 0:
        raise ConfigError(f"the plugin slots of the saved rig model are not found once in "
                          f"{path} (nplugin {n})")
    return offset, roles


def compiled_fields(params: PlantParams, ts: float) -> frozenset[str]:
    """The fields the compiled model depends on: those ``build_model`` reads (the
    geometry, masses, delay and every config attribute of the plugins)."""
    reads = _Reads(params)
    build_model(reads, REF_LOAD_KG, ts / PHYSICS_SUBSTEPS)
    return frozenset(reads.read)


def _accepts(params: PlantParams, name: str, value) -> bool:
    try:
        dataclasses.replace(params, **{name: value})
    except ConfigError:
        return False
    return True


def _largest_accepted(probe, lo: float, hi: float) -> float:
    """The largest double in [lo, hi) that ``probe`` accepts, ``probe(lo)`` being true and
    ``probe(hi)`` false (bisection over the doubles' ordered bit patterns; both >= 0)."""
    a, b = (struct.unpack("<q", struct.pack("<d", x))[0] for x in (lo, hi))
    while b - a > 1:
        mid = (a + b) // 2
        if probe(struct.unpack("<d", struct.pack("<q", mid))[0]):
            a = mid
        else:
            b = mid
    return struct.unpack("<d", struct.pack("<q", a))[0]


def field_bounds(params: PlantParams) -> dict[str, tuple[float, bool, bool, float]]:
    """``field -> (lowest value, lowest included?, inf accepted?, highest value)`` as
    PlantParams' checks accept a value of the field with the others as they are (tuple
    fields: the first element changed). The highest value is found exactly, by
    bisection, when a huge value is refused (``inf`` when it is not, and for tuples)."""
    out = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if isinstance(value, bool):
            continue
        if isinstance(value, int):
            lowest = 0 if _accepts(params, f.name, 0) else 1
            out[f.name] = ((-math.inf, True, False, math.inf) if _accepts(params, f.name, -1)
                           else (float(lowest), True, False, math.inf))
            continue
        if isinstance(value, tuple):
            def probe(x, name=f.name, value=value):
                return _accepts(params, name, (x, *value[1:]))
            start = value[0]
        else:
            def probe(x, name=f.name):
                return _accepts(params, name, x)
            start = value
        inf_ok = probe(math.inf)
        # a tuple's elements are bound together (shares summing to 1, checked in C)
        highest = (math.inf if inf_ok or probe(_HUGE) or start < 0 or isinstance(value, tuple)
                   else _largest_accepted(probe, start, _HUGE))
        if probe(-1.0):
            out[f.name] = (-math.inf, True, inf_ok, highest)
        else:
            out[f.name] = (0.0, probe(0.0), inf_ok, highest)
    return out


def load_body(params: PlantParams, ts: float) -> str:
    """Name of the body ``build_model`` adds for a load (checked: one body, its mass the
    load, its inertia proportional to the mass)."""
    import mujoco  # heavy: kept off the import path of pamsim

    def bodies(m):
        return {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i): i for i in range(m.nbody)}

    m0, m1 = compile_model(params, ts, 0.0), compile_model(params, ts)
    m2 = compile_model(params, ts, 2 * REF_LOAD_KG)
    extra = sorted(set(bodies(m1)) - set(bodies(m0)))
    if len(extra) != 1:
        raise ConfigError(f"build_model adds {extra} for a load; the rig FMU needs one body")
    b1, b2 = bodies(m1)[extra[0]], bodies(m2)[extra[0]]
    if not (math.isclose(m1.body_mass[b1], REF_LOAD_KG, rel_tol=1e-12)
            and all(math.isclose(2 * a, b, rel_tol=1e-12)
                    for a, b in zip(m1.body_inertia[b1], m2.body_inertia[b2], strict=True))):
        raise ConfigError(f"the load body {extra[0]!r} does not scale with the load's mass")
    return extra[0]


def _c_type(value) -> str:
    return "int" if isinstance(value, int) else "double"


def params_header(params: PlantParams | None = None) -> str:
    """``pamrig_params.h``: PlantParams and STATE_KEYS as C (the layout
    depends on the fields and their kinds only, not on the values)."""
    params = params if params is not None else PlantParams()
    docs = rig_variables.field_docs()
    out = ["/* Generated by pamsim fmu build from pamsim.plant.PlantParams and",
           " * STATE_KEYS (pamsim/fmi/rig_description.py): do not edit. */",
           "#ifndef PAMRIG_PARAMS_H", "#define PAMRIG_PARAMS_H", "",
           f"#define PAMRIG_DEG {c_number(units.DEG)}  /* pamsim.units.DEG [rad] */",
           f"#define PAMRIG_MPA {c_number(units.MPA)}  /* pamsim.units.MPA [Pa] */",
           f"#define PAMRIG_MAX_ELEMENTS {MAX_ELEMENTS}  /* elements of a tuple field */", "",
           "typedef struct {"]
    for name, ctype, count in struct_layout(params):
        if name.startswith("n_"):
            out.append(f"    int {name};  /* elements of {name[2:]} */")
            continue
        doc = docs.get(name, "").replace("*/", "* /")
        doc = (doc[:70] + "...") if len(doc) > 73 else doc
        dims = "[PAMRIG_MAX_ELEMENTS]" if count else ""
        out.append(f"    {ctype} {name}{dims};  /* {doc} */")
    out += ["} pamrig_plant_params;", "", "/* indexes of pamsim.plant.STATE_KEYS */", "enum {"]
    out += [f"    PAMRIG_S_{key}," for key in STATE_KEYS]
    out += ["    PAMRIG_N_STATE", "};", "", "#endif /* PAMRIG_PARAMS_H */", ""]
    return "\n".join(out)


def struct_layout(params: PlantParams) -> list[tuple[str, str, int]]:
    """Members of ``pamrig_plant_params`` in order: ``(name, C type, array length or 0)``,
    each tuple field followed by its element count ``n_<name>``."""
    out = []
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if isinstance(value, tuple):
            if not 1 <= len(value) <= MAX_ELEMENTS:
                raise ConfigError(f"{f.name} has {len(value)} elements; the rig's C terms "
                                  f"take 1 to {MAX_ELEMENTS}")
            out += [(f.name, "double", MAX_ELEMENTS), (f"n_{f.name}", "int", 0)]
        else:
            out.append((f.name, _c_type(value), 0))
    return out


def rig_variables_for(params: PlantParams, ts: float) -> list[dict]:
    """The variable table of a rig FMU built with ``params`` (start values)."""
    table = rig_variables.variables(params, compiled_fields(params, ts), field_bounds(params))
    for v in table:
        if v["name"] == "ts":
            v["start"] = ts
    return table


def rig_token(variables: list[dict], extra: str = "") -> str:
    """Instantiation token over the table, the generated header and the C sources."""
    digest = source_hash([rig_variables.MODEL_NAME, variables, extra, plugin_source_digest()],
                         (*RIG_HEADERS, "pamrig.c", "model_rig.c", *FMI_LAYER))
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "pamsim-rig-fmu:" + digest)) + "}"


def rig_build_description(mujoco_version: str) -> str:
    """sources/buildDescription.xml of an FMI 3 PAMRig.fmu: the sources, and MuJoCo as
    an external library (its headers and libmujoco of this version)."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<fmiBuildDescription fmiVersion="3.0">',
             f'  <BuildConfiguration modelIdentifier="{rig_variables.MODEL_NAME}">',
             '    <SourceFileSet language="C99">',
             *[f'      <SourceFile name="{f}"/>' for f in RIG_SOURCES[3]],
             '      <IncludeDirectory name="."/>',
             "    </SourceFileSet>",
             f'    <Library name="mujoco" version="{mujoco_version}" external="true" '
             'description="MuJoCo: its include/ folder and libmujoco of this version"/>',
             '    <Library name="m"/>',
             "  </BuildConfiguration>",
             "</fmiBuildDescription>"]
    return "\n".join(lines) + "\n"


def rig_model_description(version: int, variables: list[dict], token: str) -> str:
    """modelDescription.xml of PAMRig.fmu."""
    desc = ("The PAM rig (pamsim): a pulley driven by two pneumatic artificial muscles on "
            "MuJoCo, with valve lag, dead time, hysteresis and a potentiometer; inputs: "
            "differential pressure dP and an external joint torque tau_ext; sampled at "
            "the control period ts (any communication step)")
    return description_xml(version, ident=rig_variables.MODEL_NAME, token=token,
                           description=desc, variables=variables, units=rig_variables.UNITS,
                           enumerations=rig_variables.ENUMERATIONS, sources=RIG_SOURCES[2])


def _check_lines(variables: list[dict]) -> list[str]:
    """C that refuses what PlantParams refuses, and any change of a compiled field."""
    out = []
    for v in variables:
        if v["causality"] != "parameter" or v["type"] != "real":
            continue
        x, name = f"r[VR_{v['name']}]", v["name"]
        lo, inclusive, inf_ok, hi = v.get("bounds", (-math.inf, True, True, math.inf))
        conds, words = [f"!isnan({x})"], []
        if lo != -math.inf:
            conds.append(f"{x} {'>=' if inclusive else '>'} {c_number(lo)}")
            words.append(f"{'>=' if inclusive else '>'} {lo:g}")
        if not inf_ok:
            conds.append(f"isfinite({x})")
            words.append("finite")
        if hi != math.inf:
            conds.append(f"{x} <= {c_number(hi)}")
            words.append(f"<= {hi!r}")
        if len(conds) > 1 or lo == -math.inf:
            rule = " and ".join(words) or "a number"
            out += [f"    if (!({' && '.join(conds)})) {{",
                    f'        snprintf(msg, len, "{name} must be {rule}, got %.17g", {x});',
                    "        return 1;", "    }"]
        if v.get("compiled"):
            out += [f"    if ({x} != {c_number(v['start'])}) {{",
                    f'        snprintf(msg, len, "{name} is compiled into the model (resources/'
                    f'{MODEL_FILE}) as {v["start"]!r}: rebuild the FMU with pamsim fmu build '
                    f'--plant --plant-params FILE to change it, got %.17g", {x});',
                    "        return 1;", "    }"]
    return out


def _load_lines(variables: list[dict]) -> list[str]:
    out = []
    counts: dict[str, int] = {}
    for v in variables:
        if v["causality"] != "parameter" or not v["field"]:
            continue
        field, src = v["field"], ("iv" if v["type"] in ("int", "bool") else "r")
        value = f"{src}[VR_{v['name']}]"
        if field in _CONFIG_MEMBERS:
            cast = {"seed": "(unsigned long long)", "sensor_noise": "(int)"}.get(field, "")
            out.append(f"    c->{field} = {cast}{value};")
        elif "element" in v:
            out.append(f"    c->plant.{field}[{v['element']}] = {value};")
            counts[field] = counts.get(field, 0) + 1
        elif v["name"] not in ("load_kg", "theta0"):
            out.append(f"    c->plant.{field} = {'(int)' if src == 'iv' else ''}{value};")
    out += [f"    c->plant.n_{field} = {n};" for field, n in counts.items()]
    return out


def rig_config_header(variables: list[dict], token: str, load_body_name: str,
                      mujoco_version: str = "", plugins: tuple[int, tuple] = (0, ())) -> str:
    """config.h of PAMRig.fmu: the generic preamble, the parameter mapping onto
    pamrig_config, the checks and the outputs."""
    defines = {"PAMRIG_MODEL_FILE": (f'"{MODEL_FILE}"', "the compiled model in resources/"),
               "PAMRIG_MUJOCO_VERSION": (f'"{mujoco_version}"', "MuJoCo of the build"),
               "PAMRIG_LOAD_BODY": (f'"{load_body_name}"', "the body build_model adds for "
                                    "a load"),
               "PAMRIG_REF_LOAD_KG": (REF_LOAD_KG, "load compiled into the model [kg]"),
               "PAMRIG_PLUGIN_OFFSET": (f"{plugins[0]}L", "byte offset of the plugin slots in "
                                        "the model file"),
               "PAMRIG_N_PLUGIN": (str(len(plugins[1])), "plugin instances of the model"),
               "PAMRIG_PLUGIN_ROLES": ("{" + ", ".join(str(r) for r in plugins[1] or (0,))
                                       + "}", "per instance: 0 muscles, 1 joint")}
    out = config_preamble(rig_variables.MODEL_NAME, token, variables,
                          rig_variables.ENUMERATIONS, defines)
    out += ["#ifdef PAMFMU_MODEL_IMPLEMENTATION",
            '#include <stdio.h>', "", '#include "pamrig.h"', "",
            "static void pamfmu_load_config(const double *r, const long long *iv, "
            "pamrig_config *c)", "{", "    (void)iv;", *_load_lines(variables), "}", "",
            "/* 1 and a message in msg if a plant parameter is outside what PlantParams",
            " * accepts on its own, or differs from the compiled model */",
            "static int pamfmu_check_plant(const double *r, const long long *iv, char *msg, "
            "size_t len)", "{", "    (void)iv;", *_check_lines(variables), "    return 0;",
            "}", "",
            "static void pamfmu_store_outputs(double y, const double *state, double *r)", "{",
            "    r[VR_y] = y;"]
    out += [f"    r[VR_{v['name']}] = state[PAMRIG_S_{v['state']}];" for v in variables
            if v.get("state")]
    out += ["}", "#endif /* PAMFMU_MODEL_IMPLEMENTATION */", "", "#endif /* PAMFMU_CONFIG_H */",
            ""]
    return "\n".join(out)
