"""modelDescription.xml, buildDescription.xml and config.h of pamsim's FMUs.

All three are generated from one variable table per kind of model, so the value
references, start values, units and the C side's parameter mapping cannot drift
apart: ``fmu/variables.py`` (installed as :mod:`pamsim.fmu_sources.variables`) for
the controllers, ``fmu/rig_variables.py`` (:mod:`pamsim.fmu_sources.rig_variables`)
for the rig. The XML and the generic
part of config.h (identifiers, value references, the variable table as C) are
written here for both; :mod:`pamsim.fmi.rig_description` adds the rig's own C.
"""

from __future__ import annotations

import hashlib
import json
import math
import uuid
from xml.sax.saxutils import quoteattr

from controllers import PAPER_LAWS

from .. import __version__
from ..errors import ConfigError
from ..fmu_sources import variables
from ..resources import fmu_source_dir

__all__ = ["variable_table", "model_description", "build_description", "config_header",
           "source_build_description",
           "instantiation_token", "check_args", "description_xml", "config_preamble",
           "c_number", "source_hash", "loop_config_header", "CONTROLLERS", "FMI_VERSIONS",
           "SOURCES", "HEADERS"]

#: Controllers with an FMU (the paper's laws), and the FMI versions built.
CONTROLLERS = tuple(PAPER_LAWS)
FMI_VERSIONS = (2, 3)
#: Sources in an FMU's sources/ folder (besides the generated config.h), per FMI version.
SOURCES = {2: ("pamctl.c", "model_ctl.c", "instance.c", "fmi2.c"),
           3: ("pamctl.c", "model_ctl.c", "instance.c", "fmi3.c")}
HEADERS = ("pamctl.h", "instance.h")
#: Every FMU's FMI layer (both versions), hashed into each instantiation token.
FMI_LAYER = ("instance.h", "instance.c", "fmi2.c", "fmi3.c")
#: Default stop time of the DefaultExperiment [s]: ten 1 Hz cycles (Section 4.1 records
#: ten cycles).
_DEFAULT_STOP_S = 10.0
_LOG_CATEGORIES = (("logEvents", "Initialisation details (with logging on)"),
                   ("logStatusWarning", "Warnings"),
                   ("logStatusError", "Errors: invalid parameters, inputs, step sizes"))


def variable_table():
    """The FMUs' variable table (``fmu/variables.py``)."""
    return variables


def check_args(controller: str, fmi_version: int) -> tuple[str, int]:
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
    try:
        version = int(fmi_version)
    except (TypeError, ValueError):
        version = -1
    if version not in FMI_VERSIONS:
        raise ConfigError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    return controller, version


def _variables(table, controller: str) -> list[dict]:
    return [v for v in table.VARIABLES if controller in v["laws"]]


def source_hash(data, sources) -> str:
    """SHA-256 over ``data`` (JSON) and the C files ``sources`` of ``fmu/``."""
    h = hashlib.sha256()
    h.update(json.dumps(data, sort_keys=True, default=repr).encode())
    for name in sources:
        h.update((fmu_source_dir() / name).read_bytes())
    return h.hexdigest()


def instantiation_token(table, controller: str) -> str:
    """A token (GUID) that changes whenever the variables or the C sources change."""
    digest = source_hash([controller, _variables(table, controller), table.CONSTANTS,
                          table.ENUMERATIONS], (*HEADERS, "pamctl.c", "model_ctl.c", *FMI_LAYER))
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "pamsim-fmu:" + digest)) + "}"


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if float(value) in (math.inf, -math.inf):
        return "INF" if value > 0 else "-INF"  # xs:double's spelling (inf is not one)
    return repr(float(value))


def _attr(name: str, value) -> str:
    return f" {name}={quoteattr(str(value))}"


def _units_used(variables) -> list[str]:
    seen = []
    for v in variables:
        if v["unit"] and v["unit"] not in seen:
            seen.append(v["unit"])
    return seen


def _enums_used(enumerations, variables) -> list[str]:
    return [name for name in enumerations if any(v["type"] == name for v in variables)]


def _unit_xml(unit_table, units) -> list[str]:
    out = ["  <UnitDefinitions>"]
    for name in units:
        exps, factor = unit_table[name]
        base = "".join(_attr(k, e) for k, e in exps.items())
        out.append(f"    <Unit{_attr('name', name)}>")
        out.append(f"      <BaseUnit{base}{_attr('factor', repr(factor))}/>")
        out.append("    </Unit>")
    out.append("  </UnitDefinitions>")
    return out


