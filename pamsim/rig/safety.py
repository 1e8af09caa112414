"""The safety layer: limits every command, watches every sample, vents on any fault.

:class:`SafetyLayer` wraps any :class:`~pamsim.loop.ActuatorIO` (the NI adapter on the
rig, the paced simulated plant in a dry run) and is itself one, so
:func:`pamsim.loop.run_loop` drives both the same way. It

- clamps both commanded pressures to ``[0, p_max]`` and limits their rate of change;
- never lets a NaN or infinite command through: it vents and stops instead;
- stops on a non-finite angle, an angle outside its limits, a sensor fault raised by
  the adapter, an I/O error, ``max_consecutive_overruns`` late or missed periods in a
  row, or one period that ends more than ``max_late_s`` late (a stalled DAQ: for that
  long nothing read the angle and the valves held their last command);
- vents to the configured safe state (both muscles at P0, or both empty) at once,
  without waiting for the next period, whenever it stops, and again on ``close()``,
  which :func:`~pamsim.loop.run_loop` calls on every exit (normal end, exception,
  KeyboardInterrupt).

Every stop raises :class:`pamsim.errors.SafetyStop` with a message naming the cause. A
vent is a vent only when its write succeeded: :attr:`SafetyLayer.vented` says whether
the last one did, the ``vented`` flag (128) is set only then, and a failed vent's
error is kept in :attr:`SafetyLayer.vent_errors` and said in the stop's message.
"""

from __future__ import annotations

import math

from ..errors import SafetyStop
from ..protocols import ActuatorIO, Controller, as_actuator, as_controller
from .config import RigConfig

__all__ = ["SafetyLayer", "GuardedController", "FLAG_NAMES", "CLAMPED", "RATE_LIMITED",
           "OVERRUN", "NONFINITE_COMMAND", "SENSOR_FAULT", "ANGLE_LIMIT", "IO_FAULT",
           "VENTED", "describe_flags", "ReadFailure"]

#: Bits of the ``flags`` column of the rig log.
CLAMPED = 1  #: a command was clipped to [0, p_max]
RATE_LIMITED = 2  #: a command was slowed to the rate limit
OVERRUN = 4  #: the period ended later than the overrun tolerance
NONFINITE_COMMAND = 8  #: the controller produced NaN or an infinity
SENSOR_FAULT = 16  #: the angle sensor gave a non-finite or out-of-range value
ANGLE_LIMIT = 32  #: the angle left its limits
IO_FAULT = 64  #: the DAQ raised an error
VENTED = 128  #: the safety layer stopped and its vent write succeeded

FLAG_NAMES = {CLAMPED: "clamped", RATE_LIMITED: "rate_limited", OVERRUN: "overrun",
              NONFINITE_COMMAND: "nonfinite_command", SENSOR_FAULT: "sensor_fault",
              ANGLE_LIMIT: "angle_limit", IO_FAULT: "io_fault", VENTED: "vented"}


class ReadFailure(Exception):
    """The sensor's read failed inside an adapter's ``write`` (with hardware pacing the
    write ends its period in the blocking read of the next clocked sample); the cause is
    the driver's error. The safety layer says it as the read failure it is."""


def describe_flags(flags: int) -> list[str]:
    """Names of the bits set in ``flags``."""
    return [name for bit, name in FLAG_NAMES.items() if int(flags) & bit]


