"""PILaw.fmu, the foreign FMU of the tests: its tree staged for a compiler, and zipped.

``tests/data/pilaw_fmu`` holds a small PI law written against the FMI 2 headers alone
(not pamsim's C): the tests compile it as a user's FMU would be.
"""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest

#: The PI law's sources and its modelDescription.xml.
PILAW = Path(__file__).resolve().parent / "data" / "pilaw_fmu"


def stage_pilaw(root: Path) -> tuple[Path, str, Path]:
    """``root/tree`` with PILaw's description and an empty ``binaries/linux64``, the C
    compiler and fmpy's FMI headers (the test is skipped without a compiler)."""
    import fmpy

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    tree = root / "tree"
    (tree / "binaries" / "linux64").mkdir(parents=True)
    shutil.copy(PILAW / "modelDescription.xml", tree)
    return tree, cc, Path(fmpy.__file__).parent / "c-code"


def zip_tree(folder: Path, path: Path) -> Path:
    """``folder``'s files as the FMU archive ``path`` (names relative to it)."""
    with zipfile.ZipFile(path, "w") as zf:
        for f in sorted(folder.rglob("*")):
            if f.is_file():
                zf.write(f, f.relative_to(folder).as_posix())
    return path
