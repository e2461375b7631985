"""Figures of the validation harness (:mod:`mbs.studies.validation`); each returns a Figure, nothing is saved."""
from __future__ import annotations

from profiles.plots import figure
from psd_reference.linear_model import MAIN_RESPONSES
from psd_reference.plots import finish_grid, response_grid

from ..studies.validation import COMPARE_BAND_HZ, percent_text

_ENGINE_LABEL = {"exudyn": "Exudyn, linear mode (Welch)", "fast": "fast engine, linear mode (Welch)"}


def plot_linear_check(res: dict):
    """Welch PSDs of the linear runs (either engine) with their 95 % band over the window-smoothed PEM, per response."""
    sp = res["_spectra"]
    f = sp["freq"]
    sel = (f >= COMPARE_BAND_HZ[0]) & (f <= COMPARE_BAND_HZ[1])
    fig, panels = response_grid()
    for ax, k, _, unit in panels:
        s = sp[k]
        r = res["responses"][k]
        ax.fill_between(f[sel], s["lower"][sel], s["upper"][sel], color="C0", alpha=0.25, label="95 % band")
        ax.loglog(f[sel], s["psd"][sel], color="C0", lw=0.8, label=_ENGINE_LABEL[res.get("engine", "exudyn")])
        ax.loglog(f[sel], s["pem"][sel], color="k", lw=1.2, label="PEM (window-smoothed)")
        ax.set_title(f"{k}: {percent_text(r['fraction_in_band'])} in band, var. ratio {r['variance_ratio']:.3f}")
    panels[0][0].legend(fontsize=8)
    return finish_grid(fig, panels, f"linear check: {res['pavement']}, {res['speed_kmh']:g} km/h, "
                                    f"{res['coherence']} coherence, {res['record_s']:.0f} s")


def plot_rms_ratios(nonlinear: list, limit: float = 0.10):
    """rms of the nonlinear runs over the statistically linearised PEM, against roughness scale, per speed.

    The x ticks are the roughness scales run (plain numbers); the shaded band is +/- ``limit``, the error
    above which :func:`mbs.studies.validation.statements` reports a condition.
    """
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    speeds = sorted({r["speed_kmh"] for r in nonlinear})
    scales = sorted({r["roughness_scale"] for r in nonlinear})
    fig = figure(figsize=(14, 4.4), layout="constrained")
    axes = fig.subplots(1, len(MAIN_RESPONSES), sharey=True)
    for ax, k in zip(axes, MAIN_RESPONSES):
        for v in speeds:
            rows = sorted((r for r in nonlinear if r["speed_kmh"] == v), key=lambda r: r["roughness_scale"])
            ax.semilogx([r["roughness_scale"] for r in rows], [r["rms_ratio"][k] for r in rows], "o-",
                        label=f"{v:g} km/h")
        ax.axhspan(1.0 - limit, 1.0 + limit, color="0.85", zorder=0, label=f"$\\pm${100 * limit:g} % of the PEM")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.xaxis.set_major_locator(FixedLocator(scales))
        ax.xaxis.set_major_formatter(lambda x, _: f"{x:g}")
        ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlim(scales[0] / 1.3, scales[-1] * 1.3)
        ax.set_title(k)
        ax.set_xlabel("roughness scale (Gd x)")
        ax.grid(True, which="major", alpha=0.3)
    axes[0].set_ylabel("rms nonlinear / statistically linearised PEM")
    axes[0].legend(fontsize=8, loc="best")
    return fig
