"""A controller FMU (DFISMC.fmu / DSMC.fmu) behind the Controller protocol of pamsim.loop."""

from __future__ import annotations

import functools
import math
import shutil
import weakref
from ctypes import c_double, c_uint32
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

from ..errors import ConfigError, PamsimError
from ..protocols import Controller
from .archive import read_description
from .description import variable_table

__all__ = ["FMUController", "FMUInstance", "FMUError", "fmu_parameters", "controller_values",
           "open_slave", "release", "fmi_call"]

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


class FMUError(PamsimError, RuntimeError):
    """An FMI call of an FMU failed; the message is the FMU's own log."""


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


def _loaded(make, name: str):
    """fmpy's slave object, its shared library loaded; ConfigError when the binary cannot
    be loaded here (fmpy raises a bare Exception for that)."""
    try:
        return make()
    except OSError as exc:
        raise ConfigError(f"{name}: its binary cannot be loaded here: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - fmpy's "Failed to load shared library"
        if "shared library" not in str(exc):
            raise
        text = " ".join(str(exc).split())
        raise ConfigError(f"{name}: its binary cannot be loaded here: {text}") from None


def open_slave(md, unzip_dir, name: str, messages: list[str]):
    """Instantiate a co-simulation FMU (FMI 2 or 3) whose log goes to ``messages``.

    Returns ``(slave, callbacks)``; the callbacks must live as long as the slave.
    """
    if md.fmiVersion.startswith("2"):
        from fmpy import calloc, free  # heavy: kept off the import path of pamsim
        from fmpy.fmi2 import (  # heavy: kept off the import path of pamsim
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        def logger(env, instance, status, category, message):
            # the message is a printf format without arguments: the FMU writes '%' as '%%'
            text = message.decode("utf-8", "replace").replace("%%", "%")
            messages.append(text)

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # fmpy.logging.addLoggerProxy is not used: it keeps one process-wide pointer to
        # the last Python logger, which would dangle once this controller is gone.
        fmu = _loaded(lambda: FMU2Slave(guid=md.guid, unzipDirectory=unzip_dir,
                                        modelIdentifier=name, instanceName=name), name)
        fmu.instantiate(callbacks=cb)
        return fmu, cb
    from fmpy.fmi3 import FMU3Slave  # heavy: kept off the import path of pamsim

    def log_message(env, status, category, message):
        messages.append(message.decode("utf-8", "replace"))

    fmu = _loaded(lambda: FMU3Slave(guid=md.guid, unzipDirectory=unzip_dir,
                                    modelIdentifier=name, instanceName=name), name)
    fmu.instantiate(logMessage=log_message)
    return fmu, log_message


def release(fmu, finalizer) -> None:
    """Terminate and free an FMU instance (``None``: nothing to free), then delete its
    extracted folder (``finalizer``). Terminate may refuse before initialisation; the
    instance is freed anyway."""
    if fmu is not None:
        try:
            fmu.terminate()
        except Exception:  # noqa: BLE001 - a refusal to terminate must not keep it alive
            pass
        fmu.freeInstance()
    finalizer()


def fmi_call(messages: list[str], label: str, what: str, fn, *args, error=None):
    """Run an FMI call; a failure raises ``error`` (default FMUError) with the FMU's log."""
    from fmpy.fmi1 import FMICallException  # heavy: kept off the import path of pamsim

    del messages[:]
    try:
        return fn(*args)
    except FMICallException as exc:
        text = "; ".join(messages) or str(exc)
        raise (error or FMUError)(f"{label}: {what}: {text}") from exc


class FMUInstance(Controller):
    """The life cycle shared by the controller wrappers: reset, close, ``with``.

    A subclass sets ``_fmu`` (fmpy's slave, None once closed), ``_finalizer`` (deletes
    the extracted FMU) and provides ``_call`` and ``_initialize``.
    """

    _fmu = None

    def reset(self) -> None:
        """Return to the state before the first step (Reset, then initialise again)."""
        self._call("reset", self._fmu.reset)
        self._initialize()

    def close(self) -> None:
        """Terminate and free the instance and delete the extracted FMU (idempotent)."""
        fmu, self._fmu = self._fmu, None
        release(fmu, self._finalizer)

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
        import fmpy  # heavy: kept off the import path of pamsim

        if not isinstance(model, SOPDTModel):
            raise ParameterError(f"model must be an SOPDTModel, got {type(model).__name__}")
        self.fmu_path = Path(fmu_path)
        if not self.fmu_path.exists():
            raise ConfigError(f"no FMU at {self.fmu_path}")
        md = read_description(self.fmu_path, ("DFISMC", "DSMC"),
                              ("y", "r_ahead", "preview", *_OUTPUTS))
        if md.coSimulation is None:
            raise ConfigError(f"{self.fmu_path} has no Co-Simulation interface")
        self.name = md.coSimulation.modelIdentifier
        if self.name not in ("DFISMC", "DSMC"):
            raise ConfigError(f"{self.fmu_path} is not a pamsim controller FMU "
                              f"(model identifier {self.name!r}, expected DFISMC or DSMC)")
        self.fmi_version = int(md.fmiVersion[0])
        self.model = model
        self.ts = model.ts
        self._vars = {v.name: v for v in md.modelVariables}
        self._enum_items = {t.name: {item.name: int(item.value) for item in t.items}
                            for t in md.typeDefinitions if getattr(t, "items", None)}
        self._settings = self._parameter_values(model, params)
        self.variant = params.get("variant", DEFAULT_VARIANT)
        self._messages: list[str] = []
        self._dir = fmpy.extract(str(self.fmu_path))
        self._finalizer = weakref.finalize(self, shutil.rmtree, self._dir, True)
        self._fmu = None
        try:
            self._open(md)
        except OSError as exc:  # a binary the loader refuses (another architecture...)
            self.close()
            raise ConfigError(f"{self.fmu_path}: its binary cannot be loaded here: "
                              f"{exc}") from None
        self._bind_io()
        self.last: StepInfo | None = None
        self._n = 0
        try:
            self._initialize()
        except Exception:
            self.close()
            raise

    # -- set-up ---------------------------------------------------------------------------
    def _parameter_values(self, model: SOPDTModel, params: dict) -> dict:
        law = next(k for k, v in variable_table().MODEL_NAMES.items() if v == self.name)
        return controller_values(law, model, params)

    def _open(self, md) -> None:
        self._fmu, self._callbacks = open_slave(md, self._dir, self.name, self._messages)
        vr = {name: v.valueReference for name, v in self._vars.items()}
        self._vr_in = [vr["y"], vr["r_ahead"]]
        self._vr_out = [vr[n] for n in _OUTPUTS]
        self._vr_preview = [vr["preview"]]

    def _call(self, what: str, fn, *args, error=None):
        """Run an FMI call, turning a failure into ``error`` with the FMU's message."""
        return fmi_call(self._messages, f"{self.name}.fmu", what, fn, *args, error=error)

    def _set_parameters(self) -> None:
        fmu = self._fmu
        for name, value in self._settings.items():
            var = self._vars[name]
            ref = [var.valueReference]
            if var.type in ("Real", "Float64"):
                setter = fmu.setReal if self.fmi_version == 2 else fmu.setFloat64
                self._call(f"setting {name}", setter, ref, [float(value)], error=ParameterError)
            elif var.type == "Boolean":
                self._call(f"setting {name}", fmu.setBoolean, ref, [bool(value)],
                           error=ParameterError)
            elif var.type == "Enumeration":
                setter = fmu.setInteger if self.fmi_version == 2 else fmu.setInt64
                self._call(f"setting {name}", setter, ref, [int(value)], error=ParameterError)
            else:
                setter = fmu.setInteger if self.fmi_version == 2 else fmu.setInt32
                self._call(f"setting {name}", setter, ref, [int(value)], error=ParameterError)

    def _initialize(self) -> None:
        fmu = self._fmu
        if self.fmi_version == 2:
            self._call("setupExperiment", fmu.setupExperiment, None, 0.0)
            self._call("enterInitializationMode", fmu.enterInitializationMode)
            self._set_parameters()
            self._call("exitInitializationMode", fmu.exitInitializationMode, error=ParameterError)
            self.preview = int(fmu.getInteger(self._vr_preview)[0])
        else:
            self._call("enterInitializationMode", fmu.enterInitializationMode, None, 0.0)
            self._set_parameters()
            self._call("exitInitializationMode", fmu.exitInitializationMode, error=ParameterError)
            self.preview = int(fmu.getInt32(self._vr_preview)[0])
        self._n = 0
        self.last = None

    def _bind_io(self) -> None:
        # The per-step calls go straight to fmpy's checked ctypes functions with arrays
        # allocated once: fmpy's list-based setReal/getReal cost more than the doStep.
        fmu = self._fmu
        n_in, n_out = len(self._vr_in), len(self._vr_out)
        self._c_vr_in = (c_uint32 * n_in)(*self._vr_in)
        self._c_in = (c_double * n_in)()
        self._c_vr_out = (c_uint32 * n_out)(*self._vr_out)
        self._c_out = (c_double * n_out)()
        comp = fmu.component
        if self.fmi_version == 2:
            set_fn, get_fn = fmu.fmi2SetReal, fmu.fmi2GetReal
            self._set_in = lambda: set_fn(comp, self._c_vr_in, n_in, self._c_in)
            self._get_out = lambda: get_fn(comp, self._c_vr_out, n_out, self._c_out)
            step_fn = fmu.fmi2DoStep
            self._do_step = lambda t: step_fn(comp, t, self.ts, 1)
        else:
            set_fn, get_fn = fmu.fmi3SetFloat64, fmu.fmi3GetFloat64
            self._set_in = lambda: set_fn(comp, self._c_vr_in, n_in, self._c_in, n_in)
            self._get_out = lambda: get_fn(comp, self._c_vr_out, n_out, self._c_out, n_out)
            self._do_step = fmu.doStep

    # -- Controller protocol ----------------------------------------------------------------
    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        """One control period: one ``doStep`` of ``ts``; returns ``u_k`` [MPa].

        Raises
        ------
        MeasurementError
            If an input is not finite (the FMU rejects it and keeps its state).
        """
        y, r = float(y_deg), float(ref_ahead_deg)
        if self._fmu is None:
            raise FMUError(f"{self.name}.fmu is closed")
        self._c_in[0] = y
        self._c_in[1] = r
        self._call("setting the inputs", self._set_in, error=MeasurementError)
        t = self._n * self.ts
        if self.fmi_version == 2:
            self._call(f"doStep at t = {t!r} s", self._do_step, t)
        else:
            self._call(f"doStep at t = {t!r} s", self._do_step, t, self.ts)
        self._n += 1
        self._call("getting the outputs", self._get_out)
        u, e, s, p_hat, y_pred, u_raw = self._c_out
        self.last = StepInfo(e_k=e, S_k=s, p_hat_k=p_hat, y_pred_k=y_pred, u_raw=u_raw, u_k=u)
        if not math.isfinite(u):  # pragma: no cover - the FMU refuses to produce one
            raise FMUError(f"{self.name}.fmu returned a non-finite dP = {u!r}")
        return u

    def __repr__(self) -> str:
        return (f"FMUController({str(self.fmu_path)!r}, {self.name}, FMI {self.fmi_version}, "
                f"preview={getattr(self, 'preview', None)})")

