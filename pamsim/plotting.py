"""How pamsim draws and saves a figure: matplotlib on Agg, one style, one resolution.

Every PNG pamsim writes goes through :func:`save` (one dpi, the folder made, the
figure closed); figures are made with :func:`subplots` (axes always a 2-D array) and
draw the laws with :data:`STYLE` and :data:`LABELS`, so a law looks the same in every
figure. Layouts with many long traces use :func:`margins` (fixed margins: a tight
layout costs seconds there) and :func:`figure_legend` (one legend for the figure).

A figure drawn again and again with other data (the two loads of a report's figure) is
laid out once per process (:func:`laid_out`: its axes, ticks, texts and artists) and
saved with ``keep=True``; the caller sets its artists' data anew for each file and
:func:`rescaled` fits the limits to them, as a new figure's would be.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .errors import utf8

__all__ = ["DPI", "PNG_COMPRESS_LEVEL", "GRID", "SHADE", "STYLE", "LABELS", "pyplot",
           "subplots", "save", "margins", "figure_legend", "plain_log_axis", "placed",
           "drawable", "laid_out", "rescaled", "warmed"]

#: Resolution of every figure [dots per inch].
DPI = 100
#: zlib level of every PNG: lossless like matplotlib's default (6), written in about a
#: third of the time for files about a tenth larger.
PNG_COMPRESS_LEVEL = 1
#: The grid of every panel.
GRID = {"alpha": 0.3}
#: Colour of a shaded span (a warm-up, left out of the scores).
SHADE = "0.92"
#: Line styles of the paper's Figures 4-5 and 7-8: reference black, DFISMC dashed
#: blue, DSMC dash-dot red; the laws that are not the paper's in other colours.
STYLE = {"ref": dict(color="k", lw=1.1), "dfismc": dict(color="tab:blue", ls="--", lw=1.1),
         "dsmc": dict(color="tab:red", ls="-.", lw=1.1),
         "pi-smith": dict(color="tab:green", ls=":", lw=1.3),
         "memoryless": dict(color="0.65", lw=0.9)}
#: How a law is named in a legend.
LABELS = {"dfismc": "DFISMC", "dsmc": "DSMC", "pi-smith": "PI-Smith", "ref": "reference"}


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only, no window)."""
    import matplotlib  # heavy: kept off the import path of pamsim

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy: kept off the import path of pamsim

    return plt


def warmed() -> None:
    """matplotlib imported and its fonts loaded (a small figure drawn, nothing written):
    done once before worker processes fork, each of them draws without paying for
    it again."""
    fig, axes = subplots(figsize=(1.0, 1.0))
    axes[0, 0].set_title("0")
    fig.canvas.draw()
    pyplot().close(fig)


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float],
             sharex: bool | str = False, sharey: bool | str = False,
             height_ratios: list[float] | None = None):
    """A new figure of ``figsize`` [in] and its ``nrows x ncols`` axes as a 2-D array
    (``sharex``, ``sharey`` and ``height_ratios`` as matplotlib's ``subplots``)."""
    return pyplot().subplots(nrows, ncols, figsize=figsize, squeeze=False, sharex=sharex,
                             sharey=sharey, height_ratios=height_ratios)


#: The figures of :func:`laid_out` in this process, by their key, the oldest first.
_LAID_OUT: dict[Any, Any] = {}
#: Most figures :func:`laid_out` keeps open in a process (the oldest closed first).
LAID_OUT_MAX = 8


def laid_out(key, make):
    """What ``make()`` returns (a figure and its artists), made on the first call with
    ``key`` in this process and the same object on every later one: a figure laid out
    once, its data set anew by the caller, saved with ``save(..., keep=True)``."""
    if key not in _LAID_OUT:
        while len(_LAID_OUT) >= LAID_OUT_MAX:
            pyplot().close(_figure(_LAID_OUT.pop(next(iter(_LAID_OUT)))))
        _LAID_OUT[key] = make()
    return _LAID_OUT[key]


def _figure(made):
    """The figure of what a :func:`laid_out` maker returned (the figure, or a tuple that
    starts with it)."""
    return made[0] if isinstance(made, tuple) else made


def _forget(fig) -> None:
    """``fig`` out of :func:`laid_out`'s figures (it is closed)."""
    for key in [k for k, v in _LAID_OUT.items() if _figure(v) is fig]:
        del _LAID_OUT[key]


def rescaled(axes) -> None:
    """The limits of ``axes`` (any iterable of them) fitted to their artists' data as
    they are now, as matplotlib fits a new figure's (shared axes together)."""
    axes = list(np.ravel(axes))
    for ax in axes:
        ax.relim()
    for ax in axes:
        ax.autoscale_view()


