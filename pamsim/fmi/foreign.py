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
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError, MeasurementError, notice
from .archive import check_fmu
from .controller import FMUInstance
from .slave import Exchange, FMUError, Slave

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


def inspect_fmu(path) -> tuple[object, list[str]]:
    """``(model description, remarks)`` of any co-simulation FMU, or ConfigError if it is
    fatally broken (module docstring); the checks of :func:`~.archive.check_fmu`."""
    checked = check_fmu(path, foreign=True)
    return checked.md, list(checked.remarks)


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
    problems += _aliases(variables, fmu_map)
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


def _aliases(variables: dict, fmu_map: FMUMap) -> list[str]:
    """The output ``u`` sharing a valueReference (of the same type) with an input of the
    map: the FMU would read back what pamsim set (the angle as the pressure)."""
    u = variables.get(fmu_map.u)
    if u is None:
        return []
    problems = []
    for key in ("y", "ref"):
        v = variables.get(getattr(fmu_map, key))
        if (v is not None and v.name != u.name and v.valueReference == u.valueReference
                and v.type == u.type):
            problems.append(f"u={u.name!r} shares valueReference {u.valueReference} with "
                            f"the input {key}={v.name!r}: the FMU's output would read back "
                            f"the input (its modelDescription aliases them)")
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
        self.fmu_path = Path(fmu_path)
        if not self.fmu_path.is_file():
            raise ConfigError(f"FMU file {str(self.fmu_path)!r} does not exist")
        md = check_fmu(self.fmu_path, foreign=True).md
        self.params = dict(params or {})
        problems = map_problems(md, fmu_map, self.params)
        if problems:
            raise ConfigError(f"{self.fmu_path}: the map does not fit the FMU: "
                              + "; ".join(problems))
        slave = self._slave = Slave(self.fmu_path, foreign=True, label=self.fmu_path.name)
        self.remarks, self.label = slave.remarks, slave.label
        if self.remarks:
            notice(f"{self.fmu_path}: {len(self.remarks)} non-fatal remark(s) of "
                          f"fmpy's validator, e.g. {' '.join(self.remarks[0].split())}",
                          FMURemark, stacklevel=2)
        self.name = slave.name
        self.fmi_version = slave.fmi_version
        self.map = fmu_map
        self.preview = fmu_map.preview
        self.ts = float(ts)
        self._values = {n: _convert(slave.vars[n], value) for n, value in self.params.items()}
        try:
            self._bind()
            self._initialize()
        except BaseException:
            self.close()
            raise

    def _bind(self) -> None:
        slave = self._slave
        y, r, u = (slave.vars[getattr(self.map, k)] for k in MAP_KEYS)
        if y.type == r.type:
            setter = slave.setter(y)[0]
            vrs = [y.valueReference, r.valueReference]
            self._set_inputs = lambda yv, rv: setter(vrs, [yv, rv])
        else:
            set_y, set_r = slave.setter(y)[0], slave.setter(r)[0]
            self._set_inputs = lambda yv, rv: (set_y([y.valueReference], [yv]),
                                               set_r([r.valueReference], [rv]))
        getter = slave.getter(u)
        vr_u = [u.valueReference]
        self._io = Exchange(slave, self.ts, self._set_inputs, lambda: getter(vr_u)[0])

    def _initialize(self) -> None:
        self._slave.initialize(self._values, error=ConfigError, set_first=True)
        self._io.k = 0

    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        """One control period: set the mapped inputs, one ``doStep`` of ts, the output."""
        self._live()
        y, r = float(y_deg), float(ref_ahead_deg)
        if not (math.isfinite(y) and math.isfinite(r)):
            raise MeasurementError(f"measured angle and reference must be finite, got "
                                   f"{y_deg!r} and {ref_ahead_deg!r}")
        u = self._io.step(y, r)
        if not math.isfinite(u):
            t = (self._io.k - 1) * self.ts
            raise FMUError(f"{self.label}: output {self.map.u} = {u!r} after the doStep at "
                           f"t = {t!r} s; expected a finite differential pressure")
        return float(u)

    def __repr__(self) -> str:
        return (f"MappedFMUController({str(self.fmu_path)!r}, {self.name}, FMI "
                f"{self.fmi_version}, {self.map}, preview={self.preview})")
