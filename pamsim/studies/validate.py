"""Closed-loop validation of the plant against the paper's Tables 4 and 5.

The testbed's claim made measurable: the paper's two laws, as the testbed runs them
without learning (``variant="delay"``: the dead-time observer, its reaching factor
and poles as they are, Table 3 gains), designed on the SOPDT model identified from
the plant's own multisine (eq. 5), track every scenario with and without the 2.5 kg
load, scored over ten cycles from the start as Section 4.1 scored the rig. Each of
the 24 cells (6 scenarios x 2 loads x 2 laws) is set beside the paper's RMSTE.

The plant's calibration (``pamsim plant fit``) may use Table 4's DSMC column (six
cells, no load): those are the *calibration* cells. Every other figure of Tables 4
and 5 is *held out*, and the targets (:data:`TARGETS`) are counted on held-out cells
only, except the ranking, which compares the two laws row by row as the paper did.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import paper_data
from ..fmi.native import native_library
from ..laws import table3_gains
from ..plant.params import PlantParams
from ..plotting import margins, plain_log_axis, save, subplots
from ..trajectories import SCENARIOS
from ..workers import WorkerPool
from .track import LOADS_KG, TrackSpec, design_model, track

__all__ = ["validate", "run_cells", "calibration_rmste", "targets", "markdown", "plot",
           "report_part", "section", "document", "cell_spec", "cell_row", "Cell", "CELLS",
           "LAW_LABELS", "CALIBRATION_ROLE", "HELD_OUT_ROLE", "VARIANT",
           "CYCLES", "WARMUP_CYCLES", "LAWS", "CELL_KEYS", "FIGURE", "TARGETS"]

#: The laws of Tables 4 and 5, in their column order. Both run with the same
#: dead-time disturbance observer (the delay variant's), DSMC with its sign-function
#: surface: the report's paper column runs DSMC without the observer instead
#: (docs/results.md); the calibration and these cells use the one law throughout.
LAWS = ("dsmc", "dfismc")
#: How the laws are named in the table and the figure.
LAW_LABELS = {"dsmc": "DSMC + observer", "dfismc": "DFISMC"}
#: The variant the validation runs: the memoryless dead-time law (docs/derivation.md).
VARIANT = "delay"
#: Recorded cycles and warm-up cycles (Section 4.1: ten cycles from the start).
CYCLES, WARMUP_CYCLES = 10, 0
#: What a cell is to the calibration.
CALIBRATION_ROLE, HELD_OUT_ROLE = "calibration", "held out"
#: Keys of each cell of the ``--json`` document (a contract).
CELL_KEYS = ("scenario", "load_kg", "controller", "plant_rmste_deg", "paper_rmste_deg",
             "ratio", "role")
#: The figure's file name.
FIGURE = "fig_validation.png"
#: Targets on the held-out cells: key, what it counts, how many it needs.
TARGETS = (
    ("dfismc_0.67_1.5", "DFISMC RMSTE within 0.67-1.5x the paper's", 8, 12),
    ("dfismc_2x", "DFISMC RMSTE within 2x the paper's (0.5-2x)", 12, 12),
    ("dsmc_load_2x", "DSMC RMSTE with the load within 2x the paper's", 5, 6),
    ("ranking", "DFISMC below DSMC (the paper's ranking), rows", 10, 12),
)


@dataclass(frozen=True)
class Cell:
    """One cell of Tables 4/5: a scenario, a load, a law."""

    scenario: str
    load_kg: float
    controller: str

    @property
    def role(self) -> str:
        """Calibration (Table 4's DSMC column, no load) or held out."""
        return (CALIBRATION_ROLE if self.controller == "dsmc" and self.load_kg == 0.0
                else HELD_OUT_ROLE)

    @property
    def paper_rmste_deg(self) -> float:
        table = paper_data.TABLE4 if self.load_kg == 0.0 else paper_data.TABLE5
        return table[self.scenario][self.controller]["rmste_deg"]


#: Every cell, in the tables' order: scenario, then load, then law.
CELLS = tuple(Cell(sid, load, law) for sid in SCENARIOS for load in LOADS_KG for law in LAWS)


def cell_spec(cell: Cell, params, model, engine: str = "auto") -> TrackSpec:
    """The run of one cell (what :func:`run_cells` runs, for a caller's own pool)."""
    gains = table3_gains(cell.controller)
    return TrackSpec(cell.scenario, cell.controller, cell.load_kg, cycles=CYCLES,
                     warmup_cycles=WARMUP_CYCLES, params=params, model=model, engine=engine,
                     gains={**gains, "variant": VARIANT}, gains_name=f"table3-{VARIANT}")


def _run(spec: TrackSpec) -> float:
    return track(spec).rmste_deg


def run_cells(params: PlantParams | None = None, model=None, cells: Iterable[Cell] = CELLS,
              engine: str = "auto", map_fn: Callable = map) -> list[dict[str, Any]]:
    """Run ``cells`` on the plant; one row per cell (keys :data:`CELL_KEYS`).

    Parameters
    ----------
    params : PlantParams, optional
        The MuJoCo plant (defaults if omitted).
    model : SOPDTModel, optional
        The design model; by default the plant's own multisine model.
    cells : iterable of Cell
    engine : {"auto", "python", "native"}
        How the runs are stepped (:class:`~pamsim.studies.track.TrackSpec`).
    map_fn : callable
        ``map`` or a pool's ``map``, to run the cells in parallel.
    """
    cells = list(cells)
    model = model if model is not None else design_model("mujoco", params)
    rmste = list(map_fn(_run, [cell_spec(c, params, model, engine) for c in cells]))
    return [cell_row(c, r) for c, r in zip(cells, rmste, strict=True)]


def calibration_rmste(params: PlantParams, model) -> dict[str, float]:
    """The calibration cells' RMSTE [deg] by scenario: DSMC without load, on ``model``.

    What ``pamsim plant fit`` hands to :func:`pamsim.calibration.evidence.calibrate`."""
    cells = [c for c in CELLS if c.role == CALIBRATION_ROLE]
    return {row["scenario"]: row["plant_rmste_deg"]
            for row in run_cells(params, model, cells, engine="auto")}


def _within(ratio: float, lo: float, hi: float) -> bool:
    return lo <= ratio <= hi


def targets(rows: list[dict[str, Any]]) -> list[tuple[str, str, str, bool]]:
    """``(target, wanted, plant, met)`` of :data:`TARGETS` over validation rows."""
    held = [r for r in rows if r["role"] == HELD_OUT_ROLE]
    dfi = [r["ratio"] for r in held if r["controller"] == "dfismc"]
    dsl = [r["ratio"] for r in held if r["controller"] == "dsmc" and r["load_kg"] > 0]
    by_row: dict[tuple, dict[str, float]] = {}
    for r in rows:
        by_row.setdefault((r["scenario"], r["load_kg"]), {})[r["controller"]] = \
            r["plant_rmste_deg"]
    counts = {
        "dfismc_0.67_1.5": (sum(_within(q, 0.67, 1.5) for q in dfi), len(dfi)),
        "dfismc_2x": (sum(_within(q, 0.5, 2.0) for q in dfi), len(dfi)),
        "dsmc_load_2x": (sum(_within(q, 0.5, 2.0) for q in dsl), len(dsl)),
        "ranking": (sum(v["dfismc"] < v["dsmc"] for v in by_row.values()), len(by_row)),
    }
    out = []
    for key, what, need, of in TARGETS:
        got, n = counts[key]
        out.append((what, f">= {need} of {of}", f"{got} of {n}", got >= need and n == of))
    return out


def validate(params: PlantParams | None = None, *, engine: str = "auto",
             map_fn: Callable | None = None, workers: int = 1, png=None) -> dict[str, Any]:
    """The validation document: every cell, the targets and the design model.

    Parameters
    ----------
    params : PlantParams, optional
        The plant (default: the documented one).
    engine : str
        The loop that runs each cell (:class:`~pamsim.studies.track.TrackSpec`'s:
        ``"auto"``, ``"python"`` or ``"native"``).
    map_fn : callable, optional
        ``map`` over the cells (a pool's); default: ``workers`` processes of their own.
    workers : int
        Worker processes when no ``map_fn`` is given (1: this process).
    png : path-like, optional
        Also draw plant against paper RMSTE for every cell there (:func:`plot`).

    Returns
    -------
    dict
        ``{"cells", "targets", "design_model", "protocol"}``: one row per cell with
        :data:`CELL_KEYS` (RMSTE [deg], load [kg]), the targets on the held-out cells,
        the design model's coefficients and figures (dead time [samples], DC gain
        [deg/MPa], natural frequency [rad/s]) and the protocol.

    Examples
    --------
    >>> from pamsim.studies.validate import CELLS
    >>> len(CELLS), sum(c.role == "calibration" for c in CELLS)
    (24, 6)
    """
    if map_fn is None and workers > 1:
        if engine != "python":
            native_library()  # built (and said) once here, before the workers fork
        with WorkerPool(workers) as pool:  # ends its workers however the command ends
            return validate(params, engine=engine, map_fn=pool.map, png=png)
    doc = _document(params, engine, map_fn or map)
    if png is not None:
        plot(doc, png)
    return doc


def _document(params, engine: str, map_fn: Callable) -> dict[str, Any]:
    model = design_model("mujoco", params)
    return document(run_cells(params, model, CELLS, engine, map_fn), model)


def cell_row(cell: Cell, rmste_deg: float) -> dict[str, Any]:
    """One cell's row (keys :data:`CELL_KEYS`) from its run's RMSTE [deg]."""
    return {"scenario": cell.scenario, "load_kg": cell.load_kg, "controller": cell.controller,
            "plant_rmste_deg": rmste_deg, "paper_rmste_deg": cell.paper_rmste_deg,
            "ratio": rmste_deg / cell.paper_rmste_deg, "role": cell.role}


def document(rows: list[dict[str, Any]], model) -> dict[str, Any]:
    """The validation document of the cells' ``rows`` on the design ``model``."""
    return {"cells": rows,
            "targets": [{"target": n, "wanted": w, "plant": g, "met": ok}
                        for n, w, g, ok in targets(rows)],
            "design_model": {"a1": model.a1, "a2": model.a2, "b1": model.b1,
                             "b2": model.b2, "d": model.d, "dc_gain": model.dc_gain,
                             "wn": model.wn, "zeta": model.zeta},
            "protocol": {"variant": VARIANT, "gains": "table3", "cycles": CYCLES,
                         "warmup_cycles": WARMUP_CYCLES}}


def markdown(doc: dict[str, Any], figure: str | None = None) -> str:
    """The validation as Markdown: the 24 cells, the targets, the figure."""
    lines = ["| scenario | load | law | plant RMSTE [deg] | paper RMSTE [deg] | ratio | |",
             "|---|---|---|---|---|---|---|"]
    for r in doc["cells"]:
        lines.append(f"| {r['scenario']} | {r['load_kg']:g} kg | {LAW_LABELS[r['controller']]} | "
                     f"{r['plant_rmste_deg']:.2f} | {r['paper_rmste_deg']:.2f} | "
                     f"{r['ratio']:.2f} | {r['role']} |")
    lines += ["", "| target (held-out cells) | wanted | plant | |", "|---|---|---|---|"]
    lines += [f"| {t['target']} | {t['wanted']} | {t['plant']} | "
              f"{'met' if t['met'] else 'missed'} |" for t in doc["targets"]]
    if figure:
        lines += ["", f"![Plant against paper RMSTE, every cell]({figure})"]
    return "\n".join(lines) + "\n"


def plot(doc: dict[str, Any], path) -> None:
    """Plant against paper RMSTE for every cell (log axes), calibration cells marked."""
    fig, axes = subplots(figsize=(6.4, 5.6))
    ax = axes[0, 0]
    values = [v for r in doc["cells"] for v in (r["plant_rmste_deg"], r["paper_rmste_deg"])]
    lim = (min(values) / 1.3, max(values) * 1.3)
    for k, style in ((1.0, "-"), (1.5, ":"), (2.0, "--")):
        for q in {k, 1.0 / k if k != 1.5 else 0.67}:
            ax.plot(lim, [q * lim[0], q * lim[1]], style, color="0.6", lw=0.8)
    marks = {("dfismc", 0.0): ("o", "tab:blue"), ("dfismc", 2.5): ("s", "tab:blue"),
             ("dsmc", 0.0): ("o", "tab:red"), ("dsmc", 2.5): ("s", "tab:red")}
    for (law, load), (marker, color) in marks.items():
        cells = [r for r in doc["cells"] if r["controller"] == law and r["load_kg"] == load]
        cal = cells[0]["role"] == CALIBRATION_ROLE
        ax.scatter([r["paper_rmste_deg"] for r in cells], [r["plant_rmste_deg"] for r in cells],
                   marker=marker, s=48, edgecolors=color, linewidths=1.5,
                   facecolors="none" if cal else color,
                   label=f"{LAW_LABELS[law]}, {load:g} kg" + (" (calibration)" if cal else ""))
    plain_log_axis(ax, "both")
    ax.set(xlim=lim, ylim=lim, xlabel="paper RMSTE [deg]", ylabel="plant RMSTE [deg]",
           title="Plant against the paper (delay law, Table 3 gains, 10 cycles)")
    ax.text(0.05, 0.95, "lines: 1x, 0.67x and 1.5x, 0.5x and 2x", transform=ax.transAxes,
            va="top", fontsize=8, color="0.4")
    ax.legend(loc="lower right", fontsize=8)
    margins(fig, left=0.75, bottom=0.6, top=0.4)
    save(fig, path)


def report_part(img_dir, params: PlantParams | None = None, map_fn: Callable = map,
                figure_prefix: str = "img") -> tuple[str, dict[str, str], dict[str, Any]]:
    """What ``pamsim reproduce`` adds: its Markdown section, its figure (written into
    ``img_dir``, named for the report as ``figure_prefix/FIGURE``) and its JSON part."""
    doc = validate(params, map_fn=map_fn)
    plot(doc, Path(img_dir) / FIGURE)
    return section(doc, figure_prefix), {"figval": f"{figure_prefix}/{FIGURE}"}, doc


def section(doc: dict[str, Any], figure_prefix: str = "img") -> str:
    """The report's Markdown section for ``doc``, its figure as ``figure_prefix/FIGURE``."""
    return ("## Closed-loop validation\n\nThe paper's laws without learning (`variant="
            "\"delay\"`, Table 3 gains), designed on the plant's own multisine model, "
            "scored over ten cycles from the start (`pamsim validate`). Both run with the "
            "delay variant's disturbance observer, DSMC too (the paper's columns above run "
            "the conventional DSMC without it): the plant's calibration used Table 4's DSMC "
            "column with this law, and every other cell is held out (docs/plant.md).\n\n"
            + markdown(doc, f"{figure_prefix}/{FIGURE}"))