def save(fig, path, keep: bool = False) -> Path:
    """Write ``fig`` to ``path`` at :data:`DPI` (its folder made if needed), close it and
    return the path. The figure is closed even when writing fails; ``keep`` leaves a
    figure of :func:`laid_out` open for its next data (unless writing failed).

    Before it is drawn, what matplotlib would place by measuring every tick label is
    placed without measuring where the result is the same (:func:`placed`), and the PNG
    is written at :data:`PNG_COMPRESS_LEVEL`: the same pixels, in less time."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        drawable(fig)
        placed(fig)
        fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    except BaseException:
        _forget(fig)
        pyplot().close(fig)
        raise
    if not keep:
        _forget(fig)
        pyplot().close(fig)
    return path


def drawable(fig) -> None:
    """Texts of ``fig`` that hold undecodable bytes of a path (a file name that is not
    UTF-8, read as lone surrogates) shown with U+FFFD instead: the font engine takes
    UTF-8 text only."""
    for text in _texts(fig):
        s = text.get_text()
        if utf8(s) is not s:
            text.set_text(utf8(s))
    for ax in fig.axes:  # tick labels given as strings (a number's are plain ASCII)
        for axis in (ax.xaxis, ax.yaxis):
            fmt = axis.get_major_formatter()
            if isinstance(getattr(fmt, "seq", None), list):
                fmt.seq = [utf8(v) if isinstance(v, str) else v for v in fmt.seq]


def _texts(fig) -> list:
    """The texts of ``fig`` that a caller may have written: the figure's, its legends',
    and each axes' titles, axis labels, texts and legend (not its tick labels, made by
    formatters, which :func:`drawable` sees to)."""
    out = list(fig.texts)
    legends = list(fig.legends)
    for ax in fig.axes:
        out += [*ax.texts, ax.title, ax._left_title, ax._right_title, ax.xaxis.label,
                ax.yaxis.label]
        if ax.get_legend() is not None:
            legends.append(ax.get_legend())
    for legend in legends:
        out += [*legend.get_texts(), legend.get_title()]
    return out


def placed(fig) -> None:
    """Fix what needs no measuring: an empty axis label (nothing to place below the tick
    labels), and a title over an axes with no ticks, tick labels or axis label above
    it (matplotlib would measure them all to find it at the top of the axes)."""
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if not axis.label.get_text():
                axis.set_label_coords(0.5, 0.5)  # invisible: an empty text
        title = ax.get_title()
        top = (ax.xaxis.get_ticks_position() not in ("bottom", "none")
               or ax.xaxis.get_label_position() == "top" or ax.child_axes)
        if title and not top:
            ax.set_title(title, fontsize=ax.title.get_fontsize(), y=1.0)


def margins(fig, left: float = 0.8, right: float = 0.15, bottom: float = 0.55,
            top: float = 0.95, hspace: float = 0.3, wspace: float = 0.22) -> None:
    """Fixed margins in inches (a tight layout costs seconds on a figure of many long
    traces)."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        hspace=hspace, wspace=wspace)


def figure_legend(fig, axes, ncol: int = 6, loc: str = "upper center",
                  anchor: tuple[float, float] | None = (0.5, 0.965)) -> None:
    """One legend for the figure from the labelled artists of ``axes`` (each label once):
    by default under the title; ``anchor=None`` places it by ``loc`` alone."""
    seen: dict[str, Any] = {}
    for ax in np.ravel(axes):
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lab, h)
    where = {} if anchor is None else {"bbox_to_anchor": anchor}
    fig.legend(list(seen.values()), list(seen), loc=loc, ncol=ncol, fontsize=8,
               frameon=False, **where)


#: Decades an axis may span and still be labelled at 1, 2 and 5 of each; a wider one is
#: labelled at the powers of ten only (the labels would run into each other).
LABELLED_DECADES = 3.0


def plain_log_axis(ax, which: str = "y") -> None:
    """Logarithmic ``which`` axis (``"x"``, ``"y"`` or ``"both"``) labelled with plain
    numbers (0.5, 1, 2, 5 ..., or 0.01, 0.1, 1 ... over more than
    :data:`LABELLED_DECADES`); call it once the data are drawn."""
    from matplotlib.ticker import FuncFormatter, LogLocator  # heavy: as pyplot()

    for name in ("x", "y") if which == "both" else (which,):
        getattr(ax, f"set_{name}scale")("log")
        axis = getattr(ax, f"{name}axis")
        lo, hi = sorted(abs(v) for v in getattr(ax, f"get_{name}lim")())
        wide = lo > 0 and np.log10(hi / lo) > LABELLED_DECADES
        axis.set_major_locator(LogLocator(base=10, subs=(1.0,) if wide else (1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(FuncFormatter(lambda v, _: ""))
