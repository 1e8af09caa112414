"""``pamsim plant fit`` and ``--check`` as calls: the plant fitted to the paper's evidence.

:func:`fit_plant` calibrates the plant's fitted parameters to the nine experiments of
Section 2.2, the open-loop authority and Table 4's DSMC column in closed loop
(:func:`pamsim.studies.validate.calibration_rmste`), and writes them;
:func:`check_plant` evaluates a plant against the same targets and, if asked,
replaces the evidence block of docs/plant.md and draws its stiffness figure beside it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..docblocks import replace_block
from ..plant.factory import DEFAULT_SEED
from ..plant.params import PlantParams
from ..plant.params_file import save_params
from ..plant.stiffness import FIGURE as STIFFNESS_FIGURE
from ..plant.stiffness import plot_stiffness, stiffness_summary
from ..studies.validate import calibration_rmste
from .evidence import (
    CAL_START,
    EVIDENCE_BLOCK,
    FITTED,
    Evaluation,
    calibrate,
    check_table,
    evaluate,
    evidence_markdown,
    fitted_values,
    rounded,
)

__all__ = ["fit_plant", "check_plant", "PlantCheck", "CALIBRATION_EVALUATIONS"]

#: Evaluations the calibration makes: the simplex, the delay search, the polish.
CALIBRATION_EVALUATIONS = 300 + 6 + 60
#: The fields the written file holds.
_WRITTEN_KEYS = (*(f[0] for f in FITTED), "transport_delay_s", "hysteresis_frac")


def fit_plant(out, *, base: PlantParams | None = None, from_base: bool = False,
              seed: int | None = DEFAULT_SEED,
              progress: Callable[[int, float, PlantParams | None], None] | None = None,
              command: str = "pamsim plant fit") -> tuple[PlantParams, Path]:
    """Calibrate the plant to the paper's evidence and write its fitted parameters.

    Parameters
    ----------
    out : path-like
        The TOML file the parameters are written to (replaced whole).
    base : PlantParams, optional
        The parameters the fit leaves alone (default: the documented plant).
    from_base : bool
        Start from ``base``'s fitted values instead of the documented start.
    seed : int, optional
        Seed of the sensor noise.
    progress : callable, optional
        ``progress(evaluation, best cost, improved params or None)`` after each of
        about :data:`CALIBRATION_EVALUATIONS` evaluations.
    command : str
        What the written file says made it.

    Returns
    -------
    tuple
        ``(params, written)``: the calibrated parameters (rounded as they are written
        down) and the file written.
    """
    start = None if from_base else CAL_START
    params = rounded(calibrate(base, start=start, seed=seed, progress=progress,
                               closed_loop=calibration_rmste))
    written = save_params(params, out, keys=list(_WRITTEN_KEYS),
                          header=f"written by {command} (docs/plant.md)")
    return params, written


@dataclass(frozen=True)
class PlantCheck:
    """A plant evaluated against the paper's targets (:func:`check_plant`).

    Parameters
    ----------
    params : PlantParams
        The plant evaluated.
    evaluation : Evaluation
        The experiments, the authority and the stiffness.
    rows : list of tuple
        ``(target, wanted, plant, met)`` per target.
    """

    params: PlantParams
    evaluation: Evaluation
    rows: list[tuple[str, str, str, bool]]

    @property
    def met(self) -> bool:
        """Every target met."""
        return all(r[3] for r in self.rows)

    def document(self, written: Path | None = None) -> dict[str, Any]:
        """The ``--json`` document: the targets, the fitted values, the file written
        (or None) and the stiffness summary."""
        return {"targets": [{"target": n, "wanted": w, "plant": g, "met": ok}
                            for n, w, g, ok in self.rows],
                "fitted": fitted_values(self.params),
                "written": str(written) if written else None,
                **stiffness_summary(self.evaluation.stiffness)}


def check_plant(params: PlantParams | None = None, *, seed: int | None = DEFAULT_SEED,
                write=None) -> PlantCheck:
    """Evaluate a plant against the paper's identification and authority targets.

    Parameters
    ----------
    params : PlantParams, optional
        The plant (default: the documented one).
    seed : int, optional
        Seed of the sensor noise.
    write : path-like, optional
        A document (docs/plant.md) whose evidence block is replaced; the stiffness
        figure goes to ``img/`` beside it.

    Returns
    -------
    PlantCheck
        The evaluation and its target rows.
    """
    params = params if params is not None else PlantParams()
    ev = evaluate(params, seed=seed)
    if write is not None:
        replace_block(write, EVIDENCE_BLOCK, evidence_markdown(ev))
        img = Path(write).parent / "img"
        img.mkdir(exist_ok=True)
        plot_stiffness(ev.stiffness, img / STIFFNESS_FIGURE)
    return PlantCheck(params, ev, check_table(ev))
