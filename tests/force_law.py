"""The muscle's force law and hysteresis as the literature writes them, for the tests to
hold the MuJoCo plugin (mjcf/plugin/pam.c) against: Tondu and Lopez, IEEE Control
Systems 20(2), 2000, with the pressure-dependent k of pamsim.plant.PlantParams, and the
Maxwell-slip elements of Vo-Minh et al. 2011."""

from __future__ import annotations

import math

from pamsim.plant import PlantParams
from pamsim.units import MPA


def tondu(params: PlantParams, y_m: float, p_pa: float) -> float:
    """Tondu and Lopez (2000) with the pressure-dependent k: A0 P (a (1 - k eps)^2 - b)."""
    alpha = math.radians(params.braid_angle_deg)
    a, b = 3.0 / math.tan(alpha) ** 2, 1.0 / math.sin(alpha) ** 2
    k = params.tondu_k + params.tondu_k_rise * math.exp(-p_pa / (params.tondu_k_pressure_mpa
                                                                  * MPA))
    eps = (params.deflated_length_m - y_m) / params.deflated_length_m
    return math.pi * params.muscle_diameter_m ** 2 / 4.0 * p_pa * (a * (1 - k * eps) ** 2 - b)


def free_contraction(params: PlantParams, p_pa: float) -> float:
    """Where the Tondu-Lopez tension vanishes, (1 - sqrt(b / a)) / k(P) [-]."""
    alpha = math.radians(params.braid_angle_deg)
    a, b = 3.0 / math.tan(alpha) ** 2, 1.0 / math.sin(alpha) ** 2
    k = params.tondu_k + params.tondu_k_rise * math.exp(-p_pa / (params.tondu_k_pressure_mpa
                                                                  * MPA))
    return (1.0 - math.sqrt(b / a)) / k


def slip_per_pa(params: PlantParams) -> float:
    """The Maxwell-slip elements' total slip force per pascal, h A0 [N/Pa]."""
    return (params.hysteresis_frac * params.hysteresis_scale * math.pi
            * params.muscle_diameter_m ** 2 / 4.0)
