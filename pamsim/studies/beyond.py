"""Beyond the paper: pamsim's learning law and the PI-Smith baseline in the report.

The default ``repetitive`` variant of both laws learns the part of the disturbance
that repeats with the reference (docs/derivation.md, section 5); it is not the
paper's law, so it is scored here, beside the memoryless ``delay`` law of the same
surface on the same plant, and never in the paper's columns. Each row gives the
RMSTE over the recorded cycles, in the first cycle and over the last five; the
learning curve is the RMSTE cycle by cycle.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..laws import BASELINE_NAMES
from ..metrics import LAST_CYCLES
from ..plotting import GRID, LABELS, STYLE, figure_legend, margins, plain_log_axis, save, subplots
from ..trajectories import SCENARIOS
from .figures import find, plot_traces
from .track import LOADS_KG

__all__ = ["FIGURES", "LEARNING_TARGETS", "MEMORYLESS", "beyond_rows", "learning_targets",
           "markdown", "figures", "figure_jobs", "plot_curves"]

#: Figure keys and file names: the learning curves (both loads) and the traces per load.
FIGURES = {"figl": "figl_learning_curves.png", "figl0": "figl_traces_noload.png",
           "figl1": "figl_traces_load.png"}
#: Where the memoryless law of each learning law is: the role of its rows.
MEMORYLESS = {"dfismc": "paper", "dsmc": "observer"}
#: The learning law's targets against the memoryless law on the same plant, from the
#: start: key, what it checks, in how many of the twelve rows it must hold.
LEARNING_TARGETS = (
    ("never_worse", "RMSTE <= the memoryless law's", 12),
    ("rmste_le_0_6x", "RMSTE <= 0.6 x the memoryless law's", 10),
    ("last5_le_0_35x", f"RMSTE over the last {LAST_CYCLES} cycles <= 0.35 x the memoryless "
                       "law's", 10),
)
_KEYS = ("rmste_deg", "rmste_first_cycle_deg", "rmste_last5_deg", "rmste_cycles_deg")


def beyond_rows(rows: Mapping[str, Sequence[Mapping[str, Any]]]) -> list[dict[str, Any]]:
    """The learning law's rows, each with its memoryless law's figures beside it
    (``memoryless_*``), then the baseline's (``memoryless_*`` None)."""
    out = []
    for r in rows["learning"]:
        m = find(rows[MEMORYLESS[r["controller"]]], r["scenario"], r["controller"],
                 r["load_kg"])
        out.append({**r, **{f"memoryless_{k}": m[k] for k in _KEYS}})
    for r in rows["baseline"]:
        out.append({**r, **{f"memoryless_{k}": None for k in _KEYS}})
    return out


def learning_targets(rows: Sequence[Mapping[str, Any]], law: str) -> dict[str, list]:
    """Per scenario x load pair, whether each of :data:`LEARNING_TARGETS` holds for
    ``law``'s learning rows (from :func:`beyond_rows`)."""
    pairs = [(s, ld) for ld in LOADS_KG for s in SCENARIOS]
    out: dict[str, list] = {"pairs": pairs, **{k: [] for k, _, _ in LEARNING_TARGETS}}
    for sid, load in pairs:
        r = find(rows, sid, law, load)
        ten, last = r["rmste_deg"] / r["memoryless_rmste_deg"], \
            r["rmste_last5_deg"] / r["memoryless_rmste_last5_deg"]
        out["never_worse"].append(ten <= 1.0)
        out["rmste_le_0_6x"].append(ten <= 0.6)
        out["last5_le_0_35x"].append(last <= 0.35)
    return out


def _cell(r: Mapping[str, Any], keys) -> str:
    return " / ".join(f"{r[k]:.2f}" for k in keys)


