"""Fractional-order integral with the short-memory principle (Appendix A).

The Riemann-Liouville integral (A3) of a signal held constant over each sample
becomes the weighted sum (A7) with weights (A8). Keeping only the last N samples
(the short-memory principle, N = ceil(memory_s / ts)) gives

    Xi_k = sum_{i=0}^{N-1} w_i e_{k-i},   w_i = ((i+1)^alpha - i^alpha) ts^alpha / Gamma(alpha+1)

which is (A7) with the weights of (A13) (``w_i`` is the paper's ``Omega_{N-i}``).
:class:`FractionalIntegral` evaluates it with the recursion of (A10)/(A12),

    Xi_k = Xi_{k-1} + sum_{j=1}^{N} Omega_j (e_{k-N+j} - e_{k-N+j-1}),

i.e. with a *difference* in the last term too. The printed (A11), (A12) and eq. 7
have ``Omega_1 e_{k-N+1}`` there instead; that term does not follow from (A7)
(it adds ``Omega_1 e_{k-N}`` every step, so a constant input would grow without
bound), while eq. 8 of the paper prints the difference. See docs/derivation.md.
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import ParameterError, in_range, positive

__all__ = ["FractionalIntegral", "fractional_weights", "memory_samples", "direct_sum",
           "MAX_MEMORY_SAMPLES"]

#: Longest short memory [samples] (``PAMCTL_MAX_MEMORY_SAMPLES`` in fmu/pamctl.h): an hour
#: at 5 ms is 720,000; a step costs O(N), so a longer memory only slows the run while its
#: oldest weights no longer matter.
MAX_MEMORY_SAMPLES = 1_000_000


def memory_samples(memory_s: float, ts: float) -> int:
    """Number of samples ``N = ceil(memory_s / ts)`` kept by the short memory (A11).

    Parameters
    ----------
    memory_s : float
        Length of the short memory [s], at least one sample.
    ts : float
        Sample time [s].

    Returns
    -------
    int
        ``N``, at most :data:`MAX_MEMORY_SAMPLES`.
    """
    ts = positive("ts", ts)
    memory_s = positive("memory_s", memory_s)
    ratio = memory_s / ts
    n = math.ceil(ratio - 1e-9 * max(1.0, ratio))  # 1.0/0.005 must give 200, not 201
    if n < 1 or memory_s < ts * (1.0 - 1e-9):
        raise ParameterError(
            f"memory_s must be at least one sample (ts={ts!r} s), got {memory_s!r} s"
        )
    if n > MAX_MEMORY_SAMPLES:
        raise ParameterError(
            f"memory_s must be at most {MAX_MEMORY_SAMPLES} samples "
            f"({MAX_MEMORY_SAMPLES * ts:g} s at ts={ts!r} s), got {memory_s!r} s"
        )
    return n


def fractional_weights(alpha: float, ts: float, n: int) -> np.ndarray:
    """Weights ``w_i``, i = 0..n-1, newest sample first (A8, A13).

    ``sum(w[:k]) = (k ts)^alpha / Gamma(alpha + 1)`` for every k.

    Parameters
    ----------
    alpha : float
        Fractional order, in (0, 1].
    ts : float
        Sample time [s].
    n : int
        Number of weights (the memory's samples).

    Returns
    -------
    numpy.ndarray
        The ``n`` weights [s^alpha].
    """
    alpha = in_range("alpha", alpha, 0.0, 1.0, lo_open=True)
    ts = positive("ts", ts)
    i = np.arange(n + 1, dtype=float)
    cum = i**alpha  # (i)^alpha; differences give the weights
    return np.diff(cum) * (ts**alpha / math.gamma(alpha + 1.0))


def direct_sum(e, alpha: float, ts: float, n: int) -> np.ndarray:
    """Short-memory fractional integral of a whole sequence by the direct sum (A7).

    Reference implementation, O(n) per sample; ``e[k]`` for ``k < 0`` is 0.

    Parameters
    ----------
    e : array_like
        The sequence, one value per sample.
    alpha : float
        Fractional order, in (0, 1].
    ts : float
        Sample time [s].
    n : int
        Samples of the short memory.

    Returns
    -------
    numpy.ndarray
        The integral at every sample, as long as ``e`` (``e``'s unit times s^alpha).
    """
    e = np.asarray(e, dtype=float)
    w = fractional_weights(alpha, ts, n)
    full = np.convolve(e, w)[: e.size]
    return full


class FractionalIntegral:
    """Recursive short-memory fractional integral of order ``alpha`` (Appendix A).

    Parameters
    ----------
    alpha : float
        Order, in (0, 1].
    ts : float
        Sample time [s].
    memory_s : float
        Memory length L [s]; ``N = ceil(L / ts)`` samples are kept.

    Notes
    -----
    The state is a ring buffer of the last N differences ``e_j - e_{j-1}`` and the
    running value; each :meth:`update` costs O(N). The integral has no gain: the
    sliding surface multiplies it by ``K_I`` (eq. 6-7).

    Examples
    --------
    >>> foi = FractionalIntegral(alpha=0.5, ts=0.01, memory_s=1.0)
    >>> for _ in range(100):
    ...     value = foi.update(1.0)
    >>> round(value, 6)  # 1^0.5 / Gamma(1.5)
    1.128379
    """

    def __init__(self, alpha: float, ts: float, memory_s: float) -> None:
        self.alpha = in_range("alpha", alpha, 0.0, 1.0, lo_open=True)
        self.ts = positive("ts", ts)
        self.memory_s = positive("memory_s", memory_s)
        self.n = memory_samples(memory_s, ts)
        self.weights = fractional_weights(self.alpha, self.ts, self.n)
        # Doubled ring buffer: the window of the last N differences, oldest first, is
        # always the contiguous slice _buf[_pos : _pos + N].
        self._w_oldest_first = self.weights[::-1].copy()
        self._buf = np.zeros(2 * self.n)
        self.reset()

    def reset(self) -> None:
        """Forget the history: all past samples are zero."""
        self._buf[:] = 0.0
        self._pos = 0
        self._last = 0.0
        self.value = 0.0

    def _push(self, diff: float) -> None:
        n = self.n
        self._buf[self._pos] = diff
        self._buf[self._pos + n] = diff
        self._pos = (self._pos + 1) % n

    def update(self, e: float) -> float:
        """Add sample ``e_k`` and return ``Xi_k``."""
        e = float(e)
        self._push(e - self._last)
        self._last = e
        window = self._buf[self._pos : self._pos + self.n]
        self.value += float(np.dot(self._w_oldest_first, window))
        return self.value

    def next_affine(self) -> tuple[float, float]:
        """Coefficients ``(c0, c1)`` with ``Xi_{k+1} = c0 + c1 e_{k+1}``.

        Used to solve the reaching law for the next error without changing state.
        """
        n = self.n
        # Differences that would be in the window at k+1, except the newest one,
        # are the newest N-1 of the current window.
        window = self._buf[self._pos + 1 : self._pos + n]
        w0 = float(self.weights[0])
        c0 = self.value + float(np.dot(self._w_oldest_first[:-1], window)) - w0 * self._last
        return c0, w0

    @property
    def steady_value_per_unit(self) -> float:
        """``(N ts)^alpha / Gamma(alpha + 1)``: the value held for a constant unit input."""
        return (self.n * self.ts) ** self.alpha / math.gamma(self.alpha + 1.0)

    def __repr__(self) -> str:
        return (f"FractionalIntegral(alpha={self.alpha!r}, ts={self.ts!r}, "
                f"memory_s={self.memory_s!r})  # N={self.n}")
