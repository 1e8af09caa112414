"""rerun's viewer: finding it, the command that opens recordings, headless screenshots."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

from ..checks import input_file
from ..errors import ConfigError, PamsimError
from ..outputs import replacing
from .series import TIMELINE

__all__ = ["rerun_executable", "viewer_command", "check_recording", "screenshot", "RRD_MAGIC",
           "ViewerError", "spawn_headless_viewer", "open_viewer", "recording_files",
           "VIEWER_START_S"]

class ViewerError(PamsimError, RuntimeError):
    """rerun's viewer did not start or could not be reached."""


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
    """Command line that opens the viewer on saved recordings (files or folders of them);
    whatever it serves listens on 127.0.0.1 only."""
    return [str(rerun_executable()), "--bind", "127.0.0.1", *recording_files(paths)]


def recording_files(paths: Iterable[str | Path]) -> list[str]:
    """The recordings of ``paths`` (files, or folders of ``.rrd`` files), each checked."""
    files: list[str] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(p.glob("*.rrd"))
            if not found:
                raise ConfigError(f"no .rrd file in folder {str(p)!r}")
            # each one checked before it is opened: a fifo named *.rrd would block
            files += [str(input_file(f, "recording")) for f in found]
        else:  # a file: a fifo, a device or a missing one is named
            files.append(str(input_file(p, "recording")))
    if not files:
        raise ConfigError("give at least one .rrd file or folder")
    for f in files:
        check_recording(f)
    return files


#: How long the headless viewer may take to start listening [s].
VIEWER_START_S = 30.0


def _free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _listener_inodes(port: int) -> set[str]:
    """Socket inodes listening on 127.0.0.1:``port`` (Linux's /proc/net/tcp)."""
    try:
        lines = Path("/proc/net/tcp").read_text().splitlines()[1:]
    except OSError:
        return set()
    want = f"0100007F:{port:04X}"
    return {f[9] for f in (line.split() for line in lines)
            if len(f) > 9 and f[1] == want and f[3] == "0A"}


