"""``pamsim fmu build --plant``: the MuJoCo rig as an FMI 2 / FMI 3 Co-Simulation FMU.

PAMRig.fmu holds

- ``resources/PAMRig.mjb``: the rig's model compiled by
  :func:`pamsim.plant.build_model` from ``mjcf/rig.xml`` and the plant parameters, in
  MuJoCo's binary format. It is the Python plant's model exactly (an MJCF written
  back from the spec would round its numbers), and it is read by the same libmujoco
  that wrote it; its plugin slots are marks the FMU replaces with its process's own
  (:func:`pamsim.fmi.rig_description.save_model`);
- ``binaries/<platform>/PAMRig.so`` (the MuJoCo plugins of mjcf/plugin/pam.c, which it
  registers itself, the host side fmu/pamrig.c, the FMI layer)
  and beside it the ``libmujoco.so`` of the installed mujoco wheel, found through
  ``$ORIGIN``; for win64 (``binaries/win64`` / ``x86_64-windows``, built with the
  mingw-w64 cross compiler) ``PAMRig.dll`` and the ``mujoco.dll`` of PyPI's mujoco-core
  wheel of the same version for win_amd64 (:func:`pamsim.fmi.platforms.windows_mujoco`),
  which PAMRig.dll loads from its own folder;
- ``documentation/``: fmu/README.md, MuJoCo's licence and its third-party notices from
  the wheel, and the plant parameters the FMU was built with (``plant.toml``);
- ``sources/``: the C files with the generated ``config.h`` and ``pamrig_params.h`` (and
  ``buildDescription.xml`` for FMI 3), to compile the FMU for another platform against
  MuJoCo of the same version (its headers and library are not included).

The compiled model in resources/ is MuJoCo's binary format of this version, read alike
by the Linux and the Windows library.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

from controllers import PAPER_TS

from ..fmu_sources import rig_variables
from ..plant.params import PlantParams
from ..plant.params_file import params_to_toml
from ..plant.plugin import plugin_source_dir
from .build import (
    MINGW,
    WIN64_FLAGS,
    FMUBuildError,
    compile_checked,
    find_compiler,
    platform_dir,
    platforms_arg,
)
from .description import FMI_VERSIONS
from .platforms import windows_mujoco
from .rig_description import (
    MODEL_FILE,
    PLUGIN_FILES,
    RIG_HEADERS,
    RIG_SOURCES,
    compile_model,
    load_body,
    params_header,
    rig_build_description,
    rig_config_header,
    rig_model_description,
    rig_token,
    rig_variables_for,
    save_model,
)
from .staging import Stage, staged

__all__ = ["build_rig_fmu", "mujoco_files", "MujocoFiles"]

#: The plugins are compiled into the FMU's binary, which registers them itself.
_NO_LIB_INIT = "-DPAMSIM_PLUGIN_NO_LIB_INIT"


@dataclass(frozen=True)
class MujocoFiles:
    """What the rig's C code needs from the mujoco wheel."""

    library: Path       #: libmujoco.so.X.Y.Z
    include: Path       #: the folder holding mujoco/mujoco.h
    licences: tuple[Path, ...]  #: LICENSE and the third-party notices
    version: str


def mujoco_files() -> MujocoFiles:
    """libmujoco, its headers and its licence from the installed mujoco wheel."""
    import mujoco  # heavy: kept off the import path of pamsim

    root = Path(mujoco.__file__).resolve().parent
    libs = sorted(root.glob("libmujoco.so*"))
    include = root / "include"
    if not libs or not (include / "mujoco" / "mujoco.h").is_file():
        raise FMUBuildError(f"the mujoco wheel at {root} has no libmujoco.so or no include/ "
                            f"folder; the rig FMU needs both")
    dist = importlib.metadata.distribution("mujoco")
    licences = tuple(Path(dist.locate_file(f)) for f in dist.files or ()
                     if "licenses/" in str(f) or Path(str(f)).name.startswith("LICENSE"))
    if not licences:
        raise FMUBuildError("the mujoco wheel carries no licence file to bundle")
    return MujocoFiles(libs[-1], include, licences, mujoco.__version__)


