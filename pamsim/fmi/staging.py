"""One way to make every archive of pamsim's FMI side: a tree staged, then zipped whole.

Every FMU pamsim builds (the controllers, Reference.fmu, PAMRig.fmu, the container
PAMLoop.fmu) and PAMLoop.ssp is laid out in a :class:`Stage`, a folder of its own in
the temporary folder, by :func:`staged`; when the block ends without an error the tree
is zipped into its place in one go (:func:`zip_tree`: written whole through a
temporary file, so a full disk or an interruption leaves no cut archive), and the
stage is removed either way.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..outputs import replacing
from ..resources import fmu_source_dir

__all__ = ["Stage", "staged", "zip_tree", "zip_fmu"]


class Stage:
    """A tree being laid out for an archive.

    Parameters
    ----------
    root : Path
        The tree's folder (created).
    scratch : Path
        A folder beside it for what does not go into the archive.

    Attributes
    ----------
    sources : Path
        ``root/sources``, an FMU's C sources.
    result : Path or None
        The archive written, once the :func:`staged` block has ended.
    """

    def __init__(self, root: Path, scratch: Path) -> None:
        self.root, self.scratch = Path(root), Path(scratch)
        self.root.mkdir(parents=True, exist_ok=True)
        self.sources = self.root / "sources"
        self.result: Path | None = None

    def path(self, rel: str) -> Path:
        """``root/rel``, its folder created."""
        target = self.root / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    def write(self, rel: str, data: str | bytes) -> Path:
        """A file of the tree from text or bytes."""
        target = self.path(rel)
        if isinstance(data, bytes):
            target.write_bytes(data)
        else:
            target.write_text(data)
        return target

    def copy(self, source, rel: str) -> Path:
        """A file of the tree copied from ``source``."""
        target = self.path(rel)
        shutil.copy2(source, target)
        return target

    def copy_sources(self, names) -> None:
        """The C files ``names`` of ``fmu/`` (:func:`pamsim.resources.fmu_source_dir`)
        into ``sources/``."""
        folder = fmu_source_dir()
        for name in names:
            self.copy(folder / name, f"sources/{name}")

    def readme(self) -> None:
        """``fmu/README.md`` as ``documentation/README.md`` (when it ships)."""
        readme = fmu_source_dir() / "README.md"
        if readme.is_file():
            self.copy(readme, "documentation/README.md")


@contextmanager
def staged(out_dir, filename: str) -> Iterator[Stage]:
    """``with staged(out_dir, "X.fmu") as stage:`` lay out the tree in ``stage``; it is
    zipped into ``out_dir/X.fmu`` (``out_dir`` created) when the block ends without an
    error, and ``stage.result`` is that path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"pamsim-{Path(filename).stem}-") as tmp:
        stage = Stage(Path(tmp) / "tree", Path(tmp))
        yield stage
        stage.result = zip_tree(stage.root, out_dir / filename)


def zip_tree(root: Path, target: Path) -> Path:
    """Zip every file under ``root`` (in name order) into ``target``, written whole."""
    with replacing(target) as tmp_zip, zipfile.ZipFile(tmp_zip, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(Path(root).rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(root).as_posix())
    return Path(target)


def zip_fmu(root: Path, out_dir: Path, ident: str) -> Path:
    """Zip the tree ``root`` into ``out_dir/<ident>.fmu`` (:func:`zip_tree`)."""
    return zip_tree(root, Path(out_dir) / f"{ident}.fmu")
