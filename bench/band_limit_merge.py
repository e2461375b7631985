"""Issue 21: how much the ensemble numbers move with the merged band-limit filter.

The ensembles used a zero-padded FFT brick wall until issue 21; they now use mbs.statistics.band_limit
(the brick wall on the record's even extension, the filter of every run's statistics). This script runs
the same ensembles once and reduces them with both filters (the old one is written out here), printing
the summary numbers side by side: fraction of analysed windows inside the 95 % interval per response and
the largest relative change of a window variance.

    PYTHONPATH=. python bench/band_limit_merge.py [--engine reference|fast|exudyn] [--seeds N]
"""
import argparse
import math

import numpy as np

from mbs.studies import ensemble as E
from profiles.psd_models import get_preset
from psd_reference.aircraft import load_aircraft
from psd_reference.nonstationary import roll, scenario_aircraft


def zero_pad_band_limit(y, fs, band=(0.1, 30.0), axis=-1):
    """The ensembles' filter before issue 21: brick wall on the record zero-padded to 2^ceil(log2 2n)."""
    y = np.asarray(y, dtype=float)
    n = y.shape[axis]
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    Y = np.fft.rfft(y, nfft, axis=axis)
    f = np.fft.rfftfreq(nfft, 1.0 / fs)
    Y *= ((f >= band[0]) & (f <= band[1]))
    return np.fft.irfft(Y, nfft, axis=axis)[..., :n]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--engine", default="fast")
    ap.add_argument("--seeds", type=int, default=12)
    args = ap.parse_args()
    ac0 = load_aircraft()
    road = get_preset("asphalt-china")
    merged = E.band_limit
    for name in ("takeoff", "landing"):
        run = roll(name, ac0)
        ac = scenario_aircraft(run, ac0)
        hist = []
        orig = E.ensemble_statistics

        def capture(histories, *a, **k):
            hist.append((histories, a, k))
            return orig(histories, *a, **k)

        E.ensemble_statistics = capture
        try:
            new = E.run_ensemble(ac, road, run, range(1, args.seeds + 1), engine=args.engine)
        finally:
            E.ensemble_statistics = orig
        E.band_limit = zero_pad_band_limit
        try:
            h, a, k = hist[0]
            old = orig(h, *a, **k)
        finally:
            E.band_limit = merged
        so, sn = old.summary(), new.summary()
        sel = new.analysed
        print(f"{name} ({args.engine}, {args.seeds} seeds, {int(sel.sum())} windows analysed)")
        for r in E.ENSEMBLE_RESPONSES:
            rel = np.max(np.abs(new.mean[r][sel] / old.mean[r][sel] - 1.0))
            rel_all = np.max(np.abs(new.mean[r] / old.mean[r] - 1.0))
            print(f"  {r:6s} inside {so['fraction_inside'][r]:.3f} -> {sn['fraction_inside'][r]:.3f}   "
                  f"dof ratio {so['dof_ratio_empirical_over_theory_median'][r]:.3f} -> "
                  f"{sn['dof_ratio_empirical_over_theory_median'][r]:.3f}   max |rel change| of a window "
                  f"variance: analysed {rel:.2e}, all windows {rel_all:.2e}")


if __name__ == "__main__":
    main()
