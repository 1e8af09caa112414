"""The figures of ``pamsim reproduce`` and ``pamsim track --plot``: time traces and bars.

Every trace starts at t = 0, the start of the run; a warm-up (when one was asked for)
is shaded and named on the time axis, so the reader sees where scoring starts. Each
law's tracking error has its own row of panels, and each figure has one legend,
outside the data. Style, resolution and saving are :mod:`pamsim.plotting`'s.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..plotting import (
    GRID,
    LABELS,
    SHADE,
    STYLE,
    figure_legend,
    laid_out,
    margins,
    plain_log_axis,
    rescaled,
    save,
)
from ..plotting import subplots as _subplots

__all__ = ["plot_runs", "plot_traces", "plot_bars", "draw_jobs", "by_function", "figure_name",
           "time_label", "find", "decimated",
           "envelope", "MAX_POINTS", "TRACE_BINS"]


def find(rows: Sequence[Mapping[str, Any]], sid: str, controller: str,
         load_kg: float) -> Mapping[str, Any]:
    """The row of one scenario, law and load (KeyError if there is none)."""
    for r in rows:
        if r["scenario"] == sid and r["controller"] == controller and r["load_kg"] == load_kg:
            return r
    raise KeyError((sid, controller, load_kg))


def time_label(warmup_s: float) -> str:
    """The time axis' label: where t = 0 is and where scoring starts."""
    if warmup_s > 0:
        return f"time from the start of the run [s] (shaded: warm-up, scored from {warmup_s:g} s)"
    return "time from the start of the run [s] (scored from t = 0)"


#: Columns of pixels a trace is reduced to: each keeps its lowest and highest sample
#: (in time order), so a trace has at most twice as many points as a panel (about 300
#: pixels wide) has pixels and draws the same envelope as every sample would.
TRACE_BINS = 400
#: Most points drawn per trace (:data:`TRACE_BINS` twice, and both ends).
MAX_POINTS = 2 * TRACE_BINS + 2


