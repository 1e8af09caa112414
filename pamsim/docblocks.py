"""Generated blocks inside hand-written markdown documents.

A block lies between two HTML comments, ``<!-- KIND:begin LABEL -->`` and
``<!-- KIND:end LABEL -->`` (a sweep report: kind ``sweep-report``, the study's
name as label), or, without a label, ``<!-- KIND:begin any note -->`` and
``<!-- KIND:end -->``. :func:`replace_block` swaps what lies between the marks
for newly generated text and keeps the rest, so prose and generated figures can
share a file and a test can check that the figures are current.
"""

from __future__ import annotations

import re
from pathlib import Path

from .errors import ConfigError

__all__ = ["marks", "replace_block", "read_block"]


def marks(kind: str, label: str = "") -> tuple[str, str]:
    """The two marks of a block (the begin mark without a note)."""
    tail = f" {label}" if label else ""
    return f"<!-- {kind}:begin{tail} -->", f"<!-- {kind}:end{tail} -->"


def _span(text: str, kind: str, label: str, path: Path) -> tuple[int, int]:
    begin, end = marks(kind, label)
    if label:
        start = text.find(begin)
        stop_at = start + len(begin) if start >= 0 else -1
    else:
        m = re.search(rf"<!-- {re.escape(kind)}:begin[^>]*-->", text)
        stop_at = m.end() if m else -1
    stop = text.find(end, max(stop_at, 0))
    if stop_at < 0 or stop < 0:
        raise ConfigError(f"{path} has no block {begin} ... {end}")
    return stop_at, stop


def read_block(path, kind: str, label: str = "") -> str:
    """The text of a block, without its marks and outer newlines."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path} is not UTF-8 text; expected a markdown file") from None
    start, stop = _span(text, kind, label, path)
    return text[start:stop].strip("\n")


def replace_block(path, kind: str, body: str, label: str = "") -> None:
    """Put ``body`` between the marks of a block of ``path``.

    Raises ConfigError if the file cannot be read or has no such block; the file
    is then left as it was.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror or exc}") from None
    start, stop = _span(text, kind, label, path)
    path.write_text(text[:start] + "\n" + body.strip("\n") + "\n\n" + text[stop:])
