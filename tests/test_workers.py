"""The machinery under the reliability of the commands: supervised worker processes
(pamsim.workers), folder locks (pamsim.locks), whole-or-nothing outputs
(pamsim.outputs), signals (pamsim.signals) and pipe-safe streams (pamsim.streams)."""

from __future__ import annotations

import ctypes
import os
import pickle
import signal
import tempfile
import time
from pathlib import Path

import pytest

from pamsim.errors import ConfigError
from pamsim.locks import LOCK_FILE, FolderLock
from pamsim.outputs import mark, replacing, sidecar_path
from pamsim.signals import Terminated, exit_code
from pamsim.streams import PipeSafe
from pamsim.workers import WorkerLost, WorkerPool


def _task(x):
    if x == "segv":
        ctypes.string_at(0)
    if x == "exit":
        os._exit(3)
    if x == "hang":
        time.sleep(60)
    if x == "raise":
        raise ValueError("bad item")
    if x == "tmp":  # a file in the worker's own temporary folder, and where it is
        fd, path = tempfile.mkstemp()
        os.close(fd)
        return path
    return x * 2


def test_a_pool_survives_tasks_that_crash_exit_or_hang():
    with WorkerPool(2) as pool:
        got = dict(pool.imap_unordered(_task, [1, "segv", "exit", "hang", "raise", 2, "tmp"],
                                       timeout_s=0.5))
        assert [got[i].status for i in range(7)] == ["done", "crashed", "crashed",
                                                     "timed_out", "raised", "done", "done"]
        assert got[1].detail == "was killed by signal 11 (SIGSEGV)"
        assert got[2].detail == "exited with code 3"
        assert got[3].detail == "did not finish within 0.5 s"
        assert isinstance(got[4].error, ValueError) and got[5].value == 4
        # each worker had a temporary folder of its own: gone with the pool
        assert Path(got[6].value).parent.name.startswith("pamsim-worker-")
        assert list(pool.map(_task, [3, 4, 5])) == [6, 8, 10]  # in order
        with pytest.raises(WorkerLost, match="the third: its worker process was killed"):
            list(pool.map(_task, [1, 2, "segv"], name=lambda x: "the third"))
    assert not Path(got[6].value).parent.exists()


def test_tasks_started_by_the_end_of_others_run_in_the_same_pool():
    """A pipeline: each finished task may start more (reproduce's runs wait for the
    identification, its figures for the runs)."""
    def more(i, out):
        return [out.value] if out.value < 40 else []

    with WorkerPool(2) as pool:
        got = {i: out.value for i, out in pool.imap_unordered(_task, [3, 5], more=more)}
    assert sorted(got.values()) == [6, 10, 12, 20, 24, 40, 48]


def test_a_folder_lock_is_held_once_names_its_holder_and_is_reentrant(tmp_path):
    folder = tmp_path / "new" / "out"
    with FolderLock(folder, "--out"), FolderLock(folder, "--out"):  # the same process
        assert (folder / LOCK_FILE).read_text().startswith('{"pid": ' + str(os.getpid()))
        pid = os.fork()
        if pid == 0:  # another process is refused
            try:
                with FolderLock(folder, "--out"):
                    os._exit(1)
            except ConfigError as exc:
                os._exit(0 if f"pid {os.getppid()}" in str(exc) else 2)
            os._exit(3)
        assert os.waitpid(pid, 0)[1] == 0
    assert (folder / LOCK_FILE).read_text() == ""  # released
    with pytest.raises(ValueError), FolderLock(tmp_path / "x" / "y"):
        raise ValueError("refused before anything was written")
    assert not (tmp_path / "x").exists()  # no folder left behind


def test_outputs_are_written_whole_or_not_at_all_and_marked_partial(tmp_path):
    target = tmp_path / "run.csv"
    target.write_text("old\n")
    with pytest.raises(OSError) as info, replacing(target) as tmp:
        tmp.write_text("half")
        raise OSError(28, "No space left on device", str(tmp))
    assert info.value.filename == str(target) and target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]  # no .tmp
    with replacing(target) as tmp:
        assert tmp.suffix == ".csv" and tmp != target
        tmp.write_text("new\n")
    assert target.read_text() == "new\n"
    with replacing("/dev/null") as tmp:  # not a regular file: written as it is
        assert tmp == Path("/dev/null")
    mark(target, "ControllerError: it crashed")
    assert '"partial": true' in sidecar_path(target).read_text()
    mark(target, None)
    assert not sidecar_path(target).exists()


def test_terminated_is_an_interruption_with_its_own_exit_code():
    exc = Terminated(signal.SIGTERM)
    assert isinstance(exc, KeyboardInterrupt) and exit_code(exc) == 143
    assert exit_code(Terminated(signal.SIGHUP)) == 129 and exit_code(KeyboardInterrupt()) == 130
    assert pickle.loads(pickle.dumps(exc)).signum == signal.SIGTERM


def test_a_pipe_without_a_reader_is_silent():
    r, w = os.pipe()
    stream = os.fdopen(w, "w")
    os.close(r)  # the reader left
    safe = PipeSafe(stream)
    assert safe.write("x" * 100_000) == 100_000
    safe.flush()
    assert safe.broken
    safe.write("more")  # now to /dev/null
    safe.flush()
