"""SOPDT identification of eq. 4 (n = m = 2) from input/output records (Section 2.2).

The estimator has three stages:

1. for every dead time ``d`` in ``[d_min, d_max]``, an ARX (equation-error) linear
   least-squares fit of ``a1, a2, b1, b2``, followed by a few Steiglitz-McBride
   passes (the same linear problem on data prefiltered by the last ``1/A``), which
   remove most of the bias that measurement noise gives plain ARX;
2. the ``d`` whose linear-stage model gives the smallest *simulation* (output) error
   is kept; if that model reproduces the record to rounding, the fit ends here;
3. ``a1, a2, b1, b2`` are refined on the simulation error with
   :func:`scipy.optimize.least_squares`. Because under noise the linear stage ranks
   dead times only roughly and the output-error surface has local minima, this is
   done (loosely) on a coarse grid of dead times plus the linear stage's best two,
   and then ``d`` moves one sample at a time from the best of them, refined fully,
   while the error falls.

In stage 3, b1 and b2 are held to the sign of the gain (``same_sign_b=True``): the
sampled zero ``-b2/b1`` then lies on the negative real axis, as for a zero-order-held
second-order lag behind a delay. Without this, noisy multisine records were fitted
best by models whose zero nearly cancels a pole, with dead times and natural
frequencies far from the true ones, for a fit better by less than 0.1 % (that is,
by fitting the noise).

Offsets: eq. 4 has no constant term, so the record must start with the actuator at
rest, and eq. 4 describes the angle relative to its rest value. ``u`` is used as given
(the differential pressure of eq. 3, zero at rest, as in Step 1 of Section 2.2). The
rest angle is a fifth unknown: the mean of ``y`` before ``u`` first changes is
subtracted as a first guess, and the remaining constant is fitted with the model (it
enters linearly, so the output error's mean is removed in stages 2 and 3).
``SOPDTFit.y_offset_deg`` reports it and ``SOPDTFit.y_sim`` includes it. Before
``k = 0`` the input is taken as 0 and the angle as its rest value, the convention of
:meth:`controllers.SOPDTModel.simulate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from controllers import ParameterError, SOPDTModel

from ..errors import ConfigError, DataError

__all__ = ["SOPDTFit", "fit_sopdt", "SM_ITERATIONS"]

#: Extra samples required beyond the longest lag ``d_max + 2``: two per parameter.
_SAMPLES_PER_PARAM = 2
_N_PARAMS = 4

#: Steiglitz-McBride passes after the ARX fit of each dead time (0 = plain ARX).
SM_ITERATIONS = 5

#: Dead-time search: grid step [samples], how many of the linear stage's best dead
#: times are added to the grid, and the loose refinement applied to all of them.
_GRID_STEP = 5
_N_STARTS = 2
_ROUGH_TOL = 1e-4
_ROUGH_NFEV = 15

#: A linear-stage fit whose rms output error is below this fraction of the output's
#: range reproduces the record to rounding; the output-error search is skipped.
_EXACT_REL = 1e-10

#: Cap on simulated output [deg] while the optimiser visits unstable models.
_SIM_CLIP_DEG = 1e6


# -- the fit ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SOPDTFit:
    """An identified eq. 4 model with its output-error figures (as in Figure 2).

    Attributes
    ----------
    model : SOPDTModel
        The identified coefficients and dead time.
    fit_rmse_deg : float
        RMS of measured minus simulated angle over the record [deg].
    fit_max_err_deg : float
        Largest absolute difference of the two [deg].
    y_sim : numpy.ndarray
        The model's output driven by the recorded ``u``, offset included [deg].
    y_offset_deg : float
        Rest angle subtracted before fitting [deg].
    """

    model: SOPDTModel
    fit_rmse_deg: float
    fit_max_err_deg: float
    y_sim: np.ndarray = field(repr=False)
    y_offset_deg: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """``a1, a2, b1, b2, d, fit_rmse_deg, fit_max_err_deg`` as plain numbers."""
        m = self.model
        return {"a1": m.a1, "a2": m.a2, "b1": m.b1, "b2": m.b2, "d": m.d,
                "fit_rmse_deg": self.fit_rmse_deg, "fit_max_err_deg": self.fit_max_err_deg}


def _check_data(u, y, ts: float, d_min: int, d_max: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        ts_f = float(ts)
    except (TypeError, ValueError):
        raise DataError(f"ts must be a sample time in seconds, got {ts!r}") from None
    if not (math.isfinite(ts_f) and ts_f > 0):
        raise DataError(f"ts must be a positive, finite sample time [s], got {ts!r}")
    for name, v in (("d_min", d_min), ("d_max", d_max)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ConfigError(f"{name} must be a whole number of samples, got {v!r}")
    if not 0 <= d_min <= d_max:
        raise ConfigError(f"need 0 <= d_min <= d_max, got d_min={d_min!r}, d_max={d_max!r}")
    arrays = []
    for name, v in (("u", u), ("y", y)):
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError) as exc:
            raise DataError(f"{name} must be a sequence of numbers: {exc}") from None
        if a.ndim != 1:
            raise DataError(f"{name} must be one-dimensional, got shape {a.shape}")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise DataError(f"{name} has {bad.size} non-finite value(s) (NaN or inf), the "
                            f"first at sample {bad[0]}")
        arrays.append(a)
    u_a, y_a = arrays
    if u_a.size != y_a.size:
        raise DataError(f"u and y must have the same length, got {u_a.size} and {y_a.size}")
    need = d_max + 2 + _SAMPLES_PER_PARAM * _N_PARAMS
    if u_a.size < need:
        raise DataError(f"too few samples: got {u_a.size}, need at least {need} for "
                        f"d_max = {d_max} ({d_max} + 2 lags + {_SAMPLES_PER_PARAM} per "
                        f"parameter)")
    if np.ptp(u_a) == 0.0:
        raise DataError(f"u is constant ({u_a[0]!r} MPa): the input must change during the "
                        f"record (record some samples at rest before a step)")
    if np.ptp(y_a) == 0.0:
        raise DataError(f"y is constant ({y_a[0]!r} deg): the angle never moved")
    return u_a, y_a


def _rest_offset(u: np.ndarray, y: np.ndarray) -> float:
    """Mean angle over the samples before ``u`` first changes (at least ``y[0]``)."""
    changed = np.flatnonzero(u != u[0])
    n_rest = int(changed[0]) if changed.size else 1
    return float(np.mean(y[:max(n_rest, 1)]))


def _ls(u: np.ndarray, y: np.ndarray, d: int) -> np.ndarray | None:
    """Equation-error least squares of eq. 4 for one dead time; None if degenerate.

    Solved by the normal equations in the basis ``y[k], y[k] - y[k-1], u[k-d],
    u[k-d-1] - u[k-d]`` (parameters ``a1 + a2, a2, b1 + b2, b2``), whose columns are far
    less collinear than the lagged samples themselves.
    """
    n = y.size
    ypad = np.concatenate([[y[0]], y])  # ypad[k + 1] = y[k], y[-1] = y[0]
    upad = np.concatenate([np.zeros(d + 1), u])  # upad[k + d + 1] = u[k]
    y_k, y_k1 = ypad[1:n], ypad[:n - 1]
    u_d, u_d1 = upad[1:n], upad[:n - 1]
    phi = np.column_stack([-y_k, y_k - y_k1, u_d, u_d1 - u_d])
    try:
        p = np.linalg.solve(phi.T @ phi, phi.T @ y[1:])
    except np.linalg.LinAlgError:
        return None
    theta = np.array([p[0] - p[1], p[1], p[2] - p[3], p[3]])
    if not np.all(np.isfinite(theta)) or theta[2] + theta[3] == 0.0:
        return None
    return theta


def _arx(u: np.ndarray, y: np.ndarray, d: int, iterations: int
         ) -> tuple[np.ndarray, float] | None:
    """ARX least squares, then Steiglitz-McBride passes on data prefiltered by 1/A.

    Plain ARX is biased when the angle is noisy (the regressors carry the noise);
    each pass filters ``u`` and ``y`` by the last denominator and solves the same
    linear problem again, which moves the estimate towards the output-error one.
    Returns the stable iterate with the smallest simulation error and that error,
    or None if no iterate is stable.
    """
    from scipy.signal import lfilter  # heavy: kept off the import path of pamsim

    one = np.array([1.0])
    best: tuple[np.ndarray, float] | None = None
    theta = _ls(u, y, d)
    for i in range(iterations + 1):
        if theta is None or not SOPDTModel.stable(theta[0], theta[1]):
            break
        cost = _sim_cost(theta, d, u, y)
        if best is None or cost < best[1]:
            best = (theta, cost)
        if i == iterations:
            break
        a = np.array([1.0, theta[0], theta[1]])
        theta = _ls(lfilter(one, a, u), lfilter(one, a, y), d)
    return best


def _simulate(theta: np.ndarray, d: int, u: np.ndarray) -> np.ndarray:
    """Eq. 4 from rest: ``(b1 + b2 z^-1) / A(z)`` on ``u``, then ``d + 1`` samples of delay
    (cheaper than a numerator of ``d + 3`` taps)."""
    from scipy.signal import lfilter  # heavy: kept off the import path of pamsim

    with np.errstate(over="ignore", invalid="ignore"):
        v = lfilter(theta[2:4], np.array([1.0, theta[0], theta[1]]), u)
    y = np.zeros(u.size)
    y[d + 1:] = v[:u.size - d - 1]
    if not np.all(np.isfinite(y)) or np.max(np.abs(y)) > _SIM_CLIP_DEG:
        y = np.clip(np.nan_to_num(y, nan=_SIM_CLIP_DEG), -_SIM_CLIP_DEG, _SIM_CLIP_DEG)
    return y


def _centre(r: np.ndarray) -> np.ndarray:
    """Remove the mean: the best constant rest offset, eliminated (variable projection)."""
    return r - np.mean(r, axis=0)


def _sim_cost(theta: np.ndarray, d: int, u: np.ndarray, y: np.ndarray) -> float:
    if not SOPDTModel.stable(theta[0], theta[1]):
        return math.inf
    r = _centre(y - _simulate(theta, d, u))
    return float(np.dot(r, r))


def _same_sign_bounds(theta0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounds holding b1 and b2 to the sign of the gain ``b1 + b2``; a start with
    opposite signs keeps its gain, split evenly (``theta0`` is changed in place)."""
    if theta0[2] * theta0[3] < 0:
        theta0[2] = theta0[3] = 0.5 * (theta0[2] + theta0[3])
    inf = np.inf
    if theta0[2] + theta0[3] >= 0:
        return np.array([-inf, -inf, 0.0, 0.0]), np.full(4, inf)
    return np.full(4, -inf), np.array([inf, inf, 0.0, 0.0])