def envelope(t, v, bins: int = TRACE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """``(t, v)`` reduced to the lowest and highest sample of each of ``bins`` runs of
    consecutive samples, with the first and the last, in time order."""
    t, v = np.asarray(t), np.asarray(v)
    n = v.size
    width = -(-n // bins)
    if width <= 2:
        return t, v
    rows = -(-n // width)
    padded = np.concatenate([v, np.full(rows * width - n, v[-1])]).reshape(rows, width)
    start = np.arange(rows) * width
    keep = np.concatenate([start + padded.argmin(axis=1), start + padded.argmax(axis=1),
                           [0, n - 1]])
    keep = np.unique(keep[keep < n])
    return t[keep], v[keep]


def decimated(rec) -> Mapping[str, np.ndarray]:
    """A run's light columns for the figures: ``t_s``, ``ref_deg`` and ``y_deg`` at the
    samples of the envelope of ``y_deg``, and ``err_t_s``, ``err_deg`` the envelope of
    the tracking error (:func:`envelope`); light columns are returned as they are."""
    c = rec.columns if hasattr(rec, "columns") else rec
    if "err_deg" in c:
        return c
    t, y, ref = (np.asarray(c[k]) for k in ("t_s", "y_deg", "ref_deg"))
    keep, _ = envelope(np.arange(y.size), y)
    err_t, err = envelope(t, ref - y)
    return {"t_s": t[keep], "ref_deg": ref[keep], "y_deg": y[keep], "err_t_s": err_t,
            "err_deg": err}


_cols = decimated


def _shade(ax, warmup_s: float) -> None:
    if warmup_s > 0:
        ax.axvspan(0.0, warmup_s, color=SHADE, lw=0)


def _trace_lines(runs, scenarios: Sequence[str], laws: Sequence[str], behind):
    """Every line of :func:`plot_traces` in the order it is drawn: ``(column, row, what,
    law, x, y)``, ``what`` one of ``ref``, ``y``, ``behind`` and ``err``."""
    for j, sid in enumerate(scenarios):
        ref = _cols(runs[sid][laws[0]])
        yield j, 0, "ref", "ref", ref["t_s"], ref["ref_deg"]
        for i, law in enumerate(laws, start=1):
            c = _cols(runs[sid][law])
            yield j, 0, "y", law, c["t_s"], c["y_deg"]
            if behind is not None and law in behind.get(sid, {}):
                b = _cols(behind[sid][law])
                yield j, i, "behind", law, b["err_t_s"], b["err_deg"]
            yield j, i, "err", law, c["err_t_s"], c["err_deg"]


def _trace_layout(series, scenarios: Sequence[str], warmup_s: Mapping[str, float],
                  laws: Sequence[str], names: Mapping[str, str], col_titles: bool):
    """The figure of :func:`plot_traces` with its lines (drawn from ``series``, the first
    data), its axes, texts and legend: ``(figure, lines)``."""
    n = len(scenarios)
    fig, axes = _subplots(1 + len(laws), n, figsize=(max(3.6 * n, 8.0), 1.7 * (2 + len(laws))),
                          sharex="col")
    lines = []
    for j, i, what, law, x, y in series:
        style = STYLE.get(law, {})
        if what == "behind":
            kw = {"zorder": 1, "label": "the same law, memoryless", **STYLE["memoryless"]}
        elif what == "err":
            kw = {"label": names.get(law, law), "zorder": 2, **{**style, "ls": "-", "lw": 0.9}}
        else:
            kw = {"label": names.get(law, law), **style}
        lines += axes[i, j].plot(x, y, **kw)
    for j, sid in enumerate(scenarios):
        if col_titles:
            axes[0, j].set_title(sid, fontsize=9)
        for ax in axes[:, j]:
            _shade(ax, warmup_s[sid])
            ax.grid(**GRID)
            ax.tick_params(labelsize=7)
        axes[-1, j].set_xlabel(time_label(warmup_s[sid]) if j == 0 else "time [s]", fontsize=7)
    axes[0, 0].set_ylabel("angle [deg]", fontsize=8)
    for i, law in enumerate(laws, start=1):
        axes[i, 0].set_ylabel(f"{names.get(law, law)}\nerror [deg]", fontsize=7)
    for j in range(n):  # the laws' errors on one scale per scenario
        for i in range(2, len(laws) + 1):
            axes[i, j].sharey(axes[1, j])
    figure_legend(fig, axes)
    margins(fig, left=0.85, bottom=0.55, top=0.95)
    return fig, lines


def plot_traces(runs: Mapping[str, Mapping[str, Any]], scenarios: Sequence[str], path,
                title: str, warmup_s: Mapping[str, float], laws: Sequence[str],
                names: Mapping[str, str] | None = None, behind=None,
                col_titles: bool = True) -> None:
    """Angle (reference and every law) in the first row, then one row of tracking error
    per law, a column per scenario; ``runs[sid][law]`` holds the run's ``t_s``,
    ``ref_deg`` and ``y_deg``. ``behind[sid][law]``, if given, is a run drawn in grey
    behind that law's error (the memoryless law beside a learning one).

    A figure of the same scenarios, laws, names and warm-up is laid out once in a
    process (:func:`pamsim.plotting.laid_out`) and drawn again with the new lines."""
    names = {**LABELS, **(names or {})}
    scenarios, laws = list(scenarios), list(laws)
    series = list(_trace_lines(runs, scenarios, laws, behind))
    key = ("traces", tuple(s[:4] for s in series), tuple(names.get(law, law) for law in laws),
           tuple(warmup_s[sid] for sid in scenarios), col_titles)
    fig, lines = laid_out(key, lambda: _trace_layout(series, scenarios, warmup_s, laws, names,
                                                     col_titles))
    for line, (*_, x, y) in zip(lines, series, strict=True):
        line.set_data(x, y)
    rescaled(fig.axes)
    fig.suptitle(title)
    save(fig, path, keep=True)


def plot_runs(runs: Mapping[str, Any], path, title: str = "", warmup: int | None = None
              ) -> None:
    """One scenario (``pamsim track --plot``): angle and reference above, one row of
    tracking error per run below."""
    first = next(iter(runs.values()))
    c = first.columns if hasattr(first, "columns") else first  # every sample: its ts
    if warmup is None:
        warmup = int(getattr(first, "meta", {}).get("warmup_steps", 0))
    ts = float(c["t_s"][1] - c["t_s"][0]) if len(c["t_s"]) > 1 else 0.0
    names = {k: k.upper() for k in runs}
    plot_traces({"run": runs}, ["run"], path, title, {"run": warmup * ts}, list(runs), names,
                col_titles=False)


def _bars_layout(panels, scenarios: Sequence[str], metrics: Sequence[tuple[str, str]],
                 log: bool):
    """The figure of :func:`plot_bars` with its bars (of ``panels``, the first data): a
    panel per metric, each ``[(label, law, style, values)]``; ``(figure, bars)``."""
    fig, axes = _subplots(1, len(metrics), figsize=(5.6 * len(metrics), 4.2))
    x = np.arange(len(scenarios))
    bars = []
    for ax, (_, ylabel), shown in zip(axes[0], metrics, panels, strict=True):
        width = 0.8 / len(shown)
        for i, (label, law, style, vals) in enumerate(shown):
            bars.append(ax.bar(x + (i - (len(shown) - 1) / 2) * width, vals, width,
                               color=STYLE[law]["color"], label=label, edgecolor="k",
                               linewidth=0.3, **style))
        ax.set_xticks(x, list(scenarios), rotation=30, fontsize=8)
        ax.set_ylabel(ylabel)
        if log:
            plain_log_axis(ax)
        ax.grid(axis="y", **GRID)
    figure_legend(fig, axes[0], ncol=4, loc="lower center", anchor=None)
    margins(fig, left=0.75, bottom=1.25, top=0.5, wspace=0.2)
    return fig, bars


def plot_bars(groups: Sequence[tuple[str, Sequence[Mapping[str, Any]], str, str, dict]],
              scenarios: Sequence[str], load_kg: float, metrics: Sequence[tuple[str, str]],
              path, title: str, log: bool = False) -> None:
    """Bars per scenario, one panel per metric. ``groups`` are (label, rows, law,
    key prefix, bar keywords such as alpha and hatch): the value of a bar is
    ``row[prefix + metric]`` of that law's row (``prefix`` ``"paper_"`` for the paper's
    numbers; a group whose rows lack the metric is left out of that panel). One legend
    under the panels. Laid out once a process for the same groups, scenarios and
    metrics (:func:`pamsim.plotting.laid_out`), the bars' heights set anew."""
    scenarios = list(scenarios)
    panels = []
    for metric, _ in metrics:
        shown = [g for g in groups if g[3] + metric in find(g[1], scenarios[0], g[2], load_kg)]
        panels.append([(label, law, style, [find(rows, s, law, load_kg)[prefix + metric]
                                            for s in scenarios])
                       for label, rows, law, prefix, style in shown])
    key = ("bars", tuple(scenarios), tuple(metrics), log,
           tuple(tuple((label, law, repr(style)) for label, law, style, _ in p) for p in panels))
    fig, bars = laid_out(key, lambda: _bars_layout(panels, scenarios, metrics, log))
    for container, (*_, vals) in zip(bars, [g for p in panels for g in p], strict=True):
        for rect, v in zip(container.patches, vals, strict=True):
            rect.set_height(v)
    rescaled(fig.axes)
    if log:
        for ax in fig.axes:
            plain_log_axis(ax)
    fig.suptitle(title)
    save(fig, path, keep=True)


def draw_jobs(jobs: Sequence[tuple]) -> dict[str, float]:
    """Figures ``(function, arguments, keywords)`` drawn one after the other (those of one
    function: a figure laid out once is drawn again with the next one's data); the CPU
    time of each [s], by its file's name."""
    out = {}
    for fn, args, kwargs in jobs:
        cpu0 = time.process_time()
        fn(*args, **kwargs)
        out[figure_name(args)] = time.process_time() - cpu0
    return out


def figure_name(args) -> str:
    """The file name of a figure job's path argument."""
    return next(a for a in args if isinstance(a, Path)).name


def by_function(jobs: Sequence[tuple]) -> list[tuple]:
    """``("figures", jobs)`` tasks of figure ``jobs``, one per drawing function, in order
    (for :func:`draw_jobs` in a worker)."""
    groups: dict[Any, list] = {}
    for job in jobs:
        groups.setdefault(job[0], []).append(job)
    return [("figures", group) for group in groups.values()]
