"""Calibration of the MuJoCo plant to the paper's evidence: the nine Section 2.2
experiments identified as the paper does, the rig's large-signal authority, the
joint's stiffness that P0 sets, and (when given) Table 4's DSMC column.

:func:`evaluate` runs the paper's own procedure on a plant (the nine experiments of
:func:`~pamsim.identification.paper_experiments`, sensor noise on, the default seed),
the open-loop authority of :func:`~pamsim.plant.authority` and the stiffness of
:func:`~pamsim.plant.stiffness.joint_stiffness`; :func:`check_table` turns that into
one row per target (target, wanted, plant, met). :func:`calibrate` refits the
:data:`FITTED` parameters with a deterministic scipy fit over all of it. The
closed-loop part is handed in (``closed_loop``): ``pamsim plant fit`` passes the six
calibration cells of :mod:`pamsim.studies.validate` (DSMC without load, the only
figures of Tables 4 and 5 the calibration may see); everything else of Tables 4 and 5
stays held out. ``pamsim plant fit --check`` prints the check, ``pamsim plant fit``
runs the fit.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from controllers import PAPER_MODEL

from .. import paper_data
from ..identification.runner import run_experiments
from ..plant.authority import authority as open_loop_authority
from ..plant.factory import DEFAULT_SEED, PlantFactory
from ..plant.params import PlantParams
from ..plant.stiffness import (
    STIFFNESS_P0_MPA,
    joint_stiffness,
    pressure_independent_share,
    stiffness_markdown,
    stiffness_ratio,
)
from ..trajectories import SINE_FREQS_HZ

__all__ = ["TARGETS", "Evaluation", "evaluate", "check", "check_table", "cost", "calibrate",
           "rounded", "fitted_values", "FITTED", "CAL_START", "AUTH_FREQS_HZ", "AUTH_LOADS_KG",
           "rows_markdown", "authority_markdown", "check_markdown", "evidence_markdown",
           "EVIDENCE_BLOCK", "PRESLIP_RATIOS"]

#: Authority measurement: the frequencies [Hz] and loads [kg] of Section 4.1.
AUTH_FREQS_HZ = SINE_FREQS_HZ
AUTH_LOADS_KG = (0.0, paper_data.LOAD_KG)

_T2 = paper_data.TABLE2
#: The calibration's targets, from Table 2, Figure 2 and the rig's tracking of 20 deg
#: sines up to 1 Hz (Section 4): the plant must be able to move that far.
TARGETS = {
    # multisine model (the design model)
    "ms_d": PAPER_MODEL.d,                                  # exactly
    "ms_dc": (PAPER_MODEL.dc_gain, 0.05),                   # +-5 %
    "ms_wn": (PAPER_MODEL.wn, 0.05),                        # +-5 %
    "ms_zeta": (PAPER_MODEL.zeta, 0.05),                    # +-0.05 absolute
    "ms_b1_share": (0.35, 0.65),                            # b1 / (b1 + b2)
    "ms_rmse": paper_data.FIG2["rmse_max_deg"],             # < 2.5 deg
    "ms_max": paper_data.FIG2["max_err_max_deg"],           # < 5 deg
    # over the nine experiments
    "mean_a1": (_T2["mean"]["a1"], _T2["sd"]["a1"]),        # mean within +-1 SD
    "mean_a2": (_T2["mean"]["a2"], _T2["sd"]["a2"]),
    "sd_a1": 1.5 * _T2["sd"]["a1"],                         # SD at most 1.5x Table 2's
    "sd_a2": 1.5 * _T2["sd"]["a2"],
    "mean_d": (_T2["mean"]["d"], _T2["sd"]["d"]),           # 22 +- 3
    "each_d": (_T2["mean"]["d"] - 6, _T2["mean"]["d"] + 6),  # every experiment 16..28
    "mean_bsum": (_T2["mean"]["b1"] + _T2["mean"]["b2"], 0.20),  # +-20 %
    # authority: u = 0.7 sin(2 pi f t) MPa open loop, amplitude at least
    "authority_deg": 22.0,
    # the stiffness that P0 sets (pamsim.plant.stiffness): k(0.4) / k(0.2) at least, and
    # the pressure-independent share at 0.2 MPa at most
    "stiffness_ratio": 1.6,
    "independent_share": 0.30,
}
#: Nominal pressures the calibration measures the stiffness at [MPa].
CAL_STIFFNESS_P0 = (0.0, 0.2, 0.4)
#: ``closed_loop(params, design_model) -> {scenario: RMSTE [deg]}``: the calibration
#: cells (DSMC, no load) run on a plant, handed in by the caller.
ClosedLoop = Callable[[PlantParams, object], dict[str, float]]


@dataclass(frozen=True)
class Evaluation:
    """Everything the check measures: per-experiment models, their statistics, authority."""

    rows: list[dict]                      #: one per experiment (a1 ... zeta, rmse)
    mean: dict[str, float]
    sd: dict[str, float]
    authority: dict[float, dict[float, float]]  #: load_kg -> {f_hz: amplitude_deg}
    elapsed_s: float
    stiffness: dict[float, float] = field(default_factory=dict)  #: P0 -> N m/deg
    closed_loop: dict[str, float] = field(default_factory=dict)  #: scenario -> DSMC RMSTE

    @property
    def multisine(self) -> dict:
        return next(r for r in self.rows if r["name"] == "multisine")


def _model_row(res) -> dict:
    m = res.fit.model
    row = {"name": res.name, "a1": m.a1, "a2": m.a2, "b1": m.b1, "b2": m.b2, "d": m.d,
           "dc": m.dc_gain, "rmse": res.fit.fit_rmse_deg, "max_err": res.fit.fit_max_err_deg}
    try:
        row["wn"], row["zeta"] = m.wn, m.zeta
    except (ValueError, ZeroDivisionError):
        row["wn"], row["zeta"] = math.nan, math.nan
    row["b1_share"] = m.b1 / (m.b1 + m.b2)
    return row


def evaluate(params: PlantParams | None = None, *, seed: int | None = DEFAULT_SEED,
             authority: bool = True, auth_freqs=AUTH_FREQS_HZ, auth_loads=AUTH_LOADS_KG,
             stiffness_p0=STIFFNESS_P0_MPA, closed_loop: ClosedLoop | None = None
             ) -> Evaluation:
    """Run the nine experiments (``pamsim identify --plant mujoco``), the authority, the
    stiffness at ``stiffness_p0`` and, if given, ``closed_loop(params, design_model)``."""
    start = time.perf_counter()
    params = params if params is not None else PlantParams()
    rep = run_experiments(PlantFactory("mujoco", 0.0, params, seed))
    rows = [_model_row(r) for r in rep.experiments]
    mean, sd = dict(rep.mean), dict(rep.sd)  # Table 2's statistics, as identify gives them
    mean["bsum"] = mean["b1"] + mean["b2"]
    auth = {}
    if authority:
        for load in auth_loads:
            auth[load] = open_loop_authority(load, freqs_hz=auth_freqs, params=params)
    stiff = joint_stiffness(params, stiffness_p0) if stiffness_p0 else {}
    loop = closed_loop(params, rep.chosen.fit.model) if closed_loop is not None else {}
    return Evaluation(rows, mean, sd, auth, time.perf_counter() - start, stiff, loop)


def check_table(ev: Evaluation) -> list[tuple[str, str, str, bool]]:
    """``(target, wanted, plant, met)`` rows for an :class:`Evaluation`."""
    t = TARGETS
    ms = ev.multisine
    out = []

    def rel(name, val, ref, tol, fmt="{:.4g}"):
        out.append((name, f"{ref:.4g} +- {tol:.0%}", fmt.format(val), abs(val / ref - 1) <= tol))

    def absd(name, val, ref, tol, fmt="{:.4f}"):
        out.append((name, f"{ref:.4f} +- {tol:.4f}", fmt.format(val), abs(val - ref) <= tol))

    out.append(("multisine d", f"== {t['ms_d']}", f"{ms['d']}", ms["d"] == t["ms_d"]))
    rel("multisine dc gain [deg/MPa]", ms["dc"], *t["ms_dc"])
    rel("multisine wn [rad/s]", ms["wn"], *t["ms_wn"])
    absd("multisine zeta", ms["zeta"], *t["ms_zeta"], fmt="{:.3f}")
    lo, hi = t["ms_b1_share"]
    out.append(("multisine b1/(b1+b2)", f"{lo}..{hi}", f"{ms['b1_share']:.3f}",
                lo <= ms["b1_share"] <= hi))
    out.append(("multisine fit RMSE [deg]", f"< {t['ms_rmse']}", f"{ms['rmse']:.3f}",
                ms["rmse"] < t["ms_rmse"]))
    out.append(("multisine fit max error [deg]", f"< {t['ms_max']}", f"{ms['max_err']:.3f}",
                ms["max_err"] < t["ms_max"]))
    absd("mean a1", ev.mean["a1"], *t["mean_a1"])
    absd("mean a2", ev.mean["a2"], *t["mean_a2"])
    out.append(("SD a1", f"<= {t['sd_a1']:.4f}", f"{ev.sd['a1']:.4f}", ev.sd["a1"] <= t["sd_a1"]))
    out.append(("SD a2", f"<= {t['sd_a2']:.4f}", f"{ev.sd['a2']:.4f}", ev.sd["a2"] <= t["sd_a2"]))
    d0, dd = t["mean_d"]
    out.append(("mean d", f"{d0} +- {dd}", f"{ev.mean['d']:.2f}", abs(ev.mean["d"] - d0) <= dd))
    lo, hi = t["each_d"]
    ds = [r["d"] for r in ev.rows]
    out.append(("every d", f"{lo}..{hi}", f"{min(ds)}..{max(ds)}", lo <= min(ds) and max(ds) <= hi))
    rel("mean b1+b2", ev.mean["bsum"], *t["mean_bsum"])
    for load, amps in ev.authority.items():
        for f, a in amps.items():
            out.append((f"authority {f:g} Hz, {load:g} kg [deg]", f">= {t['authority_deg']}",
                        f"{a:.2f}", a >= t["authority_deg"]))
    if ev.stiffness:
        q, share = stiffness_ratio(ev.stiffness), pressure_independent_share(ev.stiffness)
        out.append(("stiffness k(P0 0.4) / k(P0 0.2)", f">= {t['stiffness_ratio']}",
                    f"{q:.2f}", q >= t["stiffness_ratio"]))
        out.append(("pressure-independent share at P0 0.2", f"<= {t['independent_share']}",
                    f"{share:.3f}", share <= t["independent_share"]))
    return out


def check(params: PlantParams | None = None, *, seed: int | None = DEFAULT_SEED
          ) -> list[tuple[str, str, str, bool]]:
    """Table of target vs plant for ``params`` (defaults): ``(target, wanted, plant, met)``."""
    return check_table(evaluate(params, seed=seed))


def rows_markdown(ev: Evaluation) -> str:
    """Per-experiment table beside Table 2, with the mean +- SD row."""
    lines = ["| experiment | a1 | a2 | b1 | b2 | d | dc [deg/MPa] | wn [rad/s] | zeta | "
             "RMSE [deg] | max [deg] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in ev.rows:
        lines.append(f"| {r['name']} | {r['a1']:.4f} | {r['a2']:.4f} | {r['b1']:.4f} | "
                     f"{r['b2']:.4f} | {r['d']} | {r['dc']:.2f} | {r['wn']:.2f} | "
                     f"{r['zeta']:.3f} | {r['rmse']:.3f} | {r['max_err']:.3f} |")
    m, s = ev.mean, ev.sd
    lines.append(f"| **mean +- SD** | {m['a1']:.4f} +- {s['a1']:.4f} | {m['a2']:.4f} +- "
                 f"{s['a2']:.4f} | {m['b1']:.4f} +- {s['b1']:.4f} | {m['b2']:.4f} +- "
                 f"{s['b2']:.4f} | {m['d']:.2f} +- {s['d']:.2f} | | | | | |")
    t = _T2
    lines.append(f"| Table 2 | {t['mean']['a1']} +- {t['sd']['a1']} | {t['mean']['a2']} +- "
                 f"{t['sd']['a2']} | {t['mean']['b1']} +- {t['sd']['b1']} | {t['mean']['b2']} "
                 f"+- {t['sd']['b2']} | {t['mean']['d']} +- {t['sd']['d']} | "
                 f"{PAPER_MODEL.dc_gain:.2f} | {PAPER_MODEL.wn:.2f} | {PAPER_MODEL.zeta:.3f} | "
                 f"< 2.5 | < 5 |")
    return "\n".join(lines)


def authority_markdown(ev: Evaluation) -> str:
    freqs = sorted(next(iter(ev.authority.values())))
    lines = ["| load | " + " | ".join(f"{f:g} Hz" for f in freqs) + " |",
             "|---|" + "---|" * len(freqs)]
    for load, amps in ev.authority.items():
        lines.append(f"| {load:g} kg | " + " | ".join(f"{amps[f]:.2f}" for f in freqs) + " |")
    return "\n".join(lines)


#: Name of the generated block of the evidence in docs/plant.md (pamsim.docblocks).
EVIDENCE_BLOCK = "plant-evidence"


def evidence_markdown(ev: Evaluation) -> str:
    """The evidence of an evaluation: the experiments beside Table 2, the authority, the
    stiffness and the targets, as the block of docs/plant.md."""
    text = (f"Per experiment, identified as the paper does (default seed):\n\n"
            f"{rows_markdown(ev)}\n\nOpen-loop authority, u = 0.7 sin(2 pi f t) MPa, "
            f"amplitude [deg]:\n\n{authority_markdown(ev)}\n\n")
    if ev.stiffness:
        text += (f"Joint stiffness at dP = 0 (held torques of +-1 and +-2 N m, "
                 f"`pamsim.plant.stiffness`):\n\n{stiffness_markdown(ev.stiffness)}\n\n")
    if ev.closed_loop:
        text += f"{closed_loop_markdown(ev.closed_loop)}\n\n"
    return text + f"Targets:\n\n{check_markdown(check_table(ev))}\n"


def closed_loop_markdown(rmste: dict[str, float]) -> str:
    """The calibration cells: DSMC without load (delay law) beside Table 4."""
    lines = ["Closed loop, the calibration cells (DSMC, no load, `pamsim validate`):", "",
             "| scenario | plant RMSTE [deg] | Table 4 [deg] | ratio |", "|---|---|---|---|"]
    for sid, r in rmste.items():
        ref = paper_data.TABLE4[sid]["dsmc"]["rmste_deg"]
        lines.append(f"| {sid} | {r:.2f} | {ref:.2f} | {r / ref:.2f} |")
    return "\n".join(lines)


def check_markdown(rows) -> str:
    """The rows of :func:`check_table` as a Markdown table."""
    lines = ["| target | wanted | plant | |", "|---|---|---|---|"]
    lines += [f"| {n} | {w} | {g} | {'met' if ok else 'missed'} |" for n, w, g, ok in rows]
    return "\n".join(lines)


#: The fitted parameters, with the transform the optimiser works in ("log": positive,
#: "logit": a share in (0, 1)) and the size of the initial simplex step in it. The
#: transport delay is fitted apart, in whole physics steps (1 ms: MuJoCo's delay is
#: zero-order held at the physics rate), after the simplex search.
FITTED = (
    ("tondu_k_rise", "log", 0.01),           # the free contraction is steep in k: small steps
    ("tondu_k_pressure_mpa", "log", 0.03),
    ("return_stiffness_nm_per_rad", "log", 0.10),
    ("link_mass_kg", "log", 0.10),
    ("joint_damping_nms_per_rad", "log", 0.15),
    ("muscle_damping_ns_per_m_mpa", "log", 0.15),
    ("tanh_friction_nm", "log", 0.15),
    ("hysteresis_frac", "log", 0.15),
)

#: Pre-slip travels of the Maxwell-slip elements relative to the first one [-]
#: (the chosen 0.3 : 1 : 3 spread of the earlier plant, kept when the first is fitted).
PRESLIP_RATIOS = (1.0, 10.0 / 3.0, 10.0)

#: Where the calibration starts (docs/plant.md): the end of earlier runs of this fit
#: (with the muscles' tangent in length only, the first without the margin term),
#: started from a short exploratory fit of the same cost from a start derived by hand
#: (the free contractions from the multisine's dc gain and the reach, the link mass
#: from wn, the damping from zeta).
CAL_START = {
    "tondu_k_rise": 0.23784,
    "tondu_k_pressure_mpa": 1.3903,
    "return_stiffness_nm_per_rad": 2.5179,
    "link_mass_kg": 2.0121,
    "joint_damping_nms_per_rad": 1.4488,
    "muscle_damping_ns_per_m_mpa": 1430.0,
    "tanh_friction_nm": 0.30928,
    "hysteresis_frac": 0.016323,
    "transport_delay_s": 0.097,
}

#: Margins the calibration aims for inside each tolerance, so that a change of seed
#: does not tip the default plant over a bound.
AUTH_AIM_DEG = 23.5      # authority aimed at [deg] (target 22)
D_AIM = 4                # every d within 22 +- 4 aimed at (target +- 6)
SD_AIM = 0.75            # SDs aimed at below 0.75 of their bound
B1_AIM = (0.40, 0.60)    # b1 share aimed at (target 0.35-0.65)
MODEL_AIM = 0.8          # multisine dc, wn, zeta aimed within 0.8 of their tolerances
SHARE_AIM = 0.27         # pressure-independent share aimed at (target <= 0.30)
RATIO_AIM = 1.75         # k(0.4) / k(0.2) aimed at (target >= 1.6)
LOOP_AIM = 1.25          # calibration cells aimed within 0.8-1.25x Table 4 (target band
LOOP_TOL = 1.3           # 0.67-1.5x); a further 1.3x costs as much as a missed target
#: Physics step the transport delay is quantised to [s] and how far the delay
#: search goes either side of the simplex's delay [steps].
DELAY_STEP_S = 0.001
DELAY_SEARCH = 3


def _to_x(params: PlantParams) -> np.ndarray:
    out = []
    for name, kind, _ in FITTED:
        v = getattr(params, name)
        v = float(v[0] if name == "hysteresis_preslip_m" else v)
        out.append(math.log(v) if kind == "log" else math.log(v / (1.0 - v)))
    return np.array(out)


def _from_x(params: PlantParams, x) -> PlantParams:
    ch = {}
    for (name, kind, _), v in zip(FITTED, x, strict=True):
        ch[name] = math.exp(v) if kind == "log" else 1.0 / (1.0 + math.exp(-v))
    if "hysteresis_preslip_m" in ch:
        first = ch["hysteresis_preslip_m"]
        ch["hysteresis_preslip_m"] = tuple(first * r for r in PRESLIP_RATIOS)
    return dataclasses.replace(params, **ch)


def cost(ev: Evaluation) -> float:
    """Scalar miss of an :class:`Evaluation`: squared, tolerance-normalised distances
    from the targets' centres (two-sided targets) or beyond the aimed margins (bounds)."""
    t = TARGETS
    ms = ev.multisine
    c = 0.0
    c += 4.0 * (ms["d"] - t["ms_d"]) ** 2
    for key, tgt in (("dc", "ms_dc"), ("wn", "ms_wn")):
        ref, tol = t[tgt]
        v = ms[key]
        c += ((v / ref - 1.0) / tol) ** 2 if math.isfinite(v) else 100.0
    ref, tol = t["ms_zeta"]
    c += ((ms["zeta"] - ref) / tol) ** 2 if math.isfinite(ms["zeta"]) else 100.0
    c += _margin_cost(ms)
    lo, hi = B1_AIM
    c += (max(0.0, lo - ms["b1_share"], ms["b1_share"] - hi) / 0.05) ** 2
    c += max(0.0, ms["rmse"] / t["ms_rmse"] - 0.5) ** 2 + max(0.0, ms["max_err"] / t["ms_max"]
                                                              - 0.5) ** 2
    for key in ("a1", "a2"):
        ref, tol = t[f"mean_{key}"]
        c += ((ev.mean[key] - ref) / tol) ** 2
        c += (max(0.0, ev.sd[key] / t[f"sd_{key}"] - SD_AIM) / 0.1) ** 2
    ref, tol = t["mean_d"]
    c += ((ev.mean["d"] - ref) / tol) ** 2
    for r in ev.rows:
        c += max(0.0, abs(r["d"] - ref) - D_AIM) ** 2
    ref, tol = t["mean_bsum"]
    c += ((ev.mean["bsum"] / ref - 1.0) / tol) ** 2
    for amps in ev.authority.values():
        for a in amps.values():
            c += max(0.0, AUTH_AIM_DEG - a) ** 2
    c += _stiffness_cost(ev) + _closed_loop_cost(ev)
    return float(c) if math.isfinite(c) else 1e6


