"""Tests of mbs.spectra: Welch bands, the window kernel, band variances, the variance check."""
import numpy as np
import pytest
from scipy import signal, stats

from mbs.spectra import (
    fraction_in_band,
    smooth_reference,
    variance_check,
    welch_band_variance,
    welch_bands,
    window_kernel,
)

FS = 100.0


def test_reproduces_scipy_welch():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((2, 6000))
    est = welch_bands(x, FS, segment_s=5.0)
    f, p = signal.welch(x, fs=FS, window="hann", nperseg=500, noverlap=250, detrend="constant")
    np.testing.assert_array_equal(est.freq, f)
    np.testing.assert_allclose(est.psd, p, rtol=1e-14)
    assert est.n_segments == 23 and est.dof[0] == pytest.approx(est.dof[5] / 2)


def test_white_noise_coverage_is_95_percent():
    """Seeded: 400 records, each bin's 95 % band should hold the true PSD 95 % of the time.

    The pooled coverage over 400 records x 240 bins has a binomial standard error below
    sqrt(0.95*0.05/96000) = 0.0007, but bins of one record are correlated (overlapping Hann
    segments), so the test uses 4 standard errors of the per-record coverage instead.
    """
    rng = np.random.default_rng(12345)
    sigma2 = 1.0
    true = 2 * sigma2 / FS  # one-sided density of unit white noise sampled at FS
    per_record = []
    for _ in range(400):
        est = welch_bands(rng.standard_normal(12000), FS, segment_s=5.0)
        sel = slice(1, -1)  # interior bins (0 and Nyquist carry half the dof and are checked below)
        per_record.append(np.mean((est.lower[sel] <= true) & (true <= est.upper[sel])))
    per_record = np.array(per_record)
    se = per_record.std(ddof=1) / np.sqrt(per_record.size)
    # 4 standard errors: 99.994 % two-sided (normal, 400 records); the 1e-3 covers the chi-square
    # approximation of a Welch estimate with the equivalent dof (its coverage error is of that order)
    assert abs(per_record.mean() - 0.95) < 4 * se + 1e-3
    # the endpoint bins (real, half the degrees of freedom; scipy does not double them, so they
    # estimate half the one-sided density) get their own coverage right too
    hits = []
    for _ in range(600):
        est = welch_bands(rng.standard_normal(12000), FS, segment_s=5.0)
        hits.append((est.lower[-1] <= true / 2) & (true / 2 <= est.upper[-1]))
    p = np.mean(hits)
    assert abs(p - 0.95) < 4 * np.sqrt(0.95 * 0.05 / len(hits))  # independent records: binomial, 99.994 %


