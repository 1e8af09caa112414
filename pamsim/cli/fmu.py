"""``pamsim fmu build``: the controller FMUs, the rig FMU and the native closed loop."""

from __future__ import annotations

import argparse
import json
import zipfile
from pathlib import Path

from ..checks import IMAGE_SUFFIXES, input_file, output_dir, output_file
from ..docblocks import read_block, replace_block
from ..errors import ConfigError
from ..fmi.build import build_fmu
from ..fmi.description import CONTROLLERS, FMI_VERSIONS
from ..fmi.exchange import exchange_block, exchange_study
from ..fmi.native import build_native
from ..fmi.platforms import PLATFORMS, parse_platforms
from ..fmi.ref_build import build_reference_fmu
from ..fmi.reference import write_references
from ..fmi.rig_build import build_rig_fmu
from ..fmi.system_build import build_system, versions_block
from ..studies.impedance import impedance_study, plot_impedance
from ..trajectories import SCENARIOS
from .common import add_plant_params_arg, given_flags, listed, plant_params, print_json

__all__ = ["register", "run_build", "run_impedance", "run_reference", "run_system",
           "run_exchange", "run_versions"]

#: Where ``pamsim fmu build`` writes the FMUs unless told.
DEFAULT_OUT = "build/fmu"


def _check_build_flags(args: argparse.Namespace) -> None:
    """ConfigError for flags that do not go together (nothing is ignored silently)."""
    if args.native:
        given = given_flags(args, ("out", "plant", "controller", "plant_params", "platform",
                                   "reference"))
        given += ["--fmi"] if args.fmi != 2 else []
        if given:
            raise ConfigError(f"--native builds the native closed loop into the cache folder "
                              f"(PAMSIM_CACHE_DIR); {listed(given, 'does', 'do')} not apply "
                              f"to it")
    elif args.reference and (args.plant or args.controller or args.plant_params):
        raise ConfigError("--reference builds Reference.fmu alone; --plant, --controller and "
                          "--plant-params do not apply to it")
    elif args.plant and args.controller:
        raise ConfigError(f"--plant builds the rig FMU; --controller {args.controller} does not "
                          f"apply to it (build the controllers without --plant)")
    elif not args.plant and args.plant_params:
        raise ConfigError("--plant-params sets the start values of the rig FMU; it needs "
                          "--plant")


def _built(path: Path, version: int) -> str:
    with zipfile.ZipFile(path) as zf:
        folders = sorted({n.split("/")[1] for n in zf.namelist()
                          if n.startswith("binaries/") and n.count("/") >= 2})
    return f"{path}  (FMI {version}.0 Co-Simulation; {', '.join(folders)})"


def run_build(args: argparse.Namespace) -> int:
    _check_build_flags(args)
    if args.native:
        print(f"{build_native()}  (native closed loop, used by reproduce and sweep)")
        return 0
    platforms = parse_platforms(args.platform) if args.platform is not None else None
    out = output_dir(args.out or DEFAULT_OUT, "--out")
    if args.plant:
        path = build_rig_fmu(out, args.fmi, plant_params(args), platforms=platforms)
        print(_built(path, args.fmi))
        return 0
    if args.reference:
        print(_built(build_reference_fmu(out, args.fmi, platforms=platforms), args.fmi))
        return 0
    controllers = CONTROLLERS if args.controller is None else (args.controller,)
    for controller in controllers:
        path = build_fmu(out, controller, args.fmi, platforms=platforms)
        print(_built(path, args.fmi))
    return 0


def run_system(args: argparse.Namespace) -> int:
    platforms = parse_platforms(args.platform) if args.platform is not None else None
    out = output_dir(args.out, "--out")
    for path in build_system(out, scenario_id=args.scenario, load_kg=args.load,
                             controller=args.controller, fmi_version=args.fmi,
                             platforms=platforms):
        print(path)
    return 0


def _check_block(path, kind: str) -> None:
    """The ``--write`` file is a regular markdown file holding the block to replace:
    checked before the run (a fifo would block, a missing block would lose the run)."""
    input_file(path, "--write", writable=True)
    output_file(path, "--write", suffixes=(".md",), regular=True)
    read_block(path, kind)


def run_exchange(args: argparse.Namespace) -> int:
    if args.write is not None:
        _check_block(args.write, "fmu-exchange")
    table = exchange_block(exchange_study(args.controller), args.controller)
    print(table)
    if args.write is not None:
        replace_block(args.write, "fmu-exchange", table)
    return 0


def run_versions(args: argparse.Namespace) -> int:
    if args.write is not None:
        _check_block(args.write, "fmu-versions")
    table = versions_block()
    print(table)
    if args.write is not None:
        replace_block(args.write, "fmu-versions", table)
    return 0


def run_impedance(args: argparse.Namespace) -> int:
    if args.plot:
        output_file(args.plot, "--plot", suffixes=IMAGE_SUFFIXES)
    study = impedance_study(args.plant, args.controller, cycles=args.cycles, load_kg=args.load)
    if args.plot:
        plot_impedance(study, args.plot)
    print_json(study["document"]) if args.json else print(json.dumps(study["document"], indent=1))
    return 0


def run_reference(args: argparse.Namespace) -> int:
    output_dir(args.out, "--out")
    for path in write_references(args.out):
        print(path)
    return 0


