"""A study expanded into points: one self-contained closed-loop run each.

Random values are drawn once, here, so a point carries everything it needs,
including its own noise seed, and gives the same metrics in any process on any
machine. A point's key hashes its parameters and the code version, so a study
resumed after the plant or a law changed runs its points again.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from controllers import PAPER_TS, SOPDTModel

from ..errors import ConfigError
from ..laws import gains as named_gains
from ..outputs import replacing
from ..paper_data import TABLE2
from ..plant.params import PlantParams
from ..resources import cache_dir, unsafe_to_load
from ..studies.track import design_model
from .spec import GAIN_KEYS, MODEL_DRAW_MODES, MODEL_KEYS, Study

__all__ = ["Point", "expand", "draw_table2_model", "code_version", "design_model_cached",
           "MAX_MODEL_TRIES", "DESIGN_FILES"]

#: Tries of the Table 2 draw before a sample is given up (a draw is kept when it is
#: stable and has b1 + b2 > 0; with Table 2's SDs about half the draws are kept).
MAX_MODEL_TRIES = 1000


@dataclass(frozen=True)
class Point:
    """One closed-loop run of a study (picklable, self-contained).

    ``axes`` holds the swept values by axis name; ``gains`` the controller's full
    gain set (the study's base gains with the swept ones over them), or a mapped FMU's
    parameters; ``plant_params`` the swept ``plant.*`` values over ``base_params`` (the
    fields of the study's plant that differ from the defaults, from
    ``--plant-params``); ``model`` the design model's coefficients; ``fmu_map`` a
    foreign FMU's map (:class:`pamsim.fmi.foreign.FMUMap` as a dict), empty for the
    other controllers.
    """

    index: int
    sample: int
    scenario: str
    controller: str
    plant: str
    cycles: int
    warmup_cycles: int
    seed: int
    axes: dict[str, Any] = field(default_factory=dict)
    gains: dict[str, float] = field(default_factory=dict)
    plant_params: dict[str, float] = field(default_factory=dict)
    model: dict[str, Any] = field(default_factory=dict)
    base_params: dict[str, Any] = field(default_factory=dict)
    model_rejections: int = 0
    code: str = ""
    fmu_map: dict[str, Any] = field(default_factory=dict)

    @functools.cached_property
    def key(self) -> str:
        """Stable hash of everything that defines the run (not its index in the study);
        computed once per point (the executor and the store ask for it several times)."""
        doc = dataclasses.asdict(self)
        del doc["index"], doc["model_rejections"]
        if not doc["base_params"]:  # the default plant: keys as before the field existed
            del doc["base_params"]
        if not doc["fmu_map"]:  # the keys of studies without a mapped FMU stay as they were
            del doc["fmu_map"]
        text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


#: Sources whose content decides a run's result, by package: the control laws, the
#: loop, both plants, the FMU wrappers that step them, the tracking run, the rig model,
#: and the C of pamsim's FMUs and of the native loop (which ``engine="auto"`` takes
#: when it is built).
CODE_FILES = {"controllers": ("*.py",),
              "pamsim": ("laws.py", "plugins.py", "loop.py", "metrics.py", "trajectories.py",
                         "pressure.py", "fmi/controller.py", "fmi/foreign.py",
                         "fmi/native.py", "fmi/description.py", "fmi/rig_description.py",
                         "fmi/slave.py", "fmi/plant.py", "units.py", "paper_data.py",
                         "plant/*.py", "studies/track.py"),
              "pamsim.mjcf": ("*.xml", "plugin/*.c", "plugin/*.h"),  # the rig and its physics
              # the C the native loop and pamsim's FMUs run, and their variable tables
              "pamsim.fmu_sources": ("*.c", "*.h", "*.py")}


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of the sources listed in :data:`CODE_FILES` (12 hex digits).

    It is part of each point's key, so a study resumed after the plant or a control
    law changed runs its points again instead of mixing results of two versions, and
    a Dask worker with other sources than the client refuses the point.
    """
    h = hashlib.sha256()
    for package, patterns in CODE_FILES.items():
        root = resources.files(package)  # regular packages: a pathlib.Path
        for pattern in patterns:
            for f in sorted(root.glob(pattern)):
                h.update(f"{package}/{f.relative_to(root).as_posix()}".encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:12]


#: The sources beside :data:`CODE_FILES` that the design model depends on: the
#: identification that fits it.
DESIGN_FILES = {"pamsim": ("identification/*.py",)}


def _design_key(kind: str, params: PlantParams | None) -> str:
    """Hash of what a design model is made of: the plant (its kind and parameters), the
    sources (:func:`code_version` and :data:`DESIGN_FILES`) and MuJoCo's version."""
    import mujoco  # heavy: kept off the import path of pamsim

    h = hashlib.sha256(f"{kind}|{code_version()}|{mujoco.__version__}|".encode())
    fields = dataclasses.asdict(params) if params is not None else {}
    h.update(json.dumps(fields, sort_keys=True, default=repr).encode())
    for package, patterns in DESIGN_FILES.items():
        root = resources.files(package)
        for pattern in patterns:
            for f in sorted(root.glob(pattern)):
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def design_model_cached(kind: str = "mujoco", params: PlantParams | None = None):
    """:func:`pamsim.studies.track.design_model`, identified once for a plant and its
    parameters and read back afterwards from the cache folder
    (:func:`pamsim.resources.cache_dir`, ``design/<hash>.json``; the hash covers the
    plant, the sources and MuJoCo). A cached file that is not this user's, or that
    others may write, is not read: the model is identified again."""
    if kind != "mujoco":
        return design_model(kind, params)
    path = cache_dir() / "design" / f"{_design_key(kind, params)}.json"
    if path.is_file() and unsafe_to_load(path) is None:
        try:
            return SOPDTModel(**json.loads(path.read_text()))
        except (OSError, ValueError, TypeError):
            pass  # a damaged file: identified again, written afresh
    model = design_model(kind, params)
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o755)
        with replacing(path) as tmp:
            tmp.write_text(json.dumps(_model_dict(model)))
            os.chmod(tmp, 0o644)
    except OSError:
        pass  # a cache that cannot be written: identified every time, as before
    return model


