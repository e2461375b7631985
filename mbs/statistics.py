"""Statistics of a time-domain run (SPEC sections 5, 11, 13): Welch PSDs, band-limited rms and peaks, full
rms and peaks, threshold exceedances, tyre and strut events, ISO 2631-1 ride indices.

Every statistic covers the statistics window ``[result.stats_start, end]``: the whole scenario when its
settling lead-in was run before t = 0 (``taxisim run``), or the record after the lead-in otherwise.

Band limiting (SPEC section 11: ``peak`` is band-passed zero-phase to the band of ``rms``) is an FFT
brick-wall band-pass of the *whole* record, taken of the record mirrored at its ends (the DCT-II's even
extension: the ends join without a jump). The whole record and not the window: the lead-in before the
window and the run-out after it (:data:`mbs.scenarios.RUN_OUT_S`) give the zero-phase filter the past and
the future it needs at the window's edges. Without them a record's last ~0.1 s depend on how it would
have gone on (white noise: errors up to 0.7 rms in the last 0.1 s, 0.12 rms in the last second, 0.02 rms
inside; a 50 Hz sine leaves 44 % of its amplitude in the band at a steep end).

A brick wall and not a Butterworth: ``rms`` is the Welch PSD integrated over exactly the band with unit
weight, and the brick wall passes exactly that band, so ``peak / rms`` is the crest factor of one signal.
A 4th-order Butterworth run forwards and backwards is -6 dB at its corners and passes ~1 % at 1.33 x the
upper edge; on the default run its PSA peak is 4 % lower and its NGDLC standard deviation 4 % lower than
the brick wall's, whose standard deviation matches the Welch band rms. The price is the ideal filter's
1/t kernel: a change at one end of the record (a kink of the mirror) moves the band-limited record
elsewhere by up to ~2 % of its rms through the 0.1 Hz edge (peaks by < 0.1 % on the default run).

References
----------
SPEC.md sections 5, 11, 13; Bendat & Piersol (2010), Random Data, 4th ed., section 8.5; ISO 2631-1:1997
clause 6 (a_w, VDV, MTVV); Britanak, Yip & Rao (2007), Discrete Cosine and Sine Transforms, ch. 2 (DCT-II
as the DFT of the even extension).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from profiles.errors import InputError
from profiles.estimation import chi2_band
from psd_reference.aircraft import GEAR_NAMES, G
from psd_reference.linear_model import MAIN_RESPONSES, response_key
from psd_reference.pem import DEFAULT_BAND_HZ

from .outputs import SERIES, count_onsets, tyre_events
from .spectra import DEFAULT_SEGMENT_S, welch_band_variance, welch_bands

#: the cockpit criterion of SPEC section 13: +/-0.4 g vertical, band-limited, at the pilot station and CG
COCKPIT_LIMIT_G = 0.4
COCKPIT_RESPONSES = ("PSA", "CGA")
#: responses whose band-limited records a Statistics keeps (plots); every name gets its band peak
BAND_SERIES = ("CGA", "PSA", "NGDLC", "MGDLC_R", "MGDLC_L")
#: the accelerations rated for ride (ISO 2631-1 Wk, SPEC section 13)
RIDE_RESPONSES = ("PSA", "CGA")
#: a Welch estimate with fewer degrees of freedom than this gets a warning (95 % band wider than x0.46-3.7)
MIN_DOF = 8.0
#: the automatic Welch segment: the requested one, shortened to a quarter of the record (whole seconds,
#: or tenths below 1 s) when the record holds fewer than four: 7 half-overlapped segments, ~13 dof
AUTO_SEGMENTS = 4


def auto_segment(record_s: float, requested: float = DEFAULT_SEGMENT_S) -> float:
    """Welch segment [s] for a record of ``record_s`` seconds (see AUTO_SEGMENTS)."""
    quarter = record_s / AUTO_SEGMENTS
    if quarter >= requested:
        return float(requested)
    if quarter >= 1.0:
        return float(math.floor(quarter))
    return max(math.floor(10.0 * quarter) / 10.0, 0.1)


def band_limit(x, fs: float, band=DEFAULT_BAND_HZ, axis: int = -1) -> np.ndarray:
    """Zero-phase brick-wall band-pass of records along ``axis`` (module docstring): the one band-limit
    filter of taxisim (run statistics, load spectra, assessment replays, takeoff/landing ensembles).

    The DCT-II of the record (the DFT of its even, half-sample symmetric extension: coefficient j is the
    frequency ``j fs / 2N``) keeps the coefficients with ``band[0] <= f <= band[1]``; the inverse DCT is
    the result. The record is first prefixed with its own mirror image, ``k`` samples, to a length the FFT
    factors quickly (k is a few per cent at most; a 1-hour record costs 0.1 s instead of 3 s): that moves
    the mirror point of the start k samples earlier, into the lead-in, and leaves the rest unchanged.

    Why the mirror and not zero padding (the ensembles' filter until issue 21): both are brick walls of
    gain exactly 1 in the band, so the variance of a stationary record inside is the band integral of its
    PSD either way, and neither wraps the end onto the start. A zero-padded record jumps to 0 at both ends
    (a step of the size of the record there, whose 1/f spectrum leaks through the band and whose 1/t
    kernel reaches into the record), while the even extension joins without a jump (leakage ~1/f^2); the
    mirror also needs no doubling of the FFT length (memory and time of a 1-hour record).

    Parameters
    ----------
    x : array_like (..., nt, ...); fs : float [Hz]; band : (fmin, fmax) [Hz]; axis : int
        The records and the axis of time.

    References
    ----------
    SPEC.md section 11 (band-limited statistics); Britanak, Yip & Rao (2007), ch. 2.
    """
    from scipy import fft

    x = np.asarray(x, dtype=float)
    if axis not in (-1, x.ndim - 1):
        return np.moveaxis(band_limit(np.moveaxis(x, axis, -1), fs, band), -1, axis)
    n = x.shape[-1]
    k = min(fft.next_fast_len(n, real=True) - n, n - 1)
    freq = np.arange(n + k) * fs / (2.0 * (n + k))
    drop = (freq < band[0] * (1 - 1e-9)) | (freq > band[1] * (1 + 1e-9))  # an edge on a bin is kept
    out = np.empty_like(x)
    flat_in, flat_out = x.reshape(-1, n), out.reshape(-1, n)
    for i in range(flat_in.shape[0]):  # one record at a time: a 1-hour record is 3.6e6 samples
        rec = flat_in[i]
        c = fft.dct(np.concatenate([rec[k - 1::-1], rec]) if k else rec, type=2)
        c[drop] = 0.0
        flat_out[i] = fft.idct(c, type=2)[k:]
    return out


def exceedances(x, fs: float, threshold: float) -> tuple:
    """(number of onsets of ``|x| > threshold``, time above [s]) of a record sampled at ``fs``.

    An onset is a sample above after one not above (one at the record's first sample counts): a sine of
    amplitude A > threshold gives two per period, above for ``1 - (2/pi) asin(threshold/A)`` of the time.
    """
    above = np.abs(np.asarray(x, dtype=float)) > threshold
    return count_onsets(above), float(np.count_nonzero(above)) / fs


@dataclass(frozen=True)
class Threshold:
    """A threshold on |response|: series name, value in the series' unit, and where it comes from."""

    name: str
    value: float
    source: str = "--threshold"

    @property
    def value_g(self) -> float | None:
        """The value in g for an acceleration (None for a DLC)."""
        return self.value / G if self.name in ("CGA", "PSA") else None


def cockpit_thresholds() -> tuple:
    """The +/-0.4 g cockpit criterion on PSA and CGA (SPEC section 13)."""
    return tuple(Threshold(k, COCKPIT_LIMIT_G * G, "cockpit criterion (NASA 1965)") for k in COCKPIT_RESPONSES)


@dataclass(frozen=True)
class Exceedance:
    """Exceedances of one threshold in the statistics window: band-limited record (the criterion's
    definition, SPEC section 13) and full record."""

    threshold: Threshold
    count: int
    time_above_s: float
    count_full: int
    time_above_full_s: float

    def as_dict(self) -> dict:
        th = self.threshold
        out = {"response": th.name, "threshold": th.value, "source": th.source}
        if th.value_g is not None:
            out["threshold_g"] = th.value_g
        out.update({"count": self.count, "time_above_s": self.time_above_s, "count_full": self.count_full,
                    "time_above_full_s": self.time_above_full_s})
        return out


@dataclass(frozen=True)
class GearEvents:
    """Tyre and strut events per gear (n, r, l) in the statistics window, and the gear's extremes.

    liftoff, zero_force : onsets of a zero tyre deflection / of a zero force while deflected (SPEC 5);
    bottoming, topping : onsets of a stroke beyond +compression / -extension limit (None without limits);
    max_compression_m, max_extension_m : largest stroke either way from static at rest [m];
    tyre_force_ratio : max tyre force / static wheel load at rest [-] (None without static loads);
    limits_m : (compression, extension) per gear [m] or None.
    """

    liftoff: dict
    zero_force: dict
    bottoming: dict | None
    topping: dict | None
    max_compression_m: dict
    max_extension_m: dict
    tyre_force_ratio: dict | None
    limits_m: dict | None

    @property
    def stroke_events(self) -> int:
        if self.bottoming is None:
            return 0
        return int(sum(self.bottoming.values()) + sum(self.topping.values()))


def gear_events(series, sel, limits=None, static_loads=None) -> GearEvents:
    """The :class:`GearEvents` of the rows ``sel`` of a run's series.

    ``limits``: {gear: (max compression, max extension)} [m] from static at rest; ``static_loads``:
    static wheel loads at rest (n, r, l) [N].
    """
    window = {k: np.asarray(v)[sel] for k, v in series.items() if k.startswith(("tyre_", "stroke_"))}
    liftoff, zero_force = tyre_events(window)
    stroke = {g: window[f"stroke_{g}"] for g in GEAR_NAMES}
    bottoming = topping = None
    if limits is not None:
        bottoming = {g: count_onsets(stroke[g] > limits[g][0]) for g in GEAR_NAMES}
        topping = {g: count_onsets(stroke[g] < -limits[g][1]) for g in GEAR_NAMES}
    ratio = None
    if static_loads is not None:
        ratio = {g: float(np.max(window[f"tyre_force_{g}"]) / w) for g, w in zip(GEAR_NAMES, static_loads)}
    return GearEvents(liftoff=liftoff, zero_force=zero_force, bottoming=bottoming, topping=topping,
                      max_compression_m={g: float(np.max(stroke[g])) for g in GEAR_NAMES},
                      max_extension_m={g: float(max(0.0, -np.min(stroke[g]))) for g in GEAR_NAMES},
                      tyre_force_ratio=ratio, limits_m=None if limits is None else
                      {g: tuple(map(float, limits[g])) for g in GEAR_NAMES})


def ride_indices(a, fs: float, sel) -> dict:
    """ISO 2631-1 a_w [m/s^2], VDV [m/s^1.75] and MTVV [m/s^2] of the rows ``sel`` of an acceleration.

    The Wk weighting (:func:`psd_reference.comfort.weight_signal`, the causal IIR) runs over the whole
    record, so its ~0.6 s start transient falls in the lead-in, not in the window; the indices are then
    ISO 2631-1 clause 6's over the window: ``a_w = sqrt(mean a_w(t)^2)``, ``VDV = (int a_w^4 dt)^(1/4)``,
    MTVV the largest 1 s running rms (the ``*_of_weighted`` indices of :mod:`psd_reference.comfort`).
    """
    from psd_reference.comfort import MTVV_TAU_S, mtvv_of_weighted, rms_of_weighted, vdv_of_weighted, weight_signal

    from ._iir_kernel import sosfilt

    aw = weight_signal(a, fs, sosfilt=sosfilt)[sel]  # scipy's sosfilt, compiled (the same digits)
    out = {"aw": rms_of_weighted(aw), "vdv": vdv_of_weighted(aw, fs)}
    out["mtvv"] = mtvv_of_weighted(aw, fs, MTVV_TAU_S) if aw.size >= round(MTVV_TAU_S * fs) else None
    return out


@dataclass(frozen=True)
class Statistics:
    """Statistics of a run's statistics window.

    freq [Hz], psd[name] one-sided Welch PSD [unit^2/Hz], ci_low/ci_high multiplicative factors of the
    95 % chi-square band, dof equivalent degrees of freedom (interior bins); rms (band-limited over
    ``band``), rms_full (standard deviation of the record), peak (max |x| of the record band-passed to
    ``band``, :func:`band_limit`), peak_full (max |x| of the raw record), mean; band_series[name]: the whole
    band-limited record of the BAND_SERIES (for plots); exceedances (one per threshold); events
    (:class:`GearEvents`); ride[name] = {aw, vdv, mtvv} of RIDE_RESPONSES; segment_rule says how the Welch
    segment was chosen; window = (first, last) instant [s].
    """

    freq: np.ndarray
    psd: dict
    ci_low: float
    ci_high: float
    dof: float
    rms: dict
    rms_full: dict
    peak: dict
    mean: dict
    band: tuple
    segment_s: float
    window: tuple
    peak_full: dict = field(default_factory=dict)
    band_series: dict = field(default_factory=dict, repr=False)
    exceedances: tuple = ()
    events: GearEvents | None = None
    ride: dict = field(default_factory=dict)
    segment_rule: str = "given"
    rms_bandpassed: dict = field(default_factory=dict)

    @property
    def dof_low(self) -> bool:
        """Fewer than MIN_DOF degrees of freedom: a wide 95 % band."""
        return self.dof < MIN_DOF


def response_statistics(result, band=DEFAULT_BAND_HZ, segment_s: float | None = None,
                        names=SERIES, confidence: float = 0.95, thresholds=None, ride: bool = True,
                        events: bool = True) -> Statistics:
    """Welch PSDs, band-limited and full rms and peaks, exceedances, events and ride of the window.

    ``rms`` = sqrt of the Welch PSD (Hann, 50 % overlap) integrated (trapezoid) over ``band``,
    comparable with the PEM's; ``rms_full`` = standard deviation of the record; ``peak`` = max |x| of the
    band-limited record (:func:`band_limit` of the whole record, then the window); ``peak_full`` = max |x|
    of the raw record (for DLCs that is the dynamic part, for strokes the deviation from static at rest).

    Parameters
    ----------
    segment_s : float, optional
        Welch segment [s]; None: :func:`auto_segment` (20 s, or a quarter of a shorter record). A record
        shorter than a given segment is analysed as one segment.
    thresholds : sequence of Threshold, optional
        Default :func:`cockpit_thresholds`; counted on the band-limited and on the full record.
    ride, events : bool
        Compute the ride indices and the gear events (default); a Monte Carlo sample, which records
        neither, skips them (``ride={}``, ``events=None``).
    """
    sel = _window(result)
    t = result.t[sel]
    fs = 1.0 / result.settings["output_dt_s"]
    if t.size < 16:
        raise InputError(f"the run leaves {t.size} samples after the lead-in ({result.stats_start:g} s)")
    record_s = t.size / fs
    if segment_s is None:
        segment_s, rule = auto_segment(record_s), (f"auto: {DEFAULT_SEGMENT_S:g} s, or a quarter of a record "
                                                   f"shorter than {AUTO_SEGMENTS * DEFAULT_SEGMENT_S:g} s")
    else:
        rule = "given"
    seg = min(float(segment_s), record_s)
    names = tuple(names)
    psd, band_var, rms_full, peak, peak_full, mean, band_series = [], [], {}, {}, {}, {}, {}
    rms_bandpassed = {}
    est = None
    for k in names:  # one record at a time: bounded memory for long runs
        full = np.asarray(result.series[k], dtype=float)
        rec = full[sel]
        est = welch_bands(rec, fs, seg, confidence)
        psd.append(est.psd)
        band_var.append(float(welch_band_variance(est, band)))
        rms_full[k] = float(rec.std())
        peak_full[k] = float(np.max(np.abs(rec)))
        mean[k] = float(rec.mean())
        limited = band_limit(full, fs, band)
        peak[k] = float(np.max(np.abs(limited[sel])))
        rms_bandpassed[k] = float(np.sqrt(np.mean(limited[sel] ** 2)))
        if k in BAND_SERIES:
            band_series[k] = limited
    rms = {k: math.sqrt(max(v, 0.0)) for k, v in zip(names, band_var)}
    dof = float(est.dof[1])  # interior bins (the 0 and Nyquist bins carry half)
    lo, hi = chi2_band(1.0, dof, confidence)

    thresholds = cockpit_thresholds() if thresholds is None else tuple(thresholds)
    exc = []
    for th in thresholds:
        if th.name not in result.series:
            raise InputError(f"threshold on {th.name!r}: no such response; valid: {', '.join(BAND_SERIES)}")
        limited = band_series.get(th.name)
        if limited is None:
            limited = band_limit(result.series[th.name], fs, band)
        n_b, t_b = exceedances(limited[sel], fs, th.value)
        n_f, t_f = exceedances(np.asarray(result.series[th.name])[sel], fs, th.value)
        exc.append(Exceedance(th, n_b, t_b, n_f, t_f))

    gear = None
    if events and all(f"{p}_{g}" in result.series for p in ("stroke", "tyre_force", "tyre_deflection") for g in GEAR_NAMES):
        lim = result.settings.get("stroke_limits_m")
        gear = gear_events(result.series, sel, None if lim is None else {g: tuple(lim[g]) for g in GEAR_NAMES},
                             result.settings.get("static_wheel_loads_N"))
    ride = {k: ride_indices(result.series[k], fs, sel) for k in RIDE_RESPONSES
            if ride and k in result.series}
    return Statistics(freq=est.freq, psd=dict(zip(names, psd)), ci_low=float(lo), ci_high=float(hi), dof=dof,
                      rms=rms, rms_full=rms_full, peak=peak, mean=mean, band=(float(band[0]), float(band[1])),
                      segment_s=est.segment_s, window=(float(t[0]), float(t[-1])), peak_full=peak_full,
                      band_series=band_series, exceedances=tuple(exc), events=gear, ride=ride,
                      segment_rule=rule, rms_bandpassed=rms_bandpassed)


def _window(result) -> np.ndarray:
    """Rows of the statistics window: from ``stats_start`` to ``stats_end`` (the record's end if None)."""
    sel = result.t >= result.stats_start - 1e-12
    end = getattr(result, "stats_end", None)
    if end is not None:
        sel &= result.t <= end + 1e-12
    return sel


def summary_block(st: Statistics, key: str) -> dict:
    """``{CGA, PSA, NGDLC, MGDLC}`` of one statistic (MGDLC is the right main gear, SPEC section 3)."""
    values = getattr(st, key)
    return {k: float(values[response_key(k)]) for k in MAIN_RESPONSES}


def warnings(stats: Statistics) -> list:
    """One line per plausibility problem of the window's statistics (empty when there is none)."""
    out = []
    if stats.dof_low:
        out.append(f"the Welch estimate has {stats.dof:.1f} dof (< {MIN_DOF:g}): its 95 % band is "
                   f"x{stats.ci_low:.2f}-{stats.ci_high:.1f}; run longer or give a shorter --segment")
    ev = stats.events
    if ev is not None and ev.bottoming is not None and ev.stroke_events:
        parts = [f"{g}: {ev.bottoming[g]} bottoming, {ev.topping[g]} topping" for g in GEAR_NAMES
                 if ev.bottoming[g] or ev.topping[g]]
        out.append("strut stroke beyond the aircraft file's [strut_limits] (the model has no end stops: "
                   "results past the limits are not physical): " + "; ".join(parts))
    if ev is not None and sum(ev.liftoff.values()):
        out.append("a wheel left the ground: " + ", ".join(f"{g} {ev.liftoff[g]}" for g in GEAR_NAMES
                                                           if ev.liftoff[g]) + " lift-off(s)")
    return out


def run_summary(result, stats: Statistics) -> dict:
    """The summary of a run that ``taxisim run`` writes as summary.json (SPEC sections 11, 13, 14).

    Scenario, speeds, distance, lead-in, excitation, the four main responses' ``rms``, ``rms_full``,
    ``peak`` and ``peak_full``, exceedances, tyre and strut events per gear, ride indices, timing and the
    statistics settings with their definitions.
    """
    from psd_reference.aircraft import KMH
    from psd_reference.linear_model import RESPONSE_UNITS

    st = result.settings
    sc = st.get("scenario", {})
    exc = st.get("excitation", {})
    ref_speed = sc.get("v0_mps") if sc.get("kind") == "constant" else None
    sel = _window(result)
    tw, sw = result.t[sel], result.s[sel]
    ev = stats.events
    out = {
        "scenario": sc.get("name"),
        "mode": st.get("mode"),
        "engine": st.get("engine"),
        "speed_kmh": None if ref_speed is None else ref_speed / KMH,
        "speed_range_kmh": [float(result.v[sel].min() / KMH), float(result.v[sel].max() / KMH)],
        "duration_s": float(tw[-1] - tw[0]),
        "distance_m": float(sw[-1] - sw[0]),
        "lead_in": {"duration_s": result.lead_in_s, "distance_m": float(-result.s[0]) if result.lead_in_s else 0.0,
                    "speed_kmh": float(result.v[0] / KMH) if result.lead_in_s else None,
                    "where": ("before the scenario (t < 0)" if result.lead_in_s else
                              f"inside the record, first {result.stats_start:g} s")},
        "run_out_s": float(result.t[-1] - tw[-1]),
        "station_range_m": (None if result.station is None else
                            [float(result.station[sel][0]), float(result.station[sel][-1])]),
        "seed": exc.get("seed"),
        "pavement": exc.get("pavement"),
        "profile": exc.get("file"),
        "aircraft": st.get("aircraft"),
        "mass_case": st.get("mass_case"),
        "rms": summary_block(stats, "rms"),
        "rms_full": summary_block(stats, "rms_full"),
        "rms_bandpassed": summary_block(stats, "rms_bandpassed"),
        "peak": summary_block(stats, "peak"),
        "peak_full": summary_block(stats, "peak_full"),
        "exceedances": [e.as_dict() for e in stats.exceedances],
        "aw": {k: v["aw"] for k, v in stats.ride.items()},
        "vdv": {k: v["vdv"] for k, v in stats.ride.items()},
        "mtvv": {k: v["mtvv"] for k, v in stats.ride.items()},
    }
    if ev is not None:
        out.update({
            "liftoff_events": int(sum(ev.liftoff.values())),
            "liftoff_events_per_gear": ev.liftoff,
            "zero_force_events_per_gear": ev.zero_force,
            "strut": {"limits_m": None if ev.limits_m is None else
                      {g: {"compression": c, "extension": x} for g, (c, x) in ev.limits_m.items()},
                      "bottoming_events": ev.bottoming, "topping_events": ev.topping,
                      "max_compression_m": ev.max_compression_m, "max_extension_m": ev.max_extension_m},
            "tyre_force_max_over_static": ev.tyre_force_ratio,
        })
    else:
        out.update({"liftoff_events": result.liftoff_total, "liftoff_events_per_gear": result.liftoff_events,
                    "zero_force_events_per_gear": result.zero_force_events})
    out.update({
        "warnings": warnings(stats),
        "timing": {k: round(v, 4) for k, v in result.timing.items()},
        "statistics": {
            "window_s": list(stats.window), "band_hz": list(stats.band),
            "welch_segment_s": stats.segment_s, "welch_segment_rule": stats.segment_rule,
            "window": "hann", "overlap": 0.5, "dof": stats.dof, "dof_warning": stats.dof_low,
            "ci95_factors": [stats.ci_low, stats.ci_high],
            "rms_definition": "sqrt of the Welch PSD integrated over band_hz (SPEC 11)",
            "rms_full_definition": "standard deviation of the record in window_s",
            "rms_bandpassed_definition": "rms in window_s of the whole record band-passed to band_hz (the record "
                                         "peak is taken from): a second statistic, a few per cent from rms on a "
                                         "short record (the Welch estimate's leakage and window)",
            "peak_definition": "max |x| in window_s of the whole record band-passed to band_hz (zero-phase FFT "
                               "brick wall of the record and its mirror image, SPEC 11)",
            "peak_full_definition": "max |x| of the raw record in window_s",
            "exceedance_definition": "onsets of |x| > threshold in window_s (an onset at the window's first "
                                     "sample counts) and the time above; count/time_above_s on the band-limited "
                                     "record (as peak, SPEC 13), count_full/time_above_full_s on the raw record",
            "event_definition": "onsets in window_s: lift-off = zero tyre deflection, zero-force = zero tyre force "
                                "while deflected (SPEC 5), bottoming/topping = stroke beyond +compression/"
                                "-extension of the aircraft file's [strut_limits] (strokes from static at rest)",
            "ride_definition": "ISO 2631-1 Wk weighting (causal IIR over the whole record), then in window_s: "
                               "aw = rms [m/s^2], vdv = (int aw^4 dt)^(1/4) [m/s^1.75], mtvv = max 1 s running "
                               "rms [m/s^2]",
            "station_definition": "profile station under the nose wheel [m]"},
        "step_s": st.get("step_s"),
        "output_dt_s": st.get("output_dt_s"),
        "tyre_envelope_m": st.get("contact_length_m"),
        "units": {k: RESPONSE_UNITS[k] for k in MAIN_RESPONSES},
    })
    return out
