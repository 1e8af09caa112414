"""Disturbance observers: the paper's one-step estimate (eqs. 16-17) and a dead-time one.

Both present the same small interface to the sliding mode laws:

``measure(y_k)``
    take the measurement ``y_k`` and return ``(y_now, a, b)``: the output the law
    regulates at this step (the measured angle for the paper's observer, the
    angle predicted ``d`` samples ahead for the dead-time one) and the affine map
    ``y_next = a + b * u_k`` the law inverts for the next one;
``commit(u_k)``
    record the input actually applied (after the limits);
``p_hat``
    the disturbance estimate of the last step [deg];
``y_before``
    the regulated output of the previous step re-evaluated with this step's
    estimate (what a difference of two regulated outputs must use so that a
    change of the estimate does not read as motion; the DSMC surface needs it);
``guard``
    the weight in [0, 1] of the first-cycle guard of the periodic observer
    (:class:`~controllers.periodic.PeriodicObserver`); 0 for the two observers here.

Both take ``estimate=False`` for a law without a disturbance observer: the paper's
observer then leaves ``p_hat`` out of eq. 19, and the dead-time one becomes a plain
Smith predictor (the delay-free model corrected by the raw output mismatch, no
filter, no gain estimate, no ``p_hat``).
"""

from __future__ import annotations

from ._checks import ParameterError, flag, in_range, positive
from .model import DelayFreeCopy, SOPDTModel

__all__ = ["PaperObserver", "DelayObserver", "DEFAULT_BETA"]


#: Pole of the low-pass on the disturbance offset: beta = 0.9, the value that held
#: up in a numerical study on the Table 2 model (docs/derivation.md, section 4).
DEFAULT_BETA = 0.9


class PaperObserver:
    """The one-step delayed disturbance estimate of eqs. 16-17, as printed.

    ``p_{k-1} = y_k + a1 y_{k-1} + a2 y_{k-2} - b1 u_{k-1} - b2 u_{k-2}`` (eq. 17)
    and ``p_hat_k = 2 p_{k-1} - p_{k-2}`` (eq. 16). Eq. 17 drops the dead time: it
    is exact for a plant with d = 0 and wrong otherwise (docs/derivation.md).

    Parameters
    ----------
    model : SOPDTModel
        Design model (eq. 4); its dead time is ignored, as in eq. 17.
    estimate : bool
        False: no estimate (``p_hat`` stays 0, the law without the observer).
    """

    horizon = 0
    guard = 0.0

    def __init__(self, model: SOPDTModel, estimate: bool = True) -> None:
        self.model = model
        self.estimate = flag("estimate", estimate)
        self.reset()

    def reset(self) -> None:
        self._y = [0.0, 0.0, 0.0]  # y_k, y_{k-1}, y_{k-2}
        self._u = [0.0, 0.0]  # u_{k-1}, u_{k-2}
        self._p = [0.0, 0.0]  # p_{k-1}, p_{k-2}
        self._started = False
        self.p_hat = 0.0
        self.y_before = 0.0

    def measure(self, y: float) -> tuple[float, float, float]:
        m = self.model
        if not self._started:  # the rig starts at rest at its first reading
            self._y = [y, y, y]
            self._started = True
        else:
            self._y = [y, self._y[0], self._y[1]]
        yk, yk1, yk2 = self._y
        self.y_before = yk1  # measured: no estimate in it
        p_km1 = yk + m.a1 * yk1 + m.a2 * yk2 - m.b1 * self._u[0] - m.b2 * self._u[1]
        self._p = [p_km1, self._p[0]]
        self.p_hat = 2.0 * self._p[0] - self._p[1] if self.estimate else 0.0
        # eq. 19 without p_tilde: y_{k+1} = -a1 y_k - a2 y_{k-1} + b1 u_k + b2 u_{k-1} + p_hat
        a = -m.a1 * yk - m.a2 * yk1 + m.b2 * self._u[0] + self.p_hat
        return yk, a, m.b1

    def commit(self, u: float) -> None:
        self._u = [u, self._u[0]]


