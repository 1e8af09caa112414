"""The wheel's compiled part: pamsim's MuJoCo plugin library, nothing else.

pyproject.toml holds all of the metadata. This file only adds two steps to a wheel
build: ``build_py`` compiles ``mjcf/plugin/pam.c`` against the MuJoCo of the building
environment into ``pamsim/mjcf/plugin/`` (the place :func:`pamsim.mjcf.plugin_library`
looks first), and ``bdist_wheel`` tags the wheel for this platform
(``py3-none-<platform>``: the library is native code, Python's own ABI is not used).
An editable install compiles nothing: the library is built into the user cache on
first use. Build the wheel without build isolation, in an environment that has mujoco
(the project's own, ``pip install -e ".[dev]"``):

    pip wheel --no-deps --no-build-isolation -w dist .
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from setuptools import Distribution, setup
from setuptools.command.build_py import build_py

try:
    from setuptools.command.bdist_wheel import bdist_wheel
except ImportError:  # setuptools before 70.1
    from wheel.bdist_wheel import bdist_wheel

ROOT = Path(__file__).resolve().parent


def _fail(message: str) -> None:
    sys.stderr.write(f"error: {message}\n")
    raise SystemExit(1)


def require_mujoco() -> None:
    """Stop the build, in one line, when mujoco is not importable."""
    if importlib.util.find_spec("mujoco") is None:
        _fail("pamsim's wheel carries its MuJoCo plugin, compiled against the installed "
              "mujoco, and mujoco is not importable here: build it with `pip wheel "
              "--no-deps --no-build-isolation -w dist .` in an environment that has mujoco")


def build_plugin_into(build_lib: Path) -> Path:
    """Compile the plugin library into ``build_lib``/pamsim/mjcf/plugin; its path."""
    require_mujoco()
    sys.path.insert(0, str(ROOT))  # this checkout's pamsim, not an installed one
    try:
        from pamsim.errors import PamsimError
        from pamsim.plant import plugin
    except ImportError as exc:
        _fail(f"building the MuJoCo plugin needs pamsim's dependencies ({exc}): build the "
              f"wheel with --no-build-isolation in the project's environment")
    finally:
        sys.path.remove(str(ROOT))
    target = build_lib / "pamsim" / "mjcf" / "plugin" / plugin.library_name()
    try:
        plugin.build_plugin(target, sources=ROOT / "mjcf" / "plugin",
                            rpath=plugin.wheel_rpath())
    except (PamsimError, OSError) as exc:
        _fail(" ".join(str(exc).split()))
    import mujoco  # the building environment's: the library fits only this version

    if plugin.plugin_version(target) is None:
        _fail(f"{target} was built without its version tag")
    print(f"pamsim: built the MuJoCo plugin for MuJoCo {mujoco.mj_versionString()} "
          f"into the wheel ({target.name})")
    return target


class BuildPyWithPlugin(build_py):
    """build_py, then (for a wheel, not an editable install) the plugin library."""

    def run(self):
        wheel = not getattr(self, "editable_mode", False)
        if wheel:
            require_mujoco()  # before anything is copied: the failure is the last line
        super().run()
        if wheel:
            self._plugin = build_plugin_into(Path(self.build_lib))

    def get_outputs(self, include_bytecode=True):
        extra = [str(self._plugin)] if getattr(self, "_plugin", None) else []
        return super().get_outputs(include_bytecode) + extra


class BinaryDistribution(Distribution):
    """A distribution with native code: installed into platlib, a platform wheel."""

    def has_ext_modules(self):
        return True


class PlatformWheel(bdist_wheel):
    """A platform wheel (it carries a native library) for any Python 3."""

    def get_tag(self):
        _, _, plat = super().get_tag()
        return "py3", "none", plat


if __name__ == "__main__":
    setup(distclass=BinaryDistribution,
          cmdclass={"build_py": BuildPyWithPlugin, "bdist_wheel": PlatformWheel})