def _header(version: int, md_name: str, token: str, description: str) -> list[str]:
    key = "guid" if version == 2 else "instantiationToken"
    return [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription"
        + _attr("fmiVersion", "2.0" if version == 2 else "3.0")
        + _attr("modelName", md_name)
        + _attr(key, token)
        + _attr("description", description)
        + _attr("generationTool", f"pamsim {__version__} (pamsim fmu build)")
        + _attr("variableNamingConvention", "flat")
        + (_attr("numberOfEventIndicators", 0) if version == 2 else "")
        + ">",
    ]


def _cosim_xml(version: int, ident: str, sources) -> list[str]:
    common = (_attr("modelIdentifier", ident)
              + _attr("canHandleVariableCommunicationStepSize", "true"))
    if version == 2:
        head = ("  <CoSimulation" + common + _attr("canGetAndSetFMUstate", "false")
                + _attr("canSerializeFMUstate", "false")
                + _attr("providesDirectionalDerivative", "false"))
        if not sources:
            return [head + "/>"]
        return [head + ">",
                "    <SourceFiles>",
                *[f"      <File{_attr('name', f)}/>" for f in sources],
                "    </SourceFiles>",
                "  </CoSimulation>"]
    return ["  <CoSimulation" + common + _attr("canGetAndSetFMUState", "false")
            + _attr("canSerializeFMUState", "false")
            + _attr("providesDirectionalDerivatives", "false")
            + _attr("hasEventMode", "false") + "/>"]


def _types_xml(version: int, enumerations, enums: list[str]) -> list[str]:
    if not enums:
        return []
    lines = ["  <TypeDefinitions>"]
    for name in enums:
        items = [f"{_attr('name', item)}{_attr('value', value)}{_attr('description', text)}"
                 for item, value, text in enumerations[name]]
        if version == 2:
            lines += [f"    <SimpleType{_attr('name', name)}>", "      <Enumeration>",
                      *[f"        <Item{item}/>" for item in items],
                      "      </Enumeration>", "    </SimpleType>"]
        else:
            lines += [f"    <EnumerationType{_attr('name', name)}>",
                      *[f"      <Item{item}/>" for item in items], "    </EnumerationType>"]
    return [*lines, "  </TypeDefinitions>"]


def _variable_xml(version: int, enumerations, v: dict) -> list[str]:
    common = (_attr("name", v["name"]) + _attr("valueReference", v["vr"])
              + _attr("causality", v["causality"]) + _attr("variability", v["variability"]))
    if v["causality"] in ("output", "calculatedParameter"):
        common += _attr("initial", "calculated")
    type_attrs = ""
    if v["unit"] and v["type"] == "real":
        type_attrs += _attr("unit", v["unit"])
    if v["type"] in enumerations:
        type_attrs = _attr("declaredType", v["type"]) + type_attrs
    if v["type"] == "int" and v["causality"] == "parameter":
        type_attrs += _attr("min", v.get("min", 0))
        if "max" in v:
            type_attrs += _attr("max", v["max"])
    if v["start"] is not None:
        type_attrs += _attr("start", _fmt(v["start"]))
    text = _attr("description", v["description"])
    if version == 2:
        elem = {"real": "Real", "int": "Integer", "bool": "Boolean"}.get(v["type"],
                                                                          "Enumeration")
        return [f"    <ScalarVariable{common}{text}>", f"      <{elem}{type_attrs}/>",
                "    </ScalarVariable>"]
    elem = {"real": "Float64", "int": "Int32", "bool": "Boolean"}.get(v["type"], "Enumeration")
    return [f"    <{elem}{common}{text}{type_attrs}/>"]


def _deps(refs: list[str]) -> str:
    return _attr("dependencies", " ".join(refs)) + _attr(
        "dependenciesKind", " ".join("dependent" for _ in refs))