def _refine(theta0: np.ndarray, d: int, u: np.ndarray, y: np.ndarray,
            same_sign_b: bool = True, tol: float = 1e-14, max_nfev: int = 400
            ) -> tuple[np.ndarray, float]:
    """Output-error least squares from ``theta0``; returns (theta, sum of squares).

    The rest offset is the fifth unknown; it enters linearly and is eliminated by
    centring the residual and the Jacobian. With ``same_sign_b``, b1 and b2 are bounded
    to the sign of the gain ``b1 + b2`` (trust-region reflective): the sampled zero
    ``-b2/b1`` then lies on the negative real axis, as for a zero-order-held
    second-order lag behind a delay. Without the bound, noisy records of the multisine
    were fitted by models whose zero nearly cancels a pole (b2 close to -b1).
    """
    from scipy.optimize import least_squares  # heavy: kept off the import path
    from scipy.signal import lfilter  # heavy: kept off the import path of pamsim

    one = np.array([1.0])
    theta0 = np.array(theta0, dtype=float)
    cache: dict[bytes, np.ndarray] = {}

    def sim(theta: np.ndarray) -> np.ndarray:
        key = theta.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = _simulate(theta, d, u)
        return cache[key]

    def residual(theta: np.ndarray) -> np.ndarray:
        return _centre(sim(theta) - y)

    def jacobian(theta: np.ndarray) -> np.ndarray:
        a = np.array([1.0, theta[0], theta[1]])
        with np.errstate(over="ignore", invalid="ignore"):
            gy = lfilter(one, a, sim(theta))  # y_sim / A(z)
            gu = lfilter(one, a, u)  # u / A(z)
        jac = np.zeros((u.size, 4))
        jac[1:, 0] = -gy[:-1]  # d y_sim / d a1 = -z^-1 y_sim / A
        jac[2:, 1] = -gy[:-2]  # d y_sim / d a2 = -z^-2 y_sim / A
        jac[d + 1:, 2] = gu[:u.size - d - 1]  # d y_sim / d b1 = z^-(d+1) u / A
        jac[d + 2:, 3] = gu[:u.size - d - 2]  # d y_sim / d b2 = z^-(d+2) u / A
        if not np.all(np.isfinite(jac)):
            jac = np.nan_to_num(jac, nan=0.0, posinf=0.0, neginf=0.0)
        return _centre(jac)

    if same_sign_b:
        bounds = _same_sign_bounds(theta0)
        res = least_squares(residual, theta0, jac=jacobian, method="trf", bounds=bounds,
                            x_scale="jac", ftol=tol, xtol=tol, gtol=tol, max_nfev=max_nfev)
    else:
        res = least_squares(residual, theta0, jac=jacobian, method="lm", x_scale="jac",
                            ftol=tol, xtol=tol, gtol=tol, max_nfev=max_nfev)
    theta = res.x
    cost = _sim_cost(theta, d, u, y)
    start = _sim_cost(theta0, d, u, y)
    if not cost <= start:  # never leave the fit worse than its start (or unstable)
        return theta0, start
    return theta, cost


