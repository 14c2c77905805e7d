"""The house style of every workbench figure, and matplotlib figures of runs.

The style (:func:`style`, a context manager; :func:`rc`, its rcParams) is sized for a projected
slide and a printed page at once: 11 pt text, 10 pt ticks, 12 pt titles at the saved size
(110 dpi), the Okabe-Ito colour-blind-safe palette as the colour cycle, a light grid and
constrained layout. :data:`SIZES` names the few figure sizes the figure sets use. Importing this
module changes no rcParams; ``analysis`` applies the style for its own build, and
:meth:`workbench.SimulationResult.plot` draws inside it.

Each plotting function takes ``ax=`` (or makes its own figure in the style) and returns the axes
it drew on. Units are converted at the edge: mm, kPa/MPa, V.

:func:`figure_bytes` writes a figure without timestamps (a rebuilt, unchanged figure has the
same bytes); :func:`layout_problems` lists what makes a figure hard to read (text cut off at
the figure edge or crossing an axes edge, overlapping tick labels, axes without units).

Examples
--------
>>> import matplotlib.pyplot as plt
>>> from workbench import plotting
>>> with plotting.style():
...     fig, ax = plotting.subplots(size="single")
...     _ = ax.plot([0, 1], [0, 1])
...     _ = ax.set(xlabel="time [s]", ylabel="position [mm]")
>>> ax.get_lines()[0].get_color() == plotting.PALETTE[0], plotting.layout_problems(fig)
(True, [])
>>> plt.close(fig)
"""
from __future__ import annotations

import io
import itertools
import re

import numpy as np

__all__ = ["OKABE_ITO", "PALETTE", "SIZES", "MODE_COLORS", "FIGURE_METADATA",
           "rc", "style", "subplots", "legend_outside", "figure_bytes", "layout_problems",
           "plot_run", "plot_position", "plot_command", "plot_pressures", "plot_modes"]

#: The Okabe-Ito palette (Okabe & Ito 2008, "Color Universal Design"), distinguishable with
#: every common colour-vision deficiency.
OKABE_ITO = {
    "black": "#000000", "orange": "#E69F00", "sky blue": "#56B4E9", "bluish green": "#009E73",
    "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00", "reddish purple": "#CC79A7",
}
#: The colour cycle C0..C7: Okabe-Ito in tab10's order of hues (C0 blue, C1 orange, C2 green,
#: C3 red, C4 purple, C5 light blue, C6 yellow), and a neutral grey as C7 (tab10's C7 is grey
#: too). Yellow is pale on white: for fills and markers with an edge, not for thin lines.
PALETTE = (OKABE_ITO["blue"], OKABE_ITO["orange"], OKABE_ITO["bluish green"],
           OKABE_ITO["vermillion"], OKABE_ITO["reddish purple"], OKABE_ITO["sky blue"],
           OKABE_ITO["yellow"], "#7F7F7F")
#: Named figure sizes [in] (at 110 dpi): one panel; a row of two or three panels; a stack of
#: three or four panels over one time axis; a grid of 2 x 2 to 3 x 3 panels.
SIZES = {"single": (7.0, 4.4), "wide": (13.0, 4.8), "tall": (9.0, 9.6), "grid": (13.0, 9.6)}
#: Friction mode colours (stick, band, slip, end stop): dark blue against orange for the two
#: modes that matter, light blue for the creep band, grey for the wall.
MODE_COLORS = (OKABE_ITO["blue"], OKABE_ITO["sky blue"], OKABE_ITO["orange"], "#555555")
#: Metadata left out of saved files (dates, versions), by format.
FIGURE_METADATA = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None},
                   "pdf": {"CreationDate": None, "Creator": None, "Producer": None}}

_RC = {
    "font.size": 11.0,
    "axes.titlesize": 12.0,
    "axes.labelsize": 11.0,
    "xtick.labelsize": 10.0,
    "ytick.labelsize": 10.0,
    "legend.fontsize": 9.5,
    "legend.title_fontsize": 10.0,
    "legend.framealpha": 0.9,
    "figure.titlesize": 13.0,
    "figure.labelsize": 11.0,
    "axes.prop_cycle": None,          # set in rc() (a cycler)
    "lines.linewidth": 1.5,
    "lines.markersize": 5.0,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "grid.linewidth": 0.6,
    "axes.axisbelow": True,
    "axes.formatter.limits": [-3, 4],     # scientific notation outside 1e-3 .. 1e4
    "axes.formatter.use_mathtext": True,
    "image.cmap": "viridis",
    "figure.figsize": list(SIZES["single"]),
    "figure.dpi": 100,
    "savefig.dpi": 110,
    "figure.constrained_layout.use": True,
    "svg.hashsalt": "workbench",          # deterministic SVG ids
}