def _structure_xml(version: int, variables: list[dict],
                   initial_dependencies: dict | None = None) -> list[str]:
    """ModelStructure: the outputs depend on no input at a communication point (a
    sampled-data model: what a step computes from its inputs shows after the step);
    each initial unknown depends on the parameters ``initial_dependencies`` names for
    it (none if absent), or on every parameter when that is None."""
    index = {v["name"]: i for i, v in enumerate(variables, start=1)}
    ref = ({v["name"]: str(index[v["name"]]) for v in variables} if version == 2
           else {v["name"]: str(v["vr"]) for v in variables})
    outputs = [v for v in variables if v["causality"] == "output"]
    initial = sorted((v for v in variables if v["causality"] in ("output", "calculatedParameter")),
                     key=lambda v: index[v["name"]])
    params = [v["name"] for v in variables if v["causality"] == "parameter"]

    def initial_deps(name: str) -> list[str]:
        names = params if initial_dependencies is None else initial_dependencies.get(name, ())
        unknown = sorted(set(names) - set(params))
        if unknown:
            raise ConfigError(f"initial unknown {name} depends on {unknown}, which are not "
                              f"parameters of this FMU")
        return sorted((ref[n] for n in names), key=int)

    lines = ["  <ModelStructure>"]
    if version == 2:
        lines += ["    <Outputs>",
                  *[f"      <Unknown{_attr('index', index[v['name']])}{_deps([])}/>"
                    for v in outputs],
                  "    </Outputs>", "    <InitialUnknowns>",
                  *[f"      <Unknown{_attr('index', index[v['name']])}"
                    f"{_deps(initial_deps(v['name']))}/>" for v in initial],
                  "    </InitialUnknowns>"]
    else:
        lines += [f"    <Output{_attr('valueReference', v['vr'])}{_deps([])}/>" for v in outputs]
        lines += [f"    <InitialUnknown{_attr('valueReference', v['vr'])}"
                  f"{_deps(initial_deps(v['name']))}/>" for v in initial]
    return [*lines, "  </ModelStructure>"]


def description_xml(version: int, *, ident: str, token: str, description: str,
                    variables: list[dict], units: dict, enumerations: dict, sources=(),
                    stop_time: float = _DEFAULT_STOP_S,
                    initial_dependencies: dict | None = None) -> str:
    """modelDescription.xml of any pamsim FMU from its variables (the ``ts`` parameter's
    start value is the default experiment's step size); ``initial_dependencies`` as
    for the ModelStructure (None: every initial unknown depends on every parameter)."""
    ts = next(v["start"] for v in variables if v["name"] == "ts")
    lines = [*_header(version, ident, token, description),
             *_cosim_xml(version, ident, sources if version == 2 else ()),
             *_unit_xml(units, _units_used(variables)),
             *_types_xml(version, enumerations, _enums_used(enumerations, variables)),
             "  <LogCategories>",
             *[f"    <Category{_attr('name', n)}{_attr('description', d)}/>"
               for n, d in _LOG_CATEGORIES],
             "  </LogCategories>",
             "  <DefaultExperiment" + _attr("startTime", "0.0")
             + _attr("stopTime", repr(float(stop_time))) + _attr("stepSize", repr(ts)) + "/>",
             "  <ModelVariables>"]
    for v in variables:
        lines += _variable_xml(version, enumerations, v)
    lines += ["  </ModelVariables>", *_structure_xml(version, variables, initial_dependencies),
              "</fmiModelDescription>"]
    return "\n".join(lines) + "\n"


def model_description(controller: str, fmi_version: int = 2, table=None,
                      token: str | None = None) -> str:
    """modelDescription.xml of one controller FMU, as text."""
    controller, version = check_args(controller, fmi_version)
    table = table or variable_table()
    token = token or instantiation_token(table, controller)
    ident = table.MODEL_NAMES[controller]
    desc = (f"{ident} tracking controller for an antagonistic PAM actuator (pamsim); "
            "inputs: measured angle y and the reference r_ahead, preview samples ahead; "
            "a sampled-data law at the sample time ts (any communication step)")
    return description_xml(version, ident=ident, token=token, description=desc,
                           variables=_variables(table, controller), units=table.UNITS,
                           enumerations=table.ENUMERATIONS, sources=SOURCES[2],
                           initial_dependencies=table.INITIAL_DEPENDENCIES)


def build_description(controller: str, table=None) -> str:
    """sources/buildDescription.xml of an FMI 3 controller FMU."""
    table = table or variable_table()
    return source_build_description(table.MODEL_NAMES[controller], SOURCES[3])


