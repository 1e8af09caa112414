"""Any communication step size, and the ModelStructure, of pamsim's FMUs (fmu/instance.c).

The FMUs are sampled-data systems: a communication step runs the law (or the rig's
period) once for each sample instant start + n ts it reaches, on the inputs as they
were at the step's start, and holds the outputs in between. These tests step the FMUs
through fmpy on grids of ts/2, 3 ts, an irregular grid (with a master's summed time
and its hair-short clipped last step) and a stop time that is not a multiple of ts,
and compare the outputs with a run at the fixed step ts that sees the same inputs.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from controllers import PAPER_MODEL

pytestmark = pytest.mark.fmu

TS = PAPER_MODEL.ts
#: A communication point this close to a sample instant is that instant (instance.h).
GRID_TOL = 1e-6 * TS
#: What each model gets and gives, and when a sample's result shows: right after its
#: instant (the controllers) or one period later (the rig).
MODELS = {
    "DFISMC": {"inputs": ("y", "r_ahead"), "outputs": ("dP", "S", "e", "p_hat", "y_pred"),
               "delay": 0, "params": {"period": 0.5}},
    "PAMRig": {"inputs": ("dP", "tau_ext"), "outputs": ("y", "theta", "omega", "P_A", "F_A"),
               "delay": 1, "params": {}},
}


def _inputs(model: str, t: float) -> list[float]:
    if model == "PAMRig":
        return [0.3 * math.sin(2 * math.pi * 0.7 * t) + 0.2 * (t > 0.4), 0.5 * math.cos(3 * t)]
    return [10 * math.sin(2 * math.pi * 0.9 * t), 20 * math.sin(2 * math.pi * 0.5 * t + 0.6)]


class Stepper:
    """One instance through fmpy's FMU2Slave / FMU3Slave."""

    def __init__(self, path, model: str) -> None:
        import fmpy

        md = fmpy.read_model_description(str(path))
        self.version = int(md.fmiVersion[0])
        self.dir = fmpy.extract(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        cls = fmpy.fmi2.FMU2Slave if self.version == 2 else fmpy.fmi3.FMU3Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=self.dir,
                       modelIdentifier=md.coSimulation.modelIdentifier, instanceName=model)
        self.fmu.instantiate()
        spec = MODELS[model]
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        for name, value in spec["params"].items():
            self.set([name], [value])
        self.fmu.exitInitializationMode()
        self.inputs, self.outputs = spec["inputs"], spec["outputs"]

    def set(self, names, values) -> None:
        refs = [self.vr[n] for n in names]
        (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(refs, list(values))

    def get(self, names=None) -> list[float]:
        refs = [self.vr[n] for n in (names or self.outputs)]
        return (self.fmu.getReal if self.version == 2 else self.fmu.getFloat64)(refs)

    def run(self, grid, model: str, input_times=None) -> list[list[float]]:
        """Step from grid[i] to grid[i + 1] with the inputs of ``input_times[i]`` (default:
        the grid point); the outputs at each grid point (the first: before any step)."""
        input_times = grid if input_times is None else input_times
        out = [self.get()]
        for i in range(len(grid) - 1):
            self.set(self.inputs, _inputs(model, input_times[i]))
            self.fmu.doStep(grid[i], grid[i + 1] - grid[i])
            out.append(self.get())
        return out

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def _fixed_run(path, model: str, grid, n: int) -> np.ndarray:
    """The run at the fixed step ts over n samples, each on the inputs that ``grid``'s
    master had set when that instant passed (its last point at or before it)."""
    times = np.asarray(grid)
    held = [times[np.searchsorted(times, k * TS + GRID_TOL, side="right") - 1]
            for k in range(n)]
    fixed = Stepper(path, model)
    try:
        return np.array(fixed.run([k * TS for k in range(n + 1)], model, held))
    finally:
        fixed.close()


def _compare(path, model: str, grid) -> int:
    """Outputs on ``grid`` against the fixed-step run: at every point they are those of
    the last sample whose result is due there. Returns the number of grid points."""
    variable = Stepper(path, model)
    try:
        got = np.array(variable.run(grid, model))
    finally:
        variable.close()
    n = int(math.ceil(grid[-1] / TS)) + 1
    want = _fixed_run(path, model, grid, n)
    delay = MODELS[model]["delay"]
    for tau, row in zip(grid, got, strict=True):
        # samples computed by tau: instants before it (delay 0), or whose period has
        # ended by it (delay 1); row m of the fixed run is after m samples
        m = (math.ceil((tau - GRID_TOL) / TS) if delay == 0
             else math.floor((tau + GRID_TOL) / TS))
        assert np.array_equal(row, want[m]), (model, tau, m, row, want[m])
    assert np.ptp(got[:, 0]) > 0.1  # the inputs move the outputs
    return len(grid)


def _summed(steps) -> list[float]:
    """A master's time grid as a running sum (t += h), with its rounding."""
    out = [0.0]
    for h in steps:
        out.append(out[-1] + h)
    return out


GRIDS = {
    "half": [k * TS / 2 for k in range(241)],
    "triple": [k * 3 * TS for k in range(41)],
    # every kind at once: on and off the sample grid, several samples per step, a step
    # shorter than the tolerance, and the master's summed time
    "irregular": _summed([0.3 * TS, 0.7 * TS, 2 * TS, TS, 1e-17, 1.7 * TS, 0.3 * TS,
                          4 * TS, 0.5 * TS, 0.25 * TS, 0.25 * TS] * 6),
    # 10 steps of ts summed fall a hair short of 0.05 s; the master's last step makes it up
    "summed": _summed([TS] * 10 + [6.9e-18] + [TS] * 30),
    # a stop time that is not a multiple of ts: the last step is clipped
    "stop": [k * TS for k in range(101)] + [0.5025],
}


@pytest.mark.parametrize("grid", GRIDS)
@pytest.mark.parametrize("version", (2, 3))
def test_any_step_size_gives_the_fixed_step_outputs(built, version, grid):
    assert _compare(built["paths"]["dfismc", version], "DFISMC", GRIDS[grid]) > 20


@pytest.mark.parametrize("grid", ("half", "triple", "irregular", "stop"))
def test_the_rig_takes_any_step_size_too(rig_built, grid):
    assert _compare(rig_built["paths"][3 if grid == "triple" else 2], "PAMRig",
                    GRIDS[grid]) > 20


def test_a_step_shorter_than_the_tolerance_does_nothing_and_time_advances(built):
    s = Stepper(built["paths"]["dsmc", 3], "DFISMC")
    try:
        for k in range(10):
            s.set(s.inputs, [1.0, 5.0])
            s.fmu.doStep(k * TS, TS)
        before = s.get()
        t = sum([TS] * 10)  # 0.049999999999999996: short of the instant 0.05
        s.set(s.inputs, [100.0, -100.0])
        s.fmu.doStep(t, 0.05 - t)
        assert s.get() == before
        assert s.get(["time"]) == [0.05]
        s.fmu.doStep(0.05, TS)  # the instant 0.05 runs now, on the new inputs
        assert s.get() != before
    finally:
        s.close()


@pytest.mark.parametrize("version", (2, 3))
def test_simulate_fmu_to_a_stop_time_off_the_grid(built, version):
    """fmpy's own master with the FMU's default step, to 1.0025 s: its last step is
    clipped to 2.5 ms, and the samples equal those of the run to 1 s."""
    from fmpy import simulate_fmu

    path = str(built["paths"]["dfismc", version])
    t = np.arange(0, 1.01, TS)
    table = np.array([(x, *_inputs("DFISMC", x)) for x in t],
                     dtype=[("time", float), ("y", float), ("r_ahead", float)])
    off = simulate_fmu(path, stop_time=1.0025, input=table, output=["dP", "S"])
    on = simulate_fmu(path, stop_time=1.0, input=table, output=["dP", "S"])
    assert off["time"][-1] == 1.0025 and on.size == 201 and off.size == 202
    assert np.array_equal(off["dP"][:201], on["dP"])
    assert off["dP"][-1] != off["dP"][-2]  # the instant 1.0 ran in the clipped step


# -- ModelStructure ------------------------------------------------------------------------


def _structure(path):
    import fmpy

    md = fmpy.read_model_description(str(path))
    by_name = {v.name: v for v in md.modelVariables}
    outputs = {u.variable.name: u for u in md.outputs}
    initial = {u.variable.name: u for u in md.initialUnknowns}
    return md, by_name, outputs, initial


@pytest.mark.parametrize("version", (2, 3))
def test_model_structure_of_the_controllers(built, version):
    """No output depends on an input at a communication point (u_k shows after the step
    that computed it from y_k and r_ahead); the initial unknowns depend on the parameters
    of variables.INITIAL_DEPENDENCIES only, never on an input."""
    from pamsim.fmi.description import variable_table

    deps = variable_table().INITIAL_DEPENDENCIES
    md, by_name, outputs, initial = _structure(built["paths"]["dfismc", version])
    assert set(outputs) == {n for n, v in by_name.items() if v.causality == "output"}
    for u in outputs.values():
        assert u.dependencies == [] and u.dependenciesKind == []
    assert set(initial) == set(outputs) | {"preview"}
    for name, u in initial.items():
        assert sorted(v.name for v in u.dependencies) == sorted(deps.get(name, ())), name
        assert u.dependenciesKind == ["dependent"] * len(u.dependencies)


def _initial_outputs(path, values: dict) -> dict:
    from pamsim.fmi.slave import Slave

    slave = Slave(path, ("DFISMC", "DSMC"), "a controller")
    try:
        slave.initialize(values)
        names = [n for n, v in slave.vars.items() if v.causality == "output"]
        out = dict(zip(names, slave.fmu.getReal([slave.vr(n) for n in names]), strict=True))
        out["preview"] = slave.get_int("preview")
        return out
    finally:
        slave.close()


def test_initial_dependencies_are_what_the_fmu_does(built):
    """Changing each parameter changes exactly the initial unknowns said to depend on it."""
    from pamsim.fmi.description import variable_table

    deps = variable_table().INITIAL_DEPENDENCIES
    path = built["paths"]["dfismc", 2]
    base = _initial_outputs(path, {})
    changed = {"a1": -1.8, "a2": 0.82, "b1": 0.09, "b2": 0.085, "d": 3, "ts": 0.01,
               "alpha": 0.5, "K_I": 0.05, "memory": 0.5, "u_min": -0.5, "u_max": 0.6,
               "P0": 0.3, "variant": 1, "reach": 0.5, "beta": 0.5, "predictor": 1,
               "period": 2.0, "learn": 0.8, "disturbance_observer": False}
    # a parameter that only some variants take is changed from a base that takes it
    context = {"disturbance_observer": {"variant": 0}}
    import fmpy

    params = {v.name for v in fmpy.read_model_description(str(path)).modelVariables
              if v.causality == "parameter"}
    assert set(changed) == params  # a new parameter needs a value here and its dependencies
    for param, value in changed.items():
        start = context.get(param, {})
        before = _initial_outputs(path, start) if start else base
        now = _initial_outputs(path, {**start, param: value})
        moved = {n for n in before if now[n] != before[n]}
        said = {n for n, names in deps.items() if param in names}
        assert moved == said, (param, moved, said)


@pytest.mark.parametrize("version", (2, 3))
def test_model_structure_of_the_rig(rig_built, version):
    """The rig's outputs are the state at the end of the step: no direct dependency on
    dP or tau_ext; initially they follow the parameters (every one is listed)."""
    md, by_name, outputs, initial = _structure(rig_built["paths"][version])
    params = {n for n, v in by_name.items() if v.causality == "parameter"}
    for u in outputs.values():
        assert u.dependencies == [] and u.dependenciesKind == []
    assert set(initial) == set(outputs)
    for u in initial.values():
        assert {v.name for v in u.dependencies} == params
        assert not {"dP", "tau_ext"} & {v.name for v in u.dependencies}
