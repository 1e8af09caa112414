"""``pamsim fmu build``: the DFISMC and DSMC controllers as FMI 2 / FMI 3 Co-Simulation FMUs.

The C sources live in ``fmu/`` at the top of the source tree (installed as
:mod:`pamsim.fmu_sources`); :mod:`.description` generates ``modelDescription.xml``
(FMI 2 or 3), the ``config.h`` the C code includes and ``buildDescription.xml``
(FMI 3) from the variable table. The FMI headers come from the installed fmpy
package. Binaries are compiled with the system C compiler for linux64 and with the
mingw-w64 cross compiler for win64 (:mod:`.platforms`: by default every platform that
can be built here); the exported symbols are checked against the FMI function list.
"""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
import sys
from pathlib import Path

from ..plant.plugin import find_compiler as _find_compiler
from .description import (
    HEADERS,
    SOURCES,
    build_description,
    check_args,
    config_header,
    instantiation_token,
    model_description,
    variable_table,
)
from .platforms import EXTENSIONS, FOLDERS, MINGW, FMUBuildError, choose_platforms
from .staging import staged, zip_fmu

__all__ = ["build_fmu", "FMUBuildError", "fmi_include_dir", "exported_functions",
           "find_compiler", "compile_jobs", "check_exports_elf", "check_exports_pe", "zip_fmu",
           "platform_dir", "platforms_arg", "compile_binaries", "compile_checked", "CFLAGS",
           "WIN64_FLAGS", "MINGW"]

#: Flags for every build: C99, all warnings, no fused multiply-add (the core must round
#: like the Python reference), only the FMI functions exported.
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-ffp-contract=off", "-fvisibility=hidden",
           "-shared")

#: Flags of a win64 binary: the GCC runtime linked in, so that it needs only
#: KERNEL32.dll and msvcrt.dll (and, for the rig, mujoco.dll beside it).
WIN64_FLAGS = ("-static-libgcc",)


def fmi_include_dir() -> Path:
    """The FMI 2 and 3 headers shipped with fmpy."""
    import fmpy  # heavy: kept off the import path of pamsim

    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file() or not (path / "fmi3Functions.h").is_file():
        raise FMUBuildError(f"the FMI headers are not in {path} (is fmpy installed?)")
    return path


def exported_functions(fmi_version: int) -> list[str]:
    """Names of the functions an FMU of this FMI version exports (from fmpy's header)."""
    header = fmi_include_dir() / ("fmi2Functions.h" if fmi_version == 2 else "fmi3Functions.h")
    pattern = rf"FMI{fmi_version}_Export\s+fmi{fmi_version}\w+TYPE\s+(fmi{fmi_version}\w+)\s*;"
    return sorted(set(re.findall(pattern, header.read_text())))


def find_compiler() -> str:
    """The system C compiler (:func:`pamsim.plant.plugin.find_compiler`), FMUBuildError
    when there is none."""
    return _find_compiler(FMUBuildError)


def compile_jobs(jobs, log: list | None = None) -> None:
    """Run the compiler jobs side by side; each is ``(cc, src_dir, sources, out,
    extra_flags)`` or ``(cc, src_dir, sources, out, extra_flags, libraries)`` with
    ``libraries`` placed after the sources (before ``-lm``)."""
    procs = []
    for cc, src_dir, sources, out, extra, *libs in jobs:
        cmd = [cc, *CFLAGS, *extra, f"-I{src_dir}", f"-I{fmi_include_dir()}",
               *[str(src_dir / s) for s in sources], "-o", str(out),
               *(libs[0] if libs else ()), "-lm"]
        procs.append((cc, cmd, subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                                stderr=subprocess.PIPE, text=True)))
    failures = []
    for cc, cmd, proc in procs:
        _, stderr = proc.communicate()
        if log is not None:
            log.append({"cmd": cmd, "stderr": stderr, "returncode": proc.returncode})
        if proc.returncode != 0:
            failures.append(f"{cc} failed ({proc.returncode}):\n{stderr}")
        elif stderr.strip():
            failures.append(f"{cc} warned (the build must be warning-free):\n{stderr}")
    if failures:
        raise FMUBuildError("\n".join(failures))


def check_exports_elf(path: Path, fmi_version: int) -> None:
    """The binary exports every FMI function and, by name, nothing else."""
    lib = ctypes.CDLL(str(path))
    missing = [f for f in exported_functions(fmi_version) if not hasattr(lib, f)]
    if missing:
        raise FMUBuildError(f"{path.name} does not export {', '.join(missing)}")
    if shutil.which("nm"):
        proc = subprocess.run(["nm", "-D", "--defined-only", str(path)], capture_output=True,
                              text=True, check=False)
        names = [line.split()[-1] for line in proc.stdout.splitlines() if line.strip()]
        extra = [n for n in names if n[:1] != "_" and not n.startswith(f"fmi{fmi_version}")]
        if extra:
            raise FMUBuildError(f"{path.name} exports more than the FMI functions: {extra}")


