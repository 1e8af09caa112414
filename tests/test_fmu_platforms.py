"""Choosing the platforms of a build (pamsim.fmi.platforms): names, defaults, what is missing.

The win64 binaries themselves run under wine in tests/test_fmu_win64.py (CI's own step).
"""

from __future__ import annotations

import shutil
import zipfile

import pytest

from pamsim.errors import ConfigError
from pamsim.fmi.platforms import (
    MINGW,
    FMUBuildError,
    choose_platforms,
    parse_platforms,
    windows_mujoco,
)

HAVE_MINGW = all(shutil.which(t) for t in (MINGW, "x86_64-w64-mingw32-objdump",
                                            "x86_64-w64-mingw32-dlltool"))


def test_platform_names_are_checked():
    assert parse_platforms("linux64, win64,linux64") == ("linux64", "win64")
    for bad in ("mac", "", "linux64,darwin64"):
        with pytest.raises(ConfigError, match="--platform must be a comma-separated list of "
                                              "linux64, win64"):
            parse_platforms(bad)


def test_a_platform_asked_for_without_its_tools_names_them(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))  # no cross compiler on this PATH
    with pytest.raises(FMUBuildError, match=f"win64 binaries need the mingw-w64 cross "
                                            f"compiler: {MINGW}.* not found"):
        choose_platforms("linux64,win64")
    assert choose_platforms(None) == ("linux64",)  # the default builds what it can
    assert choose_platforms(None, rig=True) == ("linux64",)


def test_the_cli_refuses_an_unknown_platform(capsys):
    from pamsim.cli import main

    assert main(["fmu", "build", "--platform", "mac"]) == 2
    assert "--platform must be a comma-separated list" in capsys.readouterr().err
    assert main(["fmu", "build", "--native", "--platform", "win64"]) == 2


@pytest.mark.skipif(not HAVE_MINGW, reason="no mingw-w64 cross compiler installed")
def test_mujoco_for_windows_that_cannot_be_fetched_is_a_clear_error(monkeypatch, tmp_path):
    """pip cannot reach an index (one on localhost that refuses): the error names the
    wheel, the version and the way out, and nothing half-made stays in the cache."""
    monkeypatch.setenv("PAMSIM_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("PIP_INDEX_URL", "http://127.0.0.1:9/simple")
    monkeypatch.setenv("PIP_RETRIES", "0")
    monkeypatch.setenv("PIP_TIMEOUT", "2")
    monkeypatch.setenv("PIP_NO_CACHE_DIR", "1")
    monkeypatch.setenv("PIP_FIND_LINKS", "")
    with pytest.raises(FMUBuildError, match=r"MuJoCo 4\.9\.9's Windows library \(mujoco\.dll, "
                                            r"in PyPI's mujoco-core 4\.9\.9 wheel for "
                                            r"win_amd64\) cannot be fetched.*--platform "
                                            r"linux64"):
        windows_mujoco("4.9.9")
    assert not (tmp_path / "mujoco-win64" / "4.9.9").exists()
    from pamsim.fmi.platforms import PlatformSkipped

    with pytest.warns(PlatformSkipped, match="no win64 binary of the rig"):
        assert choose_platforms(None, rig=True) == ("linux64",)


@pytest.mark.skipif(not HAVE_MINGW, reason="no mingw-w64 cross compiler installed")
def test_controllers_get_both_binaries_by_default(built):
    for (controller, version), path in built["paths"].items():
        with zipfile.ZipFile(path) as zf:
            folders = {n.split("/")[1] for n in zf.namelist() if n.startswith("binaries/")}
        assert folders == ({"linux64", "win64"} if version == 2
                           else {"x86_64-linux", "x86_64-windows"}), (controller, version)
