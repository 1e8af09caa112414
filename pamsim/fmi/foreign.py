"""Any co-simulation FMU as a controller, through a map of its variables (``--fmu-map``).

``fmu:PATH --fmu-map y=IN,ref=IN,u=OUT [--fmu-param NAME=VALUE]... [--preview N]``:
the measured angle goes to the FMU's input ``IN``, the reference ``N`` samples
ahead to the other input, and the differential pressure is read from its output
``OUT``. The FMU is checked before anything runs: what fmpy's validator reports is
split into fatal problems (the FMU cannot be read, its modelDescription.xml breaks
the FMI schema, it has no co-simulation interface or no binary for this platform,
two variables share a name), which refuse it, and remarks (an incomplete
ModelStructure, unit or naming remarks, as FMUs from other tools often have),
which are passed on as a :class:`FMURemark` warning. The map and the parameters are
checked against the modelDescription (unknown names, wrong causality, non-Real
types), every problem named in one line. The exchange is pamsim's own: at t_k the
inputs are set, ``doStep(t_k, ts)`` is called, and the output after it is u_k
(docs/fmu.md).
"""

from __future__ import annotations

import math
import shutil
import warnings
import weakref
import zipfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError, MeasurementError
from .controller import FMUError, FMUInstance, fmi_call, open_slave

__all__ = ["FMUMap", "FMURemark", "MappedFMUController", "inspect_fmu", "map_problems",
           "MAP_KEYS", "REAL_TYPES"]

#: The keys of ``--fmu-map``: measured angle and reference in, differential pressure out.
MAP_KEYS = ("y", "ref", "u")
#: Variable types that carry a real number (FMI 2 Real, FMI 3 Float64 / Float32).
REAL_TYPES = ("Real", "Float64", "Float32")
_CAUSALITY = {"y": "input", "ref": "input", "u": "output"}
_INTEGER_TYPES = ("Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
                  "UInt64")
#: [lo, hi) of each integer type (FMI 2's Integer and its enumerations are 32-bit).
_INT_RANGES = {"Integer": (-2 ** 31, 2 ** 31),
               **{f"Int{b}": (-2 ** (b - 1), 2 ** (b - 1)) for b in (8, 16, 32, 64)},
               **{f"UInt{b}": (0, 2 ** b) for b in (8, 16, 32, 64)}}


class FMURemark(UserWarning):
    """A non-fatal remark of fmpy's validator on a controller FMU."""


@dataclass(frozen=True)
class FMUMap:
    """Which of an FMU's variables are the measured angle, the reference and the output.

    Parameters
    ----------
    y : str
        The FMU's input that gets the measured angle [deg].
    ref : str
        The FMU's input that gets the reference [deg].
    u : str
        The FMU's output that is the differential pressure [MPa].
    preview : int
        How many samples ahead the reference is given (``--preview``).

    Examples
    --------
    >>> FMUMap.parse("y=angle,ref=target,u=dp", preview=3)
    FMUMap(y='angle', ref='target', u='dp', preview=3)
    """

    y: str
    ref: str
    u: str
    preview: int = 0

    @classmethod
    def parse(cls, text: str, preview: int | None = None) -> FMUMap:
        """``"y=IN,ref=IN,u=OUT"``; ConfigError naming a missing, unknown or repeated key."""
        pairs: dict[str, str] = {}
        for item in str(text).split(","):
            key, sep, name = (s.strip() for s in item.partition("="))
            if not sep or not name:
                raise ConfigError(f"--fmu-map takes y=IN,ref=IN,u=OUT, got {text!r}")
            if key not in MAP_KEYS:
                raise ConfigError(f"--fmu-map: unknown key {key!r} in {text!r}; expected "
                                  f"{', '.join(MAP_KEYS)}")
            if key in pairs:
                raise ConfigError(f"--fmu-map: {key} is given twice in {text!r}")
            pairs[key] = name
        missing = [k for k in MAP_KEYS if k not in pairs]
        if missing:
            raise ConfigError(f"--fmu-map: {', '.join(missing)} missing in {text!r}; expected "
                              f"y=IN,ref=IN,u=OUT")
        return cls(**pairs, preview=0 if preview is None else preview)

    def __post_init__(self) -> None:
        p = self.preview
        if isinstance(p, bool) or not isinstance(p, int) or p < 0:
            raise ConfigError(f"--preview must be a whole number of samples >= 0, got {p!r}")
        if self.y == self.ref:
            raise ConfigError(f"--fmu-map: y and ref are both {self.y!r}; they must be two "
                              f"inputs")

    def __str__(self) -> str:
        return f"y={self.y},ref={self.ref},u={self.u}"


