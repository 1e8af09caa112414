"""The control laws pamsim runs, by name: names, parameters, gain sets, construction.

One source for what a controller name means wherever one is chosen (``pamsim
track``, ``reproduce``, ``sweep``, ``rig run``, the FMU wrapper):

* a built-in law (:data:`controllers.LAWS`: the paper's DFISMC and DSMC,
  :data:`controllers.PAPER_LAWS`, and the ``pi-smith`` baseline);
* ``python:MODULE:NAME``, a class or factory of the user's (:mod:`pamsim.plugins`);
* ``fmu:PATH``, one of pamsim's controller FMUs, or with an :class:`FMUMap`
  (``--fmu-map``) any co-simulation FMU (:mod:`pamsim.fmi.foreign`).

The parameters a law accepts are read from its constructor, the paper's gains from
:data:`controllers.TABLE3`, the retuned gains from ``pamsim/data/tuned_gains.json``
(written by ``pamsim tune``).
"""

from __future__ import annotations

import inspect
import json
from functools import cache

from controllers import BASELINES, LAWS, PAPER_LAWS, TABLE3, SOPDTModel

from .errors import ConfigError
from .fmi.archive import check_archive, fmu_file
from .fmi.controller import FMUController
from .fmi.foreign import FMUMap, MappedFMUController
from .plugins import PYTHON_PREFIX, load_python_controller, parse_assignments
from .pressure import P_MAX_MPA
from .resources import data_file

__all__ = ["LAW_NAMES", "PAPER_LAW_NAMES", "BASELINE_NAMES", "FMU_PREFIX", "PYTHON_PREFIX",
           "CONTROLLER_FORMS", "GAIN_SETS", "TUNED_FILE", "law_parameters", "own_parameters",
           "table3_gains", "load_tuned", "gains", "make_controller", "check_controller_name",
           "is_builtin", "controller_options", "PERIOD_KEY"]

#: Names of the built-in laws, in the order reports list them: the paper's, then the
#: baselines.
LAW_NAMES = tuple(LAWS)
#: The paper's laws: the columns of its Tables 3-5, the FMUs, the retuned pair.
PAPER_LAW_NAMES = tuple(PAPER_LAWS)
#: Built-in laws that are not the paper's (shown beside it, never in its columns).
BASELINE_NAMES = tuple(BASELINES)
#: Prefix of a controller given as an FMU file.
FMU_PREFIX = "fmu:"
#: The forms a controller name takes, for help texts and errors.
CONTROLLER_FORMS = (f"{', '.join(LAW_NAMES)}, {PYTHON_PREFIX}MODULE:NAME or "
                    f"{FMU_PREFIX}PATH")
#: Named gain sets: the paper's Table 3 and the retuned pair.
GAIN_SETS = ("table3", "retuned")
#: File of pamsim/data holding the retuned gains and the search behind them.
TUNED_FILE = "tuned_gains.json"
#: The keyword by which a law is told the reference's period (its disturbance memory).
PERIOD_KEY = "period_s"


def is_builtin(name: str) -> bool:
    """A built-in law's name (not ``python:`` or ``fmu:``)."""
    return name in LAWS


def check_controller_name(name: str) -> str:
    """``name`` if it has one of the controller forms; ConfigError otherwise."""
    if not isinstance(name, str):
        raise ConfigError(f"a controller is named by a string ({CONTROLLER_FORMS}), got "
                          f"{name!r}")
    if name in LAWS or name.startswith((FMU_PREFIX, PYTHON_PREFIX)):
        return name
    raise ConfigError(f"unknown controller {name!r}; expected {CONTROLLER_FORMS}")


def _law(name: str):
    check_controller_name(name)
    if name not in LAWS:
        raise ConfigError(f"{name!r} is not a built-in law ({', '.join(LAW_NAMES)})")
    return LAWS[name]


@cache
def law_parameters(name: str) -> tuple[str, ...]:
    """Keyword parameters of a law's constructor (everything but the design model)."""
    sig = inspect.signature(_law(name))
    return tuple(p for p in sig.parameters if p != "model")


