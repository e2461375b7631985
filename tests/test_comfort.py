"""Tests of psd_reference.comfort: ISO 2631-1 Wk weighting, a_w, VDV, MTVV."""
import numpy as np
import pytest
from scipy import signal

from psd_reference.comfort import (
    IIR_MAGNITUDE_ERROR,
    ComfortInputError,
    mtvv,
    ride_comfort,
    vdv,
    weight_signal,
    weighted_rms,
    weighted_rms_from_psd,
    wk,
    wk_sos,
)

# ISO 2631-1:1997 Table 3, Wk, printed to three significant figures (public transcriptions of the table;
# 0.482 at 1 Hz is also SPEC section 13)
TABLE3_WK = {1.0: 0.482, 3.15: 0.804, 4.0: 0.967, 5.0: 1.039, 6.3: 1.054, 10.0: 0.988, 31.5: 0.405,
             100.0: 0.0887}


def table_tol(value):
    """Half a unit in the last printed digit of a three-significant-figure table entry."""
    return 0.5 * 10 ** (np.floor(np.log10(value)) - 2)


def sine(freq, amplitude, fs, duration):
    t = np.arange(round(duration * fs)) / fs
    return amplitude * np.sin(2 * np.pi * freq * t)


@pytest.mark.parametrize("freq", [1.0, 3.15, 6.3, 10.0, 31.5, 100.0])
def test_wk_magnitude_matches_iso_2631_table_3(freq):
    # the table is the formula rounded to three significant figures: agreement within half a unit of the
    # last digit (1e-12 for float noise)
    assert abs(wk(freq)) == pytest.approx(TABLE3_WK[freq], abs=table_tol(TABLE3_WK[freq]) + 1e-12)


def test_wk_band_limits():
    # 2nd-order Butterworth band limits: at f1 = 0.4 Hz the high pass alone gives 1/sqrt(2); far below
    # it the weighting falls as f^2 (12 dB/octave), far above 100 Hz as f^-2 times the a-v f^-1
    assert wk(0.0) == 0
    lo = abs(wk(0.004)) / abs(wk(0.002))
    assert lo == pytest.approx(4.0, rel=1e-3)  # neglected terms O((f/f1)^2) = 1e-4
    hi = abs(wk(4000.0)) / abs(wk(2000.0))
    assert hi == pytest.approx(1 / 8, rel=2e-2)  # O(f3/f + f2/f) neglected


def test_weighted_rms_of_a_sine_fft_method_is_exact():
    fs, a = 1000.0, 0.7
    for freq in (4.0, 6.3, 31.5):
        x = sine(freq, a, fs, 10.0)  # whole periods: the sine sits on a DFT bin
        expected = a / np.sqrt(2) * TABLE3_WK[freq]
        assert weighted_rms(x, fs, method="fft") == pytest.approx(expected, abs=a / np.sqrt(2) * table_tol(TABLE3_WK[freq]))
        # and to rounding against the formula it is built on
        assert weighted_rms(x, fs, method="fft") == pytest.approx(a / np.sqrt(2) * abs(wk(freq)), rel=1e-12)


def test_weighted_rms_of_a_sine_iir_after_the_transient():
    fs, a, freq = 1000.0, 1.3, 4.0
    aw = weight_signal(sine(freq, a, fs, 20.0), fs, method="iir")
    steady = aw[int(8 * fs):]  # 12 s = 48 whole periods
    rms = np.sqrt(np.mean(steady**2))
    # tolerances: table rounding (0.0005 / 0.967 = 5.2e-4), the IIR magnitude error below 10 Hz (1e-4),
    # the start transient after 8 s (slowest pole, real part -2 pi 0.4 / sqrt(2) = -1.78 s^-1: e^-14)
    rtol = table_tol(0.967) / 0.967 + IIR_MAGNITUDE_ERROR["bands_hz"][10.0] + np.exp(-1.78 * 8)
    assert rms == pytest.approx(a / np.sqrt(2) * TABLE3_WK[freq], rel=rtol)


def test_iir_magnitude_error_is_as_documented():
    fs = IIR_MAGNITUDE_ERROR["fs_hz"]
    f = np.geomspace(0.1, 100.0, 3000)
    _, h = signal.sosfreqz(wk_sos(fs), worN=f, fs=fs)
    err = np.abs(np.abs(h) / np.abs(wk(f)) - 1)
    for fmax, bound in IIR_MAGNITUDE_ERROR["bands_hz"].items():
        assert np.max(err[f <= fmax]) < bound


def test_vdv_of_a_sine_closed_form():
    fs, a, freq, T = 1000.0, 0.5, 6.3, 10.0
    x = sine(freq, a, fs, T)  # 63 whole periods
    # int_0^T (A sin)^4 dt = 3T/8 A^4 over whole periods (the sampled sum is exact for > 4 samples/period)
    expected = (3 * T / 8) ** 0.25 * a * TABLE3_WK[freq]
    got = vdv(x, fs, method="fft")
    assert got == pytest.approx(expected, abs=(3 * T / 8) ** 0.25 * a * table_tol(TABLE3_WK[freq]))
    assert got == pytest.approx((3 * T / 8) ** 0.25 * a * abs(wk(freq)), rel=1e-12)


