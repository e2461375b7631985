"""Spectral statistics of simulated responses: Welch PSDs with chi-square bands, the PEM reference seen
through the Welch window, band variances with confidence intervals, and in-band fractions.

References
----------
SPEC.md sections 8 and 11. Bendat & Piersol (2010), "Random Data", 4th ed., sections 8.5 (chi-square
interval of a PSD estimate) and 8.2.1 (variance of a mean-square estimate, ``Var = (1/T) int G^2 df``).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy  # submodules load on first use (scipy's lazy loading): the CLI starts without them

from profiles.errors import InputError
from profiles.estimation import WelchCore, welch_core

DEFAULT_SEGMENT_S = 20.0


@dataclass(frozen=True)
class WelchEstimate(WelchCore):
    """One-sided Welch PSD of time records (:class:`profiles.estimation.WelchCore`) in time units.

    freq [Hz] from 0, psd [unit^2/Hz]; adds segment_s [s] and the sampling rate fs [Hz].
    """

    segment_s: float = 0.0
    fs: float = 0.0


def welch_bands(x, fs: float, segment_s: float = DEFAULT_SEGMENT_S, confidence: float = 0.95) -> WelchEstimate:
    """Welch PSD (Hann, 50 % overlap, mean removed per segment) with chi-square bands (SPEC section 11).

    Parameters
    ----------
    x : array_like (..., nt), signals along the last axis
    fs : float, sampling rate [Hz]
    segment_s : float, segment length [s] (default 20 s)
    confidence : float, level of the two-sided band
    """
    x = np.asarray(x, dtype=float)
    nperseg = int(round(segment_s * fs))
    if nperseg < 16:
        raise InputError(f"a Welch segment of {segment_s:g} s at {fs:g} Hz holds {nperseg} samples; need >= 16")
    if x.shape[-1] < nperseg:
        raise InputError(f"record of {x.shape[-1] / fs:g} s is shorter than one Welch segment ({segment_s:g} s)")
    est = welch_core(x, fs, nperseg, confidence)
    return WelchEstimate(**vars(est), segment_s=nperseg / fs, fs=float(fs))


def window_kernel(nperseg: int, fs: float, offsets) -> np.ndarray:
    """Spectral kernel of the periodic Hann window, ``K(nu) = |W(nu)|^2 / (fs sum w^2)`` [1/Hz].

    The expected Welch estimate is ``E[G_hat(f)] = int G(f') K(f - f') df'`` (``int K = 1``).
    """
    w = scipy.signal.get_window("hann", nperseg)
    t = np.arange(nperseg) / fs
    offsets = np.asarray(offsets, dtype=float)
    W = np.exp(-2j * np.pi * offsets[:, None] * t[None, :]) @ w
    return np.abs(W) ** 2 / (fs * np.sum(w**2))


@lru_cache(maxsize=8)
def _smoothing_weights(nperseg: int, fs: float, df: float, m: int) -> np.ndarray:
    """The window kernel on offsets ``df * (-m..m)`` as quadrature weights summing to one (read-only; the
    same for every reference a study smooths, so computed once per process)."""
    K = window_kernel(nperseg, fs, df * np.arange(-m, m + 1)) * df
    K /= K.sum()  # the truncated kernel still integrates to one
    K.setflags(write=False)
    return K


def smooth_reference(freq_ref, psd_ref, welch: WelchEstimate, reach_bins: int = 12) -> np.ndarray:
    """The PEM reference as the Welch estimator sees it: PSD convolved with the window kernel.

    ``freq_ref`` (uniform) and ``psd_ref`` (..., nref) must extend ``reach_bins`` Welch bins beyond the
    frequencies compared (outside the grid the reference is taken as 0). Returns values at ``welch.freq``,
    shape (..., nfreq).
    """
    freq_ref = np.asarray(freq_ref, dtype=float)
    psd_ref = np.asarray(psd_ref, dtype=float)
    df = freq_ref[1] - freq_ref[0]
    bin_hz = 1.0 / welch.segment_s
    m = int(np.ceil(reach_bins * bin_hz / df))
    nperseg = int(round(welch.segment_s * welch.fs))
    K = _smoothing_weights(nperseg, float(welch.fs), float(df), m)
    offsets = df * np.arange(-m, m + 1)
    out = np.zeros(psd_ref.shape[:-1] + welch.freq.shape)
    # bins whose whole kernel lies above the reference grid see only zeros: skip them
    rows = np.flatnonzero(welch.freq - offsets[-1] <= freq_ref[-1])
    grid = np.abs(welch.freq[rows, None] - offsets[None, :]).ravel()
    # the one-sided PSD seen by a two-sided kernel: negative frequencies mirror positive ones
    for idx in np.ndindex(psd_ref.shape[:-1]):
        g = np.interp(grid, freq_ref, psd_ref[idx], left=0.0, right=0.0).reshape(rows.size, K.size)
        out[idx + (rows,)] = g @ K
    return out


def fraction_in_band(welch: WelchEstimate, reference, band) -> float:
    """Fraction of Welch bins in ``band`` [Hz] whose chi-square band holds the reference value."""
    sel = (welch.freq >= band[0]) & (welch.freq <= band[1])
    ref = np.asarray(reference)[..., sel]
    inside = (welch.lower[..., sel] <= ref) & (ref <= welch.upper[..., sel])
    return float(np.mean(inside))


def welch_band_variance(welch: WelchEstimate, band) -> np.ndarray:
    """Band variance from a Welch PSD: trapezoid integral over ``band`` [Hz] (SPEC section 11 ``rms``)."""
    sel = (welch.freq >= band[0] - 1e-12) & (welch.freq <= band[1] + 1e-12)
    return np.trapezoid(welch.psd[..., sel], welch.freq[sel], axis=-1)


@dataclass(frozen=True)
class VarianceCheck:
    """Simulated band variance against the PEM variance, with the interval expected under agreement.

    ``ratio`` = simulated / PEM; the interval [lower, upper] is where the ratio falls with probability
    ``confidence`` if the simulation is a Gaussian process with the PEM spectrum: the mean square of a
    record of length T has ``dof = 2 T (int G df)^2 / int G^2 df`` (Bendat & Piersol 8.2.1) and
    ``ratio ~ chi2(dof)/dof``.
    """

    ratio: float
    lower: float
    upper: float
    dof: float
    confidence: float

    @property
    def inside(self) -> bool:
        return self.lower <= self.ratio <= self.upper


def variance_check(sim_variance: float, freq_ref, psd_ref, record_s: float, band,
                   confidence: float = 0.95) -> VarianceCheck:
    """Compare a simulated band variance with the PEM band variance (``freq_ref``, ``psd_ref``)."""
    freq_ref = np.asarray(freq_ref, dtype=float)
    sel = (freq_ref >= band[0] - 1e-12) & (freq_ref <= band[1] + 1e-12)
    g = np.asarray(psd_ref, dtype=float)[sel]
    f = freq_ref[sel]
    pem_var = np.trapezoid(g, f)
    dof = 2.0 * record_s * pem_var**2 / np.trapezoid(g * g, f)
    a = 1.0 - confidence
    lo, hi = scipy.stats.chi2.ppf([a / 2, 1 - a / 2], dof) / dof
    return VarianceCheck(ratio=float(sim_variance / pem_var), lower=float(lo), upper=float(hi), dof=float(dof),
                         confidence=float(confidence))
