"""The report of a study: a summary table, figures, and its block in a document."""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import plotting
from ..checks import own_file
from ..docblocks import replace_block
from ..laws import PAPER_LAW_NAMES
from ..outputs import replacing
from .runner import FAILED_STATUSES
from .spec import MODEL_KEYS, Study
from .store import fmt_cell

__all__ = ["summarize", "write_report", "check_report_files", "FIGURES", "md_table",
           "plot_rmste_vs", "plot_stability", "plot_pairs", "REPORT_BLOCK"]

#: Kind of the generated blocks in documents: ``<!-- sweep-report:begin NAME -->``.
REPORT_BLOCK = "sweep-report"


def summarize(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (scenario, controller): count, median and 90th percentile of RMSTE and MTE
    over the points that ran, the fractions diverged and saturated and the number of
    points that failed (an error, a crash or a time-out: no result)."""
    groups: dict[tuple[str, str], list] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["controller"]), []).append(r)
    out = []
    for (sid, ctl), rs in groups.items():
        ran = [r for r in rs if r["status"] not in FAILED_STATUSES]
        rms = np.array([r["rmste_deg"] for r in ran], dtype=float)
        rms = rms[np.isfinite(rms)]
        mte = np.array([r["mte_deg"] for r in ran], dtype=float)
        mte = mte[np.isfinite(mte)]
        n = len(rs)

        def q(a, p):
            return float(np.percentile(a, p)) if a.size else math.nan

        out.append({"scenario": sid, "controller": ctl, "n": n,
                    "rmste_median_deg": q(rms, 50), "rmste_p90_deg": q(rms, 90),
                    "mte_median_deg": q(mte, 50),
                    "frac_diverged": sum(r["status"] == "diverged" for r in rs) / n,
                    "frac_saturated": sum(r["status"] == "saturated" for r in rs) / n,
                    "n_error": sum(r["status"] in FAILED_STATUSES for r in rs)})
    return out


def _plain_log(ax, which: str = "both") -> None:
    """The log axes among ``which`` labelled 2, 5, 10 rather than 2x10^0 (ranges here span
    a few decades); linear axes are left alone."""
    for name in ("x", "y") if which == "both" else (which,):
        if getattr(ax, f"get_{name}scale")() == "log":
            plotting.plain_log_axis(ax, name)


_COLORS = {"dfismc": "tab:blue", "dsmc": "tab:red"}
_MARKERS = ["o", "s", "^", "D", "v", "P"]


def _swept(study: Study) -> list[str]:
    names = [a.name for a in study.axes]
    if study.model_draw is not None:
        names += [f"model.{k}" for k in MODEL_KEYS] + ["model.dc_gain"]
    return names


def _y(r) -> float:
    """RMSTE to plot; failed points have none."""
    return r["rmste_deg"] if math.isfinite(r["rmste_deg"]) else math.nan


def _x_axis(ax, study: Study, name: str, xs: list[float]) -> None:
    """A swept parameter's axis: logarithmic where it was drawn so (and the DC gain); a
    parameter the study holds (the DC gain of a drawn model with its gain kept) is named
    with its value instead of ticks that all read the same."""
    lo, hi = (min(xs), max(xs)) if xs else (0.0, 0.0)
    if xs and hi - lo <= 1e-9 * max(abs(hi), abs(lo)):
        ax.set_xlabel(f"{name} (held at {hi:.6g})")
        ax.set_xticks([hi], [f"{hi:.6g}"])
        return
    ax.set_xlabel(name)
    logx = name == "model.dc_gain" or any(
        a.name == name and a.form in ("logspace", "loguniform") for a in study.axes)
    if logx and lo > 0:
        ax.set_xscale("log")


def plot_rmste_vs(study: Study, rows, path) -> Path | None:
    """RMSTE against each swept parameter (one panel each), per controller and scenario."""
    names = _swept(study)
    if not names:
        return None
    plt = plotting.pyplot()
    ncol = min(3, len(names))
    nrow = math.ceil(len(names) / ncol)
    fig, axs = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.3 * nrow), squeeze=False)
    for ax, name in zip(axs.flat, names, strict=False):
        for si, sid in enumerate(study.scenarios):
            for ctl in study.controllers:
                rs = [r for r in rows if r["scenario"] == sid and r["controller"] == ctl
                      and math.isfinite(r.get(name, math.nan))]
                ok = [r for r in rs if r["status"] in ("ok", "saturated")]
                bad = [r for r in rs if r["status"] == "diverged"]
                mk = _MARKERS[si % len(_MARKERS)]
                ax.scatter([r[name] for r in ok], [_y(r) for r in ok], s=14, marker=mk,
                           facecolors="none", edgecolors=_COLORS.get(ctl, "k"), lw=0.9,
                           label=f"{ctl.upper()}, {sid}")
                if bad:
                    ax.scatter([r[name] for r in bad], [_y(r) for r in bad], s=22,
                               marker="x", color=_COLORS.get(ctl, "k"), lw=1.0)
        ax.set_ylabel("RMSTE [deg]")
        plotted = [(r[name], _y(r)) for r in rows if math.isfinite(r.get(name, math.nan))
                   and math.isfinite(_y(r))]
        if any(y > 0 for _, y in plotted):
            ax.set_yscale("log")
        _x_axis(ax, study, name, [x for x, _ in plotted])
        _plain_log(ax)
        ax.grid(alpha=0.3, which="both")
    for ax in list(axs.flat)[len(names):]:
        ax.set_visible(False)
    axs.flat[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"{study.name}: RMSTE against each swept parameter (x: diverged)",
                 fontsize=10)
    fig.tight_layout()
    return plotting.save(fig, path)


#: The gain pair mapped for each law: (x axis, y axis, labels).
GAIN_MAPS = {"dfismc": ("gains.alpha", "gains.k_i", "alpha", "K_I"),
             "dsmc": ("gains.lam", "gains.k_sw", "lambda", "K_sw [deg]")}


def _grid_panel(ax, rs, xaxis, yaxis, norm):
    """A gain grid's cells: the median RMSTE of each (printed in it), x where a point
    diverged or failed, o where one saturated."""
    xv, yv = list(xaxis.values), list(yaxis.values)
    z = np.full((len(yv), len(xv)), np.nan)
    for i, yval in enumerate(yv):
        for j, xval in enumerate(xv):
            cell = [r for r in rs if r[xaxis.name] == xval and r[yaxis.name] == yval]
            vals = [_y(r) for r in cell if math.isfinite(_y(r))]
            if vals:
                z[i, j] = float(np.median(vals))
            status = {r["status"] for r in cell}
            if "diverged" in status or status & set(FAILED_STATUSES):
                ax.plot(j, i, "kx", ms=10, mew=2)
            elif "saturated" in status:
                ax.plot(j, i, "o", ms=12, mfc="none", mec="w", mew=1.5)
    im = ax.imshow(z, origin="lower", norm=norm, cmap="viridis", aspect="auto")
    ax.set_xticks(range(len(xv)), [f"{v:g}" for v in xv])
    ax.set_yticks(range(len(yv)), [f"{v:g}" for v in yv])
    for i in range(len(yv)):
        for j in range(len(xv)):
            if np.isfinite(z[i, j]):
                ax.text(j, i - 0.3, f"{z[i, j]:.2g}", ha="center", va="center",
                        fontsize=6, color="w")
    return im


def _scatter_panel(ax, rs, xaxis, yaxis, norm):
    """Randomly drawn gains: one dot per point by its RMSTE, x where it diverged or
    failed."""
    ok = [r for r in rs if math.isfinite(_y(r))]
    im = ax.scatter([r[xaxis.name] for r in ok], [r[yaxis.name] for r in ok],
                    c=[_y(r) for r in ok], norm=norm, cmap="viridis", s=25)
    bad = [r for r in rs if r["status"] in ("diverged", *FAILED_STATUSES)]
    ax.scatter([r[xaxis.name] for r in bad], [r[yaxis.name] for r in bad], marker="x",
               color="k", s=30)
    if yaxis.form in ("logspace", "loguniform"):
        ax.set_yscale("log")
    return im


def plot_stability(study: Study, rows, path, controller: str = "dfismc") -> Path | None:
    """RMSTE map over a law's gain pair (DFISMC: alpha, K_I; DSMC: lambda, K_sw).

    One panel per scenario; a cell is the median RMSTE over the other axes, marked
    x when a point in it diverged or failed and o when one saturated.
    """
    xname, yname, xlabel, ylabel = GAIN_MAPS[controller]
    axes = {a.name: a for a in study.axes}
    if not {xname, yname} <= set(axes) or controller not in study.controllers:
        return None
    from matplotlib.colors import LogNorm  # heavy: imported on use

    plt = plotting.pyplot()
    rs_all = [r for r in rows if r["controller"] == controller]
    fig, axs = plt.subplots(1, len(study.scenarios), figsize=(4.8 * len(study.scenarios), 4),
                            squeeze=False, layout="constrained")
    finite = [_y(r) for r in rs_all if math.isfinite(_y(r))]
    norm = LogNorm(vmin=max(min(finite, default=1e-3), 1e-3), vmax=max(finite, default=1.0))
    grid = axes[xname].kind == "grid" and axes[yname].kind == "grid"
    im = None
    for ax, sid in zip(axs.flat, study.scenarios, strict=True):
        rs = [r for r in rows if r["controller"] == controller and r["scenario"] == sid]
        if grid:
            im = _grid_panel(ax, rs, axes[xname], axes[yname], norm)
        else:
            im = _scatter_panel(ax, rs, axes[xname], axes[yname], norm)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(sid, fontsize=9)
    if im is not None:
        cb = fig.colorbar(im, ax=list(axs.flat), label="median RMSTE [deg]")
        _plain_log(cb.ax, "y")
    fig.suptitle(f"{study.name}: {controller.upper()} over ({xlabel}, {ylabel}); "
                 f"x diverged, o saturated", fontsize=10)
    return plotting.save(fig, path)


def _pairs(study: Study, rows) -> list[tuple[str, float, float, str, str]]:
    """(scenario, DSMC RMSTE, DFISMC RMSTE, statuses) for runs that differ only in the
    controller (same sample, scenario and non-gain parameters), one run per side."""
    groups: dict[tuple, dict[str, list]] = {}
    for r in rows:
        other = tuple((a.name, r.get(a.name)) for a in study.axes if a.group != "gains")
        groups.setdefault((r["sample"], r["scenario"], other), {}).setdefault(
            r["controller"], []).append(r)
    out = []
    for (_, sid, _), g in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1])):
        if len(g.get("dsmc", ())) == 1 and len(g.get("dfismc", ())) == 1:
            a, b = g["dsmc"][0], g["dfismc"][0]
            out.append((sid, _y(a), _y(b), a["status"], b["status"]))
    return out


def plot_pairs(study: Study, rows, path) -> Path | None:
    """DFISMC against DSMC RMSTE, one point per draw and scenario, identity line."""
    if not set(PAPER_LAW_NAMES) <= set(study.controllers):
        return None
    pairs = _pairs(study, rows)
    pairs = [p for p in pairs if math.isfinite(p[1]) and math.isfinite(p[2])]
    if not pairs:
        return None
    plt = plotting.pyplot()
    fig, ax = plt.subplots(figsize=(5, 5))
    for si, sid in enumerate(study.scenarios):
        ps = [p for p in pairs if p[0] == sid]
        ok = [p for p in ps if "diverged" not in (p[3], p[4])]
        bad = [p for p in ps if "diverged" in (p[3], p[4])]
        c = f"C{si}"
        ax.scatter([p[1] for p in ok], [p[2] for p in ok], s=18, color=c,
                   marker=_MARKERS[si % len(_MARKERS)], label=sid, alpha=0.8)
        if bad:
            ax.scatter([p[1] for p in bad], [p[2] for p in bad], s=30, color=c, marker="x",
                       label=f"{sid} (a run diverged)")
    lo = min(min(p[1], p[2]) for p in pairs) / 1.5
    hi = max(max(p[1], p[2]) for p in pairs) * 1.5
    ax.plot([lo, hi], [lo, hi], "k--", lw=0.8, label="equal RMSTE")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    _plain_log(ax)
    ax.set_xlabel("DSMC RMSTE [deg]")
    ax.set_ylabel("DFISMC RMSTE [deg]")
    below = sum(p[2] < p[1] for p in pairs)
    ax.set_title(f"{study.name}: DFISMC better in {below} of {len(pairs)} pairs", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return plotting.save(fig, path)


def md_table(summary: Sequence[Mapping[str, Any]]) -> str:
    head = ("| scenario | controller | n | median RMSTE [deg] | 90th pct RMSTE [deg] | "
            "median MTE [deg] | diverged | saturated | failed |")
    lines = [head, "|" + "---|" * 9]
    for s in summary:
        lines.append(f"| {s['scenario']} | {s['controller'].upper()} | {s['n']} | "
                     f"{s['rmste_median_deg']:.3g} | {s['rmste_p90_deg']:.3g} | "
                     f"{s['mte_median_deg']:.3g} | {s['frac_diverged']:.0%} | "
                     f"{s['frac_saturated']:.0%} | {s['n_error']} |")
    return "\n".join(lines)


def _draw_stats(rows) -> dict[str, float]:
    by_sample = {r["sample"]: r for r in rows}
    dc = np.array([r["model.dc_gain"] for r in by_sample.values()], dtype=float)
    d = np.array([r["model.d"] for r in by_sample.values()], dtype=float)
    rej = np.array([r["model_rejections"] for r in by_sample.values()], dtype=float)
    return {"n": len(by_sample), "dc_min": float(np.min(dc)), "dc_median": float(np.median(dc)),
            "dc_max": float(np.max(dc)), "d_min": int(np.min(d)), "d_max": int(np.max(d)),
            "kept": len(by_sample) / (len(by_sample) + float(np.sum(rej)))}


def _summary_lines(study: Study, rows, summary, command: str) -> list[str]:
    """The summary's paragraphs: what was run and by which sources, the design
    models drawn, the table, the paired comparison and the failed points."""
    scored = (f"{study.cycles} recorded cycles after {study.warmup_cycles} warm-up cycle(s)"
              if study.warmup_cycles else f"{study.cycles} cycles scored from the start")
    lines = [f"Study `{study.name}` ({study.source}): {len(rows)} points, plant "
             f"`{study.plant}`, {scored}, seed {study.seed}, sources "
             f"{', '.join(sorted({str(r.get('code', '')) for r in rows})) or '-'} "
             f"(`pamsim.sweeps.points.code_version`)."]
    if command:
        lines[0] += f" Generated by `{command}`."
    if study.model_draw is not None and rows:
        ds = _draw_stats(rows)
        lines.append(
            f"\n{ds['n']} design models drawn from Table 2 (mode "
            f"`{study.model_draw.mode}`, center `{study.model_draw.center}`, SD x "
            f"{study.model_draw.sd_scale:g}); "
            f"{ds['kept']:.0%} of the draws were kept (stable, b1 + b2 > 0). DC gain of the "
            f"kept models: {ds['dc_min']:.3g} to {ds['dc_max']:.3g} deg/MPa (median "
            f"{ds['dc_median']:.3g}); dead time {ds['d_min']} to {ds['d_max']} samples.")
    lines.append("\n" + md_table(summary))
    pairs = [p for p in _pairs(study, rows) if math.isfinite(p[1]) and math.isfinite(p[2])]
    if pairs and set(PAPER_LAW_NAMES) <= set(study.controllers):
        for sid in study.scenarios:
            ps = [p for p in pairs if p[0] == sid]
            if ps:
                ratio = np.median([p[2] / p[1] for p in ps])
                lines.append(f"\n{sid}: DFISMC has the lower RMSTE in "
                             f"{sum(p[2] < p[1] for p in ps)} of {len(ps)} paired runs; "
                             f"median ratio DFISMC/DSMC {ratio:.2f}.")
    errors = [r for r in rows if r["status"] in FAILED_STATUSES]
    if errors:
        kinds = {k: sum(r["status"] == k for r in errors) for k in FAILED_STATUSES}
        how = ("" if kinds["error"] == len(errors) else " (" + ", ".join(
            f"{n} {k.replace('_', ' ')}" for k, n in kinds.items() if n) + ")")
        lines.append(f"\n{len(errors)} point(s) failed{how}; first: `{errors[0]['error']}`.")
    return lines


#: The names of the figures a study's report draws.
FIGURES = ("rmste", "stability", "stability-dsmc", "pairs")


def check_report_files(study: Study, out, fig_dir=None) -> None:
    """ConfigError naming the first of the files the report writes by its own names
    (``summary.csv``, ``summary.md``, the figures) that is there as something other
    than a regular file (a link, a fifo): checked before the study runs."""
    out = Path(out)
    fig_dir = Path(fig_dir) if fig_dir else out
    for name in ("summary.csv", "summary.md"):
        own_file(out / name, "the report file")
    for label in FIGURES:
        own_file(fig_dir / f"{study.name}_{label}.png", "the report's figure")


def write_report(study: Study, rows, out, *, fig_dir=None, doc=None, command: str = ""
                 ) -> dict[str, Any]:
    """Figures, ``summary.csv`` and ``summary.md`` in ``out`` (figures in ``fig_dir``).

    With ``doc`` (a markdown file holding ``<!-- sweep-report:begin NAME -->`` and
    ``<!-- sweep-report:end NAME -->``), the block between the two marks is replaced
    by the generated summary.
    """
    out = Path(out)
    fig_dir = Path(fig_dir) if fig_dir else out
    plots = [("rmste", plot_rmste_vs, {}),
             ("stability", plot_stability, {"controller": "dfismc"}),
             ("stability-dsmc", plot_stability, {"controller": "dsmc"}),
             ("pairs", plot_pairs, {})]
    check_report_files(study, out, fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(rows)
    with replacing(out / "summary.csv") as tmp, tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(summary[0]) if summary else ["scenario"])
        w.writeheader()
        for s in summary:
            w.writerow({k: fmt_cell(v) for k, v in s.items()})
    figs = {}
    for label, fn, kw in plots:
        p = fn(study, rows, fig_dir / f"{study.name}_{label}.png", **kw)
        if p is not None:
            figs[label] = p
    lines = _summary_lines(study, rows, summary, command)
    body = "\n".join(lines)
    md_dir = Path(doc).parent if doc else out
    fig_md = "\n".join(f"\n![{study.name} {label}]({os.path.relpath(p, md_dir)})"
                       for label, p in figs.items())
    with replacing(out / "summary.md") as tmp:
        tmp.write_text(body + "\n" + "\n".join(
            f"\n![{study.name} {label}]({os.path.relpath(p, out)})"
            for label, p in figs.items()) + "\n")
    if doc:
        replace_block(doc, REPORT_BLOCK, f"{body}\n{fig_md}", label=study.name)
    return {"summary": summary, "figures": figs}
