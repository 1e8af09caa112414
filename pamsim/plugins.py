"""Controllers from outside pamsim: ``python:MODULE:NAME``, loaded and checked before a run.

``NAME`` in ``MODULE`` (a dotted module name on ``sys.path``, or a ``.py`` file) is a
class or factory. It is called with the design model as ``model=`` and the gains as
keywords, and must return an object with the protocol the built-in laws follow:

``preview``
    how many samples ahead the reference is given, a whole number >= 0;
``step(y_deg, ref_ahead_deg) -> u_mpa``
    one control period: measured angle [deg] and reference ``preview`` samples ahead
    [deg] in, differential pressure [MPa] out;
``reset()``
    back to the state before the first step.

Optional: ``ts`` (it must then equal the model's), ``last`` (a
:class:`controllers.StepInfo` for the record's e, S and p_hat columns) and
``close()``. A class or factory with a keyword ``period_s`` is told the reference's
period there, as the built-in laws are, unless the gains set it. Every problem in
loading the controller, or in the shape of what it returns, is a one-line
:class:`~pamsim.errors.ConfigError` naming what is missing; during a run, a ``step``
that returns something other than a finite number, or any exception the controller's
own code raises (even ``SystemExit``), is a :class:`ControllerError` naming the
controller and the call.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import math
import os
import sys
from numbers import Integral, Real
from pathlib import Path
from typing import Any

from .errors import ConfigError, PamsimError, shown
from .protocols import Controller
from .signals import is_interruption

__all__ = ["PYTHON_PREFIX", "ControllerError", "CheckedController", "load_python_controller",
           "check_protocol", "parse_assignments", "parse_value", "one_line"]

#: Prefix of a controller given as a Python class or factory.
PYTHON_PREFIX = "python:"


class ControllerError(PamsimError, RuntimeError):
    """A controller from outside pamsim broke the step protocol during a run."""


def one_line(exc: BaseException) -> str:
    """``Kind: its text`` of an exception user code raised, on one line; an exception
    whose ``__str__`` (or ``repr`` of its exit code) raises is said as such."""
    name = getattr(type(exc), "__name__", "an exception")
    try:
        if isinstance(exc, SystemExit):
            return f"SystemExit: sys.exit({shown(exc.code)}) was called"
        text = " ".join(str(exc).split())
    except BaseException as err:  # noqa: BLE001 - the user's __str__ failed
        if is_interruption(err):
            raise
        return (f"{name} (its text could not be read: its __str__ raised "
                f"{type(err).__name__})")
    return f"{name}: {text}" if text else name


def _guarded(name: str, what: str, fn, *args, error=None):
    """``fn(*args)`` of user code; whatever it raises (even SystemExit or its own
    KeyboardInterrupt, not Ctrl-C or a signal) becomes ``error`` (default
    :class:`ControllerError`) naming the controller and the call, so that a fault of
    the user's code is not reported as one of pamsim's."""
    try:
        return fn(*args)
    except BaseException as exc:  # noqa: BLE001 - user code: every exception is its own
        if is_interruption(exc):
            raise
        raise (error or ControllerError)(f"{name}: {what} raised {one_line(exc)}") from None


def parse_value(text: str) -> Any:
    """``"3"`` -> 3, ``"0.5"`` -> 0.5, ``"true"``/``"false"`` -> bool, anything else the
    string itself (a law's ``variant="paper"``)."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def parse_assignments(items, what: str = "--gain", convert: bool = True) -> dict[str, Any]:
    """``["k=0.1", "variant=paper"]`` -> ``{"k": 0.1, "variant": "paper"}``.

    ``convert=False`` keeps the values as strings (an FMU's parameters are converted
    by the type its modelDescription gives them). A repeated key, a missing ``=`` or
    an empty key is a ConfigError naming ``what``.
    """
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, value = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"{what} takes KEY=VALUE, got {item!r}")
        if key in out:
            raise ConfigError(f"{what} {key} is given twice")
        value = value.strip()
        out[key] = parse_value(value) if convert else value
        if isinstance(out[key], int) and abs(out[key]) > sys.float_info.max:
            raise ConfigError(f"{what} {key}={shown(out[key])}: a number beyond the range "
                              f"of a float ({sys.float_info.max:.3g})")
    return out


def _split(spec: str) -> tuple[str, str]:
    body = spec[len(PYTHON_PREFIX):]
    module, sep, name = body.rpartition(":")  # the last colon: a path may hold one
    if not sep or not module or not name.isidentifier():
        raise ConfigError(f"expected {PYTHON_PREFIX}MODULE:NAME (a module or .py file and a "
                          f"class or factory in it), got {spec!r}")
    return module, name