def _fatal(path, what: str):
    return ConfigError(f"{path}: {what}")


def _schema_problems(path: str, md) -> list[str]:
    """The problems of fmpy's schema validation (empty when the XML follows it)."""
    from fmpy.model_description import (  # heavy: kept off the import path of pamsim
        ValidationError,
        read_model_description,
    )
    from fmpy.validation import (  # heavy: kept off the import path of pamsim
        validate_model_description,
    )

    try:
        read_model_description(path, validate=True)
    except ValidationError as exc:
        # fmpy stops at the schema, else reports its basic checks: those are remarks
        basic = set(validate_model_description(md))
        return [p for p in exc.problems if p not in basic]
    return []


def inspect_fmu(path) -> tuple[object, list[str]]:
    """``(model description, remarks)`` of a controller FMU, or ConfigError if it is fatally
    broken (module docstring)."""
    import fmpy  # heavy: kept off the import path of pamsim
    from fmpy.validation import validate_fmu  # heavy: kept off the import path of pamsim

    path = str(path)
    try:
        md = fmpy.read_model_description(path, validate=False)
    except Exception as exc:  # noqa: BLE001 - zip, XML or version errors: all fatal
        raise _fatal(path, f"cannot read its modelDescription.xml: {exc}") from None
    if not md.fmiVersion.startswith(("2.", "3.")):
        raise _fatal(path, f"FMI {md.fmiVersion} is not supported; expected FMI 2 or 3")
    schema = _schema_problems(path, md)
    if schema:
        more = f" (and {len(schema) - 1} more)" if len(schema) > 1 else ""
        raise _fatal(path, f"modelDescription.xml does not follow the FMI "
                           f"{md.fmiVersion[0]} schema: {schema[0]}{more}")
    if md.coSimulation is None:
        raise _fatal(path, "has no co-simulation interface (a model-exchange FMU needs a "
                           "solver; export it for co-simulation)")
    counts = Counter(v.name for v in md.modelVariables)  # linear in the variables
    twice = sorted(n for n, c in counts.items() if c > 1)
    if twice:
        raise _fatal(path, f"variable name(s) {', '.join(twice)} used more than once")
    plat = fmpy.platform if md.fmiVersion.startswith("2") else fmpy.platform_tuple
    binary = f"binaries/{plat}/{md.coSimulation.modelIdentifier}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(path) as zf:
        if binary not in zf.namelist():
            raise _fatal(path, f"has no binary for this platform ({binary})")
    return md, [p for p in validate_fmu(path) if p]


def _describe(v) -> str:
    return f"{v.name!r} ({v.causality}, {v.type})"


def map_problems(md, fmu_map: FMUMap, params: dict) -> list[str]:
    """Everything in the map and the parameters that does not fit the modelDescription."""
    variables = {v.name: v for v in md.modelVariables}
    problems = []
    for key in MAP_KEYS:
        name = getattr(fmu_map, key)
        want = _CAUSALITY[key]
        v = variables.get(name)
        if v is None:
            fit = [n for n, x in variables.items() if x.causality == want]
            problems.append(f"{key}={name!r} is not a variable of the FMU (its {want}s: "
                            f"{', '.join(fit) or 'none'})")
            continue
        if v.causality != want:
            problems.append(f"{key}={name!r} has causality {v.causality}, expected {want}")
        if v.type not in REAL_TYPES:
            problems.append(f"{key}={name!r} is {v.type}, expected a real "
                            f"({' or '.join(REAL_TYPES[:2])})")
    for name, value in params.items():
        v = variables.get(name)
        if v is None:
            problems.append(f"--fmu-param {name} is not a variable of the FMU")
        elif v.causality != "parameter" or v.variability == "constant":
            problems.append(f"--fmu-param {name}: {_describe(v)} is not a parameter that can "
                            f"be set")
        else:
            try:
                _convert(v, value)
            except ValueError as exc:
                problems.append(f"--fmu-param {name}={value!r}: {exc}")
    return problems