def _table(rows, load: float) -> list[str]:
    three = ("rmste_deg", "rmste_first_cycle_deg", "rmste_last5_deg")
    out = ["| scenario | DFISMC learning | DFISMC memoryless | ratio | DSMC learning | "
           "DSMC memoryless | ratio | PI-Smith |", "|---|---|---|---|---|---|---|---|"]
    for sid in SCENARIOS:
        cells = []
        for law in ("dfismc", "dsmc"):
            r = find(rows, sid, law, load)
            m = {k: r[f"memoryless_{k}"] for k in three}
            cells += [_cell(r, three), _cell(m, three),
                      f"{r['rmste_deg'] / m['rmste_deg']:.2f} / "
                      f"{r['rmste_last5_deg'] / m['rmste_last5_deg']:.2f}"]
        cells += [_cell(find(rows, sid, b, load), three) for b in BASELINE_NAMES]
        out.append(f"| {sid} | " + " | ".join(cells) + " |")
    return out


def _targets_md(rows) -> list[str]:
    per = {law: learning_targets(rows, law) for law in ("dfismc", "dsmc")}
    lines = ["| target (from the start, same plant) | DFISMC learning | verdict | "
             "DSMC learning |", "|---|---|---|---|"]
    for key, what, need in LEARNING_TARGETS:
        got = {law: sum(t[key]) for law, t in per.items()}
        lines.append(f"| {what} in >= {need} of 12 | {got['dfismc']} of 12 | "
                     f"{'met' if got['dfismc'] >= need else 'missed'} | {got['dsmc']} of 12 |")
    misses = []
    for key, what, _ in LEARNING_TARGETS:
        got = []
        for ok, (sid, load) in zip(per["dfismc"][key], per["dfismc"]["pairs"], strict=True):
            r = find(rows, sid, "dfismc", load)
            ratio = (r["rmste_last5_deg"] / r["memoryless_rmste_last5_deg"]
                     if key.startswith("last5") else r["rmste_deg"] / r["memoryless_rmste_deg"])
            if not ok:
                got.append(f"{sid} {load:g} kg ({ratio:.2f} x)")
        if got:
            misses.append(f"- {what}: " + "; ".join(got))
    if misses:
        lines += ["", "DFISMC's rows that miss:", "", *misses]
    return lines


def markdown(rows: Sequence[Mapping[str, Any]], figures: Mapping[str, str]) -> str:
    """The section "Beyond the paper" (without the retuned gains, which follow it)."""
    lines = [
        "## Beyond the paper: the learning law and PI-Smith", "",
        "Not the paper's laws and not in its columns. The *learning law* is pamsim's "
        "default variant (`repetitive`, docs/derivation.md, section 5) of both laws, "
        "Table 3 gains: the delay law plus a memory of the disturbance over the "
        "reference's period, learnt cycle by cycle; the *memoryless* law beside it is the "
        "`delay` variant of the same surface with its disturbance observer (for DFISMC, "
        "the paper's column above). PI-Smith is the standard dead-time baseline: a PI on "
        "a Smith predictor of the same design model with feedforward from the previewed "
        "reference, gains by the SIMC rule (`controllers/smith.py`). Scored as the "
        "paper's columns; each cell is RMSTE over the recorded cycles / in the first "
        f"cycle / over the last {LAST_CYCLES} [deg], each ratio the learning law's over the "
        f"memoryless law's, over the recorded cycles / over the last {LAST_CYCLES}.", ""]
    for load in LOADS_KG:
        lines += ["Without load:" if load == 0 else f"With {load:g} kg:", "",
                  *_table(rows, load), ""]
    lines += ["Targets of the learning law against the memoryless law:", "",
              *_targets_md(rows), "",
              f"![Learning curves]({figures['figl']})", "",
              f"![Tracking error beyond the paper, no load]({figures['figl0']})", "",
              f"![Tracking error beyond the paper, 2.5 kg]({figures['figl1']})", ""]
    return "\n".join(lines)