def _search(u: np.ndarray, y: np.ndarray, linear: dict[int, tuple[np.ndarray, float]],
            d_min: int, d_max: int, same_sign_b: bool, _refine=_refine
            ) -> tuple[np.ndarray, float, int]:
    """Output-error search over the dead time, from the linear stage's estimates.

    Under noise the linear stage ranks dead times only roughly, and the output-error
    surface has local minima (notably models whose zero nearly cancels a pole). So a
    coarse grid of dead times (every ``_GRID_STEP`` samples) and the linear stage's
    best few are refined loosely; from the best of those, ``d`` moves one sample at a
    time, refined fully and warm-started from its neighbour, while the error falls.
    """
    ranked = sorted(linear, key=lambda d: linear[d][1])
    starts = set(range(d_min, d_max + 1, _GRID_STEP)) | {d_max} | set(ranked[:_N_STARTS])
    rough = {d: _refine(linear[d][0], d, u, y, same_sign_b, _ROUGH_TOL, _ROUGH_NFEV)
             for d in sorted(starts) if d in linear}
    d0 = min(rough, key=lambda d: rough[d][1])
    done = {d0: _refine(rough[d0][0], d0, u, y, same_sign_b)}
    for direction in (-1, 1):
        d = d0
        while d_min <= d + direction <= d_max:
            prev = done[d][0]
            d += direction
            if d not in done:
                tries = [_refine(prev, d, u, y, same_sign_b)]
                if d in rough:
                    tries.append(_refine(rough[d][0], d, u, y, same_sign_b))
                done[d] = min(tries, key=lambda tc: tc[1])
            if done[d][1] >= done[d - direction][1]:
                break
    d_best = min(done, key=lambda d: done[d][1])
    return done[d_best][0], done[d_best][1], d_best


