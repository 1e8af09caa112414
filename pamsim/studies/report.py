"""The Markdown report of ``pamsim reproduce`` (Tables 2, 4 and 5, the targets, the rest).

Its sections, in order: the protocol, the identification (Table 2), the paper's
columns (Tables 4 and 5, Figures 4-9), their targets, the printed law beside them
(:mod:`pamsim.studies.variants`), what is beyond the paper (the learning law and
PI-Smith, :mod:`pamsim.studies.beyond`, then the retuned gains), the plant's
authority and the closing discussion.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from controllers import DEFAULT_LIMITS_MPA, DEFAULT_VARIANT, PAPER_LAWS

from .. import paper_data
from ..laws import table3_gains
from ..pressure import P0_MPA, P_MAX_MPA
from ..trajectories import SCENARIOS, SINE_AMPLITUDE_DEG
from . import beyond, variants
from .figures import find, plot_runs
from .track import LOADS_KG

__all__ = ["plot_runs", "targets", "results_markdown", "paper_row", "SINES", "GAITS",
           "TARGETS"]

SINES = [s for s in SCENARIOS if s.startswith("sine")]
GAITS = [s for s in SCENARIOS if s.startswith("gait")]


def paper_row(sid: str, controller: str, load_kg: float) -> dict[str, float]:
    """The paper's MTE and RMSTE for a run (Table 4 without load, Table 5 with 2.5 kg)."""
    table = paper_data.TABLE4 if load_kg == 0.0 else paper_data.TABLE5
    ref = table[sid][controller]
    return {"paper_mte_deg": ref["mte_deg"], "paper_rmste_deg": ref["rmste_deg"]}


#: The report's targets: key of :func:`targets`, what it checks, in how many of the
#: twelve scenario x load rows it must hold, and what a miss is called.
TARGETS = (
    ("rmste_le_2x_paper", "DFISMC RMSTE <= 2 x paper's", 10,
     "DFISMC RMSTE above twice the paper's"),
    ("rmste_le_1_5x_paper", "DFISMC RMSTE <= 1.5 x paper's", 6,
     "DFISMC RMSTE above 1.5 times the paper's"),
    ("rmste_le_dsmc", "DFISMC RMSTE <= DSMC's", 10, "DFISMC RMSTE above DSMC's"),
    ("chatter_lt_dsmc", "DFISMC chattering < DSMC's", 10, "DFISMC chattering not below DSMC's"),
)


