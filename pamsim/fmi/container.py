"""``PAMLoop.fmu``: the paper's closed loop in one co-simulation FMU with no inputs.

Reference.fmu, a controller FMU and PAMRig.fmu, connected as in PAMLoop.ssp
(:mod:`pamsim.fmi.system`), nested in FMPy's container FMU (``fmpy.container_fmu``):
its binary (for linux64, win64 and macOS, shipped with FMPy) steps the three at the
sample time and passes the connections between them. Its outputs are the system's
(``r``, ``y``, ``theta``, ``u``); its parameters set the nested FMUs' scenario, preview,
dead time, period and load, with the start values of the parameter set asked for.
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path

from .. import __version__
from ..units import DEG, MPA
from .archive import check_fmu
from .staging import staged
from .system import CONNECTIONS, OUTPUTS, SYSTEM, parameter_set

__all__ = ["write_container", "CONTAINER_TYPES"]

#: The container's variable types by the nested FMU's type (its runner knows FMI 3's names).
CONTAINER_TYPES = {"Real": "Float64", "Float64": "Float64", "Integer": "Int32",
                   "Int32": "Int32", "Enumeration": "Int32", "Int64": "Int64",
                   "Boolean": "Boolean"}


def _variable(name: str, causality: str, kind: str, start=None, unit=None, description=None):
    from fmpy.model_description import ModelVariable  # heavy: kept off the import path

    var = ModelVariable(name=name, type=kind, causality=causality,
                        variability="fixed" if causality == "parameter" else "discrete",
                        initial="calculated" if causality == "output" else None,
                        description=description)
    var.unit = unit
    if start is not None:
        var.start = str(start)
    return var


def _fix_types(path: Path) -> None:
    """FMPy 0.3.32 writes FMI 2 type names (Real, Integer, Enumeration) into
    container.json (``path``), which its runner does not know: name them as it expects."""
    config = json.loads(path.read_text())
    for entry in (*config["connections"], *config["variables"]):
        entry["variableType"] = CONTAINER_TYPES[entry["variableType"]]
    path.write_text(json.dumps(config, indent=2))


def _mappings(comps: dict, var: dict, ident: str, version: int, params: dict):
    """The container's outputs and parameters, each mapped onto its nested variable."""
    role = {"CTL": ident}
    real = "Float64" if version == 3 else "Real"
    integer = "Int32" if version == 3 else "Integer"
    mappings, outputs = {}, []
    for name, (comp, out, unit) in OUTPUTS.items():
        comp = role.get(comp, comp)
        v = _variable(name, "output", real, unit=unit, description=f"{comp}.{out}")
        mappings[v] = [(comps[comp], var[comp][out])]
        outputs.append(v)
    items = [item.name for item in var["Reference"]["scenario"].declaredType.items]
    for pname, (kind, value) in params.items():
        comp, inner = pname.split(".", 1)
        # an FMI 3 enumeration is set as an Int64
        enum = "Int64" if version == 3 else integer
        v = _variable(pname.replace(".", "_"), "parameter",
                      real if kind == "Real" else enum if kind == "Enumeration" else integer,
                      start=items.index(value) if kind == "Enumeration" else value,
                      description=f"{pname} (start: {value})")
        mappings[v] = [(comps[comp], var[comp][inner])]
    return mappings, outputs


def _description(version: int, ts: float, mappings: dict, outputs: list, token: str):
    from fmpy.model_description import (  # heavy: kept off the import path
        BaseUnit,
        CoSimulation,
        DefaultExperiment,
        ModelDescription,
        Unit,
        Unknown,
    )

    time = _variable("time", "independent", "Float64" if version == 3 else "Real")
    time.variability, time.initial = "continuous", None
    md = ModelDescription(
        fmiVersion=f"{version}.0", modelName=SYSTEM, instantiationToken=token,
        description="The paper's closed loop (pamsim): Reference, controller and rig in FMPy's "
                    "container", generationTool=f"pamsim {__version__} (pamsim fmu system)",
        defaultExperiment=DefaultExperiment(startTime="0", stopTime="10", stepSize=repr(ts)),
        coSimulation=CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=ts),
        modelVariables=[time, *mappings])
    md.unitDefinitions = [Unit(name="deg", baseUnit=BaseUnit(rad=1, factor=DEG)),
                          Unit(name="MPa", baseUnit=BaseUnit(kg=1, m=-1, s=-2, factor=MPA))]
    for v in outputs:
        md.outputs.append(Unknown(variable=v, dependencies=[], dependenciesKind=[]))
        md.initialUnknowns.append(Unknown(variable=v))
    return md


def write_container(out_dir, fmus: dict, *, scenario_id: str = "sine-0.5hz",
                    load_kg: float = 0.0, exchange: str = "gauss-seidel") -> Path:
    """``out_dir/PAMLoop.fmu`` of ``fmus`` (as :func:`pamsim.fmi.system.write_ssp`), its
    parameters starting at the set of ``scenario_id``, ``load_kg`` and ``exchange``."""
    from fmpy.container_fmu.cli import create_container_fmu  # heavy: kept off the import path
    from fmpy.container_fmu.config import (  # heavy: kept off the import path
        Component,
        Configuration,
        Connection,
    )

    ident = next(n for n in fmus if n not in ("Reference", "PAMRig"))
    mds = {name: check_fmu(path).md for name, path in fmus.items()}
    version = mds[ident].fmiMajorVersion
    comps = {name: Component(name=name, filename=Path(path), modelDescription=mds[name])
             for name, path in fmus.items()}
    var = {name: {v.name: v for v in md.modelVariables} for name, md in mds.items()}
    role = {"CTL": ident}
    connections = [Connection(comps[role.get(a, a)], [var[role.get(a, a)][out]],
                              comps[role.get(b, b)], [var[role.get(b, b)][inp]])
                   for a, out, b, inp in CONNECTIONS]
    params = parameter_set(ident, scenario_id, load_kg, exchange)
    mappings, outputs = _mappings(comps, var, ident, version, params)
    # the token follows the nested FMUs' and the start values
    seed = json.dumps([[md.guid for md in mds.values()], params], sort_keys=True)
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "pamsim-pamloop:" + seed)) + "}"
    md = _description(version, float(var["PAMRig"]["ts"].start), mappings, outputs, token)
    config = Configuration(parallelDoStep=False, modelDescription=md,
                           components=list(comps.values()), connections=connections,
                           variableMappings=mappings)
    with staged(out_dir, f"{SYSTEM}.fmu") as stage:
        # FMPy lays the container out in the stage (and zips a copy of its own, unused)
        create_container_fmu(config, stage.root, stage.scratch / f"fmpy-{SYSTEM}.fmu")
        _fix_types(stage.root / "resources" / "container.json")
    return stage.result