def _ticking(fn, tick):
    """``fn`` that calls ``tick()`` first (progress of a long fit)."""
    def call(*args, **kwargs):
        tick()
        return fn(*args, **kwargs)
    return call


def fit_sopdt(u, y, ts: float, *, d_min: int = 0, d_max: int = 60, refine: bool = True,
              same_sign_b: bool = True, sm_iterations: int = SM_ITERATIONS,
              progress=None) -> SOPDTFit:
    """Identify eq. 4 (n = m = 2) with its dead time from one record.

    Parameters
    ----------
    u : array_like, shape (n,)
        Differential pressure ``u[k]`` [MPa], zero at rest.
    y : array_like, shape (n,)
        Measured joint angle ``y[k]`` [deg], the actuator at rest at ``k = 0``.
    ts : float
        Sample time [s].
    d_min, d_max : int
        Range of dead times searched [samples].
    refine : bool
        Refine on the simulation error (stage 3); ``False`` keeps the linear estimate.
    same_sign_b : bool
        Hold b1 and b2 to the sign of the gain in stage 3 (the sampled zero on the
        negative real axis); ``False`` leaves them free.
    sm_iterations : int
        Steiglitz-McBride passes after each ARX fit (0 for plain ARX).
    progress : callable, optional
        Called after each dead time's linear fit and each refinement (a long record
        takes minutes: about 150 us a sample).

    Returns
    -------
    SOPDTFit

    Raises
    ------
    DataError
        NaN or inf in the data, lengths that differ, fewer than ``d_max + 10`` samples,
        a constant ``u`` or ``y``, or no usable model for any dead time.

    Examples
    --------
    >>> from controllers import PAPER_MODEL
    >>> from pamsim.identification.signals import multisine_input
    >>> u = multisine_input(PAPER_MODEL.ts, 10.0)
    >>> fit = fit_sopdt(u, PAPER_MODEL.simulate(u), PAPER_MODEL.ts)
    >>> fit.model.d, round(fit.model.a1, 4), round(fit.fit_rmse_deg, 6)
    (22, -1.9139, 0.0)
    """
    u, y = _check_data(u, y, ts, d_min, d_max)
    offset = _rest_offset(u, y)
    y0 = y - offset
    tick = progress or (lambda: None)
    finite = _linear_stage(u, y0, d_min, d_max, sm_iterations, tick)
    d_best = min(finite, key=lambda d: finite[d][1])
    theta, cost = finite[d_best]
    exact = cost <= (_EXACT_REL * np.ptp(y0)) ** 2 * y0.size
    if refine and not exact:
        theta, cost, d_best = _search(u, y0, finite, d_min, d_max, same_sign_b,
                                      _ticking(_refine, tick))
    return _fit(theta, d_best, ts, u, y, offset)