def rc() -> dict:
    """The house style as a dict of rcParams (a new dict on every call).

    Examples
    --------
    >>> from workbench import plotting
    >>> plotting.rc()["font.size"], plotting.rc()["savefig.dpi"]
    (11.0, 110)
    """
    from cycler import cycler
    return {**_RC, "axes.prop_cycle": cycler(color=list(PALETTE))}


def style(**overrides):
    """A context manager (or decorator) that draws in the house style.

    Figures and artists made inside keep the style when saved later. The process-wide
    rcParams are restored on exit.

    Parameters
    ----------
    **overrides
        rcParams to change on top of the style, with dots written as double underscores
        (``font__size=12``) or passed as a dict: ``style(**{"font.size": 12})``.

    Examples
    --------
    >>> import matplotlib
    >>> from workbench import plotting
    >>> with plotting.style(font__size=12):
    ...     matplotlib.rcParams["font.size"], matplotlib.rcParams["savefig.dpi"]
    (12.0, 110.0)
    """
    import matplotlib

    extra = {k.replace("__", "."): v for k, v in overrides.items()}
    for key, name in zip(extra, overrides):
        if key not in matplotlib.rcParams:
            raise TypeError(f"style() got an unexpected keyword argument {name!r} "
                            f"({key!r} is not a matplotlib rcParam)")
    return matplotlib.rc_context({**rc(), **extra})


class _keywords:
    """Context: matplotlib's AttributeError for an unknown artist property passed as a keyword
    (``Line2D.set() got an unexpected keyword argument 'x'``) raised as the TypeError of an
    unknown keyword, named after the workbench function `where`."""

    def __init__(self, where: str):
        self.where = where

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is AttributeError and "unexpected keyword argument" in str(exc):
            raise TypeError(f"{self.where}: {exc}") from None
        return False


def subplots(nrows: int = 1, ncols: int = 1, *, size: str = "single", **kw):
    """``plt.subplots`` with one of the named :data:`SIZES` ("single", "wide", "tall",
    "grid"); any other keyword goes to ``plt.subplots``. Draw in :func:`style` to get the
    house style."""
    import matplotlib.pyplot as plt
    if size not in SIZES:
        raise ValueError(f"size must be one of {', '.join(SIZES)}, got {size!r}")
    with _keywords("subplots()"):
        return plt.subplots(nrows, ncols, figsize=SIZES[size], **kw)


def legend_outside(fig, axes=None, where: str = "lower", ncol: int | None = None, **kw):
    """One legend for the whole figure, outside the axes (above or below them; constrained
    layout makes room), so that it covers no data.

    Parameters
    ----------
    fig : Figure
    axes : Axes or sequence of Axes, optional
        Whose labelled artists to list (default: every axes of `fig`); a label is listed once.
    where : {"lower", "upper"}
        Below the axes or above them.
    ncol : int, optional
        Columns (default: every entry in one row, at most 4 a row).
    **kw
        To ``fig.legend``.

    Returns
    -------
    Legend
    """
    if where not in ("lower", "upper"):
        raise ValueError(f"where must be 'lower' or 'upper', got {where!r}")
    axes = fig.axes if axes is None else np.atleast_1d(axes).ravel()
    entries = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(lab, h)
    ncol = ncol or min(len(entries), 4)
    return fig.legend(list(entries.values()), list(entries), loc=f"outside {where} center",
                      ncol=ncol, **kw)


def figure_bytes(fig, fmt: str = "png") -> bytes:
    """The figure as PNG, SVG or PDF bytes, without dates or versions in the file (so that an
    unchanged figure rebuilt gives the same bytes) and with deterministic SVG ids."""
    import matplotlib
    if fmt not in FIGURE_METADATA:
        raise ValueError(f"fmt must be one of {', '.join(FIGURE_METADATA)}, got {fmt!r}")
    buf = io.BytesIO()
    with matplotlib.rc_context({"svg.hashsalt": "workbench"}):
        fig.savefig(buf, format=fmt, metadata=FIGURE_METADATA[fmt])
    return buf.getvalue()