def _documentation(stage: Stage, mj: MujocoFiles, params: PlantParams) -> None:
    stage.readme()
    for path in mj.licences:
        stage.copy(path, f"documentation/mujoco/{path.name}")
    stage.write("documentation/plant.toml", params_to_toml(
        params, header=f"The plant parameters PAMRig.fmu was built with (MuJoCo {mj.version})."))


def _binary_jobs(root: Path, src: Path, version: int, mj: MujocoFiles, targets) -> list:
    """The compiler job per platform (its MuJoCo library copied beside the binary)."""
    jobs = []
    for platform in targets:
        bin_dir = platform_dir(root, version, platform)
        ident = rig_variables.MODEL_NAME
        if platform == "linux64":
            shutil.copy2(mj.library, bin_dir / mj.library.name)
            libs = (f"-L{bin_dir}", f"-l:{mj.library.name}", "-Wl,-rpath,$ORIGIN")
            jobs.append((find_compiler(), src, RIG_SOURCES[version], bin_dir / f"{ident}.so",
                         ("-fPIC", f"-I{mj.include}", _NO_LIB_INIT), libs))
            continue
        win = windows_mujoco(mj.version)
        shutil.copy2(win.dll, bin_dir / win.dll.name)
        libs = (f"-L{win.delay_lib.parent}", "-lmujoco_delay")
        jobs.append((MINGW, src, RIG_SOURCES[version], bin_dir / f"{ident}.dll",
                     (*WIN64_FLAGS, f"-I{win.include}", _NO_LIB_INIT), libs))
    return jobs


def build_rig_fmu(out_dir, fmi_version: int = 2, params: PlantParams | None = None, *,
                  ts: float = PAPER_TS, platforms=None, log: list | None = None) -> Path:
    """Generate, compile and zip PAMRig.fmu.

    Parameters
    ----------
    out_dir : path-like
        Folder for the FMU (created if missing).
    fmi_version : {2, 3}
    params : PlantParams, optional
        The plant; its values are the FMU parameters' start values, and those of the
        fields compiled into the model are fixed (defaults: ``PlantParams()``).
    ts : float
        Control period = the FMU's sample time [s]; physics at ts / 5.
    platforms : str or sequence of str, optional
        ``linux64`` and/or ``win64``; default: linux64 and, when the mingw-w64 cross
        compiler is installed and MuJoCo for Windows can be had (cached, or fetched with
        pip), win64.
    log : list, optional
        Receives one dict per compiler run (``cmd``, ``stderr``, ``returncode``).

    Returns
    -------
    pathlib.Path
        ``out_dir/PAMRig.fmu``.
    """

    if fmi_version not in FMI_VERSIONS:
        raise FMUBuildError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    if sys.platform != "linux":
        raise FMUBuildError(f"the rig FMU builds on Linux (linux64), not {sys.platform}")
    params = params if params is not None else PlantParams()
    targets = platforms_arg(platforms, None, rig=True)
    mj = mujoco_files()
    ident = rig_variables.MODEL_NAME
    variables = rig_variables_for(params, ts)
    header = params_header(params)
    with staged(out_dir, f"{ident}.fmu") as stage:
        root, src = stage.root, stage.sources
        mjb = stage.path(f"resources/{MODEL_FILE}")
        plugins = save_model(compile_model(params, ts), mjb)
        # the token changes with the compiled model, too (mjcf/rig.xml, build_model)
        token = rig_token(variables, header + mj.version + hashlib.sha256(
            mjb.read_bytes()).hexdigest())
        stage.copy_sources((*(s for s in RIG_SOURCES[fmi_version] if s not in PLUGIN_FILES),
                            *RIG_HEADERS))
        for name in PLUGIN_FILES:
            stage.copy(plugin_source_dir() / name, f"sources/{name}")
        stage.write("sources/pamrig_params.h", header)
        stage.write("sources/config.h", rig_config_header(variables, token,
                                                          load_body(params, ts), mj.version,
                                                          plugins))
        if fmi_version == 3:
            stage.write("sources/buildDescription.xml", rig_build_description(mj.version))
        stage.write("modelDescription.xml", rig_model_description(fmi_version, variables, token))
        _documentation(stage, mj, params)
        compile_checked(_binary_jobs(root, src, fmi_version, mj, targets), fmi_version, log)
    return stage.result
