"""Discrete sliding mode tracking laws: DFISMC (eqs. 6-21) and a conventional DSMC.

Both laws share everything but the sliding surface: the SOPDT model, the
disturbance observer, the dead-time handling, the reaching law and the input
limits. Per step they

1. take the measured angle ``y_k`` and the reference ``preview`` samples ahead;
2. ask the observer for the regulated output ``y_now`` and the affine map
   ``y_next = a + b u_k`` (``y_now`` is the measurement itself in the paper's
   variant and the output predicted ``d`` samples ahead in the default one);
3. form the error ``e_k = r - y_now`` and the surface ``S_k``;
4. pick the next error so that the reaching law ``S_{k+1} = rho S_k (- K_sw sign S_k)``
   holds, solve the map for ``u_k``, and clip it to ``[u_min, u_max]``.

``variant="paper"`` is the law as printed: the observer of eqs. 16-17, the
surface regulated on the measured error, ``S_{k+1} = 0`` and the solve by ``b1``
(eq. 21). It is exact on a delay-free model and diverges on a plant with dead
time (docs/derivation.md). ``variant="delay"`` keeps the structure and moves it
across the dead time with :class:`~controllers.observer.DelayObserver`.
``variant="repetitive"`` (the default) is the delay law with
:class:`~controllers.periodic.PeriodicObserver`: a slow two-pole filter on the
disturbance offset and, given the reference's period ``period_s``, a memory of the
disturbance over one period that carries its periodic part across the dead time;
its reaching factor is 0.97, and while the memory is empty (the first cycle, faded
out over the second) the law runs with the delay law's fast offset and 0.9.

``disturbance_observer=False`` (delay and paper variants) takes the disturbance
estimate out: the delay law then regulates the plain Smith prediction of the
output and the paper's law eq. 19 without ``p_hat``, so that the law is the
conventional one of the paper's comparison (docs/derivation.md, section 6).
"""

from __future__ import annotations

import math

from ._checks import ParameterError, finite, flag, in_range, nonnegative, positive
from ._law import DEFAULT_LIMITS_MPA, Law, StepInfo
from .foi import FractionalIntegral
from .model import PAPER_MODEL, SOPDTModel
from .observer import DEFAULT_BETA, DelayObserver, PaperObserver
from .periodic import DEFAULT_BETA_PERIODIC, DEFAULT_LEARN, PeriodicObserver

__all__ = ["DFISMC", "DSMC", "StepInfo", "VARIANTS", "DEFAULT_VARIANT", "TABLE3",
           "DEFAULT_LIMITS_MPA", "PAPER_LAWS", "REACH_REPETITIVE"]

#: Table 3 of the paper: DFISMC (alpha, K_I) and DSMC (lambda, K_sw).
TABLE3 = {"alpha": 0.8, "k_i": 0.01, "lam": 0.1, "k_sw": 1.5e-3}

#: Default short memory of the fractional integral [s]: N = 200 samples at 5 ms.
DEFAULT_MEMORY_S = 1.0

#: Default reaching factor of the delay-compensated variant, S_{k+1} = 0.9 S_k: the
#: value that held up in a numerical study on the Table 2 model, where S_{k+1} = 0
#: over the dead time rang (docs/derivation.md, section 4). The paper's variant uses 0.
DEFAULT_REACH = 0.9

#: Default reaching factor of the repetitive variant, S_{k+1} = 0.97 S_k: a slower
#: correction of the predicted error keeps the loop well damped on the loaded plant,
#: where the design model is furthest off (docs/derivation.md, section 5).
REACH_REPETITIVE = 0.97

#: The named laws: "delay" (docs/derivation.md, section 4), "paper" (as printed) and
#: "repetitive" (the default, section 5). The order is fmu/pamctl.h's enum.
VARIANTS = ("delay", "paper", "repetitive")
#: The variant a law is built with when none is named (docs/derivation.md, section 5).
DEFAULT_VARIANT = "repetitive"
#: Reaching factor and offset pole per variant when the constructor is given None.
_REACH = {"delay": DEFAULT_REACH, "paper": 0.0, "repetitive": REACH_REPETITIVE}
_BETA = {"delay": DEFAULT_BETA, "paper": DEFAULT_BETA, "repetitive": DEFAULT_BETA_PERIODIC}


