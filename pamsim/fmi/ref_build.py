"""``Reference.fmu``: the paper's reference trajectories as an FMI 2 / FMI 3 Co-Simulation FMU.

It has no inputs; its outputs are the reference ``r`` and the reference ``preview``
samples ahead, ``r_ahead``, of a scenario of :mod:`pamsim.trajectories` (an enumeration
of the six ids, with amplitude, frequency and gait period), so that an importer can wire
the paper's closed loop (Reference -> controller -> PAMRig) without a script. The
modelDescription.xml and config.h come from ``fmu/ref_variables.py``; the knee gait's
Fourier coefficients are fitted from pamsim/data/kneeflex_schwartz2008.csv by
:func:`pamsim.trajectories.knee_fourier` at build time. Like the controllers it is a
source FMU too (libm only).
"""

from __future__ import annotations

import math
import sys
import uuid
from pathlib import Path

from ..fmu_sources import ref_variables
from ..trajectories import knee_fourier, knee_peak_deg
from .build import compile_binaries, platforms_arg
from .description import (
    FMI_LAYER,
    FMI_VERSIONS,
    c_number,
    config_preamble,
    description_xml,
    source_build_description,
    source_hash,
)
from .platforms import FMUBuildError
from .staging import staged

__all__ = ["build_reference_fmu", "reference_model_description", "reference_config_header",
           "REF_SOURCES", "REF_HEADERS"]

#: Reference.fmu's sources per FMI version, and its headers (besides config.h).
REF_SOURCES = {v: ("model_ref.c", "instance.c", f"fmi{v}.c") for v in FMI_VERSIONS}
REF_HEADERS = ("instance.h",)


def _token() -> str:
    digest = source_hash([ref_variables.MODEL_NAME, ref_variables.VARIABLES,
                          ref_variables.ENUMERATIONS, list(knee_fourier()), knee_peak_deg()],
                         ("model_ref.c", *FMI_LAYER))
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "pamsim-reference-fmu:" + digest)) + "}"


def reference_model_description(version: int, token: str | None = None) -> str:
    """modelDescription.xml of Reference.fmu."""
    desc = ("The paper's reference trajectories (pamsim): a sine or the knee gait, as r and "
            "r_ahead = r preview samples ahead, sampled at ts (any communication step)")
    return description_xml(version, ident=ref_variables.MODEL_NAME, token=token or _token(),
                           description=desc, variables=ref_variables.VARIABLES,
                           units=ref_variables.UNITS, enumerations=ref_variables.ENUMERATIONS,
                           sources=REF_SOURCES[2],
                           initial_dependencies=ref_variables.INITIAL_DEPENDENCIES)


def _array(ctype: str, name: str, values, source: str) -> str:
    return (f"static const {ctype} {name}[{len(values)}] = {{"
            + ", ".join(values) + f"}};  /* {source} */")


def reference_config_header(token: str | None = None) -> str:
    """config.h of Reference.fmu: the generic preamble, the scenarios and the knee fit."""
    table = ref_variables.SCENARIO_TABLE
    knee = knee_fourier()
    defines = {"PAMREF_PI": (math.pi, "math.pi, as Trajectory.__call__ uses it")}
    out = config_preamble(ref_variables.MODEL_NAME, token or _token(), ref_variables.VARIABLES,
                          ref_variables.ENUMERATIONS, defines)
    out += ["#ifdef PAMFMU_MODEL_IMPLEMENTATION",
            f"#define PAMREF_N_SCENARIOS {len(table)}",
            f"#define PAMREF_N_COEFFS {knee.size}",
            _array("char *const", "PAMREF_NAMES", [f'"{sid}"' for sid in table],
                   "the scenario ids, the enumeration's items"),
            _array("int", "PAMREF_IS_GAIT", [str(int(k == "gait")) for k, _, _ in table.values()],
                   "1: the knee gait, 0: a sine"),
            _array("double", "PAMREF_X", [c_number(x) for _, x, _ in table.values()],
                   "a sine's frequency [Hz], a gait's cycle time [s]"),
            _array("double", "PAMREF_AMPLITUDE", [c_number(a) for _, _, a in table.values()],
                   "a sine's amplitude, a gait's peak [deg]"),
            "/* pamsim.trajectories.knee_fourier(): the least-squares Fourier fit of",
            " * pamsim/data/kneeflex_schwartz2008.csv (Schwartz et al. 2008), [c0, a1, b1, ...]",
            " * for a unit period [deg], and the maximum of that curve (knee_peak_deg) */",
            _array("double", "PAMREF_KNEE", [c_number(float(c)) for c in knee],
                   "knee_fourier()"),
            f"static const double PAMREF_KNEE_PEAK = {c_number(knee_peak_deg())};",
            "#endif /* PAMFMU_MODEL_IMPLEMENTATION */", "", "#endif /* PAMFMU_CONFIG_H */", ""]
    return "\n".join(out)


def build_reference_fmu(out_dir, fmi_version: int = 2, *, platforms=None,
                        log: list | None = None) -> Path:
    """Generate, compile and zip Reference.fmu.

    Parameters
    ----------
    out_dir : path-like
        Folder for the FMU (created if missing).
    fmi_version : {2, 3}
    platforms : str or sequence of str, optional
        ``linux64`` and/or ``win64``; default: linux64 and, with mingw-w64, win64.
    log : list, optional
        Receives one dict per compiler run (``cmd``, ``stderr``, ``returncode``).

    Returns
    -------
    pathlib.Path
        ``out_dir/Reference.fmu``.
    """
    if fmi_version not in FMI_VERSIONS:
        raise FMUBuildError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    if sys.platform != "linux":
        raise FMUBuildError(f"the build runs on Linux (linux64 binaries), not {sys.platform}")
    targets = platforms_arg(platforms, None)
    ident, token = ref_variables.MODEL_NAME, _token()
    with staged(out_dir, f"{ident}.fmu") as stage:
        stage.copy_sources((*REF_SOURCES[fmi_version], *REF_HEADERS))
        stage.write("sources/config.h", reference_config_header(token))
        if fmi_version == 3:
            stage.write("sources/buildDescription.xml",
                        source_build_description(ident, REF_SOURCES[3]))
        stage.write("modelDescription.xml", reference_model_description(fmi_version, token))
        compile_binaries(stage.root, REF_SOURCES[fmi_version], fmi_version, ident, targets,
                         log)
    return stage.result
