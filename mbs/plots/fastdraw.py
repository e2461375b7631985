"""Drawing a figure once, cheaply: what matplotlib's layout machinery would otherwise redo at every draw.

A figure of a run is drawn once, by ``savefig``. Most of that draw is not the data (decimated to the pixel
columns already, :func:`mbs.plots.run.envelope`) but the axes' furniture: matplotlib makes a full ``Tick``
(two marker lines, a grid line and two texts, each with its own properties) for every minor tick of a log
axis, 8 per decade, and measures every tick label again to place the axis labels and titles. Here:

- :func:`fixed_layout`: subplot margins given in inches (instead of ``tight_layout``, which draws every
  tick label once more only to measure it);
- :func:`freeze_minor_ticks`: a log axis's minor ticks (the positions its own locator gives at the final
  view limits and axes size) drawn as one marker line per axis and one line collection of grid lines per
  axes, the same marks, sizes, colours and alpha, instead of a ``Tick`` per position;
- :func:`fixed_title`: an axes title at the axes' top plus its usual pad, without the automatic search
  for tick labels above the axes (which measures every tick of the axes; these axes have none on top).

The figures look the same (same ticks, same grid); each costs about a third of the draw time.
"""
from __future__ import annotations

import numpy as np


def fixed_layout(fig, left: float, right: float, bottom: float, top: float, hspace: float, wspace: float = 0.2):
    """Subplot margins given in inches (the figure is then drawn once, by savefig, not measured first)."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1.0 - right / w, bottom=bottom / h, top=1.0 - top / h,
                        hspace=hspace, wspace=wspace)


def fixed_title(ax, text: str, **kw):
    """``ax.set_title(text)`` at the axes' top (y = 1 in axes coordinates, the default place) with the usual
    pad, placed once: no tick label is above these axes, so the automatic search would find nothing."""
    return ax.set_title(text, y=1.0, **kw)


def _minor_grid_style(axis) -> dict | None:
    """The grid line properties matplotlib would give the minor ticks of ``axis`` (None: no minor grid)."""
    import matplotlib as mpl

    kw = getattr(axis, "_minor_tick_kw", {})
    if not kw.get("gridOn", False):
        return None
    return {"color": kw.get("grid_color", mpl.rcParams["grid.color"]),
            "linewidth": kw.get("grid_linewidth", mpl.rcParams["grid.linewidth"]),
            "linestyle": kw.get("grid_linestyle", mpl.rcParams["grid.linestyle"]),
            "alpha": kw.get("grid_alpha", mpl.rcParams["grid.alpha"]),
            "zorder": _axis_zorder()}


def _axis_zorder() -> float:
    """The z-order matplotlib draws an axis (ticks, grid) at: below everything, below lines, or above all."""
    import matplotlib as mpl

    below = mpl.rcParams["axes.axisbelow"]
    return 0.5 if below is True else 1.5 if below == "line" else 2.5


def freeze_minor_ticks(fig) -> None:
    """Replace the minor ticks of every log axis of ``fig`` by one marker line (the tick marks) and one line
    collection (the minor grid, if it is on) per axis: the positions its minor locator gives now, at the
    final view limits and axes size (call it last, after the layout and the limits are set)."""
    import matplotlib as mpl
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.markers import TICKDOWN, TICKLEFT
    from matplotlib.ticker import NullLocator

    found = []  # first every axis's ticks: shared axes share their locators
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() != "log" or isinstance(axis.get_minor_locator(), NullLocator):
                continue
            lo, hi = sorted(axis.get_view_interval())
            values = np.asarray(axis.get_minorticklocs(), dtype=float)  # without those on a major tick
            values = values[(values >= lo * (1 - 1e-10)) & (values <= hi * (1 + 1e-10))]  # those drawn
            found.append((ax, axis, values, _minor_grid_style(axis)))
    for ax, axis, values, style in found:
        axis.set_minor_locator(NullLocator())
        if not values.size:
            continue
        name = axis.axis_name
        rc = f"{name}tick.minor"
        color = mpl.rcParams[f"{name}tick.color"]
        size, width = mpl.rcParams[f"{rc}.size"], mpl.rcParams[f"{rc}.width"]
        if name == "x":
            trans, xy, marker = ax.get_xaxis_transform(), (values, np.zeros_like(values)), TICKDOWN
        else:
            trans, xy, marker = ax.get_yaxis_transform(), (np.zeros_like(values), values), TICKLEFT
        # add_artist, not add_line: the marks must not enter the data limits (autoscaling)
        ax.add_artist(Line2D(*xy, transform=trans, linestyle="none", marker=marker, markersize=size,
                             markeredgewidth=width, color=color, clip_on=False, zorder=_axis_zorder()))
        if style is not None:
            segs = ([[(v, 0.0), (v, 1.0)] for v in values] if name == "x" else
                    [[(0.0, v), (1.0, v)] for v in values])
            ax.add_artist(LineCollection(segs, transform=trans, colors=style["color"],
                                         linewidths=style["linewidth"], linestyles=style["linestyle"],
                                         alpha=style["alpha"], zorder=style["zorder"]))