# --------------------------------------------------------------------------- layout check
_NUMERIC = re.compile(r"^[\s\d.,eE+\-\u2212^{}]*$")
_UNIT = re.compile(r"\[[^\]]+\]")


def _tick_text(t: str) -> str:
    return t.replace("$", "").replace("\\mathdefault", "").replace("\\times", "")


def _ticks(axis):
    """The tick labels this axis will draw (text, extent)."""
    return [lab for tick in axis._update_ticks()
            for lab in (tick.label1, tick.label2) if lab.get_visible() and lab.get_text()]


def layout_problems(fig, tolerance: float = 1.0, dpi: float | None = None) -> list[str]:
    """What makes `fig` hard to read, one sentence each (empty when none):

    - text cut off by the figure's edge (titles, labels, legends, annotations);
    - titles and axis labels that overlap one another;
    - an axes' text that crosses the axes' edge (half in, half out: a bar label on the spine);
    - tick labels of one axis that overlap (unrotated ones);
    - a numeric axis with tick labels but without a unit in brackets in its label
      (``"time [s]"``, ``"ratio [-]"``).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Drawn (without rendering) here first, at `dpi`.
    tolerance : float
        Pixels a text may stick out [px].
    dpi : float, optional
        The resolution to check at [1/in] (default: ``savefig.dpi``, as the file is written:
        text extents do not scale exactly with the resolution).

    Returns
    -------
    list of str
    """
    import matplotlib

    if dpi is None:
        dpi = matplotlib.rcParams["savefig.dpi"]
        dpi = fig.dpi if dpi == "figure" else dpi
    old_dpi = fig.dpi
    fig.set_dpi(dpi)
    try:
        return _problems(fig, tolerance)
    finally:
        fig.set_dpi(old_dpi)


def _problems(fig, tolerance):
    fig.draw_without_rendering()
    r = fig._get_renderer()
    fb = fig.bbox
    out = []

    def extent(t):
        return t.get_window_extent(r)

    def clipped(t, where):
        b = extent(t)
        if b.width > 0 and (b.x0 < fb.x0 - tolerance or b.x1 > fb.x1 + tolerance
                            or b.y0 < fb.y0 - tolerance or b.y1 > fb.y1 + tolerance):
            out.append(f"{where} {t.get_text()!r} is cut off by the figure edge")

    texts = [(t, "suptitle" if t is fig._suptitle else "figure text") for t in fig.texts]
    for leg in fig.legends:
        texts += [(t, "legend entry") for t in leg.get_texts()]
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        texts += [(t, "title") for t in (ax.title, ax._left_title, ax._right_title)]
        texts += [(ax.xaxis.label, "x label"), (ax.yaxis.label, "y label")]
        leg = ax.get_legend()
        if leg is not None:
            texts += [(t, "legend entry") for t in leg.get_texts()]
        ab = ax.bbox
        for t in ax.texts:
            if not t.get_visible() or not t.get_text():
                continue
            texts.append((t, "text"))
            b = extent(t)
            inside = (b.x0 >= ab.x0 - tolerance and b.x1 <= ab.x1 + tolerance
                      and b.y0 >= ab.y0 - tolerance and b.y1 <= ab.y1 + tolerance)
            outside = b.x1 <= ab.x0 or b.x0 >= ab.x1 or b.y1 <= ab.y0 or b.y0 >= ab.y1
            if not inside and not outside:
                out.append(f"text {t.get_text()!r} crosses the edge of its axes")
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            if not axis.get_visible():
                continue
            texts.append((axis.offsetText, f"{name} offset text"))
            labels = _ticks(axis)
            texts += [(t, f"{name} tick label") for t in labels]
            # rotated labels' boxes overlap where their glyphs do not: left to the eye
            boxes = sorted((extent(t) for t in labels if t.get_rotation() % 90 == 0),
                           key=(lambda b: b.x0) if name == "x" else (lambda b: b.y0))
            for a, b in zip(boxes, boxes[1:]):
                gap = b.x0 - a.x1 if name == "x" else b.y0 - a.y1
                if gap < -tolerance:
                    out.append(f"{name} tick labels overlap in the axes titled "
                               f"{ax.get_title()!r} ({ax.get_xlabel() or ax.get_ylabel()!r})")
                    break
            numeric = [t for t in labels if _NUMERIC.match(_tick_text(t.get_text()))]
            if numeric and not _UNIT.search(axis.label.get_text()):
                out.append(f"the {name} axis {axis.label.get_text()!r} of the axes titled "
                           f"{ax.get_title()!r} has no unit in brackets")
    for t, where in texts:
        if t.get_visible() and t.get_text():
            clipped(t, where)
    # titles and axis labels against one another
    heads = [t for t, where in texts if t.get_visible() and t.get_text()
             and where in ("suptitle", "figure text", "title", "x label", "y label")]
    boxes = [extent(t) for t in heads]
    for i, j in itertools.combinations(range(len(heads)), 2):
        a, b = boxes[i], boxes[j]
        if min(a.x1, b.x1) - max(a.x0, b.x0) > tolerance and \
                min(a.y1, b.y1) - max(a.y0, b.y0) > tolerance:
            out.append(f"{heads[i].get_text()!r} and {heads[j].get_text()!r} overlap")
    return list(dict.fromkeys(out))


