"""A fake of the nidaqmx Task API, at the hardware boundary only.

It implements the handful of calls the rig adapter makes, with the real signatures
(tests/test_rig_daq.py compares them), and records every one: channels created and
their ranges, timing, start/stop/close, every write and every read. Analog outputs
reject values outside their channel's range as the driver does, and a closed task
refuses I/O. Voltages on the inputs come from :class:`FakeRig` (a number or a
function of the rig), so tests can script the sensor.

Use ``make_module(rig)`` and pass it as ``nidaqmx_module=``, or put it in
``sys.modules['nidaqmx']``.
"""

from __future__ import annotations

import enum
import sys
import time
import types
from dataclasses import dataclass, field
from typing import Any

try:  # the real enums, when the package is installed (they need no driver)
    from nidaqmx.constants import AcquisitionType, Edge, TerminalConfiguration, VoltageUnits
except ImportError:  # pragma: no cover - minimal stand-ins
    class AcquisitionType(enum.Enum):
        FINITE = 10178
        CONTINUOUS = 10123
        HW_TIMED_SINGLE_POINT = 12522

    class Edge(enum.Enum):
        RISING = 10280
        FALLING = 10171

    class TerminalConfiguration(enum.Enum):
        RSE = 10083
        NRSE = 10078
        DIFF = 10106
        PSEUDO_DIFF = 12529
        DEFAULT = -1

    class VoltageUnits(enum.Enum):
        VOLTS = 10348
        FROM_CUSTOM_SCALE = 10065

NUM_SAMPLES_UNSET = -1
AUTO_START_UNSET = -1


class DaqError(Exception):
    """Stand-in for nidaqmx.errors.DaqError."""

    def __init__(self, message: str, error_code: int = -200000) -> None:
        super().__init__(message)
        self.error_code = error_code


@dataclass
class Channel:
    kind: str  # "ai" or "ao"
    physical_channel: str
    name: str
    min_val: float
    max_val: float
    terminal_config: Any = None


@dataclass
class FakeRig:
    """Shared state of the fake hardware and the record of everything done to it.

    ``pot_volts`` is the potentiometer's voltage (a number, or ``f(rig) -> V``);
    the monitor inputs echo the last output command scaled from 0-10 V to
    ``monitor_range_v``. ``hwtsp_supported=False`` makes hardware-timed single point
    fail at ``cfg_samp_clk_timing`` (as on USB devices); ``hw_pacing`` paces reads
    of a hardware-timed task in real time. Faults are injected by count:
    ``fail_write_after`` (writes fail from that many on: a dead USB link),
    ``fail_read_after``, ``stall_at_read`` with ``stall_s``, ``removed_after`` (every
    call fails, as when the chassis is unplugged).
    """

    pot_volts: Any = 2.5
    monitor_range_v: tuple[float, float] = (1.0, 5.0)
    hwtsp_supported: bool = True
    hw_pacing: bool = True
    fail_write_after: int | None = None
    #: reads from this count on raise DaqError (a read failure)
    fail_read_after: int | None = None
    #: the read with this count blocks ``stall_s`` [s] before it returns (a DAQ stall)
    stall_at_read: int | None = None
    stall_s: float = 0.0
    #: I/O calls (reads and writes) from this count on raise DaqError as a removed
    #: device does (stopping a task too)
    removed_after: int | None = None
    io_calls: int = 0
    events: list[tuple] = field(default_factory=list)
    tasks: list[FakeTask] = field(default_factory=list)
    writes: list[tuple[str, list[float]]] = field(default_factory=list)
    reads: int = 0

    def removed(self) -> bool:
        """Count one I/O call; True once the device is gone."""
        self.io_calls += 1
        return self.removed_after is not None and self.io_calls > self.removed_after

    def ao_writes(self) -> list[list[float]]:
        return [data for _, data in self.writes]

    def last_ao(self) -> list[float]:
        return self.writes[-1][1]

    def channels(self, kind: str) -> list[Channel]:
        return [c for t in self.tasks for c in t._channels if c.kind == kind]

    def volts_of(self, channel: Channel) -> float:
        if channel.name == "angle" or "monitor" not in channel.name:
            v = self.pot_volts
            return float(v(self) if callable(v) else v)
        if not self.writes:
            return self.monitor_range_v[0]
        index = 0 if channel.name.startswith("p_a") else 1
        lo, hi = self.monitor_range_v
        return lo + self.last_ao()[index] / 10.0 * (hi - lo)


class _AIChannels:
    def __init__(self, task: FakeTask) -> None:
        self._task = task

    def add_ai_voltage_chan(self, physical_channel, name_to_assign_to_channel="",
                            terminal_config=TerminalConfiguration.DEFAULT, min_val=-5.0,
                            max_val=5.0, units=VoltageUnits.VOLTS, custom_scale_name=""):
        return self._task._add("ai", physical_channel, name_to_assign_to_channel, min_val,
                               max_val, terminal_config)


class _AOChannels:
    def __init__(self, task: FakeTask) -> None:
        self._task = task

    def add_ao_voltage_chan(self, physical_channel, name_to_assign_to_channel="",
                            min_val=-10.0, max_val=10.0, units=VoltageUnits.VOLTS,
                            custom_scale_name=""):
        return self._task._add("ao", physical_channel, name_to_assign_to_channel, min_val,
                               max_val, None)


class _Timing:
    def __init__(self, task: FakeTask) -> None:
        self._task = task

    def cfg_samp_clk_timing(self, rate, source="", active_edge=Edge.RISING,
                            sample_mode=AcquisitionType.FINITE, samps_per_chan=1000):
        task = self._task
        task._rig.events.append(("cfg_samp_clk_timing", task.name, float(rate), sample_mode))
        if sample_mode == AcquisitionType.HW_TIMED_SINGLE_POINT and not task._rig.hwtsp_supported:
            raise DaqError("Specified property is not supported by the device or is not "
                           "applicable to the task. Property: SampTimingType "
                           "(hardware-timed single point)", -200452)
        task.timing_cfg = {"rate": float(rate), "source": source, "sample_mode": sample_mode,
                           "samps_per_chan": samps_per_chan}


