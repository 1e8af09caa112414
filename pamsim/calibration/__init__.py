"""Fitting jobs: the MuJoCo plant's parameters fitted to evidence.

They sit above the plant, the identification and the rig they use (the plant does
not know it is being fitted): :func:`fit_plant_data` fits the plant to recorded
experiments end to end (read, fit, write, identify both).
"""

from __future__ import annotations

from .data_fit import fit_plant_data

__all__ = ["fit_plant_data"]
