"""PAMLoop: the paper's closed loop as a system any co-simulation tool can run.

Reference.fmu -> r_ahead -> controller FMU (DFISMC or DSMC) -> dP -> PAMRig.fmu -> y ->
controller, written as

- ``PAMLoop.ssp`` (SSP 1.0): the three FMUs in resources/, their connections, the
  system's outputs (r, y, theta, u), and a parameter set (resources/*.ssv) per scenario,
  load and master exchange; the SSD binds the one asked for (:func:`write_ssp`);
- ``PAMLoop.fmu``: the same three in one co-simulation FMU with no inputs, made with
  FMPy's container (``fmpy.container_fmu``), for importers without SSP
  (:func:`write_container`).

A parameter set fixes the Reference's scenario and preview, the controller's period
(its disturbance memory) and dead time, and the rig's load. The ``jacobi`` sets add the
exchange's sample of delay to the controller's model (d + 1, and the reference one
sample further ahead): the remedy for a master that exchanges values only between steps
(:mod:`pamsim.fmi.exchange`).
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

from controllers import PAPER_MODEL

from .. import __version__
from ..errors import ConfigError
from ..fmu_sources import ref_variables
from ..laws import make_controller
from ..plant.capacity import check_load
from ..trajectories import SCENARIOS, scenario
from .archive import check_fmu
from .description import CONTROLLERS
from .exchange import EXCHANGE_LOADS, EXCHANGES, remedy_model
from .staging import staged

__all__ = ["SYSTEM", "CONNECTIONS", "OUTPUTS", "parameter_set", "set_name", "write_ssp",
           "ssp_parameters", "system_loads", "check_system"]

#: The system's name: PAMLoop.ssp, PAMLoop.fmu.
SYSTEM = "PAMLoop"
#: Connections ``(from component, output, to component, input)``; "CTL" is the controller.
CONNECTIONS = (("Reference", "r_ahead", "CTL", "r_ahead"), ("PAMRig", "y", "CTL", "y"),
               ("CTL", "dP", "PAMRig", "dP"))
#: The system's outputs: name -> (component, output, unit).
OUTPUTS = {"r": ("Reference", "r", "deg"), "y": ("PAMRig", "y", "deg"),
           "theta": ("PAMRig", "theta", "deg"), "u": ("CTL", "dP", "MPa")}
_NS = ('xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
       'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
       'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')
_FMU_TYPE = "application/x-fmu-sharedlibrary"
_DESCRIPTION = ("The paper's closed loop (pamsim): Reference -> r_ahead -> controller -> dP -> "
                "PAMRig -> y -> controller")


def _a(name: str, value) -> str:
    return f" {name}={quoteattr(str(value))}"


def system_loads(load_kg: float) -> tuple[float, ...]:
    """The loads with a parameter set: Section 4.1's and the one asked for."""
    return tuple(sorted({*EXCHANGE_LOADS, float(load_kg)}))


def set_name(sid: str, load_kg: float, exchange: str) -> str:
    """The parameter set's file name in resources/, e.g. ``gait-4s_2.5kg_jacobi.ssv``."""
    return f"{sid}_{load_kg:g}kg{'_jacobi' if exchange == 'jacobi' else ''}.ssv"


def parameter_set(ident: str, sid: str, load_kg: float, exchange: str) -> dict:
    """``"Component.variable" -> (SSV type, value)`` of one scenario, load and exchange."""
    model = PAPER_MODEL if exchange == "gauss-seidel" else remedy_model()
    traj = scenario(sid)
    preview = make_controller(ident.lower(), model, period_s=traj.period_s).preview
    return {"Reference.scenario": ("Enumeration", sid),
            "Reference.preview": ("Integer", int(preview)),
            f"{ident}.d": ("Integer", int(model.d)),
            f"{ident}.period": ("Real", float(traj.period_s)),
            "PAMRig.load_kg": ("Real", float(load_kg))}


