"""Plant parameters as a TOML file: what ``pamsim plant fit`` writes and ``--plant-params``
reads.

The file holds one ``[plant]`` table of :class:`~pamsim.plant.PlantParams` fields;
the fields it leaves out keep their defaults::

    # written by pamsim plant fit
    [plant]
    link_mass_kg = 9.4
    hysteresis_preslip_m = [0.0009, 0.0029, 0.0088]

Every key must be a field, every value a finite number of the field's kind
(a list for the per-element hysteresis fields); the values then pass
:class:`PlantParams`' own physical checks. Errors name the file, the key and the
value.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import tomli_w

from controllers import PAPER_TS

from ..checks import read_toml
from ..errors import ConfigError
from .mujoco_plant import PHYSICS_SUBSTEPS
from .params import PlantParams

__all__ = ["params_from_dict", "load_params", "params_to_toml", "save_params", "TABLE"]

#: The TOML table of the parameters.
TABLE = "plant"
#: The physics step the plant runs at by default [s]: a delay must be a whole number.
PHYSICS_DT_S = PAPER_TS / PHYSICS_SUBSTEPS
_FIELDS = {f.name: f for f in dataclasses.fields(PlantParams)}
_DEFAULTS = PlantParams()


def _number(where: str, value: Any, integer: bool) -> float | int:
    """The type of a value; its range (finite, sign, bounds) is PlantParams' to check."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} must be a number, got {value!r}")
    if integer:
        if not math.isfinite(value) or value != int(value):
            raise ConfigError(f"{where} must be a whole number, got {value!r}")
        return int(value)
    return float(value)


def _value(where: str, name: str, value: Any):
    default = getattr(_DEFAULTS, name)
    if isinstance(default, tuple):
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{where} must be a non-empty list of numbers, got {value!r}")
        return tuple(_number(f"{where}[{i}]", v, False) for i, v in enumerate(value))
    return _number(where, value, isinstance(default, int) and not isinstance(default, bool))


def params_from_dict(doc: Mapping[str, Any], source: str = "<plant parameters>",
                     base: PlantParams | None = None) -> PlantParams:
    """The parameters of a parsed file (``{"plant": {...}}``) over ``base`` (defaults)."""
    unknown = set(doc) - {TABLE}
    if unknown:
        raise ConfigError(f"{source}: unknown table(s) {sorted(unknown)}; expected [{TABLE}]")
    table = doc.get(TABLE)
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: missing [{TABLE}] table of plant parameters")
    changes = {}
    for key, value in table.items():
        if key not in _FIELDS:
            near = difflib.get_close_matches(key, list(_FIELDS), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ConfigError(f"{source}: unknown plant parameter {key!r} = {value!r}{hint}")
        changes[key] = _value(f"{source}: {key}", key, value)
    try:
        params = dataclasses.replace(base or _DEFAULTS, **changes)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    steps = params.transport_delay_s / PHYSICS_DT_S
    if abs(steps - round(steps)) > 1e-6:
        raise ConfigError(f"{source}: transport_delay_s = {params.transport_delay_s!r} s is not "
                          f"a whole number of physics steps ({PHYSICS_DT_S * 1e3:g} ms at "
                          f"the paper's {PAPER_TS * 1e3:g} ms control period)")
    return params


def load_params(path, base: PlantParams | None = None) -> PlantParams:
    """Read a plant-parameter TOML file (ConfigError naming the file and key otherwise)."""
    doc = read_toml(path, "plant parameters")
    return params_from_dict(doc, str(path), base)


def params_to_toml(params: PlantParams, keys: Iterable[str] | None = None,
                   header: str = "") -> str:
    """The TOML text of ``params`` (all fields, or only ``keys``)."""
    names = list(_FIELDS) if keys is None else list(keys)
    table = {}
    for name in names:
        v = getattr(params, name)
        table[name] = list(v) if isinstance(v, tuple) else v
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    return comment + tomli_w.dumps({TABLE: table})


def save_params(params: PlantParams, path, keys: Iterable[str] | None = None,
                header: str = "") -> Path:
    """Write :func:`params_to_toml` to ``path``; returns it."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(params_to_toml(params, keys, header))
    except OSError as exc:
        raise ConfigError(f"cannot write plant parameters {str(path)!r}: "
                          f"{exc.strerror or exc}") from None
    return path
