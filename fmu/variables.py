"""The FMUs' variable table: the one source of modelDescription.xml and config.h.

``pamsim.fmi.description`` reads this file and generates, for each controller and FMI
version, the ``ModelVariables`` of modelDescription.xml and the value references,
start values and parameter/output mapping of the generated ``config.h``. Start
values are the control laws' own defaults, imported from ``controllers`` and
``pamsim.pressure``, so the FMU and the Python classes cannot drift apart.

Each entry of :data:`VARIABLES` has

``name``         FMI variable name;
``vr``           value reference (the same in both FMUs and both FMI versions);
``type``         ``real``, ``int`` (FMI 2 Integer / FMI 3 Int32), ``bool`` (FMI 2 and 3
                 Boolean) or an enumeration type name from :data:`ENUMERATIONS` (FMI 2
                 Enumeration / FMI 3 Int64);
``causality``    ``independent``, ``parameter``, ``calculatedParameter``, ``input``,
                 ``output``;
``variability``  FMI variability;
``start``        start value (parameters, inputs), or None;
``unit``         a key of :data:`UNITS`, or None;
``field``        member of ``pamctl_params`` (parameters) or ``pamctl_out`` (outputs)
                 in fmu/pamctl.h, or None;
``laws``         the controllers that have the variable;
``description``  text shown by importing tools.
"""

from __future__ import annotations

import inspect

from controllers import DEFAULT_LIMITS_MPA, DEFAULT_VARIANT, PAPER_MODEL, TABLE3, VARIANTS
from controllers.observer import DEFAULT_BETA, DelayObserver
from controllers.periodic import CELL_SAMPLES, DEFAULT_BETA_PERIODIC, DEFAULT_LEAK
from controllers.smc import DEFAULT_MEMORY_S, DEFAULT_REACH, DFISMC, REACH_REPETITIVE
from pamsim.pressure import P0_MPA, P_MAX_MPA

__all__ = ["VARIABLES", "ENUMERATIONS", "UNITS", "CONSTANTS", "LAWS", "MODEL_NAMES",
           "INITIAL_DEPENDENCIES", "NATIVE_LAWS", "NATIVE_VARIABLES"]

#: Controllers with an FMU, and the ``PAMCTL_LAW_*`` constant of fmu/pamctl.h.
LAWS = {"dfismc": "PAMCTL_LAW_DFISMC", "dsmc": "PAMCTL_LAW_DSMC"}
#: Model identifier (file name of the FMU and its binaries) per controller.
MODEL_NAMES = {"dfismc": "DFISMC", "dsmc": "DSMC"}

_BOTH = ("dfismc", "dsmc")
_OBS = inspect.signature(DelayObserver).parameters
_DFISMC = inspect.signature(DFISMC).parameters

#: Enumeration types: name -> [(item name, value, description)], values as in
#: fmu/pamctl.h (the variants in the order of controllers.smc.VARIANTS).
ENUMERATIONS = {
    "Variant": [
        (VARIANTS[0], 0, "dead-time compensated law (DelayObserver, reference d + 1 ahead)"),
        (VARIANTS[1], 1, "the law as printed (eqs. 16-21, reference 1 sample ahead)"),
        (VARIANTS[2], 2, "the delay law with a slow offset filter and a memory of the "
                         "disturbance over the reference's period (PeriodicObserver)"),
    ],
    "Predictor": [
        ("gain", 0, "disturbance carried across the dead time with an RLS gain estimate"),
        ("hold", 1, "disturbance estimate held constant across the dead time"),
    ],
}

#: Units: name -> (SI base unit exponents, factor) for UnitDefinitions.
UNITS = {
    "s": ({"s": 1}, 1.0),
    "deg": ({"rad": 1}, 0.017453292519943295),
    "MPa": ({"kg": 1, "m": -1, "s": -2}, 1.0e6),
    "deg/MPa": ({"rad": 1, "kg": -1, "m": 1, "s": 2}, 0.017453292519943295e-6),
}

#: Fixed values compiled into config.h (no FMU variable): name -> (value, source).
CONSTANTS = {
    "PAMFMU_P_MAX_MPA": (P_MAX_MPA, "pamsim.pressure.P_MAX_MPA, eq. 3 ceiling"),
    "PAMFMU_FORGETTING": (_OBS["forgetting"].default, "DelayObserver forgetting default"),
    "PAMFMU_THETA_LO": (_OBS["theta_bounds"].default[0], "DelayObserver theta_bounds default"),
    "PAMFMU_THETA_HI": (_OBS["theta_bounds"].default[1], "DelayObserver theta_bounds default"),
    "PAMFMU_P_MAX_RLS": (_OBS["p_max"].default, "DelayObserver p_max default"),
    "PAMFMU_DEFAULT_REACH": (DEFAULT_REACH, "controllers.smc.DEFAULT_REACH"),
    "PAMFMU_DEFAULT_REACH_REPETITIVE": (REACH_REPETITIVE, "controllers.smc.REACH_REPETITIVE"),
    "PAMFMU_DEFAULT_BETA": (DEFAULT_BETA, "controllers.observer.DEFAULT_BETA"),
    "PAMFMU_DEFAULT_BETA_REPETITIVE": (DEFAULT_BETA_PERIODIC,
                                       "controllers.periodic.DEFAULT_BETA_PERIODIC"),
    "PAMFMU_LEAK": (DEFAULT_LEAK, "controllers.periodic.DEFAULT_LEAK"),
    "PAMFMU_CELL_SAMPLES": (CELL_SAMPLES, "controllers.periodic.CELL_SAMPLES"),
}