def _margin_cost(ms: dict) -> float:
    """A steep cost beyond MODEL_AIM of the multisine model's tolerances, so that what
    else the cost weighs (the closed loop) cannot push the model onto a bound."""
    t = TARGETS
    c = 0.0
    for key, tgt in (("dc", "ms_dc"), ("wn", "ms_wn")):
        ref, tol = t[tgt]
        if math.isfinite(ms[key]):
            c += 50.0 * max(0.0, abs(ms[key] / ref - 1.0) / tol - MODEL_AIM) ** 2
    ref, tol = t["ms_zeta"]
    if math.isfinite(ms["zeta"]):
        c += 50.0 * max(0.0, abs(ms["zeta"] - ref) / tol - MODEL_AIM) ** 2
    return c


def _stiffness_cost(ev: Evaluation) -> float:
    if not ev.stiffness:
        return 0.0
    share = pressure_independent_share(ev.stiffness)
    ratio = stiffness_ratio(ev.stiffness)
    return ((max(0.0, share - SHARE_AIM) / 0.02) ** 2
            + (max(0.0, RATIO_AIM - ratio) / 0.05) ** 2)


def _closed_loop_cost(ev: Evaluation) -> float:
    """The calibration cells' log distance from Table 4 beyond LOOP_AIM either way, a
    further factor LOOP_TOL counting 1."""
    band = math.log(LOOP_AIM)
    return sum((max(0.0, abs(math.log(r / paper_data.TABLE4[sid]["dsmc"]["rmste_deg"]))
                    - band) / math.log(LOOP_TOL)) ** 2 for sid, r in ev.closed_loop.items())


