"""The joint's stiffness at dP = 0, measured the way a user of the plant would.

The nominal pressure P0 of eq. 3 fills both muscles; Section 2.2 says it "can be
chosen so that the joint has the desired compliance". :func:`joint_stiffness` measures
that compliance through the public interface only: for each P0 the plant starts at
rest at 0 deg, ``Plant.step(0, tau_ext=tau)`` holds a torque for :data:`SETTLE_S`
(sensor noise off), and the stiffness is the least-squares slope of the held torques
(:data:`HELD_TORQUES_NM`) against the angles they settle at. The same measurement
with both muscles empty (P0 = 0) gives what does not depend on the pressures (the
return spring and anything else outside the muscles): its share of the stiffness at
P0 = 0.2 MPa is :func:`pressure_independent_share`.
"""

from __future__ import annotations

import numpy as np

from ..plotting import GRID, save, subplots
from ..pressure import P0_MPA
from .mujoco_plant import Plant
from .params import PlantParams

__all__ = ["joint_stiffness", "stiffness_summary", "STIFFNESS_P0_MPA", "HELD_TORQUES_NM",
           "SETTLE_S", "pressure_independent_share", "stiffness_ratio", "stiffness_markdown",
           "plot_stiffness", "FIGURE"]

#: The figure's file name (docs/img).
FIGURE = "plant_stiffness.png"

#: Nominal pressures of the table [MPa]: 0 (muscles empty: what is left is pressure
#: independent) and 0.1-0.45, around Table 1's 0.2 MPa.
STIFFNESS_P0_MPA = (0.0, 0.1, 0.2, 0.3, 0.4, 0.45)
#: Torques held on the joint [N m].
HELD_TORQUES_NM = (-2.0, -1.0, 1.0, 2.0)
#: How long each torque is held before the angle is read [s]: chosen, many times the
#: slowest time constant of the joint (the spring alone against the damping).
SETTLE_S = 6.0


def _settled_angle(params: PlantParams, p0: float, tau: float, settle_s: float) -> float:
    plant = Plant(p0_mpa=p0, sensor_noise=False, params=params)
    plant.reset(0.0)
    for _ in range(int(round(settle_s / plant.ts))):
        plant.step(0.0, tau_ext=tau)
    return plant.state["theta_deg"]


def joint_stiffness(params: PlantParams | None = None, p0s=STIFFNESS_P0_MPA,
                    torques=HELD_TORQUES_NM, settle_s: float = SETTLE_S) -> dict[float, float]:
    """Stiffness of the joint at dP = 0 for each nominal pressure [N m/deg].

    Parameters
    ----------
    params : PlantParams, optional
        The plant (defaults if omitted).
    p0s : sequence of float
        Nominal pressures of eq. 3 [MPa].
    torques : sequence of float
        External torques held on the joint, one run each [N m].
    settle_s : float
        How long each torque is held before the angle is read [s].

    Returns
    -------
    dict
        ``{P0 [MPa]: d tau / d theta [N m/deg]}``, the least-squares slope.
    """
    params = params if params is not None else PlantParams()
    out = {}
    for p0 in p0s:
        theta = [_settled_angle(params, float(p0), float(t), settle_s) for t in torques]
        out[float(p0)] = float(np.polyfit(theta, torques, 1)[0])
    return out


def pressure_independent_share(stiffness: dict[float, float]) -> float:
    """Share of the stiffness at Table 1's P0 that the empty joint (P0 = 0) keeps [-]."""
    return stiffness[0.0] / stiffness[P0_MPA]


def stiffness_ratio(stiffness: dict[float, float], hi: float = 0.4) -> float:
    """``k(P0 = hi) / k(P0 = 0.2 MPa)`` [-]."""
    return stiffness[hi] / stiffness[P0_MPA]


def stiffness_summary(stiffness: dict[float, float]) -> dict:
    """The JSON figures: ``stiffness_nm_per_deg`` by P0 (keys as P0 in MPa, ``"0.2"``),
    the pressure-independent share at 0.2 MPa and the ratio k(0.4) / k(0.2)."""
    return {"stiffness_nm_per_deg": {f"{p:g}": k for p, k in stiffness.items()},
            "pressure_independent_share": pressure_independent_share(stiffness),
            "stiffness_ratio_0.4_0.2": stiffness_ratio(stiffness)}


def stiffness_markdown(stiffness: dict[float, float]) -> str:
    """The stiffness by P0 and the pressure-independent part's share of it, as Markdown."""
    ps = list(stiffness)
    k0 = stiffness.get(0.0)
    lines = ["| P0 [MPa] | " + " | ".join(f"{p:g}" for p in ps) + " |",
             "|---|" + "---|" * len(ps),
             "| stiffness [N m/deg] | " + " | ".join(f"{stiffness[p]:.4f}" for p in ps) + " |"]
    if k0 is not None:
        lines.append("| pressure-independent share | " + " | ".join(
            f"{k0 / stiffness[p]:.0%}" for p in ps) + " |")
    return "\n".join(lines)


def plot_stiffness(stiffness: dict[float, float], path, title: str | None = None) -> None:
    """Stiffness against P0, with the pressure-independent part (P0 = 0) as a line."""
    ps = [p for p in stiffness if p > 0]
    fig, axes = subplots(figsize=(6.0, 4.0))
    ax = axes[0, 0]
    ax.plot(ps, [stiffness[p] for p in ps], "o-", label="joint, held torques +-1, +-2 N m")
    if 0.0 in stiffness:
        ax.axhline(stiffness[0.0], color="0.5", ls="--",
                   label="pressure independent (both muscles empty)")
    ax.axvline(P0_MPA, color="0.8", lw=0.8)
    ax.set(xlabel="nominal pressure P0 [MPa]", ylabel="stiffness at dP = 0 [N m/deg]",
           xlim=(0, max(ps) * 1.05), ylim=(0, max(stiffness.values()) * 1.1),
           title=title or "Joint stiffness set by P0")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(**GRID)
    fig.tight_layout()
    save(fig, path)
