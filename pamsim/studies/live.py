"""The rig live in MuJoCo's own interactive viewer (``pamsim view --mujoco``).

The viewer (``mujoco.viewer.launch_passive``) shows ``mjcf/scene.xml``, the rig on a
floor, compiled with the plant's parameters and load through
:func:`pamsim.plant.build_model` into a :class:`pamsim.plant.Plant`, with the camera of
the scene (its ``<statistic>`` and ``<visual><global>``). pamsim steps it itself, paced
by the wall clock so that simulated time runs in real time, and hands the viewer each
new state at about 60 frames a second:

- without a scenario the pressures are the viewer's own: its Control panel has a slider
  per muscle (the actuators' ``ctrl``, 0-0.9 MPa in Pa), read once per control period;
- with one, the closed loop of ``pamsim track`` runs live: the same controller
  (:func:`pamsim.studies.track.track_controller`) reads the potentiometer (the plant's
  sensor model) once per 5 ms period and writes the pressures, MuJoCo stepping at 1 ms.

It ends when the window is closed, at the scenario's end, or on Ctrl-C; the window is
closed and its thread ended before :func:`view_live` returns or raises.
"""

from __future__ import annotations

import contextlib
import os
import queue
import re
import threading
import time
import warnings
from dataclasses import dataclass, replace
from typing import Any

from ..errors import ConfigError
from ..loop import RunRecord, SimIO, partial_record, run_loop
from ..plant.capacity import check_load
from ..plant.factory import DEFAULT_SEED
from ..plant.mjcf_model import scene_xml
from ..plant.mujoco_plant import Plant
from ..protocols import as_controller
from ..trajectories import scenario
from ..units import MPA
from .track import TrackSpec, track_controller, track_document

__all__ = ["view_live", "check_live", "LiveResult", "FRAME_S", "OPEN_TIMEOUT_S", "MAX_LAG_S"]

#: How often the viewer is handed the state [s] (about 60 frames a second).
FRAME_S = 1.0 / 60.0
#: How long the window may take to open [s].
OPEN_TIMEOUT_S = 60.0
#: How far simulated time may fall behind the wall clock before the lag is given up
#: (the clock restarts from there instead of rushing to catch up) [s].
MAX_LAG_S = 0.25


@dataclass(frozen=True, eq=False)
class LiveResult:
    """What :func:`view_live` returns.

    Parameters
    ----------
    sim_s : float
        Simulated time run [s].
    wall_s : float
        Wall time the run took, from the window's opening [s].
    closed : bool
        The window was closed before the scenario's end (always, without one).
    document : dict, optional
        The ``pamsim track --json`` document of a scenario run to its end.
    record : RunRecord, optional
        The periods of a scenario that ran (all of them, or those before the window
        was closed).
    """

    sim_s: float
    wall_s: float
    closed: bool
    document: dict[str, Any] | None = None
    record: RunRecord | None = None


class _WindowClosed(Exception):
    """The viewer's window was closed: the run ends there."""


class _Pacer:
    """Keeps the plant's periods on the wall clock and the viewer in step with the data."""

    def __init__(self, handle, ts: float) -> None:
        self.handle, self.ts = handle, ts
        self.t0 = self.last_frame = time.perf_counter()
        self.k = 0

    def __call__(self) -> bool:
        """After a period: the viewer updated when a frame is due, then a wait until the
        wall clock reaches the period's end; False once the window is closed."""
        self.k += 1
        now = time.perf_counter()
        if now - self.last_frame >= FRAME_S:
            if not self.handle.is_running():
                return False
            self.handle.sync()
            self.last_frame = now
        ahead = self.t0 + self.k * self.ts - time.perf_counter()
        if ahead > 0:
            time.sleep(ahead)
        elif ahead < -MAX_LAG_S:  # too slow to keep up: go on from here
            self.t0 -= ahead
        return True

    @property
    def wall_s(self) -> float:
        return time.perf_counter() - self.t0


def _glfw_message(message) -> str:
    """GLFW's error text without its code and bytes quoting (``(65544) b'X11: ...'``)."""
    text = " ".join(str(message).split())
    found = re.fullmatch(r"\(\d+\) b(['\"])(.*)\1", text)
    return found.group(2) if found else text


def _check_window() -> None:
    """ConfigError unless GLFW opens a window here (MuJoCo's viewer would end the process
    with its own error instead of raising)."""
    import glfw  # heavy: kept off the import path of pamsim (a dependency of mujoco)

    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        window = None
        if glfw.init():
            glfw.window_hint(glfw.VISIBLE, glfw.FALSE)
            window = glfw.create_window(64, 64, "pamsim", None, None)
    if not window:
        why = "; ".join(_glfw_message(w.message) for w in said) or "GLFW gave no reason"
        raise ConfigError(f"MuJoCo's viewer cannot open a window here (DISPLAY="
                          f"{os.environ.get('DISPLAY', '')!r}): {why}")
    glfw.destroy_window(window)
    glfw.default_window_hints()