def _ssv(name: str, values: dict) -> str:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssv:ParameterSet {_NS} version="1.0"{_a("name", name)}>', "  <ssv:Parameters>"]
    for pname, (kind, value) in values.items():
        text = repr(value) if isinstance(value, float) else str(value)
        extra = _a("name", "Scenario") if kind == "Enumeration" else ""
        lines += [f"    <ssv:Parameter{_a('name', pname)}>",
                  f"      <ssv:{kind}{_a('value', text)}{extra}/>", "    </ssv:Parameter>"]
    return "\n".join([*lines, "  </ssv:Parameters>", "</ssv:ParameterSet>"]) + "\n"


def _connector(name: str, kind: str, var) -> str:
    if var.type in ("Real", "Float64"):
        unit = _a("unit", var.unit) if var.unit else ""
        typ = f"<ssc:Real{unit}/>"
    elif var.type == "Enumeration":
        typ = f"<ssc:Enumeration{_a('name', var.declaredType.name)}/>"
    elif var.type == "Boolean":
        typ = "<ssc:Boolean/>"
    else:
        typ = "<ssc:Integer/>"
    return f"        <ssd:Connector{_a('name', name)}{_a('kind', kind)}>{typ}</ssd:Connector>"


def _component(name: str, md, parameters, role: str) -> list[str]:
    """One component's XML; ``role`` is its name in CONNECTIONS and OUTPUTS."""
    variables = {v.name: v for v in md.modelVariables}
    used = ([(c[1], "output") for c in CONNECTIONS if c[0] == role]
            + [(c[3], "input") for c in CONNECTIONS if c[2] == role]
            + [(out, "output") for comp, out, _ in OUTPUTS.values() if comp == role]
            + [(p.split(".", 1)[1], "parameter") for p in parameters
               if p.split(".", 1)[0] == name])
    seen, lines = set(), []
    for var, kind in used:
        if var not in seen:
            seen.add(var)
            lines.append(_connector(var, kind, variables[var]))
    return [f"      <ssd:Component{_a('name', name)}{_a('type', _FMU_TYPE)}"
            f"{_a('source', f'resources/{name}.fmu')}>",
            "        <ssd:Connectors>", *lines, "        </ssd:Connectors>",
            "      </ssd:Component>"]


def _ssd(mds: dict, ident: str, binding: str, parameters) -> str:
    """SystemStructure.ssd: ``mds`` maps component name -> fmpy model description."""
    name = {"CTL": ident}
    units = {"deg": ({"rad": 1}, 0.017453292519943295), "MPa": ({"kg": 1, "m": -1, "s": -2},
                                                                  1e6)}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription {_NS} version="1.0"{_a("name", SYSTEM)}'
             f'{_a("generationTool", f"pamsim {__version__} (pamsim fmu system)")}>',
             f"  <ssd:System{_a('name', SYSTEM)}{_a('description', _DESCRIPTION)}>",
             "    <ssd:Connectors>",
             *[f"      <ssd:Connector{_a('name', out)} kind=\"output\"><ssc:Real"
               f"{_a('unit', unit)}/></ssd:Connector>" for out, (_, _, unit) in OUTPUTS.items()],
             "    </ssd:Connectors>",
             "    <ssd:ParameterBindings>",
             f"      <ssd:ParameterBinding{_a('source', f'resources/{binding}')}/>",
             "    </ssd:ParameterBindings>",
             "    <ssd:Elements>"]
    for comp in ("Reference", ident, "PAMRig"):
        lines += _component(comp, mds[comp], parameters, "CTL" if comp == ident else comp)
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for a, out, b, inp in CONNECTIONS:
        lines.append(f"      <ssd:Connection{_a('startElement', name.get(a, a))}"
                     f"{_a('startConnector', out)}{_a('endElement', name.get(b, b))}"
                     f"{_a('endConnector', inp)}/>")
    for sys_out, (comp, out, _) in OUTPUTS.items():
        lines.append(f"      <ssd:Connection{_a('startElement', name.get(comp, comp))}"
                     f"{_a('startConnector', out)}{_a('endConnector', sys_out)}/>")
    lines += ["    </ssd:Connections>", "  </ssd:System>", "  <ssd:Enumerations>",
              "    <ssc:Enumeration name=\"Scenario\">",
              *[f"      <ssc:Item{_a('name', item)}{_a('value', value)}/>"
                for item, value, _ in ref_variables.ENUMERATIONS["Scenario"]],
              "    </ssc:Enumeration>", "  </ssd:Enumerations>", "  <ssd:Units>"]
    for unit, (exps, factor) in units.items():
        base = "".join(_a(k, e) for k, e in exps.items())
        lines += [f"    <ssc:Unit{_a('name', unit)}><ssc:BaseUnit{base}"
                  f"{_a('factor', repr(factor))}/></ssc:Unit>"]
    stop = 10 * scenario(binding.split("_", 1)[0]).period_s
    lines += ["  </ssd:Units>",
              f'  <ssd:DefaultExperiment startTime="0.0"{_a("stopTime", repr(stop))}/>',
              "</ssd:SystemStructureDescription>"]
    return "\n".join(lines) + "\n"


