"""``pamsim view --mujoco``: MuJoCo's own viewer on the rig in a real window under Xvfb,
seen through a screenshot of the display, and its refusals.

The tests start their own X server (Debian's ``xvfb``) and take the screenshots with
``xwd`` (``x11-apps``) and ``convert`` (``imagemagick``); .ci/run installs them. Where
they are missing the tests fail in CI (``$CI`` set) and are skipped elsewhere, saying
what to install.
"""

from __future__ import annotations

import os
import re
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import check_batch, no_traceback, pamsim, wait_for

pytestmark = pytest.mark.slow

#: The muscles' colour in mjcf/rig.xml (rgba 0.85 0.35 0.2): green and blue as shares of
#: red, which the lighting leaves alone where it scales the three alike.
MUSCLE_G_R, MUSCLE_B_R = 0.35 / 0.85, 0.2 / 0.85
#: Muscle-coloured pixels a frame must hold for the rig to count as seen (the scene's
#: camera shows about 3000 at 1280 x 800).
MIN_MUSCLE_PIXELS = 300
TOOLS = {"Xvfb": "xvfb", "xwd": "x11-apps", "convert": "imagemagick"}
SCENARIO = ["--scenario", "sine-1.0hz", "--cycles", "4", "--load", "2.5"]


def _need_tools() -> None:
    missing = [tool for tool in TOOLS if shutil.which(tool) is None]
    if missing:
        why = (f"{', '.join(missing)} not found: install Debian's "
               f"{' '.join(sorted({TOOLS[t] for t in missing}))} (.ci/run does)")
        if os.environ.get("CI"):
            pytest.fail(why)
        pytest.skip(why)


def _read_display_number(fd: int, proc: subprocess.Popen, timeout_s: float = 30.0) -> int:
    """The display Xvfb chose, from its -displayfd pipe, written once it accepts clients."""
    text, deadline = b"", time.monotonic() + timeout_s
    while not text.endswith(b"\n"):
        assert proc.poll() is None, f"Xvfb ended with code {proc.returncode}"
        assert time.monotonic() < deadline, f"Xvfb did not start within {timeout_s:g} s"
        if select.select([fd], [], [], 0.2)[0]:
            chunk = os.read(fd, 64)
            assert chunk, "Xvfb closed its -displayfd pipe without a display number"
            text += chunk
    return int(text)


@pytest.fixture
def display(tmp_path):
    """A fresh X server, 1280 x 800 x 24, on a display number it picked (free); its
    ``:N``."""
    _need_tools()
    read, write = os.pipe()
    with open(tmp_path / "xvfb.log", "wb") as log:
        proc = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0",
                                 "1280x800x24", "-nolisten", "tcp"], pass_fds=(write,),
                                stdin=subprocess.DEVNULL, stdout=log, stderr=log)
    os.close(write)
    try:
        number = _read_display_number(read, proc)
        wait_for(Path(f"/tmp/.X11-unix/X{number}").exists, 30, "Xvfb's socket")
        yield f":{number}"
    finally:
        os.close(read)
        proc.terminate()
        proc.wait(10)


class CaptureFailed(Exception):
    """xwd or convert could not take the screenshot (said with their stderr)."""


def _run(cmd, data=None) -> bytes:
    proc = subprocess.run(cmd, input=data, capture_output=True, timeout=60)
    if proc.returncode != 0:
        raise CaptureFailed(f"{' '.join(cmd)}: exit {proc.returncode}: "
                            f"{proc.stderr.decode(errors='replace').strip()}")
    return proc.stdout


def _screenshot(display: str, png: Path | None = None) -> np.ndarray:
    """The whole screen as an (height, width, 3) array of 0-255 (and in ``png``)."""
    xwd = _run(["xwd", "-root", "-silent", "-display", display])
    ppm = _run(["convert", "xwd:-", "ppm:-"], xwd)
    if png is not None:
        _run(["convert", "xwd:-", str(png)], xwd)
    gap = rb"(?:\s|#[^\n]*\n)+"  # white space and comments (convert writes one)
    head = re.match(rb"P6" + gap + rb"(\d+)" + gap + rb"(\d+)" + gap + rb"(\d+)\s", ppm)
    assert head and head.group(3) == b"255", ppm[:40]
    w, h = int(head.group(1)), int(head.group(2))
    return np.frombuffer(ppm, np.uint8, w * h * 3, head.end()).reshape(h, w, 3)


def _muscle_mask(img: np.ndarray) -> np.ndarray:
    """The pixels that have the muscles' colour, lit or shaded."""
    r, g, b = (img[..., i].astype(float) for i in range(3))
    red = np.maximum(r, 1.0)
    return ((r > 80) & (np.abs(g / red - MUSCLE_G_R) < 0.12)
            & (np.abs(b / red - MUSCLE_B_R) < 0.1))


def _muscle_pixels(img: np.ndarray) -> int:
    return int(np.count_nonzero(_muscle_mask(img)))


def _start(args, display: str, tmp_path: Path) -> tuple[subprocess.Popen, Path, Path]:
    out, err = tmp_path / "view.out", tmp_path / "view.err"
    with open(out, "wb") as o, open(err, "wb") as e:
        proc = subprocess.Popen([sys.executable, "-m", "pamsim", "view", "--mujoco", *args],
                                stdin=subprocess.DEVNULL, stdout=o, stderr=e,
                                env={**os.environ, "DISPLAY": display})
    return proc, out, err


