"""Speed of the MuJoCo plant: real-time factor of ``Plant.step`` and its cost over bare MuJoCo.

Targets: the plant steps at >= 100x real time on one core, and one
control period of ``Plant.step`` costs at most 1.3x the bare ``mj_step`` call of the
same substeps on the same model (the rig's physics runs inside ``mj_step``, in its
plugins; the Python side is eq. 3, the checks and the potentiometer). Also reports a
closed loop (DFISMC through
:func:`pamsim.loop.run_loop`, with the state logged every period). Best of ``repeat``
for each figure, so a busy machine inflates none of them.

Run: ``python benchmarks/bench_plant.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

from pamsim.studies.bench import TARGETS

#: Acceptance thresholds, from the one table of pamsim.studies.bench.
MIN_REALTIME_FACTOR = TARGETS["closed_loop_rtf"]
MAX_COST_OVER_BARE = TARGETS["plant_step_vs_mujoco"]
#: Simulated time per measurement [s].
SIM_S = 20.0


def measure(repeat: int = 5) -> dict:
    """Per-period costs [us] and real-time factors of the plant and of bare MuJoCo."""
    import mujoco
    import numpy as np

    from controllers import DFISMC
    from pamsim.loop import SimIO, run_loop
    from pamsim.plant import Plant
    from pamsim.trajectories import scenario

    plant = Plant(seed=0)
    n = int(round(SIM_S / plant.ts))
    u = (0.3 * np.sin(2 * math.pi * 0.5 * plant.ts * np.arange(n))).tolist()
    nsub = int(round(plant.ts / plant.physics_dt))
    best_plant = best_bare = best_loop = math.inf
    for _ in range(repeat):
        plant.reset()
        t0 = time.perf_counter()
        for v in u:
            plant.step(v)
        best_plant = min(best_plant, time.perf_counter() - t0)
        m, d = plant.model, plant.data
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d, nsub)
        best_bare = min(best_bare, time.perf_counter() - t0)
        ref = scenario("sine-0.5hz")
        t0 = time.perf_counter()
        run_loop(DFISMC(), SimIO(Plant(seed=0)), ref, n)
        best_loop = min(best_loop, time.perf_counter() - t0)
    return {
        "periods": n,
        "substeps": nsub,
        "plant_step_us": 1e6 * best_plant / n,
        "bare_mj_step_us": 1e6 * best_bare / n,
        "closed_loop_us": 1e6 * best_loop / n,
        "plant_realtime_factor": SIM_S / best_plant,
        "closed_loop_realtime_factor": SIM_S / best_loop,
        "cost_over_bare": best_plant / best_bare,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    r = measure(args.repeat)
    ok = (r["plant_realtime_factor"] >= MIN_REALTIME_FACTOR
          and r["cost_over_bare"] <= MAX_COST_OVER_BARE)
    r["ok"] = ok
    if args.json:
        print(json.dumps(r))
    else:
        print(f"Plant.step: {r['plant_step_us']:.1f} us per {r['substeps']}-substep period, "
              f"{r['plant_realtime_factor']:.0f}x real time "
              f"(target >= {MIN_REALTIME_FACTOR:.0f}x)")
        print(f"bare mj_step x{r['substeps']}: {r['bare_mj_step_us']:.1f} us; plant / bare = "
              f"{r['cost_over_bare']:.2f} (target <= {MAX_COST_OVER_BARE})")
        print(f"closed loop (DFISMC + run_loop + state log): {r['closed_loop_us']:.1f} us, "
              f"{r['closed_loop_realtime_factor']:.0f}x real time")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
