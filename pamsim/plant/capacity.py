"""The heaviest load the rig can swing, from the plant's own parameters.

The rig lies flat (the joint axis is vertical), so a load does not pull the joint
down: it adds inertia, ``m L^2`` at the load arm ``L``. What limits it is the
muscles' force when the joint has to turn around. Take the gentlest scenario, the
20 deg sine at 0.2 Hz: at the end of its swing, ``theta = A``, the joint stands
still and must accelerate back by ``A w^2``. Damping does nothing at zero speed,
so the torque balance there is ``I A w^2 = S(A) + R F_A(p_max)``: the return spring
and the anterior muscle at full pressure (stretched by ``R A``) pull back together.
A heavier load than the one that balances it overshoots the reference whatever
any controller does, and no scenario can be tracked.

With the default :class:`~pamsim.plant.PlantParams` this is about 1600 kg (at the
end of the swing the stretched anterior muscle pulls hard: it is far from its free
contraction there); the open-loop authority
(:func:`pamsim.plant.authority.authority`) agrees: driven with the whole input at
0.2 Hz, the plant still swings about 26 deg with 0.9 times the limit and only about
15 deg with 1.6 times it (tests/test_capacity.py checks the two sides).
"""

from __future__ import annotations

import math
from functools import lru_cache

from ..errors import ConfigError
from ..trajectories import SINE_AMPLITUDE_DEG, SINE_FREQS_HZ
from ..units import DEG
from .mujoco_plant import Plant
from .params import PlantParams

__all__ = ["max_load_kg", "check_load"]


def max_load_kg(params: PlantParams | None = None) -> float:
    """Heaviest load [kg] the muscles can turn around at the ends of the slowest scenario.

    >>> 1000 < max_load_kg() < 2500
    True
    """
    p = params or PlantParams()
    return max(_spare_inertia(p) / p.load_arm_m ** 2, 0.0)


@lru_cache(maxsize=64)
def _spare_inertia(p: PlantParams) -> float:
    """Inertia [kg m^2] the muscles could still turn around beyond the rig's own."""
    a = SINE_AMPLITUDE_DEG * DEG
    w = 2.0 * math.pi * min(SINE_FREQS_HZ)
    r = p.pulley_radius_m
    # the anterior muscle at full pressure, the posterior empty, at rest at theta = A (the
    # model answers: its plugins hold the force law and the spring)
    pull_back = -Plant(sensor_noise=False, params=p).static_torque(
        SINE_AMPLITUDE_DEG, p.p_max_mpa, 0.0)
    # a uniform bar about its end, and the pulley as a disc
    own = p.link_mass_kg * p.link_length_m ** 2 / 3.0 + 0.5 * p.pulley_mass_kg * r ** 2
    return pull_back / (a * w * w) - own


def check_load(load_kg: float, params: PlantParams | None = None, what: str = "load") -> None:
    """ConfigError if ``load_kg`` is not a mass the rig can swing (see the module)."""
    if not (math.isfinite(load_kg) and load_kg >= 0):
        raise ConfigError(f"{what} must be a mass >= 0 kg, got {load_kg!r}")
    if params is not None and not _spare_inertia(params) > 0:
        raise ConfigError("these plant parameters give a rig that cannot swing even its own "
                          "link: at full pressure the muscles cannot turn the joint around "
                          f"at the ends of the slowest scenario ({SINE_AMPLITUDE_DEG:g} deg "
                          f"at {min(SINE_FREQS_HZ):g} Hz); check link_mass_kg, "
                          "link_length_m, pulley_mass_kg, the muscle and the spring")
    limit = max_load_kg(params)
    if load_kg > limit:
        raise ConfigError(f"{what} {load_kg:g} kg is more than the rig can swing: at most "
                          f"{limit:.0f} kg, the load at which the muscles at full pressure "
                          f"can no longer turn the joint around at the ends of the "
                          f"slowest scenario ({SINE_AMPLITUDE_DEG:g} deg at "
                          f"{min(SINE_FREQS_HZ):g} Hz)")
