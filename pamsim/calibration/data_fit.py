"""``pamsim plant fit --data`` as one call: the plant fitted to recorded experiments.

The records are read and checked, the plant's fitted parameters and its transport
delay fitted to them (:func:`pamsim.calibration.record_fit.fit_records`, the
experiments' open loop on the native rig; records with two pressures stay on Python),
written to a TOML file, and eq. 4 identified on each record and on the fitted plant
driven by it, so that the two models can be compared.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from ..fmi.native import native_library, open_loop
from ..identification.estimator import fit_sopdt
from ..plant.params import PlantParams
from ..plant.params_file import save_params
from .evidence import FITTED, fitted_values
from .record_fit import check_records, fit_records, load_record, simulate

__all__ = ["fit_plant_data", "DEFAULT_WORKERS", "MODEL_KEYS"]

#: Processes for the fit's Jacobian by default.
DEFAULT_WORKERS = 2
#: What each identified model says in the document: dead time [samples], DC gain
#: [deg/MPa], natural frequency [rad/s], damping ratio [-].
MODEL_KEYS = ("d", "dc_gain", "wn", "zeta")


def _model_figures(u, y, ts: float) -> dict[str, float]:
    m = fit_sopdt(u, y, ts).model
    return {k: getattr(m, k) for k in MODEL_KEYS}


def fit_plant_data(paths: Sequence, out, *, base: PlantParams | None = None,
                   load_kg: float = 0.0, workers: int = DEFAULT_WORKERS,
                   progress: Callable[[str], None] | None = None,
                   command: str = "pamsim plant fit --data", **columns) -> dict[str, Any]:
    """Fit the plant to recorded experiments and write its parameters.

    Parameters
    ----------
    paths : sequence of path-like
        The records: CSV or TDMS experiments, or rig logs (:func:`~pamsim.plant.
        record_fit.load_record`), all at one sample time.
    out : path-like
        The TOML file the fitted parameters are written to (replaced whole).
    base : PlantParams, optional
        The parameters the fit starts from and leaves alone (default: the documented
        plant).
    load_kg : float
        The load the records were made with [kg].
    workers : int
        Processes for the fit's Jacobian.
    progress : callable, optional
        ``progress(message)`` as the fit goes.
    command : str
        What the written file says made it.
    **columns
        The records' column or channel names and sample time
        (:data:`pamsim.identification.data.RECORD_OPTIONS`); an unknown one is a
        TypeError naming it.

    Returns
    -------
    dict
        ``{"fitted", "records", "written"}``: the fitted values, one row per record
        (``record``, ``rms_deg`` [deg], and ``recorded_model`` and ``plant_model``
        with :data:`MODEL_KEYS`, None for a rig log), and the file written.
    """
    say = progress or (lambda message: None)
    records = [load_record(path, load_kg=load_kg, **columns) for path in paths]
    check_records(records, ts=records[0].ts)
    say(f"{len(records)} record(s), {sum(r.n for r in records)} samples")
    native_library()  # built (and said) once here, before the fit's workers fork
    result = fit_records(records, base, workers=workers, progress=say, open_loop=open_loop)
    written = save_params(result.params, out, keys=[*(f[0] for f in FITTED),
                                                    "transport_delay_s"],
                          header=f"written by {command} "
                                 f"({', '.join(r.name for r in records)})")
    rows = []
    for r in records:
        identified = r.u is not None  # a rig log holds the two pressures, not u
        rows.append({"record": r.name, "rms_deg": result.rms_deg[r.name],
                     "recorded_model": _model_figures(r.u, r.y, r.ts) if identified else None,
                     "plant_model": (_model_figures(r.u, simulate(result.params, r, open_loop),
                                                    r.ts) if identified else None)})
    return {"fitted": fitted_values(result.params), "records": rows, "written": str(written)}