def source_build_description(ident: str, sources) -> str:
    """sources/buildDescription.xml of an FMI 3 FMU of C99 ``sources`` and libm."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<fmiBuildDescription fmiVersion="3.0">',
             f"  <BuildConfiguration{_attr('modelIdentifier', ident)}>",
             '    <SourceFileSet language="C99">']
    lines += [f"      <SourceFile{_attr('name', f)}/>" for f in sources]
    lines += ['      <IncludeDirectory name="."/>',
              "    </SourceFileSet>",
              '    <Library name="m"/>',
              "  </BuildConfiguration>",
              "</fmiBuildDescription>"]
    return "\n".join(lines) + "\n"


def c_number(value) -> str:
    """A double literal that reads back as exactly ``value``."""
    if isinstance(value, float) and value == float("inf"):
        return "HUGE_VAL"
    text = repr(float(value))
    return text if ("." in text or "e" in text or "nan" in text) else text + ".0"


def config_preamble(ident: str, token: str, variables: list[dict], enumerations: dict,
                    defines: dict | None = None) -> list[str]:
    """The generic part of a config.h: identifiers, value references, defines (name ->
    (value, source)) and, for instance.c, the variable table as C."""
    n_vr = max(v["vr"] for v in variables) + 1
    out = [
        "/* Generated by pamsim fmu build from the model's variable table: do not edit. */",
        "#ifndef PAMFMU_CONFIG_H",
        "#define PAMFMU_CONFIG_H",
        "",
        "#include <math.h>",
        "",
        f"#define MODEL_IDENTIFIER {ident}",
        f'#define MODEL_IDENTIFIER_STRING "{ident}"',
        f'#define INSTANTIATION_TOKEN "{token}"',
    ]
    for name, (value, source) in (defines or {}).items():
        text = value if isinstance(value, str) else c_number(value)
        out.append(f"#define {name} {text}  /* {source} */")
    out += ["", f"#define PAMFMU_N_VR {n_vr}"]
    out += [f"#define VR_{v['name']} {v['vr']}" for v in variables]
    out += [
        "",
        "enum { PAMFMU_C_NONE, PAMFMU_C_INDEPENDENT, PAMFMU_C_PARAMETER, PAMFMU_C_CALCULATED,",
        "       PAMFMU_C_INPUT, PAMFMU_C_OUTPUT };",
        "enum { PAMFMU_T_NONE, PAMFMU_T_REAL, PAMFMU_T_INT, PAMFMU_T_ENUM, PAMFMU_T_BOOL };",
        "",
        "typedef struct {",
        "    const char *name;",
        "    int causality;",
        "    int type;",
        "    double start;",
        "    double min, max;  /* integer-valued variables */",
        "    int allow_inf;    /* a Real parameter that may be +inf */",
        "} pamfmu_var_info;",
        "",
        "#ifdef PAMFMU_IMPLEMENTATION",
        "static const pamfmu_var_info PAMFMU_VARS[PAMFMU_N_VR] = {",
        *_c_variable_table(enumerations, variables),
        "};",
        "#endif /* PAMFMU_IMPLEMENTATION */",
        "",
    ]
    return out


def config_header(controller: str, table=None, token: str | None = None) -> str:
    """The generated config.h: identifiers, value references, the variable table."""
    table = table or variable_table()
    token = token or instantiation_token(table, controller)
    variables = _variables(table, controller)
    ident = table.MODEL_NAMES[controller]
    defines = {"PAMFMU_LAW": (table.LAWS[controller], "the law of this FMU"),
               **table.CONSTANTS}
    out = config_preamble(ident, token, variables, table.ENUMERATIONS, defines)
    out += _c_functions(variables)
    return "\n".join(out)


def _c_variable_table(enumerations, variables) -> list[str]:
    out = []
    causality = {"independent": "PAMFMU_C_INDEPENDENT", "parameter": "PAMFMU_C_PARAMETER",
                 "calculatedParameter": "PAMFMU_C_CALCULATED", "input": "PAMFMU_C_INPUT",
                 "output": "PAMFMU_C_OUTPUT"}
    for v in variables:
        if v["type"] == "real":
            kind, lo, hi = "PAMFMU_T_REAL", 0.0, 0.0
        elif v["type"] == "int":
            kind, lo, hi = "PAMFMU_T_INT", v.get("min", 0.0), v.get("max", 1.0e8)
        elif v["type"] == "bool":
            kind, lo, hi = "PAMFMU_T_BOOL", 0.0, 1.0
        else:
            values = [item[1] for item in enumerations[v["type"]]]
            kind, lo, hi = "PAMFMU_T_ENUM", min(values), max(values)
        start = 0.0 if v["start"] is None else v["start"]
        inf = int(v["type"] == "real" and v["causality"] == "parameter"
                  and v.get("bounds", (0, 0, False))[2])
        out.append(f'    [{v["vr"]}] = {{"{v["name"]}", {causality[v["causality"]]}, {kind}, '
                   f"{c_number(start)}, {c_number(lo)}, {c_number(hi)}, {inf}}},")
    return out


def _c_functions(variables, outputs: bool = True, trailer: bool = True) -> list[str]:
    """The mapping of the variables onto pamctl_params (and of pamctl_out onto the
    outputs), for the model's own file only."""
    out = ["#ifdef PAMFMU_MODEL_IMPLEMENTATION",
           '#include "pamctl.h"',
           "",
           "static void pamfmu_load_params(const double *r, const long long *iv, "
           "pamctl_params *p)",
           "{",
           "    (void)iv;",
           "    p->law = PAMFMU_LAW;"]
    for v in variables:
        if v["causality"] != "parameter" or not v["field"]:
            continue
        if v["type"] == "real":
            out.append(f"    p->{v['field']} = r[VR_{v['name']}];")
        elif v["type"] == "int":
            out.append(f"    p->{v['field']} = (long)iv[VR_{v['name']}];")
        else:
            out.append(f"    p->{v['field']} = (int)iv[VR_{v['name']}];")
    out += ["    p->p_max_mpa = PAMFMU_P_MAX_MPA;",
            "    p->forgetting = PAMFMU_FORGETTING;",
            "    p->theta_lo = PAMFMU_THETA_LO;",
            "    p->theta_hi = PAMFMU_THETA_HI;",
            "    p->p_max_rls = PAMFMU_P_MAX_RLS;",
            "    p->default_reach = PAMFMU_DEFAULT_REACH;",
            "    p->default_reach_repetitive = PAMFMU_DEFAULT_REACH_REPETITIVE;",
            "    p->default_beta = PAMFMU_DEFAULT_BETA;",
            "    p->default_beta_repetitive = PAMFMU_DEFAULT_BETA_REPETITIVE;",
            "    p->leak = PAMFMU_LEAK;",
            "    p->cell_samples = PAMFMU_CELL_SAMPLES;",
            "}", ""]
    if outputs:
        out += ["static void pamfmu_store_outputs(const pamctl_out *o, double *r)", "{"]
        out += [f"    r[VR_{v['name']}] = o->{v['field']};" for v in variables
                if v["causality"] == "output"]
        out += ["}"]
    return out + (_TRAILER if trailer else [])


