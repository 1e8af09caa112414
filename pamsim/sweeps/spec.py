"""A study spec: the TOML file of ``pamsim sweep``, parsed and checked before anything runs.

A spec has a ``[study]`` table (name, plant, scenarios, controllers, cycles, seed,
Monte Carlo samples, the gain set), ``[grid]`` axes (every value, crossed),
``[random]`` axes (one draw per sample), an optional ``[model_draw]`` of design
models from Table 2's mean +- SD and optional ``[controller."NAME"]`` tables with
a controller's command-line options (``gain``, ``fmu-map``, ``fmu-param``,
``preview``); docs/sweeps.md describes every key.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import read_toml
from ..errors import ConfigError
from ..identification.runner import PARAMS
from ..laws import CONTROLLER_FORMS, GAIN_SETS, LAW_NAMES, PAPER_LAW_NAMES, own_parameters
from ..plant.capacity import max_load_kg
from ..plant.factory import PLANT_KINDS
from ..pressure import P_MAX_MPA
from ..studies.track import DEFAULT_WARMUP_CYCLES
from ..trajectories import SCENARIOS
from .options import OPTION_KEYS, controller_tables, is_controller

__all__ = ["Axis", "ModelDraw", "Study", "load_spec", "parse_spec", "GAIN_KEYS", "PLANT_KEYS",
           "MODEL_KEYS", "MODEL_DRAW_MODES", "CONTROLLERS", "PLANTS", "METRIC_COLUMNS",
           "OPTION_KEYS"]

#: Gains a study may sweep, and the law each belongs to: the parameters only that
#: law's constructor has (its sliding surface's gains).
GAIN_KEYS = {p: law for law in LAW_NAMES for p in own_parameters(law)}
#: Plant parameters a study may sweep (``plant.<key>``): the load and the nominal
#: pressure P0 of eq. 3, and three fields of :class:`pamsim.plant.PlantParams`.
PLANT_KEYS = ("load_kg", "p0_mpa", "transport_delay_s", "valve_tau_s", "hysteresis_scale")
#: Design-model parameters (``model.<key>``): eq. 4's coefficients and dead time.
MODEL_KEYS = PARAMS
#: The built-in laws a study may run (besides python:MODULE:NAME and fmu:PATH).
CONTROLLERS = LAW_NAMES
PLANTS = PLANT_KINDS
#: How model draws are made (:class:`ModelDraw`).
MODEL_DRAW_MODES = ("independent", "keep_dc_gain")
#: Columns of a point's metrics in ``points.csv``.
METRIC_COLUMNS = ("mte_deg", "rmste_deg", "chatter_mpa_s", "u_max_mpa", "sim_s", "wall_s",
                  "sat_frac", "ref_rms_deg")

#: What a study's name may be: it becomes a folder and file names.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
_SECTIONS = ("study", "grid", "random", "model_draw", "controller")
_STUDY_KEYS = ("name", "description", "plant", "seed", "n_samples", "cycles",
               "warmup_cycles", "scenarios", "controllers", "gains")
_GRID_FORMS = ("values", "linspace", "logspace")
_RANDOM_FORMS = ("uniform", "loguniform", "normal", "choice")


@dataclass(frozen=True)
class Axis:
    """One swept parameter.

    Parameters
    ----------
    name : str
        ``gains.<k>``, ``plant.<k>`` or ``model.<k>``.
    kind : str
        ``"grid"`` (every value, crossed with the other grid axes) or ``"random"``
        (one draw per Monte Carlo sample).
    form : str
        ``values``, ``linspace``, ``logspace`` (grid) or ``uniform``, ``loguniform``,
        ``normal``, ``choice`` (random).
    args : tuple
        The grid's values, or the distribution's arguments.
    """

    name: str
    kind: str
    form: str
    args: tuple

    @property
    def group(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def key(self) -> str:
        return self.name.split(".", 1)[1]

    @property
    def values(self) -> tuple:
        """The grid's values (grid axes only)."""
        if self.form == "values":
            return self.args
        lo, hi, n = self.args
        if self.form == "linspace":
            return tuple(float(v) for v in np.linspace(lo, hi, n))
        return tuple(float(v) for v in np.geomspace(lo, hi, n))

    def draw(self, rng: np.random.Generator):
        """One random value (random axes only)."""
        if self.form == "uniform":
            return float(rng.uniform(*self.args))
        if self.form == "loguniform":
            lo, hi = self.args
            return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
        if self.form == "normal":
            return float(rng.normal(*self.args))
        return self.args[int(rng.integers(len(self.args)))]

    def bounds(self) -> tuple:
        """Every value the axis can take, or the ends of its range (for checks)."""
        if self.form in ("linspace", "logspace"):
            return self.args[:2]  # every value lies between the two ends
        if self.kind == "grid":
            return self.values
        if self.form == "choice":
            return self.args
        if self.form == "normal":
            return ()
        return tuple(self.args)


