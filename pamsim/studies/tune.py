"""The documented gain search behind the "retuned" pair of ``pamsim reproduce``.

A grid over each law's two gains (DFISMC: alpha, K_I; DSMC: lambda, K_sw), every
point run on the MuJoCo plant for every scenario with and without the 2.5 kg load
(ten cycles scored from the start, as the report scores), ranked by the mean RMSTE
over those twelve runs; the laws are the default (learning) variant. Ties within 1 %
go to the lower chattering. ``pamsim tune`` repeats it and rewrites
pamsim/data/tuned_gains.json, which ``pamsim reproduce`` and ``pamsim track --gains
retuned`` read.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..fmi.native import native_library
from ..progress import bar
from ..trajectories import DEFAULT_CYCLES, SCENARIOS
from ..workers import WorkerPool
from .track import LOADS_KG, TrackSpec, design_model, track

__all__ = ["GRID", "SEARCH_SCENARIOS", "SEARCH_LOADS", "SEARCH_CYCLES", "search"]

GRID = {
    "dfismc": {"alpha": (0.5, 0.7, 0.8, 0.9, 1.0), "k_i": (0.01, 0.1, 1.0, 3.0, 10.0)},
    "dsmc": {"lam": (0.02, 0.05, 0.1, 0.2, 0.5), "k_sw": (0.0, 5e-4, 1.5e-3, 5e-3, 1.5e-2)},
}
SEARCH_SCENARIOS = tuple(SCENARIOS)
SEARCH_LOADS = LOADS_KG
SEARCH_CYCLES = DEFAULT_CYCLES


def _score(args) -> dict:
    controller, gains, model, params = args
    runs = [track(TrackSpec(sid, controller, load, cycles=SEARCH_CYCLES, gains=gains,
                            model=model, params=params, engine="auto")).document
            for sid in SEARCH_SCENARIOS for load in SEARCH_LOADS]
    return {"gains": gains, "rmste_deg": float(np.mean([r["rmste_deg"] for r in runs])),
            "chatter_mpa_s": float(np.mean([r["chatter_mpa_s"] for r in runs]))}


def search(workers: int = 2, progress: bool = True, params=None) -> dict:
    """Run the grid for both laws on the plant with ``params`` (default: the default
    plant); return the JSON document that is saved."""
    model = design_model("mujoco", params)
    out = {"description": (__doc__.split("\n\n")[1]).replace("\n", " "), "search": {}}
    jobs = {c: [dict(zip(g, vals, strict=True)) for vals in itertools.product(*g.values())]
            for c, g in GRID.items()}
    native_library()  # built (and said) once here, before the workers fork
    with WorkerPool(workers) as pool, \
            bar(sum(map(len, jobs.values())), "tune", enabled=progress, unit="point") as pbar:
        for controller, points in jobs.items():
            scored = []
            for s in pool.map(_score, [(controller, p, model, params) for p in points]):
                scored.append(s)
                pbar.update(1)
            best_rms = min(s["rmste_deg"] for s in scored)
            near = [s for s in scored if s["rmste_deg"] <= 1.01 * best_rms]
            out[controller] = min(near, key=lambda s: s["chatter_mpa_s"])["gains"]
            out["search"][controller] = scored
    out["design_model"] = model.as_dict()
    return out
