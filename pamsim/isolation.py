"""A user's controller in a process of its own: a crash, an exit or a hang ends the run
with one line, and on the rig the safety layer vents first.

A ``python:MODULE:NAME`` law or an ``fmu:PATH`` controller is code pamsim did not
write: a segfault in an FMU's ``doStep``, an ``exit()`` inside it or a step that
never returns would take the whole command with it, silently, with the valves of
the rig at their last command. :class:`IsolatedController` builds the controller
in a forked child process (:class:`pamsim.workers.Child`) and steps it over a pipe,
one round trip per control period (tens of microseconds); the parent waits at most
``step_timeout_s`` for each answer. Whatever goes wrong is a
:class:`~pamsim.plugins.ControllerError` naming the controller, the step and what
happened (the signal, the exit code, the time limit); the loop's ``finally`` closes
the actuator (the rig's safety layer vents) before the command says it. The
built-in laws never pay for this: :func:`controller` builds them in the process.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

from controllers import StepInfo

from .errors import notice
from .laws import is_builtin, make_controller
from .plugins import ControllerError, one_line
from .protocols import Controller, as_controller
from .signals import Terminated
from .workers import Child, portable

__all__ = ["IsolatedController", "controller", "DEFAULT_STEP_TIMEOUT_S", "BUILD_TIMEOUT_S"]

#: How long one step of a user's controller may take in a simulated run before the
#: run is ended [s]: a law's step takes microseconds, an FMU's first doStep may load
#: its libraries; ten seconds is far beyond either and still tells a hang at once.
DEFAULT_STEP_TIMEOUT_S = 10.0
#: How long building the controller may take (an import, a factory, an FMU's
#: instantiation and initialisation) [s], or the step's limit when that is longer.
BUILD_TIMEOUT_S = 60.0


def _attributes(ctl) -> dict[str, Any]:
    """What the parent needs of the controller besides its steps."""
    out = {"preview": int(ctl.preview), "ts": float(ctl.ts), "repr": repr(ctl)[:200]}
    for name in ("u_min", "u_max"):
        value = getattr(ctl, name)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            out[name] = float(value)
    return out


def _note(w) -> tuple[str, type]:
    """A warning the child caught, as the parent can say it: a category of Python's
    own is kept, any other (a user module's) is named in the text of a UserWarning,
    since the parent does not have that module."""
    category = w.category
    try:
        text = str(w.message)
    except BaseException:  # noqa: BLE001 - a user's warning whose __str__ fails
        text = "(its text could not be read)"
    if getattr(category, "__module__", "") == "builtins":
        return text, category
    return f"{getattr(category, '__name__', 'Warning')}: {text}", UserWarning


def _raised(spec: str, what: str, exc: BaseException) -> BaseException:
    """What the child sends back for an exception: pamsim's own errors and Python's as
    they are (when they pickle), anything else, of a class the parent may not have (a
    user module's), as a ControllerError naming the controller and the call."""
    module = getattr(type(exc), "__module__", "") or ""
    if module == "builtins" and isinstance(exc, Exception) or module.split(".")[0] in (
            "pamsim", "controllers", "fmpy"):
        kept = portable(exc)
        if kept is exc:
            return exc
    return ControllerError(f"{spec}: {what} raised {one_line(exc)}")


def _info(ctl):
    last = ctl.last
    if last is None:
        return None
    return float(last.e_k), float(last.S_k), float(last.p_hat_k)


def _serve(conn, spec: str, model, params: Mapping, options: Mapping) -> None:
    """The child: build the controller, then answer steps until told to stop."""
    try:
        with warnings.catch_warnings(record=True) as said:  # said again by the parent
            warnings.simplefilter("always")
            ctl = as_controller(make_controller(spec, model, dict(params), **options))
    except Terminated:
        raise
    except BaseException as exc:  # noqa: BLE001 - the parent raises it
        conn.send(("raised", _raised(spec, "building it", exc)))
        return
    try:
        try:
            ready = ("ready", _attributes(ctl), [_note(w) for w in said])
        except Terminated:
            raise
        except BaseException as exc:  # noqa: BLE001 - its preview, ts or repr raised
            ready = ("raised", _raised(spec, "reading its attributes", exc))
        conn.send(ready)
        while True:
            try:
                msg = conn.recv()
            except EOFError:
                return
            if msg is None or msg[0] == "close":
                return
            what = "step" if msg[0] == "step" else "reset()"
            try:
                if msg[0] == "step":
                    u = ctl.step(msg[1], msg[2])
                    reply = ("ok", u, _info(ctl))
                else:
                    ctl.reset()
                    reply = ("ok", None, None)
            except Terminated:
                raise
            except BaseException as exc:  # noqa: BLE001 - the parent raises it
                reply = ("raised", _raised(spec, what, exc))
            conn.send(reply)
    finally:
        ctl.close()


class IsolatedController(Controller):
    """``make_controller(spec, model, params, **options)``, built and stepped in a child
    process; the loop's controller protocol (``preview``, ``ts``, ``step``, ``reset``,
    ``last``, ``close``, and ``u_min``, ``u_max`` when the controller has them).

    ``step_timeout_s`` is the longest a step (or a reset) may take [s]; building it may
    take :data:`BUILD_TIMEOUT_S`, or ``step_timeout_s`` when that is longer.
    """

    def __init__(self, spec: str, model, params: Mapping | None = None, *,
                 step_timeout_s: float = DEFAULT_STEP_TIMEOUT_S, **options) -> None:
        self.name = spec
        self.step_timeout_s = float(step_timeout_s)
        self.last: StepInfo | None = None
        self._k = 0
        self._child: Child | None = Child(_serve, spec, model, dict(params or {}), options,
                                          name="controller")
        try:
            attrs, notes = self._answer("being built",
                                        max(BUILD_TIMEOUT_S, self.step_timeout_s))
        except BaseException:
            self.close()
            raise
        for text, category in notes:  # the child's warnings (an FMU's remarks), said here
            notice(text, category, stacklevel=2)
        self.preview, self.ts = attrs["preview"], attrs["ts"]
        self._repr = attrs["repr"]
        for name in ("u_min", "u_max"):
            if name in attrs:
                setattr(self, name, attrs[name])

    def _answer(self, what: str, timeout_s: float):
        child = self._child
        if child is None:
            raise ControllerError(f"{self.name}: the controller is closed")
        if not child.conn.poll(timeout_s):
            self._child = None
            child.stop(polite=False)
            raise ControllerError(f"{self.name}: {what} did not return within "
                                  f"{timeout_s:g} s (--step-timeout); its process was "
                                  f"stopped")
        try:
            msg = child.conn.recv()
        except (EOFError, OSError):
            self._child = None
            how = child.how_ended()
            child.stop(polite=False)
            raise ControllerError(f"{self.name}: its process {how} during {what} (a crash "
                                  f"or an exit in the controller's own code)") from None
        except Exception as exc:  # noqa: BLE001 - an answer this process cannot read
            raise ControllerError(f"{self.name}: the answer to {what} could not be read "
                                  f"back ({one_line(exc)})") from None
        if msg[0] == "raised":
            raise msg[1]
        return msg[1:]

    def _ask(self, msg, what: str, timeout_s: float):
        try:
            self._child.conn.send(msg)
        except (OSError, AttributeError):
            pass  # the process is gone: the answer says how
        return self._answer(what, timeout_s)

    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        what = f"step {self._k} (t = {self._k * self.ts:.6g} s)"
        u, info = self._ask(("step", float(y_deg), float(ref_ahead_deg)), what,
                            self.step_timeout_s)
        self._k += 1
        self.last = None if info is None else StepInfo(
            e_k=info[0], S_k=info[1], p_hat_k=info[2], y_pred_k=float("nan"),
            u_raw=float("nan"), u_k=u)
        return u

    def reset(self) -> None:
        self._ask(("reset",), "reset()", self.step_timeout_s)
        self._k = 0
        self.last = None

    def close(self) -> None:
        """End the child (it closes the controller first); idempotent."""
        child, self._child = self._child, None
        if child is not None:
            child.stop()

    def __del__(self) -> None:
        if getattr(self, "_child", None) is not None:
            self.close()

    def __repr__(self) -> str:
        return f"IsolatedController({getattr(self, '_repr', self.name)})"


def controller(spec: str, model, params: Mapping | None = None, *,
               step_timeout_s: float | None = None, **options):
    """:func:`pamsim.laws.make_controller`, with a user's controller (``python:``,
    ``fmu:``) in a child process when ``step_timeout_s`` is given; a built-in law is
    always built here (it needs no isolation and keeps its speed)."""
    if step_timeout_s is None or is_builtin(spec):
        return make_controller(spec, model, dict(params or {}), **options)
    return IsolatedController(spec, model, params, step_timeout_s=step_timeout_s, **options)
