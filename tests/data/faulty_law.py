"""A user's law that misbehaves at its 20th step, for the reliability tests.

``Law`` takes ``mode``: "segv" (a segmentation fault), "exit" (``os._exit(0)``),
"hang" (never returns), "huge" (returns 10**400), "five" (always returns 5 MPa,
beyond the valves) or "ok" (a small proportional law). The classes Segv, Exit and
Hang are Law in that mode (a sweep names controllers, not their options).
"""

import ctypes
import os


class Law:
    preview = 0

    def __init__(self, model, mode="ok", at=20):
        self.mode, self.at, self.k = mode, int(at), 0

    def reset(self):
        self.k = 0

    def step(self, y_deg, ref_ahead_deg):
        self.k += 1
        if self.mode == "five":
            return 5.0
        if self.k == self.at:
            if self.mode == "segv":
                ctypes.string_at(0)
            if self.mode == "exit":
                os._exit(0)
            if self.mode == "hang":
                while True:
                    pass
            if self.mode == "huge":
                return 10**400
        return 0.02 * (ref_ahead_deg - y_deg)


class Segv(Law):
    def __init__(self, model):
        super().__init__(model, "segv")


class Exit(Law):
    def __init__(self, model):
        super().__init__(model, "exit")


class Hang(Law):
    def __init__(self, model):
        super().__init__(model, "hang")
