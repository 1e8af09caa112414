"""Reference.fmu's variable table: the paper's reference trajectories as an FMU.

The one source of its modelDescription.xml and config.h (``pamsim.fmi.ref_build``).
The scenarios are those of :mod:`pamsim.trajectories` (Section 4.1: sines of 20 deg at
0.2-1 Hz, the knee gait at 4 s and 2.5 s periods scaled to a 28 deg peak); the gait's
Fourier coefficients are fitted from pamsim/data/kneeflex_schwartz2008.csv at build
time by :func:`pamsim.trajectories.knee_fourier` and written into config.h, so the C
evaluates the same series as Python.

Entries have the keys of ``fmu/variables.py`` (``name``, ``vr``, ``type``,
``causality``, ``variability``, ``start``, ``unit``, ``field``, ``description``).
"""

from __future__ import annotations

from controllers import DFISMC, PAPER_MODEL, PAPER_TS
from pamsim.trajectories import (
    GAIT_CYCLES_S,
    GAIT_PEAK_DEG,
    SCENARIOS,
    SINE_AMPLITUDE_DEG,
    SINE_FREQS_HZ,
    gait,
    sine,
)

__all__ = ["MODEL_NAME", "SCENARIO_TABLE", "ENUMERATIONS", "UNITS", "VARIABLES",
           "INITIAL_DEPENDENCIES", "DEFAULT_SCENARIO", "PREVIEW_MAX"]

#: Model identifier: file name of the FMU and of its binaries.
MODEL_NAME = "Reference"
#: The scenario a new instance starts with.
DEFAULT_SCENARIO = "sine-0.5hz"
#: Largest preview [samples] (20 s at 5 ms: far beyond any dead time).
PREVIEW_MAX = 4000

#: Scenario id -> (kind, frequency [Hz] or gait period [s], amplitude or peak [deg]),
#: in the order of pamsim.trajectories.SCENARIOS (the enumeration's values 0..5).
SCENARIO_TABLE = {
    **{sine(f).name: ("sine", f, SINE_AMPLITUDE_DEG) for f in SINE_FREQS_HZ},
    **{gait(c).name: ("gait", c, GAIT_PEAK_DEG) for c in GAIT_CYCLES_S},
}
if list(SCENARIO_TABLE) != list(SCENARIOS):
    raise RuntimeError(f"Reference.fmu's scenarios {list(SCENARIO_TABLE)} are not "
                       f"pamsim.trajectories.SCENARIOS {list(SCENARIOS)}")

ENUMERATIONS = {
    "Scenario": [(sid, i, (f"sine at {x:g} Hz, {a:g} deg" if kind == "sine"
                           else f"knee gait, {x:g} s period, {a:g} deg peak"))
                 for i, (sid, (kind, x, a)) in enumerate(SCENARIO_TABLE.items())],
}

UNITS = {
    "s": ({"s": 1}, 1.0),
    "Hz": ({"s": -1}, 1.0),
    "deg": ({"rad": 1}, 0.017453292519943295),
}


def _v(name, vr, type_, causality, variability, start, unit, description, **extra):
    return {"name": name, "vr": vr, "type": type_, "causality": causality,
            "variability": variability, "start": start, "unit": unit, "field": None,
            "description": description, **extra}


VARIABLES = [
    _v("time", 0, "real", "independent", "continuous", None, "s",
       "Simulation time: the end of the last communication step (start + n * ts, from the "
       "sample counter, at a sample instant)"),
    _v("ts", 1, "real", "parameter", "fixed", PAPER_TS, "s",
       "Sample time: r and r_ahead are taken at start + n * ts and held in between"),
    _v("scenario", 2, "Scenario", "parameter", "fixed",
       list(SCENARIO_TABLE).index(DEFAULT_SCENARIO), None,
       "The paper's trajectory (Section 4.1): a sine or the knee gait"),
    _v("amplitude", 3, "real", "parameter", "fixed", -1.0, "deg",
       f"Sine amplitude or gait peak; negative: the scenario's ({SINE_AMPLITUDE_DEG:g} deg "
       f"sine, {GAIT_PEAK_DEG:g} deg gait peak)"),
    _v("frequency", 4, "real", "parameter", "fixed", -1.0, "Hz",
       "Sine frequency, > 0; negative: the scenario's (unused by the gait)"),
    _v("gait_period", 5, "real", "parameter", "fixed", -1.0, "s",
       "Gait cycle time, > 0; negative: the scenario's (unused by the sines)"),
    _v("preview", 6, "int", "parameter", "fixed", DFISMC(PAPER_MODEL).preview, None,
       "Samples r_ahead leads r: the controllers' preview (d + 1 = 23 with the paper's "
       f"model), 0 to {PREVIEW_MAX}", min=0, max=PREVIEW_MAX),
    _v("r", 10, "real", "output", "discrete", None, "deg",
       "Reference angle r(t_k) at the last sample instant t_k"),
    _v("r_ahead", 11, "real", "output", "discrete", None, "deg",
       "Reference preview samples ahead, r(t_k + preview * ts): the controllers' r_ahead"),
]

#: The parameters each initial unknown depends on (ModelStructure/InitialUnknowns).
_SHAPE = ("scenario", "amplitude", "frequency", "gait_period")
INITIAL_DEPENDENCIES = {"r": _SHAPE, "r_ahead": (*_SHAPE, "ts", "preview")}
