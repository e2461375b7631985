"""Pseudo-excitation method (PEM) for stationary constant-speed taxiing.

References
----------
SPEC.md section 8; Lin J.H. (1992), "A fast CQC algorithm of PSD matrices for random seismic responses",
Computers & Structures 44(3), 683-687.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from profiles.coherence import check_coherence_kind, wheel_input_csd
from profiles.errors import InputError

from .aircraft import KMH, Aircraft
from .linear_model import MAIN_RESPONSES, RESPONSES, GearParams, frf_condensed, output_rows, response_key

DEFAULT_BAND_HZ = (0.1, 30.0)
DEFAULT_DF_HZ = 0.01
#: the reference taxi speed [km/h] of the 2023 method: Table 2's equivalent gear values hold there (the
#: gear-law calibration condition), and it is the default of every constant-speed command and study
REFERENCE_SPEED_KMH = 100.0
#: the same in m/s (the one conversion of it)
REFERENCE_SPEED_MPS = REFERENCE_SPEED_KMH * KMH
#: a bound on ground speeds, far above any aircraft's on the ground [km/h] (every command's and study's
#: speed check: a value in m/s or mph given as km/h passes, one in knots x 10 does not)
MAX_SPEED_KMH = 500.0
#: the largest frequency grid of a PEM: about 40 complex working values per frequency (~1.3 GB)
MAX_FREQ_POINTS = 2e6


def frequency_grid(band=DEFAULT_BAND_HZ, df: float = DEFAULT_DF_HZ) -> np.ndarray:
    """Uniform grid from band[0] > 0 to band[1] inclusive with step df [Hz] (0.1-30 Hz, 0.01 Hz: 2991 points)."""
    fmin, fmax = float(band[0]), float(band[1])
    if not (np.isfinite(fmin) and np.isfinite(fmax)) or fmin <= 0 or fmax <= fmin:
        raise InputError(f"frequency band must satisfy 0 < fmin < fmax (the roughness PSDs are infinite at "
                         f"0 Hz), got {fmin:g} {fmax:g}")
    if not np.isfinite(df) or df <= 0:
        raise InputError(f"frequency step df must be positive, got {df}")
    if df > fmax - fmin:
        raise InputError(f"frequency step df = {df} Hz is wider than the band {fmin}-{fmax} Hz")
    count = int(np.floor((fmax - fmin) / df + 1e-9)) + 1
    if count > MAX_FREQ_POINTS:
        raise InputError(f"frequency step df = {df:g} Hz over {fmin:g}-{fmax:g} Hz gives {count:.3g} frequencies "
                         f"(about {count * 16 * 40 / 1e9:.3g} GB of response arrays), above the limit of "
                         f"{MAX_FREQ_POINTS:.3g}; use a larger df")
    return fmin + df * np.arange(count)


def pseudo_excitations(S, method: str = "eig") -> np.ndarray:
    """Columns p_j with ``S = sum_j p_j p_j^H`` at every frequency, shape (nfreq, n, n).

    ``eig``: ``p_j = sqrt(lambda_j) phi_j`` (works for singular S, e.g. fully coherent tracks);
    ``cholesky``: ``S = L L^H`` where S is positive definite, eigen-decomposition where it is not.
    """
    S = np.asarray(S)
    if method == "eig":
        lam, phi = np.linalg.eigh(S)
        return phi * np.sqrt(np.clip(lam, 0.0, None))[:, None, :]
    if method == "cholesky":
        out = np.empty_like(S, dtype=complex)
        try:
            return np.linalg.cholesky(S)
        except np.linalg.LinAlgError:
            pass
        for i in range(S.shape[0]):  # rare path: some frequencies are singular
            try:
                out[i] = np.linalg.cholesky(S[i])
            except np.linalg.LinAlgError:
                out[i] = pseudo_excitations(S[i:i + 1], "eig")[0]
        return out
    raise InputError(f"unknown PEM factorisation {method!r}; valid: eig, cholesky")


def pem_psd(T, P) -> np.ndarray:
    """Auto-PSD of outputs with transfer rows T (..., nfreq, m, n) under pseudo-excitations P (nfreq, n, n).

    ``S_y = sum_j |T p_j|^2``, shape (..., nfreq, m).
    """
    Y = T @ P
    return (Y.real**2 + Y.imag**2).sum(-1)


def direct_psd(T, S) -> np.ndarray:
    """Output PSD matrix ``T S T^H`` computed directly (reference for the PEM), shape (..., nfreq, m, m)."""
    return T @ S @ np.conj(np.swapaxes(T, -1, -2))


def band_variance(freq, psd, band=None) -> np.ndarray:
    """Trapezoid-rule integral of a one-sided PSD over ``band`` (default: the whole grid) [unit^2]."""
    freq = np.asarray(freq)
    psd = np.asarray(psd)
    if band is not None:
        sel = (freq >= band[0] - 1e-12) & (freq <= band[1] + 1e-12)
        freq, psd = freq[sel], psd[..., sel]
    return np.trapezoid(psd, freq, axis=-1)


@dataclass(frozen=True)
class PEMResult:
    """Response PSDs of one stationary condition (SPEC section 8).

    Attributes
    ----------
    freq : ndarray [Hz]
    psd : dict name -> ndarray, one-sided PSD [unit^2/Hz] for every name in RESPONSES
    variance, rms : dict name -> float, over the whole frequency grid (trapezoid)
    peak_freq : dict name -> float [Hz]
    condition : dict (speed_mps, pavement, coherence, mass_case, band_hz, df_hz, spatial_band_cpm)
    """

    freq: np.ndarray
    psd: dict
    variance: dict
    rms: dict
    peak_freq: dict
    condition: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """The machine-readable summary of the four main responses (MGDLC = right main gear)."""
        keys = MAIN_RESPONSES
        return {"rms": {k: float(self.rms[response_key(k)]) for k in keys},
                "variance": {k: float(self.variance[response_key(k)]) for k in keys},
                "peak_freq_hz": {k: round(float(self.peak_freq[response_key(k)]), 9) for k in keys}}


def input_csd(ac: Aircraft, roughness, freq, speed: float, coherence: str = "isotropic",
              spatial_band=None, contact_length=None):
    """Wheel-input cross-spectral matrix of the aircraft's three wheels (n, r, l), (nfreq, 3, 3) [m^2/Hz]."""
    check_coherence_kind(coherence)
    return wheel_input_csd(roughness, freq, speed, ac.wheel_y, ac.wheel_x, coherence,
                           n_band=spatial_band, contact_length=contact_length)


