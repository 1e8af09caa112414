"""``pamsim bench``: how fast the testbed is, measured side by side in one run.

Figures (medians over repeats):

- the Python DFISMC and DSMC step at memory N = 200 [us];
- the FMU: the C core's step and one doStep through fmpy [us] (benchmarks/bench_fmu.py);
- the closed loop on the MuJoCo plant for sine-0.5hz: real-time factor on one core,
  and its wall time per control period divided by MuJoCo's own cost for the same
  physics (``mj_step`` on the same model, the same substeps, no controller, no
  actuator model): the second number is how close the loop is to the engine's limit;
- the same for the native closed loop (benchmarks/bench_native.py: C controller and C
  rig around ``mj_step``, one call per run), against one ``mj_step(m, d, nstep)`` call;
- the wall time of ``pamsim reproduce`` with 1 and with 2 worker processes;
- the Gymnasium environment (the ``gym`` extra; benchmarks/bench_gym.py): 64 rigs
  stepped in C against a ``SyncVectorEnv`` of 64 single environments, and its cost per
  rig against bare ``mj_step`` (None without Gymnasium).

``--write docs/performance.md`` regenerates that document. This is a benchmark,
not a test: it does not run in CI.
"""

from __future__ import annotations

import importlib
import importlib.resources
import math
import os
import platform
import statistics
import time
from pathlib import Path
from typing import Any

import numpy

from controllers import DFISMC, DSMC, PAPER_MODEL

from .track import TrackSpec, design_model, track

__all__ = ["controller_step_us", "closed_loop", "run",
           "performance_markdown", "TARGETS", "JSON_KEYS"]

#: The speed targets the project set itself: a Python step well inside the 5 ms
#: period, an FMU cheap enough for a 200 Hz master, a plant 100x faster than real
#: time, ``Plant.step`` within 1.3x of MuJoCo's own step of the same model (the rig's
#: physics is MuJoCo's, plugins included: what is left is the DAQ's model and the
#: checks), the Python closed loop within 2x, reproduce in 15 s on 2 cores and within
#: 1.5x of its floor (its simulated time at the native loop's speed over its workers),
#: its figures drawn in 2 s of CPU, a recording costing less than a fifth of the run it
#: records, and the vectorised Gymnasium environment 20x the steps per second of 64
#: single ones, at most 1.5x the bare ``mj_step`` per rig.
TARGETS = {"controller_step_us": 20.0, "fmu_core_step_us": 2.0, "fmu_dostep_us": 15.0,
           "closed_loop_rtf": 100.0, "closed_loop_vs_mujoco": 2.0, "reproduce_wall_s_2": 15.0,
           "recording_overhead_pct": 20.0, "native_loop_rtf": 250.0,
           "native_loop_vs_mujoco": 1.2, "plant_step_vs_mujoco": 1.3,
           "reproduce_vs_floor": 1.5, "sweep_vs_floor": 1.3, "figures_cpu_s": 2.0,
           "sweep_2000_vs_floor": 1.1, "sweep_dask_vs_local": 1.15, "gym_vector_speedup": 20.0,
           "gym_vector_vs_mujoco": 1.5}
#: Keys of the ``pamsim bench --json`` document.
JSON_KEYS = ("controller_step_us", "fmu_core_step_us", "fmu_dostep_us", "closed_loop_rtf",
             "closed_loop_vs_mujoco", "plant_step_vs_mujoco", "native_loop_rtf",
             "native_loop_vs_mujoco", "recording_overhead_pct", "reproduce_wall_s",
             "reproduce_vs_floor", "figures_cpu_s", "sweep_vs_floor", "sweep_2000_vs_floor",
             "sweep_dask_vs_local", "gym_vector_speedup", "gym_vector_vs_mujoco")


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def controller_step_us(repeats: int = 7, steps: int = 4000) -> dict[str, float]:
    """Median cost of one ``step`` of each law at N = 200 (memory 1 s at 5 ms), with the
    disturbance memory of a 2 s period on [us]."""
    out = {}
    ys = [10.0 * math.sin(0.01 * k) for k in range(steps)]
    rs = [10.0 * math.sin(0.01 * (k + 23)) for k in range(steps)]
    laws = (("dfismc", DFISMC(PAPER_MODEL, memory_s=1.0, period_s=2.0)),
            ("dsmc", DSMC(PAPER_MODEL, period_s=2.0)))
    for name, ctl in laws:
        step = ctl.step

        def body(step=step, ctl=ctl):
            ctl.reset()
            for y, r in zip(ys, rs, strict=True):
                step(y, r)

        out[name] = _median_time(body, repeats) / steps * 1e6
    return out