class _SlidingMode(Law):
    """Shared machinery of DFISMC and DSMC; subclasses define the surface."""

    def __init__(self, model: SOPDTModel, *, u_min: float, u_max: float, variant: str,
                 reach: float | None, beta: float | None, predictor: str,
                 period_s: float | None, learn: float, disturbance_observer: bool) -> None:
        super().__init__(model, u_min, u_max)
        if variant not in VARIANTS:
            raise ParameterError(f"variant must be one of {VARIANTS}, got {variant!r}")
        self.variant = variant
        self.reach = in_range("reach", _REACH[variant] if reach is None else reach, 0.0, 1.0)
        if self.reach >= 1.0:
            raise ParameterError(f"reach must be < 1, got {reach!r}")
        self.period_s = None if period_s is None else positive("period_s", period_s)
        beta = _BETA[variant] if beta is None else beta
        self.disturbance_observer = flag("disturbance_observer", disturbance_observer)
        if variant == "paper":
            self.observer = PaperObserver(model, estimate=self.disturbance_observer)
        elif variant == "delay":
            self.observer = DelayObserver(model, beta=beta, predictor=predictor,
                                          estimate=self.disturbance_observer)
        elif not self.disturbance_observer:
            raise ParameterError("disturbance_observer=False needs variant 'delay' or "
                                 "'paper': the repetitive variant's memory is its "
                                 "disturbance observer")
        else:
            n = None if period_s is None else self.period_s / model.ts
            self.observer = PeriodicObserver(model, beta=beta, predictor=predictor,
                                             period_samples=n, learn=learn)
        self.preview = self.observer.horizon + 1
        self._r_prev: float | None = None
        self._r_before: float | None = None
        self._u = 0.0
        self._rho = self.reach

    # -- surface hooks --------------------------------------------------------------
    def _surface(self, e: float, e_before: float | None) -> float:
        """``S_k`` from the error now and the error one step earlier (None at start)."""
        raise NotImplementedError

    def _next_error(self, s: float) -> float:
        """Error at k+1 that makes the reaching law hold."""
        raise NotImplementedError

    def _reset_surface(self) -> None:
        raise NotImplementedError

    # -- public API -----------------------------------------------------------------
    def reset(self) -> None:
        """Return to the state before the first step."""
        self.observer.reset()
        self._reset_surface()
        self.last = None
        self._r_prev = None
        self._r_before = None
        self._u = 0.0

    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        """One control period.

        Parameters
        ----------
        y_deg : float
            Measured joint angle ``y_k`` [deg].
        ref_ahead_deg : float
            Reference ``preview`` samples ahead, ``r_{k+preview}`` [deg].

        Returns
        -------
        float
            Differential pressure ``u_k`` [MPa], within ``[u_min, u_max]``.

        Raises
        ------
        MeasurementError
            If either input is not finite; the controller's state is unchanged,
            so the caller can vent the rig and stop, or skip the sample.
        """
        y, r_next = self._inputs(y_deg, ref_ahead_deg)
        r_now = r_next if self._r_prev is None else self._r_prev
        y_now, a, b = self.observer.measure(y)
        w = self.observer.guard  # the first-cycle guard: the delay law's reaching factor
        self._rho = w * DEFAULT_REACH + (1.0 - w) * self.reach
        e = r_now - y_now
        e_before = (None if self._r_before is None
                    else self._r_before - self.observer.y_before)
        s = self._surface(e, e_before)
        e_next = self._next_error(s)
        u_raw = (r_next - e_next - a) / b
        u = self._clip(u_raw)
        self.observer.commit(u)
        self._r_before = r_now
        self._r_prev = r_next
        self._u = u
        self.last = StepInfo(e_k=e, S_k=s, p_hat_k=self.observer.p_hat, y_pred_k=y_now,
                             u_raw=u_raw, u_k=u)
        return u


