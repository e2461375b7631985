"""Benchmark: three correlated tracks of 3 km at 0.05 m with isotropic coherence (target <= 0.5 s).

Prints the time of ``profiles.synthesis.synthesize`` (median of 5 runs) and the ratio against a direct sum
of cosines over the same harmonics, measured in the same run on a short piece of the profile and scaled
to the full length (the direct sum costs the same per station everywhere). The baseline sums the
combined coefficients ``Z_jk`` (one cosine per track and harmonic), the cheapest direct form.

Run: ``python bench/bench_profiles.py``
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from profiles.psd_models import get_preset
from profiles.synthesis import harmonics, synthesize

TRACKS = (0.0, 2.86, -2.86)
LENGTH, DX, TARGET_S = 3000.0, 0.05, 0.5


def main():
    model = get_preset("asphalt-china")
    synthesize(model, TRACKS, length=LENGTH, dx=DX, seed=0)  # warm-up (imports, FFT plans)
    times = []
    for seed in range(5):
        t = time.perf_counter()
        synthesize(model, TRACKS, length=LENGTH, dx=DX, seed=seed, coherence="isotropic")
        times.append(time.perf_counter() - t)
    t_fft = statistics.median(times)

    h = harmonics(model, TRACKS, length=LENGTH, dx=DX, seed=0)
    nx = int(round(LENGTH / DX)) + 1
    piece = 500
    x = DX * np.arange(piece)
    t = time.perf_counter()
    direct = h.evaluate_direct(x)
    t_piece = time.perf_counter() - t
    t_direct = t_piece * nx / piece
    err = np.max(np.abs(direct - h.evaluate_fft()[:, :piece])) / np.max(np.abs(direct))
    print(f"synthesis, 3 tracks x {nx} stations ({LENGTH:g} m at {DX:g} m), {h.n.size} harmonics in total:")
    print(f"  FFT spectral representation: {t_fft:.3f} s (median of 5; target <= {TARGET_S} s: "
          f"{'met' if t_fft <= TARGET_S else 'MISSED'})")
    print(f"  direct sum of cosines:       {t_direct:.1f} s (timed on {piece} stations: {t_piece:.3f} s, scaled)")
    print(f"  ratio direct / FFT:          {t_direct / t_fft:.0f}x; max relative difference {err:.1e}")


if __name__ == "__main__":
    main()
