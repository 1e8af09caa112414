"""Argument checks shared by the control laws."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ParameterError", "MeasurementError", "finite", "positive", "nonnegative", "in_range",
           "flag"]


class ParameterError(ValueError):
    """A parameter of a model or controller has a value it cannot take."""


class MeasurementError(ValueError):
    """A measurement handed to a controller is not a finite number."""


def finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise naming ``name`` if it is not finite."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a real number, got {value!r}") from exc
    if not math.isfinite(x):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return x


def positive(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not finite and > 0."""
    x = finite(name, value)
    if x <= 0.0:
        raise ParameterError(f"{name} must be > 0, got {value!r}")
    return x


def nonnegative(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not finite and >= 0."""
    x = finite(name, value)
    if x < 0.0:
        raise ParameterError(f"{name} must be >= 0, got {value!r}")
    return x


def in_range(name: str, value: float, lo: float, hi: float, *, lo_open: bool = False) -> float:
    """Return ``value`` as float, or raise if it is outside [lo, hi] ((lo, hi] if lo_open)."""
    x = finite(name, value)
    if (x <= lo if lo_open else x < lo) or x > hi:
        left = "(" if lo_open else "["
        raise ParameterError(f"{name} must be in {left}{lo}, {hi}], got {value!r}")
    return x


def flag(name: str, value) -> bool:
    """Return ``value`` if it is a bool (numpy's too), or raise naming ``name``."""
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name} must be True or False, got {value!r}")
    return bool(value)
