"""The printed law beside the law in the paper's columns, for the report of ``reproduce``.

The paper's laws as printed (``variant="paper"``, eqs. 16-21) cannot run with the
plant's 110 ms of dead time (docs/derivation.md, section 3); the paper's columns
hold them in the ``delay`` variant. This module writes, per load, the MTE, RMSTE and
chattering of the printed law, of the paper's columns and of DSMC with its
disturbance observer, and draws their figures: the tracking error per law and
variant, each row on its own scale, and the RMSTE and chattering as bars.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..plotting import GRID, SHADE, STYLE, laid_out, margins, rescaled, save, subplots
from ..trajectories import SCENARIOS
from .figures import decimated, find, plot_bars, time_label
from .track import LOADS_KG

__all__ = ["COLUMNS", "FIGURES", "markdown", "figures", "figure_jobs", "plot_errors"]

#: The columns of the section's tables: label, role of the rows, law (the paper's
#: numbers are the role None).
COLUMNS = (("DSMC paper", None, "dsmc"), ("DSMC printed", "printed", "dsmc"),
           ("DSMC delay, no observer", "paper", "dsmc"),
           ("DSMC delay + observer", "observer", "dsmc"), ("DFISMC paper", None, "dfismc"),
           ("DFISMC printed", "printed", "dfismc"), ("DFISMC delay", "paper", "dfismc"))
#: Figure keys and file names: errors per law and variant and bars, per load.
FIGURES = {"figv0": "figv_errors_noload.png", "figv1": "figv_errors_load.png",
           "figb0": "figv_bars_noload.png", "figb1": "figv_bars_load.png"}
#: The error rows of the figure: label, role, law.
_ERROR_ROWS = (("DFISMC printed", "printed", "dfismc"), ("DSMC printed", "printed", "dsmc"),
               ("DFISMC delay", "paper", "dfismc"), ("DSMC delay, no observer", "paper", "dsmc"),
               ("DSMC delay + observer", "observer", "dsmc"))


def _table(rows: Mapping[str, Sequence[Mapping[str, Any]]], load: float, metric: str
           ) -> list[str]:
    cols = [c for c in COLUMNS if c[1] is not None or metric != "chatter_mpa_s"]
    out = ["| scenario | " + " | ".join(c[0] for c in cols) + " |",
           "|---|" + "---|" * len(cols)]
    for sid in SCENARIOS:
        cells = [f"{find(rows['paper'], sid, law, load)['paper_' + metric]:.2f}" if role is None
                 else f"{find(rows[role], sid, law, load)[metric]:.2f}"
                 for _, role, law in cols]
        out.append(f"| {sid} | " + " | ".join(cells) + " |")
    return out


def markdown(rows: Mapping[str, Sequence[Mapping[str, Any]]], figures: Mapping[str, str]
             ) -> str:
    """The section: per load, MTE, RMSTE and chattering of the printed law, the paper's
    columns and DSMC with its observer, the paper's numbers beside them, two figures."""
    lines = ["## The printed law beside the paper's columns", "",
             "Table 3 gains. *printed*: the law as printed (`variant=\"paper\"`: the "
             "observer of eqs. 16-17, eq. 21 solved for the next sample as if there were no "
             "dead time); *delay*: the law of the paper's columns above; DSMC *+ observer*: "
             "the delay DSMC with DFISMC's disturbance observer (docs/derivation.md, "
             "sections 3, 4 and 6). MTE and RMSTE in degrees, chattering in MPa/s.", ""]
    for i, load in enumerate(LOADS_KG):
        label = "Without load (Table 4)" if load == 0 else f"With {load:g} kg (Table 5)"
        lines += [f"### {label}", "", "MTE:", "", *_table(rows, load, "mte_deg"), "",
                  "RMSTE:", "", *_table(rows, load, "rmste_deg"), "",
                  "Chattering:", "", *_table(rows, load, "chatter_mpa_s"), "",
                  f"![Tracking error per law and variant, {label}]({figures[f'figv{i}']})", "",
                  f"![RMSTE and chattering per law and variant, {label}]"
                  f"({figures[f'figb{i}']})", ""]
    return "\n".join(lines)