def _linear_stage(u: np.ndarray, y0: np.ndarray, d_min: int, d_max: int,
                  sm_iterations: int, tick) -> dict[int, tuple[np.ndarray, float]]:
    """The ARX (and Steiglitz-McBride) estimate and its cost for every dead time that
    gives a stable model (``tick()`` after each); DataError if none does."""
    finite: dict[int, tuple[np.ndarray, float]] = {}
    for d in range(d_min, d_max + 1):
        found = _arx(u, y0, d, sm_iterations)
        tick()
        if found is not None and math.isfinite(found[1]):
            finite[d] = found
    if not finite:
        raise DataError(f"no stable ARX model for any dead time in [{d_min}, {d_max}] "
                        f"samples: the record does not look like eq. 4")
    return finite


def _fit(theta: np.ndarray, d: int, ts: float, u: np.ndarray, y: np.ndarray,
         offset: float) -> SOPDTFit:
    """The fit of ``theta`` with dead time ``d``: its model, its simulation with the best
    rest offset and its output-error figures."""
    try:
        model = SOPDTModel(a1=float(theta[0]), a2=float(theta[1]), b1=float(theta[2]),
                           b2=float(theta[3]), d=d, ts=float(ts))
    except ParameterError as exc:
        raise DataError(f"the identified model is not usable: {exc}") from None
    y_free = _simulate(theta, d, u)
    offset += float(np.mean(y - offset - y_free))
    y_sim = y_free + offset
    err = y - y_sim
    return SOPDTFit(model=model, fit_rmse_deg=float(np.sqrt(np.mean(err * err))),
                    fit_max_err_deg=float(np.max(np.abs(err))), y_sim=y_sim,
                    y_offset_deg=offset)
