"""Worker processes that survive their tasks: a crash, an exit or a hang ends one task.

:class:`WorkerPool` runs tasks in forked worker processes, one task per worker at a
time, supervised by the caller's own thread (no helper thread: forking stays
safe). A worker that dies inside a task (a segfault in a foreign FMU, an ``exit()``
in its ``doStep``, the out-of-memory killer) ends that task with the status
``crashed`` and the signal or exit code; a task that outlives its time limit is
``timed_out`` and its worker is stopped; either way the worker is replaced and the
other tasks go on. :meth:`WorkerPool.map` is the strict form (results in order, the
first failure raised), for studies whose every run is needed.

Every child (:class:`Child`) has its own temporary folder, removed by the parent
when the child is gone however it ended, so an FMU extracted by a worker that was
killed does not stay behind; children ignore Ctrl-C, end on SIGTERM through
:class:`pamsim.signals.Terminated` (their ``finally`` blocks run) and are sent SIGTERM
when the parent dies. Leaving the pool by an exception (Ctrl-C, SIGTERM) ends every
worker: SIGTERM, then SIGKILL after :data:`STOP_GRACE_S`.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import shutil
import signal
import sys
import tempfile
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing import get_context
from multiprocessing.connection import wait
from typing import Any

from .errors import PamsimError
from .signals import Terminated, child_setup, exit_code, signal_name

__all__ = ["Child", "WorkerPool", "Outcome", "WorkerLost", "portable", "stop_all",
           "STOP_GRACE_S", "OUTCOMES"]

#: How long a child asked to stop (SIGTERM) may take to clean up before it is killed [s].
STOP_GRACE_S = 2.0
#: What became of a task.
OUTCOMES = ("done", "raised", "crashed", "timed_out")


class WorkerLost(PamsimError, RuntimeError):
    """A worker process died or was stopped while it ran a task that had to finish."""


@dataclass
class Outcome:
    """What became of one task: ``status`` (one of :data:`OUTCOMES`), the task's return
    ``value`` (done), the exception it raised (raised), or how its worker ended
    (``detail``: "was killed by signal 11 (SIGSEGV)", "exited with code 0",
    "did not finish within 60 s")."""

    status: str
    value: Any = None
    error: BaseException | None = None
    detail: str = ""


#: The modules this process had when it was forked (a child's parent has them too).
_FORKED_WITH: frozenset[str] | None = None


def _text(exc: BaseException) -> str:
    name = getattr(type(exc), "__name__", "an exception")
    try:
        text = " ".join(str(exc).split())
    except BaseException:  # noqa: BLE001 - a user's __str__ that fails
        return f"{name} (its text could not be read)"
    return f"{name}: {text}" if text else name


def portable(exc: BaseException) -> BaseException:
    """``exc`` if the parent can read it back (it pickles, and its class is of a module
    the parent has: not one of the user's, imported by the child), else a RuntimeError
    with its class's name and its text."""
    module = getattr(type(exc), "__module__", "")
    if _FORKED_WITH is None or module in _FORKED_WITH:
        try:
            pickle.loads(pickle.dumps(exc))
            return exc
        except Exception:  # noqa: BLE001 - any exception may fail to pickle
            pass
    return RuntimeError(_text(exc))


def _own_process_group() -> None:
    """Lead a session of its own, and send what user code prints to stderr: whatever
    the child starts (a law that forks) is ended with it (:meth:`Child.stop` kills the
    group), and stdout stays the command's (its ``--json`` document)."""
    try:
        os.setsid()
    except OSError:
        pass
    try:  # (the parent flushed its stdout before the fork: nothing of it is pending)
        os.dup2(2, 1)
    except OSError:
        pass
    sys.stdout = sys.stderr


def _child_main(conn, parent_pid: int, tmp: str, target, args) -> None:
    global _FORKED_WITH
    code, signalled = 1, False
    try:
        _FORKED_WITH = frozenset(sys.modules)
        child_setup(parent_pid)
        _own_process_group()
        tempfile.tempdir = tmp  # fmpy's extractions, build folders: removed with it
        os.environ["TMPDIR"] = tmp
        target(conn, *args)
        code = 0
    except KeyboardInterrupt as exc:  # Terminated: the parent (or its death) asked
        code, signalled = exit_code(exc), True
    except BaseException:  # noqa: BLE001 - the parent reports the exit code
        code = 1
    finally:
        try:
            conn.close()
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
            if signalled:  # the parent may be gone: what the child started ends with it
                _end_group()
            os._exit(code)  # never the parent's atexit handlers, never its finalizers


def _end_group() -> None:
    """SIGKILL to this process's group, which it leads: what its code forked, and
    itself (it is exiting)."""
    try:
        if os.getpgid(0) == os.getpid():
            os.killpg(os.getpid(), signal.SIGKILL)
    except OSError:
        pass


def _start(proc) -> None:
    """``proc.start()``, also from a daemonic process (a Dask worker): the child is sent
    SIGTERM when its parent dies (:func:`pamsim.signals.child_setup`), which is what
    multiprocessing's refusal to fork there protects against."""
    config = multiprocessing.current_process()._config
    daemon = config.pop("daemon", None)
    try:
        proc.start()
    finally:
        if daemon is not None:
            config["daemon"] = daemon


class Child:
    """A forked process running ``target(conn, *args)``, with a pipe and its own
    temporary folder (``$TMPDIR``), removed by :meth:`stop`. The child leads a session
    of its own: :meth:`stop` ends every process in it (what user code forked), and
    what it prints goes to stderr."""

    def __init__(self, target: Callable, *args, name: str = "worker") -> None:
        self.tmp = tempfile.mkdtemp(prefix=f"pamsim-{name}-")
        ctx = get_context("fork")
        self.conn, child_conn = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_child_main, daemon=True,
                                args=(child_conn, os.getpid(), self.tmp, target, args))
        try:  # what the command printed so far is not the child's to write again
            sys.stdout.flush()
        except (OSError, ValueError, AttributeError):
            pass
        _start(self.proc)
        child_conn.close()

    @property
    def alive(self) -> bool:
        return self.proc.is_alive()

    def how_ended(self) -> str:
        """``was killed by signal 11 (SIGSEGV)`` or ``exited with code 0``."""
        self.proc.join(STOP_GRACE_S)
        code = self.proc.exitcode
        if code is None:
            return "stopped answering"
        if code < 0:
            return f"was killed by signal {-code} ({signal_name(-code)})"
        return f"exited with code {code}"

    def stop(self, grace_s: float = STOP_GRACE_S, *, polite: bool = True) -> None:
        """End the child (SIGTERM, then SIGKILL after ``grace_s``) and remove its folder."""
        if self.proc.is_alive():
            if polite:
                try:
                    self.conn.send(None)
                except OSError:
                    pass
                self.proc.join(min(grace_s, 0.5))
            if self.proc.is_alive():
                self.proc.terminate()
                self.proc.join(grace_s)
            if self.proc.is_alive():
                self.proc.kill()
                self.proc.join(grace_s)
        self.end_group()
        self.conn.close()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def end_group(self) -> None:
        """SIGKILL to every process left in the child's session (it has ended)."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (OSError, TypeError):  # none left (or never started)
            pass


def stop_all(children: list[Child], grace_s: float = STOP_GRACE_S) -> None:
    """End several children at once: SIGTERM to all, then each waited for (SIGKILL
    after ``grace_s`` in all), their folders removed."""
    for w in children:
        if w.proc.is_alive():
            w.proc.terminate()
    deadline = time.monotonic() + grace_s
    for w in children:
        w.proc.join(max(deadline - time.monotonic(), 0.0))
        w.stop(grace_s, polite=False)  # kills what is still there, removes the folder


def _serve(conn) -> None:
    """A pool worker's loop: ``(task id, fn, item)`` in, ``(task id, status, value)`` out."""
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        task, fn, item = msg
        try:
            reply = (task, "done", fn(item))
        except Terminated:
            raise
        except BaseException as exc:  # noqa: BLE001 - the task's failure is its result
            reply = (task, "raised", portable(exc))
        try:
            conn.send(reply)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            conn.send((task, "raised", RuntimeError(f"its result could not be sent back "
                                                    f"to the parent: {exc}")))


