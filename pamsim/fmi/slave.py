"""One FMU's life cycle through fmpy's low-level API, for every FMU wrapper of pamsim.

:class:`Slave` opens an FMU (FMI 2 or 3, co-simulation): it checks the file and reads
its model description once (:func:`pamsim.fmi.archive.check_fmu`), extracts it (the
members' checksums verified on the way), instantiates it with a logger that keeps the
FMU's messages, sets typed values, runs the initialisation, binds fast ctypes calls
for the per-step inputs and outputs, steps, resets and frees it. A failing FMI call
raises an error carrying the FMU's own message (:meth:`Slave.call`).
:class:`~pamsim.fmi.controller.FMUController` (pamsim's controller FMUs),
:class:`~pamsim.fmi.foreign.MappedFMUController` (any co-simulation FMU) and
:class:`~pamsim.fmi.plant.FMUPlant` (the rig FMU) are built on it.
"""

from __future__ import annotations

import shutil
import weakref
from ctypes import c_double, c_uint32
from pathlib import Path

from ..errors import ConfigError, PamsimError
from .archive import CheckedFMU, check_fmu, extract, fmu_file

__all__ = ["Slave", "Exchange", "FMUError", "fmi_call", "open_slave", "release"]


class FMUError(PamsimError, RuntimeError):
    """An FMI call of an FMU failed; the message is the FMU's own log."""


def _loaded(make, name: str):
    """fmpy's slave object, its shared library loaded; ConfigError when the binary cannot
    be loaded here (fmpy raises a bare Exception for that)."""
    try:
        return make()
    except OSError as exc:
        raise ConfigError(f"{name}: its binary cannot be loaded here: {exc}") from None
    except AttributeError as exc:  # ctypes: a function the binary does not export
        text = " ".join(str(exc).split())
        symbol = text.rsplit(": ", 1)[-1] if "undefined symbol" in text else text
        raise ConfigError(f"{name}: its binary does not export {symbol}, a function every "
                          f"FMU's binary must have (the FMI standard); it cannot be "
                          f"used") from None
    except Exception as exc:  # noqa: BLE001 - fmpy's "Failed to load shared library"
        if "shared library" not in str(exc):
            raise
        text = " ".join(str(exc).split())
        raise ConfigError(f"{name}: its binary cannot be loaded here: {text}") from None


def _fmi2_callbacks(messages: list[str]):
    from fmpy import calloc, free  # heavy: kept off the import path of pamsim
    from fmpy.fmi2 import (  # heavy: kept off the import path of pamsim
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )

    def logger(env, instance, status, category, message):
        # the message is a printf format without arguments: the FMU writes '%' as '%%'
        messages.append(message.decode("utf-8", "replace").replace("%%", "%"))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


def open_slave(md, unzip_dir, name: str, messages: list[str]):
    """Instantiate a co-simulation FMU (FMI 2 or 3) whose log goes to ``messages``.

    Returns ``(slave, callbacks)``; the callbacks must live as long as the slave.
    """
    ident = md.coSimulation.modelIdentifier
    if md.fmiVersion.startswith("2"):
        from fmpy.fmi2 import FMU2Slave  # heavy: kept off the import path of pamsim

        cb = _fmi2_callbacks(messages)
        # fmpy.logging.addLoggerProxy is not used: it keeps one process-wide pointer to
        # the last Python logger, which would dangle once this instance is gone.
        fmu = _loaded(lambda: FMU2Slave(guid=md.guid, unzipDirectory=unzip_dir,
                                        modelIdentifier=ident, instanceName=ident), name)
        fmu.instantiate(callbacks=cb)
        return fmu, cb
    from fmpy.fmi3 import FMU3Slave  # heavy: kept off the import path of pamsim

    def log_message(env, status, category, message):
        messages.append(message.decode("utf-8", "replace"))

    fmu = _loaded(lambda: FMU3Slave(guid=md.guid, unzipDirectory=unzip_dir,
                                    modelIdentifier=ident, instanceName=ident), name)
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


#: FMI 3's setter and value type of each variable type (FMI 2's are below).
_FMI3_SETTERS = {"Float64": ("setFloat64", float), "Float32": ("setFloat32", float),
                 "Boolean": ("setBoolean", bool), "String": ("setString", str),
                 "Enumeration": ("setInt64", int),
                 **{f"{u}Int{b}": (f"set{u}Int{b}", int) for u in ("", "U")
                    for b in (8, 16, 32, 64)}}
