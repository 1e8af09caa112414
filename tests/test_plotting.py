"""One way to draw and save a figure (pamsim.plotting)."""

from __future__ import annotations

from pathlib import Path

import pytest

from pamsim import plotting

ROOT = Path(__file__).resolve().parent.parent
#: Modules that still call savefig themselves: none, every figure of pamsim is written
#: by plotting.save.
SAVED_ON_THEIR_OWN: set[str] = set()


def test_save_writes_at_one_resolution_makes_the_folder_and_closes(tmp_path):
    import matplotlib.image as mpimg

    plt = plotting.pyplot()
    fig, axes = plotting.subplots(2, 3, figsize=(3.0, 2.0), sharex=True)
    assert axes.shape == (2, 3)
    axes[0, 0].plot([0, 1], [1, 0], **plotting.STYLE["dfismc"])
    out = plotting.save(fig, tmp_path / "new" / "folder" / "fig.png")
    assert out == tmp_path / "new" / "folder" / "fig.png"
    assert mpimg.imread(out).shape[:2] == (2 * plotting.DPI, 3 * plotting.DPI)
    assert fig.number not in plt.get_fignums()


def test_a_figure_that_cannot_be_written_is_closed_all_the_same(tmp_path):
    plt = plotting.pyplot()
    (tmp_path / "file").write_text("not a folder")
    fig, _ = plotting.subplots(figsize=(1.0, 1.0))
    with pytest.raises(OSError):
        plotting.save(fig, tmp_path / "file" / "fig.png")
    assert fig.number not in plt.get_fignums()


def test_plain_log_axes_are_labelled_with_plain_numbers(tmp_path):
    fig, axes = plotting.subplots(figsize=(3.0, 2.0))
    ax = axes[0, 0]
    ax.plot([1, 2, 5, 10], [0.5, 1, 2, 50])
    plotting.plain_log_axis(ax, "both")
    fig.canvas.draw()
    assert ax.get_xscale() == ax.get_yscale() == "log"
    labels = {t.get_text() for t in ax.yaxis.get_ticklabels() if t.get_text()}
    assert {"1", "2", "5", "10"} <= labels
    plotting.save(fig, tmp_path / "log.png")


def test_every_other_figure_is_saved_through_plotting():
    found = {str(p.relative_to(ROOT)) for p in (ROOT / "pamsim").rglob("*.py")
             if "savefig(" in p.read_text() and p.name != "plotting.py"}
    assert found == SAVED_ON_THEIR_OWN
