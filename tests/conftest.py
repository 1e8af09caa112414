"""Shared test configuration."""

from __future__ import annotations

import atexit
import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest

#: Files the tests use as data (stand-in packages, user laws, FMU sources), not test
#: modules: their doctests are not collected, which would import them into the test
#: process (a stand-in ``nidaqmx`` there would shadow the real one).
collect_ignore_glob = ["data/*"]


def _rerun_analytics_off() -> Path:
    """Point rerun at a throw-away config that has analytics disabled.

    rerun 0.41 reads no environment variable that turns analytics off (there is
    only FORCE_RERUN_ANALYTICS, which forces them on; the viewer also skips them
    when CI is set). Its CLI and viewer read ``$XDG_CONFIG_HOME/rerun/analytics.json``
    (Linux), which ``rerun analytics disable`` writes; this is that file, in a
    temporary folder, so the tests neither send anything nor touch the user's
    own configuration. The Python SDK logging to a file starts no analytics.
    """
    root = Path(tempfile.mkdtemp(prefix="pamsim-test-xdg-"))
    atexit.register(shutil.rmtree, root, ignore_errors=True)
    cfg = root / "rerun" / "analytics.json"
    cfg.parent.mkdir(parents=True)
    cfg.write_text(json.dumps({
        "analytics_enabled": False,
        "analytics_id": "pamsim-tests",
        "metadata": {},
        "config_file_path": str(cfg),
        "data_dir_path": str(root / "rerun-data" / "analytics"),
    }))
    os.environ["XDG_CONFIG_HOME"] = str(root)
    return cfg


#: The analytics config every rerun process started by the tests reads.
RERUN_ANALYTICS_CONFIG = _rerun_analytics_off()


def have_cc() -> bool:
    """A C compiler is installed (the FMU tests skip without one)."""
    from pamsim.fmi.build import find_compiler

    try:
        find_compiler()
    except Exception:  # noqa: BLE001 - any failure means no compiler
        return False
    return True


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """All four controller FMUs (DFISMC/DSMC x FMI 2/3), built once, with the compiler
    output."""
    if not have_cc():
        pytest.skip("no C compiler")
    from concurrent.futures import ThreadPoolExecutor

    from pamsim.fmi.build import build_fmu
    from pamsim.fmi.description import CONTROLLERS, FMI_VERSIONS

    out = tmp_path_factory.mktemp("fmus")
    log: list[dict] = []
    keys = [(c, v) for v in FMI_VERSIONS for c in CONTROLLERS]
    with ThreadPoolExecutor(max_workers=2) as pool:  # the compilers run as subprocesses
        futures = {key: pool.submit(build_fmu, out / f"fmi{key[1]}", key[0], key[1], log=log)
                   for key in keys}
        paths = {key: f.result() for key, f in futures.items()}
    return {"paths": paths, "log": log, "dir": out}


@pytest.fixture(scope="session")
def rig_built(tmp_path_factory):
    """PAMRig.fmu in FMI 2 and FMI 3, built once, with the compiler output."""
    if not have_cc():
        pytest.skip("no C compiler")
    from concurrent.futures import ThreadPoolExecutor

    from pamsim.fmi.rig_build import build_rig_fmu

    out = tmp_path_factory.mktemp("rig-fmus")
    log: list[dict] = []
    with ThreadPoolExecutor(max_workers=2) as pool:
        # linux64 only: the win64 rig fetches MuJoCo for Windows (tests/test_fmu_win64.py)
        futures = {v: pool.submit(build_rig_fmu, out / f"fmi{v}", v, platforms=("linux64",),
                                  log=log) for v in (2, 3)}
        paths = {v: f.result() for v, f in futures.items()}
    return {"paths": paths, "log": log, "dir": out}
