"""The public API is documented like python-control's: numpydoc sections for every name.

Every name in ``pamsim.__all__`` and ``controllers.__all__`` is checked with numpydoc's
rules, read here without numpydoc itself: a section is a title line underlined with
dashes; a Parameters entry is ``name : type`` (or ``a, b : type``) at the section's
indentation with its description indented below. A function documents every parameter
of its signature, in order, and what it returns (unless it returns None); a class
documents its constructor's parameters; a parameter named with a unit (``load_kg``,
``ts``) says the unit in brackets; a constant has a ``#:`` comment where it is defined.
"""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

import controllers
import pamsim

#: A parameter's name ending -> the unit its description gives in brackets.
UNIT_SUFFIXES = {"_rad_s": "rad/s", "_deg": "deg", "_mpa": "MPa", "_s": "s", "_kg": "kg",
                 "_m": "m", "_nm": "N m", "_hz": "Hz", "_v": "V"}
#: Parameters that are physical without a suffix, and their unit.
UNIT_NAMES = {"ts": "s", "dt": "s", "muscle_damping_ns_per_m_mpa": "N s/m/MPa"}
SECTION_TITLES = ("Parameters", "Returns", "Yields", "Raises", "Attributes", "Notes",
                  "Examples", "See Also", "Other Parameters", "Methods", "Warnings",
                  "References")


def sections(doc: str) -> dict[str, list[str]]:
    """numpydoc sections of a docstring: title -> its lines (dedented), summary under ''."""
    lines = inspect.cleandoc(doc or "").splitlines()
    out: dict[str, list[str]] = {"": []}
    title = ""
    i = 0
    while i < len(lines):
        line = lines[i]
        under = lines[i + 1].strip() if i + 1 < len(lines) else ""
        if line.strip() in SECTION_TITLES and under and set(under) == {"-"}:
            title = line.strip()
            assert title not in out, f"section {title} twice"
            out[title] = []
            i += 2
            continue
        out[title].append(line)
        i += 1
    return out


def entries(lines: list[str]) -> list[tuple[list[str], str, str]]:
    """``(names, type, description)`` of a Parameters-like section."""
    found: list[tuple[list[str], str, str]] = []
    for line in lines:
        if not line.strip():
            continue
        if not line.startswith((" ", "\t")):
            head, _, kind = re.sub(r"\s:$", " : ", line).partition(" : ")
            names = [n.strip() for n in head.split(",")]
            found.append((names, kind.strip(), ""))
        elif found:
            names, kind, text = found[-1]
            found[-1] = (names, kind, f"{text} {line.strip()}".strip())
    return found


def _unit(name: str) -> str | None:
    bare = name.lstrip("*")
    if bare in UNIT_NAMES:
        return UNIT_NAMES[bare]
    for suffix, unit in UNIT_SUFFIXES.items():
        if bare.endswith(suffix):
            return unit
    return None


def _signature_names(obj) -> list[str]:
    target = obj
    if inspect.isclass(obj):
        target = obj.__init__
    names = []
    for p in inspect.signature(target).parameters.values():
        if p.name in ("self", "cls"):
            continue
        prefix = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "")
        names.append(prefix + p.name)
    return names


def _takes_parameters(obj) -> bool:
    """A class whose constructor is a built-in one (an exception's) has none to document."""
    if inspect.isclass(obj):
        owner = next(c for c in obj.__mro__ if "__init__" in vars(c))
        return owner.__module__ != "builtins"
    return True


def _returns_something(obj) -> bool:
    if inspect.isclass(obj):
        return False
    ret = inspect.signature(obj).return_annotation
    return ret not in ("None", None)


def problems(obj) -> list[str]:
    """What the docstring of a public function or class lacks, by numpydoc's rules."""
    doc = sections(obj.__doc__)
    found = []
    if not "".join(doc[""]).strip():
        found.append("no summary line")
    if _takes_parameters(obj):
        wanted = _signature_names(obj)
        given = entries(doc.get("Parameters", []))
        names = [n for names, _, _ in given for n in names]
        if wanted and "Parameters" not in doc:
            found.append("no Parameters section")
        elif names != wanted:
            found.append(f"Parameters {names} != the signature's {wanted}")
        for group, _, text in given:
            for name in group:
                unit = _unit(name)
                if unit and f"[{unit}" not in text:
                    found.append(f"{name}: no unit [{unit}] in {text!r}")
    if _returns_something(obj) and not ({"Returns", "Yields"} & set(doc)):
        found.append("no Returns section")
    for name, member in vars(obj).items() if inspect.isclass(obj) else ():
        if isinstance(member, property) and not name.startswith("_"):
            if not (member.__doc__ or "").strip() and name not in str(doc.get("Attributes")):
                found.append(f"property {name} is undocumented")
    return found


def _constant_documented(module, name: str) -> bool:
    """A ``#:`` comment on the lines just above ``NAME =`` in the defining module."""
    for mod in (module, *_submodules(module)):
        try:
            lines = Path(inspect.getsourcefile(mod)).read_text().splitlines()
        except TypeError:
            continue
        for i, line in enumerate(lines):
            if re.match(rf"{name}\s*(:[^=]*)?=", line):
                return i > 0 and lines[i - 1].lstrip().startswith("#:")
    return False


def _submodules(module):
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(module.__path__):
        yield importlib.import_module(f"{module.__name__}.{info.name}")


PUBLIC = [(mod, name) for mod in (pamsim, controllers) for name in mod.__all__
          if not name.startswith("__")]


@pytest.mark.parametrize(("module", "name"), PUBLIC,
                         ids=[f"{m.__name__}.{n}" for m, n in PUBLIC])
def test_every_public_name_is_documented_like_numpydoc(module, name):
    obj = getattr(module, name)
    if inspect.isfunction(obj) or inspect.isclass(obj):
        assert problems(obj) == []
    else:
        assert _constant_documented(module, name), f"{name}: no #: comment where defined"


def test_the_checker_finds_what_is_missing():
    def undocumented(load_kg, ts, *, seed=None) -> float:
        """One line.

        Parameters
        ----------
        load_kg : float
            Mass.
        seed : int
            Seed.
        """

    found = problems(undocumented)
    assert any("!= the signature's" in p for p in found)
    assert any(p.startswith("load_kg: no unit [kg]") for p in found)
    assert "no Returns section" in found

    def documented(load_kg, ts, *, seed=None) -> float:
        """One line.

        Parameters
        ----------
        load_kg : float
            Mass [kg].
        ts : float
            Sample time [s].
        seed : int, optional
            Seed.

        Returns
        -------
        float
            The answer.
        """

    assert problems(documented) == []