def _import(module: str, spec: str):
    if module.endswith(".py"):
        path = Path(module).expanduser().resolve()
        if not path.is_file():
            raise ConfigError(f"{spec}: no Python file {module!r}")
        name = f"pamsim_user_{path.stem}_{hashlib.sha1(os.fsencode(path)).hexdigest()[:8]}"
        if name in sys.modules:
            return sys.modules[name]
        mod_spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(mod_spec)
        sys.modules[name] = mod
        try:
            mod_spec.loader.exec_module(mod)
        except BaseException as exc:  # noqa: BLE001 - user code: even sys.exit() is its error
            del sys.modules[name]
            if is_interruption(exc):
                raise
            raise ConfigError(f"{spec}: importing {module!r} failed: {one_line(exc)}") from None
        return mod
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and (module == exc.name or module.startswith(exc.name + ".")):
            raise ConfigError(f"{spec}: no module named {module!r} (install it, put it on "
                              f"PYTHONPATH or give a .py file)") from None
        raise ConfigError(f"{spec}: importing {module!r} failed: {one_line(exc)}") from None
    except BaseException as exc:  # noqa: BLE001 - user code: every exception is its own
        if is_interruption(exc):
            raise
        raise ConfigError(f"{spec}: importing {module!r} failed: {one_line(exc)}") from None


def check_protocol(obj, where: str, ts: float) -> int:
    """The controller's ``preview``, or ConfigError naming what it lacks."""
    missing = [a for a in ("preview", "step", "reset")
               if not _guarded(where, f"reading {a}", hasattr, obj, a, error=ConfigError)]
    if missing:
        raise ConfigError(f"{where} returned a {type(obj).__name__} without "
                          f"{', '.join(missing)}; a controller needs preview (int), "
                          f"step(y_deg, ref_ahead_deg) -> u_mpa and reset()")
    for method in ("step", "reset"):
        if not callable(getattr(obj, method)):
            raise ConfigError(f"{where}: {method} of the returned {type(obj).__name__} is "
                              f"not callable")
    try:
        inspect.signature(obj.step).bind(0.0, 0.0)
    except TypeError as exc:
        raise ConfigError(f"{where}: step{inspect.signature(obj.step)} cannot be called as "
                          f"step(y_deg, ref_ahead_deg): {exc}") from None
    except ValueError:
        pass  # no signature to read (a builtin): the first step says
    preview = _guarded(where, "reading preview", getattr, obj, "preview", error=ConfigError)
    if isinstance(preview, bool) or not isinstance(preview, Integral) or preview < 0:
        raise ConfigError(f"{where}: preview must be a whole number of samples >= 0 (int), "
                          f"got {preview!r}")
    own_ts = _guarded(where, "reading ts", getattr, obj, "ts", None, error=ConfigError)
    if own_ts is not None and not (isinstance(own_ts, Real) and not isinstance(own_ts, bool)):
        raise ConfigError(f"{where}: ts must be the sample time in seconds (a number), got "
                          f"{own_ts!r}")
    if own_ts is not None and not math.isclose(float(own_ts), ts, rel_tol=1e-9):
        raise ConfigError(f"{where}: the controller's ts = {own_ts!r} s differs from the "
                          f"design model's ts = {ts!r} s")
    return int(preview)


#: What the record reads of a controller's ``last``.
_LAST_FIELDS = ("e_k", "S_k", "p_hat_k")