@dataclass(frozen=True)
class ModelDraw:
    """Design models drawn per sample from Table 2's mean +- SD (``[model_draw]``).

    ``mode = "independent"``: each of a1, a2, b1, b2 is normal with Table 2's mean and
    ``sd_scale`` times its SD, independently (the paper gives no correlations); d is
    normal with its SD and rounded to whole samples. ``mode = "keep_dc_gain"``: the
    same draws, then a2 is set so that the model keeps the centre's DC gain,
    ``a2 = (b1 + b2) / K - 1 - a1``; a2 then moves against a1 and its spread is about
    a1's SD, which is what Table 2 reports for a2 (0.0180 against 0.0182).
    ``center = "design"`` puts the means at the plant's nominal design model instead
    of Table 2's. A draw is rejected and drawn again while it is unstable (a root of
    z^2 + a1 z + a2 on or outside the unit circle), has b1 + b2 <= 0 or d < 0; the
    number of rejections is recorded per point.
    """

    sd_scale: float = 1.0
    center: str = "table2"
    mode: str = "independent"


@dataclass(frozen=True)
class Study:
    """A validated study spec (see :func:`parse_spec`)."""

    name: str
    plant: str = "mujoco"
    seed: int = 0
    n_samples: int = 1
    cycles: int = 3
    warmup_cycles: int = DEFAULT_WARMUP_CYCLES
    scenarios: tuple[str, ...] = ("sine-0.5hz",)
    controllers: tuple[str, ...] = PAPER_LAW_NAMES
    gains: str = "table3"
    grid: tuple[Axis, ...] = ()
    random: tuple[Axis, ...] = ()
    model_draw: ModelDraw | None = None
    description: str = ""
    source: str = "<spec>"
    #: controller -> (its base parameters, its FMU map as a dict or {}), from the gain
    #: set and the ``[controller."NAME"]`` tables (:func:`pamsim.laws.controller_options`)
    options: dict[str, tuple[dict, dict]] = field(default_factory=dict)

    @property
    def axes(self) -> tuple[Axis, ...]:
        return tuple(sorted(self.grid + self.random, key=lambda a: a.name))

    def columns(self) -> list[str]:
        """Columns of ``points.csv`` for this study, in order."""
        return (["key", "index", "sample", "scenario", "controller", "plant", "code",
                 "cycles", "warmup_cycles", "seed"]
                + [a.name for a in self.axes]
                + [f"model.{k}" for k in MODEL_KEYS] + ["model.dc_gain", "model_rejections"]
                + list(METRIC_COLUMNS) + ["status", "error"])


