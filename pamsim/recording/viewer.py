"""rerun's viewer: finding it, the command that opens recordings, headless screenshots."""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Iterable
from pathlib import Path

from ..checks import input_file
from ..errors import ConfigError
from .series import TIMELINE

__all__ = ["rerun_executable", "viewer_command", "check_recording", "screenshot", "RRD_MAGIC"]

#: How every rerun recording file begins (the "RRF" of rerun's file header, then a
#: format version digit).
RRD_MAGIC = b"RRF"


def rerun_executable() -> Path:
    """The ``rerun`` command of this Python environment (beside the interpreter)."""
    here = Path(sys.executable).parent / "rerun"
    if here.exists():
        return here
    found = shutil.which("rerun")
    if found:
        return Path(found)
    import rerun_cli  # heavy: kept off the import path of pamsim

    return Path(rerun_cli.__file__).parent / "rerun"


def check_recording(path: str | Path) -> Path:
    """ConfigError unless ``path`` is a file that begins like a rerun recording."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            head = f.read(len(RRD_MAGIC) + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read recording {str(path)!r}: {exc.strerror or exc}") from None
    if not head.startswith(RRD_MAGIC):
        what = "an empty file" if not head else f"it starts with {head[:4]!r}"
        raise ConfigError(f"{str(path)!r} is not a rerun recording ({what}; a .rrd file "
                          f"starts with {RRD_MAGIC!r}): pamsim ... --rerun FILE.rrd makes one")
    return path


def viewer_command(paths: Iterable[str | Path]) -> list[str]:
    """Command line that opens the viewer on saved recordings (files or folders of them)."""
    files: list[str] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(p.glob("*.rrd"))
            if not found:
                raise ConfigError(f"no .rrd file in folder {str(p)!r}")
            files += [str(f) for f in found]
        else:  # a file: a fifo, a device or a missing one is named
            files.append(str(input_file(p, "recording")))
    if not files:
        raise ConfigError("give at least one .rrd file or folder")
    for f in files:
        check_recording(f)
    return [str(rerun_executable()), *files]


def screenshot(path: str | Path, out_png: str | Path, *, at_s: float | None = None,
               port: int = 9877, timeout_s: float = 60.0) -> Path:
    """Save a screenshot of the viewer showing a recording, without a display.

    Starts rerun's headless viewer (``ViewerClient.spawn(headless=True)``, local
    gRPC on ``port``), opens the file with its blueprint, moves the time cursor to
    ``at_s`` [s] and saves the whole window (1920 x 1080). The viewer needs a
    Vulkan adapter; on a machine without a GPU, Mesa's software one (Debian
    package ``mesa-vulkan-drivers``) works. Used for the README's picture.
    """
    from rerun.experimental import ViewerClient  # heavy: kept off the import path of pamsim

    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    viewer = ViewerClient.spawn(headless=True, port=port, hide_welcome_screen=True,
                                executable_path=str(rerun_executable()))
    try:
        viewer.open([str(Path(path).resolve())])
        deadline = time.monotonic() + timeout_s
        while viewer.get_state().loading and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(1.0)  # the file streams in after open() answers
        if at_s is not None:
            viewer.set_time(TIMELINE, duration=float(at_s), play_state="paused")
        time.sleep(1.0)  # let the software rasteriser draw a frame or two
        viewer.save_screenshot(str(out))
    finally:
        viewer.quit()
    return out