def closed_loop(repeats: int = 3, cycles: int = 10, params=None) -> dict[str, float]:
    """Real-time factor of sine-0.5hz on the MuJoCo plant, and its cost against
    bare ``mj_step`` for the same model and substeps."""
    import mujoco  # heavy: kept off the import path of pamsim

    model = design_model("mujoco", params)
    spec = TrackSpec("sine-0.5hz", "dfismc", 0.0, cycles=cycles, warmup_cycles=0, model=model,
                     params=params)
    walls, sim_s, plant = [], 0.0, None
    for _ in range(repeats):
        res = track(spec)
        plant = res.plant
        walls.append(res.document["wall_s"])
        sim_s = res.document["sim_s"]
    wall = statistics.median(walls)
    n_periods = int(round(sim_s / plant.ts))
    substeps = int(round(plant.ts / plant.model.opt.timestep))
    m = plant.model
    d = mujoco.MjData(m)

    def bare():
        mujoco.mj_resetData(m, d)
        step = mujoco.mj_step
        for _ in range(n_periods * substeps):
            step(m, d)

    bare_wall = _median_time(bare, repeats)
    return {"closed_loop_rtf": sim_s / wall, "closed_loop_vs_mujoco": wall / bare_wall,
            "closed_loop_wall_s": wall, "mj_step_wall_s": bare_wall, "substeps": substeps,
            "periods": n_periods}


def _benchmark(name: str, **kwargs) -> dict[str, Any]:
    """``measure()`` of ``benchmarks/<name>.py`` (installed as ``pamsim.benchmarks``)."""
    return importlib.import_module(f"pamsim.benchmarks.{name}").measure(**kwargs)


def gym_figures() -> dict[str, Any] | None:
    """benchmarks/bench_gym.py's figures, or None without the ``gym`` extra."""
    try:
        return _benchmark("bench_gym")
    except ImportError:  # Gymnasium is an optional extra
        return None


def machine() -> dict[str, Any]:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import mujoco  # heavy: kept off the import path of pamsim

    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "numpy": numpy.__version__,
            "mujoco": mujoco.__version__}


def run(skip_reproduce: bool = False, params=None, quick: bool = False) -> dict[str, Any]:
    """Every figure; the ``--json`` document plus ``details`` and ``machine``.

    ``params`` replaces the default plant in the closed-loop figure; ``quick`` leaves out
    the 2,000-point sweeps (their keys None)."""
    steps = controller_step_us()
    fmu = _benchmark("bench_fmu")
    loop = closed_loop(params=params)
    native = _benchmark("bench_native", params=params)
    recording = _benchmark("bench_recording")
    plant = _benchmark("bench_plant")
    floors = _benchmark("bench_floor", native_rtf=native["native_loop_rtf"],
                        reproduce_too=not skip_reproduce,
                        large_points=None if quick else 2000)
    large = floors.get("large_sweep") or {}
    gym = gym_figures()
    rep, vs_floor = {}, floors.get("reproduce")
    if vs_floor is not None:
        one = importlib.import_module("pamsim.benchmarks.bench_floor").reproduce_run(1)
        rep = {"1": one["wall_s"], str(vs_floor["workers"]): vs_floor["wall_s"]}
    doc = {"controller_step_us": steps, "fmu_core_step_us": fmu["fmu_core_step_us"],
           "fmu_dostep_us": fmu["fmu_dostep_us"],
           "closed_loop_rtf": loop["closed_loop_rtf"],
           "closed_loop_vs_mujoco": loop["closed_loop_vs_mujoco"],
           "plant_step_vs_mujoco": plant["cost_over_bare"],
           "native_loop_rtf": native["native_loop_rtf"],
           "native_loop_vs_mujoco": native["native_loop_vs_mujoco"],
           "reproduce_wall_s": rep,
           "recording_overhead_pct": recording["recording_overhead_pct"],
           "reproduce_vs_floor": vs_floor and vs_floor["reproduce_vs_floor"],
           "figures_cpu_s": vs_floor and vs_floor["figures_cpu_s"],
           "sweep_vs_floor": floors["sweep"]["sweep_vs_floor"],
           "sweep_2000_vs_floor": large.get("sweep_2000_vs_floor"),
           "sweep_dask_vs_local": large.get("sweep_dask_vs_local"),
           "gym_vector_speedup": gym and gym["gym_vector_speedup"],
           "gym_vector_vs_mujoco": gym and gym["gym_vector_vs_mujoco"]}
    return {**doc, "details": {"closed_loop": loop, "native_loop": native,
                               "reproduce": vs_floor, "sweep": floors["sweep"],
                               "large_sweep": large or None,
                               "recording": recording, "plant": plant, "gym": gym,
                               **{k: v for k, v in fmu.items() if k not in doc}},
            "machine": machine()}


