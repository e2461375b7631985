"""Plots of load spectra (SPEC section 18): exceedance curves beside Rice's formula, rainflow matrices.

They take the result objects of :mod:`mbs.loadspectra` and return a Figure; nothing is shown or saved. Both
are laid out with fixed margins in inches (the ones ``tight_layout`` gave them, with room for wider tick
labels) and drawn once, by ``savefig`` (:mod:`mbs.plots.fastdraw`).
"""
from __future__ import annotations

import numpy as np

from profiles.plots import figure
from psd_reference.linear_model import MAIN_RESPONSES, RESPONSE_UNITS, response_key

from .fastdraw import fixed_layout, fixed_title, freeze_minor_ticks

#: height of one line of a 9 pt figure title [in]
TITLE_LINE_IN = 0.16


def _grid(figsize):
    fig = figure(figsize=figsize)
    axes = fig.subplots(2, 2)
    return fig, [(ax, name, response_key(name), RESPONSE_UNITS[name]) for ax, name in zip(axes.ravel(),
                                                                                          MAIN_RESPONSES)]


def _unit(unit: str) -> str:
    return "static load" if unit == "-" else unit


def plot_crossings(lc, title: str | None = None):
    """N(a) [up-crossings per km] of CGA, PSA, NGDLC, MGDLC (right main): counted on the band-limited and the
    full record, with Rice's formula from the PEM (linear prediction) and from the run's Welch PSD.

    Parameters
    ----------
    lc : mbs.loadspectra.LevelCrossings
    """
    fig, panels = _grid((11, 8))
    for ax, name, key, unit in panels:
        a = lc.levels[key]
        ax.semilogy(a, np.where(lc.full_per_km[key] > 0, lc.full_per_km[key], np.nan), color="0.55", lw=0.9,
                    label="counted, full record")
        ax.semilogy(a, np.where(lc.band_per_km[key] > 0, lc.band_per_km[key], np.nan), color="C0", lw=1.4,
                    label=f"counted, {lc.band[0]:g}-{lc.band[1]:g} Hz")
        rice = lc.rice_per_km(key, "pem")
        if rice is not None:
            p = lc.rice_pem[key]
            ax.semilogy(a, rice, color="C3", lw=1.3,
                        label=f"Rice, PEM (sigma {p.sigma:.3g}, N0 {p.nu0 * 1e3 / lc.speed_mps:.0f}/km)")
            for k in (-3, -2, -1, 1, 2, 3):
                ax.axvline(p.mean + k * p.sigma, color="C3", lw=0.5, ls=":")
        welch = lc.rice_per_km(key, "welch")
        if welch is not None:
            p = lc.rice_welch[key]
            ax.semilogy(a, welch, color="k", lw=0.9, ls="--", label=f"Rice, run's Welch PSD (sigma {p.sigma:.3g})")
        counted = np.concatenate([lc.band_per_km[key], lc.full_per_km[key]])
        positive = counted[counted > 0]
        if positive.size:
            ax.set_ylim(0.5 / lc.distance_km, 100.0 * positive.max())  # headroom: the legend above the curves
        ax.set_xlabel(f"level a [{_unit(unit)}]")
        ax.set_ylabel("up-crossings of a per km")
        fixed_title(ax, name if key == name else f"{name} (right main)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6.5, loc="upper right", framealpha=0.8)
    dotted = "; dotted: PEM mean +/- 1, 2, 3 sigma" if lc.rice_per_km(lc.names[0], "pem") is not None else ""
    note = (f"Level crossings over {lc.distance_km:.3g} km ({lc.duration_s:g} s); lowest drawn: one crossing in "
            f"the record{dotted}.\n{lc.note}")
    text = f"{title}\n{note}" if title else note
    fig.suptitle(text, fontsize=9)
    # tight_layout's margins for this figure (10^k tick labels on the left), the title's lines on top
    fixed_layout(fig, left=0.75, right=0.15, bottom=0.59, top=0.52 + TITLE_LINE_IN * (text.count("\n") + 1),
                 hspace=0.29, wspace=0.15)
    freeze_minor_ticks(fig)
    return fig


def plot_rainflow(rf, title: str | None = None):
    """Rainflow range-mean matrices [cycles per km, log colour] of CGA, PSA, NGDLC, MGDLC (right main).

    Parameters
    ----------
    rf : mbs.loadspectra.Rainflow
    """
    from matplotlib.colors import LogNorm

    fig, panels = _grid((11, 8))
    for ax, name, key, unit in panels:
        mat = rf.matrices[key]
        data = np.ma.masked_less_equal(mat.per_km.T, 0.0)
        if data.count():
            mesh = ax.pcolormesh(mat.range_edges, mat.mean_edges, data, cmap="viridis",
                                 norm=LogNorm(vmin=float(data.min()), vmax=float(data.max())))
            fig.colorbar(mesh, ax=ax, label="cycles per km")
        head = f"{name}{'' if key == name else ' (right main)'}: {mat.total_per_km:.4g} cycles/km"
        if mat.damage_per_km is not None:
            head += f", D = {mat.damage_per_km:.3g} /km (m = {rf.sn_slope:g})"
        fixed_title(ax, head, fontsize=9)
        ax.set_xlabel(f"range [{_unit(unit)}]")
        ax.set_ylabel(f"mean [{_unit(unit)}]")
    note = (f"Rainflow (ASTM E1049-85, full record) over {rf.distance_km:.3g} km; half cycles count 1/2"
            + ("" if rf.sn_slope is None else
               f"; D = sum n S^m per km, S-N slope m = {rf.sn_slope:g}, C = 1 in the response's unit (relative)"))
    text = f"{title}\n{note}" if title else note
    fig.suptitle(text, fontsize=9)
    # tight_layout's margins for this figure (mean tick labels such as -0.025 on the left, the colour bars'
    # labels on the right), the title's lines on top
    fixed_layout(fig, left=0.84, right=0.26, bottom=0.59, top=0.50 + TITLE_LINE_IN * (text.count("\n") + 1),
                 hspace=0.27, wspace=0.22)
    freeze_minor_ticks(fig)
    return fig
