"""The dead-time observer with a memory of the disturbance over the reference's period.

:class:`PeriodicObserver` is :class:`~controllers.observer.DelayObserver` with three
changes: the offset of the disturbance goes through two slow first-order low-passes
instead of one fast one; the part of the disturbance that repeats with the reference
is learnt, cycle after cycle, into a memory of one period and read back ``d``
samples ahead, so that the periodic part of the disturbance is carried across the
dead time instead of being held over it; and while the memory is still empty (the
first cycle, faded out over the second) the delay law's fast offset stands in for
it (docs/derivation.md, section 5).
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import ParameterError, finite, in_range
from .model import SOPDTModel
from .observer import DEFAULT_BETA, DelayObserver

__all__ = ["PeriodicObserver", "bspline_weights", "guard_weight", "DEFAULT_BETA_PERIODIC",
           "DEFAULT_LEARN", "DEFAULT_LEAK", "GUARD_BETA", "CELL_SAMPLES", "MAX_CELLS",
           "MAX_PERIOD_SAMPLES", "Q_SIDE"]

#: Pole of each of the two cascaded low-passes on the disturbance offset. Slow on
#: purpose (about 1 s of lag): the memory carries what repeats, so the offset is left
#: with the slow rest, and a fast offset loop rings at the loaded plant's large-signal
#: resonance (docs/derivation.md, section 5, measured per scenario).
DEFAULT_BETA_PERIODIC = 0.99
#: Share of a cell's mean innovation added to the cell per cycle. On the design model
#: the memory's error shrinks by |1 - learn| per cycle; with the plant's response R
#: times the model's it is |1 - learn R|, and 0.7 keeps that at 0.16-0.67 over the
#: ratios measured open loop on the rig model (docs/derivation.md, section 5.3).
DEFAULT_LEARN = 0.7
#: Share of a cell forgotten at each rewrite: what the learning cannot follow decays.
#: A periodic disturbance keeps a residue of about leak / (leak + learn) of itself
#: (2.8 %), the price of forgetting what does not repeat.
DEFAULT_LEAK = 0.02
#: Pole of the fast offset that stands in for the memory while it is empty: the delay
#: law's (controllers.observer.DEFAULT_BETA).
GUARD_BETA = DEFAULT_BETA
#: Target samples per memory cell (80 ms at 5 ms): the memory holds a few Hz of content,
#: read through a cubic B-spline so that the equivalent control, which inverts a
#: second-order model, sees no kinks.
CELL_SAMPLES = 16
#: Largest number of cells (``PAMCTL_MAX_CELLS`` in fmu/pamctl.h; tests/test_periodic.py
#: checks they agree).
MAX_CELLS = 256
#: Longest period the memory accepts [samples]: 100 s at 5 ms.
MAX_PERIOD_SAMPLES = 20000.0
#: Weight of each neighbour in the smoothing of a cell at its rewrite (1/4, 1/2, 1/4).
Q_SIDE = 0.25


def guard_weight(k: int, period: float | None) -> float:
    """Weight of the first-cycle guard at sample ``k``: 1 over the first period, falling
    linearly to 0 over the second, 0 from then on (and always without a period)."""
    if period is None:
        return 0.0
    x = float(k) / period
    return 1.0 if x < 1.0 else max(0.0, 2.0 - x)


def bspline_weights(t: float) -> tuple[float, float, float, float]:
    """Uniform cubic B-spline weights of the four cells around a point, ``t`` in [0, 1).

    They sum to one and make the curve twice continuously differentiable.
    """
    s = 1.0 - t
    t2 = t * t
    t3 = t2 * t
    return (s * s * s / 6.0, (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
            (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0, t3 / 6.0)


class PeriodicObserver(DelayObserver):
    """Disturbance prediction across the dead time with a memory of one reference period.

    As in :class:`~controllers.observer.DelayObserver`, the disturbance is the output
    mismatch ``delta_k = y_k - ym_{k-d}`` of a delay-free copy of the model. It is
    split into three parts,

        delta_k ~ theta (ym_{k-d} - y0) + M(k) + o_k,

    ``theta`` by the same recursive least squares (an input-gain error), ``M`` the
    memory at the phase ``k mod P`` of the reference's period ``P`` and ``o`` the slow
    rest: the innovation ``i_k = delta_k - theta (ym_{k-d} - y0) - M(k)`` through two
    cascaded low-passes with pole ``beta``. The output ``d`` samples ahead is predicted
    as ``(1 + theta) ym_k + o_k + M(k + d)``: the memory is read where it will be
    needed.

    While the memory is empty its part is carried by a guard: a fast offset ``f``, one
    pole at :data:`GUARD_BETA` on the same innovation (the delay law's offset), enters
    the prediction with weight ``w`` (:func:`guard_weight`: 1 over the first period,
    fading to 0 over the second) and the slow offset with ``1 - w``; the law blends its
    reaching factor the same way (``guard``).

    The memory holds ``C = round(P / cell_samples)`` cells (at most
    :data:`MAX_CELLS`) of width ``w = P / C``, read through a uniform cubic B-spline
    centred on the cells. While the phase sweeps a cell the innovation is summed;
    when it leaves the cell, the cell becomes
    ``(1 - leak) Q(cell) + learn * mean(i over the cell)`` with ``Q`` the smoothing
    1/4, 1/2, 1/4 over its neighbours. A cell is read again one period later, so the
    learning goes from cycle to cycle. Without a period the memory is off.

    Parameters
    ----------
    model : SOPDTModel
    beta : float
        Pole of each of the two offset low-passes, in [0, 1).
    predictor : {"gain", "hold"}
    period_samples : float or None
        The reference's period in samples (need not be whole), in
        [3, :data:`MAX_PERIOD_SAMPLES`]; None switches the memory off.
    learn : float
        Learning gain per cycle, in [0, 1].
    leak : float
        Share of a cell forgotten at each rewrite, in [0, 1].
    cell_samples : int
        Target width of a cell [samples], >= 1.
    forgetting, theta_bounds, p_max
        As in :class:`~controllers.observer.DelayObserver`.
    """

    def __init__(self, model: SOPDTModel, beta: float = DEFAULT_BETA_PERIODIC,
                 predictor: str = "gain", period_samples: float | None = None,
                 learn: float = DEFAULT_LEARN, leak: float = DEFAULT_LEAK,
                 cell_samples: int = CELL_SAMPLES, forgetting: float = 0.999,
                 theta_bounds: tuple[float, float] = (-0.5, 1.0), p_max: float = 1.0) -> None:
        self.learn = in_range("learn", learn, 0.0, 1.0)
        self.leak = in_range("leak", leak, 0.0, 1.0)
        if isinstance(cell_samples, bool) or not isinstance(cell_samples, (int, np.integer)) \
                or cell_samples < 1:
            raise ParameterError(f"cell_samples must be a whole number >= 1, got "
                                 f"{cell_samples!r}")
        self.cell_samples = int(cell_samples)
        if period_samples is None:
            self.period, self.cells, self.width = None, 0, 0.0
        else:
            period = finite("period_samples", period_samples)
            if not 3.0 <= period <= MAX_PERIOD_SAMPLES:
                raise ParameterError(f"the period must be 3 to {MAX_PERIOD_SAMPLES:g} samples, "
                                     f"got {period!r}")
            self.period = period
            # round half up, as fmu/pamctl.c does (Python's round() goes to even)
            self.cells = min(max(3, math.floor(period / self.cell_samples + 0.5)), MAX_CELLS)
            self.width = period / self.cells
        super().__init__(model, beta=beta, predictor=predictor, forgetting=forgetting,
                         theta_bounds=theta_bounds, p_max=p_max)

    def reset(self) -> None:
        super().reset()
        # a list: a Python float per cell reads several times faster than a numpy scalar
        self._mem = [0.0] * self.cells
        self._o1 = 0.0  # output of the first offset low-pass
        self._k = 0  # samples since the start: the phase is k mod P
        self._acc = 0.0  # sum of the innovation over the cell being swept
        self._nacc = 0
        self._cell = -1  # the cell being swept
        self._fast = 0.0  # the guard's fast offset
        self.guard = self._guard_weight(0)

    def _phase(self, j: int) -> float:
        ph = math.fmod(float(j), self.period)
        return ph + self.period if ph < 0.0 else ph

    def _guard_weight(self, k: int) -> float:
        """The first-cycle guard's weight at sample ``k`` (:func:`guard_weight`)."""
        return guard_weight(k, self.period)

    def memory(self, j: int) -> float:
        """``M`` at sample ``j`` (any integer; taken modulo the period) [deg]."""
        if not self.cells:
            return 0.0
        x = self._phase(j) / self.width - 0.5
        i = math.floor(x)
        # bspline_weights(x - i), written out: four reads a step
        t = x - i
        s = 1.0 - t
        t2 = t * t
        t3 = t2 * t
        w0, w1, w2, w3 = (s * s * s / 6.0, (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
                          (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0, t3 / 6.0)
        c, mem = self.cells, self._mem
        return (w0 * mem[(i - 1) % c] + w1 * mem[i % c] + w2 * mem[(i + 1) % c]
                + w3 * mem[(i + 2) % c])

    def cell_values(self) -> np.ndarray:
        """A copy of the memory's cells [deg] (empty without a period)."""
        return np.array(self._mem[:self.cells])

    def _learn(self, k: int, innovation: float) -> None:
        if not self.cells:
            return
        c = self.cells
        cell = min(int(self._phase(k) / self.width), c - 1)
        if cell != self._cell and self._nacc:
            i, mem = self._cell, self._mem
            q = Q_SIDE * (mem[(i - 1) % c] + mem[(i + 1) % c]) + (1.0 - 2.0 * Q_SIDE) * mem[i]
            mem[i] = (1.0 - self.leak) * q + self.learn * (self._acc / self._nacc)
            self._acc, self._nacc = 0.0, 0
        self._cell = cell
        self._acc += innovation
        self._nacc += 1

    def _mismatch(self, y: float, ym_d: float) -> float:
        # what the memory expects here is not a disturbance left to estimate
        return y - ym_d - self.memory(self._k)

    def _correction(self, delta: float, x: float) -> tuple[float, tuple[float, float, float]]:
        # the two slow low-passes, the guard's fast offset and the memory, read ahead
        k, d = self._k, self.model.d
        innovation = delta - self.theta * x
        b = self.beta
        self._o1 = b * self._o1 + (1.0 - b) * innovation
        self.offset = b * self.offset + (1.0 - b) * self._o1
        self._fast = GUARD_BETA * self._fast + (1.0 - GUARD_BETA) * innovation
        self._learn(k, innovation)
        w = self.guard = self._guard_weight(k)
        base = (w * self._fast + (1.0 - w) * self.offset) + self._y0
        return base, (self.memory(k + d - 1), self.memory(k + d), self.memory(k + d + 1))

    def commit(self, u: float) -> None:
        super().commit(u)
        self._k += 1