def _convert(v, value):
    """A parameter's value in the type of its variable; ValueError says what was expected."""
    text = str(value).strip()
    if v.type in REAL_TYPES:
        try:
            x = float(text)
        except ValueError:
            raise ValueError(f"{v.type}: expected a number") from None
        if not math.isfinite(x):
            raise ValueError(f"{v.type}: expected a finite number")
        return x
    if v.type in _INTEGER_TYPES or v.type == "Enumeration":
        items = {i.name: int(i.value) for i in getattr(v.declaredType, "items", None) or ()}
        if text in items:
            return items[text]
        try:
            n = int(text)
        except ValueError:
            names = f" or one of {', '.join(items)}" if items else ""
            raise ValueError(f"{v.type}: expected a whole number{names}") from None
        lo, hi = _INT_RANGES.get(v.type, _INT_RANGES["Integer"])
        if not lo <= n < hi:
            raise ValueError(f"{v.type}: {n} is outside its range [{lo}, {hi - 1}]")
        return n
    if v.type == "Boolean":
        flag = {"true": True, "1": True, "false": False, "0": False}.get(text.lower())
        if flag is None:
            raise ValueError("Boolean: expected true or false")
        return flag
    if v.type == "String":
        return text
    raise ValueError(f"{v.type} parameters cannot be set from the command line")


def _setter(fmu, fmi_version: int, type_: str):
    if fmi_version == 2:
        return {"Real": fmu.setReal, "Integer": fmu.setInteger, "Enumeration": fmu.setInteger,
                "Boolean": fmu.setBoolean, "String": fmu.setString}[type_]
    if type_ == "Enumeration":
        return fmu.setInt64
    return getattr(fmu, f"set{type_}")


def _getter(fmu, fmi_version: int, type_: str):
    return fmu.getReal if fmi_version == 2 else getattr(fmu, f"get{type_}")


