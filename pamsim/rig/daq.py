"""The NI-DAQmx adapter: the paper's rig (NI cDAQ-9178) as a :class:`~pamsim.loop.ActuatorIO`.

One analog-input task reads the potentiometer (and, when wired, the two valves'
pressure monitors); one on-demand analog-output task drives the two valve commands.
``nidaqmx`` is imported only when an adapter is opened (the ``rig`` extra), and the
module can be injected, which is how the tests run it against a fake Task.

Pacing (``[loop].pacing``):

``hardware``
    the AI task runs hardware-timed single point (``AcquisitionType.HW_TIMED_SINGLE_POINT``)
    at ``1/ts``; each period ends in the blocking read of the next clocked sample.
    nidaqmx-python 1.7 has no public ``wait_for_next_sample_clock``, so the read is
    the wait. NI documents HWTSP as unsupported on USB X/M Series devices, and the
    cDAQ-9178 is a USB chassis: expect this to fail there and work on PCIe/PXI.
``software``
    both tasks are on demand and :class:`~pamsim.rig.clock.SoftwareClock` paces.
``auto``
    hardware if the driver accepts it, else software (reported in ``pacing``).
"""

from __future__ import annotations

import math
from typing import Any

from ..errors import ConfigError, SafetyStop
from ..protocols import ActuatorIO
from .clock import IntervalMeter, SoftwareClock
from .config import RigConfig
from .safety import ReadFailure

__all__ = ["NIDaqIO", "import_nidaqmx", "DriverMissing", "NO_DRIVER_HINT"]


def import_nidaqmx():
    """The ``nidaqmx`` module, or ConfigError saying how to install it."""
    try:
        import nidaqmx  # the rig extra, heavy: imported on use
        import nidaqmx.constants  # noqa: F401 - imported on use, like nidaqmx
        import nidaqmx.errors  # noqa: F401 - imported on use, like nidaqmx
    except ImportError as exc:
        raise DriverMissing("the rig adapter needs the nidaqmx package: pip install "
                          f"'pamsim[rig]' (and NI-DAQmx itself) ({exc})") from None
    return nidaqmx


class DriverMissing(ConfigError):
    """The nidaqmx package is installed but NI's driver (NI-DAQmx) is not."""


#: What to do when the NI-DAQmx driver itself is missing (the Python package is there).
NO_DRIVER_HINT = ("the NI-DAQmx driver is not installed on this machine (the nidaqmx "
                  "package is, but it needs NI's driver): install NI-DAQmx from ni.com, "
                  "for Linux or Windows")


def _open_problem(nidaqmx, exc: BaseException) -> ConfigError | None:
    """The user's error for an exception met while opening the tasks, or None."""
    errors = getattr(nidaqmx, "errors", None)
    not_found = getattr(errors, "DaqNotFoundError", None)
    if not_found is not None and isinstance(exc, not_found):
        return DriverMissing(NO_DRIVER_HINT)
    base = getattr(errors, "Error", None) or getattr(errors, "DaqError", None)
    if base is not None and isinstance(exc, base):
        return ConfigError(f"NI-DAQmx refused to open the rig's channels: {exc} (check the "
                           f"channel names against NI MAX; `pamsim doctor` lists the "
                           f"devices NI-DAQmx sees)")
    return None


