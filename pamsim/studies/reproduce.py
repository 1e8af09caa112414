"""``pamsim reproduce``: identification, every scenario x load x controller, the report."""

from __future__ import annotations

import json
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from controllers import DEFAULT_VARIANT

from .. import __version__
from ..identification.report import plot_fits, table2_markdown
from ..identification.runner import run_experiments
from ..laws import BASELINE_NAMES, GAIN_SETS, LAW_NAMES, PAPER_LAW_NAMES, gains, load_tuned
from ..plant.authority import authority
from ..plant.factory import PlantFactory
from ..progress import bar
from ..recording.files import log_run, recording_path
from ..resources import data_file
from ..trajectories import DEFAULT_CYCLES, SCENARIOS
from . import validate, variants
from .report import GAITS, SINES, paper_row, plot_bars, plot_group, results_markdown
from .track import DEFAULT_WARMUP_CYCLES, LOADS_KG, TrackSpec, track

__all__ = ["reproduce", "FIGURES"]

#: Figure keys and file names, after the paper's figures they stand for.
FIGURES = {"fig2": "fig2_identification.png", "fig4": "fig4_sines_noload.png",
           "fig5": "fig5_gait_noload.png", "fig6": "fig6_metrics_noload.png",
           "fig7": "fig7_sines_load.png", "fig8": "fig8_gait_load.png",
           "fig9": "fig9_metrics_load.png", **variants.FIGURES}
#: The hand-written discussion that closes the report.
DISCUSSION_FILE = "results_discussion.md"


def _run(args: tuple[TrackSpec, str | None]) -> tuple[dict, dict, dict]:
    """Worker: one run; returns its document, light columns for the figures, meta."""
    spec, rerun_dir = args
    res = track(spec)
    rec = res.record
    if rerun_dir is not None:
        path = recording_path(rerun_dir, spec.scenario, spec.load_kg,
                              f"{spec.controller}-{spec.gains_name}")
        log_run(rec, path=path, plant=res.plant)
    keep = {k: rec.columns[k].astype(np.float32) for k in ("t_s", "ref_deg", "y_deg", "u_mpa")}
    return res.document, keep, {"warmup_steps": rec.meta["warmup_steps"],
                                "gains": spec.gains_name}


def _specs(model, cycles: int, warmup_cycles: int, params) -> list[TrackSpec]:
    """Every gain set x scenario x load x law, in the report's order: every built-in law
    with Table 3 gains (a baseline with its own), the paper's laws retuned, then the
    paper's laws in their other variants with Table 3 gains."""
    main = [TrackSpec(sid, ctl, load, cycles=cycles, warmup_cycles=warmup_cycles, engine="auto",
                      gains=gains(ctl, gains_name), gains_name=gains_name, model=model,
                      params=params)
            for gains_name in GAIN_SETS for sid in SCENARIOS for load in LOADS_KG
            for ctl in (LAW_NAMES if gains_name == "table3" else PAPER_LAW_NAMES)]
    return main + [TrackSpec(sid, ctl, load, cycles=cycles, warmup_cycles=warmup_cycles,
                             engine="auto", gains={**gains(ctl), "variant": v},
                             gains_name=f"table3-{v}",
                             model=model, params=params)
                   for v in variants.OTHER_VARIANTS for sid in SCENARIOS for load in LOADS_KG
                   for ctl in PAPER_LAW_NAMES]


def _variant(spec: TrackSpec) -> str | None:
    """The variant a run of the other variants was asked for (None: the default run)."""
    return spec.gains.get("variant") if spec.gains_name.startswith("table3-") else None


def _figures(ident, rows, cols, warm, img: Path, baseline_rows=(), variant_rows=(),
             variant_cols=None) -> None:
    plot_fits(ident, img / FIGURES["fig2"])
    figure_sets = (("fig4", "fig5", "fig6"), ("fig7", "fig8", "fig9"))  # no load, load
    for i, (load, (fs, fg, fb)) in enumerate(zip(LOADS_KG, figure_sets, strict=True)):
        label = "no load" if load == 0 else f"{load:g} kg load"
        plot_group(cols[load], SINES, img / FIGURES[fs], f"Sines, {label}", warm)
        plot_group(cols[load], GAITS, img / FIGURES[fg], f"Knee gait pattern, {label}", warm)
        plot_bars(rows, load, img / FIGURES[fb], f"MTE and RMSTE, {label}", baseline_rows)
        if variant_cols:
            variants.plot_errors(variant_cols[load], img / FIGURES[f"figv{i}"],
                                 f"DFISMC's tracking error per variant, {label}", warm)
            variants.plot_bars(rows, variant_rows, load, img / FIGURES[f"figb{i}"],
                               f"RMSTE and chattering per variant, {label}")


