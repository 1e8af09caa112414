"""A dataclass's numpydoc Parameters section, made from its fields' ``#:`` comments.

A parameter set whose every field carries its source and unit in a ``#:`` comment (the
comments Sphinx's autodoc reads as attribute docs) is documented once, there; this
module appends those comments to the class docstring as the Parameters section that
``help()`` and numpydoc show, so the two cannot drift.
"""

from __future__ import annotations

import ast
import inspect
import textwrap

__all__ = ["documented_fields", "field_comments"]


def field_comments(cls) -> dict[str, tuple[str, str]]:
    """``{field: (type, comment)}`` of the class body's annotated names, in order.

    A comment is the ``#:`` lines just above the field, or a ``#:`` at the end of its
    line; a field without one maps to an empty comment.
    """
    try:
        lines, _ = inspect.getsourcelines(cls)
    except (OSError, TypeError):  # no source (a frozen build): nothing to read
        return {}
    tree = ast.parse(textwrap.dedent("".join(lines)))
    found: dict[str, tuple[str, str]] = {}
    for node in tree.body[0].body:
        if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
            continue
        row = node.lineno - 1
        above = []
        while row > 0 and lines[row - 1].strip().startswith("#:"):
            row -= 1
            above.insert(0, lines[row].strip()[2:].strip())
        _, mark, trailing = lines[node.lineno - 1].partition("#:")
        text = " ".join([*above, trailing.strip() if mark else ""]).strip()
        found[node.target.id] = (ast.unparse(node.annotation), text)
    return found


def documented_fields(cls):
    """Class decorator: append the Parameters section of ``cls``'s ``#:`` field comments
    to its docstring (nothing when the docstring has one, or under ``python -OO``)."""
    comments = field_comments(cls)
    if not cls.__doc__ or "\nParameters\n" in inspect.cleandoc(cls.__doc__) or not comments:
        return cls
    out = ["Parameters", "----------"]
    for name, (kind, text) in comments.items():
        out.append(f"{name} : {kind}")
        out.extend(textwrap.wrap(text, 84, initial_indent="    ", subsequent_indent="    "))
    section = textwrap.indent("\n".join(out), "    ")
    cls.__doc__ = f"{cls.__doc__.rstrip()}\n\n{section}\n    "
    return cls