def draw_table2_model(rng: np.random.Generator, sd_scale: float = 1.0,
                      center: Mapping[str, float] | None = None,
                      mode: str = "independent") -> tuple[dict, int]:
    """One design model from Table 2's mean +- SD; returns (coefficients, rejections).

    See :class:`ModelDraw` for the rule. ``center`` replaces Table 2's means.

    Examples
    --------
    >>> import numpy as np
    >>> m, rejected = draw_table2_model(np.random.default_rng(0))
    >>> sorted(m), m["b1"] + m["b2"] > 0
    (['a1', 'a2', 'b1', 'b2', 'd', 'ts'], True)
    """
    if mode not in MODEL_DRAW_MODES:
        raise ConfigError(f"model draw mode must be one of {MODEL_DRAW_MODES}, got {mode!r}")
    mean = dict(TABLE2["mean"]) if center is None else {k: center[k] for k in MODEL_KEYS}
    sd = TABLE2["sd"]
    dc = (mean["b1"] + mean["b2"]) / (1.0 + mean["a1"] + mean["a2"])
    for tries in range(MAX_MODEL_TRIES):
        v = {k: float(rng.normal(mean[k], sd_scale * sd[k])) for k in MODEL_KEYS}
        v["d"] = int(round(v["d"]))
        if mode == "keep_dc_gain":
            v["a2"] = (v["b1"] + v["b2"]) / dc - 1.0 - v["a1"]
        if SOPDTModel.stable(v["a1"], v["a2"]) and v["b1"] + v["b2"] > 0 and v["d"] >= 0:
            v["ts"] = float(center["ts"]) if center and "ts" in center else PAPER_TS
            return v, tries
    raise ConfigError(f"no stable Table 2 draw with b1 + b2 > 0 in {MAX_MODEL_TRIES} tries "
                      f"(sd_scale={sd_scale!r})")


