"""pamsim.checks: output and input paths, the run length; the command line's number types."""

from __future__ import annotations

import argparse

import pytest

from pamsim.checks import (
    IMAGE_SUFFIXES,
    MAX_RUN_S,
    MAX_RUN_STEPS,
    check_run_length,
    input_file,
    output_dir,
    output_file,
)
from pamsim.cli.common import finite_float, nonnegative_int
from pamsim.errors import ConfigError


def _tree(root):
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*"))


def test_output_paths_that_can_be_written_are_accepted_and_nothing_is_left(tmp_path):
    (tmp_path / "old.png").write_bytes(b"x")
    before = _tree(tmp_path)
    assert output_file(tmp_path / "new" / "deep" / "f.png", "--plot",
                       suffixes=IMAGE_SUFFIXES).name == "f.png"
    assert output_file(tmp_path / "old.png", "--plot").read_bytes() == b"x"
    assert output_dir(tmp_path / "a" / "b", "--out") == tmp_path / "a" / "b"
    assert output_dir(tmp_path, "--out") == tmp_path
    assert _tree(tmp_path) == before


@pytest.mark.parametrize(("make", "call", "words"), [
    (lambda t: (t / "d").mkdir(), lambda t: output_file(t / "d", "--plot"), ["'", "folder"]),
    (lambda t: None, lambda t: output_file(t / "f.txt", "--plot", suffixes=(".png",)),
     [".png"]),
    (lambda t: (t / "f").write_text(""), lambda t: output_file(t / "f" / "x.png", "--plot"),
     ["is a file, not a folder"]),
    (lambda t: (t / "f").write_text(""), lambda t: output_dir(t / "f", "--out"),
     ["is a file; expected a folder"]),
    (lambda t: None, lambda t: output_dir("/proc/pamsim-test/x", "--out"), ["/proc"]),
    (lambda t: None, lambda t: input_file(t / "missing.toml", "--config"),
     ["does not exist"]),
    (lambda t: (t / "d").mkdir(), lambda t: input_file(t / "d", "--config"), ["is a folder"]),
])
def test_paths_that_cannot_be_used_are_refused_naming_the_option(tmp_path, make, call, words):
    make(tmp_path)
    with pytest.raises(ConfigError) as info:
        call(tmp_path)
    for w in words:
        assert w in str(info.value)
    assert "--" in str(info.value)


def test_number_types_for_argparse():
    assert finite_float("2.5") == 2.5
    assert nonnegative_int("0") == 0
    for bad in ("nan", "inf", "-inf", "x"):
        with pytest.raises(argparse.ArgumentTypeError, match=repr(bad)):
            finite_float(bad)
    for bad in ("-1", "1.5", "x"):
        with pytest.raises(argparse.ArgumentTypeError, match=repr(bad)):
            nonnegative_int(bad)


def test_run_length_limit():
    check_run_length(MAX_RUN_STEPS, MAX_RUN_S / MAX_RUN_STEPS)
    with pytest.raises(ConfigError, match=f"{MAX_RUN_STEPS} periods"):
        check_run_length(MAX_RUN_STEPS + 1, 0.005, "the run")
    with pytest.raises(ConfigError, match="3600 s"):
        check_run_length(1000, 10.0)
