"""The native closed loop: the C controller core and the C rig around ``mj_step``, one
call per run (fmu/pamloop.c through ctypes; no Python per control period).

:func:`build_native` compiles ``libpamloop.so`` into a cache folder,
``$PAMSIM_CACHE_DIR`` or ``$XDG_CACHE_HOME/pamsim`` (``~/.cache/pamsim``), under a key
of its sources, the generated headers, MuJoCo's version and the compiler, so a changed
source is never run by an old library. It is built on first use, when a C compiler is
there (one line says so; ``pamsim fmu build --native`` builds it ahead), and then
:func:`pamsim.track` with ``engine="auto"`` (what ``pamsim reproduce`` and ``pamsim
sweep`` use) runs the built-in laws on the MuJoCo plant through it; without a compiler
one line says why and the Python loop (:func:`pamsim.loop.run_loop`) runs them. The
Python loop stays the reference, and the two are tested equal.

The loop runs on the Python plant's own ``MjModel``/``MjData`` (the same compiled
model; libpamloop links the mujoco wheel's libmujoco, which the Python module has
loaded already) and takes the potentiometer noise the Python plant draws
(:meth:`pamsim.plant.Plant.draw_noise_v`), so a native run reproduces the Python run
with the noise on, too. After it the plant's ``data`` holds the final state; its
Python-side state (period counter, hysteresis) is not advanced.

The native loop is an optimisation, never a new failure. Inputs it cannot take (a
plant with more hysteresis elements than the C terms hold) run on the Python loop,
said once per process (:class:`NativeFallback`); the library's own digest, written
beside it when it is built, is checked before it is loaded, and a library that does
not match (cut short, damaged) is built again instead of being loaded.
"""

from __future__ import annotations

import ctypes
import fcntl
import hashlib
import math
import os
import shutil
import tempfile
import time
from ctypes import POINTER, c_char_p, c_double, c_int, c_long, c_longlong, c_size_t, c_void_p
from functools import cache
from pathlib import Path

import numpy as np

from ..errors import ConfigError, PhysicsError, notice
from ..loop import CORE_COLUMNS, RunRecord, attach_partial
from ..plant.mujoco_plant import STATE_KEYS, Plant
from ..plant.plugin import PLUGIN_SOURCES, plugin_source_dir
from ..pressure import P_MAX_MPA
from ..resources import fmu_source_dir, unsafe_to_load
from .build import CFLAGS, FMUBuildError, compile_jobs, find_compiler
from .cache import cache_dir
from .controller import controller_values
from .description import loop_config_header, variable_table
from .rig_build import mujoco_files
from .rig_description import MAX_ELEMENTS, params_header, struct_layout
from .slave import FMUError

__all__ = ["build_native", "native_library", "native_path", "cache_dir", "supports",
           "unsupported", "run_native", "open_loop", "say_fallback", "native_disabled",
           "NativeFallback", "NativeBuilt", "LIBRARY", "ENV_NATIVE", "LIBRARY_MODE"]

#: File name of the native loop.
LIBRARY = "libpamloop.so"
#: The environment variable that turns the native loop off (``0``, ``off``).
ENV_NATIVE = "PAMSIM_NATIVE"
_SOURCES = ("pamctl.c", "pismith.c", "pamrig.c", "pamloop.c")
_HEADERS = ("pamctl.h", "pismith.h", "pamrig.h", "pamloop.h")
#: The library's mode, set whatever the umask: others may read and run it, only its
#: owner write it. A library (or its folder) that others may write, or that is not this
#: user's, is never loaded.
LIBRARY_MODE = 0o755
#: The Python loop's hint for a run that became unstable, said by the native one too.
UNSTABLE_HINT = ("the simulation became unstable; if the plant parameters were changed, "
                 "check them")
#: Return codes of pamloop_run (fmu/pamrig.h, fmu/pamloop.h).
_EINPUT, _EPHYSICS = 2, 4


def _generated() -> dict[str, str]:
    return {"config.h": loop_config_header(), "pamrig_params.h": params_header()}