def _rig_seen(display: str, png: Path, proc: subprocess.Popen):
    """A sign for wait_for: ``[the screen]`` once it shows the muscles (saved in ``png``);
    the viewer must run until then. A capture that fails while it runs is tried again
    (the last failure is said if the rig never shows)."""
    failed: list[str] = []

    def sign():
        assert proc.poll() is None, (f"pamsim view ended ({proc.returncode}) before the "
                                     f"rig was seen; last capture failure: {failed[-1:]}")
        try:
            img = _screenshot(display)
            if _muscle_pixels(img) >= MIN_MUSCLE_PIXELS:
                _screenshot(display, png)
                return [img]
        except CaptureFailed as exc:
            failed.append(str(exc))
        return None
    return sign


def test_the_sliders_viewer_shows_the_rig_and_ends_on_ctrl_c(display, tmp_path):
    assert _muscle_pixels(_screenshot(display)) == 0  # an empty screen has none
    proc, out, err = _start([], display, tmp_path)
    try:
        wait_for(lambda: "MuJoCo's viewer is open" in out.read_text(), 120, "the open line")
        assert "Control panel" in out.read_text()
        [img] = wait_for(_rig_seen(display, tmp_path / "viewer.png", proc), 60,
                         "the rig on the screen")
        # the rig is drawn in the viewer's 3D view, between its two panels
        ys, xs = np.nonzero(_muscle_mask(img))
        assert 250 < np.median(xs) < 600 and np.ptp(ys) > 100, (np.median(xs), np.ptp(ys))
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    text = err.read_text()
    assert rc == 130 and text.strip() == "pamsim view: interrupted", text
    assert _muscle_pixels(_screenshot(display)) == 0  # the window is gone


def _metrics(stdout: str) -> dict[str, str]:
    return dict(re.findall(r"^\s*(\w+): (.+)$", stdout, re.M))


def test_a_scenario_runs_tracks_loop_live_in_real_time(display, tmp_path):
    proc, out, err = _start(SCENARIO, display, tmp_path)
    try:
        wait_for(_rig_seen(display, tmp_path / "loop.png", proc), 180, "the rig on the screen")
        rc = proc.wait(120)  # the scenario's end closes the window
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    assert rc == 0 and no_traceback(err.read_text()), err.read_text()
    live = _metrics(out.read_text())
    track = pamsim(["track", *SCENARIO], tmp_path, timeout=300)
    assert track.returncode == 0, track.stderr
    tracked = _metrics(track.stdout)
    # the same loop (controller, sensor, plant) as pamsim track: the same run
    same = ("scenario", "controller", "load_kg", "cycles", "mte_deg", "rmste_deg",
            "chatter_mpa_s", "u_max_mpa", "sim_s")
    assert {k: live[k] for k in same} == {k: tracked[k] for k in same}
    # paced by the wall clock: 4 s of simulation take (at least) 4 s
    assert float(live["sim_s"]) == pytest.approx(4.0)
    assert float(live["wall_s"]) >= 0.98 * float(live["sim_s"])
    assert float(tracked["wall_s"]) < 0.5 * float(tracked["sim_s"])  # track is not paced


def test_the_live_rig_refuses_bad_input_in_one_line(tmp_path):
    no_display = {"DISPLAY": "", "WAYLAND_DISPLAY": ""}
    check_batch([
        (["view", "--mujoco"], 2, ["no display", "MuJoCo's viewer", "Xvfb"], no_display),
        (["view", "--mujoco", "--load", "-1"], 2, ["load must be a mass >= 0"], no_display),
        (["view", "--mujoco", "--scenario", "sine-1.0hz", "--cycles", "0"], 2,
         ["cycles must be a whole number >= 1"], no_display),
        (["view", "--mujoco", "--scenario", "sine-1.0hz", "--controller", "nope"], 2,
         ["unknown controller 'nope'"], no_display),
        (["view", "--mujoco", "--gain", "k=1"], 2, ["--gain needs a closed loop"]),
        (["view", "--mujoco", "run.rrd"], 2, ["--mujoco opens the rig itself"]),
        (["view", "--mujoco", "--png", "x.png"], 2, ["--png applies to recordings"]),
        (["view", "--scenario", "sine-1.0hz"], 2, ["--scenario applies to the live rig"]),
        (["view"], 2, ["give at least one .rrd file or folder, or --mujoco"]),
        (["view", "--mujoco"], 2, ["cannot open a window here", "X11"],
         {"DISPLAY": ":1999", "WAYLAND_DISPLAY": ""}),
    ], tmp_path)


class _FakeViewer:
    """What the live loops use of the viewer's handle; "closed" after ``open_s``."""

    def __init__(self, open_s: float) -> None:
        self.until, self.syncs = time.perf_counter() + open_s, 0

    def is_running(self) -> bool:
        return time.perf_counter() < self.until

    def sync(self) -> None:
        self.syncs += 1


def test_the_sliders_set_the_pressures_in_real_time():
    from pamsim.plant import Plant, scene_xml
    from pamsim.studies.live import _sliders
    from pamsim.units import MPA

    plant = Plant(xml=scene_xml(), sensor_noise=False)
    plant.data.ctrl[:] = (0.0, 0.9 * MPA)  # what the Control panel's sliders write
    viewer = _FakeViewer(0.6)
    res = _sliders(plant, viewer)
    state = plant.state
    assert (state["p_a_cmd_mpa"], state["p_p_cmd_mpa"]) == (0.0, pytest.approx(0.9))
    assert state["p_p_mpa"] > 0.5 and state["theta_deg"] > 3.0  # the posterior pulls
    assert res.closed and res.document is None
    assert 0.55 <= res.sim_s <= res.wall_s + 0.02 and res.wall_s < 1.0  # in real time
    assert viewer.syncs >= 20  # the viewer got the state at about 60 frames a second