_FMI2_SETTERS = {"Real": ("setReal", float), "Integer": ("setInteger", int),
                 "Enumeration": ("setInteger", int), "Boolean": ("setBoolean", bool),
                 "String": ("setString", str)}


class Slave:
    """An instance of an FMU, from its checks to its release.

    Parameters
    ----------
    fmu_path : path-like
        The ``.fmu`` file (FMI 2 or 3, Co-Simulation).
    identifiers : tuple of str
        Model identifiers this wrapper accepts (any, if empty).
    kind : str, optional
        What the FMU should be, for the error messages ("a pamsim controller FMU").
    required : tuple of str
        Variables the FMU must have.
    foreign : bool
        An FMU of another tool: fmpy's non-fatal remarks are kept in :attr:`remarks`.
    unzip_dir : path-like, optional
        An extracted copy to use (and keep): instances sharing one binary. Default: a
        fresh extraction, deleted by :meth:`close`.
    label : str, optional
        What messages call the FMU (default ``<identifier>.fmu``).

    Attributes
    ----------
    checked : CheckedFMU
        The file, its model description and its remarks.
    md : fmpy.model_description.ModelDescription
        The model description.
    name : str
        The model identifier.
    fmi_version : int
        2 or 3.
    vars : dict
        Variable name -> fmpy's variable.
    enum_items : dict
        Enumeration type name -> {item name: value}.
    remarks : tuple of str
        fmpy's validator's non-fatal remarks (a foreign FMU's).
    unzip_dir : Path
        The folder the FMU is extracted to.
    """

    def __init__(self, fmu_path, identifiers: tuple[str, ...] = (), kind: str | None = None,
                 *, required: tuple[str, ...] = (), foreign: bool = False, unzip_dir=None,
                 label: str | None = None) -> None:
        # an empty, truncated or foreign file, a folder, no binary for this platform:
        # each named before fmpy opens it
        self.path = fmu_file(str(fmu_path))
        self.checked: CheckedFMU = check_fmu(self.path, identifiers, required, kind,
                                             foreign=foreign)
        md = self.md = self.checked.md
        self.name = md.coSimulation.modelIdentifier
        self.label = label or f"{self.name}.fmu"
        self.fmi_version = self.checked.version
        self.remarks = self.checked.remarks
        self.vars = {v.name: v for v in md.modelVariables}
        self.enum_items = {t.name: {item.name: int(item.value) for item in t.items}
                           for t in md.typeDefinitions if getattr(t, "items", None)}
        self.messages: list[str] = []
        if unzip_dir is None:
            self._dir = str(extract(self.path))
            self._finalizer = weakref.finalize(self, shutil.rmtree, self._dir, True)
        else:
            self._dir = str(unzip_dir)
            self._finalizer = lambda: None
        self.unzip_dir = Path(self._dir)
        self.fmu = None
        try:
            self.fmu, self._callbacks = open_slave(md, self._dir, self.label, self.messages)
        except BaseException:
            self._finalizer()
            raise

    def vr(self, name: str) -> int:
        """The value reference of a variable."""
        return self.vars[name].valueReference

    def call(self, what: str, fn, *args, error=None):
        """Run an FMI call, turning a failure into ``error`` with the FMU's message."""
        return fmi_call(self.messages, self.label, what, fn, *args, error=error)

    def setter(self, var):
        """``(set function, value type)`` of a variable, by its type and the FMI version."""
        table = _FMI2_SETTERS if self.fmi_version == 2 else _FMI3_SETTERS
        if var.type not in table:
            raise ConfigError(f"{self.label}: {var.name} is {var.type}, which cannot be set")
        name, kind = table[var.type]
        return getattr(self.fmu, name), kind

    def set_values(self, values: dict, error=None) -> None:
        """Set variables by name, each with the setter of its type."""
        for name, value in values.items():
            var = self.vars[name]
            set_fn, kind = self.setter(var)
            self.call(f"setting {name} = {value!r}", set_fn, [var.valueReference],
                      [kind(value)], error=error)

    def initialize(self, values: dict, error=None, *, set_first: bool = False) -> None:
        """Enter initialisation at t = 0, set ``values`` and leave it (``set_first``: set
        them before entering it, as parameters of another tool's FMU may need)."""
        fmu = self.fmu
        if self.fmi_version == 2:
            self.call("setupExperiment", fmu.setupExperiment, None, 0.0)
        if set_first:
            self.set_values(values, error)
        if self.fmi_version == 2:
            self.call("enterInitializationMode", fmu.enterInitializationMode)
        else:
            self.call("enterInitializationMode", fmu.enterInitializationMode, None, 0.0)
        if not set_first:
            self.set_values(values, error)
        self.call("exitInitializationMode", fmu.exitInitializationMode, error=error)

    def get_int(self, name: str) -> int:
        """An integer variable's value."""
        fmu = self.fmu
        getter = fmu.getInteger if self.fmi_version == 2 else fmu.getInt32
        return int(self.call(f"getting {name}", getter, [self.vr(name)])[0])

    def getter(self, var):
        """The get function of a real variable (FMI 2 Real, FMI 3 Float64 / Float32)."""
        return self.fmu.getReal if self.fmi_version == 2 else getattr(self.fmu,
                                                                      f"get{var.type}")

    def real_exchange(self, inputs, outputs, h: float, input_error=None) -> Exchange:
        """The per-period :class:`Exchange` of real ``inputs`` and ``outputs`` through fast
        ctypes calls with arrays allocated once (fmpy's list-based setReal/getReal cost
        more than a doStep); its step returns the outputs' array."""
        fmu = self.fmu
        n_in, n_out = len(inputs), len(outputs)
        vr_in = (c_uint32 * n_in)(*[self.vr(n) for n in inputs])
        vr_out = (c_uint32 * n_out)(*[self.vr(n) for n in outputs])
        c_in, c_out = (c_double * n_in)(), (c_double * n_out)()
        comp = fmu.component
        if self.fmi_version == 2:
            set_fn, get_fn = fmu.fmi2SetReal, fmu.fmi2GetReal

            def set_inputs(*values):
                c_in[:] = values
                set_fn(comp, vr_in, n_in, c_in)

            def get_outputs():
                get_fn(comp, vr_out, n_out, c_out)
                return c_out
        else:
            set_fn, get_fn = fmu.fmi3SetFloat64, fmu.fmi3GetFloat64

            def set_inputs(*values):
                c_in[:] = values
                set_fn(comp, vr_in, n_in, c_in, n_in)

            def get_outputs():
                get_fn(comp, vr_out, n_out, c_out, n_out)
                return c_out
        return Exchange(self, h, set_inputs, get_outputs, input_error)

    def reset(self) -> None:
        """fmiReset: back to the instantiated state (initialise again after it)."""
        self.call("reset", self.fmu.reset)

    @property
    def closed(self) -> bool:
        """The instance has been freed."""
        return self.fmu is None

    def close(self) -> None:
        """Terminate and free the instance and delete the extracted FMU (idempotent)."""
        fmu, self.fmu = self.fmu, None
        release(fmu, self._finalizer)