def plot_curves(rows: Sequence[Mapping[str, Any]], path, warmup_cycles: int = 0) -> None:
    """RMSTE cycle by cycle, a panel per scenario and load: the learning laws, their
    memoryless laws and PI-Smith."""
    fig, axes = subplots(len(LOADS_KG), len(SCENARIOS), figsize=(17, 6.4), sharex=True)
    for i, load in enumerate(LOADS_KG):
        for j, sid in enumerate(SCENARIOS):
            ax = axes[i, j]
            for law in ("dfismc", "dsmc"):
                r = find(rows, sid, law, load)
                n = np.arange(1, len(r["rmste_cycles_deg"]) + 1)
                ax.plot(n, r["memoryless_rmste_cycles_deg"], marker=".", ms=4, alpha=0.55,
                        label=f"{LABELS[law]} memoryless", **{**STYLE[law], "ls": ":"})
                ax.plot(n, r["rmste_cycles_deg"], marker="o", ms=3,
                        label=f"{LABELS[law]} learning", **{**STYLE[law], "ls": "-"})
            for b in BASELINE_NAMES:
                r = find(rows, sid, b, load)
                ax.plot(n, r["rmste_cycles_deg"], marker="s", ms=3, label=LABELS.get(b, b),
                        **STYLE[b])
            plain_log_axis(ax)
            ax.set_xticks(n)
            ax.set_title(f"{sid}, {'no load' if load == 0 else f'{load:g} kg'}", fontsize=9)
            ax.grid(which="both", **GRID)
            ax.tick_params(labelsize=7)
        axes[i, 0].set_ylabel("RMSTE of the cycle [deg]", fontsize=8)
    first = "cycle 1 starts at t = 0" if warmup_cycles == 0 else \
        f"cycle 1 starts after {warmup_cycles} warm-up cycle(s)"
    for ax in axes[-1]:
        ax.set_xlabel(f"cycle ({first})" if ax is axes[-1, 0] else "cycle", fontsize=7)
    fig.suptitle("Learning curves: RMSTE of each recorded cycle")
    figure_legend(fig, axes, ncol=5)
    margins(fig, left=0.75, bottom=0.5, top=0.95, hspace=0.35, wspace=0.25)
    save(fig, path)


def figure_jobs(rows, cols, warm_s: Mapping[str, float], img: Path, warmup_cycles: int = 0
                ) -> list[tuple]:
    """The learning curves and, per load, the tracking error of the learning laws (the
    memoryless law in grey behind) and of PI-Smith, as ``(function, arguments,
    keywords)`` (to be drawn anywhere: in the worker pool of reproduce)."""
    jobs = [(plot_curves, (rows["beyond"], img / FIGURES["figl"], warmup_cycles), {})]
    laws = ["dfismc", "dsmc", *BASELINE_NAMES]
    names = {"dfismc": "DFISMC learning", "dsmc": "DSMC learning"}
    for i, load in enumerate(LOADS_KG):
        runs = {sid: {**cols["learning"][load][sid], **cols["baseline"][load][sid]}
                for sid in SCENARIOS}
        behind = {sid: {law: cols[MEMORYLESS[law]][load][sid][law] for law in MEMORYLESS}
                  for sid in SCENARIOS}
        label = "no load" if load == 0 else f"{load:g} kg load"
        jobs.append((plot_traces, (runs, list(SCENARIOS), img / FIGURES[f"figl{i}"],
                                   f"Beyond the paper, {label}: the learning laws (their "
                                   "memoryless law in grey) and PI-Smith", warm_s, laws,
                                   names), {"behind": behind}))
    return jobs


def figures(rows, cols, warm_s: Mapping[str, float], img: Path, warmup_cycles: int = 0) -> None:
    """The learning curves and, per load, the tracking error of the learning laws (the
    memoryless law in grey behind) and of PI-Smith."""
    for fn, args, kwargs in figure_jobs(rows, cols, warm_s, img, warmup_cycles):
        fn(*args, **kwargs)

