"""Speed of the Gymnasium environment: the vectorised rigs against single environments and
against bare MuJoCo.

- ``gym_vector_speedup``: steps per second of ``gymnasium.make_vec("pamsim/PAMJoint-v0",
  num_envs=64)`` (the rigs stepped in C, one thread) over a ``SyncVectorEnv`` of 64
  single environments (target >= 20);
- ``gym_vector_vs_mujoco``: the vectorised environment's wall time per rig and period
  over one bare ``mj_step(m, d, substeps)`` call on the same model (target <= 1.5).

Best of ``repeat`` alternating runs for each figure, so a busy machine inflates none of
them more than the others. Needs the ``gym`` extra. Run:
``python benchmarks/bench_gym.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

from pamsim.studies.bench import TARGETS

#: Sub-environments of the measurement.
NUM_ENVS = 64
#: Vector steps per measurement.
STEPS = 200


def _per_step(env, actions, steps: int) -> float:
    env.reset(seed=0)
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(actions[k % len(actions)])
    return (time.perf_counter() - t0) / steps


def measure(num_envs: int = NUM_ENVS, steps: int = STEPS, repeat: int = 3) -> dict:
    """Per-step costs [us] of the vectorised and the synchronous environments and of
    bare MuJoCo, and the two ratios."""
    import gymnasium
    import mujoco
    import numpy as np

    import pamsim.gym as pg

    vec = gymnasium.make_vec(pg.ENV_ID, num_envs=num_envs)
    threads = os.cpu_count() or 1
    vec_all = gymnasium.make_vec(pg.ENV_ID, num_envs=num_envs, nthread=threads)
    sync = gymnasium.make_vec(pg.ENV_ID, num_envs=num_envs, vectorization_mode="sync")
    u = 0.3 * np.sin(2 * math.pi * 0.5 * 0.005 * np.arange(400))
    actions = [np.full((num_envs, 1), v, dtype=np.float32) for v in u]
    vec.reset(seed=0)
    models, datas = vec._models, vec._datas
    nsub = vec._nsub
    best = {"vec": math.inf, "vec_all": math.inf, "sync": math.inf, "bare": math.inf}
    for _ in range(repeat):
        best["vec"] = min(best["vec"], _per_step(vec, actions, steps))
        best["vec_all"] = min(best["vec_all"], _per_step(vec_all, actions, steps))
        best["sync"] = min(best["sync"], _per_step(sync, actions, max(steps // 4, 1)))
        vec.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(steps):
            for m, d in zip(models, datas, strict=True):
                mujoco.mj_step(m, d, nsub)
        best["bare"] = min(best["bare"], (time.perf_counter() - t0) / steps)
    for env in (vec, vec_all, sync):
        env.close()
    per_rig = {k: 1e6 * v / num_envs for k, v in best.items()}
    return {"num_envs": num_envs, "substeps": nsub, "threads": threads,
            "vector_step_us_per_rig": per_rig["vec"],
            "vector_all_threads_step_us_per_rig": per_rig["vec_all"],
            "sync_step_us_per_env": per_rig["sync"], "bare_mj_step_us": per_rig["bare"],
            "vector_steps_per_s": num_envs / best["vec"],
            "sync_steps_per_s": num_envs / best["sync"],
            "gym_vector_speedup": best["sync"] / best["vec"],
            "gym_vector_speedup_all_threads": best["sync"] / best["vec_all"],
            "gym_vector_vs_mujoco": best["vec"] / best["bare"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    r = measure(repeat=args.repeat)
    r["ok"] = (r["gym_vector_speedup"] >= TARGETS["gym_vector_speedup"]
               and r["gym_vector_vs_mujoco"] <= TARGETS["gym_vector_vs_mujoco"])
    if args.json:
        print(json.dumps(r))
    else:
        print(f"vectorised, N = {r['num_envs']}: {r['vector_step_us_per_rig']:.1f} us per rig "
              f"and period; SyncVectorEnv: {r['sync_step_us_per_env']:.1f} us per env; "
              f"speedup {r['gym_vector_speedup']:.1f} (target >= "
              f"{TARGETS['gym_vector_speedup']:g}; {r['gym_vector_speedup_all_threads']:.1f} "
              f"on {r['threads']} threads)")
        print(f"bare mj_step x{r['substeps']}: {r['bare_mj_step_us']:.1f} us; vectorised / bare "
              f"= {r['gym_vector_vs_mujoco']:.2f} (target <= {TARGETS['gym_vector_vs_mujoco']:g})")
    return 0 if r["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