class DFISMC(_SlidingMode):
    """Discrete fractional-order integral sliding mode control (eqs. 6-21).

    Surface ``S_k = e_k + K_I Xi^alpha(e)_k`` (eq. 6, the gain of eq. 7 written
    outside the integral); reaching law ``S_{k+1} = rho S_k`` (``rho = 0`` in the
    paper's variant, as in eq. 21).

    Parameters
    ----------
    model : SOPDTModel
        Design model (eq. 4).
    alpha : float
        Fractional order, in (0, 1] (Table 3: 0.8).
    k_i : float
        Integral gain ``K_I`` >= 0 (Table 3: 0.01).
    memory_s : float
        Short memory of the fractional integral [s] (N = ceil(memory_s / ts)).
    u_min, u_max : float
        Differential pressure limits [MPa].
    variant : {"repetitive", "delay", "paper"}
        Dead-time compensated with a periodic disturbance memory (default),
        dead-time compensated, or as printed.
    reach : float, optional
        ``rho`` in [0, 1); default 0.97 (repetitive), 0.9 (delay) or 0 (paper).
    beta : float, optional
        Low-pass pole of the disturbance offset: one pole, default 0.9 (delay); each
        of two poles, default 0.99 (repetitive).
    predictor : {"gain", "hold"}
        How the disturbance is carried across the dead time (delay, repetitive).
    period_s : float, optional
        Period of the reference [s] (repetitive variant): switches the disturbance
        memory on. :func:`pamsim.track` passes the scenario's.
    learn : float
        Learning gain of the memory per cycle, in [0, 1] (repetitive variant).
    disturbance_observer : bool
        False (delay and paper variants): no disturbance estimate; the delay variant
        regulates the Smith prediction ``ym_k + (y_k - ym_{k-d})``.

    Attributes
    ----------
    preview : int
        Samples ahead the reference is needed: ``d + 1``, 1 in the paper's variant.
    ts : float
        Sample time of the design model [s].
    last : StepInfo or None
        The internals of the last :meth:`step` (None before the first).

    Examples
    --------
    >>> from controllers import DFISMC, PAPER_MODEL
    >>> ctl = DFISMC(PAPER_MODEL)
    >>> ctl.preview  # reference needed d + 1 = 23 samples ahead
    23
    >>> u = ctl.step(0.0, 1.0)
    >>> -0.7 <= u <= 0.7
    True
    """

    def __init__(self, model: SOPDTModel = PAPER_MODEL, alpha: float = TABLE3["alpha"],
                 k_i: float = TABLE3["k_i"], memory_s: float = DEFAULT_MEMORY_S,
                 u_min: float = DEFAULT_LIMITS_MPA[0], u_max: float = DEFAULT_LIMITS_MPA[1],
                 variant: str = DEFAULT_VARIANT, reach: float | None = None,
                 beta: float | None = None, predictor: str = "gain",
                 period_s: float | None = None, learn: float = DEFAULT_LEARN,
                 disturbance_observer: bool = True) -> None:
        self.alpha = in_range("alpha", alpha, 0.0, 1.0, lo_open=True)
        self.k_i = nonnegative("k_i", k_i)
        self.memory_s = positive("memory_s", memory_s)
        super().__init__(model, u_min=u_min, u_max=u_max, variant=variant, reach=reach,
                         beta=beta, predictor=predictor, period_s=period_s, learn=learn,
                         disturbance_observer=disturbance_observer)
        self.foi = FractionalIntegral(self.alpha, self.ts, self.memory_s)

    def _reset_surface(self) -> None:
        self.foi.reset()

    def _surface(self, e: float, e_before: float | None) -> float:
        return e + self.k_i * self.foi.update(e)

    def _next_error(self, s: float) -> float:
        # S_{k+1} = e_{k+1} + K_I (c0 + c1 e_{k+1}) = rho S_k   (eq. 10 with eq. 8)
        c0, c1 = self.foi.next_affine()
        return (self._rho * s - self.k_i * c0) / (1.0 + self.k_i * c1)


