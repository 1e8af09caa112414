"""A standard dead-time baseline: PI on a Smith predictor, with feedforward (``pi-smith``).

This is not one of the paper's laws; it is the industrial answer to a plant with
a long dead time, here for comparison with DFISMC and DSMC on the same plant and
the same design model. Per step it

1. runs the identified SOPDT model (eq. 4) without its dead time on the applied
   input: ``ym_k`` is what the plant should show ``d`` samples later;
2. predicts the undelayed output as the model's plus the mismatch seen now
   (Smith, 1957): ``y_hat_k = ym_k + (y_k - ym_(k-d))``;
3. adds a PI on ``e_k = r_(k+d) - y_hat_k`` to a feedforward that inverts the
   model's denominator on the previewed reference and its numerator by its static
   gain ``b1 + b2`` (inverting ``b1 + b2 q^-1`` exactly would cancel the sampled
   plant's zero near z = -1 and ring):
   ``u_ff = (r_(k+d+1) + a1 r_(k+d) + a2 r_(k+d-1)) / (b1 + b2)``;
4. clips ``u_k`` to ``[u_min, u_max]`` and feeds the clipped value to the model
   and back into the integrator (back-calculation anti-windup, Astrom and
   Hagglund, *Advanced PID Control*, ISA 2006, section 3.5).

The gain rule (:func:`simc_gains`) is Skogestad's SIMC (S. Skogestad, "Simple
analytic rules for model reduction and PID controller tuning", J. Process
Control 13 (2003) 291-309) applied to the delay-free part the PI sees: the
second-order lag is taken as first order with the sum of its time constants
``tau = 2 zeta / wn`` (for complex poles this is SIMC's own choice of
``tau_I = 2 zeta tau_0``), and with the dead time removed by the predictor
``Kp = tau / (K tau_c)``, ``Ti = min(tau, 4 tau_c)``. The closed-loop time
constant ``tau_c`` defaults to the dead time ``d ts`` (SIMC's "tight but robust"
``tau_c = theta``): the predictor removes the delay from the loop only as far as
the model's delay is right, so the loop is kept no faster than that delay.
"""

from __future__ import annotations

import math

from ._checks import ParameterError, in_range, nonnegative, positive
from ._law import DEFAULT_LIMITS_MPA, Law, StepInfo
from .model import PAPER_MODEL, DelayFreeCopy, SOPDTModel

__all__ = ["PISmith", "simc_gains"]


def simc_gains(model: SOPDTModel, tau_c_s: float | None = None) -> dict[str, float]:
    """The SIMC PI gains of the Smith predictor's delay-free loop (module docstring).

    Parameters
    ----------
    model : SOPDTModel
        The identified model; it must be stable with a positive DC gain.
    tau_c_s : float, optional
        Closed-loop time constant [s]; default the dead time ``d ts`` (at least one
        sample).

    Returns
    -------
    dict
        ``{"kp": [MPa/deg], "ti_s": [s], "tau_c_s": [s], "tau_s": [s]}``.

    Examples
    --------
    >>> from controllers import PAPER_MODEL
    >>> g = simc_gains(PAPER_MODEL)
    >>> round(g["tau_s"], 3), round(g["tau_c_s"], 3), round(g["kp"], 4), round(g["ti_s"], 3)
    (0.167, 0.11, 0.0408, 0.167)
    """
    if not model.is_stable or not model.dc_gain > 0:
        raise ParameterError(
            f"the SIMC rule needs a stable model with a DC gain > 0 (got poles "
            f"{model.poles[0]:.4g}, {model.poles[1]:.4g}, DC gain {model.dc_gain:.4g}); "
            f"give kp and ti_s")
    tau_c = max(model.d, 1) * model.ts if tau_c_s is None else positive("tau_c_s", tau_c_s)
    tau = 2.0 * model.zeta / model.wn
    return {"kp": tau / (model.dc_gain * tau_c), "ti_s": min(tau, 4.0 * tau_c),
            "tau_c_s": tau_c, "tau_s": tau}


