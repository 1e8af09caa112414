"""The identification report: the Table 2 analogue as Markdown or text, and Figure 2."""

from __future__ import annotations

from collections.abc import Sequence

from controllers import PAPER_MODEL

from .. import paper_data
from ..plotting import GRID, save, subplots
from .runner import PARAMS, IdentificationReport
from .signals import FIGURE2_EXPERIMENTS

__all__ = ["table2_markdown", "text_table", "plot_fits"]

def _fmt(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}f}"


def table2_markdown(report: IdentificationReport) -> str:
    """The Table 2 analogue (mean +- SD) beside the paper's, plus the chosen model.

    Returns a Markdown document fragment: one table of the parameters, one of the
    chosen (multisine) model's derived figures against the paper's.
    """
    t2 = paper_data.TABLE2
    n = len(report.experiments)
    lines = [
        f"| Parameter | Paper (Table 2), mean ± SD | pamsim, mean ± SD over {n} "
        f"experiment{'s' if n != 1 else ''} | pamsim, {report.chosen.name} |",
        "|---|---|---|---|",
    ]
    m = report.chosen.fit.model
    for p in PARAMS:
        digits = 1 if p == "d" else 4
        paper = (f"{t2['mean'][p]} ± {t2['sd'][p]}" if p == "d"
                 else f"{_fmt(t2['mean'][p])} ± {_fmt(t2['sd'][p])}")
        ours = f"{_fmt(report.mean[p], digits)} ± {_fmt(report.sd[p], digits)}"
        chosen = str(m.d) if p == "d" else _fmt(getattr(m, p))
        lines.append(f"| {p} | {paper} | {ours} | {chosen} |")
    fig2 = paper_data.FIG2
    js = report.to_json_dict()["chosen"]
    lines += [
        "",
        f"| Chosen model ({report.chosen.name}) | Paper | pamsim |",
        "|---|---|---|",
        f"| dc gain (b1+b2)/(1+a1+a2) [deg/MPa] | {PAPER_MODEL.dc_gain:.1f} | "
        f"{js['dc_gain_deg_per_mpa']:.1f} |",
        f"| natural frequency wn [rad/s] | {PAPER_MODEL.wn:.2f} | {js['wn_rad_s']:.2f} |",
        f"| damping ratio zeta [-] | {PAPER_MODEL.zeta:.3f} | {js['zeta']:.3f} |",
        f"| dead time d Ts [ms] | {PAPER_MODEL.dead_time_s * 1e3:.0f} | "
        f"{m.dead_time_s * 1e3:.0f} |",
        f"| fit RMSE [deg] | < {fig2['rmse_max_deg']} | {js['fit_rmse_deg']:.3f} |",
        f"| fit max error [deg] | < {fig2['max_err_max_deg']} | "
        f"{js['fit_max_err_deg']:.3f} |",
    ]
    return "\n".join(lines) + "\n"


def text_table(report: IdentificationReport) -> str:
    """A plain-text table of the per-experiment fits, the mean/SD and the chosen model."""
    head = f"{'experiment':<14}{'a1':>10}{'a2':>10}{'b1':>10}{'b2':>10}{'d':>6}" \
           f"{'rmse':>9}{'max err':>9}"
    lines = [head, "-" * len(head)]
    for e in report.experiments:
        m, f = e.fit.model, e.fit
        lines.append(f"{e.name:<14}{m.a1:>10.4f}{m.a2:>10.4f}{m.b1:>10.4f}{m.b2:>10.4f}"
                     f"{m.d:>6d}{f.fit_rmse_deg:>9.3f}{f.fit_max_err_deg:>9.3f}")
    lines.append("-" * len(head))
    for label, row in (("mean", report.mean), ("sd", report.sd)):
        lines.append(f"{label:<14}{row['a1']:>10.4f}{row['a2']:>10.4f}{row['b1']:>10.4f}"
                     f"{row['b2']:>10.4f}{row['d']:>6.1f}")
    c = report.to_json_dict()["chosen"]
    lines += ["", f"chosen ({report.chosen.name}): dc gain {c['dc_gain_deg_per_mpa']:.2f} "
              f"deg/MPa, wn {c['wn_rad_s']:.2f} rad/s, zeta {c['zeta']:.3f}, "
              f"d {c['d']} samples ({report.chosen.fit.model.dead_time_s * 1e3:.0f} ms), "
              f"fit RMSE {c['fit_rmse_deg']:.3f} deg, max error {c['fit_max_err_deg']:.3f} "
              f"deg"]
    return "\n".join(lines) + "\n"


def plot_fits(report: IdentificationReport, path, names: Sequence[str] | None = None) -> None:
    """A Figure-2-like PNG: measured and simulated angle (top), error (bottom).

    ``names`` defaults to the experiments of Figure 2 that the report has (step
    0.4 MPa, sine 0.5 Hz, multisine), or all experiments if it has none of them.
    """
    if names is None:
        have = [e.name for e in report.experiments]
        names = [n for n in FIGURE2_EXPERIMENTS if n in have] or have
    results = [report.result(n) for n in names]
    fig, axes = subplots(2, len(results), figsize=(4.5 * len(results), 5.0), sharex="col",
                         height_ratios=[2, 1])
    for col, r in enumerate(results):
        top, bottom = axes[0, col], axes[1, col]
        top.plot(r.t, r.y, color="tab:blue", lw=1.0, label="measured")
        top.plot(r.t, r.fit.y_sim, "--", color="tab:red", lw=1.0, label="SOPDT model")
        m = r.fit.model
        top.set_title(f"({chr(ord('a') + col)}) {r.name}: d = {m.d}, "
                      f"RMSE {r.fit.fit_rmse_deg:.2f}°", fontsize=9)
        bottom.plot(r.t, r.y - r.fit.y_sim, color="k", lw=0.8)
        bottom.set_xlabel("time [s]")
        if col == 0:
            top.set_ylabel("angle [deg]")
            bottom.set_ylabel("error [deg]")
            top.legend(fontsize=8)
        for ax in (top, bottom):
            ax.grid(True, **GRID)
    fig.tight_layout()
    save(fig, path)