class WorkerPool:
    """Up to ``workers`` worker processes, started as tasks need them.

    Use it as a context manager: leaving it normally asks the workers to finish,
    leaving it by an exception ends them at once.
    """

    def __init__(self, workers: int) -> None:
        self.size = max(int(workers), 1)
        self._idle: list[Child] = []

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, kind, exc, tb) -> None:
        self.close(polite=kind is None)

    def close(self, *, polite: bool = True) -> None:
        """End the idle workers (busy ones are ended by the task loop that owns them)."""
        idle, self._idle = self._idle, []
        if polite:
            for w in idle:
                w.stop()
        else:
            stop_all(idle)

    def _take(self) -> Child:
        while self._idle:
            w = self._idle.pop()
            if w.alive:
                return w
            w.stop()
        return Child(_serve)

    def imap_unordered(self, fn: Callable, items: Sequence, *,
                       timeout_s: float | Callable[[Any], float | None] | None = None,
                       more: Callable[[int, Outcome], Iterable] | None = None,
                       retire: Callable[[Any], bool] | None = None
                       ) -> Iterator[tuple[int, Outcome]]:
        """``(index, Outcome)`` of ``fn(item)`` for every item, as tasks end.

        ``timeout_s`` (a number, or a function of the item) is a task's time limit [s].
        ``retire(item)``, if given and true, ends the worker after that item's task
        instead of keeping it for the next (a task that ran user code: whatever it did
        to its process reaches no other task).
        ``more(index, outcome)``, if given, is called as each task ends, before it is
        yielded; the items it returns are run too, with the next indices (tasks that
        wait for the results of others: a pipeline that keeps every worker busy).
        ``fn`` and the items must pickle (module-level functions, plain data).
        """
        items = list(items)
        queue = deque(range(len(items)))
        busy: dict[Child, tuple[int, float | None]] = {}
        try:
            while queue or busy:
                while queue and len(busy) < self.size:
                    i = queue.popleft()
                    limit = timeout_s(items[i]) if callable(timeout_s) else timeout_s
                    w = self._take()
                    try:
                        w.conn.send((i, fn, items[i]))
                    except OSError:  # it died while idle: another one takes the task
                        w.stop()
                        queue.appendleft(i)
                        continue
                    busy[w] = (i, None if limit is None else time.monotonic() + limit)
                if busy:
                    for i, out in self._collect(busy, timeout_s, items, retire):
                        for item in (more(i, out) if more is not None else ()):
                            queue.append(len(items))
                            items.append(item)
                        yield i, out
        finally:  # abandoned (an exception, or the caller stopped iterating)
            stop_all(list(busy))

    def _collect(self, busy, timeout_s, items, retire=None
                 ) -> Iterator[tuple[int, Outcome]]:
        deadlines = [d for _, d in busy.values() if d is not None]
        wait_s = max(min(deadlines) - time.monotonic(), 0.0) if deadlines else None
        ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], wait_s))
        now = time.monotonic()
        for w in list(busy):
            i, deadline = busy[w]
            if w.conn in ready or w.proc.sentinel in ready:
                outcome = self._result(w, i)
            elif deadline is not None and now >= deadline:
                limit = timeout_s(items[i]) if callable(timeout_s) else timeout_s
                outcome = Outcome("timed_out", detail=f"did not finish within {limit:g} s")
                w.stop(polite=False)
            else:
                continue
            del busy[w]
            if outcome.status in ("done", "raised"):
                if retire is not None and retire(items[i]):
                    w.stop()
                else:
                    self._idle.append(w)
            yield i, outcome

    @staticmethod
    def _result(w: Child, i: int) -> Outcome:
        try:
            if w.conn.poll():
                task, status, value = w.conn.recv()
                if task == i:
                    return (Outcome("done", value=value) if status == "done"
                            else Outcome("raised", error=value))
        except (EOFError, OSError):
            pass
        except Exception as exc:  # noqa: BLE001 - a reply this process cannot read
            w.stop(polite=False)
            return Outcome("raised", error=RuntimeError(f"its result could not be read "
                                                        f"back: {_text(exc)}"))
        detail = w.how_ended()
        w.stop(polite=False)
        return Outcome("crashed", detail=detail)

    def map(self, fn: Callable, items: Iterable, *,
            name: Callable[[Any], str] | None = None) -> Iterator:
        """``fn(item)`` for every item, in order, like :func:`map`; an exception a task
        raised is raised here, and a worker lost in a task is :class:`WorkerLost`
        naming the task (``name(item)``, else its position)."""
        items = list(items)
        results: dict[int, Any] = {}
        upcoming = 0
        for i, out in self.imap_unordered(fn, items):
            if out.status == "raised":
                raise out.error
            if out.status != "done":
                what = name(items[i]) if name else f"task {i + 1} of {len(items)}"
                raise WorkerLost(f"{what}: its worker process {out.detail}")
            results[i] = out.value
            while upcoming in results:
                yield results.pop(upcoming)
                upcoming += 1
