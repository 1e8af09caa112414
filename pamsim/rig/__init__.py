"""The real-rig adapter: NI cDAQ through nidaqmx, pacing, safety and crash-safe logging.

Modules: :mod:`~pamsim.rig.config` (the TOML file), :mod:`~pamsim.rig.daq` (the
NI-DAQmx :class:`~pamsim.loop.ActuatorIO`), :mod:`~pamsim.rig.safety`,
:mod:`~pamsim.rig.clock`, :mod:`~pamsim.rig.logger`, :mod:`~pamsim.rig.runner` (a run
on the rig or its dry-run stand-in) and :mod:`~pamsim.rig.session` (a whole run as one
call, :func:`run_on_rig`; the commands ``pamsim rig run`` and ``pamsim rig calibrate``
are in :mod:`pamsim.cli.rig`). Nothing here imports ``nidaqmx``
until an adapter is opened. docs/rig.md walks from wiring to a first run.
"""

from __future__ import annotations

from .config import RigConfig, load_config
from .logger import CsvLogger, load_log
from .safety import GuardedController, SafetyLayer
from .session import DryRun, RigResult, run_on_rig

__all__ = ["RigConfig", "load_config", "CsvLogger", "load_log", "SafetyLayer",
           "GuardedController", "run_on_rig", "RigResult", "DryRun"]
