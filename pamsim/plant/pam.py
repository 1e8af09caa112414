"""Pneumatic artificial muscle: Tondu-Lopez force law and Maxwell-slip hysteresis.

Pure functions and a small state object, shared by :mod:`pamsim.plant` (which runs
them once per control period beside MuJoCo) and by the tests (which use them to
predict equilibria and loop widths). SI units: m, Pa, N.

Force law (Tondu and Lopez, IEEE Control Systems 20(2), 2000), with the contraction
of eq. 2, ``eps = (y0 - y) / y0``::

    F = A0 P c(y, P),   c = a (1 - k(P) eps)^2 - b,   a = 3 / tan^2(alpha0),
    b = 1 / sin^2(alpha0),   A0 = pi r0^2,   k(P) = k_inf + k_rise exp(-P / P_k)

``k`` sets the contraction at which the force vanishes, ``eps_f = (1 - sqrt(b / a)) /
k``: the muscle's free contraction. Tondu and Lopez introduced ``k`` because real
muscles stop short of the braid's ideal contraction, the inner tube resisting the
radial growth; that resistance weighs less as the pressure rises, so the free
contraction grows with ``P`` (k falls towards ``k_inf``). ``k_rise = 0`` is the
constant-k law. Near the free contraction, as Table 1 puts the muscles at ``P0``, the
force is small and its slope in length large: the muscles' own stiffness then
dominates the joint's, and it follows the pressures (docs/plant.md).

``c`` is a quadratic in ``y`` at a given pressure; the plant hands MuJoCo the tension's
tangent in length and pressure at the current length and pressure once per control
period (``gaintype="affine"`` and an ``affine`` bias).

Hysteresis: a Maxwell-slip model (Vo-Minh et al. 2011) of ``N`` elastic-slip
elements in parallel with the muscle. Element ``i`` has a pre-slip travel
``delta_i`` [m] and slips at ``w_i * h * A0 * P``: its force is ``w_i h A0 P z_i``
with the normalised deflection ``z_i`` in ``[-1, 1]``. The slip force is
proportional to the pressure (braid friction under a normal load that grows with
``P``), so the loop widens with pressure, and the model is rate independent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ForceCoeffs", "force_coeffs", "tondu_c", "MaxwellSlip"]


@dataclass(frozen=True)
class ForceCoeffs:
    """Tondu-Lopez coefficients of one muscle, with the pressure-dependent ``k``.

    Attributes
    ----------
    area_m2 : float
        ``A0 = pi r0^2`` [m^2].
    a, b : float
        Tondu-Lopez braid constants [-].
    k : float
        ``k_inf``, the correction factor at high pressure [-].
    k_rise : float
        ``k(0) - k_inf`` [-] (0: a constant k).
    k_pressure_pa : float
        Pressure scale ``P_k`` of the fall of ``k`` [Pa].
    y0_m, yn_m : float
        Deflated and nominal length (Table 1) [m].
    """

    area_m2: float
    a: float
    b: float
    k: float
    k_rise: float
    k_pressure_pa: float
    y0_m: float
    yn_m: float

    def k_of(self, p_pa: float) -> float:
        """``k(P)`` [-]."""
        if self.k_rise == 0.0:
            return self.k
        return self.k + self.k_rise * math.exp(-p_pa / self.k_pressure_pa)

    def c(self, y_m: float, p_pa: float) -> float:
        """``c(y, P)`` [-] (negative beyond the free contraction)."""
        s = 1.0 - self.k_of(p_pa) * (self.y0_m - y_m) / self.y0_m
        return self.a * s * s - self.b

    def dc_dy(self, y_m: float, p_pa: float) -> float:
        """``dc/dy`` at fixed pressure [1/m]."""
        k = self.k_of(p_pa)
        s = 1.0 - k * (self.y0_m - y_m) / self.y0_m
        return 2.0 * self.a * k * s / self.y0_m

    def dc_dp(self, y_m: float, p_pa: float) -> float:
        """``dc/dP`` at fixed length [1/Pa]: k falls with the pressure, so c grows."""
        if self.k_rise == 0.0:
            return 0.0
        eps = (self.y0_m - y_m) / self.y0_m
        decay = math.exp(-p_pa / self.k_pressure_pa)
        s = 1.0 - (self.k + self.k_rise * decay) * eps
        return 2.0 * self.a * s * eps * self.k_rise * decay / self.k_pressure_pa

    def tangent(self, y_m: float, p_pa: float) -> tuple[float, float, float]:
        """``(c, dc/dy, dc/dP)`` at ``(y_m, p_pa)`` in one pass (as :meth:`c`,
        :meth:`dc_dy` and :meth:`dc_dp` give them) [-], [1/m], [1/Pa]."""
        eps = (self.y0_m - y_m) / self.y0_m
        if self.k_rise == 0.0:
            k, dk = self.k, 0.0
        else:
            decay = math.exp(-p_pa / self.k_pressure_pa)
            k, dk = self.k + self.k_rise * decay, self.k_rise * decay / self.k_pressure_pa
        s = 1.0 - k * eps
        return (self.a * s * s - self.b, 2.0 * self.a * k * s / self.y0_m,
                2.0 * self.a * s * eps * dk)

    def free_contraction(self, p_pa: float) -> float:
        """Contraction at which the force vanishes, ``(1 - sqrt(b / a)) / k(P)`` [-]."""
        return (1.0 - math.sqrt(self.b / self.a)) / self.k_of(p_pa)

    def tension(self, p_pa: float, y_m: float) -> float:
        """Static muscle tension ``A0 P c(y, P)``, never negative [N]."""
        return max(self.area_m2 * p_pa * self.c(y_m, p_pa), 0.0)

    def potential(self, p_pa: float, y_m: float) -> float:
        """``A0 P int_{y_N}^{y} max(c, 0)`` [J]: the muscle's stored energy at fixed
        pressure (the slack part, beyond the free contraction, stores none)."""
        k = self.k_of(p_pa)
        y_f = self.y0_m * (1.0 - self.free_contraction(p_pa))  # slack below this length

        def prim(y: float) -> float:  # antiderivative of c in y
            s = 1.0 - k * (self.y0_m - y) / self.y0_m
            return self.a * s ** 3 * self.y0_m / (3.0 * k) - self.b * y

        return self.area_m2 * p_pa * (prim(max(y_m, y_f)) - prim(max(self.yn_m, y_f)))


def tondu_c(eps: float, a: float, b: float, k: float) -> float:
    """Tondu-Lopez ``a (1 - k eps)^2 - b`` at contraction ``eps`` [-]."""
    return a * (1.0 - k * eps) ** 2 - b


def force_coeffs(diameter_m: float, braid_angle_deg: float, k: float, y0_m: float,
                 yn_m: float, k_rise: float = 0.0, k_pressure_pa: float = 1.0e5
                 ) -> ForceCoeffs:
    """Tondu-Lopez coefficients for a muscle of rest diameter ``diameter_m``.

    Parameters
    ----------
    diameter_m : float
        Rest (braid) diameter ``2 r0`` [m].
    braid_angle_deg : float
        Initial braid angle ``alpha0`` [deg].
    k : float
        Tondu-Lopez correction of the maximum contraction at high pressure [-].
    y0_m, yn_m : float
        Deflated length ``y0`` and nominal length ``y_N`` [m].
    k_rise : float
        ``k(0) - k`` [-].
    k_pressure_pa : float
        Pressure scale of the fall of ``k`` [Pa].
    """
    alpha = math.radians(braid_angle_deg)
    a = 3.0 / math.tan(alpha) ** 2
    b = 1.0 / math.sin(alpha) ** 2
    return ForceCoeffs(area_m2=math.pi * diameter_m ** 2 / 4.0, a=a, b=b, k=k, k_rise=k_rise,
                       k_pressure_pa=k_pressure_pa, y0_m=y0_m, yn_m=yn_m)


class MaxwellSlip:
    """Maxwell-slip elements of one muscle (state: normalised deflections ``z_i``).

    Parameters
    ----------
    weights : sequence of float
        Share of the total slip force carried by each element [-].
    preslip_m : sequence of float
        Travel before each element slips [m].
    slip_per_pa : float
        Total slip force per pascal of muscle pressure, ``h A0`` [N/Pa].
    """

    __slots__ = ("_w", "_inv_delta", "_z", "slip_per_pa", "_wz")

    def __init__(self, weights, preslip_m, slip_per_pa: float) -> None:
        self._w = tuple(float(w) for w in weights)
        self._inv_delta = tuple(1.0 / float(d) for d in preslip_m)
        self.slip_per_pa = float(slip_per_pa)
        self.reset()

    def reset(self) -> None:
        """All elements relaxed (the muscle has not moved since it was inflated)."""
        self._z = [0.0] * len(self._w)
        self._wz = 0.0

    def update(self, dy_m: float) -> float:
        """Advance by a length change ``dy_m`` [m]; return ``sum w_i z_i`` [-]."""
        z = self._z
        wz = 0.0
        for i, inv in enumerate(self._inv_delta):
            zi = z[i] + dy_m * inv
            if zi > 1.0:
                zi = 1.0
            elif zi < -1.0:
                zi = -1.0
            z[i] = zi
            wz += self._w[i] * zi
        self._wz = wz
        return wz

    def tension(self, p_pa: float) -> float:
        """Friction force resisting the last motion, as a tension [N] (> 0 stretching)."""
        return self.slip_per_pa * p_pa * self._wz

    def energy(self, p_pa: float) -> float:
        """Elastic energy stored in the stuck elements [J]."""
        total = 0.0
        for w, inv, z in zip(self._w, self._inv_delta, self._z, strict=True):
            total += 0.5 * self.slip_per_pa * p_pa * w * z * z / inv
        return total

    @property
    def z(self) -> tuple[float, ...]:
        return tuple(self._z)