def _errors_layout(series, warm_s: Mapping[str, float]):
    """The figure of :func:`plot_errors` with its lines (drawn from ``series``, the first
    data), axes and texts: ``(figure, lines)``."""
    n = len(SCENARIOS)
    fig, axes = subplots(len(_ERROR_ROWS), n, figsize=(3.4 * n, 1.75 * len(_ERROR_ROWS)),
                         sharex="col", sharey="row")
    lines = []
    for i, j, law, x, y in series:
        sid = list(SCENARIOS)[j]
        ax = axes[i, j]
        lines += ax.plot(x, y, **{**STYLE[law], "ls": "-", "lw": 0.8})
        if warm_s[sid] > 0:
            ax.axvspan(0.0, warm_s[sid], color=SHADE, lw=0)
        ax.grid(**GRID)
        ax.tick_params(labelsize=7)
        if i == 0:
            ax.set_title(sid, fontsize=9)
    for i, (label, _, _) in enumerate(_ERROR_ROWS):
        axes[i, 0].set_ylabel(f"{label}\nerror [deg]", fontsize=7)
    for j in range(n):
        axes[-1, j].set_xlabel(time_label(warm_s[list(SCENARIOS)[j]]) if j == 0 else "time [s]",
                               fontsize=7)
    margins(fig, left=0.85, bottom=0.5, top=0.55, hspace=0.25, wspace=0.12)
    return fig, lines


def plot_errors(cols: Mapping[str, Mapping], load: float, path, title: str,
                warm_s: Mapping[str, float]) -> None:
    """Tracking error per scenario (columns) for each law and variant (rows); each row
    has its own scale, so the printed law's tens of degrees and the delay law's few
    are both read in full. ``cols[role][load][sid][law]`` holds the run's columns.
    Laid out once a process for a warm-up (:func:`pamsim.plotting.laid_out`)."""
    series = []
    for i, (_, role, law) in enumerate(_ERROR_ROWS):
        for j, sid in enumerate(SCENARIOS):
            c = decimated(cols[role][load][sid][law])
            series.append((i, j, law, c["err_t_s"], c["err_deg"]))
    key = ("errors", tuple(warm_s[sid] for sid in SCENARIOS))
    fig, lines = laid_out(key, lambda: _errors_layout(series, warm_s))
    for line, (*_, x, y) in zip(lines, series, strict=True):
        line.set_data(x, y)
    rescaled(fig.axes)
    fig.suptitle(title)
    save(fig, path, keep=True)


def figure_jobs(rows, cols, warm_s: Mapping[str, float], img: Path) -> list[tuple]:
    """The section's figures, per load, as ``(function, arguments, keywords)`` (to be
    drawn anywhere: in the worker pool of reproduce)."""
    groups = [(label, rows["paper"] if role is None else rows[role], law,
               "paper_" if role is None else "", _BAR_STYLE[role])
              for label, role, law in COLUMNS]
    jobs = []
    for i, load in enumerate(LOADS_KG):
        label = "no load" if load == 0 else f"{load:g} kg load"
        errors = {role: {load: cols[role][load]} for role in {r for _, r, _ in _ERROR_ROWS}}
        jobs.append((plot_errors, (errors, load, img / FIGURES[f"figv{i}"],
                                   f"Tracking error per law and variant, {label} (each row "
                                   f"on its own scale)", warm_s), {}))
        jobs.append((plot_bars, (groups, SCENARIOS, load, (("rmste_deg", "RMSTE [deg]"),
                                                           ("chatter_mpa_s",
                                                            "chattering [MPa/s]")),
                                 img / FIGURES[f"figb{i}"],
                                 f"RMSTE and chattering per law and variant, {label}"),
                     {"log": True}))
    return jobs


def figures(rows, cols, warm_s: Mapping[str, float], img: Path) -> None:
    """The section's figures, per load."""
    for fn, args, kwargs in figure_jobs(rows, cols, warm_s, img):
        fn(*args, **kwargs)


#: Bars of each role: the paper's numbers faint, the printed law hatched, the DSMC
#: with the observer dotted.
_BAR_STYLE = {None: {"alpha": 0.3}, "printed": {"alpha": 0.55, "hatch": "//"},
              "paper": {"alpha": 1.0}, "observer": {"alpha": 0.75, "hatch": ".."}}