# --------------------------------------------------------------------------- runs
def _axes(ax, n=1, sharex=True, size="single"):
    if ax is not None:
        return ax
    fig, axs = subplots(n, 1, sharex=sharex, size=size, squeeze=False)
    return axs[:, 0] if n > 1 else axs[0, 0]


def plot_position(res, ax=None, label="position y", ref=True, **kw):
    """Position y [mm] (and the reference) against time [s]."""
    with style():
        ax = _axes(ax)
        if ref:
            ax.plot(res.t, res.r * 1e3, "k--", lw=1, label="reference r")
        with _keywords("plot_position()"):
            ax.plot(res.t, res.y * 1e3, label=label, **kw)
        ax.set_ylabel("position [mm]")
        ax.set_xlabel("time [s]")
        ax.legend(loc="best")
    return ax


def plot_command(res, ax=None, label="command u", **kw):
    """Valve command u [V] against time [s]."""
    from .model.valve import U_CENTRE
    with style():
        ax = _axes(ax)
        with _keywords("plot_command()"):
            ax.plot(res.t, res.u, label=label, **kw)
        ax.axhline(U_CENTRE, color="k", lw=0.6, ls=":")
        ax.set_ylabel("valve command [V]")
        ax.set_xlabel("time [s]")
    return ax


def plot_pressures(res, ax=None):
    """Absolute chamber pressures [kPa] against time [s]."""
    with style():
        ax = _axes(ax)
        ax.plot(res.t, res.pa / 1e3, color=PALETTE[0], label="Pa (chamber A)")
        ax.plot(res.t, res.pb / 1e3, color=PALETTE[1], label="Pb (chamber B)")
        ax.set_ylabel("pressure, absolute [kPa]")
        ax.set_xlabel("time [s]")
        ax.legend(loc="best")
    return ax


def plot_modes(res, ax=None):
    """Friction mode per sample as a band on the mode's row (stick, band, slip, end stop), in
    :data:`MODE_COLORS`; the row tells the mode in grey print too. The tick labels give each
    mode's share of the samples."""
    with style():
        ax = _axes(ax)
        m = np.asarray(res.mode)
        names = []
        for code, name in enumerate(res.mode_names):
            sel = m == code
            share = sel.mean()
            names.append(f"{name} ({'< 1' if 0 < share < 0.005 else f'{100 * share:.0f}'} %)")
            if np.any(sel):
                ax.fill_between(res.t, code - 0.4, code + 0.4, where=sel, step="post",
                                color=MODE_COLORS[code % len(MODE_COLORS)], lw=0,
                                label=names[-1])
        ax.set_yticks(range(len(res.mode_names)), names)
        ax.set_ylim(-0.6, len(res.mode_names) - 0.4)
        ax.set_ylabel("friction mode")
        ax.set_xlabel("time [s]")
        ax.grid(False, axis="y")
    return ax


def plot_run(res, ax=None, title=None):
    """One run: position, command, pressures, friction mode (four stacked panels), in the
    house style.

    With `ax` given (a single Axes) only the position panel is drawn on it. Returns the Axes
    (an array of four when it made the figure)."""
    if ax is not None:
        return plot_position(res, ax=ax)
    with style():
        axs = _axes(None, n=4, size="tall")
        plot_position(res, ax=axs[0])
        plot_command(res, ax=axs[1])
        plot_pressures(res, ax=axs[2])
        plot_modes(res, ax=axs[3])
        for a in axs[:-1]:
            a.set_xlabel("")
        if title:
            axs[0].set_title(title)
    return axs