def native_path() -> Path:
    """Path of the library for the current sources, MuJoCo and compiler (built or not)."""
    mj = mujoco_files()
    h = hashlib.sha256()
    for name in (*_SOURCES, *_HEADERS):
        h.update((fmu_source_dir() / name).read_bytes())
    for name in PLUGIN_SOURCES:
        h.update((plugin_source_dir() / name).read_bytes())
    for text in _generated().values():
        h.update(text.encode())
    h.update(f"{mj.version}|{mj.library}|{find_compiler()}|{CFLAGS}".encode())
    return cache_dir() / "native" / h.hexdigest()[:16] / LIBRARY


class NativeFallback(UserWarning):
    """A run the native loop cannot take goes through the Python loop instead."""


class NativeBuilt(UserWarning):
    """The native loop was built into the cache on first use (said once)."""


#: The reasons already said in this process (each is said once).
_SAID: set[str] = set()


def say_fallback(reason: str) -> None:
    """Warn, once per process and reason, that runs take the Python loop because of it."""
    if reason not in _SAID:
        _SAID.add(reason)
        notice(f"{reason}; those runs take the Python loop (the same results, "
                      f"slower)", NativeFallback, stacklevel=2)


def _digest_path(target: Path) -> Path:
    return target.with_name(target.name + ".sha256")


def _file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _verified(target: Path) -> bool:
    """The library is there, and is the file its build recorded (not cut short)."""
    try:
        return _digest_path(target).read_text().strip() == _file_digest(target)
    except OSError:
        return False


