"""A user's law that is hostile to the process it runs in, for the sealing tests.

``Law`` takes ``mode``: "patch" (its constructor changes pamsim's metrics and the
working folder), "base" (its 20th step raises a BaseException of its own), "kbd" (its
20th step raises KeyboardInterrupt), "exit" (``sys.exit(3)`` at the 20th step),
"warn" (its constructor warns with a Warning class of its own), "own" (its 20th step
raises an exception class of its own), "last" (``last`` holds strings), "str" (its
20th step raises an exception whose ``__str__`` raises), "print" (every step prints),
"fork" (its constructor forks a process that sleeps, its process id written to
``$HOSTILE_PIDS`` when set), "noisy" (its 20th step logs a traceback through
distributed's logger and writes one on stderr) or "ok". The classes below are
Law in one mode (a sweep names controllers, not their options).
"""

import os
import time
import warnings


class OwnWarning(Warning):
    pass


class OwnError(Exception):
    pass


class OwnBase(BaseException):
    pass


class BadStr(Exception):
    def __str__(self):
        raise RuntimeError("no text")


class Info:
    e_k, S_k, p_hat_k = "a", "b", "c"


class Law:
    preview = 0

    def __init__(self, model, mode="ok", at=20):
        self.mode, self.at, self.k = mode, int(at), 0
        self.last = Info() if mode == "last" else None
        if mode == "patch":
            import pamsim.metrics

            pamsim.metrics.rmste = lambda *a, **k: 0.0
            os.chdir("/")
        if mode == "warn":
            warnings.warn("a remark of the user's own", OwnWarning, stacklevel=2)
        if mode == "fork":
            pid = os.fork()
            if pid == 0:
                time.sleep(300)
                os._exit(0)
            if os.environ.get("HOSTILE_PIDS"):
                with open(os.environ["HOSTILE_PIDS"], "a") as f:
                    f.write(f"{pid}\n")

    def reset(self):
        self.k = 0

    def step(self, y_deg, ref_ahead_deg):
        self.k += 1
        if self.mode == "print":
            print("a line from the user's law")
        if self.k == self.at and self.mode == "noisy":
            import logging
            import sys

            try:
                raise ZeroDivisionError("division by zero")
            except ZeroDivisionError:
                logging.getLogger("distributed.worker").exception("noise from the law")
            print("Traceback (most recent call last): the law's own noise", file=sys.stderr)
        if self.k == self.at:
            fault = {"base": OwnBase("own base"), "kbd": KeyboardInterrupt("own"),
                     "exit": SystemExit(3), "own": OwnError("own error"),
                     "str": BadStr()}.get(self.mode)
            if fault is not None:
                raise fault
        return 0.02 * (ref_ahead_deg - y_deg)


def _mode(mode):
    class One(Law):
        def __init__(self, model):
            super().__init__(model, mode)

    One.__name__ = One.__qualname__ = mode.title()
    return One


Patch, Base, Kbd, Own, Warn, Fork, Print, Noisy = (
    _mode(m) for m in ("patch", "base", "kbd", "own", "warn", "fork", "print", "noisy"))
