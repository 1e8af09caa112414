"""An impedance experiment through the two FMUs: the gait tracked while a leg acts on the joint.

PAMRig.fmu and DFISMC.fmu, co-simulated with fmpy as the master (the loop of
:func:`pamsim.loop.run_loop` over :class:`pamsim.fmi.plant.FMUPlantIO`), track the
normal-gait pattern ``gait-4s`` in three cases: a free joint; a step of external
torque, as if the wearer pushed; and a spring-like torque ``-K theta - B omega``, a
leg that resists being moved. The torque is the FMU's ``tau_ext`` input, computed by
the master from the plant's outputs at the start of each period and held over it.
``pamsim fmu impedance --plot docs/img/impedance_fmu.png`` makes docs/fmu.md's figure.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..fmi.archive import check_archive, fmu_file
from ..fmi.build import build_fmu
from ..fmi.plant import FMUPlant, FMUPlantIO
from ..fmi.platforms import HOST
from ..fmi.rig_build import build_rig_fmu
from ..laws import FMU_PREFIX, make_controller
from ..loop import RunRecord, run_loop
from ..metrics import of_record
from ..plant.capacity import check_load
from ..plotting import GRID, SHADE, save, subplots
from ..trajectories import scenario
from ..units import DEG
from .track import design_model

__all__ = ["impedance_study", "plot_impedance", "CASES", "STEP_TORQUE_NM",
           "LEG_STIFFNESS_NM_PER_RAD", "LEG_DAMPING_NMS_PER_RAD"]

#: Scenario tracked.
SCENARIO = "gait-4s"
#: Step of external torque [N m] from the start of the second recorded cycle: chosen,
#: about what 0.1 MPa of differential pressure gives the joint (9.7 N m/MPa at dP = 0,
#: docs/plant.md).
STEP_TORQUE_NM = 1.0
#: Stiffness and damping of the resisting leg [N m/rad], [N m s/rad]: chosen
#: (illustrative), about a quarter of the joint's small-signal stiffness at P0 (13.5
#: N m/rad) and of its viscous damping (docs/plant.md).
LEG_STIFFNESS_NM_PER_RAD = 3.4
LEG_DAMPING_NMS_PER_RAD = 0.33
#: The cases, in the order of the figure.
CASES = ("free", "step", "spring")


def _torque(case: str, start_k: int):
    if case == "free":
        return None
    if case == "step":
        return lambda k, state: STEP_TORQUE_NM if k >= start_k else 0.0
    return lambda k, state: -(LEG_STIFFNESS_NM_PER_RAD * state["theta_deg"] * DEG
                              + LEG_DAMPING_NMS_PER_RAD * state["omega_deg_s"] * DEG)


def _check(plant_fmu, controller_fmu, cycles, warmup_cycles, load_kg) -> None:
    """ConfigError for anything the study cannot run, before an FMU is built."""
    for what, value, low in (("cycles", cycles, 1), ("warmup_cycles", warmup_cycles, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(f"{what} must be a whole number >= {low}, got {value!r}")
    check_load(load_kg)
    for path in (plant_fmu, controller_fmu):
        if path is not None:
            check_archive(fmu_file(str(path)))


def impedance_study(plant_fmu=None, controller_fmu=None, *, cycles: int = 3,
                    warmup_cycles: int = 1, load_kg: float = 0.0) -> dict[str, Any]:
    """Run the three cases; ``{"records": {case: RunRecord}, "document": {case: metrics}}``.

    An FMU whose path is not given is built into a temporary folder.
    """
    _check(plant_fmu, controller_fmu, cycles, warmup_cycles, load_kg)
    with tempfile.TemporaryDirectory(prefix="pamsim-impedance-") as tmp:
        if plant_fmu is None:
            plant_fmu = build_rig_fmu(tmp, platforms=HOST)
        if controller_fmu is None:
            controller_fmu = build_fmu(tmp, "dfismc", platforms=HOST)
        traj = scenario(SCENARIO)
        model = design_model("mujoco")
        period = traj.steps(model.ts, 1)
        n, warm = (cycles + warmup_cycles) * period, warmup_cycles * period
        records = {}
        # one instance of each FMU for the three cases: both reset and initialise again
        # exactly (the controller by its reset, the plant when the loop's IO takes it)
        ctl = make_controller(f"{FMU_PREFIX}{controller_fmu}", model, period_s=traj.period_s)
        plant = None
        try:
            plant = FMUPlant(plant_fmu, load_kg=load_kg)
            for case in CASES:
                ctl.reset()
                io = FMUPlantIO(plant, torque=_torque(case, warm + period))
                records[case] = run_loop(ctl, io, traj, n, warmup_steps=warm,
                                         meta={"case": case, "scenario": SCENARIO})
                records[case].columns["tau_ext_nm"] = _torques(case, records[case], warm + period)
        finally:
            ctl.close()
            if plant is not None:
                plant.close()
    doc = {}
    for case, rec in records.items():
        metrics = of_record(rec)
        doc[case] = {k: metrics[k] for k in ("mte_deg", "rmste_deg")}
    return {"records": records, "document": doc}


def _torques(case: str, rec: RunRecord, start_k: int) -> np.ndarray:
    """The torque each period got, from the recorded state (the one the master used)."""
    fn = _torque(case, start_k)
    if fn is None:
        return np.zeros(len(rec))
    return np.array([fn(k, {"theta_deg": rec["theta_deg"][k], "omega_deg_s":
                            rec["omega_deg_s"][k]}) for k in range(len(rec))])


def plot_impedance(study: dict[str, Any], path) -> Path:
    """Angle against the reference, the error and the torque of each case."""
    records = study["records"]
    fig, grid = subplots(3, 1, figsize=(8.0, 7.5), sharex=True)
    axes = grid[:, 0]
    first = records[CASES[0]]
    axes[0].plot(first["t_s"], first["ref_deg"], "k--", lw=1.0, label="reference")
    for case, rec in records.items():
        rmste = study["document"][case]["rmste_deg"]
        axes[0].plot(rec["t_s"], rec["y_deg"], lw=1.0, label=f"{case} (RMSTE {rmste:.2f} deg)")
        axes[1].plot(rec["t_s"], rec["ref_deg"] - rec["y_deg"], lw=1.0, label=case)
        axes[2].plot(rec["t_s"], rec["tau_ext_nm"], lw=1.0, label=case)
    warm_s = first.meta["warmup_steps"] * first.ts
    for ax, label in zip(axes, ("angle [deg]", "error [deg]", "tau_ext [N m]"), strict=True):
        ax.axvspan(0.0, warm_s, color=SHADE, lw=0)
        ax.set_ylabel(label)
        ax.grid(True, **GRID)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[2].set_xlabel("time [s] (shaded: warm-up, not measured)")
    axes[0].set_title(f"DFISMC.fmu on PAMRig.fmu, {SCENARIO}, with an external torque")
    fig.tight_layout()
    return save(fig, path)

