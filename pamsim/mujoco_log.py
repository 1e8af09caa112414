"""MuJoCo's own warnings kept from the terminal and from the working folder.

Without a handler of its own, MuJoCo prints each warning (``WARNING: Nan, Inf or huge
value in QACC...``) on stdout and appends it to ``MUJOCO_LOG.TXT`` in the working
folder. pamsim reads the same warnings from ``MjData.warning`` and ends the run with
one line that says what they mean (:class:`~pamsim.errors.PhysicsError`), so
:func:`quiet` installs a handler that keeps the text (:data:`LAST`) instead. It
covers the Python plant and the native loop, which share the Python module's
libmujoco; the rig FMU installs a handler of its own when the process has none.
"""

from __future__ import annotations

__all__ = ["quiet", "LAST"]

#: The last warnings MuJoCo reported in this process (newest last).
LAST: list[str] = []
_INSTALLED = [False]


def _keep(message) -> None:
    text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
    LAST.append(text.strip())
    del LAST[:-10]


def quiet() -> None:
    """Route MuJoCo's warnings to :data:`LAST` (once per process)."""
    if _INSTALLED[0]:
        return
    import mujoco  # heavy: kept off the import path of pamsim

    mujoco.set_mju_user_warning(_keep)
    _INSTALLED[0] = True
