"""A controller FMU (DFISMC.fmu / DSMC.fmu) behind the Controller protocol of pamsim.loop."""

from __future__ import annotations

import functools
import math
from numbers import Real
from pathlib import Path
from typing import Self

from controllers import (
    DEFAULT_VARIANT,
    MODEL_PARAMS,
    MeasurementError,
    ParameterError,
    SOPDTModel,
    StepInfo,
)

from ..errors import ConfigError
from ..protocols import Controller
from .description import variable_table
from .slave import FMUError, Slave

__all__ = ["FMUController", "FMUInstance", "FMUError", "fmu_parameters", "controller_values"]

#: Outputs read after every doStep, in the order of :class:`controllers.StepInfo`'s
#: fields u_k, e_k, S_k, p_hat_k, y_pred_k, u_raw.
_OUTPUTS = ("dP", "e", "S", "p_hat", "y_pred", "u_raw")
#: Parameters set from the design model rather than by keyword.
_MODEL_VARIABLES = (*MODEL_PARAMS, "ts")
#: What the FMU takes for a keyword given as None: the variant's default (reach, beta),
#: no disturbance memory (period_s).
_NONE_VALUES = {"reach": -1.0, "beta": -1.0, "period_s": 0.0}


@functools.cache
def fmu_parameters() -> dict[str, tuple[str, tuple[str, ...]]]:
    """Keyword -> (FMU variable name, model identifiers that have it), from the variable
    table: a parameter's C field is named like the Python keyword it stands for."""
    table = variable_table()
    out = {}
    for v in table.VARIABLES:
        if v["causality"] == "parameter" and v["field"] and v["name"] not in _MODEL_VARIABLES:
            out[v["field"]] = (v["name"], tuple(table.MODEL_NAMES[law] for law in v["laws"]))
    return out


def controller_values(law: str, model: SOPDTModel, params: dict) -> dict:
    """The variable values of a controller FMU for ``law`` designed on ``model`` with the
    keyword ``params`` of its Python class (and ``p0_mpa``): FMU name -> value, the
    enumerations as their integers (FMUController and the native loop set these).
    ParameterError for a keyword the law has not."""
    table = variable_table()
    name = table.MODEL_NAMES[law]
    values = {"a1": model.a1, "a2": model.a2, "b1": model.b1, "b2": model.b2, "d": model.d,
              "ts": model.ts}
    known = fmu_parameters()
    enum_of = {v["name"]: v["type"] for v in table.VARIABLES if v["type"] in table.ENUMERATIONS}
    flags = {v["name"] for v in table.VARIABLES if v["type"] == "bool"}
    for key, value in params.items():
        if key not in known:
            raise ParameterError(f"unknown controller parameter {key!r}; expected one of "
                                 f"{sorted(known)}")
        var, laws = known[key]
        if name not in laws:
            raise ParameterError(f"{name}.fmu has no parameter {key!r} "
                                 f"(it belongs to {' and '.join(laws)})")
        if value is None:
            if key in _NONE_VALUES:
                values[var] = _NONE_VALUES[key]  # the FMU's "variant default", "off"
            continue
        if var in flags:
            if not isinstance(value, bool):
                raise ParameterError(f"{key} must be True or False, got {value!r}")
        elif var not in enum_of and (isinstance(value, (bool, str))
                                     or not isinstance(value, Real)):
            raise ParameterError(f"{key} must be a number, got {value!r}")
        if key in ("reach", "beta") and not (0.0 <= float(value) < 1.0):
            # the FMU reads a negative reach or beta as "the variant's default"; the
            # Python laws refuse it, and so does this wrapper
            raise ParameterError(f"{key} must be in [0, 1), got {value!r}")
        if key == "period_s" and not float(value) > 0.0:
            # the FMU reads period 0 as "no memory"; the Python laws take None
            raise ParameterError(f"period_s must be > 0 [s] (None: no memory), got "
                                 f"{value!r}")
        if var in enum_of:
            items = {item: number for item, number, _ in table.ENUMERATIONS[enum_of[var]]}
            if value not in items:
                raise ParameterError(f"{key} must be one of {tuple(items)}, got {value!r}")
            value = items[value]
        values[var] = value
    return values