#: The end of a generated config.h (closes _c_functions' and config_preamble's #ifs).
_TRAILER = ["#endif /* PAMFMU_MODEL_IMPLEMENTATION */", "", "#endif /* PAMFMU_CONFIG_H */", ""]


def loop_config_header(table=None) -> str:
    """config.h of the native closed loop (fmu/pamloop.c): the controller variables of
    every law (the FMUs' and the native loop's own), their mapping onto pamctl_params,
    and the laws by name (the loop picks one at run time, so ``PAMFMU_LAW`` is only a
    placeholder that pamloop_run overrides)."""
    table = table or variable_table()
    defines = {"PAMFMU_LAW": ("PAMCTL_LAW_DFISMC", "placeholder: pamloop_run sets the law"),
               **table.CONSTANTS}
    variables = [*table.VARIABLES, *table.NATIVE_VARIABLES]
    laws = table.NATIVE_LAWS
    out = config_preamble("pamloop", "{native loop}", variables, table.ENUMERATIONS, defines)
    out += _c_functions(variables, outputs=False, trailer=False)
    out += [f"#define PAMLOOP_N_LAWS {len(laws)}",
            "static const char *const PAMLOOP_LAW_NAMES[PAMLOOP_N_LAWS] = {"
            + ", ".join(f'"{name}"' for name in laws) + "};",
            "static const int PAMLOOP_LAWS[PAMLOOP_N_LAWS] = {" + ", ".join(laws.values())
            + "};", *_TRAILER]
    return "\n".join(out)
