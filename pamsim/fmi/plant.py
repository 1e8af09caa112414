"""The rig FMU (PAMRig.fmu) behind the interface of :class:`pamsim.plant.Plant`.

:class:`FMUPlant` steps the FMU once per control period through fmpy's low-level API
(fmpy is the master): ``reset``, ``step(dP, tau_ext)``, ``measure``, ``state``.
:class:`FMUPlantIO` is the loop's actuator over it; it hands the loop's differential
pressure to the FMU, which splits it by eq. 3 itself. With both FMUs
(``pamsim track --plant fmu:PATH --controller fmu:PATH``) the run is a co-simulation
of two FMUs with fmpy as the master, in the order of docs/fmu.md.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from ..errors import ConfigError
from ..fmu_sources import rig_variables
from ..loop import SimIO
from ..plant.factory import DEFAULT_SEED
from ..plant.mujoco_plant import STATE_KEYS
from ..plant.params import PlantParams
from ..pressure import split
from .rig_description import MODEL_FILE as _MODEL_FILE
from .slave import FMUError, Slave

__all__ = ["FMUPlant", "FMUPlantIO", "RIG_IDENTIFIER", "FMU_PLANT_PREFIX"]

#: Model identifier of the rig FMU.
RIG_IDENTIFIER = rig_variables.MODEL_NAME
#: Prefix of a plant given as an FMU file.
FMU_PLANT_PREFIX = "fmu:"
#: The output that carries each state key (the rig's variable table).
_OUTPUT_OF_STATE = {v["state"]: v["name"] for v in rig_variables.RUN_VARIABLES if v.get("state")}


def _plant_values(params: PlantParams) -> dict:
    """FMU parameter values of a PlantParams (tuple fields element by element)."""
    out = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if isinstance(value, tuple):
            out.update({f"{f.name}_{i + 1}": v for i, v in enumerate(value)})
        else:
            out[f.name] = value
    return out


class FMUPlant:
    """PAMRig.fmu as a plant.

    Parameters
    ----------
    fmu_path : path-like
        ``PAMRig.fmu`` (FMI 2 or 3, built by ``pamsim fmu build --plant``).
    load_kg : float
        Mass at the load site [kg].
    p0_mpa : float, optional
        Nominal pressure of eq. 3 [MPa]; None keeps the FMU's start value.
    seed : int, optional
        Seed of the potentiometer noise.
    sensor_noise : bool
        Model the potentiometer's noise and the ADC's quantisation, or return the true
        angle.
    params : PlantParams, optional
        Plant parameters to set; the fields compiled into the FMU's model must keep
        their built values (the FMU refuses others, naming the field).
    unzip_dir : path-like, optional
        An extracted copy of the FMU to use (instances sharing one binary).

    Notes
    -----
    :meth:`measure` returns the ``y`` of the last step (the FMU samples the
    potentiometer once per step, like :meth:`Plant.step` does); the noise is the FMU's
    own generator, with the Python plant's distribution but not its sequence.
    """

    def __init__(self, fmu_path, load_kg: float = 0.0, p0_mpa: float | None = None,
                 seed: int | None = DEFAULT_SEED, sensor_noise: bool = True,
                 params: PlantParams | None = None, unzip_dir=None) -> None:
        self.fmu_path = Path(fmu_path)
        self._slave = Slave(self.fmu_path, (RIG_IDENTIFIER,), "the pamsim rig FMU",
                            unzip_dir=unzip_dir)
        starts = {v.name: v.start for v in self._slave.md.modelVariables}
        self.ts = float(starts["ts"])
        self.p_max_mpa = float(starts["p_max_mpa"])
        self.load_kg = float(load_kg)
        self.p0_mpa = float(starts["P0"]) if p0_mpa is None else float(p0_mpa)
        self.seed = seed
        self.sensor_noise = bool(sensor_noise)
        self.params = params
        self._settings = {"load_kg": self.load_kg, "P0": self.p0_mpa,
                          "seed": 0 if seed is None else int(seed),
                          "sensor_noise": self.sensor_noise,
                          **(_plant_values(params) if params is not None else {})}
        self._names = ["y", *(_OUTPUT_OF_STATE[k] for k in STATE_KEYS)]
        self._started = False
        self._mjb = (self._slave.unzip_dir / "resources" / _MODEL_FILE).read_bytes()
        try:
            self._io = self._slave.real_exchange(("dP", "tau_ext"), self._names, self.ts,
                                                 input_error=ConfigError)
            self.reset()
        except Exception:
            self.close()
            raise

    # -- the plant interface ---------------------------------------------------------------
    def reset(self, theta0_deg: float = 0.0) -> float:
        """Rest at ``theta0_deg`` with both muscles at P0 (fmiReset, then initialise);
        the measured angle [deg]."""
        theta0 = float(theta0_deg)
        if not math.isfinite(theta0):
            raise ConfigError(f"theta0 must be a finite number deg, got {theta0_deg!r}")
        slave = self._slave
        if self._started:
            slave.reset()
        self._started = True
        slave.initialize({**self._settings, "theta0": theta0}, error=ConfigError)
        self._io.k = 0
        self._out = self._io.outputs()  # the array every step fills again
        return self._out[0]

    def step(self, delta_p_mpa: float, tau_ext: float = 0.0) -> float:
        """One doStep of ``ts`` with ``dP`` [MPa] and ``tau_ext`` [N m]; measured angle [deg]."""
        if self._slave.closed:
            raise FMUError(f"{RIG_IDENTIFIER}.fmu is closed")
        return self._io.step(delta_p_mpa, tau_ext)[0]

    def step_pressures(self, p_a_mpa: float, p_p_mpa: float, tau_ext: float = 0.0) -> float:
        """Both pressures, as :meth:`Plant.step_pressures`: the FMU takes dP, so the pair
        must be eq. 3 of some dP with this P0 (ConfigError otherwise)."""
        for dp in (p_p_mpa - self.p0_mpa, self.p0_mpa - p_a_mpa):
            if split(dp, self.p0_mpa, self.p_max_mpa) == (p_a_mpa, p_p_mpa):
                return self.step(dp, tau_ext)
        raise ConfigError(f"{RIG_IDENTIFIER}.fmu takes a differential pressure: P_A = "
                          f"{p_a_mpa!r}, P_P = {p_p_mpa!r} MPa are not eq. 3 of one dP with "
                          f"P0 = {self.p0_mpa!r} MPa")

    def measure(self) -> float:
        """The measured angle of the last step [deg]."""
        return self._out[0]

    @property
    def time_s(self) -> float:
        """Simulated time ``k ts`` [s] from the step counter."""
        return self._io.k * self.ts

    @property
    def state(self) -> dict[str, float]:
        """The FMU's outputs under the keys of :data:`pamsim.plant.STATE_KEYS`."""
        return dict(zip(STATE_KEYS, self._out[1:], strict=True))

    @property
    def model(self):
        """The rig's compiled MjModel from the FMU's resources/ (for the 3D scene; the
        load body keeps the mass it was compiled with)."""
        import mujoco  # heavy: kept off the import path of pamsim

        return mujoco.MjModel.from_binary_path(_MODEL_FILE, {_MODEL_FILE: self._mjb})

    def close(self) -> None:
        """Free the instance and delete the extracted FMU (idempotent)."""
        slave = getattr(self, "_slave", None)
        if slave is not None:
            slave.close()

    def __enter__(self) -> FMUPlant:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"FMUPlant({str(self.fmu_path)!r}, FMI {self._slave.fmi_version}, "
                f"load {self.load_kg:g} kg)")


class FMUPlantIO(SimIO):
    """The loop's actuator over an :class:`FMUPlant`: the loop's dP goes to the FMU,
    which splits it by eq. 3 (:func:`pamsim.loop.run_loop` prefers
    :meth:`write_differential`); ``torque(k, state)`` [N m], if given, is the external
    torque for period k from the plant's state before it."""

    def __init__(self, plant: FMUPlant, theta0_deg: float = 0.0, torque=None) -> None:
        super().__init__(plant, theta0_deg)
        self.torque = torque
        self._k = 0

    def write_differential(self, delta_p_mpa: float) -> None:
        tau = 0.0 if self.torque is None else float(self.torque(self._k, self.plant.state))
        self._y = self.plant.step(delta_p_mpa, tau)
        self._k += 1

    def close(self) -> None:
        pass  # the plant stays open for its state and model; its owner closes it