def build_native(log: list | None = None) -> Path:
    """Compile libpamloop.so into the cache (nothing to do if it is there and matches its
    recorded digest). Two processes building at once build it once.

    Parameters
    ----------
    log : list, optional
        Receives one dict per compiler run (``cmd``, ``stderr``, ``returncode``).

    Returns
    -------
    pathlib.Path
        The library.
    """
    target = native_path()
    if _verified(target):
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    for folder in (target.parent.parent, target.parent):  # not writable by others
        if folder.stat().st_uid == os.getuid():
            os.chmod(folder, folder.stat().st_mode & ~0o022)
    with open(target.parent / ".build-lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not _verified(target):  # another process may have built it meanwhile
            _compile(target, log)
    native_library.cache_clear()
    return target


def _compile(target: Path, log) -> None:
    mj = mujoco_files()
    with tempfile.TemporaryDirectory(prefix="pamsim-native-") as tmp:
        src = Path(tmp)
        for name in (*_SOURCES, *_HEADERS):
            shutil.copy2(fmu_source_dir() / name, src / name)
        for name in PLUGIN_SOURCES:  # the force law for the idle state; not registered
            shutil.copy2(plugin_source_dir() / name, src / name)
        for name, text in _generated().items():
            (src / name).write_text(text)
        out = src / LIBRARY
        libs = (f"-L{mj.library.parent}", f"-l:{mj.library.name}",
                f"-Wl,-rpath,{mj.library.parent}")
        compile_jobs([(find_compiler(), src, (*_SOURCES, "pam.c"), out,
                       ("-fPIC", f"-I{mj.include}", "-DPAMSIM_PLUGIN_NO_LIB_INIT"), libs)], log)
        tmp_target = target.with_suffix(".tmp")
        try:  # then renamed: a half-written library is never seen
            shutil.copy2(out, tmp_target)
            os.chmod(tmp_target, LIBRARY_MODE)  # a fixed mode, whatever the umask
            digest = _digest_path(target).with_suffix(".tmp")
            digest.write_text(_file_digest(tmp_target) + "\n")
            os.chmod(digest, 0o644)
            os.replace(digest, _digest_path(target))
            os.replace(tmp_target, target)
        except OSError as exc:
            tmp_target.unlink(missing_ok=True)
            raise OSError(exc.errno, exc.strerror, str(tmp_target)) from None


class _Record(ctypes.Structure):
    _fields_ = [(name, POINTER(c_double)) for name in
                ("y", "u", "p_a", "p_p", "e", "s", "p_hat", "state")]


@cache
def _config_type(layout: tuple):
    plant = type("pamrig_plant_params", (ctypes.Structure,), {"_fields_": [
        (name, c_int if ctype == "int" else (c_double * MAX_ELEMENTS if count else c_double))
        for name, ctype, count in layout]})
    return type("pamrig_config", (ctypes.Structure,), {"_fields_": [
        ("plant", plant), ("p0_mpa", c_double), ("ts", c_double),
        ("sensor_noise", c_int), ("seed", ctypes.c_ulonglong)]})


def native_disabled() -> bool:
    """Whether ``$PAMSIM_NATIVE`` turns the native loop off (``0``, ``off``, ``no``)."""
    return os.environ.get(ENV_NATIVE, "").strip().lower() in ("0", "off", "no", "false")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _stopped(msg, rc: int) -> str:
    """What the native loop said when it stopped, with the Python loop's hint when the
    simulation became unstable."""
    text = msg.value.decode(errors="replace")
    return f"{text}: {UNSTABLE_HINT}" if rc == _EPHYSICS else text


@cache
def native_library():
    """The library for these sources, loaded; built into the cache on first use when a C
    compiler is there (said in one line), else None (the Python loop runs, said once
    with the reason). A library that does not match its recorded digest is built again.
    ``$PAMSIM_NATIVE=0`` keeps every run on the Python loop, building nothing."""
    if native_disabled():
        return None
    try:
        path = native_path()
    except (FMUBuildError, ConfigError, OSError) as exc:  # no compiler, a $CC not found
        say_fallback(f"the native loop cannot be built here ({_one_line(exc)})")
        return None
    if not _verified(path):
        fresh = not path.is_file()
        compiled: list = []  # empty: another process built it while this one waited
        try:
            wall0 = time.perf_counter()
            build_native(compiled)
        except (FMUBuildError, OSError, ConfigError) as exc:
            say_fallback(f"the native loop could not be built into {path} ({_one_line(exc)})")
            return None
        if not compiled:
            pass
        elif fresh:
            notice(f"built the native loop into {path} in "
                          f"{time.perf_counter() - wall0:.1f} s (once for these sources; "
                          f"the built-in laws run in C)", NativeBuilt, stacklevel=2)
        else:
            notice(f"the cached native loop {path} did not match its recorded digest "
                          f"(cut short or damaged); it was built again", NativeFallback,
                          stacklevel=2)
    unsafe = unsafe_to_load(path)
    if unsafe:
        say_fallback(f"the cached native loop {path} is not loaded: {unsafe}; remove "
                     f"{path.parent} and it is built again")
        return None
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        say_fallback(f"the cached native loop {path} cannot be loaded ({exc})")
        return None
    try:  # a library in the cache that is not one of these sources' lacks a function
        lib.pamloop_run.restype = c_int
        lib.pamloop_run.argtypes = [c_void_p, c_void_p, c_void_p, POINTER(c_double),
                                    POINTER(c_longlong), c_char_p, POINTER(c_double), c_long,
                                    c_long, c_double, c_double, c_double, c_double,
                                    POINTER(c_double), c_long, POINTER(_Record),
                                    POINTER(c_long), c_char_p, c_size_t]
        lib.pamloop_open.restype = c_int
        lib.pamloop_open.argtypes = [c_void_p, c_void_p, c_void_p, POINTER(c_double), c_long,
                                     c_double, POINTER(c_double), c_long, POINTER(c_double),
                                     POINTER(c_long), c_char_p, c_size_t]
        lib.pamloop_sizeof_config.restype = c_size_t
    except AttributeError as exc:
        symbol = _one_line(exc).rsplit(": ", 1)[-1]
        say_fallback(f"the cached native loop {path} does not export {symbol} (it is not "
                     f"the library these sources build; remove it to have it built again)")
        return None
    return lib


def supports(controller: str, ctl, plant) -> bool:
    """Whether the native loop mirrors this run: a built-in law the C core has, with a
    variant and predictor it knows, on the MuJoCo plant at the control rate, with
    parameters its C terms hold."""
    table = variable_table()
    if controller not in table.NATIVE_LAWS or not isinstance(plant, Plant):
        return False
    items = {name: {i[0] for i in values} for name, values in table.ENUMERATIONS.items()}
    return (getattr(ctl, "variant", "delay") in items["Variant"]
            and getattr(ctl, "predictor", "gain") in items["Predictor"]
            and unsupported(plant.params) is None)


def unsupported(params) -> str | None:
    """Why the native loop cannot take a plant with ``params`` (None: it can)."""
    try:
        struct_layout(params)
    except ConfigError as exc:
        return f"the native loop cannot take these plant parameters: {exc}"
    return None


def _pismith_values(ctl) -> dict:
    """PI-Smith's variables (fmu/pismith.h): its model, limits and resolved gains."""
    m = ctl.model
    return {"a1": m.a1, "a2": m.a2, "b1": m.b1, "b2": m.b2, "d": m.d, "ts": m.ts,
            "u_min": ctl.u_min, "u_max": ctl.u_max, "kp": ctl.kp, "ti": ctl.ti_s,
            "tt": ctl.tt_s, "feedforward": ctl.feedforward}


def _controller_arrays(law: str, ctl, gains: dict, n_vr: int):
    table = variable_table()
    variables = [*table.VARIABLES, *table.NATIVE_VARIABLES]
    real, ints = np.zeros(n_vr), np.zeros(n_vr, dtype=np.int64)
    for v in variables:
        if v["start"] is not None:
            (real if v["type"] == "real" else ints)[v["vr"]] = v["start"]
    kinds = {v["name"]: v for v in variables}
    if law not in table.LAWS:  # a law of the native loop only: no FMU to map onto
        for name, value in _pismith_values(ctl).items():
            (real if kinds[name]["type"] == "real" else ints)[kinds[name]["vr"]] = value
        return real, ints
    settings = dict(gains)
    # what the Python law runs, not the table's default (the period comes from the
    # reference, given to the law by track)
    for key in ("variant", "predictor", "period_s", "disturbance_observer"):
        if hasattr(ctl, key):
            settings[key] = getattr(ctl, key)
    for name, value in controller_values(law, ctl.model, settings).items():
        var = kinds[name]
        (real if var["type"] == "real" else ints)[var["vr"]] = value
    return real, ints


def _config(lib, plant: Plant):
    params = plant.params
    layout = tuple(struct_layout(params))
    cfg = _config_type(layout)()
    if ctypes.sizeof(cfg) != lib.pamloop_sizeof_config():
        raise FMUBuildError("libpamloop's pamrig_config differs from the generated layout; "
                            "rebuild it (pamsim fmu build --native)")
    for name, _, count in layout:
        value = getattr(params, name[2:] if name.startswith("n_") else name)
        if name.startswith("n_"):
            setattr(cfg.plant, name, len(value))
        elif count:
            getattr(cfg.plant, name)[:len(value)] = value
        else:
            setattr(cfg.plant, name, value)
    cfg.p0_mpa, cfg.ts = plant.p0_mpa, plant.ts
    cfg.sensor_noise, cfg.seed = int(plant.sensor_noise), 0
    return cfg


def _pointer(a: np.ndarray):
    return a.ctypes.data_as(POINTER(c_double))


def run_native(controller: str, ctl, gains: dict, plant: Plant, reference, n_steps: int, *,
               warmup_steps: int = 0, meta: dict | None = None,
               theta0_deg: float = 0.0) -> RunRecord:
    """:func:`pamsim.loop.run_loop` of ``ctl`` (the built-in law ``controller`` with
    ``gains``) on ``plant``, in C: the same record, columns and meta."""
    lib = native_library()
    if lib is None:
        raise ConfigError("the native loop is not built for these sources: run pamsim fmu "
                          "build --native")
    if not math.isclose(ctl.ts, plant.ts, rel_tol=1e-9):
        raise ConfigError(f"controller ts={ctl.ts!r} s does not match the actuator's "
                          f"ts={plant.ts!r} s")
    n_vr = lib.pamloop_n_vr()
    real, ints = _controller_arrays(controller, ctl, gains, n_vr)
    cfg = _config(lib, plant)
    preview = int(ctl.preview)
    p0, p_max = plant.p0_mpa, getattr(plant, "p_max_mpa", P_MAX_MPA)  # as SimIO, run_loop
    ref = np.ascontiguousarray(reference.samples(plant.ts, n_steps, preview), dtype=float)
    wall0 = time.perf_counter()
    y0 = plant.reset(theta0_deg)
    noise = plant.draw_noise_v(n_steps) if plant.sensor_noise else None
    cols = {name: np.zeros(n_steps) for name in ("y", "u", "p_a", "p_p", "e", "s", "p_hat")}
    state = np.zeros((n_steps, lib.pamloop_n_state()))
    rec = _Record(*[_pointer(cols[k]) for k in ("y", "u", "p_a", "p_p", "e", "s", "p_hat")],
                  _pointer(state))
    done, msg = c_long(0), ctypes.create_string_buffer(600)
    rc = lib.pamloop_run(plant.model._address, plant.data._address, ctypes.byref(cfg),
                         real.ctypes.data_as(POINTER(c_double)),
                         ints.ctypes.data_as(POINTER(c_longlong)), controller.encode(),
                         _pointer(ref), n_steps, preview, p0, p_max, float(theta0_deg), y0,
                         None if noise is None else _pointer(noise),
                         0 if noise is None else noise.size, ctypes.byref(rec),
                         ctypes.byref(done), msg, len(msg))
    wall = time.perf_counter() - wall0
    columns = {"t_s": np.arange(n_steps) * plant.ts, "ref_deg": ref[:n_steps].copy(),
               "y_deg": cols["y"], "u_mpa": cols["u"], "p_a_cmd_mpa": cols["p_a"],
               "p_p_cmd_mpa": cols["p_p"], "e_k_deg": cols["e"], "s_k_deg": cols["s"],
               "p_hat_deg": cols["p_hat"]}
    columns.update({key: state[:, i].copy() for i, key in enumerate(STATE_KEYS)
                    if key not in CORE_COLUMNS})
    info = {"ts": plant.ts, "preview": preview, "n_steps": n_steps,
            "warmup_steps": warmup_steps, "p0_mpa": p0, "p_max_mpa": p_max,
            "reference": reference.name,
            "sim_s": n_steps * plant.ts, "wall_s": wall, "engine": "native"}
    info.update(meta or {})
    if rc != 0:
        text = _stopped(msg, rc)
        kind = {_EPHYSICS: PhysicsError, _EINPUT: ConfigError}.get(rc, FMUError)
        exc = kind(f"native loop stopped after {done.value} of {n_steps} periods: {text}")
        attach_partial(exc, RunRecord(columns, info).head(done.value, f"{kind.__name__}: "
                                                                       f"{text}"))
        raise exc
    return RunRecord(columns, info)


def open_loop(plant, u, theta0_deg: float = 0.0) -> np.ndarray | None:
    """The plant's open-loop response to ``u`` [MPa] on the native rig: ``y[0] =
    plant.reset(theta0_deg)`` and ``y[k + 1] = plant.step(u[k])`` for ``k < len(u) - 1``
    [deg], as a Python loop over :meth:`~pamsim.plant.Plant.step` gives them (the noise
    is the plant's own draw); None when the native rig cannot take this plant (not the
    MuJoCo plant, parameters beyond its C terms, no library), so
    that the caller steps the plant itself. PhysicsError or ConfigError as the plant's
    step would raise them."""
    if not isinstance(plant, Plant) or unsupported(plant.params) is not None:
        return None
    lib = native_library()
    if lib is None:
        return None
    du = np.ascontiguousarray(u, dtype=float)
    n = du.size - 1
    y = np.empty(du.size)
    y[0] = plant.reset(theta0_deg)
    if n < 1:
        return y
    cfg = _config(lib, plant)
    noise = plant.draw_noise_v(n) if plant.sensor_noise else None
    done, msg = c_long(0), ctypes.create_string_buffer(600)
    after = y[1:]  # a view: the measurements after each step
    rc = lib.pamloop_open(plant.model._address, plant.data._address, ctypes.byref(cfg),
                          _pointer(du), n, float(theta0_deg),
                          None if noise is None else _pointer(noise),
                          0 if noise is None else noise.size, _pointer(after),
                          ctypes.byref(done), msg, len(msg))
    if rc != 0:
        text = _stopped(msg, rc)
        kind = {_EPHYSICS: PhysicsError, _EINPUT: ConfigError}.get(rc, FMUError)
        raise kind(f"the native rig stopped after {done.value} of {n} periods: {text}")
    return y
