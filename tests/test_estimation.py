"""Tests of profiles.estimation: Welch spatial PSD, chi-square bands, octave averaging."""

import numpy as np
import pytest
from scipy import stats

from profiles.estimation import band_average, check_band, chi2_band, welch_dof, welch_psd
from profiles.preprocess import detrend
from profiles.profile_io import MEASURED_PROFILE, Profile, ProfileLengthError, read_delimited

MEASURED = MEASURED_PROFILE


def _white(n=200_000, dx=0.1, sigma=1e-3, seed=0, ntracks=1):
    rng = np.random.default_rng(seed)
    return Profile(dx * np.arange(n), sigma * rng.standard_normal((ntracks, n)), [0.0] * ntracks)


def test_dof_closed_forms():
    # no overlap: independent segments, 2 dof each
    assert welch_dof(256, 10, 0) == pytest.approx(20.0)
    # 50 % Hann: adjacent segments correlate with |sum h_t h_{t+N/2}|^2 = 1/36 (unit-energy periodic Hann)
    K = 14
    assert welch_dof(8000, K, 4000) == pytest.approx(2 * K / (1 + 2 * (1 - 1 / K) / 36), rel=1e-6)


def test_white_noise_psd_level_and_band_coverage():
    """One-sided white noise of variance s^2 at spacing dx has Gd = 2 s^2 dx; 99 % band holds ~99 % of bins."""
    p = _white()
    psd = welch_psd(p, segment_length=100.0, confidence=0.99)
    g = 2 * 1e-6 * 0.1
    inside = np.mean((psd.lower[0] <= g) & (g <= psd.upper[0]))
    print(f"white noise: {inside:.4f} of {psd.n.size} bins inside the 99% band (nu = {psd.dof[0]:.1f})")
    # bins outside ~ Binomial(500, 0.01), variance inflated at most 1.94x by adjacent-bin correlation
    # (4/9 + 1/36, twice): mean 5, sd <= 3.1; more than 20 outside (4 % of bins) is 4.8 sd, p < 1e-6
    assert inside >= 0.96
    # 500 bins x ~756 dof, correlated: standard error of the mean <= sqrt(2/756/500 x 1.94) = 0.32 %;
    # 1 % is 3.1 se: 99.8 % two-sided
    assert np.mean(psd.gd) == pytest.approx(g, rel=0.01)
    # variance recovered by integrating the PSD (Parseval): the same mean, the same 99.8 %
    assert np.sum(psd.gd[0]) * (psd.n[1] - psd.n[0]) == pytest.approx(1e-6, rel=0.01)
    # the Nyquist bin is real: half the dof of the others (tests/test_spectra.py derives it)
    assert psd.n[-1] == pytest.approx(0.5 / 0.1) and psd.dof[-1] == pytest.approx(psd.dof[0] / 2, rel=1e-12)


def test_band_average_of_constant_psd_and_its_dof():
    p = _white(ntracks=2)
    psd = welch_psd(p, segment_length=200.0)
    bands = band_average(psd, fraction=3)
    assert np.all(bands.count >= 1) and bands.count.sum() == np.sum(bands.members >= 0)
    np.testing.assert_allclose(bands.average(np.ones_like(psd.n)), 1.0)
    # band centres on the base-2 third-octave series, edges 2^(+-1/6) around them
    np.testing.assert_allclose(np.log2(bands.n_center) * 3, np.round(np.log2(bands.n_center) * 3), atol=1e-9)
    np.testing.assert_allclose(bands.n_upper / bands.n_lower, 2 ** (1 / 3))
    big = bands.count > 50
    rel = bands.gd[:, big] / (2e-7) - 1
    # dof of a band mean accounts for adjacent-bin correlation: z-scores ~ N(0,1) (bands of > 50 bins:
    # hundreds of dof, the chi-square is normal to 1 %); |z| < 4.5 for all of them (2 tracks x ~30 bands)
    # at a family-wise 99.96 % (Bonferroni: 60 x 6.8e-6)
    z = rel / np.sqrt(2 / bands.dof[big])
    assert z.size <= 60
    assert np.max(np.abs(z)) < 4.5
    octave = band_average(psd, fraction=1, band=(0.01, 4.0))
    assert octave.band_cpm == (0.01, 4.0) and np.all(np.diff(np.log2(octave.n_center)) == 1)