def _v(name, vr, type_, causality, variability, start, unit, field, laws, description):
    return {"name": name, "vr": vr, "type": type_, "causality": causality,
            "variability": variability, "start": start, "unit": unit, "field": field,
            "laws": laws, "description": description}


VARIABLES = [
    _v("time", 0, "real", "independent", "continuous", None, "s", None, _BOTH,
       "Simulation time: the end of the last communication step (start + n * ts, from "
       "the sample counter, at a sample instant)"),
    # SOPDT design model, eq. 4 (PAPER_MODEL: Table 2 means, Ts of Section 4.1)
    _v("a1", 1, "real", "parameter", "fixed", PAPER_MODEL.a1, None, "a1", _BOTH,
       "SOPDT model denominator coefficient a1 (eq. 4)"),
    _v("a2", 2, "real", "parameter", "fixed", PAPER_MODEL.a2, None, "a2", _BOTH,
       "SOPDT model denominator coefficient a2 (eq. 4)"),
    _v("b1", 3, "real", "parameter", "fixed", PAPER_MODEL.b1, "deg/MPa", "b1", _BOTH,
       "SOPDT model numerator coefficient b1 (eq. 4); b1 + b2 must not be 0"),
    _v("b2", 4, "real", "parameter", "fixed", PAPER_MODEL.b2, "deg/MPa", "b2", _BOTH,
       "SOPDT model numerator coefficient b2 (eq. 4)"),
    _v("d", 5, "int", "parameter", "fixed", PAPER_MODEL.d, None, "d", _BOTH,
       "Dead time of the model [samples], >= 0"),
    _v("ts", 6, "real", "parameter", "fixed", PAPER_MODEL.ts, "s", "ts", _BOTH,
       "Sample time: the law runs at every instant start + n * ts a communication step "
       "reaches (any step size; ts itself is the natural one)"),
    # DFISMC surface (Table 3)
    _v("alpha", 10, "real", "parameter", "fixed", TABLE3["alpha"], None, "alpha", ("dfismc",),
       "Fractional order of the integral in the sliding surface, in (0, 1]"),
    _v("K_I", 11, "real", "parameter", "fixed", TABLE3["k_i"], None, "k_i", ("dfismc",),
       "Gain of the fractional integral in the sliding surface, >= 0"),
    _v("memory", 12, "real", "parameter", "fixed", DEFAULT_MEMORY_S, "s", "memory_s",
       ("dfismc",), "Short memory of the fractional integral, >= ts (N = ceil(memory / ts))"),
    # DSMC surface (Table 3)
    _v("lambda", 13, "real", "parameter", "fixed", TABLE3["lam"], None, "lam", ("dsmc",),
       "Surface slope: S = (e_k - e_(k-1)) + lambda e_k, > -1"),
    _v("K_sw", 14, "real", "parameter", "fixed", TABLE3["k_sw"], "deg", "k_sw", ("dsmc",),
       "Switching gain of the reaching law, >= 0"),
    # shared
    _v("u_min", 20, "real", "parameter", "fixed", DEFAULT_LIMITS_MPA[0], "MPa", "u_min", _BOTH,
       "Lower limit of the differential pressure"),
    _v("u_max", 21, "real", "parameter", "fixed", DEFAULT_LIMITS_MPA[1], "MPa", "u_max", _BOTH,
       "Upper limit of the differential pressure (> u_min)"),
    _v("P0", 22, "real", "parameter", "fixed", P0_MPA, "MPa", "p0_mpa", _BOTH,
       "Nominal pressure of both muscles (eq. 3), in [0, 0.9]"),
    _v("variant", 23, "Variant", "parameter", "fixed", VARIANTS.index(DEFAULT_VARIANT), None,
       "variant", _BOTH, "Law variant: repetitive (dead-time compensated with a periodic "
       "disturbance memory), delay (dead-time compensated) or paper (as printed)"),
    _v("reach", 24, "real", "parameter", "fixed", -1.0, None, "reach", _BOTH,
       "Reaching factor rho of S_(k+1) = rho S_k, in [0, 1); negative: the variant's "
       f"default ({REACH_REPETITIVE} repetitive, {DEFAULT_REACH} delay, 0 paper)"),
    _v("beta", 25, "real", "parameter", "fixed", -1.0, None, "beta", _BOTH,
       "Low-pass pole of the disturbance offset, in [0, 1); negative: the variant's default "
       f"(each of two poles {DEFAULT_BETA_PERIODIC} repetitive, one pole {DEFAULT_BETA} "
       "delay; unused by paper)"),
    _v("predictor", 26, "Predictor", "parameter", "fixed", 0, None, "predictor", _BOTH,
       "How the disturbance is carried across the dead time (delay, repetitive)"),
    _v("period", 27, "real", "parameter", "fixed", 0.0, "s", "period_s", _BOTH,
       "Period of the reference (repetitive variant): switches the disturbance memory on; "
       "0: no memory. Between 3 and 20000 samples of ts"),
    _v("learn", 28, "real", "parameter", "fixed", _DFISMC["learn"].default, None, "learn",
       _BOTH, "Learning gain of the disturbance memory per cycle (repetitive variant), "
       "in [0, 1]"),
    _v("disturbance_observer", 29, "bool", "parameter", "fixed",
       _DFISMC["disturbance_observer"].default, None, "disturbance_observer", _BOTH,
       "The disturbance estimate on (default) or off (delay and paper variants): off, the "
       "delay variant regulates the Smith prediction of the output, the paper's eq. 19 "
       "drops p_hat"),
    _v("preview", 30, "int", "calculatedParameter", "fixed", None, None, None, _BOTH,
       "Samples the input r_ahead must lead the measurement: d + 1 (repetitive, delay), "
       "1 (paper)"),
    # inputs
    _v("y", 40, "real", "input", "continuous", 0.0, "deg", None, _BOTH,
       "Measured joint angle y_k at the communication point"),
    _v("r_ahead", 41, "real", "input", "continuous", 0.0, "deg", None, _BOTH,
       "Reference preview samples ahead: r(t + preview * ts)"),
    # outputs (values of the step just taken, held until the next doStep)
    _v("dP", 50, "real", "output", "discrete", None, "MPa", "u", _BOTH,
       "Differential pressure u_k, within [u_min, u_max]"),
    _v("P_A", 51, "real", "output", "discrete", None, "MPa", "p_a", _BOTH,
       "Anterior muscle pressure P0 - dP, clipped to [0, 0.9] (eq. 3)"),
    _v("P_P", 52, "real", "output", "discrete", None, "MPa", "p_p", _BOTH,
       "Posterior muscle pressure P0 + dP, clipped to [0, 0.9] (eq. 3)"),
    _v("S", 53, "real", "output", "discrete", None, "deg", "s", _BOTH,
       "Sliding surface S_k"),
    _v("p_hat", 54, "real", "output", "discrete", None, "deg", "p_hat", _BOTH,
       "Disturbance estimate"),
    _v("e", 55, "real", "output", "discrete", None, "deg", "e", _BOTH,
       "Error the surface is built on (reference minus regulated output)"),
    _v("y_pred", 56, "real", "output", "discrete", None, "deg", "y_pred", _BOTH,
       "Regulated output: measured (paper) or predicted d samples ahead (repetitive, "
       "delay)"),
    _v("u_raw", 57, "real", "output", "discrete", None, "MPa", "u_raw", _BOTH,
       "Differential pressure before the limits"),
]