def check_system(sid: str, load_kg: float, law: str) -> None:
    """ConfigError unless the scenario, the load and the law are ones PAMLoop can have."""
    if sid not in SCENARIOS:
        raise ConfigError(f"unknown scenario {sid!r}; expected one of: {', '.join(SCENARIOS)}")
    if law not in CONTROLLERS:
        raise ConfigError(f"controller must be one of {', '.join(CONTROLLERS)}, got {law!r}")
    check_load(load_kg)


def write_ssp(out_dir, fmus: dict, *, scenario_id: str = "sine-0.5hz", load_kg: float = 0.0,
              exchange: str = "gauss-seidel") -> Path:
    """``out_dir/PAMLoop.ssp`` of ``fmus`` (``{"Reference": path, "DFISMC" or "DSMC":
    path, "PAMRig": path}``), binding the parameter set of ``scenario_id``, ``load_kg`` and
    ``exchange``; every scenario's sets for the loads of :func:`system_loads` are in it."""
    ident = next(n for n in fmus if n not in ("Reference", "PAMRig"))
    check_system(scenario_id, load_kg, ident.lower())
    if exchange not in EXCHANGES:
        raise ConfigError(f"exchange must be one of {EXCHANGES}, got {exchange!r}")
    mds = {name: check_fmu(path).md for name, path in fmus.items()}
    sets = {set_name(sid, load, ex): parameter_set(ident, sid, load, ex)
            for sid in SCENARIOS for load in system_loads(load_kg) for ex in EXCHANGES}
    binding = set_name(scenario_id, float(load_kg), exchange)
    with staged(out_dir, f"{SYSTEM}.ssp") as stage:
        stage.write("SystemStructure.ssd", _ssd(mds, ident, binding, sets[binding]))
        for name, path in fmus.items():
            stage.copy(path, f"resources/{name}.fmu")
        for fname, values in sets.items():
            stage.write(f"resources/{fname}", _ssv(fname.removesuffix(".ssv"), values))
    return stage.result


def ssp_parameters(ssp_path, md_by_component: dict | None = None):
    """The parameter set the SSD of ``ssp_path`` binds, for FMPy's ``simulate_ssp``
    (which does not apply the SSD's bindings itself, and sets an Enumeration from an
    integer): an ``fmpy.ssp.ssd.ParameterSet`` with each enumeration item's name turned
    into its value."""
    from fmpy.ssp.ssd import read_ssd  # heavy: kept off the import path of pamsim

    ssd = read_ssd(str(ssp_path))
    (binding,) = ssd.system.parameterBindings
    (params,) = binding.parameterValues
    items = {item: value for item, value, _ in ref_variables.ENUMERATIONS["Scenario"]}
    for p in params.parameters:
        if p.type == "Enumeration":
            p.value = str(items[p.value])
    return params

