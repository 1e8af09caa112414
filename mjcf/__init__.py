"""The rig as a MuJoCo model (installed as ``pamsim.mjcf``).

``rig.xml`` is the rig, ``scene.xml`` the rig with a floor, light and a camera that
frames it, and ``plugin/`` the MuJoCo engine plugins the rig's muscles and joint run
on. Plain MuJoCo steps the plant once the plugin library is loaded::

    import mujoco, pamsim.mjcf
    mujoco.mj_loadPluginLibrary(str(pamsim.mjcf.plugin_library()))
    model = mujoco.MjModel.from_xml_path(str(pamsim.mjcf.path("rig.xml")))
    data = mujoco.MjData(model)
    data.ctrl[:] = (0.0, 0.9e6)   # the muscles' commanded pressures [Pa]
    mujoco.mj_step(model, data)
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["path", "plugin_library"]


def path(name: str = "rig.xml") -> Path:
    """The file ``name`` of this folder (``rig.xml``, ``scene.xml``)."""
    from pamsim.errors import ConfigError
    from pamsim.resources import mjcf_dir

    root = mjcf_dir()
    target = (root / name).resolve()
    if target.parent != root.resolve() or not target.is_file():
        files = sorted(p.name for p in root.glob("*.xml"))
        raise ConfigError(f"pamsim.mjcf has no file {name!r}; it has {', '.join(files)}")
    return target


def plugin_library() -> Path:
    """Path of pamsim's MuJoCo plugin library for the installed MuJoCo (the one the
    wheel carries, or built into the cache from ``plugin/`` on first use)."""
    from pamsim.plant.plugin import plugin_library as _library

    return _library()