class DelayObserver:
    """Disturbance estimate and output prediction across the dead time.

    A delay-free copy of the SOPDT model runs on the applied input; its output
    ``ym_k`` is what the plant should show ``d`` samples later. The disturbance is
    the output mismatch ``delta_k = y_k - ym_{k-d}``; it is predicted over the
    dead time with the structure

        delta ~ theta * ym_{k-d} + c,

    ``theta`` estimated by recursive least squares with forgetting (an input-gain
    error of the model shows as ``theta = gain - 1``), ``c`` by a first-order
    low-pass of what ``theta`` does not explain. The predicted output ``d`` samples
    ahead is ``(1 + theta) ym_k + c``. With ``predictor="hold"`` theta stays 0 and the
    estimate is held constant across the dead time (docs/derivation.md, section 4).

    The next predicted output is solved with ``b1 + b2`` as the input gain
    (``u_k ~ u_{k-1}`` inside the one-step solve) rather than ``b1`` alone, which
    would cancel the sampled plant's zero near z = -1 (docs/derivation.md).

    Parameters
    ----------
    model : SOPDTModel
    beta : float
        Pole of the low-pass on the disturbance offset, in [0, 1).
    predictor : {"gain", "hold"}
    forgetting : float
        RLS forgetting factor, in (0, 1].
    theta_bounds : (float, float)
        Limits on theta: the plant's input gain is trusted within
        ``(1 + lo, 1 + hi)`` times the model's.
    p_max : float
        Bound on the RLS covariance.
    estimate : bool
        False: no disturbance estimate. The output ``d`` samples ahead is then the
        Smith prediction ``ym_k + (y_k - ym_{k-d})`` (theta 0, the mismatch unfiltered)
        and ``p_hat`` is 0.
    """

    guard = 0.0

    def __init__(self, model: SOPDTModel, beta: float = DEFAULT_BETA, predictor: str = "gain",
                 forgetting: float = 0.999, theta_bounds: tuple[float, float] = (-0.5, 1.0),
                 p_max: float = 1.0, estimate: bool = True) -> None:
        if predictor not in ("gain", "hold"):
            raise ParameterError(f"predictor must be 'gain' or 'hold', got {predictor!r}")
        self.model = model
        self.horizon = model.d
        self.beta = in_range("beta", beta, 0.0, 1.0)
        if self.beta >= 1.0:
            raise ParameterError(f"beta must be < 1, got {beta!r}")
        self.predictor = predictor
        self.forgetting = in_range("forgetting", forgetting, 0.0, 1.0, lo_open=True)
        lo, hi = theta_bounds
        if not (-1.0 < lo <= 0.0 <= hi):
            raise ParameterError(f"theta_bounds must satisfy -1 < lo <= 0 <= hi, got "
                                 f"{theta_bounds!r}")
        self.theta_bounds = (float(lo), float(hi))
        self.p_max = positive("p_max", p_max)
        self.estimate = flag("estimate", estimate)
        self.ym = DelayFreeCopy(model)  # ym_k, ym_{k-1}, ym_{k-d} on the applied input
        self.reset()

    def reset(self) -> None:
        self.ym.reset()
        self._y0 = None  # first measurement: the model runs about it
        self.theta = 0.0
        self.offset = 0.0
        self._P = [self.p_max, 0.0, 0.0, self.p_max]  # row-major 2 x 2, as in fmu/pamctl.c
        self._c = 0.0
        self.p_hat = 0.0
        self.y_before = 0.0

    def measure(self, y: float) -> tuple[float, float, float]:
        """The one measurement step of the dead-time observers (this one and
        :class:`~controllers.periodic.PeriodicObserver`): the mismatch with the delayed
        model output, the input-gain estimate, then the variant's correction
        (:meth:`_correction`) added to the model's prediction (:meth:`_predict`)."""
        if self._y0 is None:
            self._y0 = y  # the model is linear about the starting angle
        ym_d = self.ym.delayed + self._y0
        x = ym_d - self._y0  # the delayed model output, about the start
        delta = self._mismatch(y, ym_d)
        if self.estimate and self.predictor == "gain":
            self._rls(x, delta)
        base, tails = self._correction(delta, x)
        return self._predict(base, tails)

    def _mismatch(self, y: float, ym_d: float) -> float:
        """The disturbance ``delta_k = y_k - ym_{k-d}`` [deg]."""
        return y - ym_d

    def _correction(self, delta: float, x: float) -> tuple[float, tuple[float, float, float]]:
        """What the prediction adds to ``(1 + theta)`` times the model's output: a base and
        three tails, at ``k - 1``, ``k`` and ``k + 1`` (the starting angle here; added
        last so that the sums keep their order of evaluation)."""
        if self.estimate:
            self.offset = self.beta * self.offset + (1.0 - self.beta) * (delta - self.theta * x)
        else:
            self.offset = delta  # the Smith predictor: the mismatch as measured, held
        y0 = self._y0
        return self.offset, (y0, y0, y0)

    def _predict(self, base: float, tails: tuple[float, float, float]
                 ) -> tuple[float, float, float]:
        """``(y_now, a, b)`` of :meth:`measure` from the model's output and the correction."""
        m, ym, ym1 = self.model, self.ym.now, self.ym.before
        g = 1.0 + self.theta
        y_now = g * ym + base + tails[1]
        self.y_before = g * ym1 + base + tails[0]
        self.p_hat = y_now - (ym + self._y0) if self.estimate else 0.0
        free = -m.a1 * ym - m.a2 * ym1
        return y_now, g * free + base + tails[2], g * m.b_sum

    def _rls(self, x: float, target: float) -> None:
        # two parameters (theta, c) on regressor (x, 1), forgetting lambda
        lam = self.forgetting
        p00, p01, p10, p11 = self._P
        px0 = p00 * x + p01
        px1 = p10 * x + p11
        den = lam + x * px0 + px1
        k0, k1 = px0 / den, px1 / den
        err = target - (self.theta * x + self._c)
        theta = self.theta + k0 * err
        self._c += k1 * err
        # P <- (P - k phi^T P) / lambda, kept bounded so it cannot wind up at rest
        p00 = (p00 - k0 * px0) / lam
        p01 = (p01 - k0 * px1) / lam
        p10 = (p10 - k1 * px0) / lam
        p11 = (p11 - k1 * px1) / lam
        tr = p00 + p11
        if tr > 2.0 * self.p_max:
            f = 2.0 * self.p_max / tr
            p00, p01, p10, p11 = p00 * f, p01 * f, p10 * f, p11 * f
        self._P = [p00, p01, p10, p11]
        lo, hi = self.theta_bounds
        self.theta = min(max(theta, lo), hi)

    def commit(self, u: float) -> None:
        self.ym.commit(u)