class DSMC(_SlidingMode):
    """Conventional discrete sliding mode control with a switching term.

    Surface ``S_k = (e_k - e_{k-1}) + lam e_k``: the discrete form of
    ``de/dt + c e`` with the sample time folded into ``lam = c ts`` (Table 3's
    lambda = 0.1, i.e. c = 20 1/s at 5 ms, belongs to this surface). Reaching law
    ``S_{k+1} = rho S_k - K_sw sign(S_k)`` (Gao's discrete reaching law with the
    sign switching term, ``K_sw`` [deg] from Table 3).

    In the delay and repetitive variants both errors of the difference are taken
    with the current disturbance estimate (``observer.y_before``): the estimate is
    held over the step, as in the one-step solve, so that its update does not read
    as a velocity of the error. Without that the surface treats each update as motion
    and pushes the model output along with the estimate; on the MuJoCo plant the
    input then spent about half of the time on its limits (docs/derivation.md).

    Model, observer, dead-time handling, reaching factor and limits are those of
    :class:`DFISMC`, so a comparison isolates the surface and the switching term.
    ``DSMC(variant="delay", disturbance_observer=False)`` is the conventional DSMC of
    the paper's comparison: the same surface and switching term on the Smith
    prediction, with no disturbance estimate (docs/derivation.md, section 6).

    Parameters
    ----------
    model : SOPDTModel
        Design model (eq. 4).
    lam : float
        Surface slope ``lambda = c ts`` > -1 (Table 3: 0.1).
    k_sw : float
        Switching gain ``K_sw`` >= 0 [deg] (Table 3: 1.5e-3).
    u_min, u_max : float
        Differential pressure limits [MPa].
    variant : {"repetitive", "delay", "paper"}
        As :class:`DFISMC`.
    reach : float, optional
        ``rho`` in [0, 1); default as :class:`DFISMC`.
    beta : float, optional
        Low-pass pole(s) of the disturbance offset, as :class:`DFISMC`.
    predictor : {"gain", "hold"}
        How the disturbance is carried across the dead time (delay, repetitive).
    period_s : float, optional
        Period of the reference [s] (repetitive variant): switches the disturbance
        memory on.
    learn : float
        Learning gain of the memory per cycle, in [0, 1] (repetitive variant).
    disturbance_observer : bool
        False (delay and paper variants): no disturbance estimate.

    Attributes
    ----------
    preview, ts, last :
        As :class:`DFISMC`'s.

    Examples
    --------
    >>> from controllers import DSMC, PAPER_MODEL
    >>> DSMC(PAPER_MODEL).preview
    23
    """

    def __init__(self, model: SOPDTModel = PAPER_MODEL, lam: float = TABLE3["lam"],
                 k_sw: float = TABLE3["k_sw"], u_min: float = DEFAULT_LIMITS_MPA[0],
                 u_max: float = DEFAULT_LIMITS_MPA[1], variant: str = DEFAULT_VARIANT,
                 reach: float | None = None, beta: float | None = None,
                 predictor: str = "gain", period_s: float | None = None,
                 learn: float = DEFAULT_LEARN, disturbance_observer: bool = True) -> None:
        self.lam = finite("lam", lam)
        if self.lam <= -1.0:
            raise ParameterError(f"lam must be > -1, got {lam!r}")
        self.k_sw = nonnegative("k_sw", k_sw)
        self._e: float = 0.0
        super().__init__(model, u_min=u_min, u_max=u_max, variant=variant, reach=reach,
                         beta=beta, predictor=predictor, period_s=period_s, learn=learn,
                         disturbance_observer=disturbance_observer)

    def _reset_surface(self) -> None:
        self._e = 0.0

    def _surface(self, e: float, e_before: float | None) -> float:
        self._e = e
        if e_before is None:
            e_before = e
        return (e - e_before) + self.lam * e

    def _next_error(self, s: float) -> float:
        # S_{k+1} = (1 + lam) e_{k+1} - e_k = rho S_k - K_sw sign(S_k)
        sign = math.copysign(1.0, s) if s != 0.0 else 0.0
        return (self._rho * s - self.k_sw * sign + self._e) / (1.0 + self.lam)


#: The paper's two laws by name: the columns of its Tables 3-5 and the FMUs of ``fmu/``
#: (every built-in law, the baselines too, is in :data:`controllers.LAWS`).
PAPER_LAWS = {"dfismc": DFISMC, "dsmc": DSMC}