def pem_response(ac: Aircraft, roughness, speed: float, coherence: str = "isotropic",
                 band=DEFAULT_BAND_HZ, df: float = DEFAULT_DF_HZ, method: str = "eig",
                 spatial_band=None, contact_length=None, strut_stiffness=None, strut_damping=None,
                 pavement_name: str | None = None, pseudo=None) -> PEMResult:
    """Response PSDs of every output at constant speed by the PEM.

    Parameters
    ----------
    ac : Aircraft
    roughness : PSD model (``gd(n)`` [m^3], ``local_slope(n)``)
    speed : float
        Ground speed [m/s].
    coherence : {"isotropic", "full", "independent"}
    band : (fmin, fmax) [Hz]; df : float [Hz]
    method : {"eig", "cholesky"}
    spatial_band : (nmin, nmax) [cycles/m] or None; restrict the roughness as a synthesised profile is.
    contact_length : float or None; tyre-enveloping length [m].
    strut_stiffness, strut_damping : equivalent strut values (n, r, l) replacing the file's.
    pseudo : ndarray (nfreq, 3, 3), optional
        Pseudo-excitations of this condition's input already computed (they do not depend on the struts:
        the statistical linearisation reuses them over its iterations).
    """
    if not np.isfinite(speed) or speed <= 0:
        raise InputError(f"speed must be positive, got {speed!r}")
    freq = frequency_grid(band, df)
    if pseudo is None:
        pseudo = pseudo_excitations(input_csd(ac, roughness, freq, speed, coherence, spatial_band,
                                              contact_length), method)
    P = pseudo
    p = GearParams.from_aircraft(ac, strut_stiffness, strut_damping)
    H = frf_condensed(p, freq)
    rows = output_rows(H, freq, p)
    T = np.stack([rows[k] for k in RESPONSES], axis=-2)  # (nfreq, m, 3)
    psd_all = pem_psd(T, P)
    psd = {k: psd_all[:, i] for i, k in enumerate(RESPONSES)}
    variance = {k: float(band_variance(freq, v)) for k, v in psd.items()}
    rms = {k: float(np.sqrt(v)) for k, v in variance.items()}
    peak = {k: float(freq[np.argmax(v)]) for k, v in psd.items()}
    condition = {"speed_mps": float(speed), "pavement": pavement_name or getattr(roughness, "name", "custom"),
                 "coherence": coherence, "mass_case": ac.mass_case, "band_hz": [float(band[0]), float(band[1])],
                 "df_hz": float(df), "method": method,
                 "spatial_band_cpm": None if spatial_band is None else [float(x) for x in spatial_band],
                 "contact_length_m": contact_length}
    return PEMResult(freq=freq, psd=psd, variance=variance, rms=rms, peak_freq=peak, condition=condition)