#: The parameters each initial unknown depends on (ModelStructure/InitialUnknowns): before
#: the first step the outputs are u = 0 split by eq. 3 around P0 (pamctl_initial_out),
#: and preview is d + 1 or 1 by the variant. An output not named here starts at 0 whatever
#: the parameters. No initial unknown depends on an input.
INITIAL_DEPENDENCIES = {"P_A": ("P0",), "P_P": ("P0",), "preview": ("d", "variant")}

#: Laws of the native closed loop (fmu/pamloop.c): the FMUs' laws and the PI-Smith
#: baseline (fmu/pismith.c), which has no FMU.
NATIVE_LAWS = {**LAWS, "pi-smith": "PAMCTL_LAW_PISMITH"}
#: Parameters only the native loop's PI-Smith has (no FMU variable, no pamctl_params
#: field: pamloop.c reads them by value reference); the gains arrive resolved by
#: controllers.PISmith (its SIMC rule), the design model and limits as above.
NATIVE_VARIABLES = [
    _v("kp", 60, "real", "parameter", "fixed", 0.0, None, None, ("pi-smith",),
       "PI-Smith: proportional gain [MPa/deg]"),
    _v("ti", 61, "real", "parameter", "fixed", 1.0, "s", None, ("pi-smith",),
       "PI-Smith: integral time"),
    _v("tt", 62, "real", "parameter", "fixed", 1.0, "s", None, ("pi-smith",),
       "PI-Smith: tracking time of the anti-windup"),
    _v("feedforward", 63, "real", "parameter", "fixed", 1.0, None, None, ("pi-smith",),
       "PI-Smith: weight of the reference feedforward, in [0, 1]"),
]
