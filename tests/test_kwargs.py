"""Unknown keywords are refused everywhere, naming the keyword (as python-control's
kwargs test holds its functions to).

Every public function or method that takes ``**kwargs`` is found by walking the
packages, and each must have a case here that calls it with a keyword it does not
know: a function added with ``**kwargs`` and no case fails the first test.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import controllers
import pamsim
from controllers import PAPER_MODEL, ParameterError
from pamsim.errors import ConfigError

UNKNOWN = "no_such_keyword"


def _public_var_keyword_callables() -> set[str]:
    found = set()
    for pkg in (pamsim, controllers):
        names = [pkg.__name__] + [i.name for i in pkgutil.walk_packages(
            pkg.__path__, pkg.__name__ + ".") if not i.name.endswith("__main__")]
        for module_name in names:
            module = importlib.import_module(module_name)
            for name in getattr(module, "__all__", ()):
                obj = getattr(module, name, None)
                if getattr(obj, "__module__", None) != module_name:
                    continue  # re-exported: checked where it is defined
                if inspect.isfunction(obj):
                    members = [(name, obj)]
                elif inspect.isclass(obj):
                    members = [(f"{name}.{k}", v) for k, v in vars(obj).items()
                               if inspect.isfunction(v)
                               and (not k.startswith("_") or k in ("__init__", "__call__"))]
                else:
                    continue
                for label, fn in members:
                    if any(p.kind is p.VAR_KEYWORD
                           for p in inspect.signature(fn).parameters.values()):
                        found.add(f"{module_name}.{label}")
    return found


def _track():
    pamsim.track("sine-0.5hz", plant="linear", cycles=1, **{UNKNOWN: 1})


def _factory():
    from pamsim.plant.factory import PlantFactory

    PlantFactory("linear")(**{UNKNOWN: 1})


def _make_plant():
    from pamsim.plant.factory import make_plant

    make_plant("linear", **{UNKNOWN: 1})


def _load_record(tmp_path):
    from pamsim.calibration.record_fit import load_record

    path = tmp_path / "r.csv"
    path.write_text("t,u,y\n0,0,0\n0.005,0,0\n")
    load_record(path, **{UNKNOWN: 1})


def _read_record(tmp_path):
    from pamsim.identification.data import read_record

    path = tmp_path / "r.csv"
    path.write_text("t,u,y\n0,0,0\n0.005,0,0\n")
    read_record(path, **{UNKNOWN: 1})


def _identify_data(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("t,u,y\n0,0,0\n0.005,0,0\n")
    pamsim.identify_data(path, **{UNKNOWN: 1})


def _fit_plant_data(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("t,u,y\n0,0,0\n0.005,0,0\n")
    pamsim.fit_plant_data([path], tmp_path / "p.toml", **{UNKNOWN: 1})


def _replace():
    PAPER_MODEL.replace(**{UNKNOWN: 1.0})


def _controller():
    from pamsim.isolation import controller

    controller("dfismc", PAPER_MODEL, **{UNKNOWN: 1})


def _isolated():
    from pamsim.isolation import IsolatedController

    IsolatedController("python:controllers:DSMC", PAPER_MODEL, **{UNKNOWN: 1})


def _fmu_controller(built):
    from pamsim.fmi.controller import FMUController

    FMUController(built["paths"][("dfismc", 2)], PAPER_MODEL, **{UNKNOWN: 1})


#: Every public callable with ``**kwargs`` -> the call that gives it an unknown keyword.
CASES = {
    "pamsim.studies.track.track": _track,
    "pamsim.plant.factory.PlantFactory.__call__": _factory,
    "pamsim.plant.factory.make_plant": _make_plant,
    "pamsim.calibration.record_fit.load_record": _load_record,
    "pamsim.identification.data.read_record": _read_record,
    "pamsim.identification.runner.identify_data": _identify_data,
    "pamsim.calibration.data_fit.fit_plant_data": _fit_plant_data,
    "controllers.model.SOPDTModel.replace": _replace,
    "pamsim.isolation.controller": _controller,
    "pamsim.isolation.IsolatedController.__init__": _isolated,
    "pamsim.fmi.controller.FMUController.__init__": _fmu_controller,
}


def test_every_public_callable_with_kwargs_has_a_case():
    assert _public_var_keyword_callables() == set(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_an_unknown_keyword_is_refused_by_name(name, request):
    case = CASES[name]
    args = [request.getfixturevalue(a) for a in inspect.signature(case).parameters]
    with pytest.raises((TypeError, ConfigError, ParameterError), match=UNKNOWN):
        case(*args)