def fitted_values(p: PlantParams) -> dict:
    """The fitted fields of ``p`` (and the delay), rounded as they are written down."""
    out = {}
    for k in (*(f[0] for f in FITTED), "transport_delay_s"):
        v = getattr(p, k)
        out[k] = [round(e, 7) for e in v] if isinstance(v, tuple) else round(v, 6)
    return out


def _initial_simplex(x0: np.ndarray, scale: float) -> np.ndarray:
    """``x0`` and one vertex per :data:`FITTED` parameter, ``scale`` times its step away."""
    simplex = [x0]
    for i, (_, _, step) in enumerate(FITTED):
        x = x0.copy()
        x[i] += scale * step
        simplex.append(x)
    return np.array(simplex)


def calibrate(params: PlantParams | None = None, *, start: dict | None = CAL_START,
              maxfev: int = 300, polish_fev: int = 60, seed: int | None = DEFAULT_SEED,
              progress: Callable[[int, float, PlantParams | None], None] | None = None,
              closed_loop: ClosedLoop | None = None) -> PlantParams:
    """Fit the :data:`FITTED` parameters and the transport delay over the nine
    experiments and the authority; returns ``params`` with them replaced.

    1. Nelder-Mead on :func:`cost` over :data:`FITTED` (log/logit coordinates, the
       initial simplex fixed by the steps in :data:`FITTED`), delay held;
    2. the transport delay, in whole physics steps within +-:data:`DELAY_SEARCH` of
       its start, by exhaustive search;
    3. a shorter Nelder-Mead polish at the chosen delay.

    Deterministic: the sensor noise has the fixed ``seed`` and nothing else is random.
    ``start`` (default :data:`CAL_START`) sets the starting values (and the fixed
    hysteresis share); ``None`` starts from ``params``. ``progress(n, best_cost,
    improved)`` is called after every evaluation (``improved`` is the new best, or None).
    ``closed_loop`` (see :func:`evaluate`) adds the calibration cells to the cost.
    """
    from scipy.optimize import minimize  # heavy: kept off the import path of pamsim

    params = params if params is not None else PlantParams()
    if start:
        params = dataclasses.replace(params, **start)
    best = {"c": math.inf, "p": params}
    n = [0]

    def score(p: PlantParams) -> float:
        n[0] += 1
        try:
            c = cost(evaluate(p, seed=seed, stiffness_p0=CAL_STIFFNESS_P0,
                              closed_loop=closed_loop))
        except (ValueError, RuntimeError):  # an unusable plant: a fit or physics failure
            c = 1e6
        improved = c < best["c"]
        if improved:
            best.update(c=c, p=p)
        if progress is not None:
            progress(n[0], best["c"], p if improved else None)
        return c

    def simplex_fit(p0: PlantParams, fev: int, scale: float) -> PlantParams:
        x0 = _to_x(p0)
        minimize(lambda x: score(_from_x(p0, x)), x0, method="Nelder-Mead",
                 options={"initial_simplex": _initial_simplex(x0, scale), "maxfev": fev,
                          "xatol": 1e-3, "fatol": 1e-4, "adaptive": True})
        return best["p"]

    p = simplex_fit(params, maxfev, 1.0)
    d0 = round(p.transport_delay_s / DELAY_STEP_S)
    for dd in range(-DELAY_SEARCH, DELAY_SEARCH + 1):
        if dd:
            score(dataclasses.replace(p, transport_delay_s=(d0 + dd) * DELAY_STEP_S))
    p = best["p"]
    if polish_fev:
        p = simplex_fit(p, polish_fev, 0.3)
    return best["p"]


def rounded(p: PlantParams, digits: int = 5) -> PlantParams:
    """``p`` with the fitted values rounded to ``digits`` significant digits (the
    defaults are written this way; five, because the free contraction is steep in
    k's rise) and the delay to whole physics steps."""
    ch = {}
    def r(x: float) -> float:
        return float(f"{x:.{digits}g}")

    for name, _, _ in FITTED:
        v = getattr(p, name)
        ch[name] = tuple(r(e) for e in v) if isinstance(v, tuple) else r(v)
    ch["transport_delay_s"] = round(p.transport_delay_s / DELAY_STEP_S) * DELAY_STEP_S
    return dataclasses.replace(p, **ch)