@cache
def own_parameters(name: str) -> tuple[str, ...]:
    """The parameters only this law has (its sliding surface's or its PI's gains)."""
    others = {p for n in LAW_NAMES if n != name for p in law_parameters(n)}
    return tuple(p for p in law_parameters(name) if p not in others)


def table3_gains(name: str) -> dict[str, float]:
    """The paper's gains of one law (Table 3); a baseline has none (its own rule)."""
    params = law_parameters(name)
    return {k: v for k, v in TABLE3.items() if k in params}


@cache
def load_tuned() -> dict:
    """The saved gain search: ``{"dfismc": {...}, "dsmc": {...}, "search": ..., ...}``."""
    return json.loads(data_file(TUNED_FILE).read_text())


def gains(controller: str, which: str = "table3") -> dict[str, float]:
    """A named gain set for a controller.

    ``table3`` is the paper's gains for its laws and the constructor's defaults for
    everything else (an empty dict: ``pi-smith`` keeps its rule's gains, an FMU or a
    Python controller its own); ``retuned`` exists for the paper's laws only.
    """
    if which not in GAIN_SETS:
        raise ConfigError(f"unknown gain set {which!r}; expected {' or '.join(GAIN_SETS)}")
    check_controller_name(controller)
    if which == "table3":
        return table3_gains(controller) if controller in LAWS else {}
    if controller not in PAPER_LAWS:
        raise ConfigError(f"{which} gains need a built-in law of the paper "
                          f"({', '.join(PAPER_LAW_NAMES)}), not {controller!r}")
    return dict(load_tuned()[controller])


def _fmu(spec: str, model: SOPDTModel, params: dict, p0_mpa, fmu_map):
    path = check_archive(fmu_file(spec[len(FMU_PREFIX):]))
    if fmu_map is not None:
        if isinstance(fmu_map, str):
            fmu_map = FMUMap.parse(fmu_map)
        return MappedFMUController(path, fmu_map, params, ts=model.ts)
    if p0_mpa is not None:
        params["p0_mpa"] = p0_mpa
    return FMUController(path, model=model, **params)


def _check_limits(spec: str, params: dict, valve_max_mpa: float) -> None:
    """ConfigError for a u_min or u_max beyond what the valves can give at all."""
    for key in ("u_min", "u_max"):
        value = params.get(key)
        if isinstance(value, (int, float)) and not isinstance(value, bool) and \
                abs(value) > valve_max_mpa:
            raise ConfigError(f"{spec}: {key}={value!r} MPa is beyond the valves: they give "
                              f"0 to {valve_max_mpa:g} MPa per muscle, so no differential "
                              f"pressure is larger than {valve_max_mpa:g} MPa")


