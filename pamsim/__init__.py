"""pamsim: a testbed for actuators driven by pneumatic artificial muscles.

The public API, one call per job (the command line sits on top of it)::

    pamsim.track(scenario, controller=..., load_kg=...)   # one run -> TrackResult
    pamsim.reproduce(out_dir)                              # the paper end to end
    pamsim.validate()                                      # the plant against Tables 4/5
    pamsim.identify(plant="mujoco")                        # Section 2.2 -> Table 2
    pamsim.identify_data(path)                             # the same from a record
    pamsim.build_fmu(out_dir, controller, fmi_version)     # a controller FMU
    pamsim.build_rig_fmu(out_dir, fmi_version)             # the rig as an FMU
    pamsim.build_native()                                  # the native closed loop
    pamsim.run_study(spec_path, out_dir)                   # a sweep
    pamsim.read_sweep(spec_path, out_dir)                  # what a sweep's folder holds
    pamsim.fit_plant_data(paths, out_toml)                 # the plant fitted to records
    pamsim.fit_plant(out_toml)                             # ... to the paper's evidence
    pamsim.check_plant(params)                             # ... checked against it
    pamsim.run_on_rig(config, scenario, dry_run=DryRun())  # a run on the rig (or dry)

and the parts they are made of: :class:`Plant`, :class:`PlantParams`,
:class:`LinearPlant`, :class:`FMUPlant`, :func:`run_loop`, :func:`make_controller` (a
built-in law, ``python:MODULE:NAME`` or ``fmu:PATH``, with an :class:`FMUMap` for a
foreign FMU). Everything is imported on first use, so ``import pamsim`` stays light.
"""

from __future__ import annotations

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("pamsim")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0"

#: Public name -> the module that defines it.
_API = {
    "track": "pamsim.studies.track",
    "TrackSpec": "pamsim.studies.track",
    "TrackResult": "pamsim.studies.track",
    "reproduce": "pamsim.studies.reproduce",
    "validate": "pamsim.studies.validate",
    "identify": "pamsim.identification.runner",
    "identify_data": "pamsim.identification.runner",
    "IdentificationReport": "pamsim.identification.runner",
    "build_fmu": "pamsim.fmi.build",
    "build_rig_fmu": "pamsim.fmi.rig_build",
    "build_native": "pamsim.fmi.native",
    "FMUPlant": "pamsim.fmi.plant",
    "run_study": "pamsim.sweeps.executors",
    "read_sweep": "pamsim.sweeps.executors",
    "fit_plant_data": "pamsim.calibration.data_fit",
    "fit_plant": "pamsim.calibration.paper_fit",
    "check_plant": "pamsim.calibration.paper_fit",
    "run_on_rig": "pamsim.rig.session",
    "RigResult": "pamsim.rig.session",
    "DryRun": "pamsim.rig.session",
    "load_spec": "pamsim.sweeps.spec",
    "Plant": "pamsim.plant.mujoco_plant",
    "PlantParams": "pamsim.plant.params",
    "LinearPlant": "pamsim.plant.linear",
    "run_loop": "pamsim.loop",
    "SimIO": "pamsim.loop",
    "RunRecord": "pamsim.loop",
    "make_controller": "pamsim.laws",
    "FMUMap": "pamsim.fmi.foreign",
}

__all__ = [*_API, "__version__"]


def __getattr__(name: str):
    if name in _API:
        return getattr(import_module(_API[name]), name)
    raise AttributeError(f"module 'pamsim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