def load_spec(path) -> Study:
    """Read and validate a study TOML file.

    Parameters
    ----------
    path : path-like
        The spec (docs/sweeps.md).

    Returns
    -------
    Study
        The validated study; a ConfigError names the bad key otherwise.
    """
    doc = read_toml(path, "study spec")
    return parse_spec(doc, source=str(path))


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"gains": {"alpha": [..]}}`` -> ``{"gains.alpha": [..]}``; axis forms stay tables."""
    out = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and not (set(v) & set(_GRID_FORMS + _RANDOM_FORMS)):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _number(where: str, v, *, integer: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{where}: expected a number, got {v!r}")
    if not math.isfinite(v):
        raise ConfigError(f"{where}: expected a finite number, got {v!r}")
    if integer and v != int(v):
        raise ConfigError(f"{where}: expected a whole number, got {v!r}")
    return int(v) if integer else float(v)


def _parse_axis(where: str, name: str, kind: str, raw) -> Axis:
    forms = _GRID_FORMS if kind == "grid" else _RANDOM_FORMS
    if isinstance(raw, list):
        if kind == "random":
            raise ConfigError(f"{where}: a random axis needs a distribution, one of "
                              f"{', '.join(forms)} (e.g. {{uniform = [lo, hi]}}), got {raw!r}")
        form, args = "values", raw
    elif isinstance(raw, dict):
        if len(raw) != 1 or next(iter(raw)) not in forms:
            raise ConfigError(f"{where}: expected one of {', '.join(forms)}, got {raw!r}")
        form, args = next(iter(raw.items()))
    else:
        example = "[v1, v2, ...]" if kind == "grid" else "{uniform = [lo, hi]}"
        raise ConfigError(f"{where}: expected {example}, got {raw!r}")
    if not isinstance(args, list):
        raise ConfigError(f"{where}: {form} takes a list, got {args!r}")
    integer = name == "model.d"
    if form in ("values", "choice"):
        if not args:
            raise ConfigError(f"{where}: empty list of values, got {raw!r}")
        vals = tuple(_number(where, v, integer=integer) for v in args)
        if len(set(vals)) != len(vals):
            raise ConfigError(f"{where}: repeated values in {list(vals)!r}")
        return Axis(name, kind, form, vals)
    if form in ("linspace", "logspace"):
        if len(args) != 3:
            raise ConfigError(f"{where}: {form} takes [start, stop, num], got {args!r}")
        lo, hi = _number(where, args[0]), _number(where, args[1])
        n = _number(where, args[2], integer=True)
        if n < 1:
            raise ConfigError(f"{where}: empty range, num must be >= 1, got {args[2]!r}")
        if n > 1 and lo == hi:
            raise ConfigError(f"{where}: empty range, start == stop == {lo!r} with num={n}")
        if form == "logspace" and (lo <= 0 or hi <= 0):
            raise ConfigError(f"{where}: logspace needs start, stop > 0, got {args!r}")
        if integer:
            raise ConfigError(f"{where}: model.d takes a list of whole numbers, got {raw!r}")
        return Axis(name, kind, form, (lo, hi, n))
    if len(args) != 2:
        raise ConfigError(f"{where}: {form} takes two numbers, got {args!r}")
    a, b = _number(where, args[0]), _number(where, args[1])
    if form == "normal":
        if name.split(".")[0] != "model":
            raise ConfigError(f"{where}: normal draws are for model.* parameters only (a "
                              f"gain or plant parameter drawn from a normal can leave its "
                              f"range); use uniform or loguniform, got {raw!r}")
        if b <= 0:
            raise ConfigError(f"{where}: normal takes [mean, sd] with sd > 0, got {args!r}")
        if integer:
            raise ConfigError(f"{where}: model.d is drawn with choice = [...], got {raw!r}")
        return Axis(name, kind, form, (a, b))
    if not a < b:
        raise ConfigError(f"{where}: empty range, expected low < high, got {args!r}")
    if form == "loguniform" and a <= 0:
        raise ConfigError(f"{where}: loguniform needs low > 0, got {args!r}")
    if integer:
        raise ConfigError(f"{where}: model.d is drawn with choice = [...], got {raw!r}")
    return Axis(name, kind, form, (a, b))


def _check_values(where: str, axis: Axis, plant: str) -> None:
    """Range checks of one axis's possible values."""
    group, key = axis.group, axis.key
    for v in axis.bounds():
        bad = None
        if group == "gains":
            if v < 0:
                bad = "a gain must be >= 0"
            elif key == "alpha" and not 0 < v <= 1:
                bad = "alpha must be in (0, 1]"
            elif key in ("memory_s", "ti_s", "tau_c_s", "tt_s") and v <= 0:
                bad = f"{key} must be > 0 s"
            elif key == "feedforward" and v > 1:
                bad = "feedforward must be in [0, 1]"
        elif group == "plant":
            if v < 0:
                bad = f"plant.{key} must be >= 0"
            elif key in ("valve_tau_s", "p0_mpa") and v <= 0:
                bad = f"plant.{key} must be > 0"
            elif key == "p0_mpa" and v > P_MAX_MPA:
                bad = f"P0 must be <= P_max = {P_MAX_MPA} MPa"
            elif key == "load_kg" and v > max_load_kg():
                bad = f"the rig can swing at most {max_load_kg():.0f} kg (pamsim.plant.capacity)"
        elif key == "d" and v < 0:
            bad = "model.d must be >= 0 samples"
        if bad:
            raise ConfigError(f"{where}: {bad}, got {v!r}")
    if group == "plant" and plant == "linear":
        raise ConfigError(f"{where}: plant parameters need study.plant = 'mujoco'; the "
                          f"linear plant is the paper's model and has none (got "
                          f"plant = {plant!r})")