class PISmith(Law):
    """PI control on a Smith predictor of the SOPDT model, with reference feedforward.

    Parameters
    ----------
    model : SOPDTModel
        Design model (eq. 4); the predictor runs it, the feedforward inverts it.
    kp : float, optional
        Proportional gain [MPa/deg], >= 0; default from :func:`simc_gains`.
    ti_s : float, optional
        Integral time [s], > 0; default from :func:`simc_gains`.
    tau_c_s : float, optional
        Closed-loop time constant of the rule [s]; default the dead time ``d ts``.
        Used only for the gains not given.
    tt_s : float, optional
        Tracking time of the anti-windup [s], > 0; default ``ti_s``.
    feedforward : float
        Weight of the feedforward, in [0, 1] (0: PI on the predictor alone).
    u_min, u_max : float
        Differential pressure limits [MPa].

    Examples
    --------
    >>> from controllers import PISmith, PAPER_MODEL
    >>> ctl = PISmith(PAPER_MODEL)
    >>> ctl.preview  # reference needed d + 1 = 23 samples ahead
    23
    >>> u = ctl.step(0.0, 1.0)
    >>> -0.7 <= u <= 0.7
    True
    """

    def __init__(self, model: SOPDTModel = PAPER_MODEL, kp: float | None = None,
                 ti_s: float | None = None, tau_c_s: float | None = None,
                 tt_s: float | None = None, feedforward: float = 1.0,
                 u_min: float = DEFAULT_LIMITS_MPA[0],
                 u_max: float = DEFAULT_LIMITS_MPA[1]) -> None:
        super().__init__(model, u_min, u_max)
        rule = simc_gains(model, tau_c_s) if kp is None or ti_s is None else {}
        self.tau_c_s = rule.get("tau_c_s", tau_c_s)
        self.kp = nonnegative("kp", rule["kp"] if kp is None else kp)
        self.ti_s = positive("ti_s", rule["ti_s"] if ti_s is None else ti_s)
        self.tt_s = self.ti_s if tt_s is None else positive("tt_s", tt_s)
        self.feedforward = in_range("feedforward", feedforward, 0, 1)
        self.ym = DelayFreeCopy(model)  # the Smith predictor's ym_k, ym_{k-d}
        self.preview = model.d + 1
        self.reset()

    def reset(self) -> None:
        """Return to the state before the first step."""
        self.ym.reset()
        self._r: list[float] | None = None  # r_(k+d-1), r_(k+d): the previewed history
        self._i = 0.0  # integral term [MPa]
        self.last: StepInfo | None = None

    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        """One control period.

        Parameters
        ----------
        y_deg : float
            Measured joint angle ``y_k`` [deg].
        ref_ahead_deg : float
            Reference ``preview`` samples ahead, ``r_(k+d+1)`` [deg].

        Returns
        -------
        float
            Differential pressure ``u_k`` [MPa], within ``[u_min, u_max]``.

        Raises
        ------
        MeasurementError
            If either input is not finite; the state is unchanged.
        """
        y, r_next = self._inputs(y_deg, ref_ahead_deg)
        m = self.model
        r_before, r_now = self._r if self._r is not None else (r_next, r_next)
        mismatch = y - self.ym.delayed
        y_hat = self.ym.now + mismatch
        e = r_now - y_hat
        u_ff = (r_next + m.a1 * r_now + m.a2 * r_before) / m.b_sum
        u_raw = self.feedforward * u_ff + self.kp * e + self._i
        u = self._clip(u_raw)
        self._i += self.ts * (self.kp * e / self.ti_s + (u - u_raw) / self.tt_s)
        self.ym.commit(u)
        self._r = [r_now, r_next]
        self.last = StepInfo(e_k=e, S_k=math.nan, p_hat_k=mismatch, y_pred_k=y_hat,
                             u_raw=u_raw, u_k=u)
        return u