class MappedFMUController(FMUInstance):
    """Step any co-simulation FMU once per control period through a variable map.

    Parameters
    ----------
    fmu_path : path-like
        The FMU (FMI 2 or 3, co-simulation, a binary for this platform).
    fmu_map : FMUMap
        Its input for the measured angle, its input for the reference (given
        ``fmu_map.preview`` samples ahead) and its output of the differential pressure.
    params : dict, optional
        FMU parameter name -> value (``--fmu-param``), converted to the variable's type
        and set before initialisation.
    ts : float
        Sample time [s] = the communication step size.

    Notes
    -----
    :meth:`step` sets the two inputs at t_k = k ts (from a step counter), calls
    ``doStep(t_k, ts)`` and returns the mapped output after it: u_k, as pamsim's own
    FMUs give it. ``last`` is None: a foreign FMU's internals are not known.
    """

    last = None

    def __init__(self, fmu_path, fmu_map: FMUMap, params: dict | None = None, *,
                 ts: float) -> None:
        import fmpy  # heavy: kept off the import path of pamsim

        self.fmu_path = Path(fmu_path)
        if not self.fmu_path.is_file():
            raise ConfigError(f"FMU file {str(self.fmu_path)!r} does not exist")
        md, self.remarks = inspect_fmu(self.fmu_path)
        self.params = dict(params or {})
        problems = map_problems(md, fmu_map, self.params)
        if problems:
            raise ConfigError(f"{self.fmu_path}: the map does not fit the FMU: "
                              + "; ".join(problems))
        if self.remarks:
            warnings.warn(f"{self.fmu_path}: {len(self.remarks)} non-fatal remark(s) of "
                          f"fmpy's validator, e.g. {' '.join(self.remarks[0].split())}",
                          FMURemark, stacklevel=2)
        self.name = md.coSimulation.modelIdentifier
        self.fmi_version = int(md.fmiVersion[0])
        self.map = fmu_map
        self.preview = fmu_map.preview
        self.ts = float(ts)
        self._vars = {v.name: v for v in md.modelVariables}
        self._values = {n: (self._vars[n], _convert(self._vars[n], value))
                        for n, value in self.params.items()}
        self._messages: list[str] = []
        self._dir = fmpy.extract(str(self.fmu_path))
        self._finalizer = weakref.finalize(self, shutil.rmtree, self._dir, True)
        self._fmu = None
        try:
            self._fmu, self._callbacks = open_slave(md, self._dir, self.name, self._messages)
            self._bind()
            self._initialize()
        except Exception:
            self.close()
            raise

    def _call(self, what: str, fn, *args, error=None):
        return fmi_call(self._messages, f"{self.fmu_path.name}", what, fn, *args, error=error)

    def _bind(self) -> None:
        fmu, version = self._fmu, self.fmi_version
        y, r, u = (self._vars[getattr(self.map, k)] for k in MAP_KEYS)
        if y.type == r.type:
            setter = _setter(fmu, version, y.type)
            vrs = [y.valueReference, r.valueReference]
            self._set_inputs = lambda yv, rv: setter(vrs, [yv, rv])
        else:
            set_y, set_r = _setter(fmu, version, y.type), _setter(fmu, version, r.type)
            self._set_inputs = lambda yv, rv: (set_y([y.valueReference], [yv]),
                                               set_r([r.valueReference], [rv]))
        getter = _getter(fmu, version, u.type)
        vr_u = [u.valueReference]
        self._get_u = lambda: getter(vr_u)[0]

    def _initialize(self) -> None:
        fmu = self._fmu
        if self.fmi_version == 2:
            self._call("setupExperiment", fmu.setupExperiment, None, 0.0)
        for name, (var, value) in self._values.items():
            setter = _setter(fmu, self.fmi_version, var.type)
            self._call(f"setting {name} = {value!r}", setter, [var.valueReference], [value],
                       error=ConfigError)
        if self.fmi_version == 2:
            self._call("enterInitializationMode", fmu.enterInitializationMode)
        else:
            self._call("enterInitializationMode", fmu.enterInitializationMode, None, 0.0)
        self._call("exitInitializationMode", fmu.exitInitializationMode, error=ConfigError)
        self._n = 0

    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        """One control period: set the mapped inputs, one ``doStep`` of ts, the output."""
        if self._fmu is None:
            raise FMUError(f"{self.fmu_path.name} is closed")
        y, r = float(y_deg), float(ref_ahead_deg)
        if not (math.isfinite(y) and math.isfinite(r)):
            raise MeasurementError(f"measured angle and reference must be finite, got "
                                   f"{y_deg!r} and {ref_ahead_deg!r}")
        self._call("setting the inputs", self._set_inputs, y, r)
        t = self._n * self.ts
        out = self._call(f"doStep at t = {t!r} s", self._fmu.doStep, t, self.ts)
        if self.fmi_version == 3 and out[1]:
            raise FMUError(f"{self.fmu_path.name}: doStep at t = {t!r} s asked to terminate "
                           f"the simulation")
        self._n += 1
        u = self._call("getting the output", self._get_u)
        if not math.isfinite(u):
            raise FMUError(f"{self.fmu_path.name}: output {self.map.u} = {u!r} after the "
                           f"doStep at t = {t!r} s; expected a finite differential pressure")
        return float(u)

    def __repr__(self) -> str:
        return (f"MappedFMUController({str(self.fmu_path)!r}, {self.name}, FMI "
                f"{self.fmi_version}, {self.map}, preview={self.preview})")
