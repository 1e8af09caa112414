"""Discrete second-order-plus-dead-time (SOPDT) model of the antagonistic actuator (eq. 4)."""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, replace

import numpy as np

from ._checks import ParameterError, finite, positive

__all__ = ["SOPDTModel", "PAPER_MODEL", "PAPER_TS", "MODEL_PARAMS", "DelayFreeCopy"]

#: Sample time of the paper's control system [s] (Section 4.1: "T_s = 5 ms").
PAPER_TS = 0.005
#: The parameters of eq. 4 with n = m = 2, in Table 2's order (the sample time aside).
MODEL_PARAMS = ("a1", "a2", "b1", "b2", "d")


@dataclass(frozen=True)
class SOPDTModel:
    """Eq. 4 with n = m = 2, from differential pressure to joint angle.

    ``y[k+1] = -a1 y[k] - a2 y[k-1] + b1 u[k-d] + b2 u[k-d-1] + p[k]``

    Parameters
    ----------
    a1, a2 : float
        Denominator coefficients [-].
    b1, b2 : float
        Numerator coefficients [deg/MPa]. ``b1 + b2`` must not be zero.
    d : int
        Dead time [samples], ``d >= 0``.
    ts : float
        Sample time [s].

    Examples
    --------
    >>> from controllers import PAPER_MODEL
    >>> round(PAPER_MODEL.dc_gain, 1)
    37.3
    >>> PAPER_MODEL.d, PAPER_MODEL.ts
    (22, 0.005)
    """

    a1: float
    a2: float
    b1: float
    b2: float
    d: int
    ts: float

    def __post_init__(self) -> None:
        for name in MODEL_PARAMS[:4]:
            object.__setattr__(self, name, finite(name, getattr(self, name)))
        positive("ts", self.ts)
        object.__setattr__(self, "ts", float(self.ts))
        d = self.d
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)):
            if isinstance(d, float) and math.isfinite(d) and d == int(d):
                d = int(d)
            else:
                raise ParameterError(f"d must be a whole number of samples, got {self.d!r}")
        if d < 0:
            raise ParameterError(f"d must be >= 0 samples, got {self.d!r}")
        object.__setattr__(self, "d", int(d))
        if self.b1 + self.b2 == 0.0:
            raise ParameterError(
                f"b1 + b2 must not be zero (the model has no input gain), got b1={self.b1!r}, "
                f"b2={self.b2!r}"
            )

    # -- derived figures -------------------------------------------------------------
    @property
    def b_sum(self) -> float:
        """Input gain per sample ``b1 + b2`` [deg/MPa]."""
        return self.b1 + self.b2

    @property
    def dc_gain(self) -> float:
        """Static gain ``(b1 + b2) / (1 + a1 + a2)`` [deg/MPa]; inf for a pole at z = 1."""
        den = 1.0 + self.a1 + self.a2
        return math.inf if den == 0.0 else self.b_sum / den

    @staticmethod
    def stable(a1: float, a2: float) -> bool:
        """Both roots of ``z^2 + a1 z + a2`` strictly inside the unit circle (Jury's
        test for a quadratic: ``|a2| < 1`` and ``|a1| < 1 + a2``)."""
        return abs(a2) < 1.0 and abs(a1) < 1.0 + a2

    @property
    def is_stable(self) -> bool:
        """Both poles strictly inside the unit circle (:meth:`stable`)."""
        return self.stable(self.a1, self.a2)

    @property
    def poles(self) -> tuple[complex, complex]:
        """Roots of ``z^2 + a1 z + a2``."""
        disc = cmath.sqrt(self.a1 * self.a1 - 4.0 * self.a2)
        return ((-self.a1 + disc) / 2.0, (-self.a1 - disc) / 2.0)

    def _s_poles(self) -> tuple[complex, complex]:
        out = []
        for z in self.poles:
            if abs(z) == 0.0:
                raise ParameterError(
                    f"a pole at z = 0 has no continuous equivalent (a2={self.a2!r})")
            out.append(cmath.log(z) / self.ts)
        return out[0], out[1]

    @property
    def wn(self) -> float:
        """Natural frequency of the continuous equivalent (poles s = ln z / ts) [rad/s]."""
        s1, s2 = self._s_poles()
        return math.sqrt(abs((s1 * s2).real))

    @property
    def zeta(self) -> float:
        """Damping ratio of the continuous equivalent [-]."""
        s1, s2 = self._s_poles()
        wn = math.sqrt(abs((s1 * s2).real))
        return -((s1 + s2).real) / (2.0 * wn)

    @property
    def dead_time_s(self) -> float:
        """Dead time ``d * ts`` [s]."""
        return self.d * self.ts

    def replace(self, **changes: float) -> SOPDTModel:
        """A copy with some parameters changed (validated again)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return {"a1": self.a1, "a2": self.a2, "b1": self.b1, "b2": self.b2, "d": self.d,
                "ts": self.ts}

    # -- simulation ------------------------------------------------------------------
    def next_output(self, y_k: float, y_km1: float, u_kd: float, u_kd1: float) -> float:
        """Eq. 4 for one step without disturbance: ``y[k+1]`` from ``y[k]``, ``y[k-1]``,
        ``u[k-d]`` and ``u[k-d-1]``."""
        return -self.a1 * y_k - self.a2 * y_km1 + self.b1 * u_kd + self.b2 * u_kd1

    def simulate(self, u, p=None, y0: float = 0.0) -> np.ndarray:
        """Output of eq. 4 for an input sequence, from rest.

        Parameters
        ----------
        u : array_like, shape (n,)
            Differential pressure [MPa]; ``u[k]`` for ``k < 0`` is taken as 0.
        p : array_like, shape (n,), optional
            Disturbance added at each step [deg]; zero if omitted.
        y0 : float
            Initial angle ``y[0] = y[-1]`` [deg].

        Returns
        -------
        numpy.ndarray, shape (n,)
            Joint angle [deg], ``y[0] = y0``.
        """
        u = np.asarray(u, dtype=float)
        if u.ndim != 1:
            raise ValueError(f"u must be one-dimensional, got shape {u.shape}")
        n = u.size
        if p is None:
            p = np.zeros(n)
        else:
            p = np.asarray(p, dtype=float)
            if p.shape != u.shape:
                raise ValueError(f"p must have the shape of u {u.shape}, got {p.shape}")
        upad = np.concatenate([np.zeros(self.d + 1), u])  # upad[k + d + 1] = u[k]
        y = np.empty(n)
        if n == 0:
            return y
        y[0] = y0
        yprev = y0
        step = self.next_output
        for k in range(n - 1):
            # u[k-d] = upad[k+1], u[k-d-1] = upad[k]
            y[k + 1] = step(y[k], yprev, upad[k + 1], upad[k]) + p[k]
            yprev = y[k]
        return y


class DelayFreeCopy:
    """Eq. 4 without its dead time, run on the applied input (the heart of a Smith
    predictor and of the dead-time observers).

    ``now`` is ``ym_k``, what the plant should show ``d`` samples later, ``before`` is
    ``ym_{k-1}`` and ``delayed`` is ``ym_{k-d}``, what it should show now; all from
    rest, without disturbance [deg].

    Parameters
    ----------
    model : SOPDTModel
        The model it runs; its dead time ``d`` sets the length of the history.
    """

    def __init__(self, model: SOPDTModel) -> None:
        self.model = model
        self._ring = [0.0] * (model.d + 1)  # ym_{k-d} .. ym_k
        self.reset()

    def reset(self) -> None:
        """Back to rest."""
        self._ring[:] = [0.0] * len(self._ring)
        self._pos = 0  # index of ym_{k-d} in the ring
        self.now = 0.0
        self.before = 0.0
        self._u1 = 0.0  # u_{k-1}

    @property
    def delayed(self) -> float:
        """``ym_{k-d}`` [deg]."""
        return self._ring[self._pos]

    def commit(self, u: float) -> None:
        """Advance by one sample on the applied input ``u_k`` [MPa]."""
        ym_next = self.model.next_output(self.now, self.before, u, self._u1)
        self.before, self.now = self.now, ym_next
        self._u1 = u
        # the ring holds ym_{k+1-d} .. ym_{k+1}: overwrite the oldest
        self._ring[self._pos] = ym_next
        self._pos = (self._pos + 1) % len(self._ring)


#: The paper's identified model, Table 2 means; Ts from Section 4.1.
PAPER_MODEL = SOPDTModel(a1=-1.9139, a2=0.9164, b1=0.0472, b2=0.0460, d=22, ts=PAPER_TS)