def _base(study: Study, controller: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The controller's base parameters and FMU map (the spec's, else the gain set's)."""
    if controller in study.options:
        params, fmu_map = study.options[controller]
        return dict(params), dict(fmu_map)
    return dict(named_gains(controller, study.gains)), {}


def _model_dict(model) -> dict[str, Any]:
    d = {k: getattr(model, k) for k in MODEL_KEYS}
    d["ts"] = model.ts
    return {k: (int(v) if k == "d" else float(v)) for k, v in d.items()}


def _changed_fields(params: PlantParams | None) -> dict[str, Any]:
    """The fields of ``params`` that differ from the defaults, as plain values."""
    if params is None:
        return {}
    default = PlantParams()
    return {f.name: (list(v) if isinstance(v, tuple) else v)
            for f in dataclasses.fields(params)
            if (v := getattr(params, f.name)) != getattr(default, f.name)}


def _apply_values(values: dict, ctl: str, gains: dict, model: dict):
    """A point's swept values sorted into its gains (``gains`` updated in place), its
    plant parameters and its design model; the axes it carries (a gain of another law
    is not among them)."""
    plant_params: dict[str, float] = {}
    m = dict(model)
    axes = {}
    for name, v in sorted(values.items()):
        group, key = name.split(".", 1)
        if group == "gains":
            if GAIN_KEYS[key] != ctl:
                continue
            gains[key] = v
        elif group == "plant":
            plant_params[key] = v
        else:
            m[key] = int(v) if key == "d" else v
        axes[name] = v
    return axes, plant_params, m


def expand(study: Study, nominal_model=None, base_params: PlantParams | None = None
           ) -> list[Point]:
    """All points of a study, in a fixed order; random values drawn here, once.

    Sample ``i`` draws its random values and its plant noise seed from
    ``numpy.random.SeedSequence(study.seed, spawn_key=(i,))`` (the i-th child
    that ``SeedSequence(study.seed).spawn`` would give), so the draws of a sample
    do not depend on ``n_samples`` and a study can be extended without changing
    the points it already has. Within a sample every scenario, controller and grid
    point shares the draw and the seed: comparisons between them are paired.

    ``nominal_model`` (an SOPDTModel) is the design model used where no model
    parameter is swept; by default the design model of the study's plant
    (:func:`design_model_cached`: on ``"mujoco"`` the plant is identified once for its
    parameters and the model cached). ``base_params``
    replaces the default MuJoCo plant for every point.
    """
    need_nominal = study.model_draw is None or study.model_draw.center == "design"
    if need_nominal or any(a.group == "model" for a in study.axes):
        if nominal_model is None:
            nominal_model = design_model_cached(study.plant, base_params)
        nominal = _model_dict(nominal_model)
    else:
        nominal = None
    points: list[Point] = []
    code = code_version()
    base = _changed_fields(base_params)
    random_axes = sorted(study.random, key=lambda a: a.name)
    for i in range(study.n_samples):
        ss = np.random.SeedSequence(study.seed, spawn_key=(i,))
        draw_ss, noise_ss = ss.spawn(2)
        rng = np.random.default_rng(draw_ss)
        noise_seed = int(noise_ss.generate_state(1, dtype=np.uint32)[0])
        drawn = {a.name: a.draw(rng) for a in random_axes}
        rejections = 0
        if study.model_draw is not None:
            model, rejections = draw_table2_model(
                rng, study.model_draw.sd_scale,
                nominal if study.model_draw.center == "design" else None,
                study.model_draw.mode)
        else:
            model = dict(nominal)
        for sid in study.scenarios:
            for ctl in study.controllers:
                grid = [a for a in study.grid
                        if a.group != "gains" or GAIN_KEYS[a.key] == ctl]
                for combo in itertools.product(*(a.values for a in grid)):
                    values = dict(drawn)
                    values.update(zip((a.name for a in grid), combo, strict=True))
                    gains, fmu_map = _base(study, ctl)
                    axes, plant_params, m = _apply_values(values, ctl, gains, model)
                    points.append(Point(
                        index=len(points), sample=i, scenario=sid, controller=ctl,
                        plant=study.plant, cycles=study.cycles,
                        warmup_cycles=study.warmup_cycles, seed=noise_seed, axes=axes,
                        gains=gains, plant_params=plant_params, model=m, base_params=base,
                        model_rejections=rejections, code=code, fmu_map=fmu_map))
    return points