def test_mtvv_of_a_steady_sine_is_its_rms():
    fs, a, freq = 1000.0, 0.9, 5.0
    x = sine(freq, a, fs, 10.0)
    # every 1 s window holds 5 whole periods: each running rms equals the rms exactly (rounding)
    assert mtvv(x, fs, tau=1.0, method="fft") == pytest.approx(weighted_rms(x, fs, method="fft"), rel=1e-12)
    assert mtvv(x, fs, method="fft") == pytest.approx(a / np.sqrt(2) * TABLE3_WK[freq],
                                                      abs=a / np.sqrt(2) * table_tol(TABLE3_WK[freq]))
    res = ride_comfort(x, fs, method="fft")
    # a sine's crest factor is sqrt(2); the weighted sine's phase puts its crest between samples, at most
    # half a phase step 2 pi f/fs = 0.031 rad away: peak >= cos(0.0157) = 0.99988 of the crest
    assert res.crest_factor == pytest.approx(np.sqrt(2), rel=1.3e-4)
    assert set(res.as_dict()) >= {"weighted_rms_m_per_s2", "vdv_m_per_s175", "mtvv_m_per_s2", "crest_factor"}


def test_psd_route_single_line_and_parseval():
    # a line of power a^2/2 in one interior bin of height P/df: the trapezoid rule is exact for it
    df, a, f0 = 0.01, 0.8, 6.3
    freq = np.arange(0.0, 50.0 + df / 2, df)
    psd = np.zeros_like(freq)
    psd[round(f0 / df)] = a**2 / 2 / df
    assert weighted_rms_from_psd(freq, psd) == pytest.approx(a / np.sqrt(2) * TABLE3_WK[f0],
                                                             abs=a / np.sqrt(2) * table_tol(TABLE3_WK[f0]))
    # Parseval: a random record, its one-sided periodogram, against the fft-weighted time record (a
    # rectangle sum over the bins). N odd: no Nyquist bin. The trapezoid rule halves the DC bin (Wk = 0)
    # and the top bin (499.8 Hz, |Wk|^2 < 1e-5: Table 3 gives 0.00195 at 400 Hz, falling), so the
    # variances differ by at most 0.5e-5 S_top df and the rms by half that relative to the variance.
    rng = np.random.default_rng(7)
    fs, n = 1000.0, 3001
    x = rng.normal(0.0, 1.0, n)
    X = np.fft.rfft(x)
    S = 2 * np.abs(X) ** 2 / (fs * n)
    S[0] /= 2
    fgrid = np.fft.rfftfreq(n, 1 / fs)
    ref = weighted_rms(x, fs, method="fft")
    rtol = 0.5 * 1e-5 * S[-1] * (fs / n) / (2 * ref**2) + 1e-12
    assert weighted_rms_from_psd(fgrid, S) == pytest.approx(ref, rel=rtol)
    two = weighted_rms_from_psd(fgrid, np.stack([S, 4 * S], axis=1))
    np.testing.assert_allclose(two[1], 2 * two[0], rtol=1e-12)


def test_comfort_errors():
    x = np.zeros(1000)
    with pytest.raises(ComfortInputError, match="fs=150 Hz: the IIR Wk filter needs fs > 200 Hz"):
        weighted_rms(x, 150.0)
    assert weighted_rms(x, 150.0, method="fft") == 0.0
    with pytest.raises(ComfortInputError, match="method: expected one of iir, fft"):
        vdv(x, 1000.0, method="wavelet")
    with pytest.raises(ComfortInputError, match="tau=2 s: the record"):
        mtvv(x, 1000.0, tau=2.0)
    with pytest.raises(ComfortInputError, match="fs: sampling rate"):
        weighted_rms(x, -1.0)
    with pytest.raises(ComfortInputError, match="psd: first axis must match freq"):
        weighted_rms_from_psd([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(ComfortInputError, match="strictly increasing"):
        weighted_rms_from_psd([1.0, 1.0], [1.0, 2.0])
    with pytest.raises(ComfortInputError, match="a: acceleration samples must be finite"):
        weighted_rms(np.array([0.0, np.nan, 1.0]), 1000.0)


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")  # scipy on a random near-zero numerator
def test_bilinear_is_scipy_signal_bilinear_bit_for_bit():
    """psd_reference.comfort.bilinear (no scipy.signal import) equals scipy.signal.bilinear exactly: the Wk
    sections at several rates (with their prewarping) and random filters of orders 0-4."""
    import math

    from psd_reference import comfort

    for fs in (250.0, 1000.0, 4096.0):
        for num, den, fp in comfort._sections():
            c = 2 * math.pi * fp / math.tan(math.pi * fp / fs)
            got, ref = comfort.bilinear(num, den, c / 2.0), signal.bilinear(num, den, fs=c / 2.0)
            assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])
    rng = np.random.default_rng(3)
    for _ in range(100):
        b, a = rng.standard_normal(rng.integers(1, 6)), rng.standard_normal(rng.integers(1, 6))
        fs = float(rng.uniform(1.0, 1e4))
        got, ref = comfort.bilinear(b, a, fs), signal.bilinear(b, a, fs=fs)
        assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])


def test_compiled_sosfilt_is_scipy_sosfilt_bit_for_bit():
    """mbs._iir_kernel.sosfilt (the ride indices' Wk filter) equals scipy.signal.sosfilt exactly: Wk at
    1 kHz and a 6th-order Butterworth band-pass on white noise; weight_signal with it equals without."""
    from mbs._iir_kernel import sosfilt

    x = np.random.default_rng(8).standard_normal(20000)
    for sos in (wk_sos(1000.0), signal.butter(6, [0.01, 0.3], "band", output="sos")):
        assert np.array_equal(sosfilt(np.ascontiguousarray(sos), x), signal.sosfilt(sos, x))
    assert np.array_equal(weight_signal(x, 1000.0, sosfilt=sosfilt), weight_signal(x, 1000.0))