class NIDaqIO(ActuatorIO):
    """The rig behind the loop protocol: ``read() -> angle [deg]``, ``write(p_a, p_p)``.

    Parameters
    ----------
    cfg : RigConfig
        Channels, scaling, ``ts`` and pacing.
    nidaqmx_module : module, optional
        Replaces ``import nidaqmx`` (tests inject a fake here).
    clock : SoftwareClock, optional
        Clock for software pacing (default: one built from ``cfg.loop``).

    The valves are put in the safe state as soon as the output task exists, and
    :meth:`close` vents before releasing the tasks.
    """

    def __init__(self, cfg: RigConfig, *, nidaqmx_module=None,
                 clock: SoftwareClock | None = None) -> None:
        self.cfg = cfg
        self.ts = cfg.loop.ts_s
        self.p0_mpa = cfg.safety.p0_mpa
        self.p_max_mpa = cfg.safety.p_max_mpa
        self.safe = cfg.safety.safe_pressures
        self._nidaqmx = nidaqmx_module if nidaqmx_module is not None else import_nidaqmx()
        self._ai = None
        self._ao = None
        self._closed = False
        self._clock = clock or SoftwareClock(self.ts, cfg.loop.overrun_tolerance_s)
        self._meter = IntervalMeter(self.ts, cfg.loop.overrun_tolerance_s)
        self._sample: list[float] | None = None
        self.last_volts: list[float] = []
        self.last_command_v = (math.nan, math.nan)
        self.pacing = "software"
        self.pacing_note = ""
        #: problems met while closing (the run's report prints them)
        self.close_errors: list[str] = []
        self._ai_names = ["angle"]
        if cfg.valves.anterior_monitor_ai:
            self._ai_names.append("p_a_monitor")
        if cfg.valves.posterior_monitor_ai:
            self._ai_names.append("p_p_monitor")
        try:
            self._open()
        except BaseException as exc:
            self.close()
            problem = _open_problem(self._nidaqmx, exc)
            if problem is not None:
                raise problem from None
            raise

    # -- setup ------------------------------------------------------------------------
    def _open(self) -> None:
        nidaqmx = self._nidaqmx
        cfg = self.cfg
        v = cfg.valves
        self._ao = nidaqmx.Task("pamsim_valves")
        lo, hi = v.command_range_v
        for name, channel in (("p_a_cmd", v.anterior_ao), ("p_p_cmd", v.posterior_ao)):
            self._ao.ao_channels.add_ao_voltage_chan(channel, name_to_assign_to_channel=name,
                                                     min_val=lo, max_val=hi)
        self.write_now(*self.safe)
        mode = cfg.loop.pacing
        if mode in ("hardware", "auto"):
            try:
                self._ai = self._make_ai_task()
                self._ai.timing.cfg_samp_clk_timing(
                    1.0 / self.ts,
                    sample_mode=nidaqmx.constants.AcquisitionType.HW_TIMED_SINGLE_POINT)
                self._ai.start()
                self.pacing = "hardware"
            except nidaqmx.errors.DaqError as exc:
                if mode == "hardware":
                    raise ConfigError(f"hardware-timed single point pacing was requested "
                                      f"([loop].pacing = 'hardware') but NI-DAQmx refused it: "
                                      f"{exc}") from exc
                self.pacing_note = f"hardware-timed single point unavailable: {exc}"
                self._close_task(self._ai)
                self._ai = None
        if self._ai is None:
            self._ai = self._make_ai_task()
            self._ai.start()
            self.pacing = "software"

    def _make_ai_task(self):
        nidaqmx = self._nidaqmx
        terminal = nidaqmx.constants.TerminalConfiguration
        s, v = self.cfg.sensor, self.cfg.valves
        task = nidaqmx.Task("pamsim_sensors")
        task.ai_channels.add_ai_voltage_chan(
            s.channel, name_to_assign_to_channel="angle", terminal_config=terminal[s.terminal],
            min_val=s.range_v[0], max_val=s.range_v[1])
        # the monitor outputs span 1-5 V or 0-10 V: give DAQmx a range that holds either
        for name, channel in (("p_a_monitor", v.anterior_monitor_ai),
                              ("p_p_monitor", v.posterior_monitor_ai)):
            if channel:
                task.ai_channels.add_ai_voltage_chan(
                    channel, name_to_assign_to_channel=name,
                    terminal_config=terminal[v.monitor_terminal],
                    min_val=min(0.0, v.monitor_range_v[0]), max_val=v.monitor_range_v[1])
        return task

    # -- raw I/O ----------------------------------------------------------------------
    def _read_ai(self) -> list[float]:
        data = self._ai.read()
        values = [float(x) for x in data] if isinstance(data, (list, tuple)) else [float(data)]
        if len(values) != len(self._ai_names):
            raise SafetyStop(f"the AI task returned {len(values)} values, expected "
                             f"{len(self._ai_names)} ({', '.join(self._ai_names)})")
        return values

    def read_volts(self) -> float:
        """Potentiometer voltage now [V] (an on-demand read; used by calibration)."""
        values = self._read_ai()
        self.last_volts = values
        return values[0]

    def _write_ao(self, p_a_mpa: float, p_p_mpa: float) -> None:
        v = self.cfg.valves
        lo, hi = v.command_range_v
        volts = [v.volts(p_a_mpa), v.volts(p_p_mpa)]
        if not all(lo <= x <= hi for x in volts):  # pragma: no cover - volts() clips
            raise SafetyStop(f"refusing valve command {volts} V outside [{lo}, {hi}] V")
        self._ao.write(volts)
        self.last_command_v = (volts[0], volts[1])

    # -- protocol ---------------------------------------------------------------------
    def read(self) -> float:
        """Measured joint angle [deg] through the calibration.

        Raises SafetyStop if the potentiometer voltage is outside ``[sensor].valid_v``
        or not finite (a broken wire reads 0 V or the supply).
        """
        if self.pacing == "hardware":
            if self._sample is None:  # first period: wait for the first clocked sample
                self._sample = self._read_ai()
                self._meter.tick()
            values = self._sample
        else:
            if self._clock._t0 is None:
                self._clock.start()
            values = self._read_ai()
        self.last_volts = values
        volts = values[0]
        lo, hi = self.cfg.sensor.valid_v
        if not (math.isfinite(volts) and lo <= volts <= hi):
            raise SafetyStop(f"potentiometer voltage {volts!r} V is outside its valid range "
                             f"[{lo}, {hi}] V (wiring or supply fault?)")
        return self.cfg.calibration.angle(volts)

    def write(self, p_anterior_mpa: float, p_posterior_mpa: float) -> None:
        """Command both valves, then wait for the end of the period."""
        if not (math.isfinite(p_anterior_mpa) and math.isfinite(p_posterior_mpa)):
            self.write_now(*self.safe)
            raise SafetyStop(f"refusing non-finite pressure command "
                             f"({p_anterior_mpa!r}, {p_posterior_mpa!r}) MPa")
        self._write_ao(p_anterior_mpa, p_posterior_mpa)
        if self.pacing == "hardware":
            self._meter.busy_end()
            try:
                self._sample = self._read_ai()  # blocks until the next sample clock
            except (SafetyStop, ReadFailure):
                raise
            except Exception as exc:  # noqa: BLE001 - said as the read it is, not a write
                raise ReadFailure(f"{type(exc).__name__}: {exc}") from exc
            self._meter.tick()
        else:
            self._clock.wait()

    def write_now(self, p_anterior_mpa: float, p_posterior_mpa: float) -> None:
        """Command pressures now, without waiting for the clock (the safety layer's vent)."""
        self._write_ao(p_anterior_mpa, p_posterior_mpa)

    @property
    def last_late_s(self) -> float:
        return (self._meter if self.pacing == "hardware" else self._clock).last_late_s

    @property
    def last_overrun(self) -> bool:
        return (self._meter if self.pacing == "hardware" else self._clock).last_overrun

    @property
    def timing_stats(self):
        return (self._meter if self.pacing == "hardware" else self._clock).stats

    @property
    def extra_names(self) -> list[str]:
        """Names of the signals :meth:`extra` returns."""
        return ["v_pot"] + [n.replace("_monitor", "_meas") for n in self._ai_names[1:]]

    def extra(self) -> dict[str, float]:
        """Potentiometer voltage and, when wired, the valves' measured pressures."""
        out: dict[str, Any] = {}
        if self.last_volts:
            out["v_pot"] = self.last_volts[0]
            v = self.cfg.valves
            for name, value in zip(self._ai_names[1:], self.last_volts[1:], strict=True):
                out[name.replace("_monitor", "_meas")] = v.monitor_mpa(value)
        return out

    def close(self) -> None:
        """Vent to the safe state, then stop and release both tasks (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._ao is not None:
                try:
                    self.write_now(*self.safe)
                except Exception as exc:  # noqa: BLE001 - record; the tasks must still go
                    self.close_errors.append(f"venting on close failed: "
                                             f"{type(exc).__name__}: {exc}")
                finally:
                    self._close_task(self._ao)
        finally:
            self._close_task(self._ai)
            self._ao = self._ai = None

    @staticmethod
    def _close_task(task) -> None:
        if task is None:
            return
        try:
            task.stop()
        except Exception:  # noqa: BLE001 - closing must go on
            pass
        try:
            task.close()
        except Exception:  # noqa: BLE001 - nothing more can be done for this task
            pass
