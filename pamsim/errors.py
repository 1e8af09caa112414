"""Exceptions raised by the testbed, and its notices."""

from __future__ import annotations

import sys
import warnings

from controllers import MeasurementError, ParameterError

__all__ = ["PamsimError", "ConfigError", "DataError", "PhysicsError", "SafetyStop",
           "ParameterError", "MeasurementError", "as_float", "shown", "shorten",
           "is_input_error", "notice", "utf8", "MAX_SHOWN_CHARS", "MAX_MESSAGE_CHARS"]

#: Longest value a message shows [characters]: a longer one is cut, with its size.
MAX_SHOWN_CHARS = 80
#: Longest message line the command line prints [characters] (a screenful); the middle
#: of a longer one is left out.
MAX_MESSAGE_CHARS = 2000


class PamsimError(Exception):
    """Base class of the testbed's own errors."""


class ConfigError(PamsimError, ValueError):
    """A configuration file or command-line value is not what was expected."""


class DataError(PamsimError, ValueError):
    """Recorded data cannot be used as given (NaN, wrong columns, too short...)."""


class PhysicsError(PamsimError, RuntimeError):
    """The physics engine reported a warning or produced a non-finite state."""


class SafetyStop(PamsimError, RuntimeError):
    """The safety layer vented the actuator and stopped the loop."""


def is_input_error(exc: BaseException) -> bool:
    """``exc`` says that pamsim's input was wrong: one of pamsim's own errors that is a
    ValueError (:class:`ConfigError`, :class:`DataError` and their kin) or the laws'
    :class:`ParameterError` and :class:`MeasurementError`; a plain ValueError (numpy's,
    a bug's) is not."""
    return (isinstance(exc, PamsimError) and isinstance(exc, ValueError)) or isinstance(
        exc, (ParameterError, MeasurementError))


def shown(value, limit: int = MAX_SHOWN_CHARS) -> str:
    """``repr(value)``, cut to about ``limit`` characters with its size said: a plant
    parameter of ten million elements is named, not printed.

    >>> shown(list(range(100000)))[-28:]
    '... (a list of 100000 items)'
    """
    if isinstance(value, (list, tuple, dict, set, str, bytes)) and len(value) > limit:
        head = repr(value[:limit] if isinstance(value, (list, tuple, str, bytes))
                    else type(value)(list(value)[:limit]))
        return (f"{head[:limit - 10]}... (a {type(value).__name__} of {len(value)} "
                f"{'characters' if isinstance(value, str) else 'items'})")
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 256:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit - 10]}... ({len(text)} characters)"


def utf8(text: str) -> str:
    """``text`` with the undecodable bytes of a path (a file name that is not UTF-8, read
    as lone surrogates) shown as U+FFFD: what libraries that take UTF-8 only (a font
    engine, a recording's properties) can hold."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return text.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    return text


def shorten(text: str, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``text``, or its start and end around ``[... N characters left out ...]``."""
    if len(text) <= limit:
        return text
    keep = (limit - 40) // 2
    return f"{text[:keep]} [... {len(text) - 2 * keep} characters left out ...] {text[-keep:]}"


def as_float(name: str, value, unit: str = "") -> float:
    """``float(value)``, or ConfigError naming ``name`` if it is not a finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        x = float("nan")
    if x != x or x in (float("inf"), float("-inf")):
        suffix = f" {unit}" if unit else ""
        raise ConfigError(f"{name} must be a finite number{suffix}, got {shown(value)}")
    return x


def _raises(text: str, category: type[Warning], module: str, lineno: int) -> bool:
    """Whether the warnings filters would turn this warning into an exception."""
    for action, message, cat, mod, line in warnings.filters:
        if ((message is None or message.match(text)) and issubclass(category, cat)
                and (mod is None or mod.match(module)) and line in (0, lineno)):
            return action == "error"
    return False


def notice(text: str, category: type[Warning] = UserWarning, stacklevel: int = 2) -> None:
    """Say one of pamsim's notices (the native loop was built, a run takes the Python
    loop, an FMU's remarks) as a warning of ``category`` that the warnings filters may
    show, record or ignore, but never raise: under ``PYTHONWARNINGS=error`` or ``-W
    error`` it is shown instead, since a notice is not a failure. ``stacklevel`` is
    :func:`warnings.warn`'s, counted from the caller of ``notice``."""
    frame = sys._getframe(stacklevel)
    module, lineno = frame.f_globals.get("__name__", "<string>"), frame.f_lineno
    if _raises(text, category, module, lineno):
        warnings.showwarning(category(text), category, frame.f_code.co_filename, lineno)
        return
    warnings.warn(text, category, stacklevel=stacklevel + 1)