def _study_table(doc: Mapping[str, Any], source: str) -> dict[str, Any]:
    """The checked values of the ``[study]`` table."""
    unknown = set(doc) - set(_SECTIONS)
    if unknown:
        raise ConfigError(f"{source}: unknown section(s) {sorted(unknown)}; expected "
                          f"{', '.join(_SECTIONS)}")
    st = doc.get("study")
    if not isinstance(st, dict):
        raise ConfigError(f"{source}: missing [study] table")
    unknown = set(st) - set(_STUDY_KEYS)
    if unknown:
        bad = sorted(unknown)[0]
        raise ConfigError(f"{source}: unknown key study.{bad} = {st[bad]!r}; expected one of "
                          f"{', '.join(_STUDY_KEYS)}")
    out: dict[str, Any] = {}
    name = st.get("name", Path(source).stem)
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name) or ".." in name:
        raise ConfigError(f"{source}: study.name must be a plain name (letters, digits, "
                          f"'.', '_', '-'; it names the results folder and the figures), "
                          f"got {name!r}")
    out["name"] = name
    plant = st.get("plant", "mujoco")
    if plant not in PLANTS:
        raise ConfigError(f"{source}: unknown plant study.plant = {plant!r}; expected "
                          f"{' or '.join(PLANTS)}")
    out["plant"] = plant
    for key, default, lo in (("seed", 0, 0), ("n_samples", 1, 1), ("cycles", 3, 1),
                             ("warmup_cycles", DEFAULT_WARMUP_CYCLES, 0)):
        v = st.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ConfigError(f"{source}: study.{key} must be a whole number >= {lo}, "
                              f"got {v!r}")
        out[key] = v
    for key, default, known in (("scenarios", None, tuple(SCENARIOS)),
                                ("controllers", list(PAPER_LAW_NAMES), None)):
        v = st.get(key, default)
        if v is None:
            raise ConfigError(f"{source}: study.scenarios is required (ids: "
                              f"{', '.join(SCENARIOS)})")
        if not isinstance(v, list) or not v:
            raise ConfigError(f"{source}: study.{key} must be a non-empty list, got {v!r}")
        for item in v:
            ok = item in known if known else is_controller(item)
            if not ok:
                raise ConfigError(f"{source}: unknown {key[:-1]} {item!r} in study.{key}; "
                                  f"expected one of {', '.join(known or [CONTROLLER_FORMS])}")
        if len(set(v)) != len(v):
            raise ConfigError(f"{source}: repeated entries in study.{key} = {v!r}")
        out[key] = tuple(v)
    out["gains"] = st.get("gains", "table3")
    if out["gains"] not in GAIN_SETS:
        raise ConfigError(f"{source}: study.gains must be one of {', '.join(GAIN_SETS)}, got "
                          f"{out['gains']!r}")
    out["description"] = st.get("description", "")
    if not isinstance(out["description"], str):
        raise ConfigError(f"{source}: study.description must be a string, got "
                          f"{out['description']!r}")
    out["has_n_samples"] = "n_samples" in st
    return out


