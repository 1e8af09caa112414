"""What each change from the memoryless delay law to the learning default buys, per row.

Runs DFISMC with Table 3 gains on the MuJoCo plant as ``pamsim reproduce`` does (the
design model identified from the multisine, ten cycles scored from the start, sensor
noise seed 0) and scores it as the report's section "Beyond the paper": the RMSTE over
the ten cycles, in the first cycle and over the last five, and the three targets of the
learning law against the memoryless law (``variant="delay"``, the paper's DFISMC
column) on the same plant. ``steps`` adds one change at a time:

1. ``variant="delay"``: the memoryless law (one offset pole at 0.9, rho 0.9);
2. the learning law's observer without its memory, at the delay law's rho: two offset
   poles at 0.99 (``reach=0.9``, no period);
3. rho = 0.97, still without the memory;
4. the memory of the disturbance over the reference's period, as first designed
   (learn 0.5, leak 0.05, no first-cycle guard);
5. learn 0.7 and leak 0.02 (the default's), still without the guard;
6. the default: the first-cycle guard on (the delay law's fast offset and rho while
   the memory is empty, faded out over the second cycle).

``constants`` moves one constant of the default at a time (the learning gain, the leak,
the guard, rho, the offset pole, the cell width). docs/derivation.md, section 5, shows
both outputs.

Usage: ``python examples/variant_ablation.py [steps|constants] [--workers 2]``.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

from controllers import DFISMC, PeriodicObserver
from pamsim.loop import SimIO, run_loop
from pamsim.metrics import cycle_rmste, learning_summary, rmste
from pamsim.plant.factory import make_plant
from pamsim.studies.track import LOADS_KG, design_model
from pamsim.trajectories import SCENARIOS, scenario

NO_PERIOD = {"period_s": None}
FIRST = {"learn": 0.5, "leak": 0.05, "guard": False}  # the memory as first designed
STEPS = {
    "1 delay variant (memoryless)": ({"variant": "delay"}, {}),
    "2 + two offset poles at 0.99": ({"reach": 0.9, **NO_PERIOD}, {}),
    "3 + rho 0.97": (NO_PERIOD, {}),
    "4 + memory (learn 0.5, leak 0.05)": ({}, FIRST),
    "5 + learn 0.7, leak 0.02": ({}, {"guard": False}),
    "6 + first-cycle guard (default)": ({}, {}),
}
CONSTANTS = {
    "default": ({}, {}),
    "learn 0.5": ({"learn": 0.5}, {}), "learn 1.0": ({"learn": 1.0}, {}),
    "leak 0": ({}, {"leak": 0.0}), "leak 0.05": ({}, {"leak": 0.05}),
    "no guard": ({}, {"guard": False}),
    "rho 0.9": ({"reach": 0.9}, {}), "rho 0.98": ({"reach": 0.98}, {}),
    "offset poles 0.95": ({"beta": 0.95}, {}),
    "cells of 8": ({}, {"cell_samples": 8}), "cells of 32": ({}, {"cell_samples": 32}),
}
ROWS = [(sid, load) for load in LOADS_KG for sid in SCENARIOS]
#: The memoryless law every count compares with.
BASE = next(iter(STEPS))


class _NoGuard(PeriodicObserver):
    """The learning law's observer without its first-cycle guard."""

    def _guard_weight(self, k: int) -> float:
        return 0.0


def _run(args):
    """One run of DFISMC with keywords ``kw``, its observer rebuilt with ``obs``."""
    name, sid, load, kw, obs, model = args
    traj = scenario(sid)
    ctl = DFISMC(model, **{"period_s": traj.period_s, **kw})
    if obs:
        obs = dict(obs)
        cls = PeriodicObserver if obs.pop("guard", True) else _NoGuard
        ctl.observer = cls(model, beta=ctl.observer.beta, period_samples=traj.period_s / model.ts,
                           learn=obs.pop("learn", ctl.observer.learn), **obs)
    plant = make_plant("mujoco", load)
    period = traj.steps(plant.ts, 1)
    rec = run_loop(ctl, SimIO(plant), traj, 10 * period, record_extra=False)
    c = rec.columns
    per = cycle_rmste(c["ref_deg"], c["y_deg"], period)
    return name, sid, load, rmste(c["ref_deg"], c["y_deg"]), learning_summary(per)


def _counts(res, name) -> tuple[str, list[float]]:
    worse = le06 = le035 = 0
    ratios = []
    for sid, load in ROWS:
        (ten, s), (b_ten, b_s) = res[name, sid, load], res[BASE, sid, load]
        ratios.append(ten / b_ten)
        worse += ten > b_ten
        le06 += ten <= 0.6 * b_ten
        le035 += s["rmste_last5_deg"] <= 0.35 * b_s["rmste_last5_deg"]
    return f"{12 - worse} / {le06} / {le035}", ratios


def _cell(ten: float, s: dict) -> str:
    return f"{ten:.2f} / {s['rmste_first_cycle_deg']:.2f} / {s['rmste_last5_deg']:.2f}"


def _print_steps(res) -> None:
    print("RMSTE of DFISMC over the ten cycles / in the first / over the last five [deg]\n")
    print("| scenario | load | " + " | ".join(STEPS) + " |")
    print("|---|---|" + "---|" * len(STEPS))
    for sid, load in ROWS:
        cells = " | ".join(_cell(*res[name, sid, load]) for name in STEPS)
        print(f"| {sid} | {load:g} | {cells} |")
    print("| counts* | | " + " | ".join(_counts(res, name)[0] for name in STEPS) + " |")


def _print_constants(res) -> None:
    print("| change from the default | counts* | mean RMSTE / memoryless | worst rows (ratio) |")
    print("|---|---|---|---|")
    for name in CONSTANTS:
        counts, ratios = _counts(res, name)
        worst = sorted(zip(ratios, ROWS, strict=True), reverse=True)[:2]
        text = ", ".join(f"{sid} {load:g} kg ({r:.2f})" for r, (sid, load) in worst)
        print(f"| {name} | {counts} | {np.mean(ratios):.3f} | {text} |")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("table", nargs="?", default="steps", choices=("steps", "constants"))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    table = STEPS if args.table == "steps" else {BASE: STEPS[BASE], **CONSTANTS}
    model = design_model("mujoco")
    jobs = [(name, sid, load, kw, obs, model) for name, (kw, obs) in table.items()
            for sid, load in ROWS]
    with ProcessPoolExecutor(args.workers, mp_context=get_context("fork")) as pool:
        res = {r[:3]: r[3:] for r in pool.map(_run, jobs)}
    (_print_steps if args.table == "steps" else _print_constants)(res)
    print("\n*counts, of 12 rows, against the memoryless delay law: RMSTE not above its / "
          "<= 0.6 x its / over the last five cycles <= 0.35 x its")


if __name__ == "__main__":
    main()
