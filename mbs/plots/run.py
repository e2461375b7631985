"""Plots of time-domain runs (matplotlib imported only when a plot is made; figures are returned).

A record of a 1 ms output over minutes is far more samples than a figure has pixels: the time histories are
drawn as min/max envelopes per pixel column (every extreme is kept, nothing is aliased away), the
band-limited record (SPEC section 11, the one ``peak`` and the exceedances are read from) over the full one.
The Welch PSDs (10 001 frequencies for 20 s segments at 1 ms) are drawn through each pixel column's
smallest and largest value (:func:`minmax_columns`, log-spaced columns), so every peak and notch stays.
Both figures are laid out with fixed margins (in inches) instead of ``tight_layout``, which would draw
every tick label once more only to measure it: each figure is drawn once, by ``savefig``; a log axis's minor
ticks are drawn as one line each (:mod:`mbs.plots.fastdraw`).
"""
from __future__ import annotations

import numpy as np

from profiles.plots import figure
from psd_reference.aircraft import KMH
from psd_reference.linear_model import MAIN_RESPONSES, RESPONSE_UNITS, response_key
from psd_reference.plots import response_grid

from .fastdraw import fixed_layout, fixed_title, freeze_minor_ticks

LEAD_IN_COLOUR = "#f2e6c9"
#: the time histories' legend: its top below the figure's top (under a two-line 10 pt title), and the room
#: it takes with its gap to the axes [in]
LEGEND_TOP_IN, LEGEND_HEIGHT_IN = 0.58, 0.36
#: envelope columns of a time-history panel (about the pixel width of the 11 in figure at 100 dpi)
ENVELOPE_COLUMNS = 1000


