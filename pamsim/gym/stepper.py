"""Many rigs advanced one control period in one call: ``pamvec.c`` through ctypes.

:func:`stepper` compiles ``pamvec.c`` into the cache folder (``$PAMSIM_CACHE_DIR`` or
``$XDG_CACHE_HOME/pamsim``) under a key of its source, MuJoCo's version and library and
the compiler, on first use (one line says so), and links it to the mujoco wheel's
libmujoco, the library the Python module has loaded: the rigs are the Python plant's
own ``MjModel``/``MjData``. Without a C compiler one line says why and a Python loop
over ``mujoco.mj_step`` does the same, slower (:class:`StepperFallback`).
"""

from __future__ import annotations

import ctypes
import fcntl
import hashlib
import os
import shutil
import tempfile
import time
from ctypes import POINTER, c_double, c_int, c_long, c_void_p
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import ConfigError, PhysicsError, notice
from ..fmi.build import FMUBuildError, compile_jobs, find_compiler
from ..fmi.cache import cache_dir
from ..fmi.rig_build import mujoco_files
from ..resources import unsafe_to_load

__all__ = ["stepper", "step_rigs", "library_path", "StepperBuilt", "StepperFallback",
           "SOURCE", "LIBRARY"]

#: The C source, beside this module.
SOURCE = "pamvec.c"
#: The library's file name in the cache.
LIBRARY = "libpamvec.so"
_KINDS = {1: "MuJoCo raised a warning (the simulation became unstable)",
          2: "the angle or the velocity became non-finite"}


class StepperBuilt(UserWarning):
    """The vectorised stepper was built into the cache on first use (said once)."""


class StepperFallback(UserWarning):
    """No C stepper here: the rigs are stepped by a Python loop (said once)."""


def _source() -> Path:
    return Path(str(resources.files("pamsim.gym") / SOURCE))


def library_path() -> Path:
    """Where the library for this source, MuJoCo and compiler is (built or not)."""
    mj = mujoco_files()
    h = hashlib.sha256(_source().read_bytes())
    h.update(f"{mj.version}|{mj.library}|{find_compiler()}".encode())
    return cache_dir() / "gym" / h.hexdigest()[:16] / LIBRARY


def _build(target: Path) -> None:
    mj = mujoco_files()
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target.parent / ".build-lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if target.is_file():  # another process built it meanwhile
            return
        with tempfile.TemporaryDirectory(prefix="pamsim-gym-") as tmp:
            src = Path(tmp)
            shutil.copy2(_source(), src / SOURCE)
            out = src / LIBRARY
            libs = (f"-L{mj.library.parent}", f"-l:{mj.library.name}",
                    f"-Wl,-rpath,{mj.library.parent}", "-pthread")
            compile_jobs([(find_compiler(), src, (SOURCE,), out,
                           ("-fPIC", "-pthread", f"-I{mj.include}"), libs)])
            tmp_target = target.with_suffix(".tmp")
            shutil.copy2(out, tmp_target)
            os.chmod(tmp_target, 0o755)  # whatever the umask: loaded only if no other may write
            os.replace(tmp_target, target)  # renamed: a half-written library is never seen


@cache
def stepper():
    """The loaded C stepper, built on first use; None (said once, with the reason) when
    it cannot be built or loaded here."""
    try:
        path = library_path()
        if not path.is_file():
            t0 = time.perf_counter()
            _build(path)
            notice(f"built the vectorised rig stepper into {path} in "
                   f"{time.perf_counter() - t0:.1f} s (once for this source)",
                   StepperBuilt, stacklevel=2)
        unsafe = unsafe_to_load(path)
        if unsafe is not None:
            raise ConfigError(f"the cached stepper is not loaded: {unsafe}")
        lib = ctypes.CDLL(str(path))
    except (FMUBuildError, ConfigError, OSError) as exc:
        notice(f"the vectorised rig stepper cannot be built here "
               f"({' '.join(str(exc).split())}); the rigs are stepped by a Python loop "
               f"(the same results, slower)", StepperFallback, stacklevel=2)
        return None
    lib.pamvec_step.restype = c_long
    lib.pamvec_step.argtypes = [c_void_p, c_void_p, c_long, POINTER(c_double), c_int, c_int,
                                POINTER(c_double), POINTER(c_int)]
    return lib


def _python_step(models, datas, ctrl: np.ndarray, nsub: int, qpos: np.ndarray):
    """What pamvec.c does, in Python: ``(index, kind)`` of the first failure or None."""
    import mujoco  # heavy: kept off the import path of pamsim

    bad = None
    for i, (m, d) in enumerate(zip(models, datas, strict=True)):
        d.qfrc_applied[0] = 0.0
        d.ctrl[:] = ctrl[i]
        mujoco.mj_step(m, d, nsub)
        qpos[i] = d.qpos[0]
        if bad is None:
            if any(d.warning.number.tolist()):
                bad = (i, 1)
            elif not (np.isfinite(d.qpos[0]) and np.isfinite(d.qvel[0])):
                bad = (i, 2)
    return bad


def step_rigs(models, datas, pointers, ctrl: np.ndarray, nsub: int, nthread: int = 1
              ) -> np.ndarray:
    """Advance every rig one control period.

    Parameters
    ----------
    models, datas : sequence of mujoco.MjModel, mujoco.MjData
        The rigs (a model may be shared).
    pointers : tuple of numpy.ndarray
        Their addresses, ``(model addresses, data addresses)`` as ``uintp`` arrays.
    ctrl : numpy.ndarray
        ``(n, 2)`` C-contiguous pressures [Pa], anterior and posterior.
    nsub : int
        Physics steps per control period.
    nthread : int
        Threads the C stepper splits the rigs over.

    Returns
    -------
    numpy.ndarray
        The joint angles after the period [rad]; PhysicsError naming the first rig
        whose step failed.
    """
    qpos = np.empty(len(datas))
    lib = stepper()
    if lib is None:
        bad = _python_step(models, datas, ctrl, nsub, qpos)
    else:
        kind = c_int(0)
        rc = lib.pamvec_step(pointers[0].ctypes.data, pointers[1].ctypes.data, len(datas),
                             ctrl.ctypes.data_as(POINTER(c_double)), nsub, nthread,
                             qpos.ctypes.data_as(POINTER(c_double)), ctypes.byref(kind))
        bad = (rc - 1, kind.value) if rc else None
    if bad is not None:
        i, kind = bad
        raise PhysicsError(f"rig {i} of {len(datas)}: {_KINDS[kind]} at t = "
                           f"{datas[i].time:.3f} s; if the plant parameters were changed, "
                           f"check them")
    return qpos
