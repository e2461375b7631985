"""Whole-body vertical vibration ride indices of ISO 2631-1: the Wk weighting, a_w, VDV and MTVV.

The weighting is the analogue filter of ISO 2631-1:1997 Annex A (parameters as restated in ISO 8041, Wk
row): band limiting by 2nd-order Butterworth high and low passes (f1 = 0.4 Hz, f2 = 100 Hz,
Q1 = Q2 = 1/sqrt(2)), the acceleration-velocity transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and the upward
step (f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91), gain K = 1. :func:`wk` is its complex transfer
function; :func:`weighted_rms_from_psd` integrates ``|Wk|^2 S`` over a one-sided acceleration PSD (the
frequency-domain route of the PEM, SPEC section 13).

For time histories, :func:`weight_signal` applies the weighting in one of two ways:

``method="iir"`` (default)
    A causal digital filter: each of the four analogue 2nd-order sections is mapped by the bilinear
    transform with prewarping at its own characteristic frequency (f1, f2, f4 and sqrt(f5 f6)), so each
    corner is reproduced exactly. It keeps the phase of the analogue weighting, which VDV and MTVV (peak
    sensitive) depend on. Error: frequency warping away from the corners. For fs = 1000 Hz the magnitude
    differs from |Wk| by less than 0.01 % below 10 Hz, 0.4 % below 40 Hz, 1.5 % below 80 Hz and 3.5 % up
    to 100 Hz (``IIR_MAGNITUDE_ERROR``, checked in tests/test_comfort.py); the error scales as
    (f/fs)^2, so fs = 2000 Hz divides it by about 4. Needs fs > 2 f2 = 200 Hz. The start of the record carries the filter's
    transient (time constant about 0.6 s, set by the 0.4 Hz high pass).
``method="fft"``
    The complex Wk applied on the DFT bins of the whole record: exact (magnitude and phase) at every bin
    for a record that is periodic in its length, with wrap-around (circular convolution) error otherwise.

References
----------
ISO 2631-1:1997, Mechanical vibration and shock - Evaluation of human exposure to whole-body vibration -
Part 1: General requirements: Annex A (weighting filter definitions), clause 6 (weighted rms, running rms
and MTVV, VDV, crest factor), Table 3 (tabulated Wk). The standard's text was not available here; the
parameters were read from ISO 8041's table as reproduced in the Larson Davis HVM200 Reference Manual,
Table 3.1 ("source: ISO 8041"), and the tabulated Wk from public transcriptions of Table 3 (docs/INDICES.md).
ISO 8041:2005, Human response to vibration - Measuring instrumentation.
SPEC.md section 13 (ride).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy  # submodules load on first use (scipy's lazy loading): the CLI starts without them

from profiles.errors import InputError

#: ISO 2631-1 Annex A parameters of Wk (frequencies [Hz], quality factors [-], gain K [-])
WK_PARAMS = {"f1": 0.4, "Q1": 1.0 / math.sqrt(2.0), "f2": 100.0, "Q2": 1.0 / math.sqrt(2.0),
             "f3": 12.5, "f4": 12.5, "Q4": 0.63, "f5": 2.37, "Q5": 0.91, "f6": 3.35, "Q6": 0.91, "K": 1.0}

#: default running-rms integration time for MTVV [s] (ISO 2631-1 6.3.1 recommends 1 s)
MTVV_TAU_S = 1.0

#: bound on the relative magnitude error | |H_digital| / |Wk| - 1 | of the IIR weighting at fs = 1000 Hz,
#: per band (upper band edge [Hz] -> bound); measured, and checked by tests/test_comfort.py
IIR_MAGNITUDE_ERROR = {"fs_hz": 1000.0, "bands_hz": {10.0: 1e-4, 40.0: 4e-3, 80.0: 1.5e-2, 100.0: 3.5e-2}}

METHODS = ("iir", "fft")


class ComfortInputError(InputError):
    """Bad input to a ride index (record, sampling rate, PSD grid); the message names the parameter."""


def _sections():
    """The four analogue sections of Wk as (numerator, denominator, prewarp frequency [Hz]).

    Coefficients in descending powers of s [rad/s]; their product is Wk (ISO 2631-1 Annex A).
    """
    p = WK_PARAMS
    w1, w2, w3, w4, w5, w6 = (2 * math.pi * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6"))
    high = ([1.0, 0.0, 0.0], [1.0, w1 / p["Q1"], w1**2], p["f1"])
    low = ([0.0, 0.0, w2**2], [1.0, w2 / p["Q2"], w2**2], p["f2"])
    # a-v transition (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2), multiplied through by w4^2
    trans = ([0.0, w4**2 / w3, w4**2], [1.0, w4 / p["Q4"], w4**2], p["f4"])
    # upward step [(1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2)] (w5/w6)^2 = ratio of monic
    # quadratics
    step = ([1.0, w5 / p["Q5"], w5**2], [1.0, w6 / p["Q6"], w6**2], math.sqrt(p["f5"] * p["f6"]))
    return [high, low, trans, step]


def wk(freq) -> np.ndarray:
    """Complex ISO 2631-1 Wk weighting (vertical whole-body acceleration) at ``freq``.

    Parameters
    ----------
    freq : array_like
        Frequency [Hz], >= 0.

    Returns
    -------
    ndarray of complex, same shape as ``freq``
        ``Wk(i 2 pi f) = K Hh Hl Ht Hs`` [-]; |Wk| = 0.482 at 1 Hz, 1.054 at 6.3 Hz.

    References
    ----------
    ISO 2631-1:1997 Annex A (product of band-limiting, a-v transition and upward-step sections); Wk
    parameters and K = 1 as tabulated in ISO 8041. SPEC.md section 13.
    """
    f = np.asarray(freq, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ComfortInputError("freq: frequencies must be finite and >= 0 Hz")
    s = 2j * np.pi * f
    out = np.full(f.shape, WK_PARAMS["K"], dtype=complex)
    for num, den, _ in _sections():
        out *= np.polyval(num, s) / np.polyval(den, s)
    return out


def weighted_rms_from_psd(freq, psd):
    """Wk-weighted rms acceleration from a one-sided acceleration PSD, ``a_w^2 = int |Wk|^2 S df``.

    Parameters
    ----------
    freq : array_like, shape (nfreq,)
        Frequency grid [Hz], strictly increasing, >= 0.
    psd : array_like, shape (nfreq, ...)
        One-sided acceleration PSD [(m/s^2)^2/Hz], frequency first (SDyPy convention of the project).

    Returns
    -------
    float or ndarray
        a_w [m/s^2] (one value per trailing index of ``psd``).

    Notes
    -----
    Trapezoid rule on the given grid: exact for a PSD that is a single interior bin of height P/df
    (a line of power P); for smooth spectra the error is O(df^2 |(|Wk|^2 S)''|), so the grid must resolve
    the response peaks. The PEM grid (0.01 Hz) does.

    References
    ----------
    ISO 2631-1:1997 clause 6 (weighted rms) and Annex A; SPEC.md section 13 (``a_w^2 = int |Wk|^2 S_PSA df``).
    """
    f = np.asarray(freq, dtype=float)
    S = np.asarray(psd, dtype=float)
    if f.ndim != 1 or f.size < 2:
        raise ComfortInputError(f"freq: need a 1-D grid of at least 2 frequencies, got shape {f.shape}")
    if not np.all(np.isfinite(f)) or np.any(f < 0) or np.any(np.diff(f) <= 0):
        raise ComfortInputError("freq: frequencies must be finite, >= 0 Hz and strictly increasing")
    if S.shape[:1] != f.shape:
        raise ComfortInputError(f"psd: first axis must match freq ({f.size}), got shape {S.shape}")
    if not np.all(np.isfinite(S)) or np.any(S < 0):
        raise ComfortInputError("psd: values must be finite and >= 0 (m/s^2)^2/Hz")
    w2 = np.abs(wk(f)) ** 2
    w2 = w2.reshape(w2.shape + (1,) * (S.ndim - 1))
    var = np.trapezoid(w2 * S, f, axis=0)
    return float(np.sqrt(var)) if np.ndim(var) == 0 else np.sqrt(var)


def wk_sos(fs: float) -> np.ndarray:
    """Digital Wk as second-order sections (a copy of the design cached per sampling rate: a Monte Carlo
    sample or a run weighs two records, and designing the filter took longer than running it)."""
    fs = _check_fs(fs)
    if fs not in _WK_SOS:
        _WK_SOS[fs] = _design_wk_sos(fs)
    return _WK_SOS[fs].copy()


#: Wk second-order sections by sampling rate [Hz] (:func:`wk_sos`)
_WK_SOS: dict = {}


def _design_wk_sos(fs: float) -> np.ndarray:
    """Digital Wk as second-order sections (bilinear transform, each section prewarped at its corner).

    Parameters
    ----------
    fs : float
        Sampling rate [Hz], > 2 f2 = 200 Hz.

    Returns
    -------
    ndarray, shape (4, 6)
        Second-order sections for :func:`scipy.signal.sosfilt`.

    Notes
    -----
    Section k with prewarp frequency f_k uses ``s = c (z - 1)/(z + 1)``, ``c = 2 pi f_k / tan(pi f_k/fs)``,
    so its analogue response at f_k is reproduced exactly at the digital f_k. See the module docstring for
    the error.

    References
    ----------
    Oppenheim A.V., Schafer R.W., "Discrete-Time Signal Processing", 3rd ed. (2010), section 7.2.2
    (bilinear transformation and prewarping). ISO 2631-1:1997 Annex A.
    """
    fs = _check_fs(fs)
    if fs <= 2.0 * WK_PARAMS["f2"]:
        raise ComfortInputError(f"fs={fs:g} Hz: the IIR Wk filter needs fs > {2 * WK_PARAMS['f2']:g} Hz "
                                "(twice the 100 Hz band limit); use method='fft'")
    rows = []
    for num, den, fp in _sections():
        c = 2 * math.pi * fp / math.tan(math.pi * fp / fs)
        b, a = bilinear(num, den, fs=c / 2.0)  # maps s = 2 fs' (z-1)/(z+1)
        b = np.concatenate([np.zeros(3 - b.size), b]) if b.size < 3 else b
        rows.append(np.concatenate([b / a[0], a / a[0]]))
    sos = np.array(rows)
    sos[0, :3] *= WK_PARAMS["K"]
    return sos


def bilinear(b, a, fs: float) -> tuple:
    """Digital filter ``(b, a)`` of the analogue ``H(s) = b(s)/a(s)`` by ``s = 2 fs (z - 1)/(z + 1)``.

    What ``scipy.signal.bilinear`` (scipy 1.17) computes, with the same operations in the same order
    (``(z + 1)/sqrt(2 fs)`` and ``(z - 1) sqrt(2 fs)`` as polynomials, then divided by the denominator's
    first coefficient), so the coefficients are scipy's bit for bit, without importing scipy.signal (which
    imports scipy.stats: about a second of a run's CPU time).

    Parameters
    ----------
    b, a : array_like
        Analogue numerator and denominator, descending powers of s (leading zeros ignored).
    fs : float
        Sample rate [Hz]; no prewarping here.

    Returns
    -------
    b, a : ndarray
        Digital numerator and denominator in descending powers of z, ``a[0] = 1``.

    References
    ----------
    Oppenheim A.V., Schafer R.W., "Discrete-Time Signal Processing", 3rd ed. (2010), section 7.2.2.
    """
    b = np.trim_zeros(np.atleast_1d(np.asarray(b, dtype=float)), "f")
    a = np.trim_zeros(np.atleast_1d(np.asarray(a, dtype=float)), "f")
    fs = _check_fs(fs)
    fac = np.sqrt(fs * 2)
    zp1 = np.polynomial.Polynomial((+1, 1)) / fac
    zm1 = np.polynomial.Polynomial((-1, 1)) * fac
    n = max(len(a), len(b)) - 1
    numerator = sum(b_ * zp1 ** (n - q) * zm1 ** q for q, b_ in enumerate(b[::-1]))
    denominator = sum(a_ * zp1 ** (n - p) * zm1 ** p for p, a_ in enumerate(a[::-1]))
    num, den = numerator.coef[::-1].copy(), np.trim_zeros(denominator.coef[::-1].copy(), "f")
    num, den = num / den[0], den / den[0]
    lead = 0
    while lead < num.size - 1 and abs(num[lead]) <= 1e-14:  # scipy.signal.normalize's trimming
        lead += 1
    return num[lead:], den


def _check_fs(fs) -> float:
    fs = float(fs)
    if not math.isfinite(fs) or fs <= 0:
        raise ComfortInputError(f"fs: sampling rate must be a positive number of Hz, got {fs}")
    return fs


def _check_record(a, fs, min_samples: int = 2):
    a = np.asarray(a, dtype=float)
    if a.ndim < 1 or a.shape[-1] < min_samples:
        raise ComfortInputError(f"a: need a record of at least {min_samples} samples along the last axis, "
                                f"got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ComfortInputError("a: acceleration samples must be finite")
    return a, _check_fs(fs)


def weight_signal(a, fs: float, method: str = "iir", sosfilt=None) -> np.ndarray:
    """Wk-weighted acceleration a_w(t) of a record sampled at ``fs``.

    Parameters
    ----------
    a : array_like, shape (..., nt)
        Vertical acceleration [m/s^2], time along the last axis.
    fs : float
        Sampling rate [Hz].
    method : {"iir", "fft"}
        ``iir``: causal digital filter :func:`wk_sos` (needs fs > 200 Hz); ``fft``: complex Wk on the DFT
        bins (exact for a record periodic in its length). See the module docstring for their errors.
    sosfilt : callable, optional
        ``sosfilt(sos, x) -> y`` for a 1-D float64 record, in place of ``scipy.signal.sosfilt`` (the same
        recursion: ``mbs``'s compiled one spares a run the import of scipy.signal); ``iir`` only.

    Returns
    -------
    ndarray, shape (..., nt)
        a_w [m/s^2].

    References
    ----------
    ISO 2631-1:1997 Annex A.
    """
    a, fs = _check_record(a, fs)
    if method == "iir":
        if sosfilt is not None and a.ndim == 1:
            return sosfilt(wk_sos(fs), np.ascontiguousarray(a, dtype=np.float64))
        return scipy.signal.sosfilt(wk_sos(fs), a, axis=-1)
    if method == "fft":
        n = a.shape[-1]
        spec = np.fft.rfft(a, axis=-1) * wk(np.fft.rfftfreq(n, 1.0 / fs))
        return np.fft.irfft(spec, n=n, axis=-1)
    raise ComfortInputError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")


def _scalar(out):
    """A 0-d result as a float, else the array (one value per leading index of the record)."""
    return float(out) if np.ndim(out) == 0 else out


def rms_of_weighted(aw):
    """Weighted rms acceleration ``a_w = sqrt(mean(a_w(t)^2))`` of an already weighted record.

    Parameters
    ----------
    aw : array_like, shape (..., nt)
        Weighted acceleration a_w(t) [m/s^2] (:func:`weight_signal`), time along the last axis.

    Returns
    -------
    float or ndarray
        a_w [m/s^2].

    References
    ----------
    ISO 2631-1:1997 clause 6 (basic evaluation method, weighted rms acceleration).
    """
    aw = np.asarray(aw, dtype=float)
    return _scalar(np.sqrt(np.mean(aw**2, axis=-1)))


def vdv_of_weighted(aw, fs: float):
    """Vibration dose value ``VDV = (int_0^T a_w(t)^4 dt)^(1/4)`` of an already weighted record.

    Rectangle rule, dt = 1/fs; ``aw`` and the result as in :func:`rms_of_weighted`, VDV in [m/s^1.75].

    References
    ----------
    ISO 2631-1:1997 clause 6 (fourth power vibration dose method).
    """
    aw = np.asarray(aw, dtype=float)
    return _scalar((np.sum(aw**4, axis=-1) / _check_fs(fs)) ** 0.25)


def mtvv_of_weighted(aw, fs: float, tau: float = MTVV_TAU_S):
    """Maximum transient vibration value: the largest :func:`running_rms` over ``tau`` [s] of a weighted record.

    ``aw`` and the result as in :func:`rms_of_weighted`, MTVV in [m/s^2].

    References
    ----------
    ISO 2631-1:1997 clause 6 (running rms method, MTVV).
    """
    return _scalar(np.max(running_rms(aw, fs, tau), axis=-1))


def weighted_rms(a, fs: float, method: str = "iir"):
    """Frequency-weighted rms acceleration a_w of a raw record: :func:`rms_of_weighted` of :func:`weight_signal`.

    Parameters
    ----------
    a, fs, method
        Vertical acceleration [m/s^2] (time along the last axis), sampling rate [Hz] and weighting
        implementation, as in :func:`weight_signal`.

    Returns
    -------
    float or ndarray
        a_w [m/s^2].
    """
    return rms_of_weighted(weight_signal(a, fs, method))


def vdv(a, fs: float, method: str = "iir"):
    """Vibration dose value of a raw record [m/s^1.75]: :func:`vdv_of_weighted` of :func:`weight_signal`.

    ``a``, ``fs``, ``method`` and the shape of the result as in :func:`weighted_rms`.
    """
    return vdv_of_weighted(weight_signal(a, fs, method), fs)


def running_rms(aw, fs: float, tau: float = MTVV_TAU_S) -> np.ndarray:
    """Running rms of an already weighted record with linear integration over the last ``tau`` seconds.

    Parameters
    ----------
    aw : array_like, shape (..., nt)
        Weighted acceleration [m/s^2].
    fs : float
        Sampling rate [Hz].
    tau : float
        Integration time [s]; the window holds ``N = round(tau fs)`` samples.

    Returns
    -------
    ndarray, shape (..., nt - N + 1)
        ``sqrt((1/N) sum_{k=n-N+1}^{n} aw_k^2)`` at every sample n with a full window [m/s^2].

    References
    ----------
    ISO 2631-1:1997 clause 6 (running rms method, linear integration).
    """
    fs = _check_fs(fs)
    tau = float(tau)
    if not math.isfinite(tau) or tau <= 0:
        raise ComfortInputError(f"tau: integration time must be a positive number of seconds, got {tau}")
    nwin = round(tau * fs)
    aw = np.asarray(aw, dtype=float)
    if nwin < 1 or aw.shape[-1] < nwin:
        raise ComfortInputError(f"tau={tau:g} s: the record ({aw.shape[-1]} samples at {fs:g} Hz) must hold "
                                f"at least one window of {max(nwin, 1)} samples")
    c = np.cumsum(np.concatenate([np.zeros(aw.shape[:-1] + (1,)), aw**2], axis=-1), axis=-1)
    ms = (c[..., nwin:] - c[..., :-nwin]) / nwin
    return np.sqrt(np.clip(ms, 0.0, None))


def mtvv(a, fs: float, tau: float = MTVV_TAU_S, method: str = "iir"):
    """Maximum transient vibration value of a raw record [m/s^2]: :func:`mtvv_of_weighted` of :func:`weight_signal`.

    ``a``, ``fs``, ``method`` and the shape of the result as in :func:`weighted_rms`; ``tau`` is the
    running-rms integration time [s].
    """
    return mtvv_of_weighted(weight_signal(a, fs, method), fs, tau)


@dataclass(frozen=True)
class RideComfortResult:
    """ISO 2631-1 ride indices of one vertical acceleration record.

    Attributes
    ----------
    weighted_rms_m_per_s2 : float
        a_w [m/s^2].
    vdv_m_per_s175 : float
        Vibration dose value [m/s^1.75].
    mtvv_m_per_s2 : float
        Maximum transient vibration value over ``tau_s`` [m/s^2].
    crest_factor : float
        max|a_w| / a_w [-]; ISO 2631-1 asks for the additional methods (MTVV, VDV) beside a_w when it
        exceeds 9.
    duration_s, fs_hz, tau_s : float
        Record length [s], sampling rate [Hz], MTVV integration time [s].
    method : str
        Weighting implementation ("iir" or "fft").
    """

    weighted_rms_m_per_s2: float
    vdv_m_per_s175: float
    mtvv_m_per_s2: float
    crest_factor: float
    duration_s: float
    fs_hz: float
    tau_s: float
    method: str

    def as_dict(self) -> dict:
        """JSON-ready dict of every field."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def ride_comfort(a, fs: float, tau: float = MTVV_TAU_S, method: str = "iir") -> RideComfortResult:
    """a_w, VDV, MTVV and crest factor of one record, weighted once.

    Parameters
    ----------
    a : array_like, shape (nt,)
        Vertical acceleration [m/s^2].
    fs : float
        Sampling rate [Hz].
    tau : float
        MTVV integration time [s].
    method : {"iir", "fft"}
        Weighting implementation, see :func:`weight_signal`.

    Returns
    -------
    RideComfortResult

    References
    ----------
    ISO 2631-1:1997 clause 6 (crest factor, weighted rms, running rms/MTVV, VDV).
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 1:
        raise ComfortInputError(f"a: ride_comfort takes one record (1-D), got shape {a.shape}")
    aw = weight_signal(a, fs, method)
    fs = float(fs)
    rms = rms_of_weighted(aw)
    return RideComfortResult(
        weighted_rms_m_per_s2=rms,
        vdv_m_per_s175=vdv_of_weighted(aw, fs),
        mtvv_m_per_s2=mtvv_of_weighted(aw, fs, tau),
        crest_factor=float(np.max(np.abs(aw)) / rms) if rms > 0 else float("nan"),
        duration_s=a.size / fs, fs_hz=fs, tau_s=float(tau), method=method)