def _verdict(value: float, target: float, higher_is_better: bool = False) -> str:
    ok = value >= target if higher_is_better else value <= target
    return "met" if ok else "missed"


def _rows(res: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """The table's rows: figure, measured, target, verdict."""
    rep = res["reproduce_wall_s"]
    T = TARGETS
    step = res["controller_step_us"]
    rows = [
        ("Python DFISMC step, N = 200", f"{step['dfismc']:.1f} us",
         f"<= {T['controller_step_us']:g} us", _verdict(step["dfismc"], T["controller_step_us"])),
        ("Python DSMC step", f"{step['dsmc']:.1f} us", f"(<= {T['controller_step_us']:g} us)",
         _verdict(step["dsmc"], T["controller_step_us"])),
        ("C core step, N = 200", f"{res['fmu_core_step_us']:.3f} us",
         f"<= {T['fmu_core_step_us']:g} us",
         _verdict(res["fmu_core_step_us"], T["fmu_core_step_us"])),
        ("FMU doStep through fmpy", f"{res['fmu_dostep_us']:.1f} us",
         f"<= {T['fmu_dostep_us']:g} us", _verdict(res["fmu_dostep_us"], T["fmu_dostep_us"])),
        ("closed loop, sine-0.5hz, real-time factor", f"{res['closed_loop_rtf']:.0f}x",
         f">= {T['closed_loop_rtf']:g}x",
         _verdict(res["closed_loop_rtf"], T["closed_loop_rtf"], True)),
        ("closed loop / bare mj_step", f"{res['closed_loop_vs_mujoco']:.2f}",
         f"<= {T['closed_loop_vs_mujoco']:g}",
         _verdict(res["closed_loop_vs_mujoco"], T["closed_loop_vs_mujoco"])),
        ("Plant.step (no controller) / bare mj_step", f"{res['plant_step_vs_mujoco']:.2f}",
         f"<= {T['plant_step_vs_mujoco']:g}",
         _verdict(res["plant_step_vs_mujoco"], T["plant_step_vs_mujoco"])),
        ("native closed loop, sine-0.5hz, real-time factor", f"{res['native_loop_rtf']:.0f}x",
         f">= {T['native_loop_rtf']:g}x",
         _verdict(res["native_loop_rtf"], T["native_loop_rtf"], True)),
        ("native closed loop / bare mj_step", f"{res['native_loop_vs_mujoco']:.2f}",
         f"<= {T['native_loop_vs_mujoco']:g}",
         _verdict(res["native_loop_vs_mujoco"], T["native_loop_vs_mujoco"])),
    ]
    rec = res["details"]["recording"]
    rows.append(("rerun recording of a 10-cycle run", f"+{rec['recording_overhead_pct']:.1f} %",
                 f"< {T['recording_overhead_pct']:g} %",
                 _verdict(rec["recording_overhead_pct"], T["recording_overhead_pct"])))
    if rep:
        rows += [("pamsim reproduce, 1 worker", f"{rep['1']:.1f} s", "", ""),
                 ("pamsim reproduce, 2 workers", f"{rep['2']:.1f} s",
                  f"<= {T['reproduce_wall_s_2']:g} s",
                  _verdict(rep["2"], T["reproduce_wall_s_2"])),
                 ("pamsim reproduce / its floor", f"{res['reproduce_vs_floor']:.2f}",
                  f"<= {T['reproduce_vs_floor']:g}",
                  _verdict(res["reproduce_vs_floor"], T["reproduce_vs_floor"])),
                 ("pamsim reproduce, its figures' CPU", f"{res['figures_cpu_s']:.1f} s",
                  f"<= {T['figures_cpu_s']:g} s",
                  _verdict(res["figures_cpu_s"], T["figures_cpu_s"]))]
    rows.append(("pamsim sweep, 200-point Monte Carlo / its floor",
                 f"{res['sweep_vs_floor']:.2f}", f"<= {T['sweep_vs_floor']:g}",
                 _verdict(res["sweep_vs_floor"], T["sweep_vs_floor"])))
    for key, what in (("sweep_2000_vs_floor", "pamsim sweep, 2,000 points / its floor"),
                      ("sweep_dask_vs_local", "the same on a 2-worker LocalCluster / local")):
        if res.get(key) is not None:
            rows.append((what, f"{res[key]:.2f}", f"<= {T[key]:g}", _verdict(res[key], T[key])))
    return rows + _gym_rows(res)


def _gym_rows(res: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """The Gymnasium environment's rows (none without the ``gym`` extra)."""
    if res.get("gym_vector_speedup") is None:
        return []
    T = TARGETS
    return [("Gym env, 64 rigs in C / SyncVectorEnv of 64, steps per second",
             f"{res['gym_vector_speedup']:.1f}x", f">= {T['gym_vector_speedup']:g}x",
             _verdict(res["gym_vector_speedup"], T["gym_vector_speedup"], True)),
            ("Gym env, vectorised, per rig / bare mj_step", f"{res['gym_vector_vs_mujoco']:.2f}",
             f"<= {T['gym_vector_vs_mujoco']:g}",
             _verdict(res["gym_vector_vs_mujoco"], T["gym_vector_vs_mujoco"]))]


def _floors_text(res: dict[str, Any]) -> list[str]:
    """A paragraph on the two floors: what each command took beside its runs' own time."""
    d = res["details"]
    lines = []
    rep, sw = d.get("reproduce"), d["sweep"]
    if rep:
        lines.append(
            f"A floor is the simulated time of a command's runs at the native loop's "
            f"real-time factor of this bench, over its workers. `pamsim reproduce` "
            f"({rep['runs']} runs, {rep['python_runs']} on the Python loop, "
            f"{rep['sim_s']:.0f} s simulated) took {rep['wall_s']:.1f} s wall and "
            f"{rep['cpu_s']:.1f} s CPU with {rep['workers']} workers against a floor of "
            f"{rep['floor_s']:.1f} s ({rep['floor_cpu_s']:.1f} s CPU).")
    lines.append(
        f"The sweep ({sw['points']} points on {sw['workers']} workers, "
        f"{sw['sim_s']:.0f} s simulated) took {sw['wall_s']:.1f} s wall and "
        f"{sw['cpu_s']:.1f} s CPU against a floor of {sw['floor_s']:.2f} s; its points "
        f"alone {sw['points_wall_s']:.1f} s ({sw['points_vs_floor']:.2f} times the floor), "
        f"the supervised pool {sw['pool_ms_per_task']:.2f} ms a task.")
    return [" ".join(lines), ""]


def performance_markdown(res: dict[str, Any], command: str) -> str:
    m = res["machine"]
    loop = res["details"]["closed_loop"]
    rows = _rows(res)
    lines = ["# Performance", "",
             f"Generated by `{command}`. Medians over repeats; not a test, not run in CI.", "",
             f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, "
             f"numpy {m['numpy']}, MuJoCo {m['mujoco']}, {m['platform']}.", "",
             "| figure | measured | target | verdict |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    lines += ["", f"The closed loop ran {loop['periods']} control periods of "
              f"{loop['substeps']} physics substeps in {loop['closed_loop_wall_s']:.3f} s; "
              f"bare `mj_step` for the same {loop['periods'] * loop['substeps']} substeps took "
              f"{loop['mj_step_wall_s']:.3f} s.", "",
              f"The native closed loop (built on first use; the C DFISMC core and the "
              f"C rig around `mj_step`, one call per run) ran the same "
              f"{res['details']['native_loop']['periods']} periods in "
              f"{res['details']['native_loop']['native_loop_wall_s'] * 1e3:.1f} ms, beside one "
              f"`mj_step(m, d, nstep)` call for the same substeps in "
              f"{res['details']['native_loop']['mj_step_wall_s'] * 1e3:.1f} ms (both in C; "
              f"medians of alternating runs).", ""]
    lines += _floors_text(res)
    notes = importlib.resources.files("pamsim.benchmarks").joinpath("NOTES.md")
    if notes.is_file():
        lines += [notes.read_text().strip(), ""]
    return "\n".join(lines)
