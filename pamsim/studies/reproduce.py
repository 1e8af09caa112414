"""``pamsim reproduce``: identification, every scenario x load x law, the report.

The runs, by the part of the report they stand in (:data:`ROLES`):

``paper``
    the paper's columns of Tables 4 and 5: DFISMC in the ``delay`` variant with its
    disturbance observer, DSMC in the ``delay`` variant without one (the conventional
    DSMC of the comparison), Table 3 gains;
``observer``
    DSMC in the ``delay`` variant with the disturbance observer, beside its column;
``printed``
    both laws as printed (``variant="paper"``);
``learning``
    both laws in the default ``repetitive`` variant (pamsim's own: beyond the paper);
``baseline``
    the PI-Smith baseline (beyond the paper);
``retuned``
    the learning law with the gains of ``pamsim tune``.

Every run is scored over ``cycles`` cycles from the start unless ``warmup_cycles``
asks for a warm-up, and every row says so (``cycles``, ``warmup_cycles``).
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from controllers import DEFAULT_VARIANT

from .. import __version__
from ..checks import own_file
from ..fmi.native import native_library, open_loop
from ..identification.report import plot_fits, table2_markdown
from ..identification.runner import report_from_fits, run_experiment
from ..identification.signals import CHOSEN_EXPERIMENT, paper_experiments
from ..laws import BASELINE_NAMES, PAPER_LAW_NAMES, gains, load_tuned
from ..locks import FolderLock
from ..metrics import cycle_rmste, learning_summary
from ..outputs import replacing
from ..plant.authority import authority, authority_sim_s
from ..plant.factory import PlantFactory
from ..plotting import warmed
from ..progress import bar
from ..recording.files import log_run, recording_path
from ..resources import data_file
from ..trajectories import DEFAULT_CYCLES, SCENARIOS, scenario
from ..workers import WorkerLost, WorkerPool
from . import beyond, validate, variants
from .figures import by_function, decimated, draw_jobs, figure_name, plot_bars, plot_traces
from .report import GAITS, SINES, paper_row, results_markdown
from .track import DEFAULT_WARMUP_CYCLES, LOADS_KG, TrackSpec, track

__all__ = ["reproduce", "FIGURES", "ROLES", "PAPER_COLUMNS", "JSON_KEYS",
           "DEFAULT_WORKERS"]

#: Worker processes of a reproduce by default.
DEFAULT_WORKERS = 2
#: The plants of a worker's last runs, reused by its next ones on the same plant.
_PLANTS: dict = {}
#: Keys of the ``pamsim reproduce --json`` document (a contract).
JSON_KEYS = ("identification", "rows", "beyond_rows", "wall_s", "sim_s", "runs", "figures")

#: Figure keys and file names, after the paper's figures they stand for.
FIGURES = {"fig2": "fig2_identification.png", "fig4": "fig4_sines_noload.png",
           "fig5": "fig5_gait_noload.png", "fig6": "fig6_metrics_noload.png",
           "fig7": "fig7_sines_load.png", "fig8": "fig8_gait_load.png",
           "fig9": "fig9_metrics_load.png", **variants.FIGURES, **beyond.FIGURES}
#: The hand-written discussion that closes the report.
DISCUSSION_FILE = "results_discussion.md"
#: The laws in the paper's columns: law -> the keywords of its variant.
PAPER_COLUMNS = {"dfismc": {"variant": "delay"},
                 "dsmc": {"variant": "delay", "disturbance_observer": False}}
#: Every set of runs: role -> (gain set, law -> keywords over the gain set).
ROLES = {
    "paper": ("table3", PAPER_COLUMNS),
    "observer": ("table3", {"dsmc": {"variant": "delay"}}),
    "printed": ("table3", {law: {"variant": "paper"} for law in PAPER_LAW_NAMES}),
    "learning": ("table3", {law: {} for law in PAPER_LAW_NAMES}),
    "baseline": ("table3", {law: {} for law in BASELINE_NAMES}),
    "retuned": ("retuned", {law: {} for law in PAPER_LAW_NAMES}),
}


def _law_keys(controller: str, spec_gains: dict) -> dict[str, Any]:
    """What a row says about the law it ran: its variant and whether it had the
    disturbance observer (None for a law that has neither)."""
    if controller not in PAPER_LAW_NAMES:
        return {"variant": None, "disturbance_observer": None}
    return {"variant": spec_gains.get("variant", DEFAULT_VARIANT),
            "disturbance_observer": bool(spec_gains.get("disturbance_observer", True))}


def _run(args: tuple[TrackSpec, str | None]) -> tuple[dict, dict, dict]:
    """Worker: one run; returns its row, light columns for the figures and what it
    simulated (``sim_s`` with any warm-up [s], ``engine``)."""
    spec, rerun_dir = args
    res = track(spec, plants=_PLANTS)
    rec = res.record
    if rerun_dir is not None:
        path = recording_path(rerun_dir, spec.scenario, spec.load_kg,
                              f"{spec.controller}-{spec.gains_name}")
        log_run(rec, path=path, plant=res.plant)
    w = rec.meta["warmup_steps"]
    c = rec.columns
    per = cycle_rmste(c["ref_deg"][w:], c["y_deg"][w:], scenario(spec.scenario).steps(rec.ts, 1))
    row = {**res.document, **_law_keys(spec.controller, spec.gains), "gains": spec.gains_name,
           "warmup_cycles": spec.warmup_cycles, **learning_summary(per),
           "rmste_cycles_deg": per}
    keep = {k: v.astype(np.float32) for k, v in decimated(c).items()}  # what figures draw
    ran = {"sim_s": len(rec) * rec.ts, "engine": rec.meta.get("engine", "python")}
    return row, keep, ran


def _authority(load: float, params) -> tuple[dict, float, str]:
    """Worker: the authority of one load, its wall time [s] and what stepped it."""
    wall0 = time.perf_counter()
    native = []

    def run(plant, u):  # the native rig, noting whether it took the plant
        y = open_loop(plant, u)
        native.append(y is not None)
        return y

    amps = authority(load, params=params, open_loop=run)
    return amps, time.perf_counter() - wall0, "native" if all(native) else "python"


def _cell(args: tuple[int, TrackSpec]) -> tuple[float, dict]:
    """Worker: one validation cell that no run of the report's made; its RMSTE [deg] and
    what it simulated."""
    res = track(args[1], plants=_PLANTS)
    rec = res.record
    return res.rmste_deg, {"sim_s": len(rec) * rec.ts, "wall_s": res.document["wall_s"],
                           "engine": rec.meta.get("engine", "python")}


def _task(task: tuple) -> Any:
    """Worker: one experiment (run and fit), one run (:func:`_run`), one validation cell,
    the authority of one load, or figures (:func:`~.figures.draw_jobs`)."""
    kind, arg = task
    if kind == "experiment":
        return run_experiment(*arg)
    if kind == "run":
        return _run(arg)
    if kind == "cell":
        return _cell(arg)
    if kind == "authority":
        return _authority(*arg)
    return draw_jobs(arg)


def _task_name(task: tuple) -> str:
    kind, arg = task
    if kind == "experiment":
        return f"the identification experiment {arg[1].name}"
    if kind == "run":
        spec = arg[0]
        return (f"the run {spec.scenario}, {spec.load_kg:g} kg, {spec.controller} "
                f"({spec.gains_name})")
    if kind == "authority":
        return f"the authority with {arg[0]:g} kg"
    if kind == "cell":
        cell = validate.CELLS[arg[0]]
        return (f"the validation cell {cell.scenario}, {cell.load_kg:g} kg, "
                f"{cell.controller}")
    return "the figure " + ", ".join(figure_name(args) for _, args, _ in arg)


def _specs(model, cycles: int, warmup_cycles: int, params) -> list[tuple[str, TrackSpec]]:
    """Every role x scenario x load x law, in the report's order."""
    out = []
    for role, (gain_set, laws) in ROLES.items():
        for sid in SCENARIOS:
            for load in LOADS_KG:
                for law, extra in laws.items():
                    out.append((role, TrackSpec(
                        sid, law, load, cycles=cycles, warmup_cycles=warmup_cycles,
                        engine="auto", gains={**gains(law, gain_set), **extra},
                        gains_name=gain_set, model=model, params=params)))
    return out