def _family(pid: int) -> set[int]:
    """``pid`` and its descendants (the ``rerun`` command starts the viewer's binary)."""
    parents: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
                parents[int(entry)] = int(stat.rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
    family, grown = {pid}, True
    while grown:
        more = {p for p, parent in parents.items() if parent in family} - family
        family |= more
        grown = bool(more)
    return family


def _owns(pid: int, inodes: set[str]) -> bool:
    """Whether process ``pid`` (or one it started) holds one of the sockets ``inodes``."""
    if not sys.platform.startswith("linux"):
        return True  # nothing to check elsewhere
    for member in _family(pid):
        try:
            fds = os.listdir(f"/proc/{member}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(f"/proc/{member}/fd/{fd}")
            except OSError:
                continue
            if target.startswith("socket:[") and target[8:-1] in inodes:
                return True
    return False


def _viewer_failure(log: Path) -> str:
    """The line that says why rerun's viewer ended (its panic, else its last error)."""
    try:
        text = log.read_text(errors="replace")
    except OSError:
        return "it left no log"
    text = re.sub(r"\x1b\[[0-9;]*m", "", text)
    for pattern in (r"panicked at [^\n]*\n([^\n]+)", r"ERROR[^\n]*?: ([^\n]+)",
                    r"error: ([^\n]+)"):
        found = re.findall(pattern, text)
        if found:
            return found[-1].strip()[:300]
    lines = [ln for ln in text.splitlines() if ln.strip()]
    return lines[-1].strip()[:300] if lines else "it printed nothing"


def spawn_headless_viewer(log: Path, *, headless: bool = True
                          ) -> tuple[subprocess.Popen, int]:
    """rerun's viewer (headless, or a window with ``headless=False``) listening on
    127.0.0.1 only, on a port the OS picked, its output in ``log``; ``(process, port)``
    once it listens. ViewerError if it ends first (no graphics adapter...) or if what
    listens on the port is not it. It runs in a session of its own."""
    port = _free_port()
    cmd = [str(rerun_executable()), *(["--headless"] if headless else ["--expect-data-soon"]),
           "--bind", "127.0.0.1", "--port", str(port), "--hide-welcome-screen",
           "--memory-limit", "25%" if headless else "75%"]
    with open(log, "wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True,
                                env={**os.environ, "RERUN_APP_ONLY": "true"})
    deadline = time.monotonic() + VIEWER_START_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise ViewerError(f"rerun's viewer did not start: {_viewer_failure(log)} (it "
                              f"needs a Vulkan adapter, e.g. Debian's mesa-vulkan-drivers)")
        inodes = _listener_inodes(port)
        if inodes:
            if _owns(proc.pid, inodes):
                return proc, port
            _stop(proc)
            raise ViewerError(f"another program took port {port} on 127.0.0.1 before rerun's "
                              f"viewer did; try again")
        time.sleep(0.05)
    _stop(proc)
    raise ViewerError(f"rerun's viewer did not listen within {VIEWER_START_S:g} s: "
                      f"{_viewer_failure(log)}")


def open_viewer(cmd: list[str], *, wait: bool = True) -> int:
    """Run the viewer command ``cmd`` (:func:`viewer_command`), its output kept from the
    terminal (rerun logs every connection); with ``wait``, its exit code, and a
    ViewerError with its own reason when it failed."""
    with tempfile.NamedTemporaryFile(prefix="pamsim-viewer-", suffix=".log",
                                     delete=False) as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=not wait)
    try:
        if not wait:
            return 0
        rc = proc.wait()
        if rc != 0:
            raise ViewerError(f"rerun's viewer ended with exit code {rc}: "
                              f"{_viewer_failure(Path(log.name))}")
        return rc
    finally:
        Path(log.name).unlink(missing_ok=True)  # a detached viewer keeps writing to it


def _stop(proc: subprocess.Popen) -> None:
    """End the viewer and what it started (its own session)."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(5)
        except (subprocess.TimeoutExpired, OSError):
            with contextlib.suppress(OSError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)


def screenshot(path: str | Path, out_png: str | Path, *, at_s: float | None = None,
               timeout_s: float = 60.0) -> Path:
    """Save a screenshot of the viewer showing a recording, without a display.

    Starts rerun's headless viewer itself (:func:`spawn_headless_viewer`: 127.0.0.1
    only, a port the OS picked, its own output kept out of the terminal), talks only
    to that viewer, opens the file with its blueprint, moves the time cursor to
    ``at_s`` [s] and saves the whole window (1920 x 1080). The viewer needs a Vulkan
    adapter; on a machine without a GPU, Mesa's software one (Debian package
    ``mesa-vulkan-drivers``) works. Used for the README's picture.
    """
    from rerun.experimental import ViewerClient  # heavy: kept off the import path of pamsim

    out = Path(out_png)
    with tempfile.TemporaryDirectory(prefix="pamsim-viewer-") as tmp:
        log = Path(tmp) / "viewer.log"
        proc, port = spawn_headless_viewer(log)
        try:
            viewer = ViewerClient(f"rerun+http://127.0.0.1:{port}/proxy")
            viewer.open([str(Path(path).resolve())])
            deadline = time.monotonic() + timeout_s
            while viewer.get_state().loading and time.monotonic() < deadline:
                time.sleep(0.2)
            time.sleep(1.0)  # the file streams in after open() answers
            if at_s is not None:
                viewer.set_time(TIMELINE, duration=float(at_s), play_state="paused")
            time.sleep(1.0)  # let the software rasteriser draw a frame or two
            with replacing(out) as tmp_png:
                viewer.save_screenshot(str(tmp_png))
        except (RuntimeError, OSError, ConnectionError) as exc:
            if isinstance(exc, OSError) and exc.filename == str(out):
                raise
            raise ViewerError(f"rerun's viewer failed: {' '.join(str(exc).split())[:300]} "
                              f"({_viewer_failure(log)})") from None
        finally:
            _stop(proc)
    return out
