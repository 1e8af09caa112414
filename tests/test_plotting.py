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


def test_traces_are_drawn_from_their_envelope_fewer_points_than_pixels():
    import numpy as np

    from pamsim.studies.figures import MAX_POINTS, decimated, envelope

    rng = np.random.default_rng(0)
    t = np.arange(10_000) * 0.005
    y = np.sin(t) + 0.1 * rng.standard_normal(t.size)
    te, ye = envelope(t, y)
    assert ye.size <= MAX_POINTS and np.all(np.diff(te) > 0)  # in time order
    assert (ye.min(), ye.max(), te[0], te[-1]) == (y.min(), y.max(), t[0], t[-1])
    for k in range(0, t.size, 1000):  # every stretch keeps its own extremes
        inside = (te >= t[k]) & (te < t[min(k + 999, t.size - 1)])
        assert y[k:k + 999].max() >= ye[inside].max()
    light = decimated({"t_s": t, "ref_deg": np.sin(t), "y_deg": y})
    assert light["err_deg"].max() == (np.sin(t) - y).max()
    assert decimated(light) is light
    short = envelope(t[:50], y[:50])
    assert np.array_equal(short[1], y[:50])  # already few points: as it is


def test_a_saved_figure_needs_no_measuring_for_what_is_not_there(tmp_path):
    """Empty axis labels and titles under nothing are placed without measuring the
    tick labels; labelled ones keep matplotlib's placement."""
    fig, axes = plotting.subplots(1, 2, figsize=(4.0, 2.0))
    axes[0, 0].set_title("a title", fontsize=9)
    axes[0, 1].set_xlabel("time [s]")
    plotting.placed(fig)
    assert axes[0, 0].title.get_fontsize() == 9 and axes[0, 0].get_title() == "a title"
    assert not axes[0, 0].xaxis._autolabelpos and axes[0, 1].xaxis._autolabelpos
    plotting.save(fig, tmp_path / "f.png")