def reproduce(out_dir, *, workers: int = 2, cycles: int = DEFAULT_CYCLES,
              warmup_cycles: int = DEFAULT_WARMUP_CYCLES, rerun_dir=None,
              progress: bool = True, command: str = "pamsim reproduce",
              params=None) -> dict[str, Any]:
    """Run everything and write ``out_dir/results.md``, its figures and results.json.

    ``params`` (:class:`~pamsim.plant.PlantParams`) replaces the default plant, for
    the identification, every run and the authority.

    Returns the ``--json`` document: ``{"identification", "rows", "wall_s"}`` where rows
    are the paper's laws' Table 3 runs, each a track document plus the paper's MTE and
    RMSTE. results.json adds the retuned runs, the baselines' (``baseline_rows``,
    track documents: the paper has no numbers for them) and the paper's laws in their
    other variants (``variant_rows``, each with its ``variant``).
    """
    wall0 = time.perf_counter()
    out_dir = Path(out_dir)
    img = out_dir / "img"
    img.mkdir(parents=True, exist_ok=True)
    if rerun_dir is not None:
        Path(rerun_dir).mkdir(parents=True, exist_ok=True)
    tuned = load_tuned()
    with ProcessPoolExecutor(max_workers=max(1, workers), mp_context=get_context("fork")) as pool:
        ident = run_experiments(PlantFactory("mujoco", params=params), map_fn=pool.map)
        specs = _specs(ident.chosen.fit.model, cycles, warmup_cycles, params)
        futures = [pool.submit(_run, (s, str(rerun_dir) if rerun_dir else None))
                   for s in specs]
        auth_futures = {load: pool.submit(authority, load, params=params) for load in LOADS_KG}
        results = []
        with bar(len(specs), "reproduce", enabled=progress) as pbar:
            for spec, fut in zip(specs, futures, strict=True):
                results.append((spec, *fut.result()))
                pbar.set_postfix_str(f"{spec.scenario} {spec.load_kg:g}kg {spec.controller}")
                pbar.update(1)
        auth = {load: f.result() for load, f in auth_futures.items()}
        val_md, _, val_doc = validate.report_part(img, params, map_fn=pool.map)
    rows, retuned_rows, baseline_rows, variant_rows = [], [], [], []
    cols, vcols, warm = {}, {}, {}
    for spec, doc, keep, meta in results:
        variant = _variant(spec)
        if spec.controller in BASELINE_NAMES:
            baseline_rows.append(doc)  # not in the paper: no paper columns
        elif variant is not None:
            variant_rows.append({**doc, **paper_row(spec.scenario, spec.controller,
                                                    spec.load_kg), "variant": variant})
        else:
            row = {**doc, **paper_row(spec.scenario, spec.controller, spec.load_kg)}
            (rows if spec.gains_name == "table3" else retuned_rows).append(row)
        if spec.controller == "dfismc" and spec.gains_name.startswith("table3"):
            vcols.setdefault(spec.load_kg, {}).setdefault(spec.scenario, {})[
                variant or DEFAULT_VARIANT] = keep
        if spec.gains_name == "table3":
            cols.setdefault(spec.load_kg, {}).setdefault(spec.scenario, {})[spec.controller] = keep
            warm[spec.scenario] = meta["warmup_steps"]
    _figures(ident, rows, cols, warm, img, baseline_rows, variant_rows, vcols)
    wall = time.perf_counter() - wall0
    meta = {"command": command, "version": __version__, "wall_s": wall, "workers": workers,
            "cycles": cycles, "warmup_cycles": warmup_cycles}
    figures = {k: f"img/{v}" for k, v in FIGURES.items()}
    md = results_markdown(table2_markdown(ident), rows, retuned_rows, tuned, meta, figures,
                          data_file(DISCUSSION_FILE).read_text(), auth, baseline_rows,
                          variants.markdown(rows, variant_rows, figures))
    (out_dir / "results.md").write_text(md.rstrip("\n") + "\n\n" + val_md)
    doc = {"identification": ident.to_json_dict(), "rows": rows, "wall_s": wall}
    full = {**doc, "retuned_rows": retuned_rows,
            "retuned_gains": {k: tuned[k] for k in PAPER_LAW_NAMES},
            "baseline_rows": baseline_rows, "variant_rows": variant_rows, "validation": val_doc}
    (out_dir / "results.json").write_text(json.dumps(full, indent=1) + "\n")
    return doc