class Exchange:
    """One control period with an instance: the inputs set, one ``doStep`` of ``h`` from
    ``t = k h`` (``k`` a step counter, never an accumulated time), the outputs got.

    Parameters
    ----------
    slave : Slave
        The instance.
    h : float
        The communication step [s].
    set_inputs : callable
        ``set_inputs(*values)``.
    get_outputs : callable
        ``get_outputs() -> outputs``.
    input_error : type, optional
        What a refused input raises (default :class:`FMUError`).

    Attributes
    ----------
    k : int
        Steps done since the counter was last set to 0.
    """

    def __init__(self, slave: Slave, h: float, set_inputs, get_outputs,
                 input_error=None) -> None:
        self.slave, self.h, self.k = slave, float(h), 0
        self.set_inputs, self.get_outputs = set_inputs, get_outputs
        self.input_error = input_error
        fmu = slave.fmu
        if slave.fmi_version == 2:
            comp, step_fn = fmu.component, fmu.fmi2DoStep
            self._do_step = lambda t: step_fn(comp, t, self.h, 1) and False
        else:
            do_step = fmu.doStep
            self._do_step = lambda t: do_step(t, self.h)[1]  # terminateSimulation

    def step(self, *inputs):
        """Set ``inputs``, step once, return the outputs."""
        call = self.slave.call
        call("setting the inputs", self.set_inputs, *inputs, error=self.input_error)
        t = self.k * self.h
        if call(f"doStep at t = {t!r} s", self._do_step, t):
            raise FMUError(f"{self.slave.label}: doStep at t = {t!r} s asked to terminate "
                           f"the simulation")
        self.k += 1
        return call("getting the outputs", self.get_outputs)

    def outputs(self):
        """The outputs now (after an initialisation)."""
        return self.slave.call("getting the outputs", self.get_outputs)

