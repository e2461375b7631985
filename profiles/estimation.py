"""Spatial PSD estimation of profiles: Welch with chi-square confidence bands, octave-band averaging.

References
----------
SPEC.md sections 6 and 11 (one-sided Gd in m^3; Welch, Hann, 50 % overlap; chi-square bands with the
equivalent degrees of freedom of overlapped Hann segments). P. D. Welch (1967), IEEE Trans. Audio
Electroacoust. 15(2), 70-73; D. B. Percival and A. T. Walden (1993), "Spectral Analysis for Physical
Applications", section 6.17, eq. (292b).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .errors import InputError
from .profile_io import Profile, ProfileLengthError

#: the lowest usable Welch bin is this many bin spacings above 0 (the Hann main lobe is 2 bins wide)
MIN_BINS_ABOVE_DC = 3
MIN_SEGMENT_SAMPLES = 16


@lru_cache(maxsize=16)
def _hann(nperseg: int) -> np.ndarray:
    w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(nperseg) / nperseg)
    w.setflags(write=False)
    return w


def _window(nperseg: int) -> np.ndarray:
    """The periodic Hann window, as ``scipy.signal.get_window("hann", nperseg)`` (which scipy.signal.welch
    uses), without importing scipy.signal (read-only, cached)."""
    return _hann(int(nperseg))


@lru_cache(maxsize=64)  # a function of three integers, asked for once per record analysed
def welch_dof(nperseg: int, nseg: int, noverlap: int) -> float:
    """Equivalent degrees of freedom of a Welch estimate with overlapped Hann segments.

    ``nu = 2 K / (1 + 2 sum_{m>=1} (1 - m/K) |sum_t h_t h_{t+m s}|^2)`` with h the Hann window normalised to
    unit energy and s the segment step (Percival and Walden 1993, eq. 292b). About 1.89 K for 50 % overlap.
    """
    h = _window(nperseg)
    h = h / np.sqrt(np.sum(h**2))
    step = nperseg - noverlap
    acc = 0.0
    for m in range(1, nseg):
        shift = m * step
        if shift >= nperseg:
            break
        acc += (1.0 - m / nseg) * np.sum(h[:-shift] * h[shift:]) ** 2
    return 2.0 * nseg / (1.0 + 2.0 * acc)


def chi2_ppf(q, df) -> np.ndarray:
    """Quantile ``q`` of the chi-square distribution with ``df`` degrees of freedom (broadcast).

    ``2 P^-1(df/2, q)`` with ``P^-1`` the inverse regularised lower incomplete gamma function: what
    ``scipy.stats.chi2.ppf`` computes (its ``_ppf``), bit for bit, for ``df > 0`` and ``0 < q < 1`` (0 at
    ``q = 0``, inf at ``q = 1``, nan elsewhere, as there), without importing scipy.stats (about a second of a
    command's start: it builds every distribution's docstring).

    References
    ----------
    Abramowitz & Stegun (1964), 26.4.1 (chi-square as a gamma distribution of shape df/2, scale 2).
    """
    import scipy.special

    q, df = np.broadcast_arrays(np.asarray(q, dtype=float), np.asarray(df, dtype=float))
    out = np.full(q.shape, np.nan)
    good = (df > 0) & (q >= 0) & (q <= 1)
    inner = good & (q > 0) & (q < 1)
    out[inner] = 2 * scipy.special.gammaincinv(df[inner] / 2, q[inner])
    out[good & (q == 0)] = 0.0
    out[good & (q == 1)] = np.inf
    return out


def chi2_band(estimate, dof, confidence: float):
    """Two-sided chi-square confidence interval ``(nu G/chi2_{1-a/2}, nu G/chi2_{a/2})`` of a PSD estimate."""
    if not 0.0 < confidence < 1.0:
        raise InputError(f"confidence must be in (0, 1), got {confidence!r}")
    a = 1.0 - confidence
    dof = np.asarray(dof, dtype=float)
    estimate = np.asarray(estimate, dtype=float)
    # the quantiles of the few distinct dof values only (a Welch dof array holds two or three)
    values, inverse = np.unique(dof, return_inverse=True)
    lo_q, hi_q = (np.array(q)[inverse].reshape(dof.shape) for q in _chi2_quantiles(a, tuple(values.tolist())))
    return dof * estimate / hi_q, dof * estimate / lo_q


@lru_cache(maxsize=256)
def _chi2_quantiles(a: float, dofs: tuple) -> tuple:
    """(chi2 quantiles at a/2, at 1 - a/2) of each dof in ``dofs``, as tuples: :func:`chi2_ppf` once per
    (a, dofs) in a process (a Monte Carlo sample asks for the same five times)."""
    values = np.array(dofs, dtype=float)
    return tuple(chi2_ppf(a / 2, values).tolist()), tuple(chi2_ppf(1 - a / 2, values).tolist())


@dataclass(frozen=True)
class WelchCore:
    """The one Welch estimate every spectrum of taxisim is built on (spatial profiles and time records).

    Hann window, 50 % overlap, mean removed per segment, one-sided density (``scipy.signal.welch``).
    freq : (nfreq,) from 0 [1/unit of the sampling rate]; psd, lower, upper : (..., nfreq); dof : (nfreq,)
    equivalent degrees of freedom, halved at the 0 and Nyquist bins (which are real; as in
    scipy.signal.welch they are not doubled, so they estimate half the one-sided density); n_segments.
    """

    freq: np.ndarray = field(repr=False)
    psd: np.ndarray = field(repr=False)
    lower: np.ndarray = field(repr=False)
    upper: np.ndarray = field(repr=False)
    dof: np.ndarray = field(repr=False)
    nperseg: int
    n_segments: int
    confidence: float


def _welch_density(x, fs: float, nperseg: int, noverlap: int):
    """(freq, psd): what ``scipy.signal.welch(x, fs, "hann", nperseg, noverlap, detrend="constant")`` returns
    (one-sided density, mean of the segments' periodograms; tested to 1e-13), ~3x faster on a record.

    The segments start every ``nperseg - noverlap`` samples from the first (a tail shorter than a step is
    not used, as in scipy); each has its mean removed and the periodic Hann window applied; the 0 and
    Nyquist bins are not doubled.
    """
    step = nperseg - noverlap
    w = _window(nperseg)
    seg = np.lib.stride_tricks.sliding_window_view(x, nperseg, axis=-1)[..., ::step, :]
    seg = (seg - seg.mean(axis=-1, keepdims=True)) * w
    spec = np.fft.rfft(seg, axis=-1)
    psd = (spec.real**2 + spec.imag**2).mean(axis=-2) / (fs * np.sum(w * w))
    psd[..., 1:psd.shape[-1] - (1 if nperseg % 2 == 0 else 0)] *= 2.0
    return np.fft.rfftfreq(nperseg, 1.0 / fs), psd


def welch_core(x, fs: float, nperseg: int, confidence: float = 0.95) -> WelchCore:
    """Welch PSD of ``x`` (signals along the last axis) with its dof and chi-square band (SPEC section 11).

    The caller checks ``16 <= nperseg <= x.shape[-1]``.
    """
    x = np.asarray(x, dtype=float)
    noverlap = nperseg // 2
    freq, psd = _welch_density(x, float(fs), int(nperseg), noverlap)
    nseg = (x.shape[-1] - noverlap) // (nperseg - noverlap)
    dof = np.full(freq.shape, welch_dof(nperseg, nseg, noverlap))
    dof[0] *= 0.5  # the 0 bin is real: one chi-square degree of freedom per segment
    if nperseg % 2 == 0:
        dof[-1] *= 0.5  # so is the Nyquist bin
    lower, upper = chi2_band(psd, dof, confidence)
    return WelchCore(freq=freq, psd=psd, lower=lower, upper=upper, dof=dof, nperseg=int(nperseg),
                     n_segments=int(nseg), confidence=float(confidence))


@dataclass(frozen=True)
class SpatialPSD(WelchCore):
    """Welch estimate of the one-sided spatial PSD of each track: the :class:`WelchCore` in spatial units.

    Attributes
    ----------
    freq, psd, lower, upper, dof, nperseg, n_segments, confidence
        As in :class:`WelchCore`, with bin 0 dropped: ``freq`` [cycles/m] (also :attr:`n`), shape (nfreq,);
        ``psd`` [m^3] (also :attr:`gd`) and the chi-square band ``lower``, ``upper`` [m^3], shape
        (ntracks, nfreq); ``dof`` (halved at the Nyquist bin).
    segment_length : float
        Welch segment length [m] (bin spacing 1/segment_length).
    dx : float
        Station spacing [m].
    y_offsets : ndarray
        Lateral offsets of the tracks [m].
    """

    segment_length: float
    dx: float
    y_offsets: np.ndarray = field(repr=False)

    @property
    def n(self) -> np.ndarray:
        """Spatial frequency [cycles/m]: ``freq`` under its roughness name."""
        return self.freq

    @property
    def gd(self) -> np.ndarray:
        """PSD estimate Gd(n) [m^3]: ``psd`` under its roughness name."""
        return self.psd

    @property
    def n_min_usable(self) -> float:
        """Lowest frequency not biased by the window main lobe around n = 0 [cycles/m]."""
        return MIN_BINS_ABOVE_DC / self.segment_length


def segment_for_band(nmin: float) -> float:
    """Shortest Welch segment [m] whose usable bins reach down to ``nmin`` [cycles/m]."""
    return MIN_BINS_ABOVE_DC / float(nmin)


def check_band(profile: Profile, band, segment_length: float | None = None):
    """Check that a profile supports a spatial band; returns the segment length to use [m].

    Raises
    ------
    ProfileLengthError
        Naming the required profile length (or station spacing).
    """
    nmin, nmax = (float(b) for b in band)
    if not 0 < nmin < nmax:
        raise InputError(f"band must satisfy 0 < nmin < nmax, got {nmin:g} {nmax:g}")
    nyq = 0.5 / profile.dx
    if nmax > nyq:
        raise ProfileLengthError(f"band upper edge {nmax:g} cycles/m exceeds the profile's Nyquist frequency "
                                 f"{nyq:g} cycles/m; it needs stations at most {0.5 / nmax:g} m apart "
                                 f"(the profile has {profile.dx:g} m)")
    need = segment_for_band(nmin)
    if segment_length is None:
        segment_length = max(need, profile.length / 8.0)
    if segment_length < need * (1 - 1e-9):
        raise ProfileLengthError(f"band lower edge {nmin:g} cycles/m needs Welch segments of at least {need:g} m; "
                                 f"segment is {segment_length:g} m")
    if profile.length < segment_length:
        raise ProfileLengthError(f"profile is {profile.length:g} m long; band lower edge {nmin:g} cycles/m "
                                 f"(segments of {segment_length:g} m) needs a profile at least "
                                 f"{segment_length:g} m long")
    return float(segment_length)


def welch_psd(profile: Profile, segment_length: float | None = None, confidence: float = 0.95) -> SpatialPSD:
    """Welch estimate of the spatial PSD Gd(n) of every track, with chi-square confidence bands.

    Hann window, 50 % overlap, mean removed per segment, one-sided density scaling (SPEC section 11).

    Parameters
    ----------
    profile : Profile
        Preprocess first (detrend or high-pass); the estimate uses the whole record.
    segment_length : float, optional
        Segment length [m]; default one eighth of the profile (15 overlapped segments).
    confidence : float
        Confidence level of the band (default 0.95).

    Raises
    ------
    ProfileLengthError
        If the profile is shorter than the segment, or the segment holds fewer than 16 stations.
    """
    if segment_length is None:
        segment_length = profile.length / 8.0
    segment_length = float(segment_length)
    if not np.isfinite(segment_length) or segment_length <= 0:
        raise InputError(f"segment length must be positive, got {segment_length!r}")
    nperseg = int(round(segment_length / profile.dx))
    if nperseg < MIN_SEGMENT_SAMPLES:
        raise ProfileLengthError(f"segment of {segment_length:g} m holds {nperseg} stations; it needs at least "
                                 f"{MIN_SEGMENT_SAMPLES} ({MIN_SEGMENT_SAMPLES * profile.dx:g} m)")
    nx = profile.x.size
    if nperseg > nx:
        raise ProfileLengthError(f"profile is {profile.length:g} m long; a Welch segment of {segment_length:g} m "
                                 f"needs a profile at least {segment_length:g} m long")
    est = welch_core(np.asarray(profile.tracks), 1.0 / profile.dx, nperseg, confidence)
    # bin 0 (the mean) is dropped: a roughness PSD is infinite there
    return SpatialPSD(freq=est.freq[1:], psd=est.psd[:, 1:], lower=est.lower[:, 1:], upper=est.upper[:, 1:],
                      dof=est.dof[1:], nperseg=est.nperseg, n_segments=est.n_segments, confidence=est.confidence,
                      segment_length=nperseg * profile.dx, dx=profile.dx, y_offsets=np.asarray(profile.y_offsets))


@dataclass(frozen=True)
class BandPSD:
    """PSD averaged over octave or fractional-octave bands.

    Attributes
    ----------
    n_center, n_lower, n_upper : ndarray, shape (nbands,)
        Band centre (base 2, ``2^(i/fraction)`` cycles/m) and edges [cycles/m].
    gd : ndarray, shape (ntracks, nbands)
        Mean of the Welch bins in each band [m^3].
    lower, upper : ndarray, shape (ntracks, nbands)
        Chi-square band of the mean with ``dof`` degrees of freedom.
    dof : ndarray, shape (nbands,)
        Equivalent dof of the band mean (bin dof times bin count, reduced for the correlation of
        adjacent Hann bins).
    count : ndarray of int, shape (nbands,)
        Welch bins in each band.
    members : ndarray of int, shape (nfreq,)
        Band index of each Welch bin (-1 outside every band): average any model the same way.
    fraction : int
        1 for octaves, 3 for third octaves.
    band_cpm : (float, float)
        The frequency range the bins were taken from [cycles/m].
    """

    n_center: np.ndarray = field(repr=False)
    n_lower: np.ndarray = field(repr=False)
    n_upper: np.ndarray = field(repr=False)
    gd: np.ndarray = field(repr=False)
    lower: np.ndarray = field(repr=False)
    upper: np.ndarray = field(repr=False)
    dof: np.ndarray = field(repr=False)
    count: np.ndarray = field(repr=False)
    members: np.ndarray = field(repr=False)
    fraction: int
    band_cpm: tuple
    confidence: float

    def average(self, values) -> np.ndarray:
        """Average per-bin values (shape (..., nfreq)) over the same bins as the bands."""
        values = np.asarray(values, dtype=float)
        sel = self.members >= 0
        out = np.zeros(values.shape[:-1] + (self.count.size,))
        np.add.at(out, (..., self.members[sel]), values[..., sel])
        return out / self.count


def _bin_correlation(nperseg: int, lag: int) -> float:
    """Correlation of periodogram values ``lag`` bins apart for a Hann window: |sum h^2 e^{-2pi i lag t/N}|^2."""
    h2 = _window(nperseg) ** 2
    t = np.arange(nperseg)
    return float(np.abs(np.sum(h2 * np.exp(-2j * np.pi * lag * t / nperseg)) / np.sum(h2)) ** 2)


def band_average(psd: SpatialPSD, fraction: int = 3, band=None) -> BandPSD:
    """Average a Welch PSD over octave (``fraction=1``) or 1/fraction-octave bands.

    Parameters
    ----------
    psd : SpatialPSD
    fraction : int
        Bands per octave (1 or 3 usually).
    band : (nmin, nmax), optional
        Only Welch bins in this range are used (default: from the lowest usable bin, 3 bin spacings,
        to the highest bin). Bands partly covered keep the bins they have.
    """
    if int(fraction) < 1:
        raise InputError(f"fraction must be a positive integer, got {fraction!r}")
    fraction = int(fraction)
    if band is None:
        band = (psd.n_min_usable, psd.n[-1])
    nmin, nmax = (float(b) for b in band)
    i_lo = int(np.floor(fraction * np.log2(nmin))) - 1
    i_hi = int(np.ceil(fraction * np.log2(nmax))) + 1
    centers = 2.0 ** (np.arange(i_lo, i_hi + 1) / fraction)
    lo, hi = centers * 2 ** (-0.5 / fraction), centers * 2 ** (0.5 / fraction)
    members = np.full(psd.n.size, -1)
    inside = (psd.n >= nmin) & (psd.n <= nmax)
    idx = np.searchsorted(hi, psd.n, side="right")  # band whose upper edge is the first above n
    members[inside] = idx[inside]
    count = np.bincount(members[members >= 0], minlength=centers.size)
    keep = np.nonzero(count > 0)[0]
    remap = np.full(centers.size, -1)
    remap[keep] = np.arange(keep.size)
    members = np.where(members >= 0, remap[np.clip(members, 0, None)], -1)
    count = count[keep]
    nper = int(round(psd.segment_length / psd.dx))
    rho = [_bin_correlation(nper, d) for d in (1, 2, 3)]
    infl = 1.0 + 2.0 * sum(np.clip(1.0 - d / count, 0, None) * r for d, r in zip((1, 2, 3), rho))
    bin_dof = float(np.median(psd.dof))
    dof = bin_dof * count / infl
    result = BandPSD(n_center=centers[keep], n_lower=lo[keep], n_upper=hi[keep], gd=None, lower=None,
                     upper=None, dof=dof, count=count, members=members, fraction=fraction,
                     band_cpm=(nmin, nmax), confidence=psd.confidence)
    gd = result.average(psd.gd)
    lower, upper = chi2_band(gd, dof, psd.confidence)
    object.__setattr__(result, "gd", gd)
    object.__setattr__(result, "lower", lower)
    object.__setattr__(result, "upper", upper)
    return result