def _collect(results) -> tuple[dict[str, list], dict]:
    """Rows per role (the paper's laws with the paper's numbers) and columns per
    (role, load, scenario, law)."""
    rows: dict[str, list] = {role: [] for role in ROLES}
    cols: dict = {}
    for role, spec, row, keep, _ in results:
        if spec.controller in PAPER_LAW_NAMES:
            row = {**row, **paper_row(spec.scenario, spec.controller, spec.load_kg)}
        rows[role].append(row)
        cols.setdefault(role, {}).setdefault(spec.load_kg, {}).setdefault(
            spec.scenario, {})[spec.controller] = keep
    return rows, cols


def _paper_figures(rows, cols, warm_s, img: Path) -> list[tuple]:
    """Figures 4-9 (the paper's columns) as ``(function, arguments, keywords)``."""
    figure_sets = (("fig4", "fig5", "fig6"), ("fig7", "fig8", "fig9"))  # no load, load
    laws = list(PAPER_COLUMNS)
    names = {"dfismc": "DFISMC (delay)", "dsmc": "DSMC (delay, no observer)"}
    groups = [(f"{law.upper()}, the paper" if src == "paper" else f"{names[law]}, pamsim",
               rows["paper"], law, "paper_" if src == "paper" else "",
               {"alpha": 0.35 if src == "paper" else 1.0})
              for law in reversed(laws) for src in ("paper", "pamsim")]  # DSMC first
    jobs = []
    for load, (fs, fg, fb) in zip(LOADS_KG, figure_sets, strict=True):
        label = "no load" if load == 0 else f"{load:g} kg load"
        for key, sids, what in ((fs, SINES, "Sines"), (fg, GAITS, "Knee gait pattern")):
            jobs.append((plot_traces, (cols["paper"][load], sids, img / FIGURES[key],
                                       f"{what}, {label}: the paper's columns", warm_s, laws,
                                       names), {}))
        jobs.append((plot_bars, (groups, SCENARIOS, load, (("mte_deg", "MTE [deg]"),
                                                           ("rmste_deg", "RMSTE [deg]")),
                                 img / FIGURES[fb], f"MTE and RMSTE, {label}: the paper's "
                                                    "laws, the paper's numbers and pamsim's"),
                         {}))
    return jobs


