"""pamsim.fmi.slave and archive: one life cycle for every FMU, each file checked once."""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path

import pytest

from controllers import PAPER_MODEL
from pamsim.errors import ConfigError
from pamsim.fmi import archive
from pamsim.fmi.foreign import FMUMap, MappedFMUController
from pamsim.fmi.slave import Slave
from pamsim.laws import make_controller

pytestmark = pytest.mark.fmu


@pytest.fixture
def counted(monkeypatch):
    """How often the model description is parsed and the members' data read."""
    import fmpy.model_description as fmd

    calls = {"parse": 0, "testzip": 0, "extract": 0}
    read, extractall = fmd.read_model_description, zipfile.ZipFile.extractall

    def counting_read(*args, **kwargs):
        calls["parse"] += 1
        return read(*args, **kwargs)

    def counting_extract(self, *args, **kwargs):
        calls["extract"] += 1
        return extractall(self, *args, **kwargs)

    def counting_testzip(self):
        calls["testzip"] += 1

    monkeypatch.setattr(fmd, "read_model_description", counting_read)
    monkeypatch.setattr(zipfile.ZipFile, "extractall", counting_extract)
    monkeypatch.setattr(zipfile.ZipFile, "testzip", counting_testzip)
    return calls


def test_an_open_reads_the_file_once(built, tmp_path, counted):
    """make_controller checks the archive before the wrapper opens it; together they
    parse the description once and read the members' data once (the extraction, which
    verifies their checksums); a second open of the unchanged file parses nothing."""
    fresh = tmp_path / "DSMC.fmu"
    shutil.copy(built["paths"][("dsmc", 2)], fresh)
    misses = archive._directory.cache_info().misses
    make_controller(f"fmu:{fresh}", PAPER_MODEL).close()
    assert counted == {"parse": 1, "testzip": 0, "extract": 1}
    assert archive._directory.cache_info().misses == misses + 1  # the directory once
    mapped = MappedFMUController(fresh, FMUMap.parse("y=y,ref=r_ahead,u=dP"), ts=PAPER_MODEL.ts)
    mapped.close()
    assert counted == {"parse": 1, "testzip": 0, "extract": 2}


def test_a_member_that_does_not_match_its_checksum_is_refused(built, tmp_path):
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(built["paths"][("dsmc", 2)]) as src, zipfile.ZipFile(bad, "w") as z:
        for item in src.infolist():
            z.writestr(item, src.read(item))
        z.writestr(zipfile.ZipInfo("resources/note.txt"), b"a note of the build")
    bad.write_bytes(bad.read_bytes().replace(b"a note of the build", b"a note of the BUILD"))
    archive.check_archive(bad)  # its directory is fine
    before = set(Path(tempfile.gettempdir()).glob("pamsim-fmu-*"))
    with pytest.raises(ConfigError, match="'.*bad.fmu' is damaged: Bad CRC-32 .*note.txt"):
        make_controller(f"fmu:{bad}", PAPER_MODEL)
    assert set(Path(tempfile.gettempdir()).glob("pamsim-fmu-*")) <= before  # removed


def test_the_slave_sets_every_type_and_frees_its_folder(built):
    slave = Slave(built["paths"][("dfismc", 3)], ("DFISMC",))
    folder = slave.unzip_dir
    try:
        slave.initialize({"alpha": 0.7, "variant": 0, "disturbance_observer": True, "d": 22})
        assert slave.get_int("preview") == 23 and slave.fmi_version == 3
    finally:
        slave.close()
    assert slave.closed and not folder.exists()
    slave.close()  # idempotent
