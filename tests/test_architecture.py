"""The shape of the code: layers imported downwards without cycles, imports in plain sight,
small functions."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("pamsim", "controllers")
#: Third-party modules that may be imported inside a function, to keep them off the
#: import path of ``import pamsim`` and ``pamsim --help``.
HEAVY = {"mujoco", "glfw", "fmpy", "rerun", "rerun_cli", "matplotlib", "distributed", "dask",
         "nidaqmx", "scipy", "pyarrow", "gymnasium"}
#: The longest a function may be, in Python and in the C of fmu/ [lines].
MAX_FUNCTION_LINES = 60
MAX_MODULE_LINES = 500


def _modules():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join(parts), path


def _resolve(module: str, node: ast.ImportFrom, is_package: bool) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(module: str, path: Path):
    """(name imported, at module level?, line, the source line) for every import."""
    tree = ast.parse(path.read_text())
    lines = path.read_text().splitlines()
    is_package = path.name == "__init__.py"
    top = set(map(id, tree.body))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(module, node, is_package)
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        at_top = id(node) in top or _in_top_level_try(tree, node)
        for name in names:
            yield name, at_top, node.lineno, lines[node.lineno - 1]


def _in_top_level_try(tree, node) -> bool:
    for stmt in tree.body:
        if isinstance(stmt, ast.Try | ast.If) and any(n is node for n in ast.walk(stmt)):
            return True
    return False


def _own(name: str, known: set[str]) -> str | None:
    while name:
        if name in known:
            return name
        name = name.rpartition(".")[0]
    return None


def test_no_import_cycle_among_the_modules():
    mods = dict(_modules())
    graph = {m: set() for m in mods}
    for m, path in mods.items():
        for name, at_top, _, _ in _imports(m, path):
            dep = _own(name, set(mods))
            if at_top and dep and dep != m and not m.startswith(dep + "."):
                graph[m].add(dep)
    state: dict[str, int] = {}
    cycles = []

    def visit(m, stack):
        state[m] = 1
        for d in graph[m]:
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d):] + [d] if d in stack else [m, d])
            elif d not in state:
                visit(d, stack + [d])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [m])
    assert cycles == []


def test_function_level_imports_are_heavy_third_party_modules_with_a_reason():
    bad = []
    for m, path in _modules():
        for name, at_top, line, text in _imports(m, path):
            if at_top:
                continue
            if name.split(".")[0] not in HEAVY or "#" not in text:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {text.strip()}")
    assert sorted(set(bad)) == []


#: The layers, top to bottom (docs/architecture.md): a module belongs to the layer of
#: the longest prefix naming it; it may import its own layer and the ones below, never
#: one above (the cycle test above keeps each layer free of circles).
LAYERS = (
    ("pamsim.cli",),
    ("pamsim", "pamsim.__main__"),
    ("pamsim.calibration",),
    ("pamsim.studies", "pamsim.sweeps", "pamsim.rig", "pamsim.recording", "pamsim.gym",
     "pamsim.fmi.system", "pamsim.fmi.system_build", "pamsim.fmi.container",
     "pamsim.fmi.exchange"),
    ("pamsim.laws", "pamsim.isolation"),
    ("pamsim.fmi",),
    ("pamsim.identification",),
    ("pamsim.plant",),
    ("pamsim.loop", "pamsim.protocols", "pamsim.metrics", "pamsim.trajectories",
     "pamsim.plugins", "pamsim.paper_data", "pamsim.pressure", "pamsim.hardware",
     "pamsim.units", "pamsim.errors", "pamsim.resources", "pamsim.checks", "pamsim.plotting",
     "pamsim.fielddocs", "pamsim.workers", "pamsim.signals", "pamsim.streams", "pamsim.locks",
     "pamsim.outputs", "pamsim.mujoco_log", "pamsim.docblocks", "pamsim.progress"),
    ("controllers",),
)


#: The one import that goes up, and why (docs/architecture.md): the identification's
#: runner steps the plant on the native rig when it can, and the native loop's module
#: imports the plant.
UPWARD = {("pamsim.identification.runner", "pamsim.fmi.native")}


def _layer(module: str) -> int:
    best, found = -1, None
    for i, names in enumerate(LAYERS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and len(name) > best:
                best, found = len(name), i
    return found


def test_every_module_has_a_layer():
    assert [m for m, _ in _modules() if _layer(m) is None] == []


def test_imports_go_down_the_layers():
    mods = dict(_modules())
    upward = []  # a package's own __init__ (``from .. import units``) is no import upward
    for m, path in mods.items():
        for name, _, line, text in _imports(m, path):
            dep = _own(name, set(mods))
            if (dep and dep != m and not m.startswith(dep + ".") and _layer(dep) < _layer(m)
                    and (m, dep) not in UPWARD):
                upward.append(f"{path.relative_to(ROOT)}:{line}: {text.strip()}")
    assert sorted(set(upward)) == []


def test_the_layer_check_sees_an_upward_import():
    assert _layer("pamsim.plant.mujoco_plant") > _layer("pamsim.identification.runner") > _layer(
        "pamsim.calibration.evidence")
    assert _layer("pamsim.fmi.controller") > _layer("pamsim.laws") > _layer("pamsim.fmi.system")
    assert _layer("pamsim.studies.track") < _layer("pamsim.loop") < _layer("controllers.smc")


def test_functions_and_modules_stay_small():
    long_functions, long_modules = [], []
    for _module, path in _modules():
        text = path.read_text()
        if text.count("\n") > MAX_MODULE_LINES:
            long_modules.append(f"{path.relative_to(ROOT)}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long_functions.append(f"{path.relative_to(ROOT)}:{node.lineno} "
                                          f"{node.name}: {n} lines")
    assert long_functions == []
    assert long_modules == []


def _c_function_name(head: str):
    """The match of the name before the parameter list closing ``head``, or None."""
    head = head.rstrip()
    if not head.endswith(")"):
        return None
    depth = 0
    for j in range(len(head) - 1, -1, -1):  # back to the parameter list's "("
        depth += {")": 1, "(": -1}.get(head[j], 0)
        if depth == 0:
            return re.search(r"(\w+)\s*$", head[:j])
    return None


def _c_functions(text: str):
    """(name, first line, lines) of every function body at file scope of a C source."""
    # comments, string and character literals blanked (their newlines kept), then the
    # preprocessor lines with their continuations, which may hold braces of their own
    token = re.compile(r"/\*.*?\*/|//[^\n]*|\"(?:\\.|[^\"\\\n])*\"|'(?:\\.|[^'\\\n])*'", re.S)
    code = token.sub(lambda m: "\n" * m.group().count("\n") if m.group()[0] == "/" else '""',
                     text)
    code = re.sub(r"^[ \t]*#(?:[^\n]*\\\n)*[^\n]*", lambda m: "\n" * m.group().count("\n"),
                  code, flags=re.M)
    depth, head_start, body = 0, 0, None
    for i, ch in enumerate(code):
        if ch == "{":
            if depth == 0:
                body = (i, code[head_start:i])
            depth += 1
        elif ch == "}":
            depth -= 1
            if depth == 0 and body is not None:
                name = _c_function_name(body[1])
                if name is not None:  # a function, not a struct or an initialiser
                    first = code.count("\n", 0, head_start + name.start()) + 1
                    yield name.group(1), first, code.count("\n", 0, i) + 2 - first
                head_start, body = i + 1, None
        elif ch == ";" and depth == 0:
            head_start = i + 1


def test_the_c_functions_stay_small():
    sources = ROOT / "fmu"
    found = {path.name: list(_c_functions(path.read_text()))
             for path in sorted(sources.glob("*.c"))}  # every C source, held to 60 lines
    assert {"pamctl.c", "pamrig.c", "pamloop.c", "instance.c"} <= set(found)
    assert all(len(fns) >= 3 for fns in found.values())  # the scanner sees the functions
    long_functions = [f"fmu/{name}:{line} {fn}: {n} lines" for name, fns in found.items()
                      for fn, line, n in fns if n > MAX_FUNCTION_LINES]
    assert long_functions == []


def test_the_project_stands_alone():
    """No comment or document points at an issue or at files outside the repository."""
    pattern = re.compile(r"\.\./shared|shared/(notes|paper|data)|findings\.md|"
                         r"\bissues? #?\d+\b|\bissue \d", re.IGNORECASE)
    found = []
    for folder in ("pamsim", "controllers", "fmu", "mjcf", "docs", "benchmarks", "examples",
                   "tests"):
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix not in (".py", ".md", ".c", ".h", ".xml", ".toml"):
                continue
            for i, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                if pattern.search(line) and "pattern = re.compile" not in line:
                    found.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()[:80]}")
    for name in ("README.md",):
        for i, line in enumerate((ROOT / name).read_text().splitlines(), 1):
            if pattern.search(line):
                found.append(f"{name}:{i}: {line.strip()[:80]}")
    assert found == []


@pytest.mark.parametrize("module", ["pamsim", "pamsim.cli", "controllers"])
def test_the_import_path_stays_light(module):
    code = (f"import sys; import {module}; "
            f"print(sorted(m for m in {sorted(HEAVY)!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
