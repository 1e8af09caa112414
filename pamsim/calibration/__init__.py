"""Fitting jobs: the MuJoCo plant's parameters fitted to evidence.

They sit above the plant, the identification and the rig they use (the plant does
not know it is being fitted): :func:`fit_plant_data` fits the plant to recorded
experiments end to end (read, fit, write, identify both); :func:`fit_plant` and
:func:`check_plant` fit it to the paper's evidence (the identification, the authority
and, in closed loop, Table 4's DSMC column) and check it against the same targets.
"""

from __future__ import annotations

from .data_fit import fit_plant_data
from .paper_fit import PlantCheck, check_plant, fit_plant

__all__ = ["fit_plant_data", "fit_plant", "check_plant", "PlantCheck"]
