"""Reference results of the FMUs, for another tool to check its import against.

For each FMU, ``<model>_in.csv`` holds an input signal (one row per communication
point) and ``<model>_ref.csv`` the outputs fmpy's ``simulate_fmu`` gets from it with
the default experiment's step size (the first row is the state before the first
step, then one row after each step), as in the Modelica Reference-FMUs. The rig's
reference runs with ``sensor_noise = false`` (its other parameters at their start
values) so that it does not depend on the noise generator. ``pamsim fmu reference
--out docs/fmu`` writes them; tests/test_rig_fmu.py checks that the committed files
are what the FMUs give now.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from controllers import DFISMC, PAPER_MODEL

from .build import build_fmu
from .platforms import HOST
from .rig_build import build_rig_fmu

__all__ = ["reference_inputs", "reference_outputs", "write_references", "REFERENCE_STEPS",
           "OUTPUTS", "START_VALUES"]

#: Communication steps of every reference (4 s at 5 ms).
REFERENCE_STEPS = 800
#: The outputs each reference records, per model identifier.
OUTPUTS = {"PAMRig": ("y", "theta", "omega", "P_A_cmd", "P_P_cmd", "P_A", "P_P", "F_A", "F_P",
                      "L_A", "L_P"),
           "DFISMC": ("dP", "P_A", "P_P", "S", "p_hat", "e", "y_pred", "u_raw"),
           "DSMC": ("dP", "P_A", "P_P", "S", "p_hat", "e", "y_pred", "u_raw")}
#: Parameters set away from their start values for the reference run.
START_VALUES = {"PAMRig": {"sensor_noise": False}, "DFISMC": {}, "DSMC": {}}


def reference_inputs(model: str, ts: float = PAPER_MODEL.ts) -> np.ndarray:
    """The input table of one FMU's reference: a structured array with ``time`` first.

    The rig gets a 0.5 Hz, 0.3 MPa sine of dP with a 0.2 MPa step at 2 s and a 2 N m
    torque step at 3 s; a controller gets a 20 deg, 0.5 Hz reference ``preview``
    samples ahead and, as its measurement, a lagging sine with a ripple.
    """
    k = np.arange(REFERENCE_STEPS + 1)
    t = k * ts
    if model == "PAMRig":
        cols = {"dP": 0.3 * np.sin(2 * math.pi * 0.5 * t) + 0.2 * (t >= 2.0),
                "tau_ext": 2.0 * (t >= 3.0)}
    else:
        preview = DFISMC(PAPER_MODEL).preview
        cols = {"y": 18.0 * np.sin(2 * math.pi * 0.5 * (t - 0.15)) + 0.2 * np.cos(9.0 * t),
                "r_ahead": 20.0 * np.sin(2 * math.pi * 0.5 * (k + preview) * ts)}
    names = ["time", *cols]
    return np.array(list(zip(t, *cols.values(), strict=True)),
                    dtype=[(n, np.float64) for n in names])


def reference_outputs(fmu_path, model: str) -> np.ndarray:
    """``simulate_fmu`` of one FMU on its reference input."""
    from fmpy import simulate_fmu  # heavy: kept off the import path of pamsim

    inputs = reference_inputs(model)
    return simulate_fmu(str(fmu_path), stop_time=float(inputs["time"][-1]), input=inputs,
                        output=list(OUTPUTS[model]), start_values=START_VALUES[model])


def _write_csv(path: Path, table: np.ndarray) -> None:
    names = table.dtype.names
    np.savetxt(path, np.column_stack([table[n] for n in names]), delimiter=",",
               header=",".join(f'"{n}"' for n in names), comments="", fmt="%.12g")


def write_references(out_dir, fmus: dict | None = None) -> list[Path]:
    """Write ``<model>_in.csv`` and ``<model>_ref.csv`` of DFISMC, DSMC and PAMRig (FMI 2)
    into ``out_dir``; ``fmus`` maps model identifier -> FMU path (built into a temporary
    folder when omitted)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    with tempfile.TemporaryDirectory(prefix="pamsim-ref-") as tmp:
        if fmus is None:
            fmus = {"DFISMC": build_fmu(tmp, "dfismc", platforms=HOST),
                    "DSMC": build_fmu(tmp, "dsmc", platforms=HOST),
                    "PAMRig": build_rig_fmu(tmp, platforms=HOST)}
        for model, path in fmus.items():
            for suffix, table in (("in", reference_inputs(model)),
                                  ("ref", reference_outputs(path, model))):
                target = out_dir / f"{model}_{suffix}.csv"
                _write_csv(target, table)
                written.append(target)
    return written