def test_nyquist_bin_dof_is_that_of_a_real_bin():
    """The Nyquist bin's dof, derived here, against the code's and against white-noise simulation.

    Derivation: at f = fs/2 a segment's transform ``X_s = sum_t w_t x_{t+sS} (-1)^t`` is real (one Gaussian,
    not two), so each segment contributes chi-square(1); segments m apart correlate with
    ``r_m = sum_t w_t w_{t+mS} / sum w^2`` (S the step; the (-1)^t factors cancel in r_m^2, and the mean
    removal does not touch this bin: ``sum w_t (-1)^t = 0`` for the periodic Hann). The mean of K such
    squares has ``nu = 2 E^2 / Var = K / (1 + 2 sum_m (1 - m/K) r_m^2)``: half the dof of a complex bin.

    Simulation: 4000 records of white noise; the empirical ``2 mean^2 / var`` of the estimate at a bin
    has relative standard deviation ``sqrt(4 (2/nu) + 2 + 12/nu) / sqrt(R)`` (delta method with the chi-square
    moments, the positive mean-variance covariance left out: conservative), 3.3 % at nu = 8.6; the two
    bins checked (Nyquist, interior) at a family-wise 99.9 % (Sidak) allow 3.48 of those.
    """
    nper, K = 64, 9
    w = signal.get_window("hann", nper)
    step = nper // 2
    r = [np.sum(w[:-step * m] * w[step * m:]) / np.sum(w * w) for m in range(1, K) if step * m < nper]
    nu_nyquist = K / (1 + 2 * sum((1 - m / K) * rm**2 for m, rm in enumerate(r, start=1)))
    rng = np.random.default_rng(2024)
    R = 4000
    est = welch_bands(rng.standard_normal((R, step * (K + 1))), FS, segment_s=nper / FS)
    assert est.n_segments == K
    assert est.dof[-1] == pytest.approx(nu_nyquist, rel=1e-12)
    assert est.dof[5] == pytest.approx(2 * nu_nyquist, rel=1e-12)  # a complex bin: twice
    z = stats.norm.ppf(1 - (1 - 0.999 ** 0.5) / 2)
    for b in (-1, 5):
        m, v = est.psd[:, b].mean(), est.psd[:, b].var(ddof=1)
        nu = est.dof[b]
        rel_sd = np.sqrt((4 * 2 / nu + 2 + 12 / nu) / R)
        print(f"bin {b}: empirical dof {2 * m * m / v:.2f}, code {nu:.2f} (tolerance {100 * z * rel_sd:.1f} %)")
        assert abs(2 * m * m / v / nu - 1) < z * rel_sd


def test_band_variance_of_sines_in_and_out_of_the_band():
    """A known answer: sines on Welch bins (whole periods per segment: each leaks into its two neighbouring
    bins only) inside and outside (1, 30) Hz; welch_band_variance returns the in-band variance A^2/2 alone,
    to rounding. Below the band 0.5 Hz (variance 2), above it 40 Hz (variance 4.5)."""
    t = np.arange(20000) / FS  # 200 s, segments of 10 s: bins every 0.1 Hz
    x = (np.sin(2 * np.pi * 5.0 * t + 0.3) + 2.0 * np.sin(2 * np.pi * 0.5 * t) + 3.0 * np.sin(2 * np.pi * 40.0 * t)
         + 0.5 * np.sin(2 * np.pi * 17.3 * t))
    est = welch_bands(x, FS, segment_s=10.0)
    assert welch_band_variance(est, (1.0, 30.0)) == pytest.approx(0.5 + 0.125, rel=1e-9)
    assert welch_band_variance(est, (0.2, 30.0)) == pytest.approx(2.0 + 0.5 + 0.125, rel=1e-9)
    assert welch_band_variance(est, (1.0, 45.0)) == pytest.approx(0.5 + 0.125 + 4.5, rel=1e-9)
    assert welch_band_variance(est, (10.0, 20.0)) == pytest.approx(0.125, rel=1e-9)


def test_kernel_integrates_to_one_and_smoothing_keeps_flat_spectra():
    nper = 2000
    fs = 100.0
    df = 0.005
    nu = df * np.arange(-4000, 4001)
    K = window_kernel(nper, fs, nu)
    assert np.sum(K) * df == pytest.approx(1.0, rel=2e-3)
    rng = np.random.default_rng(1)
    est = welch_bands(rng.standard_normal(20000), fs, segment_s=nper / fs)
    fref = np.arange(0, 50 + df / 2, df)
    flat = smooth_reference(fref, np.full(fref.size, 3.0), est)
    sel = (est.freq > 2) & (est.freq < 45)
    np.testing.assert_allclose(flat[sel], 3.0, rtol=1e-3)
    # a narrow peak is spread over the main lobe: the smoothed peak is lower than the raw one
    peak = np.exp(-0.5 * ((fref - 10) / 0.02) ** 2)
    sm = smooth_reference(fref, peak, est)
    assert sm.max() < 0.7 and np.trapezoid(sm, est.freq) == pytest.approx(np.trapezoid(peak, fref), rel=2e-2)


