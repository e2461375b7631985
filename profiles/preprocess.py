"""Profile preprocessing before PSD estimation: linear detrend, zero-phase high-pass, despike.

Every function takes a :class:`~profiles.profile_io.Profile` and returns a new one, appending the step
and its settings to ``provenance["processing"]``; :func:`spike_note` is the one console line naming what
``despike`` replaced (every command that reads a profile prints it).

References
----------
SPEC.md section 6; ISO 8608:2016 (detrending and high-pass filtering of measured profiles).
"""
from __future__ import annotations

import numpy as np
import scipy  # submodules load on first use (scipy's lazy loading): the CLI starts without them

from .errors import InputError
from .profile_io import Profile, ProfileLengthError
from .synthesis import DEFAULT_BAND

#: a zero-phase high-pass needs the profile to span several cutoff wavelengths
HIGHPASS_MIN_WAVELENGTHS = 3.0
#: the default high-pass cutoff wavelength of a replayed or assessed profile [m]: the synthesis band's long
#: end (1 / 0.01 cycles/m), so that a measured profile enters a run with the content a synthesised one has
DEFAULT_HIGHPASS_M = 1.0 / DEFAULT_BAND[0]


def detrend(profile: Profile) -> Profile:
    """Remove the least-squares straight line from every track (mean and grade)."""
    tracks = scipy.signal.detrend(np.asarray(profile.tracks), axis=1, type="linear")
    return profile.replace(tracks=tracks, provenance_step={"step": "detrend", "type": "linear"})


def highpass(profile: Profile, cutoff_wavelength: float, order: int = 4) -> Profile:
    """Zero-phase Butterworth high-pass (forward-backward) removing wavelengths longer than the cutoff.

    Parameters
    ----------
    cutoff_wavelength : float
        -3 dB wavelength of each pass; forward-backward filtering gives -6 dB there [m].
    order : int
        Butterworth order of each pass (the forward-backward response is its square).

    Raises
    ------
    ProfileLengthError
        If the profile is shorter than ``HIGHPASS_MIN_WAVELENGTHS`` cutoff wavelengths, or the cutoff is
        not longer than two station spacings.
    """
    lam = float(cutoff_wavelength)
    if not np.isfinite(lam) or lam <= 0:
        raise InputError(f"high-pass cutoff wavelength must be positive, got {cutoff_wavelength!r}")
    if lam <= 2.0 * profile.dx:
        raise ProfileLengthError(f"high-pass cutoff wavelength {lam:g} m must exceed two station spacings "
                                 f"({2 * profile.dx:g} m)")
    need = HIGHPASS_MIN_WAVELENGTHS * lam
    if profile.length < need:
        raise ProfileLengthError(f"profile is {profile.length:g} m long; a high-pass at {lam:g} m needs at "
                                 f"least {need:g} m ({HIGHPASS_MIN_WAVELENGTHS:g} wavelengths)")
    sos = scipy.signal.butter(order, 1.0 / lam, btype="highpass", fs=1.0 / profile.dx, output="sos")
    tracks = scipy.signal.sosfiltfilt(sos, np.asarray(profile.tracks), axis=1)
    return profile.replace(tracks=tracks, provenance_step={"step": "highpass", "cutoff_wavelength_m": lam,
                                                           "order": order, "filter": "Butterworth, zero-phase"})