class FMUInstance(Controller):
    """The life cycle shared by the controller wrappers over a :class:`~.slave.Slave`:
    reset (fmiReset, then initialise again), close, ``with``.

    A subclass sets ``_slave`` and provides ``_initialize``.
    """

    _slave: Slave | None = None

    def reset(self) -> None:
        """Return to the state before the first step (Reset, then initialise again)."""
        self._live().reset()
        self._initialize()

    def _live(self) -> Slave:
        if self._slave is None or self._slave.closed:
            raise FMUError(f"{self.label} is closed")
        return self._slave

    def close(self) -> None:
        """Terminate and free the instance and delete the extracted FMU (idempotent)."""
        if self._slave is not None:
            self._slave.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class FMUController(FMUInstance):
    """Step a controller FMU once per control period through fmpy's low-level API.

    Parameters
    ----------
    fmu_path : path-like
        ``DFISMC.fmu`` or ``DSMC.fmu`` (FMI 2 or 3, built by ``pamsim fmu build``); which
        law it holds is read from its modelDescription.xml.
    model : SOPDTModel
        Design model; sets the FMU's a1, a2, b1, b2, d and ts.
    **params
        The keyword arguments of :class:`controllers.DFISMC` (alpha, k_i, memory_s) or
        :class:`controllers.DSMC` (lam, k_sw), and of both (u_min, u_max, variant,
        reach, beta, predictor, period_s, learn), plus ``p0_mpa`` (P0 of eq. 3 for the
        P_A, P_P outputs).
        Omitted ones keep the FMU's start values, which are the Python defaults.

    Notes
    -----
    :meth:`step` sets the inputs ``y`` and ``r_ahead``, calls one ``doStep`` of ``ts``
    from ``t = n ts`` and returns the output ``dP``: the FMU's output after the step is
    the control computed from the inputs at its start, as :meth:`DFISMC.step` returns it.
    """

    def __init__(self, fmu_path, model: SOPDTModel, **params) -> None:
        if not isinstance(model, SOPDTModel):
            raise ParameterError(f"model must be an SOPDTModel, got {type(model).__name__}")
        self.fmu_path = Path(fmu_path)
        if not self.fmu_path.exists():
            raise ConfigError(f"no FMU at {self.fmu_path}")
        slave = Slave(self.fmu_path, ("DFISMC", "DSMC"),
                      required=("y", "r_ahead", "preview", *_OUTPUTS))
        self._slave = slave
        self.name, self.label = slave.name, slave.label
        self.fmi_version = slave.fmi_version
        self.model = model
        self.ts = model.ts
        try:
            law = next(k for k, v in variable_table().MODEL_NAMES.items() if v == self.name)
            self._settings = controller_values(law, model, params)
            self.variant = params.get("variant", DEFAULT_VARIANT)
            self._io = slave.real_exchange(("y", "r_ahead"), _OUTPUTS, self.ts,
                                           input_error=MeasurementError)
            self._initialize()
        except BaseException:
            self.close()
            raise

    def _initialize(self) -> None:
        slave = self._slave
        slave.initialize(self._settings, error=ParameterError)
        self.preview = slave.get_int("preview")
        self._io.k = 0
        self.last = None

    # -- Controller protocol ----------------------------------------------------------------
    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        """One control period: one ``doStep`` of ``ts``; returns ``u_k`` [MPa].

        Raises
        ------
        MeasurementError
            If an input is not finite (the FMU rejects it and keeps its state).
        """
        y, r = float(y_deg), float(ref_ahead_deg)
        self._live()
        u, e, s, p_hat, y_pred, u_raw = self._io.step(y, r)
        self.last = StepInfo(e_k=e, S_k=s, p_hat_k=p_hat, y_pred_k=y_pred, u_raw=u_raw, u_k=u)
        if not math.isfinite(u):  # pragma: no cover - the FMU refuses to produce one
            raise FMUError(f"{self.label} returned a non-finite dP = {u!r}")
        return u

    def __repr__(self) -> str:
        return (f"FMUController({str(self.fmu_path)!r}, {self.name}, FMI {self.fmi_version}, "
                f"preview={getattr(self, 'preview', None)})")