#: The figures by the roles whose runs they draw: each set is drawn, in the worker
#: pool, as soon as those runs are in (Figure 2 as soon as the experiments are).
_FIGURE_ROLES = (("paper", ("paper",)), ("variants", ("paper", "printed", "observer")),
                 ("beyond", ("paper", "observer", "learning", "baseline")))


def _figure_jobs(group: str, rows, cols, warm_s, img: Path, warmup_cycles: int) -> list:
    if group == "paper":
        return _paper_figures(rows, cols, warm_s, img)
    if group == "variants":
        return variants.figure_jobs(rows, cols, warm_s, img)
    rows = {**rows, "beyond": beyond.beyond_rows(rows)}
    return beyond.figure_jobs(rows, cols, warm_s, img, warmup_cycles)


class _Pipeline:
    """The tasks of a reproduce as their inputs come in (:meth:`more`, for
    :meth:`~pamsim.workers.WorkerPool.imap_unordered`): the experiments (the
    multisine first: its model starts the runs) and the authority, every run, and each
    set of figures once its runs are in, the validation's cells (those the report's runs
    do not make already) and its figure once they are in. ``tasks`` mirrors the pool's
    items."""

    def __init__(self, specs_of, params, rerun_dir, img: Path, warm_s, warmup_cycles: int,
                 pbar) -> None:
        exps = sorted(paper_experiments(), key=lambda e: e.name != CHOSEN_EXPERIMENT)
        factory = PlantFactory("mujoco", params=params)
        self.tasks = ([("experiment", (factory, e)) for e in exps]
                      + [("authority", (load, params)) for load in LOADS_KG])
        self.specs_of, self.rerun = specs_of, str(rerun_dir) if rerun_dir else None
        self.params = params
        self.img, self.warm_s, self.warmup_cycles, self.pbar = img, warm_s, warmup_cycles, pbar
        self.experiments: dict[str, Any] = {}
        self.plan: list = []
        self.index: dict[int, int] = {}
        self.done: dict[int, tuple] = {}  # plan index -> the run's (row, keep, ran)
        self.auth: dict[float, dict] = {}
        self.walls: dict[float, tuple] = {}
        self.drawn: set[str] = set()
        self.val_model = None
        self.cells: dict[int, int | None] = {}  # validation cell -> the plan run it reuses
        self.cell_out: dict[int, tuple] = {}  # validation cell -> its own (rmste, ran)
        self.val_doc: dict | None = None
        self.figure_cpu: dict[str, float] = {}  # figure file -> its drawing's CPU time [s]

    def more(self, i: int, out) -> list:
        """The tasks that the end of task ``i`` starts; its failure raised here."""
        task = self.tasks[i]
        if out.status == "raised":
            raise out.error
        if out.status != "done":
            raise WorkerLost(f"{_task_name(task)}: its worker process {out.detail}")
        kind, arg = task
        new = (self._experiment(out.value) if kind == "experiment" else
               self._ran(task, out.value) if kind == "run" else
               self._authority(arg[0], out.value) if kind == "authority" else
               self._cell_done(arg[0], out.value) if kind == "cell" else
               self.figure_cpu.update(out.value) or [])  # figures: what each cost
        self.tasks += new
        return new

    def _experiment(self, res) -> list:
        self.experiments[res.name] = res
        new = []
        if res.name == CHOSEN_EXPERIMENT:  # the design model: the runs can start
            self.plan = self.specs_of(res.fit.model)
            self.index = {id(spec): k for k, (_, spec) in enumerate(self.plan)}
            new += [("run", (spec, self.rerun)) for _, spec in self.plan]
            new += self._cells(res.fit.model)
        if len(self.experiments) == len(paper_experiments()):
            new += by_function([(plot_fits, (self.identification(),
                                              self.img / FIGURES["fig2"]), {})])
        return new

    def identification(self):
        """The Table 2 analogue, the experiments in their own order."""
        return report_from_fits(self.experiments[e.name] for e in paper_experiments())

    def _authority(self, load: float, value) -> list:
        self.auth[load], self.walls[load] = value[0], value[1:]
        return []

    def by_load(self) -> tuple[dict, dict]:
        """The authority and its (wall time, engine) per load, in the order of
        :data:`LOADS_KG` (not in the order their workers finished)."""
        return ({load: self.auth[load] for load in LOADS_KG},
                {load: self.walls[load] for load in LOADS_KG})

    def _ran(self, task, value) -> list:
        spec = task[1][0]
        self.done[self.index[id(spec)]] = value
        self.pbar.set_postfix_str(f"{spec.scenario} {spec.load_kg:g}kg {spec.controller}")
        self.pbar.update(1)
        new = []
        for group, roles in _FIGURE_ROLES:
            if group not in self.drawn and all(self._complete(r) for r in roles):
                self.drawn.add(group)
                rows, cols = _collect(self.results(roles))
                new += by_function(_figure_jobs(group, rows, cols, self.warm_s, self.img,
                                                 self.warmup_cycles))
        return new + self._validation()

    def _cells(self, model) -> list:
        """The validation's cells on the design ``model``: a report run with the same
        spec gives its RMSTE, the others are tasks of their own."""
        self.val_model, new = model, []
        for i, cell in enumerate(validate.CELLS):
            spec = validate.cell_spec(cell, self.params, model)
            self.cells[i] = next((k for k, (_, s) in enumerate(self.plan)
                                  if replace(spec, gains_name=s.gains_name) == s), None)
            if self.cells[i] is None:
                new.append(("cell", (i, spec)))
        return new

    def _cell_done(self, i: int, value) -> list:
        self.cell_out[i] = value
        return self._validation()

    def _validation(self) -> list:
        """The validation's figure, once every cell is in."""
        rmste = {i: self.cell_out[i][0] if k is None else self.done[k][0]["rmste_deg"]
                 for i, k in self.cells.items() if (k is None and i in self.cell_out)
                 or (k is not None and k in self.done)}
        if self.val_doc is not None or not self.cells or len(rmste) < len(self.cells):
            return []
        self.val_doc = validate.document([validate.cell_row(c, rmste[i]) for i, c in
                                          enumerate(validate.CELLS)], self.val_model)
        return by_function([(validate.plot, (self.val_doc, self.img / validate.FIGURE), {})])

    def validation_runs(self) -> list[dict[str, Any]]:
        """The validation's own runs (not the report's), as :func:`_runs` lists them."""
        out = []
        for i, (_, ran) in sorted(self.cell_out.items()):
            cell = validate.CELLS[i]
            out.append({"kind": "validation", "name": f"validation {cell.scenario} "
                        f"{cell.load_kg:g} kg {cell.controller}", **ran})
        return out

    def _complete(self, role: str) -> bool:
        return all(k in self.done for k, (r, _) in enumerate(self.plan) if r == role)

    def results(self, roles=tuple(ROLES)) -> list:
        """``(role, spec, row, keep, ran)`` of the finished runs of ``roles``, in plan order."""
        return [(role, spec, *self.done[k]) for k, (role, spec) in enumerate(self.plan)
                if role in roles and k in self.done]