def test_smoothing_is_the_direct_convolution_for_every_reference_at_once():
    """smooth_reference against the convolution sum written out (the kernel on the reference grid's offsets,
    normalised to one; the reference mirrored at 0 and zero beyond its grid), for a stack of references,
    including the Welch bins above the reference grid (zero there)."""
    fs, nper, df, reach = 200.0, 400, 0.05, 12
    rng = np.random.default_rng(3)
    est = welch_bands(rng.standard_normal(4000), fs, segment_s=nper / fs)
    fref = np.arange(0.0, 30.0 + df / 2, df)
    refs = np.stack([np.exp(-fref / 7.0), 1.0 / (1.0 + (fref - 12.0) ** 2)])
    m = int(np.ceil(reach * (fs / nper) / df))
    off = df * np.arange(-m, m + 1)
    K = window_kernel(nper, fs, off)
    K = K / K.sum()
    direct = np.zeros((2, est.freq.size))
    for j, f in enumerate(est.freq):
        nu = np.abs(f - off)
        for i in range(2):
            direct[i, j] = np.sum(K * np.where(nu <= fref[-1], np.interp(nu, fref, refs[i]), 0.0))
    got = smooth_reference(fref, refs, est)
    np.testing.assert_allclose(got, direct, rtol=1e-12, atol=1e-15)
    assert np.all(got[:, est.freq > 30.0 + m * df] == 0.0) and np.any(got[:, est.freq > 30.0] > 0)
    np.testing.assert_array_equal(smooth_reference(fref, refs[1], est), got[1])


def test_variance_check_interval_has_its_coverage():
    """AR(1) records of length T: the ratio falls in its 95 % interval about 95 % of the time."""
    rng = np.random.default_rng(99)
    phi, n = 0.9, 4000
    f = np.linspace(0, FS / 2, 4001)
    z = np.exp(-2j * np.pi * f / FS)
    psd = 2 / FS / np.abs(1 - phi * z) ** 2  # one-sided PSD of x_t = phi x_{t-1} + e_t
    band = (0.0, FS / 2)
    inside = []
    for _ in range(500):
        e = rng.standard_normal(n + 500)
        x = signal.lfilter([1.0], [1.0, -phi], e)[500:]
        chk = variance_check(np.mean(x**2), f, psd, n / FS, band)
        inside.append(chk.inside)
    p = np.mean(inside)
    assert abs(p - 0.95) < 4 * np.sqrt(0.95 * 0.05 / len(inside))  # independent records: binomial, 99.994 %
    assert chk.dof == pytest.approx(2 * (n / FS) * np.trapezoid(psd, f) ** 2 / np.trapezoid(psd**2, f))


def test_fraction_and_band_variance():
    """White noise, 40000 samples, 10 s segments (79, nu ~ 150), 391 bins in 1-40 Hz, 95 % bands.

    Fraction inside: mean 0.95, sd at most sqrt(0.95 0.05 / 391 (1 + 2 (4/9 + 1/36))) = 0.015 (adjacent Hann
    bins correlate by 4/9 and 1/36, bins 3 apart not at all; a coverage indicator correlates less than the
    values): the bounds 0.85-1 hold at 99.99 % (6.5 sd); 10x the level is never inside. Whole-band variance
    of unit white noise: relative sd sqrt(2/40000) = 0.7 %; the 3 % tolerance is 4.2 sd (99.997 %).
    """
    rng = np.random.default_rng(5)
    est = welch_bands(rng.standard_normal(40000), FS, segment_s=10.0)
    true = np.full(est.freq.shape, 2 / FS)
    assert 0.85 < fraction_in_band(est, true, (1, 40)) <= 1.0
    assert fraction_in_band(est, 10 * true, (1, 40)) == 0.0
    assert welch_band_variance(est, (0, FS / 2)) == pytest.approx(1.0, rel=0.03)
    with pytest.raises(ValueError, match="shorter than one Welch segment"):
        welch_bands(np.zeros(100), FS, segment_s=10.0)