def find_spikes(z, threshold: float = 25.0, window: int = 5):
    """Indices of isolated spikes: residual from a running median beyond ``threshold`` noise sigmas.

    The noise sigma is estimated from the second difference ``d_i = z_i - (z_{i-1} + z_{i+1})/2``
    (1.4826 MAD(d)/sqrt(1.5), the standard deviation of white measurement noise). Real profiles have
    heavy-tailed texture (joints, cracks: the measured profile in profiles/data has genuine features up to
    20 sigma), so the default threshold of 25 only flags gross errors; its two spikes are at 56 and 64.
    """
    z = np.asarray(z, dtype=float)
    if window < 3 or window % 2 == 0:
        raise InputError(f"despike window must be an odd number >= 3, got {window}")
    if z.size < window + 2:
        return np.array([], dtype=int)
    med = scipy.signal.medfilt(z, window)
    h = window // 2
    # medfilt pads with zeros: use the nearest full-window median at the ends
    med[:h] = med[h]
    med[-h:] = med[-h - 1]
    d = z[1:-1] - 0.5 * (z[:-2] + z[2:])
    sigma = 1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(1.5)
    if sigma == 0:
        return np.array([], dtype=int)
    return np.nonzero(np.abs(z - med) > threshold * sigma)[0]


def despike_tracks(x, tracks, threshold: float = 25.0, window: int = 5):
    """Isolated spikes of every track (see :func:`find_spikes`) replaced by linear interpolation in ``x``
    between the stations left.

    Parameters
    ----------
    x : array_like, shape (nx,)
        Stations [m], increasing (need not be uniform: a measured file before resampling).
    tracks : array_like, shape (ntracks, nx)
        Elevations [m].

    Returns
    -------
    tracks : ndarray, shape (ntracks, nx)
        The despiked elevations.
    step : dict
        The provenance step: ``threshold_sigma``, ``window``, and per track the stations ``x_m`` and the
        sizes ``size_m`` (elevation minus its replacement [m]) of the spikes replaced.
    """
    x = np.asarray(x, dtype=float)
    tracks = np.array(np.atleast_2d(tracks), dtype=float)
    where, sizes = [], []
    for j in range(tracks.shape[0]):
        idx = find_spikes(tracks[j], threshold, window)
        size = np.zeros(0)
        if idx.size:
            ok = np.ones(tracks.shape[1], dtype=bool)
            ok[idx] = False
            fill = np.interp(x[idx], x[ok], tracks[j, ok])
            size = tracks[j, idx] - fill
            tracks[j, idx] = fill
        where.append(x[idx].tolist())
        sizes.append(size.tolist())
    return tracks, {"step": "despike", "threshold_sigma": threshold, "window": window, "x_m": where,
                    "size_m": sizes}


def despike(profile: Profile, threshold: float = 25.0, window: int = 5) -> Profile:
    """Replace isolated spikes (see :func:`find_spikes`) by linear interpolation between their neighbours.

    The positions replaced and the spike sizes are recorded in the provenance (``x_m`` and ``size_m`` per
    track, :func:`despike_tracks`).
    """
    tracks, step = despike_tracks(profile.x, profile.tracks, threshold, window)
    return profile.replace(tracks=tracks, provenance_step=step)


def _signed_length(v_m: float) -> str:
    return f"{v_m:+.3g} m" if abs(v_m) >= 1.0 else f"{1e3 * v_m:+.3g} mm"


def spike_note(path, provenance: dict) -> str:
    """One line naming the spikes ``--despike`` replaced (track, station, size), or saying there were none."""
    steps = [s for s in provenance.get("processing", []) if s.get("step") == "despike"]
    if not steps:
        return f"despike {path}: not applied"
    step = steps[-1]  # the one just applied (a taxisim file may record an earlier one)
    spikes = [(j, x, size) for j, (xs, sizes) in enumerate(zip(step["x_m"], step["size_m"]))
              for x, size in zip(xs, sizes)]
    rule = f"beyond {step['threshold_sigma']:g} noise sigmas of a {step['window']}-point running median"
    if not spikes:
        return f"despike {path}: no spikes ({rule})"
    listed = ", ".join(f"track {j} at {x:g} m ({_signed_length(size)})" for j, x, size in spikes[:10])
    more = f" and {len(spikes) - 10} more (provenance)" if len(spikes) > 10 else ""
    return (f"despike {path}: {len(spikes)} spike{'s' * (len(spikes) > 1)} ({rule}), each replaced by linear "
            f"interpolation between its neighbours: {listed}{more}")