@contextlib.contextmanager
def _viewer(model, data, timeout_s: float = OPEN_TIMEOUT_S):
    """MuJoCo's passive viewer on ``model``/``data``, framed by the model's own camera;
    closed, and its thread ended, on the way out."""
    import mujoco  # heavy: kept off the import path of pamsim
    import mujoco.viewer  # heavy: kept off the import path of pamsim

    _check_window()
    before = set(threading.enumerate())
    box: queue.Queue = queue.Queue(1)
    threading.Thread(target=lambda: box.put(mujoco.viewer.launch_passive(model, data)),
                     name="pamsim-viewer-open", daemon=True).start()
    handle = None
    try:
        handle = box.get(timeout=timeout_s)
        with handle.lock():
            mujoco.mjv_defaultFreeCamera(model, handle.cam)
        yield handle
    except queue.Empty:
        raise ConfigError(f"MuJoCo's viewer did not open within {timeout_s:g} s") from None
    finally:
        if handle is None:  # stopped while it opened: the window is closed all the same
            with contextlib.suppress(queue.Empty):
                handle = box.get(timeout=timeout_s)
        if handle is not None:
            handle.close()
        for thread in set(threading.enumerate()) - before:
            thread.join(5.0)


def _sliders(plant: Plant, handle) -> LiveResult:
    """The pressures of the viewer's sliders, once per control period, until the window
    closes."""
    pace = _Pacer(handle, plant.ts)
    ctrl = plant.data.ctrl
    while True:
        plant.step_pressures(float(ctrl[0]) / MPA, float(ctrl[1]) / MPA)
        if not pace():
            return LiveResult(plant.time_s, pace.wall_s, True)


def _closed_loop(spec: TrackSpec, ctl, plant: Plant, handle) -> LiveResult:
    """``spec``'s loop as :func:`pamsim.studies.track.track` runs it, in real time."""
    traj = scenario(spec.scenario)
    pace = _Pacer(handle, plant.ts)

    def on_step(k, row) -> None:
        if not pace():
            raise _WindowClosed

    period = traj.steps(plant.ts, 1)
    n, warm = (spec.cycles + spec.warmup_cycles) * period, spec.warmup_cycles * period
    meta = {"scenario": spec.scenario, "controller": spec.controller,
            "load_kg": spec.load_kg, "gains": spec.gains_name}
    try:
        rec = run_loop(ctl, SimIO(plant), traj, n, warmup_steps=warm, on_step=on_step,
                       meta=meta)
    except _WindowClosed as exc:
        part = partial_record(exc)
        return LiveResult(len(part) * plant.ts, pace.wall_s, True, record=part)
    wall = pace.wall_s
    return LiveResult(len(rec) * plant.ts, wall, False, track_document(spec, rec, wall), rec)


def check_live(spec: TrackSpec | None = None, load_kg: float = 0.0,
               params=None) -> TrackSpec | None:
    """ConfigError naming what :func:`view_live` cannot run; the spec it runs (on the
    MuJoCo plant, through the Python loop), or None."""
    if spec is None:
        check_load(load_kg, params)
        return None
    spec = replace(spec, plant="mujoco", engine="python")
    spec.check()
    return spec


def view_live(spec: TrackSpec | None = None, *, load_kg: float = 0.0, params=None,
              seed: int | None = DEFAULT_SEED, on_open=None) -> LiveResult:
    """Open MuJoCo's viewer on the rig and run it live until the window is closed.

    Parameters
    ----------
    spec : TrackSpec, optional
        A closed-loop run (scenario, controller, load, gains, plant parameters...) as
        ``pamsim track`` takes it, run live on the MuJoCo plant through the Python loop
        and ended at the scenario's end; without it the viewer's sliders set the
        pressures.
    load_kg, params, seed
        The load [kg], the plant's parameters and the sensor noise's seed without a
        ``spec`` (a ``spec`` carries its own).
    on_open : callable, optional
        ``on_open(handle)`` once the window is open (the viewer's handle).

    Returns
    -------
    LiveResult
        Time run, wall time, and the run's document and record with a scenario.
    """
    spec = check_live(spec, load_kg, params)
    ctl = None
    if spec is not None:
        load_kg, params, seed = spec.load_kg, spec.params, spec.seed
        ctl = as_controller(track_controller(spec))
    try:
        plant = Plant(load_kg, params=params, seed=seed, xml=scene_xml(),
                      sensor_noise=spec.sensor_noise if spec is not None else True)
        with _viewer(plant.model, plant.data) as handle:
            if on_open is not None:
                on_open(handle)
            if spec is None:
                return _sliders(plant, handle)
            return _closed_loop(spec, ctl, plant, handle)
    finally:
        if ctl is not None:
            ctl.close()