def make_controller(spec: str, model: SOPDTModel, params: dict | None = None, *,
                    p0_mpa: float | None = None, fmu_map: FMUMap | str | None = None,
                    period_s: float | None = None, valve_max_mpa: float = P_MAX_MPA):
    """A controller by name, designed on ``model``.

    Parameters
    ----------
    spec : str
        A law of :data:`LAW_NAMES`, ``python:MODULE:NAME`` or ``fmu:PATH``.
    model : SOPDTModel
        The design model.
    params : dict, optional
        Keyword parameters of the law (:func:`law_parameters`; unknown ones raise
        ConfigError naming them), of the Python class or factory (``--gain``), or the
        parameters of a mapped FMU (``--fmu-param``).
    p0_mpa : float, optional
        Nominal pressure [MPa] for one of pamsim's FMUs' P_A, P_P outputs (the others
        have none).
    fmu_map : FMUMap or str, optional
        ``fmu:PATH`` is any co-simulation FMU with its variables mapped (``--fmu-map``);
        without a map it is one of pamsim's own FMUs.
    period_s : float, optional
        Period of the reference [s]. A built-in law that takes ``period_s`` (the paper's
        laws: their disturbance memory), one of pamsim's FMUs and a Python controller
        with a ``period_s`` keyword get it unless ``params`` sets it; a mapped FMU
        does not.
    valve_max_mpa : float
        The valves' upper pressure [MPa]: a built-in law's or pamsim FMU's ``u_min`` or
        ``u_max`` beyond it is refused (the valves cannot give it).

    Returns
    -------
    Controller
        An object with ``preview``, ``ts``, ``step(y_deg, ref_ahead_deg)`` and
        ``reset()`` (:class:`pamsim.loop.Controller`).
    """
    params = dict(params or {})
    check_controller_name(spec)
    if fmu_map is not None and not spec.startswith(FMU_PREFIX):
        raise ConfigError(f"--fmu-map applies to {FMU_PREFIX}PATH, not {spec!r}")
    takes_period = fmu_map is None and (spec.startswith(FMU_PREFIX) or (
        spec in LAWS and PERIOD_KEY in law_parameters(spec)))
    if period_s is not None and takes_period:
        params.setdefault(PERIOD_KEY, period_s)
    if fmu_map is None and not spec.startswith(PYTHON_PREFIX):
        _check_limits(spec, params, valve_max_mpa)
    if spec.startswith(FMU_PREFIX):
        return _fmu(spec, model, params, p0_mpa, fmu_map)
    if spec.startswith(PYTHON_PREFIX):
        return load_python_controller(spec, model, params, period_s=period_s)
    unknown = set(params) - set(law_parameters(spec))
    if unknown:
        raise ConfigError(f"unknown gain(s) {sorted(unknown)} for {spec}; expected some of "
                          f"{sorted(law_parameters(spec))}")
    return _law(spec)(model, **params)


def controller_options(controller: str, gain_set: str = "table3", gain=(), fmu_map=None,
                       fmu_param=(), preview: int | None = None
                       ) -> tuple[dict, FMUMap | None]:
    """``(params, fmu_map)`` for :func:`make_controller` from the options of the command
    line (``--gains``, ``--gain``, ``--fmu-map``, ``--fmu-param``, ``--preview``) or of a
    sweep spec's ``[controller."NAME"]`` table, which take the same values.

    ``gain`` (``KEY=VALUE`` strings, or a mapping) goes over the named gain set of a
    built-in law and is the keywords of a Python controller or of one of pamsim's FMUs;
    a mapped FMU takes ``fmu_param`` instead. Options that do not fit the controller are
    a ConfigError saying which.
    """
    check_controller_name(controller)
    extra = dict(gain) if isinstance(gain, dict) else parse_assignments(gain, "--gain")
    if isinstance(fmu_param, dict):  # a TOML table: the values as --fmu-param gives them
        fmu_param = [f"{k}={v}" for k, v in fmu_param.items()]
    params = parse_assignments(fmu_param, "--fmu-param", convert=False)
    if fmu_map is None:
        if params:
            raise ConfigError("--fmu-param sets a mapped FMU's parameters and needs --fmu-map; "
                              "pamsim's own FMUs take the laws' keywords with --gain")
        if preview is not None:
            raise ConfigError("--preview is the reference lead of a mapped FMU and needs "
                              "--fmu-map (the other controllers say their own)")
        return {**gains(controller, gain_set), **extra}, None
    if not controller.startswith(FMU_PREFIX):
        raise ConfigError(f"--fmu-map applies to {FMU_PREFIX}PATH, not {controller!r}")
    if extra:
        raise ConfigError(f"--gain {', '.join(extra)}: a mapped FMU takes its parameters with "
                          f"--fmu-param NAME=VALUE")
    gains(controller, gain_set)  # only table3 (the FMU's own) exists for an FMU
    if not isinstance(fmu_map, FMUMap):
        fmu_map = FMUMap.parse(fmu_map, preview)
    elif preview is not None:
        raise ConfigError("--preview is given twice: in the FMUMap and on its own")
    return params, fmu_map
