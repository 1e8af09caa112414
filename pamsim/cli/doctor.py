"""``pamsim doctor``: what this machine gives pamsim (versions, the MuJoCo plugin, the C
compiler, an FMU build, NI-DAQmx, rerun).

:func:`diagnose` looks, changes nothing outside a temporary folder, and never
contacts the network: package versions come from their installed metadata,
rerun's analytics setting from its configuration file. ``problems`` lists what
stops one of pamsim's own commands; ``notes`` what only matters for some uses
(the real rig, the viewer).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from importlib import metadata, util
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import ConfigError, PamsimError
from ..fmi.build import build_fmu, find_compiler
from ..fmi.description import CONTROLLERS, FMI_VERSIONS
from ..plant.plugin import plugin_status
from ..recording.files import rerun_disabled
from ..resources import fmu_source_dir, mjcf_dir
from .common import print_json

__all__ = ["register", "run", "diagnose", "text_report", "rerun_config_file", "PACKAGES",
           "DOCTOR_KEYS"]

#: Distributions reported, by the module they install: required ones first, then the
#: optional extras (``rig``: nidaqmx, ``cluster``: distributed).
PACKAGES = {"numpy": "numpy", "scipy": "scipy", "mujoco": "mujoco", "fmpy": "fmpy",
            "rerun-sdk": "rerun", "matplotlib": "matplotlib", "npTDMS": "nptdms",
            "pyarrow": "pyarrow", "nidaqmx": "nidaqmx", "distributed": "distributed"}
#: Optional distributions: missing is a note, not a problem.
OPTIONAL = ("nidaqmx", "distributed")
#: Keys of the ``pamsim doctor --json`` document.
DOCTOR_KEYS = ("pamsim", "python", "platform", "packages", "resources", "mujoco_plugin",
               "compiler", "fmu_builds", "nidaqmx", "rerun_analytics", "problems", "notes")


def _packages(problems: list[str], notes: list[str]) -> dict[str, str | None]:
    out: dict[str, str | None] = {}
    for dist, module in PACKAGES.items():
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
        if out[dist] is None or util.find_spec(module) is None:
            out[dist] = None
            where = notes if dist in OPTIONAL else problems
            extra = {"nidaqmx": " (pip install 'pamsim[rig]')",
                     "distributed": " (pip install 'pamsim[cluster]')"}.get(dist, "")
            where.append(f"{dist} is not installed{extra}")
    return out


def _resources(problems: list[str]) -> dict[str, str | None]:
    out: dict[str, str | None] = {}
    for name, find in (("mjcf", mjcf_dir), ("fmu_sources", fmu_source_dir)):
        try:
            out[name] = str(find())
        except ConfigError as exc:
            out[name] = None
            problems.append(str(exc))
    return out


def _mujoco_plugin(problems: list[str], notes: list[str], have_cc: bool) -> dict[str, Any]:
    """The MuJoCo plugin library the plant would load, looked at, not built or loaded."""
    try:
        out = plugin_status()
    except (PamsimError, ImportError, OSError) as exc:  # no mujoco: a problem said above
        return {"path": None, "source": "missing", "mujoco_version": None, "abi": None,
                "installed_mujoco": None, "ok": False, "error": " ".join(str(exc).split())}
    if out["error"]:
        problems.append(out["error"])
    elif out["source"] == "missing" and have_cc:
        notes.append(f"the MuJoCo plugin is built into {out['path']} on first use "
                     f"(a few seconds)")
    elif out["source"] == "missing":
        problems.append(f"the MuJoCo plugin is not built ({out['path']}) and there is no C "
                        f"compiler to build it: install pamsim from its wheel, which "
                        f"carries it, or a C compiler")
    return out


def _compiler(problems: list[str]) -> dict[str, str | None]:
    try:
        cc = find_compiler()
    except PamsimError as exc:
        problems.append(f"{exc}: pamsim fmu build needs one (e.g. apt install gcc)")
        return {"name": None, "path": None, "version": None}
    try:
        proc = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=10,
                              check=False)
        first = (proc.stdout or proc.stderr).strip().splitlines()
        ver = first[0] if first else None
    except (OSError, subprocess.TimeoutExpired):
        ver = None
    return {"name": cc, "path": shutil.which(cc), "version": ver}


def _fmu_builds(problems: list[str]) -> list[dict[str, Any]]:
    """Build every controller FMU, both FMI versions, into a temporary folder."""
    out = []
    with tempfile.TemporaryDirectory(prefix="pamsim-doctor-") as tmp:
        for version in FMI_VERSIONS:
            for controller in CONTROLLERS:
                t0 = time.perf_counter()
                try:
                    build_fmu(Path(tmp) / f"fmi{version}", controller, version)
                    error = ""
                except (PamsimError, OSError) as exc:
                    error = str(exc).strip().splitlines()[0] if str(exc).strip() else repr(exc)
                    problems.append(f"{controller} FMI {version} FMU does not build: {error}")
                out.append({"controller": controller, "fmi": version, "ok": not error,
                            "error": error, "seconds": round(time.perf_counter() - t0, 2)})
    return out


def _nidaqmx(installed: bool, notes: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {"package": installed, "driver": None, "devices": []}
    if not installed:
        return out
    try:
        import nidaqmx.system  # the rig extra, heavy: imported on use

        system = nidaqmx.system.System.local()
        v = system.driver_version
        out["driver"] = f"{v.major_version}.{v.minor_version}.{v.update_version}"
        out["devices"] = [f"{d.name} ({d.product_type})" for d in system.devices]
    except Exception as exc:  # noqa: BLE001 - DaqNotFoundError and kin: report, go on
        kind = type(exc).__name__
        if kind == "DaqNotFoundError":
            notes.append("NI-DAQmx (the driver) is not installed: pamsim rig run needs it, "
                         "--dry-run does not")
        else:
            notes.append(f"NI-DAQmx did not answer: {kind}: {exc}")
        return out
    if not out["devices"]:
        notes.append("NI-DAQmx sees no device: is the chassis connected and powered?")
    return out


def rerun_config_file() -> Path:
    """Where rerun's viewer and CLI read their analytics setting (``analytics.json``)."""
    if sys.platform == "darwin":
        base = Path.home() / "Library" / "Application Support" / "rerun"
    elif sys.platform == "win32":
        base = Path(os.environ.get("APPDATA", Path.home())) / "rerun" / "config"
    else:
        xdg = os.environ.get("XDG_CONFIG_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".config") / "rerun"
    return base / "analytics.json"


def _rerun_analytics(notes: list[str]) -> dict[str, Any]:
    """rerun's analytics setting, from its file (rerun's default is on)."""
    path = rerun_config_file()
    enabled, source = True, "default (no configuration file)"
    try:
        doc = json.loads(path.read_text())
        enabled, source = bool(doc.get("analytics_enabled", True)), "configuration file"
    except FileNotFoundError:
        pass
    except (OSError, ValueError, AttributeError) as exc:
        source = f"unreadable configuration file ({type(exc).__name__})"
    forced = bool(os.environ.get("FORCE_RERUN_ANALYTICS"))
    if enabled or forced:
        notes.append("rerun's viewer and CLI send anonymous usage analytics: run "
                     "`rerun analytics disable` once to turn them off")
    return {"enabled": enabled or forced, "source": source, "config": str(path),
            "forced_by_environment": forced}


def diagnose(build: bool = True) -> dict[str, Any]:
    """The doctor's report (keys :data:`DOCTOR_KEYS`); ``build=False`` skips the FMU build.

    >>> sorted(diagnose(build=False)) == sorted(DOCTOR_KEYS)
    True
    """
    problems: list[str] = []
    notes: list[str] = []
    packages = _packages(problems, notes)
    resources = _resources(problems)
    compiler = _compiler(problems)
    plugin = _mujoco_plugin(problems, notes, compiler["name"] is not None)
    builds = _fmu_builds(problems) if build and compiler["name"] and packages["fmpy"] else []
    origin = util.find_spec("pamsim").origin
    doc = {"pamsim": {"version": __version__, "location": str(Path(origin).parent)},
           "python": {"version": platform.python_version(), "executable": sys.executable},
           "platform": platform.platform(), "packages": packages,
           "resources": resources, "mujoco_plugin": plugin, "compiler": compiler,
           "fmu_builds": builds,
           "nidaqmx": _nidaqmx(packages["nidaqmx"] is not None, notes),
           "rerun_analytics": _rerun_analytics(notes), "problems": problems, "notes": notes}
    rerun_env = rerun_disabled()
    if rerun_env is not None:
        problems.append(f"RERUN={rerun_env} in the environment turns rerun's logging off: "
                        f"--rerun and pamsim bench refuse to run; unset it")
    return {k: doc[k] for k in DOCTOR_KEYS}


def _plugin_line(mp: dict[str, Any]) -> str:
    if mp["source"] == "missing":
        return f"MuJoCo plugin not built yet ({mp['path'] or 'no mujoco'})"
    built = (f"built for MuJoCo {mp['mujoco_version']}, plugin ABI {mp['abi']}"
             if mp["mujoco_version"] else "no version tag")
    fits = "fits" if mp["ok"] else "DOES NOT FIT"
    return (f"MuJoCo plugin {mp['path']} ({mp['source']}, {built}; {fits} the installed "
            f"MuJoCo {mp['installed_mujoco']})")


def text_report(doc: dict[str, Any]) -> str:
    """The report as lines for a terminal."""
    pk = doc["packages"]
    cc = doc["compiler"]
    nd = doc["nidaqmx"]
    ra = doc["rerun_analytics"]
    lines = [f"pamsim {doc['pamsim']['version']} ({doc['pamsim']['location']})",
             f"Python {doc['python']['version']} ({doc['python']['executable']})",
             f"platform {doc['platform']}"]
    lines += [f"  {k:<12} {v or 'not installed'}" for k, v in pk.items()]
    lines.append(_plugin_line(doc["mujoco_plugin"]))
    lines.append(f"C compiler   {cc['path'] or 'none found'}"
                 + (f" ({cc['version']})" if cc["version"] else ""))
    for b in doc["fmu_builds"]:
        state = f"builds ({b['seconds']:.1f} s)" if b["ok"] else f"FAILS: {b['error']}"
        lines.append(f"FMU          {b['controller']} FMI {b['fmi']}: {state}")
    if not doc["fmu_builds"]:
        lines.append("FMU          not built")
    lines.append(f"NI-DAQmx     package {'yes' if nd['package'] else 'no'}, driver "
                 f"{nd['driver'] or 'not installed'}, devices: "
                 f"{', '.join(nd['devices']) or 'none'}")
    lines.append(f"rerun        analytics {'on' if ra['enabled'] else 'off'} "
                 f"({ra['source']}: {ra['config']})")
    lines += [f"PROBLEM: {p}" for p in doc["problems"]]
    lines += [f"note: {n}" for n in doc["notes"]]
    lines.append("everything pamsim needs is here" if not doc["problems"] else
                 f"{len(doc['problems'])} problem(s)")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    if not args.json and not args.no_build:
        print("pamsim doctor: building the FMUs takes a few seconds...", file=sys.stderr)
    doc = diagnose(build=not args.no_build)
    if args.json:
        print_json(doc)
    else:
        sys.stdout.write(text_report(doc))
    return 1 if doc["problems"] else 0


def register(sub) -> None:
    p = sub.add_parser("doctor", help="check this machine: versions, C compiler, FMU build, "
                                      "NI-DAQmx, rerun analytics",
                       description=__doc__.split("\n\n")[1].replace("\n", " "))
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument("--no-build", action="store_true",
                   help="do not build the FMUs (the build is the slow part)")
    p.set_defaults(func=run)