def check_exports_pe(path: Path, fmi_version: int) -> None:
    """The win64 binary exports every FMI function (mingw's objdump reads its table)."""
    objdump = "x86_64-w64-mingw32-objdump"
    if not shutil.which(objdump):
        raise FMUBuildError(f"cannot check the exports of {path.name}: {objdump} not found")
    text = subprocess.run([objdump, "-p", str(path)], capture_output=True, text=True,
                          check=True).stdout
    missing = [f for f in exported_functions(fmi_version) if not re.search(rf"\b{f}\b", text)]
    if missing:
        raise FMUBuildError(f"{path.name} does not export {', '.join(missing)}")


def platforms_arg(platforms, win64: bool | None, rig: bool = False) -> tuple[str, ...]:
    """The platforms of a build from its ``platforms`` and older ``win64`` arguments;
    the host's compiler is found first, so a missing one is named before anything is
    written."""
    if platforms is None and win64 is not None:
        platforms = ("linux64", "win64") if win64 else ("linux64",)
    targets = choose_platforms(platforms, rig=rig)
    if "linux64" in targets:
        find_compiler()
    return targets


def build_fmu(out_dir, controller: str = "dfismc", fmi_version: int = 2, *,
              platforms=None, win64: bool | None = None, log: list | None = None) -> Path:
    """Generate, compile and zip one controller FMU.

    Parameters
    ----------
    out_dir : path-like
        Folder for the FMU (created if missing).
    controller : {"dfismc", "dsmc"}
    fmi_version : {2, 3}
    platforms : str or sequence of str, optional
        ``linux64`` and/or ``win64`` (a list or ``"linux64,win64"``); default: linux64 and,
        when the mingw-w64 cross compiler is installed, win64.
    win64 : bool, optional
        Shorthand: True for both platforms, False for linux64 alone.
    log : list, optional
        Receives one dict per compiler run (``cmd``, ``stderr``, ``returncode``).

    Returns
    -------
    pathlib.Path
        ``out_dir/DFISMC.fmu`` or ``out_dir/DSMC.fmu``.

    Raises
    ------
    FMUBuildError
        If a compiler fails or warns, a binary lacks an FMI function, or a platform asked
        for cannot be built here.
    """
    controller, version = check_args(controller, fmi_version)
    if sys.platform != "linux":
        raise FMUBuildError(f"the build runs on Linux (linux64 binaries), not {sys.platform}")
    targets = platforms_arg(platforms, win64)
    table = variable_table()
    token = instantiation_token(table, controller)
    ident = table.MODEL_NAMES[controller]
    with staged(out_dir, f"{ident}.fmu") as stage:
        stage.copy_sources((*SOURCES[version], *HEADERS))
        stage.write("sources/config.h", config_header(controller, table, token))
        if version == 3:
            stage.write("sources/buildDescription.xml", build_description(controller, table))
        stage.write("modelDescription.xml", model_description(controller, version, table, token))
        stage.readme()
        compile_binaries(stage.root, SOURCES[version], version, ident, targets, log)
    return stage.result


def compile_binaries(root: Path, sources, fmi_version: int, ident: str, targets,
                     log: list | None = None) -> None:
    """Compile ``root/sources`` (a model with no library but libm) into
    ``root/binaries/<platform>/<ident>`` for each of ``targets``, side by side, and check
    each binary's exports."""
    src, jobs = root / "sources", []
    for platform in targets:
        lib = platform_dir(root, fmi_version, platform) / (ident + EXTENSIONS[platform])
        if platform == "linux64":
            jobs.append((find_compiler(), src, sources, lib, ("-fPIC",)))
        else:
            jobs.append((MINGW, src, sources, lib, WIN64_FLAGS))
    compile_checked(jobs, fmi_version, log)


def compile_checked(jobs, fmi_version: int, log: list | None = None) -> None:
    """:func:`compile_jobs`, then every binary's exports checked (ELF or PE)."""
    compile_jobs(jobs, log)
    for job in jobs:
        lib = job[3]
        (check_exports_elf if lib.suffix == ".so" else check_exports_pe)(lib, fmi_version)


def platform_dir(root: Path, fmi_version: int, platform: str = "linux64") -> Path:
    """``root/binaries/<platform folder of this FMI version>``, created."""
    path = root / "binaries" / FOLDERS[platform][fmi_version]
    path.mkdir(parents=True, exist_ok=True)
    return path