class FakeTask:
    """The subset of ``nidaqmx.Task`` the adapter uses."""

    def __init__(self, new_task_name="", *, grpc_options=None, _rig: FakeRig) -> None:
        self.name = new_task_name
        self._rig = _rig
        self._channels: list[Channel] = []
        self.ai_channels = _AIChannels(self)
        self.ao_channels = _AOChannels(self)
        self.timing = _Timing(self)
        self.timing_cfg: dict[str, Any] | None = None
        self.running = False
        self.closed = False
        self._t_start = 0.0
        self._n_reads = 0
        _rig.tasks.append(self)
        _rig.events.append(("task", new_task_name))

    def _check_open(self) -> None:
        if self.closed:
            raise DaqError(f"task {self.name!r} has been closed", -200088)

    def _add(self, kind, physical_channel, name, min_val, max_val, terminal_config):
        self._check_open()
        ch = Channel(kind, physical_channel, name or physical_channel, float(min_val),
                     float(max_val), terminal_config)
        self._channels.append(ch)
        self._rig.events.append((f"add_{kind}_voltage_chan", self.name, physical_channel,
                                 ch.name, ch.min_val, ch.max_val, terminal_config))
        return ch

    def start(self):
        self._check_open()
        self.running = True
        self._t_start = time.perf_counter()
        self._n_reads = 0
        self._rig.events.append(("start", self.name))

    def stop(self):
        self._check_open()
        if self._rig.removed_after is not None and self._rig.io_calls > self._rig.removed_after:
            raise DaqError("Device identifier is invalid (the device was removed)", -200220)
        self.running = False
        self._rig.events.append(("stop", self.name))

    def close(self):
        if not self.closed:
            self.closed = True
            self._rig.events.append(("close", self.name))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def read(self, number_of_samples_per_channel=NUM_SAMPLES_UNSET, timeout=10.0):
        self._check_open()
        rig = self._rig
        if rig.removed():
            raise DaqError("Device identifier is invalid (the device was removed)", -200220)
        if rig.fail_read_after is not None and rig.reads >= rig.fail_read_after:
            raise DaqError("Onboard device memory overflow: samples were lost", -200361)
        if rig.stall_at_read is not None and rig.reads == rig.stall_at_read:
            time.sleep(rig.stall_s)
        ai = [c for c in self._channels if c.kind == "ai"]
        if not ai:
            raise DaqError(f"task {self.name!r} has no input channels", -200478)
        timing = self.timing_cfg
        if (timing and timing["sample_mode"] == AcquisitionType.HW_TIMED_SINGLE_POINT
                and self._rig.hw_pacing):
            self._n_reads += 1
            deadline = self._t_start + self._n_reads / timing["rate"]
            while time.perf_counter() < deadline:
                time.sleep(max(0.0, min(deadline - time.perf_counter(), 0.001)))
        self._rig.reads += 1
        values = [self._rig.volts_of(c) for c in ai]
        return values[0] if len(values) == 1 else values

    def write(self, data, auto_start=AUTO_START_UNSET, timeout=10.0):
        self._check_open()
        ao = [c for c in self._channels if c.kind == "ao"]
        if not ao:
            raise DaqError(f"task {self.name!r} has no output channels", -200477)
        values = list(data) if isinstance(data, (list, tuple)) else [data]
        if len(values) != len(ao):
            raise DaqError(f"write of {len(values)} values to {len(ao)} channels", -200524)
        rig = self._rig
        if rig.removed():
            raise DaqError("Device identifier is invalid (the device was removed)", -200220)
        if rig.fail_write_after is not None and len(rig.writes) >= rig.fail_write_after:
            raise DaqError("simulated device removal", -50405)
        for value, ch in zip(values, ao, strict=True):
            if not (isinstance(value, (int, float)) and ch.min_val <= value <= ch.max_val):
                raise DaqError(f"value {value!r} outside the range [{ch.min_val}, "
                               f"{ch.max_val}] of {ch.physical_channel}", -200561)
        rig.writes.append((self.name, [float(v) for v in values]))
        return 1


def make_module(rig: FakeRig | None = None) -> types.ModuleType:
    """A module object that stands in for ``nidaqmx`` (with ``constants`` and ``errors``)."""
    rig = rig or FakeRig()
    mod = types.ModuleType("nidaqmx")
    constants = types.ModuleType("nidaqmx.constants")
    constants.AcquisitionType = AcquisitionType
    constants.TerminalConfiguration = TerminalConfiguration
    constants.VoltageUnits = VoltageUnits
    constants.Edge = Edge
    errors = types.ModuleType("nidaqmx.errors")
    errors.DaqError = DaqError
    mod.constants = constants
    mod.errors = errors
    mod.rig = rig

    def task_factory(new_task_name="", *, grpc_options=None):
        return FakeTask(new_task_name, grpc_options=grpc_options, _rig=rig)

    mod.Task = task_factory
    return mod


def install(monkeypatch, rig: FakeRig | None = None) -> FakeRig:
    """Put the fake in ``sys.modules`` as ``nidaqmx`` (and its submodules) for one test."""
    mod = make_module(rig)
    monkeypatch.setitem(sys.modules, "nidaqmx", mod)
    monkeypatch.setitem(sys.modules, "nidaqmx.constants", mod.constants)
    monkeypatch.setitem(sys.modules, "nidaqmx.errors", mod.errors)
    return mod.rig