def _axes(doc: Mapping[str, Any], source: str, plant: str,
          controllers: tuple[str, ...]) -> dict[str, list[Axis]]:
    """The checked ``[grid]`` and ``[random]`` axes."""
    axes: dict[str, list[Axis]] = {"grid": [], "random": []}
    seen: dict[str, str] = {}
    for kind in ("grid", "random"):
        table = doc.get(kind, {})
        if not isinstance(table, dict):
            raise ConfigError(f"{source}: [{kind}] must be a table, got {table!r}")
        for axis_name, raw in _flatten(table).items():
            where = f"{source}: [{kind}] {axis_name}"
            group, _, key = axis_name.partition(".")
            known = {"gains": tuple(GAIN_KEYS), "plant": PLANT_KEYS,
                     "model": MODEL_KEYS}.get(group)
            if known is None or key not in known:
                raise ConfigError(f"{where}: unknown parameter {axis_name!r} = {raw!r}; "
                                  f"expected gains.{{{','.join(GAIN_KEYS)}}}, "
                                  f"plant.{{{','.join(PLANT_KEYS)}}} or "
                                  f"model.{{{','.join(MODEL_KEYS)}}}")
            if axis_name in seen:
                raise ConfigError(f"{where}: {axis_name} is already swept in "
                                  f"[{seen[axis_name]}]")
            seen[axis_name] = kind
            axis = _parse_axis(where, axis_name, kind, raw)
            _check_values(where, axis, plant)
            if group == "gains" and GAIN_KEYS[key] not in controllers:
                raise ConfigError(f"{where}: gains.{key} belongs to {GAIN_KEYS[key]}, which "
                                  f"is not in study.controllers = {list(controllers)!r}")
            axes[kind].append(axis)
    return axes


def _model_draw(doc: Mapping[str, Any], source: str, axes: dict[str, list[Axis]],
                has_n_samples: bool) -> ModelDraw | None:
    """The checked ``[model_draw]`` table, or None."""
    md = doc.get("model_draw")
    if md is None:
        return None
    if not isinstance(md, dict):
        raise ConfigError(f"{source}: [model_draw] must be a table, got {md!r}")
    unknown = set(md) - {"source", "sd_scale", "center", "mode"}
    if unknown:
        bad = sorted(unknown)[0]
        raise ConfigError(f"{source}: unknown key model_draw.{bad} = {md[bad]!r}; "
                          f"expected source, sd_scale, center, mode")
    mode = md.get("mode", "independent")
    if mode not in MODEL_DRAW_MODES:
        raise ConfigError(f"{source}: model_draw.mode must be one of "
                          f"{', '.join(MODEL_DRAW_MODES)}, got {mode!r}")
    if md.get("source", "table2") != "table2":
        raise ConfigError(f"{source}: model_draw.source must be 'table2', got "
                          f"{md['source']!r}")
    sd_scale = _number(f"{source}: model_draw.sd_scale", md.get("sd_scale", 1.0))
    if sd_scale < 0:
        raise ConfigError(f"{source}: model_draw.sd_scale must be >= 0, got {sd_scale!r}")
    center = md.get("center", "table2")
    if center not in ("table2", "design"):
        raise ConfigError(f"{source}: model_draw.center must be 'table2' or 'design', "
                          f"got {center!r}")
    clash = [a.name for a in axes["grid"] + axes["random"] if a.group == "model"]
    if clash:
        raise ConfigError(f"{source}: [model_draw] draws every model parameter; remove "
                          f"{clash[0]} from the axes or the [model_draw] table")
    if not has_n_samples:
        raise ConfigError(f"{source}: [model_draw] needs study.n_samples (the number of "
                          f"Monte Carlo draws)")
    return ModelDraw(sd_scale=sd_scale, center=center, mode=mode)


def parse_spec(doc: Mapping[str, Any], source: str = "<spec>") -> Study:
    """Validate a study document (the parsed TOML) and return the :class:`Study`.

    Every problem found raises :class:`~pamsim.errors.ConfigError` naming the key
    and the value: unknown sections or keys, unknown scenarios, controllers or plants,
    empty lists and ranges, negative gains, out-of-range plant parameters, gains of
    a controller the study does not run, an axis given twice.
    """
    st = _study_table(doc, source)
    axes = _axes(doc, source, st["plant"], st["controllers"])
    if axes["random"] and not st["has_n_samples"]:
        raise ConfigError(f"{source}: [random] axes need study.n_samples (the number of "
                          f"Monte Carlo draws)")
    model_draw = _model_draw(doc, source, axes, st["has_n_samples"])
    options = controller_tables(doc, source, st["controllers"], st["gains"])
    return Study(name=st["name"], plant=st["plant"], seed=st["seed"],
                 n_samples=st["n_samples"], cycles=st["cycles"],
                 warmup_cycles=st["warmup_cycles"], scenarios=st["scenarios"],
                 controllers=st["controllers"], gains=st["gains"], grid=tuple(axes["grid"]),
                 random=tuple(axes["random"]), model_draw=model_draw,
                 description=st["description"], source=source, options=options)
