"""The closed loop's two protocols, a controller and an actuator, with every optional
member declared once with what it means when an implementation has none.

Every controller and actuator of pamsim derives from :class:`Controller` or
:class:`ActuatorIO` (the built-in laws of ``controllers``, which import numpy only, are
registered as controllers and carry the members themselves), so the loop and the rig
read an optional member directly. An object of the user's own with only the required
members is made whole once, by :func:`as_controller` or :func:`as_actuator`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

from controllers import StepInfo
from controllers._law import Law

from .pressure import P0_MPA, P_MAX_MPA

__all__ = ["Controller", "ActuatorIO", "as_controller", "as_actuator",
           "CONTROLLER_OPTIONAL", "ACTUATOR_OPTIONAL"]


class Controller(ABC):
    """What the loop needs from a controller.

    Required: ``preview`` (samples ahead the reference is given, an int >= 0), ``ts``
    (the sample time [s]), :meth:`step` and :meth:`reset`. The class attributes and
    :meth:`close` below are the optional members with their defaults.

    Attributes
    ----------
    preview : int
        Samples ahead the reference is given.
    ts : float
        Sample time [s].
    last : controllers.StepInfo or None
        The internals of the last step, for the record's e, S and p_hat columns (None:
        those columns are NaN).
    name : str or None
        What messages call the controller (None: its class's name).
    u_min, u_max : float or None
        The output's limits [MPa] (None: it has none, or does not say).
    """

    preview: int
    ts: float
    last: StepInfo | None = None
    name: str | None = None
    u_min: float | None = None
    u_max: float | None = None

    @abstractmethod
    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        """One period: the measured angle and the reference ``preview`` samples ahead
        [deg] in, the differential pressure [MPa] out."""

    @abstractmethod
    def reset(self) -> None:
        """Back to the state before the first step."""

    def close(self) -> None:  # noqa: B027 - optional: a law with nothing to free keeps it
        """Free what the controller holds (an FMU instance, a process); nothing by
        default."""


#: The optional members of :class:`Controller`, filled by :func:`as_controller`.
CONTROLLER_OPTIONAL = ("last", "name", "u_min", "u_max", "close")

Controller.register(Law)  # the built-in laws carry last, name, u_min, u_max and close


class ActuatorIO(ABC):
    """What the loop needs from an actuator, simulated or real.

    Required: ``ts`` (the control period [s]), :meth:`read`, :meth:`write` and
    :meth:`close`. The class attributes and the other methods below are the optional
    members with their defaults.

    Attributes
    ----------
    ts : float
        Control period [s].
    p0_mpa : float
        Nominal pressure of eq. 3 [MPa] (default Table 1's).
    p_max_mpa : float
        The valves' upper pressure [MPa] (default the valve's range).
    extra_names : list of str or None
        The names :meth:`extra` returns, known before the run (None: ask :meth:`extra`).
    write_differential : callable or None
        ``write_differential(u_mpa)`` for an actuator that splits eq. 3 itself (the
        rig FMU); None: the loop splits it and calls :meth:`write`.
    pacing : str
        How the actuator keeps time: ``"none"``, ``"software"`` or ``"hardware"``.
    last_late_s : float
        How late the last period ended [s] (NaN: not measured).
    last_overrun : bool
        The last period overran.
    timing_stats : ClockStats or None
        The run's timing (None: not measured).
    close_errors : sequence of str
        Problems met while closing, for the run's report.
    """

    ts: float
    p0_mpa: float = P0_MPA
    p_max_mpa: float = P_MAX_MPA
    extra_names: list[str] | None = None
    write_differential = None
    pacing: str = "none"
    last_late_s: float = math.nan
    last_overrun: bool = False
    timing_stats: Any = None
    close_errors: tuple[str, ...] | list[str] = ()

    @abstractmethod
    def read(self) -> float:
        """Measured joint angle now [deg]."""

    @abstractmethod
    def write(self, p_anterior_mpa: float, p_posterior_mpa: float) -> None:
        """Command both muscle pressures [MPa] and advance one control period."""

    @abstractmethod
    def close(self) -> None:
        """Leave the actuator in its safe state."""

    def extra(self) -> dict[str, float]:
        """Signals for the record besides the angle (a plant's true state, the DAQ's
        voltages); none by default."""
        return {}

    def write_now(self, p_anterior_mpa: float, p_posterior_mpa: float) -> None:
        """Command both pressures [MPa] at once, without waiting for the clock (the
        safety layer's vent); :meth:`write` by default."""
        self.write(p_anterior_mpa, p_posterior_mpa)


#: The optional members of :class:`ActuatorIO`, filled by :func:`as_actuator`.
ACTUATOR_OPTIONAL = ("p0_mpa", "p_max_mpa", "extra_names", "write_differential", "pacing",
                     "last_late_s", "last_overrun", "timing_stats", "close_errors", "extra",
                     "write_now")


class _Controller(Controller):
    """A controller of the user's own behind :class:`Controller`; its optional members
    are its own where it has them."""

    def __init__(self, obj) -> None:
        self._obj = obj
        self.preview, self.ts = obj.preview, obj.ts
        self._has_last = hasattr(obj, "last")
        for member in CONTROLLER_OPTIONAL[1:]:
            if hasattr(obj, member):
                setattr(self, member, getattr(obj, member))

    @property
    def last(self) -> StepInfo | None:
        return self._obj.last if self._has_last else None

    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        return self._obj.step(y_deg, ref_ahead_deg)

    def reset(self) -> None:
        self._obj.reset()


class _Actuator(ActuatorIO):
    """An actuator of the user's own behind :class:`ActuatorIO`."""

    def __init__(self, obj) -> None:
        self._obj = obj
        self.ts = obj.ts
        self.read, self.write, self.close = obj.read, obj.write, obj.close
        for member in ACTUATOR_OPTIONAL:
            if member not in ("last_late_s", "last_overrun") and hasattr(obj, member):
                setattr(self, member, getattr(obj, member))

    @property
    def last_late_s(self) -> float:
        return getattr(self._obj, "last_late_s", math.nan)

    @property
    def last_overrun(self) -> bool:
        return getattr(self._obj, "last_overrun", False)

    def read(self) -> float:  # replaced by the object's own in __init__
        raise NotImplementedError

    def write(self, p_anterior_mpa: float, p_posterior_mpa: float) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError


def as_controller(obj) -> Controller:
    """``obj`` as a :class:`Controller`: itself when it is one, else a wrapper that gives
    it the optional members it lacks (``obj`` needs ``preview``, ``ts``, ``step`` and
    ``reset``)."""
    return obj if isinstance(obj, Controller) else _Controller(obj)


def as_actuator(obj) -> ActuatorIO:
    """As :func:`as_controller`, for an actuator (``ts``, ``read``, ``write``, ``close``)."""
    return obj if isinstance(obj, ActuatorIO) else _Actuator(obj)
