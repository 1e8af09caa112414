"""``pamsim fmu system``: the three FMUs of the paper's loop, built and written as PAMLoop.

:func:`build_system` builds Reference.fmu, a controller FMU and PAMRig.fmu and writes
them as PAMLoop.ssp (:mod:`.system`) and PAMLoop.fmu (:mod:`.container`);
:func:`versions_block` names the versions they are built with (docs/fmu.md).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from .build import build_fmu
from .container import write_container
from .ref_build import build_reference_fmu
from .rig_build import build_rig_fmu, mujoco_files
from .system import check_system, write_ssp

__all__ = ["build_system", "versions_block"]


def build_system(out_dir, *, scenario_id: str = "sine-0.5hz", load_kg: float = 0.0,
                 controller: str = "dfismc", fmi_version: int = 2, platforms=None,
                 log: list | None = None) -> tuple[Path, Path]:
    """Build Reference.fmu, the controller's FMU and PAMRig.fmu and write
    ``out_dir/PAMLoop.ssp`` (bound to the paper's model: a Gauss-Seidel master's set) and
    ``out_dir/PAMLoop.fmu`` (FMPy's container, a Jacobi master: its parameters start at
    the d + 1 set). Returns both paths."""
    check_system(scenario_id, load_kg, controller)
    with tempfile.TemporaryDirectory(prefix="pamsim-system-") as tmp:
        ident = controller.upper()
        fmus = {"Reference": build_reference_fmu(tmp, fmi_version, platforms=platforms,
                                                 log=log),
                ident: build_fmu(tmp, controller, fmi_version, platforms=platforms, log=log),
                "PAMRig": build_rig_fmu(tmp, fmi_version, platforms=platforms, log=log)}
        kw = {"scenario_id": scenario_id, "load_kg": load_kg}
        ssp = write_ssp(out_dir, fmus, **kw)
        container = write_container(out_dir, fmus, exchange="jacobi", **kw)
    return ssp, container


def versions_block() -> str:
    """The versions the FMUs are built with, as the markdown table of docs/fmu.md
    (``pamsim fmu versions --write docs/fmu.md``)."""
    import fmpy  # heavy: kept off the import path of pamsim

    mj = mujoco_files()
    rows = [("FMI", "2.0 and 3.0 Co-Simulation (`--fmi 2`, `--fmi 3`)"),
            ("SSP", "1.0 (`PAMLoop.ssp`)"),
            ("MuJoCo in PAMRig.fmu", f"{mj.version}: `{mj.library.name}` of the installed mujoco "
                                     f"wheel (linux64), `mujoco.dll` of PyPI's mujoco-core "
                                     f"{mj.version} wheel for win_amd64 (win64)"),
            ("FMPy", f"{fmpy.__version__}: the FMI headers the binaries are compiled with, "
                     f"the validator, the container of `PAMLoop.fmu`")]
    return "\n".join(["| what | version |", "|------|---------|",
                      *[f"| {a} | {b} |" for a, b in rows]])
