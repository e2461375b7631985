"""Load spectra of a time-domain run (SPEC section 18): level crossings per km beside Rice's formula, and
rainflow cycles (ASTM E1049-85) per km binned by range and mean, with an optional relative Miner damage.

Level crossings. An up-crossing of level ``a`` is a pair of successive samples with ``x[i] < a <= x[i+1]``;
``N(a)`` is their number in the statistics window divided by the distance travelled in it [1/km], counted
on the band-limited record (the one ``rms`` and ``peak`` describe, :func:`mbs.statistics.band_limit`) and on
the full record. Beside it, for a constant-speed run, Rice's formula for a Gaussian response of the
one-sided PSD ``S`` over the band,

    nu+(a) = (1 / 2 pi) (sigma_v / sigma_x) exp(-(a - mu)^2 / (2 sigma_x^2)),
    sigma_x^2 = int S df,  sigma_v^2 = int (2 pi f)^2 S df,

in crossings per second, per km ``nu+ * 1000 / v``; ``S`` is the PEM reference's PSD (the linear
prediction) and, as a second curve, the run's own Welch PSD (a Gaussian process with the nonlinear run's
spectrum: the gap between the two curves is the linearisation's error in sigma, the gap between the Welch
curve and the count is the record's departure from Gaussian). ``mu`` is the response's mean in the window
(the full record's; SPEC: "mean added where the response has one": the accelerations and, by the statics
of a stationary roll, the dynamic load coefficients have none to speak of, the band-limited records none at
all, since 0 Hz is outside the band). A run whose speed varies (takeoff, landing, a speed file) is counted
per km of the distance travelled in the window and has no Rice curve: it is not stationary.

Rainflow. ASTM E1049-85 section 5.4.4 (the three-point rule, with half cycles for the ranges containing the
starting point and for the residue) as the ``rainflow`` package counts them (compiled), on the full record (the physical load
history) in the window: a cycle's range ``S`` and mean, ``n = 1`` or ``1/2``. Cycles per km are binned in a
range-mean matrix. With an S-N slope ``m`` the relative Miner damage per km is ``D = sum n_i S_i^m / L``
[(unit)^m / km]: the damage of an S-N curve ``N(S) = C S^-m`` with ``C = 1`` in the response's unit (m/s^2
for accelerations; the static wheel load at rest for a DLC, so that ``S`` is a range in static loads).
Only ratios of ``D`` (between runs, gears, runways) have meaning: divide by the real C for a life.

References
----------
SPEC.md section 18; Rice S.O. (1945), "Mathematical analysis of random noise", Bell Syst. Tech. J. 24,
section 3.3; ASTM E1049-85 (reapproved 2017), "Standard Practices for Cycle Counting in Fatigue Analysis",
section 5.4.4 and Fig. 6; Miner M.A. (1945), J. Appl. Mech. 12, A159.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from profiles.errors import InputError
from psd_reference.linear_model import RESPONSE_UNITS

#: the responses whose load spectra a run writes: accelerations and the three gears' DLCs
SPECTRA_SERIES = ("CGA", "PSA", "NGDLC", "MGDLC_R", "MGDLC_L")
#: levels of an exceedance curve (equally spaced from the window's minimum to its maximum)
N_LEVELS = 201
#: bins of a rainflow matrix along range and along mean
RAINFLOW_BINS = 20
#: the accepted S-N slopes m (welded steel 3-5, aluminium alloys up to ~10; 20 is far beyond any metal)
SN_SLOPE_RANGE = (1.0, 20.0)
#: levels (multiples of the PEM sigma) of the console's and summary's comparison table
SIGMA_LEVELS = (1.0, 2.0, 3.0)


# ---------------------------------------------------------------------------------------------- crossings
def up_crossings(x, levels) -> np.ndarray:
    """Number of up-crossings of every level: pairs of successive samples with ``x[i] < a <= x[i+1]``.

    Vectorised over the levels: an up-going pair crosses the levels in ``(x[i], x[i+1]]``, so the count of
    level ``a`` is #(pairs with ``x[i] < a``) - #(pairs with ``x[i+1] < a``) among the up-going pairs.

    Parameters
    ----------
    x : array_like (nt,), a record; levels : array_like, the levels [unit of x]
    """
    x = np.asarray(x, dtype=float)
    levels = np.asarray(levels, dtype=float)
    up = x[1:] > x[:-1]
    lo, hi = np.sort(x[:-1][up]), np.sort(x[1:][up])
    return (np.searchsorted(lo, levels, side="left") - np.searchsorted(hi, levels, side="left")).astype(np.int64)


@dataclass(frozen=True)
class RiceParameters:
    """Rice's formula's parameters of one PSD over a band (SPEC section 18).

    sigma [unit], sigma_dot [unit/s] (sqrt of int (2 pi f)^2 S df), mean [unit]; ``nu0`` [1/s] the rate of
    up-crossings of the mean, ``sigma_dot / (2 pi sigma)``.
    """

    sigma: float
    sigma_dot: float
    mean: float = 0.0

    @property
    def nu0(self) -> float:
        return self.sigma_dot / (2.0 * math.pi * self.sigma) if self.sigma > 0 else 0.0

    def rate(self, levels) -> np.ndarray:
        """``nu+(a)`` [up-crossings per second] at the levels [unit]."""
        a = np.asarray(levels, dtype=float) - self.mean
        if self.sigma <= 0:
            return np.zeros_like(a)
        return self.nu0 * np.exp(-0.5 * (a / self.sigma) ** 2)


def rice_parameters(freq, psd, band=None, mean: float = 0.0) -> RiceParameters:
    """sigma and sigma_dot of a one-sided PSD ``psd`` [unit^2/Hz] on ``freq`` [Hz] over ``band`` (trapezoid).

    ``band`` None: the whole grid. The band's edges are taken on the grid (bins within 1e-9 relative).
    """
    freq = np.asarray(freq, dtype=float)
    psd = np.asarray(psd, dtype=float)
    if band is not None:
        sel = (freq >= band[0] * (1 - 1e-9)) & (freq <= band[1] * (1 + 1e-9))
        freq, psd = freq[sel], psd[sel]
    var = float(np.trapezoid(psd, freq))
    var_dot = float(np.trapezoid((2.0 * math.pi * freq) ** 2 * psd, freq))
    return RiceParameters(sigma=math.sqrt(max(var, 0.0)), sigma_dot=math.sqrt(max(var_dot, 0.0)), mean=float(mean))


@dataclass(frozen=True)
class LevelCrossings:
    """Exceedance curves N(a) [up-crossings per km] of a run's responses (SPEC section 18).

    Attributes
    ----------
    names : tuple of series names (SPECTRA_SERIES)
    levels : dict name -> ndarray [unit of the response]
    band_per_km, full_per_km : dict name -> ndarray [1/km]; counted on the band-limited and the full record
    rice_pem, rice_welch : dict name -> RiceParameters, or None (no PEM reference / speed not constant)
    distance_km : float, distance travelled in the window [km]; duration_s : float [s]
    speed_mps : float or None, the constant speed (None: the speed varies, no Rice curve)
    band : (fmin, fmax) [Hz]; mean : dict name -> window mean of the full record [unit]
    note : str, what is and is not drawn and why
    """

    names: tuple
    levels: dict
    band_per_km: dict
    full_per_km: dict
    distance_km: float
    duration_s: float
    speed_mps: float | None
    band: tuple
    mean: dict
    rice_pem: dict | None = None
    rice_welch: dict | None = None
    note: str = ""

    def rice_per_km(self, name: str, source: str = "pem", levels=None) -> np.ndarray | None:
        """Rice's N(a) [1/km] of ``name`` from the PEM (``source="pem"``) or the run's Welch PSD (``"welch"``)."""
        params = self.rice_pem if source == "pem" else self.rice_welch
        if params is None or self.speed_mps is None:
            return None
        lv = self.levels[name] if levels is None else levels
        return params[name].rate(lv) * 1e3 / self.speed_mps

    def counted_per_km(self, name: str, levels, record: str = "band") -> np.ndarray:
        """N(a) [1/km] at arbitrary levels, interpolated on the curve (exact at the grid's levels)."""
        curve = self.band_per_km if record == "band" else self.full_per_km
        return np.interp(levels, self.levels[name], curve[name], left=np.nan, right=0.0)

    def columns(self) -> dict:
        """crossings.csv's columns: per response ``level_<name>``, ``band_per_km_<name>``,
        ``full_per_km_<name>`` and, when they exist, ``rice_pem_per_km_<name>``, ``rice_welch_per_km_<name>``."""
        cols = {}
        for k in self.names:
            cols[f"level_{k}"] = self.levels[k]
            cols[f"band_per_km_{k}"] = self.band_per_km[k]
            cols[f"full_per_km_{k}"] = self.full_per_km[k]
            for src, params in (("pem", self.rice_pem), ("welch", self.rice_welch)):
                if params is not None and self.speed_mps is not None:
                    cols[f"rice_{src}_per_km_{k}"] = self.rice_per_km(k, src)
        return cols

    def sigma_table(self, counts: dict | None = None) -> dict:
        """Counted (band-limited) N against Rice-PEM's at ``+k sigma_PEM`` for k in SIGMA_LEVELS.

        ``counts``: {name: counts at those levels} already counted (:func:`level_crossings` fills it).
        Returns {name: [{k, level, counted_per_km, rice_pem_per_km, rice_welch_per_km}, ...]} (empty
        without a PEM reference).
        """
        if self.rice_pem is None or self.speed_mps is None:
            return {}
        out = {}
        for k in self.names:
            p = self.rice_pem[k]
            lv = np.array([p.mean + s * p.sigma for s in SIGMA_LEVELS])
            counted = (np.asarray(counts[k]) / self.distance_km if counts is not None else
                       self.counted_per_km(k, lv))
            welch = self.rice_per_km(k, "welch", lv)
            out[k] = [{"k_sigma": s, "level": float(a), "counted_per_km": float(c),
                       "rice_pem_per_km": float(r),
                       "rice_welch_per_km": None if welch is None else float(w)}
                      for s, a, c, r, w in zip(SIGMA_LEVELS, lv, counted, self.rice_per_km(k, "pem", lv),
                                               welch if welch is not None else [None] * lv.size)]
        return out


def level_crossings(result, stats=None, pem=None, names=SPECTRA_SERIES, n_levels: int = N_LEVELS,
                    levels: dict | None = None, band=None) -> LevelCrossings:
    """The :class:`LevelCrossings` of a run's statistics window (module docstring; SPEC section 18).

    Parameters
    ----------
    result : mbs.simulate.RunResult
    stats : mbs.statistics.Statistics, optional
        Its band-limited records, band, Welch PSDs and means are used (else recomputed for ``names``:
        the band-limited records by :func:`mbs.statistics.band_limit`, no Welch curve).
    pem : psd_reference.pem.PEMResult, optional
        The linear reference of the run's condition (constant speed only).
    levels : dict name -> array, optional
        The levels to count [unit]; default ``n_levels`` from the window's minimum to its maximum (both
        records).
    band : (fmin, fmax) [Hz]; default the stats' band, else 0.1-30 Hz.
    """
    from psd_reference.pem import DEFAULT_BAND_HZ

    from .statistics import _window, band_limit

    sel = _window(result)
    fs = 1.0 / result.settings["output_dt_s"]
    band = tuple(band or (stats.band if stats is not None else DEFAULT_BAND_HZ))
    s = result.s[sel]
    distance_km = float(s[-1] - s[0]) / 1e3
    if distance_km <= 0:
        raise InputError("the statistics window covers no distance: level crossings per km are undefined")
    v = result.v[sel]
    constant = bool(np.ptp(v) <= 1e-9 * max(float(np.max(np.abs(v))), 1.0))
    speed = float(v[0]) if constant else None
    lv_out, band_km, full_km, mean = {}, {}, {}, {}
    rice_pem, rice_welch = ({} if pem is not None and constant else None), ({} if stats is not None and constant
                                                                          else None)
    for k in names:
        full = np.asarray(result.series[k], dtype=float)
        limited = stats.band_series.get(k) if stats is not None and stats.band_series else None
        if limited is None:
            limited = band_limit(full, fs, band)
        xb, xf = limited[sel], full[sel]
        mean[k] = float(xf.mean())
        if levels is not None and k in levels:
            lv = np.asarray(levels[k], dtype=float)
        else:
            lv = np.linspace(min(xb.min(), xf.min()), max(xb.max(), xf.max()), int(n_levels))
        lv_out[k] = lv
        band_km[k] = up_crossings(xb, lv) / distance_km
        full_km[k] = up_crossings(xf, lv) / distance_km
        if rice_pem is not None:
            rice_pem[k] = rice_parameters(pem.freq, pem.psd[k], band, mean[k])
        if rice_welch is not None:
            rice_welch[k] = rice_parameters(stats.freq, stats.psd[k], band, mean[k])
    if not constant:
        note = ("the speed varies: counted per km of the distance travelled in the window; no Rice curve (the "
                "record is not stationary)")
    elif pem is None:
        note = "no PEM reference for this run (a replayed profile): Rice's formula from the run's Welch PSD only"
    else:
        note = "Rice's formula from the PEM reference (linear) and from the run's Welch PSD, both over the band"
    return LevelCrossings(names=tuple(names), levels=lv_out, band_per_km=band_km, full_per_km=full_km,
                          distance_km=distance_km, duration_s=float(result.t[sel][-1] - result.t[sel][0]),
                          speed_mps=speed, band=(float(band[0]), float(band[1])), mean=mean,
                          rice_pem=rice_pem, rice_welch=rice_welch, note=note)


def sigma_counts(result, crossings: LevelCrossings, stats=None) -> dict:
    """Band-limited up-crossing counts at ``mu + k sigma_PEM`` (k in SIGMA_LEVELS), exact (not interpolated)."""
    from .statistics import _window, band_limit

    if crossings.rice_pem is None:
        return {}
    sel = _window(result)
    fs = 1.0 / result.settings["output_dt_s"]
    out = {}
    for k in crossings.names:
        limited = stats.band_series.get(k) if stats is not None and stats.band_series else None
        if limited is None:
            limited = band_limit(result.series[k], fs, crossings.band)
        p = crossings.rice_pem[k]
        out[k] = up_crossings(limited[sel], [p.mean + s * p.sigma for s in SIGMA_LEVELS])
    return out


# ---------------------------------------------------------------------------------------------- rainflow
def turning_points(x) -> np.ndarray:
    """The reversals of a record as ASTM E1049-85 section 5.4.4 reads them: the first and last samples and
    every sample where the slope changes sign, a plateau taken once (the ``rainflow`` package's
    ``reversals``, vectorised: its Python loop over every sample is the slow part of counting a long record).
    """
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return x.copy()
    y = x[np.r_[True, x[1:] != x[:-1]]]
    if y.size < 3:
        return y
    d = np.diff(y)
    inner = np.flatnonzero(d[:-1] * d[1:] < 0) + 1
    return y[np.r_[0, inner, y.size - 1]]


@dataclass(frozen=True)
class Cycles:
    """Rainflow cycles of one record: range [unit], mean [unit] and count (1 or 0.5) of each."""

    range: np.ndarray
    mean: np.ndarray
    count: np.ndarray

    @property
    def total(self) -> float:
        return float(self.count.sum())

    def damage(self, sn_slope: float) -> float:
        """``sum n_i S_i^m`` [(unit)^m] (Miner with ``C = 1``, module docstring)."""
        return float(np.sum(self.count * self.range ** float(sn_slope)))


def rainflow_cycles(x) -> Cycles:
    """ASTM E1049-85 rainflow cycles (section 5.4.4) of a record: the ``rainflow`` package's
    ``extract_cycles``, compiled (:mod:`mbs._rainflow_kernel`: the same cycles in the same order)."""
    from ._rainflow_kernel import extract_cycles

    tp = turning_points(x)
    if tp.size < 2:
        empty = np.zeros(0)
        return Cycles(empty, empty, empty)
    rng, mean, count = extract_cycles(np.ascontiguousarray(tp, dtype=np.float64))
    return Cycles(range=rng, mean=mean, count=count)


@dataclass(frozen=True)
class RainflowMatrix:
    """Cycles per km of one response binned by range (rows) and mean (columns).

    range_edges, mean_edges [unit]; per_km (n_range, n_mean) [cycles/km]; total_per_km [cycles/km];
    damage_per_km [(unit)^m / km] or None (no S-N slope); cycles: the unbinned :class:`Cycles`.
    """

    name: str
    range_edges: np.ndarray
    mean_edges: np.ndarray
    per_km: np.ndarray
    total_per_km: float
    max_range: float
    damage_per_km: float | None = None
    cycles: Cycles | None = field(default=None, repr=False)


def rainflow_matrix(name: str, cycles: Cycles, distance_km: float, sn_slope: float | None = None,
                    bins: int = RAINFLOW_BINS) -> RainflowMatrix:
    """Bin ``cycles`` in a range-mean matrix per km (``bins`` equal bins each way; a cycle on an inner edge
    goes to the upper bin, the largest range and mean into the last bin)."""
    if distance_km <= 0:
        raise InputError("rainflow per km: the record covers no distance")
    r, m, n = cycles.range, cycles.mean, cycles.count
    rmax = float(r.max()) if r.size else 0.0
    range_edges = np.linspace(0.0, rmax if rmax > 0 else 1.0, bins + 1)
    mlo, mhi = (float(m.min()), float(m.max())) if m.size else (0.0, 0.0)
    if mhi <= mlo:
        pad = max(abs(mlo), 1.0) * 1e-6
        mlo, mhi = mlo - pad, mhi + pad
    mean_edges = np.linspace(mlo, mhi, bins + 1)
    hist, _, _ = np.histogram2d(r, m, bins=(range_edges, mean_edges), weights=n)
    damage = None if sn_slope is None else cycles.damage(sn_slope) / distance_km
    return RainflowMatrix(name=name, range_edges=range_edges, mean_edges=mean_edges, per_km=hist / distance_km,
                          total_per_km=cycles.total / distance_km, max_range=rmax, damage_per_km=damage,
                          cycles=cycles)


@dataclass(frozen=True)
class Rainflow:
    """Rainflow range-mean matrices of a run's responses (full record in the window), per km.

    matrices : dict name -> RainflowMatrix; distance_km [km]; sn_slope m or None.
    """

    matrices: dict
    distance_km: float
    sn_slope: float | None = None

    @property
    def names(self) -> tuple:
        return tuple(self.matrices)

    def rows(self) -> tuple:
        """rainflow.csv: (header, rows) with one row per non-empty bin: response, range and mean bin edges
        [unit], cycles per km."""
        header = ["response", "range_lo", "range_hi", "mean_lo", "mean_hi", "cycles_per_km"]
        rows = []
        for k, mat in self.matrices.items():
            for i, j in zip(*np.nonzero(mat.per_km)):
                rows.append([k, mat.range_edges[i], mat.range_edges[i + 1], mat.mean_edges[j],
                             mat.mean_edges[j + 1], mat.per_km[i, j]])
        return header, rows

    def as_dict(self) -> dict:
        """Per response: cycles per km, the largest range, and the relative damage per km (with a slope)."""
        out = {"distance_km": self.distance_km, "sn_slope": self.sn_slope, "record": "full",
               "damage_definition": None if self.sn_slope is None else
               "sum n_i S_i^m per km with S the rainflow range in the response's unit (C = 1): relative only"}
        for k, mat in self.matrices.items():
            out[k] = {"cycles_per_km": mat.total_per_km, "max_range": mat.max_range,
                      "damage_per_km": mat.damage_per_km, "unit": RESPONSE_UNITS.get(k, "")}
        return out


def check_sn_slope(m) -> float | None:
    """An S-N slope in SN_SLOPE_RANGE, or None; anything else is an InputError naming the bound."""
    if m is None:
        return None
    m = float(m)
    lo, hi = SN_SLOPE_RANGE
    if not (math.isfinite(m) and lo <= m <= hi):
        raise InputError(f"--sn-slope {m:g}: expected an S-N slope m between {lo:g} and {hi:g} (S-N curve "
                         "N = C S^-m: about 3-5 for welded steel, up to ~10 for aluminium alloys)")
    return m


def rainflow_spectra(result, names=SPECTRA_SERIES, sn_slope: float | None = None,
                     bins: int = RAINFLOW_BINS) -> Rainflow:
    """The :class:`Rainflow` of a run's statistics window (full records, module docstring)."""
    from .statistics import _window

    sn_slope = check_sn_slope(sn_slope)
    sel = _window(result)
    s = result.s[sel]
    distance_km = float(s[-1] - s[0]) / 1e3
    mats = {k: rainflow_matrix(k, rainflow_cycles(np.asarray(result.series[k])[sel]), distance_km, sn_slope, bins)
            for k in names}
    return Rainflow(matrices=mats, distance_km=distance_km, sn_slope=sn_slope)