def _run_all(specs_of, params, workers: int, rerun_dir, progress: bool, img: Path,
             warm_s, warmup_cycles: int) -> _Pipeline:
    """Identification, every run, the authority and the figures, on ``workers``
    processes that end with the command (Ctrl-C, SIGTERM); a task whose worker dies is
    one line naming it."""
    native_library()  # built (and said) once here, before the workers fork
    warmed()  # matplotlib imported once here too, not by each worker
    n_runs = len(specs_of(None))
    with WorkerPool(max(1, workers)) as pool, bar(n_runs, "reproduce", enabled=progress) as pbar:
        pipe = _Pipeline(specs_of, params, rerun_dir, img, warm_s, warmup_cycles, pbar)
        for _ in pool.imap_unordered(_task, list(pipe.tasks), more=pipe.more):
            pass
    return pipe


def _runs(ident, results, auth_walls: dict) -> list[dict[str, Any]]:
    """Every run reproduce made, in order: its name, simulated and wall time [s] and what
    stepped it (``"native"`` or ``"python"``)."""
    out = [{"kind": "identification", "name": e.name, "sim_s": e.sim_s, "wall_s": e.run_s,
            "engine": e.engine} for e in ident.experiments]
    for role, spec, row, _, ran in results:  # a warm-up is simulated too
        out.append({"kind": "tracking", "name": f"{role} {spec.scenario} {spec.load_kg:g} kg "
                                                f"{spec.controller}",
                    "sim_s": ran["sim_s"], "wall_s": row["wall_s"], "engine": ran["engine"]})
    for load, (wall, engine) in auth_walls.items():
        out.append({"kind": "authority", "name": f"authority {load:g} kg",
                    "sim_s": authority_sim_s(), "wall_s": wall, "engine": engine})
    return out