def targets(rows: Sequence[Mapping[str, Any]],
            dsmc_rows: Sequence[Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """The report's targets over the scenario x load pairs: DFISMC's RMSTE at most
    twice and at most 1.5 times the paper's, at most DSMC's, its chattering below DSMC's
    (DSMC from ``dsmc_rows`` if given, else from ``rows``)."""
    pairs = sorted({(r["scenario"], r["load_kg"]) for r in rows},
                   key=lambda p: (p[1], list(SCENARIOS).index(p[0])))
    out: dict[str, Any] = {"pairs": pairs, **{key: [] for key, *_ in TARGETS}}
    for sid, load in pairs:
        f = find(rows, sid, "dfismc", load)
        s = find(rows if dsmc_rows is None else dsmc_rows, sid, "dsmc", load)
        out["rmste_le_dsmc"].append(f["rmste_deg"] <= s["rmste_deg"])
        out["chatter_lt_dsmc"].append(f["chatter_mpa_s"] < s["chatter_mpa_s"])
        out["rmste_le_2x_paper"].append(f["rmste_deg"] <= 2.0 * f["paper_rmste_deg"])
        out["rmste_le_1_5x_paper"].append(f["rmste_deg"] <= 1.5 * f["paper_rmste_deg"])
    return out


def _authority_md(auth: Mapping[float, Mapping[float, float]]) -> list[str]:
    freqs = sorted(next(iter(auth.values())))
    lines = ["| load | " + " | ".join(f"{f:.1f} Hz" for f in freqs) + " |",
             "|---|" + "---|" * len(freqs)]
    for load, row in auth.items():
        lines.append(f"| {load:g} kg | " + " | ".join(f"{row[f]:.1f}" for f in freqs) + " |")
    return lines


def _table_rows(rows, load_kg: float, observer_rows=()) -> list[str]:
    """Table 4 or 5: the paper's columns beside the paper's numbers, then (given
    ``observer_rows``) DSMC with its disturbance observer."""
    extra = (" RMSTE DSMC + observer | chatter DSMC + observer [MPa/s] |"
             if observer_rows else "")
    out = ["| scenario | MTE DSMC paper | MTE DSMC | MTE DFISMC paper | MTE DFISMC | "
           "RMSTE DSMC paper | RMSTE DSMC | RMSTE DFISMC paper | RMSTE DFISMC | "
           "chatter DSMC [MPa/s] | chatter DFISMC [MPa/s] |" + extra,
           "|---|---|---|---|---|---|---|---|---|---|---|" + "---|---|" * bool(observer_rows)]
    for sid in SCENARIOS:
        s, f = find(rows, sid, "dsmc", load_kg), find(rows, sid, "dfismc", load_kg)
        cells = ""
        if observer_rows:
            o = find(observer_rows, sid, "dsmc", load_kg)
            cells = f" {o['rmste_deg']:.2f} | {o['chatter_mpa_s']:.2f} |"
        out.append(
            f"| {sid} | {s['paper_mte_deg']:.2f} | {s['mte_deg']:.2f} | "
            f"{f['paper_mte_deg']:.2f} | {f['mte_deg']:.2f} | {s['paper_rmste_deg']:.2f} | "
            f"{s['rmste_deg']:.2f} | {f['paper_rmste_deg']:.2f} | {f['rmste_deg']:.2f} | "
            f"{s['chatter_mpa_s']:.2f} | {f['chatter_mpa_s']:.2f} |" + cells)
    return out


def _targets_md(rows, observer_rows=()) -> list[str]:
    t = targets(rows)
    n = len(t["pairs"])
    need = {key: round(k * n / 12) for key, _, k, _ in TARGETS}  # of 12 rows, scaled
    lines = ["| target | met in | verdict |", "|---|---|---|"]
    for key, what, _, _ in TARGETS:
        lines.append(f"| {what} in >= {need[key]} of {n} | {sum(t[key])} of {n} | "
                     f"{'met' if sum(t[key]) >= need[key] else 'missed'} |")
    if observer_rows:
        o = targets(rows, observer_rows)
        for key in ("rmste_le_dsmc", "chatter_lt_dsmc"):
            what = next(w for k, w, _, _ in TARGETS if k == key)
            lines.append(f"| {what.replace('DSMC', 'DSMC + observer')} (not the paper's "
                         f"column) | {sum(o[key])} of {n} | - |")
    misses = []
    for key, _, _, what in TARGETS:
        rows_missed = [_miss(rows, key, sid, load)
                       for ok, (sid, load) in zip(t[key], t["pairs"], strict=True) if not ok]
        if rows_missed:
            misses.append(f"- {what}: " + "; ".join(rows_missed))
    if misses:
        lines += ["", "Rows that miss:", ""] + misses
    return lines


def _miss(rows, key: str, sid: str, load: float) -> str:
    """One missed row with the figures behind the miss."""
    f, s = find(rows, sid, "dfismc", load), find(rows, sid, "dsmc", load)
    if key in ("rmste_le_2x_paper", "rmste_le_1_5x_paper"):
        why = f"{f['rmste_deg'] / f['paper_rmste_deg']:.2f} x"
    elif key == "rmste_le_dsmc":
        why = f"{f['rmste_deg']:.2f} against {s['rmste_deg']:.2f} deg"
    else:
        why = f"{f['chatter_mpa_s']:.2f} against {s['chatter_mpa_s']:.2f} MPa/s"
    return f"{sid} {load:g} kg ({why})"


def _header(meta: Mapping[str, Any]) -> list[str]:
    w = meta["warmup_cycles"]
    cycles = (f"{meta['cycles']} cycle{'s' if meta['cycles'] != 1 else ''}"
              + ("" if meta["cycles"] == 10 else " (the paper: ten)"))
    protocol = (f"Each run starts at rest at 0 deg and is scored over {cycles} from the "
                "start, as the paper recorded \"ten cycles from the start time of the "
                "experiment\" (Section 4.1)." if w == 0 else
                f"Each run starts at rest at 0 deg; {w} warm-up cycle(s) are run first and "
                f"left out of the metrics, then {cycles} are scored. **This is "
                "not the paper's protocol** (it scored ten cycles from the start).")
    return [
        "# Results: the paper's experiments on the physics plant",
        "",
        f"Generated by `{meta['command']}` (pamsim {meta['version']}) in "
        f"{meta['wall_s']:.1f} s with {meta['workers']} worker(s). Do not edit by hand.",
        "",
        "Plant: the MuJoCo rig of `mjcf/` (docs/plant.md). Controllers: designed on the "
        "SOPDT model identified from the multisine of eq. 5 on the unloaded plant, Table 3 "
        f"gains. {protocol} Errors use the measured (potentiometer) angle, as on the rig. "
        "Chattering is the sum of |u_k - u_(k-1)| over the scored cycles divided by their "
        "duration.",
        "",
    ]


def _columns_md() -> list[str]:
    return ["## The laws in the paper's columns", "",
            "The paper's DFISMC and DSMC as they can run with the dead time: the `delay` "
            "variant of both (docs/derivation.md, section 4). The law as printed cannot: "
            "eqs. 17-21 solve for the next sample as if the input acted at once, and with "
            "the identified 110 ms of dead time it pins the input at its limits "
            "(docs/derivation.md, section 3; its runs are in the section after the targets). "
            "**DFISMC** runs with its disturbance observer, which the paper presents as part "
            "of its proposal (Sections 1, 3 and 5: the fractional integral \"together with "
            "a disturbance observer\"). **DSMC** runs without one: the paper calls it the "
            "conventional DSMC \"which used the sign function\" of its surface, and credits "
            "the observer and the fractional integral, not the sign function, with the "
            "smaller chattering; its dead time is handled by the same delay-free model, as a "
            "plain Smith prediction (`disturbance_observer=False`). DSMC with DFISMC's "
            "observer is shown beside it. pamsim's own law, which learns the repeating "
            "disturbance (`repetitive`, the default), is not in these columns: it is in "
            "\"Beyond the paper\".", ""]


def _load_section(rows, load_kg: float, figures: Mapping[str, str],
                  keys: tuple[str, str, str]) -> list[str]:
    """Table 4 (no load) or Table 5 (the load) with its three figures."""
    label = "no load" if load_kg == 0 else f"{load_kg:g} kg"
    title = "## Without load (Table 4)" if load_kg == 0 else \
        f"## With the {load_kg:g} kg load (Table 5)"
    fs, fg, fb = keys
    return [title, "", f"MTE and RMSTE in degrees; \"paper\" columns are Table "
                       f"{4 if load_kg == 0 else 5}.", "",
            *_table_rows(rows["paper"], load_kg, rows["observer"]), "",
            f"![Sines, {label}]({figures[fs]})", "",
            f"![Gait, {label}]({figures[fg]})", "",
            f"![MTE and RMSTE, {label}]({figures[fb]})", ""]


def _gains_cell(gains: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in gains.items())


def _retuned_section(retuned_rows, retuned: Mapping[str, Any]) -> list[str]:
    lines = ["### Retuned gains (the learning law)", "",
             retuned.get("description", "").strip(), "",
             f"The law is the learning one (`{DEFAULT_VARIANT}`), so these rows are pamsim's, "
             "not the paper's; the paper's numbers stand beside them for scale.", "",
             "| gains | " + " | ".join(n.upper() for n in PAPER_LAWS) + " |",
             "|---|" + "---|" * len(PAPER_LAWS),
             "| Table 3 | " + " | ".join(_gains_cell(table3_gains(n)) for n in PAPER_LAWS)
             + " |",
             "| retuned | " + " | ".join(_gains_cell(retuned[n]) for n in PAPER_LAWS) + " |",
             ""]
    for load in LOADS_KG:
        lines += ["Without load:" if load == 0 else f"With {load:g} kg:", "",
                  *_table_rows(retuned_rows, load), ""]
    return [*lines, *_targets_md(retuned_rows), ""]


def _authority_section(auth) -> list[str]:
    return ["## The plant's authority", "",
            "Largest amplitude [deg] of the joint, open loop, when the whole input "
            f"range is used: u = {DEFAULT_LIMITS_MPA[1]:g} sin(2 pi f t) MPa (eq. 3 "
            f"split around P0 = {P0_MPA:g} MPa, valves limited to 0-{P_MAX_MPA:g} MPa). "
            f"Where it is below the {SINE_AMPLITUDE_DEG:g} deg of the reference, no "
            "controller can track without saturating.", "", *_authority_md(auth), ""]


def results_markdown(ident_md: str, rows: Mapping[str, Sequence[Mapping[str, Any]]],
                     retuned: Mapping[str, Any], meta: Mapping[str, Any],
                     figures: Mapping[str, str], discussion: str = "",
                     auth: Mapping[float, Mapping[float, float]] | None = None) -> str:
    """The whole report as markdown; ``figures`` maps a key to a relative path.

    ``rows`` holds the rows per role of :data:`pamsim.studies.reproduce.ROLES`
    (``paper``: the paper's columns with the paper's numbers; ``observer``,
    ``printed``, ``retuned``) and ``beyond`` (:func:`pamsim.studies.beyond.beyond_rows`).
    """
    figure_keys = (("fig4", "fig5", "fig6"), ("fig7", "fig8", "fig9"))  # no load, load
    lines = [*_header(meta), "## Identification (Table 2)", "", ident_md.strip(), "",
             f"![Figure 2 analogue]({figures['fig2']})", "", *_columns_md()]
    for load, keys in zip(LOADS_KG, figure_keys, strict=True):
        lines += _load_section(rows, load, figures, keys)
    lines += ["## Targets (the paper's columns, Table 3 gains)", "",
              *_targets_md(rows["paper"], rows["observer"]), "",
              variants.markdown(rows, figures).strip(), "",
              beyond.markdown(rows["beyond"], figures).strip(), "",
              *_retuned_section(rows["retuned"], retuned)]
    if auth:
        lines += _authority_section(auth)
    if discussion:
        lines += ["## Where the physics and the paper disagree", "", discussion.strip(), ""]
    return "\n".join(lines)
