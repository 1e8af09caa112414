"""What every control law shares: the design model, the input limits, the checks of a
step's inputs, the clip to the limits, the record of a step and the open-loop replay."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ._checks import MeasurementError, ParameterError, finite
from .model import SOPDTModel

__all__ = ["Law", "StepInfo", "DEFAULT_LIMITS_MPA"]

#: Differential pressure limits [MPa]: with P0 = 0.2 MPa (Table 1) the posterior
#: muscle reaches the valve's 0.9 MPa ceiling (ITV2030 range, Section 2.1) at +0.7.
DEFAULT_LIMITS_MPA = (-0.7, 0.7)


@dataclass(slots=True)
class StepInfo:
    """Internals of the last :meth:`step`, for logging (a new one every step; slots and
    no frozen setters: a law makes one per control period).

    Parameters
    ----------
    e_k : float
        Error the surface is built on [deg].
    S_k : float
        Sliding surface [deg].
    p_hat_k : float
        Disturbance estimate [deg].
    y_pred_k : float
        Regulated output (measured, or predicted d ahead) [deg].
    u_raw : float
        Control before the limits [MPa].
    u_k : float
        Control applied [MPa].
    """

    e_k: float
    S_k: float
    p_hat_k: float
    y_pred_k: float
    u_raw: float
    u_k: float

    @property
    def saturated(self) -> bool:
        """The limits cut the control (``u_raw != u_k``)."""
        return self.u_raw != self.u_k


class Law:
    """Base of the built-in laws: checks the design model and the input limits.

    Parameters
    ----------
    model : SOPDTModel
        Design model (eq. 4); its sample time is the law's, ``ts`` [s].
    u_min, u_max : float
        Differential pressure limits [MPa], ``u_min < u_max``.
    """

    #: What messages call the law: None, its class's name (the loop's optional member).
    name: str | None = None

    def __init__(self, model: SOPDTModel, u_min: float, u_max: float) -> None:
        if not isinstance(model, SOPDTModel):
            raise ParameterError(f"model must be an SOPDTModel, got {type(model).__name__}")
        self.model = model
        self.ts = model.ts
        self.u_min = finite("u_min", u_min)
        self.u_max = finite("u_max", u_max)
        if not self.u_min < self.u_max:
            raise ParameterError(f"u_min must be < u_max, got u_min={u_min!r}, u_max={u_max!r}")
        self.last: StepInfo | None = None

    @staticmethod
    def _inputs(y_deg: float, ref_ahead_deg: float) -> tuple[float, float]:
        """The measured angle and the previewed reference as floats [deg], or
        MeasurementError naming the one that is not a finite number."""
        try:
            y = float(y_deg)
            r_next = float(ref_ahead_deg)
        except (TypeError, ValueError):
            raise MeasurementError(f"measured angle and reference must be numbers, got "
                                   f"{y_deg!r} and {ref_ahead_deg!r}") from None
        if not math.isfinite(y):
            raise MeasurementError(f"measured angle must be finite, got {y_deg!r}")
        if not math.isfinite(r_next):
            raise MeasurementError(f"reference must be finite, got {ref_ahead_deg!r}")
        return y, r_next

    def _clip(self, u_raw: float) -> float:
        """``u_raw`` within ``[u_min, u_max]`` [MPa]."""
        return min(max(u_raw, self.u_min), self.u_max)

    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        raise NotImplementedError

    def close(self) -> None:
        """Nothing to free (the loop closes every controller after a run)."""

    def run(self, y_meas, ref_ahead) -> list[float]:
        """Open-loop replay: step through paired sequences, return the inputs [MPa]."""
        return [self.step(y, r) for y, r in zip(y_meas, ref_ahead, strict=True)]