def envelope(t, x, columns: int = ENVELOPE_COLUMNS):
    """(t_mid, lower, upper) per column of ``columns`` equal sample blocks; the record itself if it is short.

    Every sample lies in one block, so the envelope holds the record's every extreme.
    """
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    n = x.size
    if n <= 2 * columns:
        return t, x, x
    edges = np.linspace(0, n, columns + 1).astype(int)
    lo = np.minimum.reduceat(x, edges[:-1])
    hi = np.maximum.reduceat(x, edges[:-1])
    mid = t[(edges[:-1] + edges[1:] - 1) // 2]
    return mid, lo, hi


#: pixel columns of a Welch panel (about its width at 100 dpi)
PSD_COLUMNS = 500


def minmax_columns(x, y, columns: int, log: bool = False) -> np.ndarray:
    """Indices of the points to draw: in each of ``columns`` equal columns of x, its smallest and largest y.

    x must be increasing (positive if ``log``: columns equal in log x). Returned in increasing order, so a
    line through them passes through every column's extremes; a column of one or two points keeps them.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.size <= 2 * columns:
        return np.arange(x.size)
    u = np.log(x) if log else x
    col = np.minimum(((u - u[0]) / (u[-1] - u[0]) * columns).astype(np.int64), columns - 1)
    order = np.lexsort((y, col))  # by column, then by y
    sorted_col = col[order]
    first = np.r_[True, sorted_col[1:] != sorted_col[:-1]]
    last = np.r_[sorted_col[1:] != sorted_col[:-1], True]
    return np.unique(np.concatenate([order[first], order[last]]))


def _band_records(result, stats, band):
    if stats is not None and stats.band_series:
        return stats.band_series, stats.band
    from ..statistics import band_limit
    fs = 1.0 / result.settings["output_dt_s"]
    return {response_key(k): band_limit(result.series[response_key(k)], fs, band) for k in MAIN_RESPONSES}, band


def plot_time_histories(result, title: str | None = None, stats_start: float | None = None, stats=None,
                        band=None, events=None):
    """CGA, PSA, NGDLC, MGDLC (right main) against time: band-limited over full record, lead-in shaded.

    Parameters
    ----------
    result : mbs.simulate.RunResult
    stats : mbs.statistics.Statistics, optional
        Its band-limited records and thresholds are drawn (else the band is recomputed, 0.1-30 Hz default).
    events : ndarray (nt, 3), optional
        The discrete events' part of the wheel inputs (n, r, l) [m]: a strip of the applied inputs q with
        the events alone drawn over them.
    A strip of speed and nose-wheel station is added when the speed varies or the profile is a replay's.
    """
    from psd_reference.pem import DEFAULT_BAND_HZ

    band_rec, band = _band_records(result, stats, DEFAULT_BAND_HZ if band is None else band)
    t = result.t
    t0 = result.stats_start if stats_start is None else stats_start
    replay = (result.settings.get("excitation") or {}).get("source") == "measured"
    strip = bool(np.ptp(result.v) > 1e-9 or (replay and result.station is not None))
    n_top = int(strip) + int(events is not None)
    n = len(MAIN_RESPONSES) + n_top
    fig = figure(figsize=(11, 2.0 * n + 1.2))
    axes = fig.subplots(n, 1, sharex=True, gridspec_kw={"height_ratios": [0.6] * n_top + [1.0] * 4})
    lead = (t[0], t0) if t0 > t[0] else None
    t1 = t[-1] if result.stats_end is None else result.stats_end
    tail = (t1, t[-1]) if t1 < t[-1] else None
    if strip:
        ax = axes[0]
        ax.plot(t, result.v / KMH, color="k", lw=1.0)
        ax.set_ylabel("speed [km/h]")
        ax.grid(True, alpha=0.3)
        if result.station is not None:
            ax2 = ax.twinx()
            ax2.plot(t, result.station, color="C2", lw=1.0)
            ax2.set_ylabel("nose station [m]", color="C2")
            ax2.tick_params(axis="y", colors="C2")
        for span in (lead, tail):
            if span:
                ax.axvspan(*span, color=LEAD_IN_COLOUR, lw=0)
    if events is not None:
        ax = axes[int(strip)]
        for i, (g, label) in enumerate(zip("nrl", ("nose", "right main", "left main"))):
            ax.plot(t, 1e3 * result.q[:, i], color=f"C{i}", lw=0.6, alpha=0.6, label=f"q {label} (applied)")
            ax.plot(t, 1e3 * np.asarray(events)[:, i], color=f"C{i}", lw=1.4, ls="--", label=f"event {label}")
        ax.set_ylabel("wheel input [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", ncol=3, fontsize=7, frameon=False)
        for span in (lead, tail):
            if span:
                ax.axvspan(*span, color=LEAD_IN_COLOUR, lw=0)
    thresholds = {}
    for e in (stats.exceedances if stats is not None else ()):
        thresholds.setdefault(e.threshold.name, []).append(e)
    for ax, name in zip(axes[n_top:], MAIN_RESPONSES):
        key = response_key(name)
        tm, lo, hi = envelope(t, result.series[key])
        ax.fill_between(tm, lo, hi, color="0.70", lw=0, label="full record")
        tm, lo, hi = envelope(t, band_rec[key])
        ax.fill_between(tm, lo, hi, color="C0", lw=0, label=f"band {band[0]:g}-{band[1]:g} Hz")
        if lead:
            ax.axvspan(*lead, color=LEAD_IN_COLOUR, lw=0, zorder=0,
                       label="lead-in" + (" and run-out" if tail else "") + " (not in statistics)")
        if tail:
            ax.axvspan(*tail, color=LEAD_IN_COLOUR, lw=0, zorder=0)
        for i, e in enumerate(thresholds.get(key, [])):
            v = e.threshold.value
            text = (f"{e.threshold.value_g:.3g} g" if e.threshold.value_g is not None else f"{v:.3g}")
            ls = "--" if i == 0 else ":"
            ax.axhline(v, color="C3", lw=0.9, ls=ls)
            ax.axhline(-v, color="C3", lw=0.9, ls=ls)
            ax.text(t[-1] if i % 2 == 0 else t0, v, f" +/-{text}: {e.count} in band, {e.count_full} in full record ",
                    ha="right" if i % 2 == 0 else "left", va="top", fontsize=7, color="C3")
        if name in ("CGA", "PSA") and key in thresholds:  # keep the 0.4 g lines in view with the response
            top = max(np.max(np.abs(result.series[key])), max(e.threshold.value for e in thresholds[key]))
            ax.set_ylim(-1.1 * top, 1.1 * top)
        ax.set_ylabel(f"{name} [{RESPONSE_UNITS[name]}]")
        ax.grid(True, alpha=0.3)
    handles, labels = axes[-1].get_legend_handles_labels()
    # the legend's top just under the two-line title, the axes just under the legend (inches from the top)
    legend_top = LEGEND_TOP_IN if title else 0.05
    fig.legend(handles, labels, loc="upper right", ncol=len(labels), fontsize=8, frameon=False,
               bbox_to_anchor=(0.99, 1.0 - legend_top / fig.get_size_inches()[1]))
    axes[-1].set_xlabel("time [s] (0 = the scenario's start)" if result.t[0] < 0 else "time [s]")
    axes[-1].set_xlim(t[0], t[-1])
    if title:
        window = f"statistics {t0:g}-{t1:g} s"
        fig.suptitle(f"{title}\nband-limited {band[0]:g}-{band[1]:g} Hz (blue) over the full record (grey), "
                     f"min/max per column; {window}", fontsize=10)
    # the margins tight_layout gave this figure: tick labels and y label on the left (the station axis on
    # the right of the strip), the two-line title and the legend on top
    fixed_layout(fig, left=0.88, right=0.75 if strip and result.station is not None else 0.16, bottom=0.58,
                 top=legend_top + LEGEND_HEIGHT_IN, hspace=0.12)
    return fig


def plot_welch(stats, pem=None, title: str | None = None, nonstationary: str | None = None):
    """Welch PSDs of the four responses with their 95 % band, over the PEM reference when given.

    Parameters
    ----------
    stats : mbs.statistics.Statistics
    pem : psd_reference.pem.PEMResult, optional
    nonstationary : str, optional
        Why the record is not stationary (e.g. ``"speed 220 -> 3.6 km/h"``). The chi-square band of the
        Welch estimate assumes a stationary record: for a non-stationary one no band is drawn, and the
        legend and the note say that the PSD is the average over the window of a changing spectrum.
    """
    fig, panels = response_grid((11, 8))
    sel = stats.freq > 0
    f = stats.freq[sel]
    for ax, name, key, unit in panels:
        p = stats.psd[key][sel]
        keep = minmax_columns(f, p, PSD_COLUMNS, log=True)
        f_draw, p = f[keep], p[keep]
        if nonstationary is None:
            ax.fill_between(f_draw, p * stats.ci_low, p * stats.ci_high, color="C0", alpha=0.25, lw=0,
                            label=f"95 % band ({stats.dof:.1f} dof)")
            label = f"time-domain run (rms {stats.rms[key]:.4g})"
        else:
            label = f"time-domain run, window average (rms {stats.rms[key]:.4g})\nno 95 % band: not stationary"
        ax.loglog(f_draw, p, lw=0.9, color="C0", label=label)
        if pem is not None:
            ax.loglog(pem.freq, pem.psd[key], lw=1.3, color="C3", label=f"PEM (rms {pem.rms[key]:.4g})")
        for edge in stats.band:
            ax.axvline(edge, color="0.5", lw=0.6, ls=":")
        fixed_title(ax, name)
        ax.legend(fontsize=7, loc="lower left")
    if nonstationary is None:
        note = (f"Welch {stats.segment_s:g} s segments, {stats.dof:.1f} dof, window {stats.window[0]:g}-"
                f"{stats.window[1]:g} s; rms over {stats.band[0]:g}-{stats.band[1]:g} Hz (dotted)"
                + (" - FEW DOF: wide band" if stats.dof_low else ""))
    else:
        note = (f"Non-stationary record ({nonstationary}): Welch {stats.segment_s:g} s segments averaged over "
                f"{stats.window[0]:g}-{stats.window[1]:g} s,\na mean of a changing spectrum: no chi-square band "
                f"(it assumes a stationary record); rms over {stats.band[0]:g}-{stats.band[1]:g} Hz (dotted)")
    for ax, *_ in panels[2:]:
        ax.set_xlabel("frequency [Hz]")
    text = f"{title}\n{note}" if title else note
    fig.suptitle(text)
    # the margins tight_layout gave this figure, the top one line of the title (0.2 in) more or less
    fixed_layout(fig, left=0.78, right=0.15, bottom=0.61, top=0.52 + 0.2 * (text.count("\n") + 1), hspace=0.135,
                 wspace=0.18)
    freeze_minor_ticks(fig)
    return fig


def plot_touchdown(result, ac, scenario, loads: dict, title: str, t_max: float | None = None, laws=None):
    """Touchdown time histories (SPEC section 17): per gear the vertical ground load over its static load at
    rest, the stroke from full extension with the total stroke S, and the CG and pilot-station load
    factors with the lift over the weight; the impact's first seconds (default: up to the lift blend's
    end plus 2 s, at most the scenario's duration)."""
    from ..touchdown import touchdown_series
    cols = touchdown_series(result, ac, scenario, laws)
    t = cols["t_s"]
    end = scenario.hold_s + scenario.dump_s + 2.0 if t_max is None else float(t_max)
    keep = (t >= 0.0) & (t <= min(end, float(scenario.duration)))  # the analysed window (no run-out)
    fig = figure(figsize=(11, 9), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    names = {"n": "nose", "r": "right main", "l": "left main"}
    colours = {"n": "C0", "r": "C3", "l": "C1"}
    ax = axes[0]
    for g in ("n", "r", "l"):
        d = loads["gears"][g]
        ax.plot(t[keep], cols[f"load_over_static_{g}"][keep], color=colours[g], lw=1.0,
                ls="--" if g == "l" else "-",
                label=f"{names[g]}: max {d['max_vertical_load_N'] / 1e3:.0f} kN = "
                      f"{d['max_vertical_load_over_static']:.2f} x static at {d['max_vertical_load_time_s']:.3f} s")
    ax.set_ylabel("vertical ground load / static load at rest")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    for g in ("n", "r", "l"):
        d = loads["gears"][g]
        ax.plot(t[keep], cols[f"stroke_from_full_extension_{g}_m"][keep], color=colours[g], lw=1.0,
                ls="--" if g == "l" else "-",
                label=f"{names[g]}: max {d['max_stroke_from_full_extension_m']:.3f} m at {d['max_stroke_time_s']:.3f} s")
        if d["total_stroke_m"] is not None and g != "l":
            ax.axhline(d["total_stroke_m"], color=colours[g], lw=0.7, ls=":",
                       label=f"total stroke S ({names[g] if g == 'n' else 'mains'}) {d['total_stroke_m']:.3f} m")
    ax.set_ylabel("stroke from full extension [m]")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(True, alpha=0.3)
    ax = axes[2]
    lf = loads["load_factor"]
    ax.plot(t[keep], cols["n_cg"][keep], color="k", lw=1.0, label=f"CG: max {lf['cg']['max']:.2f}")
    ax.plot(t[keep], cols["n_pilot"][keep], color="C2", lw=1.0, label=f"pilot station: max {lf['pilot']['max']:.2f}")
    ax.plot(t[keep], cols["lift_N"][keep] / scenario.weight_N, color="0.5", lw=1.0, ls="--",
            label="lift / weight")
    ax.set_ylabel("load factor n = 1 + a/g")
    ax.set_xlabel("t [s] from main-gear contact")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(True, alpha=0.3)
    fig.suptitle(f"{title}\nvertical model: spin-up and spring-back drag loads not included", fontsize=9)
    return fig


def time_history_view(result, with_inputs: bool = False):
    """What :func:`plot_time_histories` reads of a run (t, v, station, the main responses' series, settings,
    the window; q with ``with_inputs``): a fifth of the run's arrays, to be pickled to the figure process."""
    from types import SimpleNamespace

    keys = [response_key(k) for k in MAIN_RESPONSES]
    return SimpleNamespace(t=result.t, v=result.v, station=result.station, settings=result.settings,
                           stats_start=result.stats_start, stats_end=result.stats_end,
                           series={k: result.series[k] for k in keys}, q=result.q if with_inputs else None)


def png_jobs(folder, result, stats, pem, crossings, cycles, title: str, nonstationary: str | None = None,
             events=None, touchdown=None) -> list:
    """The figure jobs of ``taxisim run`` for :class:`mbs.plots.render.PngRenderer`: timeseries.png,
    welch.png, crossings.png, rainflow.png and, with ``touchdown=(ac, scenario, loads, laws)``, touchdown.png
    in ``folder``."""
    from pathlib import Path

    from .loadspectra import plot_crossings, plot_rainflow

    folder = Path(folder)
    jobs = [(plot_time_histories, (time_history_view(result, events is not None), title),
             {"stats": stats, "events": events}, folder / "timeseries.png"),
            (plot_welch, (stats, pem, title), {"nonstationary": nonstationary}, folder / "welch.png"),
            (plot_crossings, (crossings, title), {}, folder / "crossings.png"),
            (plot_rainflow, (cycles, title), {}, folder / "rainflow.png")]
    if touchdown is not None:
        ac, scenario, loads, laws = touchdown
        jobs.append((plot_touchdown, (result, ac, scenario, loads, title), {"laws": laws}, folder / "touchdown.png"))
    return jobs