class SafetyLayer(ActuatorIO):
    """An :class:`~pamsim.loop.ActuatorIO` that enforces the rig's limits on another one.

    Parameters
    ----------
    io : ActuatorIO
        What is protected; venting uses its ``write_now`` (an immediate write that does
        not wait for the clock).
    cfg : RigConfig
        Limits (``[safety]``) and overrun policy (``[loop]``).
    """

    def __init__(self, io, cfg: RigConfig) -> None:
        self.io = io = as_actuator(io)
        self.cfg = cfg
        s = cfg.safety
        self.ts = io.ts
        self.p0_mpa = s.p0_mpa
        self.p_max_mpa = s.p_max_mpa
        self.safe = s.safe_pressures
        self.angle_limits = s.angle_limits_deg
        self.max_step_mpa = s.rate_limit_mpa_per_s * io.ts
        self.max_overruns = cfg.loop.max_consecutive_overruns
        self.max_late_s = cfg.loop.max_late_s
        # the rate limiter starts from the state the adapter leaves the valves in
        self.last_command = self.safe
        self.last_y = math.nan
        self.flags = 0
        self.consecutive_overruns = 0
        self.stopped = False
        self.stop_reason = ""
        self.stop_flags = 0
        self.vent_count = 0
        #: whether the last vent's write succeeded (False before any vent)
        self.vented = False
        self.vent_errors: list[str] = []
        #: the wrapped actuator's extra signals as they were when the last command
        #: was written (the state at k, like the row the loop records)
        self.extra_at_write: dict[str, float] = {}
        self._closed = False

    # -- protocol ---------------------------------------------------------------------
    def read(self) -> float:
        if self.stopped:
            raise SafetyStop(f"the safety layer has stopped the run: {self.stop_reason}")
        try:
            y = float(self.io.read())
        except SafetyStop as exc:
            self._stop(SENSOR_FAULT, str(exc), exc)
        except Exception as exc:  # noqa: BLE001 - any I/O failure must vent
            self._stop(IO_FAULT, f"reading the sensor failed: {type(exc).__name__}: {exc}", exc)
        self.last_y = y
        if not math.isfinite(y):
            self._stop(SENSOR_FAULT, f"the measured angle is not finite: {y!r}")
        lo, hi = self.angle_limits
        if not lo <= y <= hi:
            self._stop(ANGLE_LIMIT, f"the measured angle {y:.3f} deg is outside its limits "
                                    f"[{lo}, {hi}] deg")
        return y

    def write(self, p_anterior_mpa: float, p_posterior_mpa: float) -> None:
        if self.stopped:
            raise SafetyStop(f"the safety layer has stopped the run: {self.stop_reason}")
        flags = 0
        requested = (p_anterior_mpa, p_posterior_mpa)
        if not all(isinstance(p, (int, float)) and math.isfinite(p) for p in requested):
            self._stop(NONFINITE_COMMAND, f"commanded pressures are not finite: "
                                          f"{requested!r} MPa")
        out = []
        for p, last in zip(requested, self.last_command, strict=True):
            q = min(max(float(p), 0.0), self.p_max_mpa)
            if q != p:
                flags |= CLAMPED
            r = min(max(q, last - self.max_step_mpa), last + self.max_step_mpa)
            if r != q:
                flags |= RATE_LIMITED
            out.append(r)
        p_a, p_p = out
        self.extra_at_write = self.extra()
        try:
            self.io.write(p_a, p_p)
        except ReadFailure as exc:
            self.last_command = (p_a, p_p)
            self._stop(IO_FAULT, f"reading the sensor failed: {exc}", exc.__cause__)
        except SafetyStop as exc:
            self.last_command = (p_a, p_p)
            self._stop(IO_FAULT, str(exc), exc)
        except Exception as exc:  # noqa: BLE001 - any I/O failure must vent
            self.last_command = (p_a, p_p)
            self._stop(IO_FAULT, f"writing the valves failed: {type(exc).__name__}: {exc}", exc)
        self.last_command = (p_a, p_p)
        self.flags = flags
        self._check_timing()

    def _check_timing(self) -> None:
        """Stop on a period later than ``max_late_s``, or on ``max_overruns`` periods in
        a row that overran or were missed whole (a wait that ends ``late`` after its
        deadline missed ``late // ts`` periods besides its own)."""
        late = float(self.io.last_late_s)
        if self.io.last_overrun:
            self.flags |= OVERRUN
            self.consecutive_overruns += 1 + max(0, int(late // self.ts))
        else:
            self.consecutive_overruns = 0
        held = (f"for {1e3 * late:.0f} ms nothing read the angle and the valves held their "
                f"last command")
        if late > self.max_late_s:
            self._stop(OVERRUN, f"a period ended {1e3 * late:.1f} ms late, more than "
                                f"[loop].max_late_s = {1e3 * self.max_late_s:g} ms ({held})")
        if self.consecutive_overruns >= self.max_overruns:
            self._stop(OVERRUN, f"{self.consecutive_overruns} consecutive periods overran "
                                f"or were missed ([loop].max_consecutive_overruns = "
                                f"{self.max_overruns}; last {1e3 * late:.2f} ms late; ts = "
                                f"{1e3 * self.ts:g} ms)")

    def extra(self) -> dict[str, float]:
        return self.io.extra()

    def close(self) -> None:
        """Vent (always) and close the wrapped actuator (once)."""
        if self._closed:
            return
        self._closed = True
        try:
            self.vent()
        finally:
            self.io.close()

    # -- safety actions ---------------------------------------------------------------
    def vent(self) -> bool:
        """Command the safe state now, bypassing the rate limit; never raises. True when
        the write succeeded (:attr:`vented`); a failure is kept in :attr:`vent_errors`."""
        self.vent_count += 1
        p_a, p_p = self.safe
        try:
            self.io.write_now(p_a, p_p)
        except Exception as exc:  # noqa: BLE001 - report, the close still runs
            self.vent_errors.append(f"{type(exc).__name__}: {exc}")
            self.vented = False
            return False
        self.last_command = (p_a, p_p)
        self.vented = True
        return True

    def stop(self, flag: int, reason: str) -> None:
        """Vent and raise :class:`SafetyStop` (for guards outside the I/O path)."""
        self._stop(flag, reason)

    def _stop(self, flag: int, reason: str, cause: BaseException | None = None):
        vented = self.vent()
        self.stopped = True
        self.stop_reason = reason
        self.stop_flags = flag | (VENTED if vented else 0)
        self.flags = self.stop_flags
        if not vented:
            reason += f" (venting failed too: {self.vent_errors[-1]})"
        raise SafetyStop(reason) from cause


class GuardedController(Controller):
    """A controller whose non-finite outputs stop the run through the safety layer.

    :func:`pamsim.loop.run_loop` would refuse a NaN ``u`` in the eq. 3 split anyway;
    the guard turns it into a vent and a :class:`SafetyStop` that says what happened.
    The protocol's members are the wrapped controller's.
    """

    def __init__(self, controller, safety: SafetyLayer) -> None:
        self._controller = controller = as_controller(controller)
        self._safety = safety
        self.preview, self.ts = controller.preview, controller.ts
        self.name, self.u_min, self.u_max = controller.name, controller.u_min, controller.u_max

    @property
    def last(self):
        return self._controller.last

    def close(self) -> None:
        self._controller.close()

    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        u = self._controller.step(y_deg, ref_ahead_deg)
        try:
            ok = math.isfinite(u)
        except TypeError:
            ok = False
        if not ok:
            self._safety.stop(NONFINITE_COMMAND, f"the controller returned u={u!r} MPa")
        return u

    def reset(self) -> None:
        self._controller.reset()