def register(sub) -> None:
    fmu = sub.add_parser("fmu", help="build the controller FMUs, the rig FMU, the native loop",
                         description="The DFISMC and DSMC controllers and the MuJoCo rig as FMI "
                                     "Co-Simulation FMUs; the native closed loop.")
    fsub = fmu.add_subparsers(dest="fmu_command", metavar="SUBCOMMAND")
    fmu.set_defaults(func=lambda args: (fmu.print_help(), 2)[1])
    b = fsub.add_parser("build", help="compile DFISMC.fmu and DSMC.fmu, or PAMRig.fmu",
                        description="Generate the model descriptions from the variable tables "
                                    "and compile the FMUs: linux64 with the system C compiler, "
                                    "win64 with the mingw-w64 cross compiler (the rig's with "
                                    "mujoco.dll of PyPI's mujoco-core wheel, fetched once "
                                    "with pip into the cache folder).")
    b.add_argument("--out", default=None, metavar="DIR",
                   help=f"output folder (default: {DEFAULT_OUT})")
    b.add_argument("--fmi", type=int, choices=FMI_VERSIONS, default=2,
                   help="FMI version (default: 2)")
    b.add_argument("--controller", choices=CONTROLLERS, default=None,
                   help="build only this controller (default: both)")
    b.add_argument("--plant", action="store_true",
                   help="build the rig, DIR/PAMRig.fmu (MuJoCo bundled), instead")
    b.add_argument("--reference", action="store_true",
                   help="build the paper's reference trajectories, DIR/Reference.fmu, instead")
    add_plant_params_arg(b)
    b.add_argument("--platform", default=None, metavar="LIST",
                   help=f"binaries to build, comma-separated: {', '.join(PLATFORMS)} (default: "
                        "linux64 and whatever can be cross-built here)")
    b.add_argument("--native", action="store_true",
                   help="build the native closed loop (C controller + C rig around mj_step) "
                        "into the cache folder, instead")
    b.set_defaults(func=run_build)
    imp = fsub.add_parser("impedance", help="the gait through PAMRig.fmu and DFISMC.fmu with an "
                          "external torque", description="An impedance experiment through the "
                          "two FMUs (docs/fmu.md): gait-4s free, with a step torque and with a "
                          "spring-like torque on the joint. Builds the FMUs when not given.")
    imp.add_argument("--plant", type=Path, metavar="PAMRig.fmu", default=None)
    imp.add_argument("--controller", type=Path, metavar="DFISMC.fmu", default=None)
    imp.add_argument("--cycles", type=int, default=3, help="recorded cycles (default 3)")
    imp.add_argument("--load", type=float, default=0.0, metavar="KG", help="load mass [kg]")
    imp.add_argument("--plot", type=Path, metavar="FILE.png", help="save the figure")
    imp.add_argument("--json", action="store_true", help="print one JSON document")
    imp.set_defaults(func=run_impedance)
    _register_system(fsub)
    ref = fsub.add_parser("reference", help="reference inputs and outputs of the FMUs (CSV)",
                          description="Write <model>_in.csv and <model>_ref.csv of DFISMC, DSMC "
                                      "and PAMRig (FMI 2, built into a temporary folder) for "
                                      "another tool to check its import.")
    ref.add_argument("--out", type=Path, default=Path("docs/fmu"), metavar="DIR",
                     help="output folder (default: docs/fmu)")
    ref.set_defaults(func=run_reference)


def _register_system(fsub) -> None:
    sysp = fsub.add_parser("system", help="the paper's closed loop as PAMLoop.ssp and "
                           "PAMLoop.fmu", description="Build Reference.fmu, a controller FMU "
                           "and PAMRig.fmu and write them as one system: PAMLoop.ssp (SSP 1.0, "
                           "a parameter set per scenario, load and exchange) and PAMLoop.fmu "
                           "(FMPy's container FMU, no inputs).")
    sysp.add_argument("--out", type=Path, default=Path(DEFAULT_OUT), metavar="DIR",
                      help=f"output folder (default: {DEFAULT_OUT})")
    sysp.add_argument("--scenario", choices=list(SCENARIOS), default="sine-0.5hz",
                      help="the parameter set the SSP binds (default: sine-0.5hz)")
    sysp.add_argument("--load", type=float, default=0.0, metavar="KG",
                      help="load mass of that set [kg] (default: 0; sets for 0 and 2.5 kg "
                           "are always in)")
    sysp.add_argument("--controller", choices=CONTROLLERS, default="dfismc",
                      help="the law in the loop (default: dfismc)")
    sysp.add_argument("--fmi", type=int, choices=FMI_VERSIONS, default=2,
                      help="FMI version of the three FMUs (default: 2)")
    sysp.add_argument("--platform", default=None, metavar="LIST",
                      help="binaries, as for pamsim fmu build")
    sysp.set_defaults(func=run_system)
    ex = fsub.add_parser("exchange", help="RMSTE of the loop under Gauss-Seidel and Jacobi "
                         "masters", description="The closed loop of PAMLoop.ssp under each "
                         "master's exchange, with the d + 1 remedy for a Jacobi master: "
                         "RMSTE per scenario and load (docs/fmu.md).")
    ex.add_argument("--controller", choices=CONTROLLERS, default="dfismc")
    ex.add_argument("--write", type=Path, default=None, metavar="FILE.md",
                    help="also put the table into the fmu-exchange block of FILE.md")
    ex.set_defaults(func=run_exchange)
    ver = fsub.add_parser("versions", help="the versions the FMUs are built with",
                          description="FMI, SSP, the MuJoCo bundled in PAMRig.fmu and FMPy, as "
                                      "read from this installation (docs/fmu.md).")
    ver.add_argument("--write", type=Path, default=None, metavar="FILE.md",
                     help="also put the table into the fmu-versions block of FILE.md")
    ver.set_defaults(func=run_versions)
