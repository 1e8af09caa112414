"""One tracking run of the paper's experiments (Section 4): a scenario, a load, a controller.

The controllers are designed on the SOPDT model identified from the multisine of
eq. 5 on the unloaded plant, as the paper designs on its multisine model, and run
unchanged with the 2.5 kg load.

Recording: the loop starts at rest at 0 deg with the reference's own start, and
``cycles`` (default 10) cycles are recorded and measured from the start, as the
paper recorded "ten cycles from the start time of the experiment" (Section 4.1).
``warmup_cycles`` (default 0) cycles can be run first and left out of the metrics
(the start-up transient, where nothing moves for the first 110 ms of dead time);
scores with a warm-up are not the paper's protocol.

The plant is the MuJoCo rig (``plant="mujoco"``), the paper's model (``"linear"``) or
the rig as an FMU (``"fmu:PATH"`` to PAMRig.fmu, with fmpy as the master; a controller
FMU makes it a co-simulation of two FMUs). ``engine="auto"`` runs a built-in law on the
MuJoCo rig through the native closed loop (pamsim.fmi.native, built on first use when
a C compiler is there), else through the Python loop; ``"python"`` (the default)
always takes the Python loop.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

from controllers import PAPER_MODEL, PAPER_TS, SOPDTModel

from .. import paper_data
from ..checks import check_run_length
from ..errors import ConfigError
from ..fmi.archive import check_archive, fmu_file
from ..fmi.foreign import FMUMap
from ..fmi.native import (
    ENV_NATIVE,
    native_disabled,
    native_library,
    run_native,
    say_fallback,
    supports,
    unsupported,
)
from ..fmi.plant import FMU_PLANT_PREFIX, FMUPlant, FMUPlantIO
from ..identification.runner import run_experiment
from ..identification.signals import CHOSEN_EXPERIMENT, paper_experiments
from ..isolation import controller as build_controller
from ..laws import check_controller_name
from ..loop import (
    NonFiniteOutput,
    RunRecord,
    SimIO,
    attach_partial,
    partial_record,
    run_loop,
)
from ..metrics import of_record
from ..plant.capacity import check_load
from ..plant.factory import DEFAULT_SEED, PLANT_KINDS, PlantFactory, make_plant
from ..protocols import as_controller
from ..trajectories import DEFAULT_CYCLES, scenario

__all__ = ["TrackSpec", "TrackResult", "track", "track_document", "design_model", "reused_plant",
           "TRACK_KEYS", "LOADS_KG", "DEFAULT_WARMUP_CYCLES", "ENGINES", "track_controller"]

#: Loads of the two experiment sets [kg] (Section 4.1: no load and m = 2.5 kg).
LOADS_KG = (0.0, paper_data.LOAD_KG)
#: Keys of the ``pamsim track --json`` document (a contract).
TRACK_KEYS = ("scenario", "controller", "load_kg", "cycles", "mte_deg", "rmste_deg",
              "chatter_mpa_s", "u_max_mpa", "sim_s", "wall_s")
#: Cycles run before the recording starts, left out of the metrics: none, as the paper
#: scored ten cycles from the start (Section 4.1).
DEFAULT_WARMUP_CYCLES = 0
#: How a run is stepped: the Python loop, the native loop, or native when it can.
ENGINES = ("python", "native", "auto")


@lru_cache(maxsize=8)
def design_model(kind: str = "mujoco", params=None) -> SOPDTModel:
    """The design model: SOPDT fitted to the multisine of eq. 5 on the unloaded plant
    (the paper's own Table 2 model for the linear plant)."""
    if kind == "linear":
        return PAPER_MODEL  # the linear plant is this model
    exp = next(e for e in paper_experiments() if e.name == CHOSEN_EXPERIMENT)
    return run_experiment(PlantFactory(kind, 0.0, params), exp).fit.model


@dataclass(frozen=True)
class TrackSpec:
    """Everything that defines one tracking run (picklable, for worker processes).

    Parameters
    ----------
    scenario : str
        A scenario id of :data:`pamsim.trajectories.SCENARIOS`.
    controller : str
        A built-in law, ``python:MODULE:NAME`` or ``fmu:PATH``
        (:func:`pamsim.laws.make_controller`).
    load_kg : float
        Mass at the load site [kg] (Section 4.1: 0 or 2.5 kg).
    cycles : int
        Reference cycles recorded and scored, from the start (Section 4.1: 10).
    warmup_cycles : int
        Cycles run before the recorded ones and left out of the metrics (default 0,
        the paper's protocol).
    plant : str
        ``"mujoco"``, ``"linear"`` (the paper's model) or ``"fmu:PATH"`` to PAMRig.fmu.
    params : PlantParams, optional
        The MuJoCo plant's parameters (default: the documented plant).
    seed : int, optional
        Seed of the sensor noise.
    gains : dict
        The law's keyword parameters (:func:`pamsim.laws.gains` gives the named sets),
        or a mapped FMU's parameters.
    gains_name : str
        The name of ``gains`` in reports.
    model : SOPDTModel, optional
        The design model (default :func:`design_model` of the plant).
    p0_mpa : float, optional
        The plant's nominal pressure [MPa] (default its own).
    fmu_map : FMUMap, optional
        A foreign FMU's variables (``--fmu-map``).
    sensor_noise : bool
        The potentiometer's noise on or off.
    engine : {"python", "native", "auto"}
        The Python loop (the reference, the default), the native loop (built on first
        use; an error if it cannot be built or cannot run this spec), or native when it
        can (what reproduce and sweep use).
    step_timeout_s : float, optional
        Run a ``python:`` or ``fmu:`` controller in a process of its own whose crash,
        exit or step longer than this [s] ends the run with an error naming it
        (:mod:`pamsim.isolation`; ``pamsim track`` does).
    """

    scenario: str
    controller: str = "dfismc"
    load_kg: float = 0.0
    cycles: int = DEFAULT_CYCLES
    warmup_cycles: int = DEFAULT_WARMUP_CYCLES
    plant: str = "mujoco"
    params: Any = None
    seed: int | None = DEFAULT_SEED
    gains: dict[str, float] = field(default_factory=dict)
    gains_name: str = "table3"
    model: SOPDTModel | None = None
    p0_mpa: float | None = None
    fmu_map: FMUMap | None = None
    sensor_noise: bool = True
    engine: str = "python"
    step_timeout_s: float | None = None

    def check(self) -> None:
        """ConfigError naming the first field that cannot be run."""
        scenario(self.scenario)
        check_controller_name(self.controller)
        if self.plant.startswith(FMU_PLANT_PREFIX):
            check_archive(fmu_file(self.plant[len(FMU_PLANT_PREFIX):]))
        elif self.plant not in PLANT_KINDS:
            raise ConfigError(f"unknown plant {self.plant!r}; expected "
                              f"{', '.join(PLANT_KINDS)} or {FMU_PLANT_PREFIX}PATH")
        if self.engine not in ENGINES:
            raise ConfigError(f"engine must be one of {ENGINES}, got {self.engine!r}")
        if not (isinstance(self.cycles, int) and self.cycles >= 1):
            raise ConfigError(f"cycles must be a whole number >= 1, got {self.cycles!r}")
        if not (isinstance(self.warmup_cycles, int) and self.warmup_cycles >= 0):
            raise ConfigError(f"warmup_cycles must be >= 0, got {self.warmup_cycles!r}")
        if not (math.isfinite(self.load_kg) and self.load_kg >= 0):
            raise ConfigError(f"load must be >= 0 kg, got {self.load_kg!r}")
        if self.plant == "mujoco" or self.plant.startswith(FMU_PLANT_PREFIX):
            check_load(self.load_kg, self.params)  # the rig FMU is the same plant
        n = scenario(self.scenario).steps(PAPER_TS, self.cycles + self.warmup_cycles)
        check_run_length(n, PAPER_TS, f"{self.cycles} cycle(s) and {self.warmup_cycles} "
                                      f"warm-up cycle(s) of {self.scenario}")


@dataclass(frozen=True, eq=False)
class TrackResult:
    """What :func:`track` returns: the ``--json`` document, every control period, the plant.

    Parameters
    ----------
    document : dict
        The ``pamsim track --json`` document (keys :data:`TRACK_KEYS`).
    record : RunRecord
        Every control period of the run.
    plant : object
        The plant the run was made on (closed), for a recording's 3D scene.
    """

    document: dict[str, Any]
    record: RunRecord
    plant: Any

    @property
    def rmste_deg(self) -> float:
        """The run's RMSTE [deg] (Section 4.1)."""
        return float(self.document["rmste_deg"])


def track(spec: TrackSpec | str, *, on_step=None, plants: dict | None = None,
          **fields) -> TrackResult:
    """Run one scenario.

    Parameters
    ----------
    spec : TrackSpec or str
        The run, or a scenario id with the other :class:`TrackSpec` fields as keywords.
    on_step : callable, optional
        ``on_step(k, row)`` after every control period (see :func:`pamsim.loop.run_loop`).
    plants : dict, optional
        A cache of MuJoCo plants to reuse (:func:`reused_plant`): a worker that runs many
        points keeps one, so that a run on the plant of an earlier one does not build
        it again. The result's ``plant`` is then that shared plant, valid until the
        next run.
    **fields
        :class:`TrackSpec` fields (over ``spec``'s when it is one); an unknown one is a
        TypeError naming it.

    Returns
    -------
    TrackResult
        The ``--json`` document, the record and the plant.

    Examples
    --------
    >>> from pamsim import track
    >>> result = track("sine-0.5hz", plant="linear", cycles=1)
    >>> sorted(result.document) == sorted(TRACK_KEYS)
    True
    """
    if isinstance(spec, str):
        spec = TrackSpec(spec, **fields)
    elif fields:
        spec = replace(spec, **fields)
    spec.check()
    # first: an FMU that is not the rig is refused at once
    plant = reused_plant(spec, plants) if plants is not None else _make_plant(spec)
    traj = scenario(spec.scenario)
    try:
        ctl = as_controller(track_controller(spec, traj))
    except BaseException:
        _close(plant)
        raise
    period = traj.steps(plant.ts, 1)
    n, warm = (spec.cycles + spec.warmup_cycles) * period, spec.warmup_cycles * period
    meta = {"scenario": spec.scenario, "controller": spec.controller,
            "load_kg": spec.load_kg, "gains": spec.gains_name, "u_limits_mpa": _limits(ctl)}
    wall0 = time.perf_counter()
    try:
        rec = _run(spec, ctl, plant, traj, n, warm, meta, on_step)
    finally:  # an FMU instance is freed even on error
        try:
            ctl.close()
        finally:
            _close(plant)
    wall = time.perf_counter() - wall0
    return TrackResult(track_document(spec, rec, wall), rec, plant)


def _close(plant) -> None:
    """Free a plant that holds something (an FMU instance); the others have no close."""
    close = getattr(plant, "close", None)
    if close is not None:
        close()


def track_controller(spec: TrackSpec, traj=None):
    """The controller :func:`track` runs for ``spec``: its law designed on the plant's
    :func:`design_model` (or ``spec.model``), for the scenario's period ``traj``."""
    traj = scenario(spec.scenario) if traj is None else traj
    # the rig FMU is the MuJoCo plant: design on the same identification
    fmu_plant = spec.plant.startswith(FMU_PLANT_PREFIX)
    model = spec.model or design_model("mujoco" if fmu_plant else spec.plant, spec.params)
    return build_controller(spec.controller, model, spec.gains, fmu_map=spec.fmu_map,
                            period_s=traj.period_s, step_timeout_s=spec.step_timeout_s)


def _run(spec: TrackSpec, ctl, plant, traj, n: int, warm: int, meta: dict, on_step):
    """The run's record through the native or the Python loop; an error carries the
    record up to where it stopped (and the plant, for a scene)."""
    try:
        if _native(spec, ctl, plant, on_step):
            return run_native(spec.controller, ctl, spec.gains, plant, traj, n,
                              warmup_steps=warm, meta=meta)
        io = FMUPlantIO(plant) if spec.plant.startswith(FMU_PLANT_PREFIX) else SimIO(plant)
        return run_loop(ctl, io, traj, n, warmup_steps=warm, on_step=on_step, meta=meta)
    except NonFiniteOutput as exc:  # name the gains that were given
        given = ", ".join(f"{k}={v!r}" for k, v in spec.gains.items())
        err = NonFiniteOutput.__new__(NonFiniteOutput)
        RuntimeError.__init__(err, f"{exc}; its gains: {given}" if given else str(exc))
        attach_partial(err, partial_record(exc), plant)
        raise err from None
    except BaseException as exc:  # the partial record is on it: the plant too, for a scene
        attach_partial(exc, plant=plant)
        raise


def _make_plant(spec: TrackSpec):
    extra = {} if spec.p0_mpa is None else {"p0_mpa": spec.p0_mpa}
    if spec.plant.startswith(FMU_PLANT_PREFIX):
        return FMUPlant(spec.plant[len(FMU_PLANT_PREFIX):], spec.load_kg, seed=spec.seed,
                        sensor_noise=spec.sensor_noise, params=spec.params, **extra)
    if spec.plant == "mujoco":
        extra["sensor_noise"] = spec.sensor_noise
    return make_plant(spec.plant, spec.load_kg, spec.params, spec.seed, **extra)


#: Plants a cache of :func:`reused_plant` keeps (the most recent ones).
PLANT_CACHE_SIZE = 4


def reused_plant(spec: TrackSpec, plants: dict):
    """The MuJoCo plant of ``spec`` from ``plants`` (its load, parameters, seed, noise
    and P0), built and kept there if it is not; any other plant is built. A plant's
    ``reset``, which every run starts with, brings back everything a run changes (its
    data, the model's switched valve and tangent terms, the noise's seed), so a run on
    a kept plant is the run on a new one (tested); building one compiles the MJCF,
    about a sixth of a short native run."""
    if spec.plant != "mujoco":
        return _make_plant(spec)
    key = (spec.load_kg, spec.params, spec.seed, spec.sensor_noise, spec.p0_mpa)
    plant = plants.pop(key, None) or _make_plant(spec)
    plants[key] = plant  # the most recent last
    while len(plants) > PLANT_CACHE_SIZE:
        plants.pop(next(iter(plants)))
    return plant


def _native(spec: TrackSpec, ctl, plant, on_step) -> bool:
    """Whether the run goes through the native loop (ConfigError if it must and cannot)."""
    if spec.engine == "python":
        return False
    why = ("a per-period callback needs the Python loop" if on_step is not None else
           f"${ENV_NATIVE} turns the native loop off" if native_disabled() else
           "the native loop is not available here (no C compiler, or its build failed)"
           if native_library() is None else
           "the native loop runs the built-in laws the C core has on the MuJoCo plant"
           if not supports(spec.controller, ctl, plant) else "")
    if why and spec.engine == "native":
        raise ConfigError(f"engine 'native': {why}")
    params = getattr(plant, "params", None)
    if why and on_step is None and native_library() is not None and params is not None:
        reason = unsupported(params)
        if reason:  # an input the C cannot take: said once, the Python loop runs it
            say_fallback(reason)
    return not why


def _limits(ctl) -> tuple[float, float] | None:
    """The controller's input limits [MPa] where it says (a foreign FMU does not)."""
    lo, hi = ctl.u_min, ctl.u_max
    if isinstance(lo, (int, float)) and isinstance(hi, (int, float)):
        return float(lo), float(hi)
    return None


def track_document(spec: TrackSpec, rec: RunRecord, wall_s: float) -> dict[str, Any]:
    """The ``pamsim track --json`` document of a finished run (keys :data:`TRACK_KEYS`)."""
    m = of_record(rec)
    doc = {"scenario": spec.scenario, "controller": spec.controller,
           "load_kg": float(spec.load_kg), "cycles": spec.cycles, **m,
           "sim_s": (len(rec) - rec.meta["warmup_steps"]) * rec.ts, "wall_s": wall_s}
    return {k: doc[k] for k in TRACK_KEYS}