def reproduce(out_dir, *, workers: int = DEFAULT_WORKERS, cycles: int = DEFAULT_CYCLES,
              warmup_cycles: int = DEFAULT_WARMUP_CYCLES, rerun_dir=None,
              progress: bool = True, command: str = "pamsim reproduce",
              params=None) -> dict[str, Any]:
    """Run everything and write ``out_dir/results.md``, its figures and results.json.

    The folder is locked while it runs (:class:`pamsim.locks.FolderLock`: a second
    reproduction into it is refused, naming the first), and each file is written
    whole, through a temporary file.

    Parameters
    ----------
    out_dir : path-like
        The report's folder (created); figures go to ``out_dir/img``.
    workers : int
        Worker processes for the runs.
    cycles : int
        Reference cycles recorded and scored per run (Section 4.1: 10).
    warmup_cycles : int
        Cycles run first and left out of the metrics (default 0, the paper's protocol).
    rerun_dir : path-like, optional
        Save one rerun recording per run there.
    progress : bool
        Show a progress bar on a terminal.
    command : str
        The command the report says made it.
    params : PlantParams, optional
        Replaces the default plant, for the identification, every run and the
        authority.

    Returns
    -------
    dict
        The ``--json`` document (:data:`JSON_KEYS`): ``rows`` are the paper's columns
        (:data:`PAPER_COLUMNS`, Table 3 gains), each a track document with the paper's
        MTE and RMSTE; ``beyond_rows`` the learning law and the PI-Smith baseline, each
        with the memoryless law beside it. Every row carries ``variant``,
        ``disturbance_observer``, ``cycles``, ``warmup_cycles``,
        ``rmste_first_cycle_deg``, ``rmste_last5_deg`` and the per-cycle
        ``rmste_cycles_deg``. ``runs`` lists every run made (identification, tracking,
        authority, and the validation's cells that no tracking run made already) with
        its ``sim_s`` [s], ``wall_s`` [s] and ``engine``; ``sim_s`` is their sum and
        ``wall_s`` the whole command's [s]; ``figures`` each figure's file ``name`` and
        the ``cpu_s`` of its drawing [s]. results.json adds ``variant_rows`` (the
        printed law, DSMC with its observer), the retuned runs and the validation
        (:mod:`pamsim.studies.validate`), and leaves out ``runs`` and ``figures``.
    """
    with FolderLock(out_dir, "--out"):  # one reproduction into a folder at a time
        return _reproduce(Path(out_dir), workers, cycles, warmup_cycles, rerun_dir, progress,
                          command, params)