class CheckedController(Controller):
    """A controller from outside pamsim behind the loop's protocol, its outputs checked.

    ``ts`` is the design model's; ``last`` is the wrapped controller's when it is a
    :class:`controllers.StepInfo`-like record (else None, and the record's e, S and
    p_hat columns are NaN); ``close()`` is passed on when the controller has one.
    Every other attribute (``u_min``, ``u_max``...) is the wrapped controller's.
    """

    def __init__(self, controller, name: str, ts: float) -> None:
        self.controller = controller
        self.name = name
        self.ts = float(ts)
        self.preview = check_protocol(controller, name, self.ts)
        self._last_kind, self._last_ok = None, False

    def __getattr__(self, name: str):
        if name == "controller":  # not set yet: no recursion while unpickling
            raise AttributeError(name)
        return getattr(self.controller, name)

    @property
    def u_min(self) -> float | None:
        """The wrapped controller's lower limit [MPa], None if it has none."""
        return _guarded(self.name, "reading u_min", getattr, self.controller, "u_min", None)

    @property
    def u_max(self) -> float | None:
        """The wrapped controller's upper limit [MPa], None if it has none."""
        return _guarded(self.name, "reading u_max", getattr, self.controller, "u_max", None)

    @property
    def last(self):
        info = _guarded(self.name, "reading last", getattr, self.controller, "last", None)
        if info is None:
            return None
        kind = type(info)
        if kind is not self._last_kind:  # the shape is checked once per type, not per step
            self._last_ok = all(_guarded(self.name, "reading last", hasattr, info, k)
                                for k in _LAST_FIELDS)
            self._last_kind = kind
        if not self._last_ok:
            return None
        for k in _LAST_FIELDS:  # the record takes numbers: the user's values checked
            value = _guarded(self.name, f"reading last.{k}", getattr, info, k)
            if isinstance(value, bool) or not isinstance(value, Real):
                raise ControllerError(f"{self.name}: its last.{k} holds {shown(value)}; "
                                      f"expected a number (or last = None)")
        return info

    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        try:
            u = self.controller.step(y_deg, ref_ahead_deg)
        except BaseException as exc:  # noqa: BLE001 - the user's code: its fault, named
            if is_interruption(exc):
                raise
            raise ControllerError(f"{self._call(y_deg, ref_ahead_deg)} raised "
                                  f"{one_line(exc)}") from None
        if isinstance(u, bool) or not isinstance(u, Real):
            raise ControllerError(f"{self._call(y_deg, ref_ahead_deg)} returned {shown(u)}; "
                                  f"expected a differential pressure [MPa], a real number")
        try:
            value = float(u)
        except OverflowError:  # an int beyond the range of a float
            value = math.inf
        if not math.isfinite(value):
            raise ControllerError(f"{self._call(y_deg, ref_ahead_deg)} returned {shown(u)}; "
                                  f"expected a finite differential pressure [MPa]")
        return value

    def _call(self, y_deg, ref_ahead_deg) -> str:
        return f"{self.name}: step({float(y_deg)!r}, {float(ref_ahead_deg)!r})"

    def reset(self) -> None:
        _guarded(self.name, "reset()", self.controller.reset)

    def close(self) -> None:
        close = getattr(self.controller, "close", None)
        if callable(close):
            _guarded(self.name, "close()", close)

    def __repr__(self) -> str:
        return f"CheckedController({self.name!r}, preview={self.preview})"


def _takes(factory, keyword: str) -> bool:
    """The callable has a parameter of that name (not only ``**kwargs``)."""
    try:
        return keyword in inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return False  # no signature to read (a builtin)


def load_python_controller(spec: str, model, gains: dict | None = None,
                           period_s: float | None = None) -> CheckedController:
    """``python:MODULE:NAME`` called with ``model=model`` and ``**gains``, checked.

    ``period_s``, the reference's period [s], is passed too when ``NAME`` takes a
    keyword of that name and ``gains`` do not set it.

    Examples
    --------
    >>> from controllers import PAPER_MODEL
    >>> ctl = load_python_controller("python:controllers:DSMC", PAPER_MODEL, {"lam": 0.2})
    >>> ctl.preview, ctl.controller.lam
    (23, 0.2)
    """
    module, name = _split(spec)
    mod = _import(module, spec)
    if not hasattr(mod, name):
        public = sorted(n for n, v in vars(mod).items() if callable(v) and not n.startswith("_"))
        raise ConfigError(f"{spec}: module {module!r} has no {name!r} (its callables: "
                          f"{', '.join(public[:12]) or 'none'})")
    factory = getattr(mod, name)
    if not callable(factory):
        raise ConfigError(f"{spec}: {name} is a {type(factory).__name__}, not a class or "
                          f"factory")
    gains = dict(gains or {})
    if period_s is not None and "period_s" not in gains and _takes(factory, "period_s"):
        gains["period_s"] = period_s
    args = ", ".join(["model=...", *(f"{k}={v!r}" for k, v in gains.items())])
    try:
        inspect.signature(factory).bind(model=model, **gains)
    except TypeError as exc:
        raise ConfigError(f"{spec}: {name}({args}) failed: {one_line(exc)}") from None
    except ValueError:
        pass  # no signature to check (a builtin): the call says
    try:
        obj = factory(model=model, **gains)
    except BaseException as exc:  # noqa: BLE001 - user code: every exception is its own
        if is_interruption(exc):
            raise
        raise ConfigError(f"{spec}: {name}({args}) failed: {one_line(exc)}") from None
    return CheckedController(obj, spec, model.ts)