def test_band_average_dof_against_the_spread_of_many_white_noise_records():
    """The dof of a band mean (bin dof x count, reduced for correlated neighbouring bins) against the
    empirical ``2 mean^2 / var`` over 4000 independent white-noise tracks. Its relative standard deviation
    is ``sqrt((8/nu + 2 + 12/nu) / R)`` (delta method, chi-square moments; the mean-variance covariance left
    out: conservative), 2.3 % at nu = 200; octave bands of 5-13 bins (the ones next to 0, whose bins the
    per-segment mean removal disturbs, left out), family-wise 99.9 % (Sidak over the bands)."""
    R, K, nper = 4000, 15, 64
    n = nper // 2 * (K + 1)
    rng = np.random.default_rng(7)
    p = Profile(0.1 * np.arange(n), rng.standard_normal((R, n)), np.zeros(R))
    psd = welch_psd(p, segment_length=nper * 0.1)
    bands = band_average(psd, fraction=1, band=(psd.n[0], psd.n[-2]))
    use = bands.count >= 5
    assert use.sum() >= 3
    m, v = bands.gd[:, use].mean(axis=0), bands.gd[:, use].var(axis=0, ddof=1)
    nu = bands.dof[use]
    rel_sd = np.sqrt((8 / nu + 2 + 12 / nu) / R)
    z = stats.norm.ppf(1 - (1 - 0.999 ** (1 / use.sum())) / 2)
    print(f"band counts {bands.count[use]}: dof {np.round(nu, 1)}, empirical {np.round(2 * m * m / v, 1)}")
    assert np.all(np.abs(2 * m * m / v / nu - 1) < z * rel_sd)
    # the correlation matters: the count times the bin dof alone would be 1.9x too many
    assert np.all(bands.count[use] * psd.dof[0] > 1.5 * nu)


def test_measured_profile_psd_positive_finite_with_plausible_slope():
    p = detrend(read_delimited(MEASURED, "m", "m"))
    psd = welch_psd(p, segment_length=68.0)
    assert np.all(np.isfinite(psd.gd)) and np.all(psd.gd > 0)
    sel = (psd.n > 0.05) & (psd.n < 1.5)
    slope = np.polyfit(np.log10(psd.n[sel]), np.log10(psd.gd[0, sel]), 1)[0]
    print(f"measured profile: log-log PSD slope {slope:.2f} over 0.05-1.5 cycles/m")
    # road and runway profiles have displacement-PSD slopes between -1.5 and -3.5 (ISO 8608: -2)
    assert -3.5 < slope < -1.5


def test_length_errors():
    p = _white(n=1000, dx=0.1)  # 99.9 m
    with pytest.raises(ProfileLengthError, match=r"profile is 99.9 m long; a Welch segment of 200 m needs a "
                                                 r"profile at least 200 m long"):
        welch_psd(p, segment_length=200.0)
    with pytest.raises(ProfileLengthError, match="needs at least 16"):
        welch_psd(p, segment_length=0.5)
    with pytest.raises(ProfileLengthError, match=r"band lower edge 0.01 cycles/m .* needs a profile at least 300 m"):
        check_band(p, (0.01, 1.0))
    with pytest.raises(ProfileLengthError, match=r"Nyquist .* at most 0.05 m apart"):
        check_band(p, (0.1, 10.0))
    with pytest.raises(ValueError, match="confidence"):
        chi2_band(1.0, 10, 1.5)


@pytest.mark.parametrize("shape, nperseg", [((60001,), 20000), ((3, 5000), 1001), ((2, 4, 777), 64), ((99,), 17)])
def test_welch_density_is_scipy_welch(shape, nperseg):
    """welch_core's own Welch (numpy, ~3x faster) against scipy.signal.welch, even and odd segments, any
    leading axes, a tail shorter than a step."""
    import scipy.signal

    from profiles.estimation import _welch_density, _window

    x = np.random.default_rng(11).standard_normal(shape) + 3.0  # a mean, removed per segment
    freq, psd = _welch_density(x, 1000.0, nperseg, nperseg // 2)
    f_ref, p_ref = scipy.signal.welch(x, fs=1000.0, window="hann", nperseg=nperseg, noverlap=nperseg // 2,
                                      detrend="constant", scaling="density", axis=-1)
    np.testing.assert_array_equal(freq, f_ref)
    np.testing.assert_allclose(psd, p_ref, rtol=1e-13, atol=0)
    np.testing.assert_allclose(_window(nperseg), scipy.signal.get_window("hann", nperseg), rtol=0, atol=1e-15)


def test_chi2_quantiles_are_scipy_stats_bit_for_bit():
    """profiles.estimation.chi2_ppf (no scipy.stats import) equals scipy.stats.chi2.ppf exactly, edges too."""
    import scipy.stats

    from profiles.estimation import chi2_ppf

    rng = np.random.default_rng(5)
    df = np.r_[rng.uniform(0.05, 400.0, 500), 1.0, 2.0, 20.9, 1e4]
    q = rng.uniform(0.0, 1.0, df.size)
    assert np.array_equal(chi2_ppf(q, df), scipy.stats.chi2.ppf(q, df))
    edges_q = np.array([0.0, 1.0, -0.1, 1.5, 0.025, 0.975])
    for d in (20.9, 0.0, -1.0):
        assert np.array_equal(chi2_ppf(edges_q, d), scipy.stats.chi2.ppf(edges_q, d), equal_nan=True)