def _reproduce(out_dir: Path, workers: int, cycles: int, warmup_cycles: int, rerun_dir,
               progress: bool, command: str, params) -> dict[str, Any]:
    """:func:`reproduce` with ``out_dir`` locked."""
    wall0 = time.perf_counter()
    img = out_dir / "img"
    img.mkdir(parents=True, exist_ok=True)
    if rerun_dir is not None:
        Path(rerun_dir).mkdir(parents=True, exist_ok=True)
    tuned = load_tuned()
    warm_s = {sid: warmup_cycles * scenario(sid).period_s for sid in SCENARIOS}
    pipe = _run_all(lambda m: _specs(m, cycles, warmup_cycles, params), params, workers,
                    rerun_dir, progress, img, warm_s, warmup_cycles)
    ident, results, (auth, walls) = pipe.identification(), pipe.results(), pipe.by_load()
    runs = _runs(ident, results, walls) + pipe.validation_runs()
    rows, _ = _collect(results)
    rows["beyond"] = beyond.beyond_rows(rows)
    wall = time.perf_counter() - wall0
    meta = {"command": command, "version": __version__, "wall_s": wall, "workers": workers,
            "cycles": cycles, "warmup_cycles": warmup_cycles}
    figures = [{"name": n, "cpu_s": cpu} for n, cpu in sorted(pipe.figure_cpu.items())]
    return {**_write(out_dir, ident, rows, tuned, meta, auth, pipe.val_doc, runs),
            "figures": figures}


def _write(out_dir: Path, ident, rows, tuned, meta, auth, val_doc, runs) -> dict[str, Any]:
    """results.md and results.json of the runs and the validation (``val_doc``) and the
    ``--json`` document (``runs``: every run made)."""
    figures = {k: f"img/{v}" for k, v in FIGURES.items()}
    md = results_markdown(table2_markdown(ident), rows, tuned, meta, figures,
                          data_file(DISCUSSION_FILE).read_text(), auth)
    val_md = validate.section(val_doc)
    with replacing(own_file(out_dir / "results.md", "the report")) as tmp:
        tmp.write_text(md.rstrip("\n") + "\n\n" + val_md)
    sim_s = float(sum(r["sim_s"] for r in runs))
    doc = {"identification": ident.to_json_dict(), "rows": rows["paper"],
           "beyond_rows": rows["beyond"], "wall_s": meta["wall_s"], "sim_s": sim_s,
           "runs": runs}
    # the committed results hold no engine or per-run timing: those depend on the machine
    full = {**{k: v for k, v in doc.items() if k != "runs"},
            "variant_rows": rows["printed"] + rows["observer"],
            "retuned_rows": rows["retuned"],
            "retuned_gains": {k: tuned[k] for k in PAPER_LAW_NAMES}, "validation": val_doc}
    with replacing(own_file(out_dir / "results.json", "the report")) as tmp:
        tmp.write_text(json.dumps(full, indent=1) + "\n")
    return doc
