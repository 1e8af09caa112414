"""Running ``pamsim`` in the tests: a fresh process, or this one when the behaviour under
test does not need a fresh one (an import costs most of a second), and waiting for a
sign that a process got somewhere (never a fixed sleep)."""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

__all__ = ["pamsim", "check_all", "check_batch", "check_here", "run_here", "wait_for",
           "no_traceback", "children", "cache_with_plugin"]


def cache_with_plugin(cache: Path) -> Path:
    """``cache`` as a fresh pamsim cache folder that already holds the MuJoCo plugin
    library this process uses (a test about what a fresh cache says of the native loop
    is not about the plugin's own first build); the folder."""
    import shutil

    from pamsim.plant.plugin import plugin_library
    from pamsim.resources import cache_dir

    lib = plugin_library()
    cache.mkdir(parents=True, exist_ok=True)
    try:
        rel = lib.relative_to(cache_dir())
    except ValueError:  # the library a wheel carries: nothing is built
        return cache
    (cache / rel).parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(lib, cache / rel)
    return cache


def pamsim(args, cwd, env=None, timeout=60, **kwargs):
    """Run ``python -m pamsim ARGS`` in ``cwd``; returns the CompletedProcess."""
    full_env = {**os.environ, **(env or {})}
    kwargs.setdefault("stdin", subprocess.DEVNULL)
    return subprocess.run([sys.executable, "-m", "pamsim", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, env=full_env,
                          **kwargs)


def no_traceback(text: str) -> bool:
    return "Traceback" not in text


def _check(cases, results):
    for (args, code, words), (rc, err) in zip(cases, results, strict=True):
        shown = f"pamsim {' '.join(map(str, args))}\n{err}"
        assert no_traceback(err), shown
        assert rc == code, shown
        for w in words:
            assert w in err, f"{w!r} not in: {shown}"
        assert code == 0 or f"pamsim {args[0]}" in err and "error" in err, shown


def check_all(cases, cwd, env=None):
    """Run ``(args, exit code, [words stderr must hold])`` cases in fresh processes, two
    at a time."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = list(pool.map(lambda c: pamsim(c[0], cwd, env), cases))
    _check(cases, [(p.returncode, p.stderr) for p in procs])
    return procs


def run_here(args, cwd, env=None) -> tuple[int, str, str]:
    """``pamsim ARGS`` through :func:`pamsim.cli.main` in this process, in ``cwd`` with
    ``env`` set: ``(exit code, stdout, stderr)``."""
    from pamsim.cli import main

    old_cwd, old_env = os.getcwd(), dict(os.environ)
    out, err = io.StringIO(), io.StringIO()
    try:
        os.chdir(cwd)
        os.environ.update(env or {})
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main([str(a) for a in args])
            except SystemExit as exc:  # argparse's refusals
                rc = exc.code if isinstance(exc.code, int) else 2
    finally:
        os.chdir(old_cwd)
        os.environ.clear()
        os.environ.update(old_env)
    return rc, out.getvalue(), err.getvalue()


def check_here(cases, cwd, env=None):
    """:func:`check_all` in this process (refusals that need no fresh interpreter)."""
    results = [run_here(args, cwd, env) for args, _, _ in cases]
    _check(cases, [(rc, err) for rc, _, err in results])
    return results


_DRIVER = """
import contextlib, importlib, io, json, os, sys
from pamsim.cli import main
job = json.load(sys.stdin)
for module, name, value in job["patches"]:
    setattr(importlib.import_module(module), name, value)
results = []
base = dict(os.environ)
for args, env in job["cases"]:
    out, err = io.StringIO(), io.StringIO()
    os.environ.clear()
    os.environ.update({**base, **env})
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(args)
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else 2
    results.append([rc, out.getvalue(), err.getvalue()])
sys.__stdout__.write(json.dumps(results))
"""


def check_batch(cases, cwd, env=None, patches=()):
    """:func:`check_all` in one fresh process for all the cases, one after the other
    (the import is paid once). A case may carry its own environment as a fourth item;
    ``patches`` are ``(module, name, value)`` set in that process first (a limit made
    small enough to test). Returns ``[(exit code, stdout, stderr)]``."""
    job = {"patches": [list(p) for p in patches],
           "cases": [[[str(a) for a in c[0]], {**(env or {}), **(c[3] if len(c) > 3 else {})}]
                     for c in cases]}
    proc = subprocess.run([sys.executable, "-c", _DRIVER], cwd=cwd, input=json.dumps(job),
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, **(env or {})})
    assert proc.returncode == 0 and no_traceback(proc.stderr), proc.stderr
    results = [tuple(r) for r in json.loads(proc.stdout)]
    _check([c[:3] for c in cases], [(rc, err) for rc, _, err in results])
    return results


def wait_for(sign, timeout_s: float = 60.0, what: str = "the sign"):
    """Poll ``sign()`` until it returns something true (returned); fail after
    ``timeout_s``. A process is waited for by what it does, not for a fixed time."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        found = sign()
        if found:
            return found
        time.sleep(0.02)
    raise AssertionError(f"{what} did not appear within {timeout_s:g} s")


def children(pid: int) -> set[int]:
    """The processes whose parent is ``pid`` (Linux /proc)."""
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
                if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                    out.add(int(entry.name))
            except (OSError, ValueError, IndexError):
                continue
    return out
