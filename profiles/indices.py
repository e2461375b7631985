"""Runway and road roughness indices of a longitudinal profile: IRI, straightedge, Boeing bump (BBI).

One index a function, all with the same interface (FLife's one-method-a-unit layout): the first argument
is a :class:`profiles.profile_io.Profile` (one of its tracks, ``track=``) or an array of stations ``x``
[m] (strictly increasing, possibly irregularly spaced) with ``z`` [m]; the profile is taken as piecewise
linear between stations; each returns a frozen result dataclass with ``as_dict()``.

- :func:`iri` - International Roughness Index, golden quarter car at 80 km/h, per segment: the ASTM E1926
  reference algorithm (``method="astm"``, default) or the exact integral between stations (``"exact"``).
- :func:`straightedge` - rolling / physical straightedge and two-wheel profilograph deviation,
  presets ``"icao"`` (3 m, 3 mm) and ``"faa"`` (12 ft, 1/4 in), exceedance list.
- :func:`bump_analysis` - Boeing bump height H and length L for a geometric set of straightedge lengths
  from two station spacings to 120 m, and BBI = H / H_acceptable(L) against a criteria curve: by default
  the shipped acceptable limit (BBI = 1) reconstructed from ProFAA 3.1.0 results (:func:`boeing_bump_criteria`,
  SPEC.md section 16; a reconstruction, not Boeing's D6-81746 or the FAA's table), or a user's
  (:class:`BumpCriteria`, :func:`read_bump_criteria`).

Input errors raise :class:`IndexInputError` (a ``profiles.errors.InputError``) or, for a profile too short
for a segment or a straightedge, :class:`IndexLengthError` (also a ``ProfileLengthError``).

References
----------
SPEC.md section 13; docs/INDICES.md (every formula, its source, assumptions).
ASTM E1926-08, Standard Practice for Computing International Roughness Index of Roads from Longitudinal
Profile Measurements.
Sayers M.W. (1995), "On the calculation of International Roughness Index from longitudinal road profile",
Transportation Research Record 1501, 1-12.
Sayers M.W., Karamihas S.M. (1998), "The Little Book of Profiling", UMTRI.
Hayhoe G.F. (2012), "ProFAA Update", FAA Airport Pavement Working Group, April 25, 2012 (straightedge
modes of ProFAA).
FAA AC 150/5380-9 (2009), Guidelines and Procedures for Measuring Airfield Pavement Roughness (Boeing bump).
ICAO Annex 14 Vol. I, Attachment A (3 mm under a 3 m straightedge).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy  # submodules load on first use (scipy's lazy loading): the CLI starts without them

from .errors import InputError, positive_number
from .profile_io import ProfileLengthError
from .tables import read_two_columns

#: golden quarter car per unit sprung mass: tyre k1 [s^-2], spring k2 [s^-2], damper c [s^-1],
#: unsprung/sprung mass ratio mu [-] (ASTM E1926; Sayers 1995)
GOLDEN_CAR = {"k1": 653.0, "k2": 63.3, "c": 6.0, "mu": 0.15}
#: IRI simulation speed, 80 km/h [m/s]
IRI_SPEED_M_PER_S = 80.0 / 3.6
#: base of the moving average applied when the station spacing is shorter than it [m]
IRI_BASE_M = 0.25
#: length over which the initial slope is taken [m]
IRI_INIT_M = 11.0
#: longest sub-step of the zero-crossing search of the rectified slope [m] (see :func:`iri`)
IRI_SUBSTEP_M = 0.05
#: IRI methods: ``astm`` the ASTM E1926 reference algorithm (rectified slope sampled at the stations, moving
#: average of k = nint(base/dx) samples); ``exact`` the exact integral of the rectified slope between stations
IRI_METHODS = ("astm", "exact")
DEFAULT_IRI_METHOD = "astm"
#: relative tolerance of every comparison of a station spacing (with the moving-average base, with a rounding
#: tie, with a segment length): a file converted from feet has spacings 0.24999... m, which must not change
#: the result (docs/INDICES.md section 1)
SPACING_RTOL = 1e-3
#: how a profile is cut into segments (IRI of ``profile iri``, sections of ``assess``): the one rule, see
#: :func:`segment_bounds`
SEGMENT_RULE = ("complete segments of the segment length from the first station; when the profile is not a whole "
                "number of segments long, the remainder (shorter, to the last station) is a segment of its own with "
                "its own row, judged on its own stations (its IRI the average over its own length); a remainder "
                "shorter than a thousandth of a station spacing is none (the last segment ends at the last station)")


def segment_bounds(first_station_m: float, last_station_m: float, segment_m: float, dx_m: float) -> tuple:
    """Segment limits [m] by :data:`SEGMENT_RULE` and the number of complete segments.

    Complete ``segment_m`` segments from the first station; a profile that falls short of a whole number by
    less than ``SPACING_RTOL`` of a spacing ``dx_m`` still has it (the last segment ends at the last station);
    a longer remainder is the last, shorter segment, ending at the last station.

    Returns
    -------
    (bounds, n_complete) : ndarray (nseg + 1,), int
        ``nseg`` is ``n_complete`` or ``n_complete + 1`` (the remainder).
    """
    x0, x1, seg = float(first_station_m), float(last_station_m), float(segment_m)
    tol = SPACING_RTOL * float(dx_m)
    n = math.floor((x1 - x0 + tol) / seg)
    bounds = x0 + seg * np.arange(n + 1)
    if n and abs(x1 - bounds[-1]) <= tol:
        bounds[-1] = x1
    if x1 - bounds[-1] > tol:
        bounds = np.r_[bounds, x1]
    return bounds, n


@dataclass(frozen=True)
class StraightedgePreset:
    """A straightedge length [m] and deviation limit [m] from a standard."""

    length_m: float
    limit_m: float
    source: str


#: straightedge presets: ICAO Annex 14 Attachment A (new surfaces) and the FAA construction tolerance
STRAIGHTEDGE_PRESETS = {
    "icao": StraightedgePreset(3.0, 0.003, "ICAO Annex 14 Vol. I Attachment A: 3 mm under a 3 m straightedge "
                                           "(new surfaces)"),
    "faa": StraightedgePreset(12 * 0.3048, 0.25 * 0.0254, "FAA construction tolerance: 1/4 in under a 12 ft "
                                                           "straightedge"),
}
STRAIGHTEDGE_MODES = ("rolling", "physical", "physical_between_supports", "midpoint")

#: longest Boeing straightedge [m] (AC 150/5380-9)
BUMP_MAX_LENGTH_M = 120.0
#: the shipped Boeing bump acceptable-limit curve (BBI = 1), L [m], H [m], its provenance in its header
BOEING_CURVE_PATH = Path(__file__).resolve().parent / "data" / "boeing_bump_curve.csv"
#: how every output that uses the shipped curve names it (SPEC.md section 16)
BOEING_CURVE_SOURCE = ("Boeing bump acceptable limit (BBI = 1) reconstructed from ProFAA 3.1.0 results of a runway "
                       "survey (vidlen/APMS-V3.3, public/data/bbi-06-24-2026.json; docs/INDICES.md section 3): a "
                       "reconstruction, not Boeing's D6-81746 or the FAA's table; linear in L between its points, "
                       "0.5-54 m")
#: straightedge lengths per decade of the default geometric set of :func:`bump_analysis`
BUMP_LENGTHS_PER_DECADE = 20

_CHUNK_ELEMENTS = 2_000_000  # window-matrix elements per chunk (bounds memory of the vectorised windows)


class IndexInputError(InputError):
    """Bad input to a roughness index: the message names the parameter and what was needed."""


class IndexLengthError(IndexInputError, ProfileLengthError):
    """Profile too short for a segment, a straightedge or the IRI initialisation; names the lengths."""


class BumpCriteriaError(IndexInputError):
    """A bump criteria table or file that cannot be used: names file, line, field and what was expected."""


# ---------------------------------------------------------------------------------------------------------
# shared input handling

def profile_xz(profile_or_x, z=None, track: int = 0):
    """Stations and elevations of one profile line, from a Profile or from two arrays.

    Parameters
    ----------
    profile_or_x : Profile or array_like
        A :class:`profiles.profile_io.Profile` (then ``z`` must be None) or stations x [m], strictly
        increasing, irregular spacing allowed.
    z : array_like, optional
        Elevations [m] at ``x``.
    track : int
        Track of the Profile to use.

    Returns
    -------
    x, z : ndarray of float, shape (n,)
        Copies [m].
    """
    if hasattr(profile_or_x, "tracks") and hasattr(profile_or_x, "x"):
        if z is not None:
            raise IndexInputError("z: pass either a Profile or the arrays x and z, not a Profile and z")
        tracks = np.asarray(profile_or_x.tracks, dtype=float)
        if not (isinstance(track, (int, np.integer)) and -tracks.shape[0] <= track < tracks.shape[0]):
            raise IndexInputError(f"track: expected an index below {tracks.shape[0]}, got {track!r}")
        x = np.array(profile_or_x.x, dtype=float)
        zz = np.array(tracks[track], dtype=float)
    else:
        if z is None:
            raise IndexInputError("z: elevations [m] are needed with an array of stations x")
        x = np.array(profile_or_x, dtype=float)
        zz = np.array(z, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise IndexInputError(f"x: need a 1-D array of at least 2 stations [m], got shape {x.shape}")
    if zz.shape != x.shape:
        raise IndexInputError(f"z: shape {zz.shape} does not match the {x.size} stations of x")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(zz))):
        raise IndexInputError("x, z: stations and elevations must be finite")
    if np.any(np.diff(x) <= 0):
        k = int(np.argmax(np.diff(x) <= 0))
        raise IndexInputError(f"x: stations must be strictly increasing (x[{k}] = {x[k]:g} m, "
                              f"x[{k + 1}] = {x[k + 1]:g} m)")
    return x, zz


def _positive(name: str, value) -> float:
    """``value`` as a positive float, else an :class:`IndexInputError` naming ``name``."""
    return positive_number(value, name, error=IndexInputError)


def _runs(flag: np.ndarray):
    """(first, last) index pairs of the runs of True in a 1-D boolean array."""
    f = np.concatenate([[False], flag, [False]]).astype(np.int8)
    d = np.diff(f)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1))


# ---------------------------------------------------------------------------------------------------------
# IRI

@dataclass(frozen=True)
class IRIResult:
    """IRI of complete segments of one profile line.

    Attributes
    ----------
    start_m, end_m : ndarray, shape (nseg,)
        Segment limits [m]; complete segments of ``segment_m`` from the first analysed station.
    iri_m_per_km : ndarray, shape (nseg,)
        IRI of each segment [m/km] (= mm/m).
    overall_m_per_km : float
        IRI of the whole analysed length, remainder included [m/km].
    remainder_m : float
        Length after the last complete segment [m] (0 when the profile is a whole number of segments).
    analysed_from_m, analysed_to_m : float
        Range the quarter car ran over [m] (the moving average shortens the end by its base).
    moving_average_m : float
        Base of the moving average applied [m], 0 if none.
    speed_m_per_s : float
        Simulation speed [m/s].
    initial_slope : float
        Slope over the first ``init_m`` used for the initial state [m/m].
    method : str
        ``"astm"`` (rectified slope sampled at the stations, ASTM E1926) or ``"exact"`` (its exact integral
        between stations); :data:`IRI_METHODS`.
    moving_average_samples : int
        ASTM: number of samples k of the moving average (1: none); exact: 0.
    remainder_m_per_km : float
        IRI of the remainder over its own length [m/km] (NaN when there is none): the remainder is a
        segment of its own (:data:`SEGMENT_RULE`, :meth:`segments`).
    """

    start_m: np.ndarray
    end_m: np.ndarray
    iri_m_per_km: np.ndarray
    overall_m_per_km: float
    remainder_m: float
    analysed_from_m: float
    analysed_to_m: float
    moving_average_m: float
    speed_m_per_s: float
    initial_slope: float
    method: str = DEFAULT_IRI_METHOD
    moving_average_samples: int = 0
    remainder_m_per_km: float = float("nan")

    def segments(self) -> tuple:
        """(start_m, end_m, iri_m_per_km) of every segment, the remainder last when there is one
        (:data:`SEGMENT_RULE`: the rule ``profile iri`` and ``assess`` share)."""
        if self.remainder_m > 0:
            return (np.r_[self.start_m, self.end_m[-1]], np.r_[self.end_m, self.analysed_to_m],
                    np.r_[self.iri_m_per_km, self.remainder_m_per_km])
        return self.start_m.copy(), self.end_m.copy(), self.iri_m_per_km.copy()

    def definition(self) -> str:
        """One line saying how this IRI was computed (method, moving average, model), for outputs."""
        car = (f"golden quarter car (k1 653, k2 63.3, c 6, mu 0.15 per unit sprung mass) at "
               f"{3.6 * self.speed_m_per_s:g} km/h, state transition over each interval of the piecewise-linear "
               "profile")
        if self.method == "astm":
            how = "rectified slope |zs' - zu'| sampled at the stations (ASTM E1926 reference algorithm)"
            ma = (f"moving average of {self.moving_average_samples} samples ({1e3 * self.moving_average_m:g} mm)"
                  if self.moving_average_samples > 1 else "no moving average (k = nint(250 mm / spacing) = 1)")
        else:
            how = "exact integral of |zs' - zu'| between stations (taxisim's exact method, not ASTM's sampling)"
            ma = (f"exact {1e3 * self.moving_average_m:g} mm moving average of the piecewise-linear profile"
                  if self.moving_average_m else "no moving average (spacing not below 250 mm)")
        return f"IRI method {self.method}: {car}, {how}; {ma}; 11 m initial slope (docs/INDICES.md section 1)"

    def as_dict(self) -> dict:
        """JSON-ready dict: segment arrays as lists, scalars as floats, and the definition."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        for k in ("start_m", "end_m", "iri_m_per_km"):
            out[k] = [float(v) for v in out[k]]
        out["definition"] = self.definition()
        return out


def golden_car_matrix(k1: float = GOLDEN_CAR["k1"], k2: float = GOLDEN_CAR["k2"], c: float = GOLDEN_CAR["c"],
                      mu: float = GOLDEN_CAR["mu"]) -> np.ndarray:
    """System matrix A of the golden quarter car, states [zs, zs', zu, zu'] (or their time derivatives).

    ``zs'' = -k2 (zs - zu) - c (zs' - zu')``, ``mu zu'' = k2 (zs - zu) + c (zs' - zu') - k1 (zu - y)``, so
    ``X' = A X + B y`` with ``B = [0, 0, 0, k1/mu]``; the derivative states W = X' obey the same equation
    with the input rate y' (the profile slope times the speed).

    References
    ----------
    Sayers M.W. (1995), Transportation Research Record 1501 (quarter-car equations); ASTM E1926.
    """
    return np.array([[0.0, 1.0, 0.0, 0.0],
                     [-k2, -c, k2, c],
                     [0.0, 0.0, 0.0, 1.0],
                     [k2 / mu, c / mu, -(k1 + k2) / mu, -c / mu]])


def _moving_average(x, z, base_m):
    """Forward moving average ``(1/b) int_x^{x+b} z`` of the piecewise-linear profile at every station (exact
    integral of the piecewise-linear profile); within b of the end the window shrinks to [x, x_end] and the
    last station keeps its elevation, so that no station is dropped."""
    h = np.diff(x)
    slope = np.diff(z) / h
    P = np.concatenate([[0.0], np.cumsum(h * (z[:-1] + z[1:]) / 2.0)])

    def prim(xq):
        k = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, x.size - 2)
        d = xq - x[k]
        return P[k] + z[k] * d + slope[k] * d * d / 2.0

    width = np.minimum(base_m, x[-1] - x)
    out = z.astype(float).copy()
    inner = width > 0
    out[inner] = (prim(x[inner] + width[inner]) - prim(x[inner])) / width[inner]
    return x, out


def astm_moving_average_samples(dx_m: float, base_m: float = IRI_BASE_M) -> int:
    """Number of samples k of the ASTM E1926 moving average: ``max(1, nint(base / dx))``.

    A ratio within :data:`SPACING_RTOL` of an integer is that integer, and one within it of a half-integer
    rounds up (as Fortran's NINT), so that a spacing read as 0.24999 m gives k = 1 like 0.25 m, and 0.1 m
    gives k = 3 whether it is read as 0.1 or 0.09999 m.

    Parameters
    ----------
    dx_m : float
        Station spacing [m] (the median spacing of an irregular profile).
    base_m : float
        Moving-average base [m] (250 mm).

    References
    ----------
    ASTM E1926-08 (moving average of the samples within the 250 mm base; the input slope is
    (y[i+k] - y[i]) / (k dx)); Sayers M.W. (1995), Transportation Research Record 1501.
    """
    r = base_m / dx_m
    m = math.floor(r)
    frac = r - m
    if frac >= 0.5 - SPACING_RTOL * r:
        m += 1
    return max(1, int(m))


def _astm_slopes(x, z, k):
    """Input slope of every interval of the ASTM algorithm: ``(z[i+k] - z[i]) / (x[i+k] - x[i])``, the slope
    of the k-sample moving average (k = 1: the interval's own slope); over the last k - 1 intervals, where
    the ASTM code stops, the window ends at the last station instead (no station dropped)."""
    n = x.size
    i = np.arange(n - 1)
    j = np.minimum(i + k, n - 1)
    return (z[j] - z[i]) / (x[j] - x[i])


def _insert_stations(x, z, xb):
    """Insert stations xb (linear interpolation) where no station lies within 1e-9 m."""
    xb = np.asarray(xb, dtype=float)
    xb = xb[(xb > x[0]) & (xb < x[-1])]
    if xb.size == 0:
        return x, z
    k = np.clip(np.searchsorted(x, xb), 1, x.size - 1)
    near = np.minimum(np.abs(x[k] - xb), np.abs(x[k - 1] - xb)) < 1e-9 * np.maximum(1.0, np.abs(xb))
    xb = xb[~near]
    xn = np.concatenate([x, xb])
    zn = np.concatenate([z, np.interp(xb, x, z)])
    order = np.argsort(xn, kind="stable")
    return xn[order], zn[order]


def _rectified_integrals(D, T, h, lam, V, substep_m):
    """Exact ``int_0^T |C e^{A t} D| dt`` per interval (C = [1, 0, -1, 0]), D the start deviation from the
    interval's steady state, via the modal form f(t) = Re sum_k g_k e^{lam_k t}.

    The sign of f is sampled on a sub-grid of at most ``substep_m`` per interval; each sign change is located
    by bisection to machine precision and the integral of f between the roots is taken in closed form
    (F(t) = Re sum_k g_k (e^{lam_k t} - 1)/lam_k). Only a pair of roots inside one sub-step can be missed,
    which changes the result by at most max|f''| dt^3 / 6 for that sub-step (dt = substep_m / speed).
    """
    Vinv = np.linalg.inv(V)
    CV = V[0] - V[2]
    n = D.shape[0]
    out = np.zeros(n)
    m_all = np.maximum(1, np.ceil(h / substep_m - 1e-9)).astype(np.int64)
    csum = np.cumsum(m_all)
    # blocks of intervals holding about _CHUNK_ELEMENTS / 8 sub-steps each, to bound memory
    cuts = np.searchsorted(csum, np.arange(1, csum[-1] // (_CHUNK_ELEMENTS // 8) + 1) * (_CHUNK_ELEMENTS // 8))
    edges = np.unique(np.concatenate([[0], np.minimum(cuts + 1, n), [n]]))

    def f(t, G):
        return np.real(np.sum(G * np.exp(np.multiply.outer(t, lam)), axis=-1))

    def F(t, G):
        return np.real(np.sum(G * np.expm1(np.multiply.outer(t, lam)) / lam, axis=-1))

    for start, stop in itertools.pairwise(edges):
        sl = slice(start, stop)
        m = m_all[sl]
        idx = np.repeat(np.arange(stop - start), m)
        j = np.arange(idx.size) - np.repeat(np.cumsum(m) - m, m)
        Ti = T[sl][idx]
        ta = j / m[idx] * Ti
        tb = (j + 1) / m[idx] * Ti
        G = ((D[sl] @ Vinv.T) * CV)[idx]  # modal amplitudes of f on every sub-step
        fa, fb = f(ta, G), f(tb, G)
        Fa, Fb = F(ta, G), F(tb, G)
        contrib = np.abs(Fb - Fa)
        cross = np.flatnonzero(fa * fb < 0)
        if cross.size:
            Gc = G[cross]
            lo, hi, flo = ta[cross], tb[cross], fa[cross]
            for _ in range(60):  # bisection: 2^-60 of a sub-step is below rounding
                mid = 0.5 * (lo + hi)
                fm = f(mid, Gc)
                same = np.sign(fm) == np.sign(flo)
                lo = np.where(same, mid, lo)
                flo = np.where(same, fm, flo)
                hi = np.where(same, hi, mid)
            Fr = F(0.5 * (lo + hi), Gc)
            contrib[cross] = np.abs(Fr - Fa[cross]) + np.abs(Fb[cross] - Fr)
        out[sl] = np.bincount(idx, weights=contrib, minlength=stop - start)
    return out


def _start_deviations(Phi, inv, u, W0, use_filter: bool = True):
    """D[i] = W_i - W_ss,i, the state at the start of every interval minus that interval's steady state.

    The recursion (docs/INDICES.md section 1) is ``W_{i+1} = W_ss,i + Phi_i (W_i - W_ss,i)`` with
    ``W_ss,i = u_i [1, 0, 1, 0]``. With one interval length (uniform spacing) Phi is constant and this is
    the linear filter ``W_{i+1} = Phi W_i + (I - Phi) [1, 0, 1, 0] u_i``: in the modal form of Phi (four
    complex first-order recursions ``q_{i+1} = mu q_i + beta u_i``) it runs as
    :func:`scipy.signal.lfilter`, with no Python loop, and is the same recursion to rounding
    (``tests/test_iri_astm.py`` checks it against the loop to 1e-10). Several interval lengths (irregular
    spacing) step the loop; so does ``use_filter=False``.

    Parameters
    ----------
    Phi : ndarray (nkeys, 4, 4)
        expm(A T) for each distinct interval duration.
    inv : ndarray of int (n,)
        Which Phi each interval uses.
    u : ndarray (n,)
        Input of each interval, speed x slope [m/s].
    W0 : ndarray (4,)
        State at the first station.
    """
    n = u.size
    D = np.empty((n, 4))
    if use_filter and Phi.shape[0] == 1 and n > 0:
        from scipy.signal import lfilter

        P = Phi[0]
        mu, V = np.linalg.eig(P)
        Vinv = np.linalg.inv(V)
        beta = Vinv @ ((np.eye(4) - P) @ np.array([1.0, 0.0, 1.0, 0.0]))
        q0 = Vinv @ W0
        q = np.empty((n, 4), dtype=complex)
        for k in range(4):  # q[i] = state after interval i
            q[:, k] = lfilter([beta[k]], [1.0, -mu[k]], u.astype(complex), zi=[mu[k] * q0[k]])[0]
        W = np.real(q @ V.T)
        D[0] = W0
        D[1:] = W[:-1]
        D[:, 0] -= u
        D[:, 2] -= u
        return D
    W = np.array(W0, dtype=float)
    wss = np.zeros(4)
    for i in range(n):
        wss[0] = wss[2] = u[i]
        d = W - wss
        D[i] = d
        W = wss + Phi[inv[i]] @ d
    return D


def iri(profile_or_x, z=None, segment_m=None, *, method: str = DEFAULT_IRI_METHOD, track: int = 0,
        moving_average=None, base_m: float = IRI_BASE_M, init_m: float = IRI_INIT_M,
        speed_m_per_s: float = IRI_SPEED_M_PER_S, substep_m: float = IRI_SUBSTEP_M) -> IRIResult:
    """International Roughness Index of a piecewise-linear profile, per complete segment and overall.

    Parameters
    ----------
    profile_or_x, z, track
        The profile line, as :func:`profile_xz` takes it (irregular station spacing allowed).
    segment_m : float, optional
        Segment length [m]; None: one segment over the whole analysed length.
    method : {"astm", "exact"}
        ``"astm"`` (default): the ASTM E1926 reference algorithm, the rectified slope sampled at the
        stations; ``"exact"``: its exact integral between stations (see Notes).
    moving_average : bool, optional
        ``astm``: False for none, else (None, True) the ASTM moving average of k samples
        (:func:`astm_moving_average_samples`; k = 1, none, for spacings from 167 mm up).
        ``exact``: apply the exact moving average of base ``base_m``; None (default): when the median
        station spacing is shorter than ``base_m`` by more than :data:`SPACING_RTOL`.
    base_m : float
        Moving-average base [m] (250 mm).
    init_m : float
        Length over which the initial slope is taken [m] (11 m).
    speed_m_per_s : float
        Quarter-car speed [m/s]; IRI is defined at 80 km/h, other values give a research index.
    substep_m : float
        ``exact``: longest sub-step of the zero-crossing search of the rectified slope [m] (see Notes).

    Returns
    -------
    IRIResult
        ``start_m, end_m, iri_m_per_km`` of the complete segments, ``overall_m_per_km``, ``remainder_m``.

    Notes
    -----
    Model: golden quarter car per unit sprung mass, k1 = 653 s^-2, k2 = 63.3 s^-2, c = 6 s^-1,
    mu = 0.15 (:data:`GOLDEN_CAR`), driven at 80 km/h. IRI = (1/L) int |zs' - zu'| / v dx
    = (1/L) int |zs' - zu'| dt, reported in m/km.

    State transition (both methods): the states are the time derivatives W = [zs', zs'', zu', zu''], whose
    input is the profile slope times v, constant on every interval of the piecewise-linear profile. Over an
    interval of length h (duration T = h/v) with input u = v s, the steady state is W_ss = [u, 0, u, 0]
    (the particular solution for the constant input) and ``W(T) = W_ss + expm(A T) (W(0) - W_ss)``, the
    ASTM code's ``ST W + PR u`` written about the steady state; ``expm(A T)`` is computed once per distinct
    interval length (lengths rounded to 1e-12 m) and cached.

    ``astm``: the rectified slope |zs' - zu'| / v is sampled at the end of each interval and weighted by its
    length (for a uniform spacing: the mean of the samples, ASTM E1926); a segment limit between stations
    splits an interval's weight in proportion. The input slope of interval i is that of the k-sample moving
    average, (z[i+k] - z[i]) / (x[i+k] - x[i]); over the last k - 1 intervals, where the ASTM code stops,
    the window ends at the last station, so that the analysed range always ends at the last station.

    ``exact``: inside an interval ``zs' - zu' = C expm(A t) (W(0) - W_ss)`` (C W_ss = 0), a sum of four
    complex exponentials: its sign is sampled every ``substep_m`` at most, roots are bisected to machine
    precision and each signed piece is integrated in closed form. The result is therefore exact for the
    piecewise-linear profile, except for a pair of sign changes inside one sub-step (error at most
    max|f''| dt^3/6 for it, dt = substep_m / v), and is unchanged (to rounding) by inserting stations on
    the straight pieces. Segment limits are inserted as stations for the same reason. Its moving average is
    the forward average ``(1/b) int_x^{x+b} z`` of the piecewise-linear profile, exact, evaluated at the
    stations (the window shrinking to the last station within b of the end), the smoothed profile again
    piecewise linear; the ASTM k-sample average differs from it by the linear interpolation between samples,
    a relative difference of order (pi dx / lambda)^2 / 6 at wavelength lambda.

    Initial state: slope s0 over the first ``init_m`` (linear interpolation; ``exact``: of the smoothed
    profile), body and wheel on the profile, so ``W(0) = [v s0, 0, v s0, 0]`` (ASTM E1926, Sayers 1995).

    Segments (:data:`SEGMENT_RULE`): complete segments of ``segment_m`` from the first station (a profile
    shorter than a whole number of segments by less than :data:`SPACING_RTOL` of a spacing still has it: the
    last segment ends at the last station); the remainder (``remainder_m``, to the last station) is a
    segment of its own, ``remainder_m_per_km`` its IRI over its own length (:meth:`IRIResult.segments`).

    References
    ----------
    ASTM E1926-08 (golden car, 80 km/h, 250 mm moving average, 11 m initialisation, reference program);
    Sayers M.W. (1995), Transportation Research Record 1501, 1-12; Sayers M.W., Karamihas S.M. (1998),
    "The Little Book of Profiling", UMTRI (chapter on IRI). SPEC.md sections 13 and 16; docs/INDICES.md.
    """
    if method not in IRI_METHODS:
        raise IndexInputError(f"method: expected one of {', '.join(IRI_METHODS)}, got {method!r}")
    x, zz = profile_xz(profile_or_x, z, track)
    base_m = _positive("base_m", base_m)
    init_m = _positive("init_m", init_m)
    v = _positive("speed_m_per_s", speed_m_per_s)
    substep_m = _positive("substep_m", substep_m)
    dx = float(np.median(np.diff(x)))
    length = float(x[-1] - x[0])
    if length < init_m:
        raise IndexLengthError(f"profile: {length:g} m long; the IRI initialisation needs {init_m:g} m")
    k_ma = 0
    if method == "astm":
        k_ma = 1 if moving_average is False else astm_moving_average_samples(dx, base_m)
        ma_m = k_ma * dx if k_ma > 1 else 0.0
        s0 = (np.interp(x[0] + init_m, x, zz) - zz[0]) / init_m
        slopes = _astm_slopes(x, zz, k_ma)
    else:
        smooth = (dx < base_m * (1 - SPACING_RTOL)) if moving_average is None else bool(moving_average)
        ma_m = base_m if smooth else 0.0
        if smooth:
            x, zz = _moving_average(x, zz, base_m)
        s0 = (np.interp(x[0] + init_m, x, zz) - zz[0]) / init_m
    x0 = float(x[0])
    if segment_m is None:
        seg, nseg, bounds = length, 1, np.array([x0, float(x[-1])])
    else:
        seg = _positive("segment_m", segment_m)
        bounds, nseg = segment_bounds(x0, float(x[-1]), seg, dx)
        if nseg == 0:
            raise IndexLengthError(f"segment_m={seg:g} m is longer than the analysed profile ({length:g} m)")
        bounds = bounds[:nseg + 1]  # the complete segments; the remainder is what follows, to the last station
    if method == "exact":
        x, zz = _insert_stations(x, zz, bounds)
        slopes = np.diff(zz) / np.diff(x)

    A = golden_car_matrix()
    h = np.diff(x)
    u = v * slopes
    T = h / v
    keys, inv = np.unique(np.round(h, 12), return_inverse=True)
    Phi = scipy.linalg.expm(A[None, :, :] * (keys / v)[:, None, None])
    D = _start_deviations(Phi, inv, u, np.array([v * s0, 0.0, v * s0, 0.0]))
    if method == "astm":
        # zs' - zu' at the end of each interval (C W_ss = 0), times the interval's duration
        W_end = np.einsum("nij,nj->ni", Phi[inv], D)
        per_interval = np.abs(W_end[:, 0] - W_end[:, 2]) * T
        cum = np.concatenate([[0.0], np.cumsum(per_interval)])
        sums = np.diff(np.interp(bounds, x, cum))  # exact for the piecewise-constant density of the samples
        rest = float(cum[-1] - np.interp(bounds[-1], x, cum))
    else:
        lam, V = np.linalg.eig(A)
        per_interval = _rectified_integrals(D, T, h, lam, V, substep_m)
        mid = 0.5 * (x[:-1] + x[1:])
        k = np.searchsorted(bounds, mid) - 1  # segment of each interval; nseg = remainder
        both = np.bincount(np.clip(k, 0, nseg), weights=per_interval, minlength=nseg + 1)
        sums, rest = both[:nseg], float(both[nseg])
    total = float(per_interval.sum())
    remainder = float(max(0.0, x[-1] - bounds[-1]))
    return IRIResult(start_m=bounds[:-1].copy(), end_m=bounds[1:].copy(),
                     iri_m_per_km=1000.0 * sums / np.diff(bounds),
                     overall_m_per_km=1000.0 * total / length,
                     remainder_m=remainder,
                     analysed_from_m=x0, analysed_to_m=float(x[-1]),
                     moving_average_m=ma_m, speed_m_per_s=v, initial_slope=float(s0), method=method,
                     moving_average_samples=k_ma,
                     remainder_m_per_km=1000.0 * rest / remainder if remainder > 0 else float("nan"))


# ---------------------------------------------------------------------------------------------------------
# straightedge

@dataclass(frozen=True)
class Exceedance:
    """A run of straightedge placements whose deviation exceeds the limit.

    start_m : start of the first placement [m]; end_m : end of the last placement [m];
    max_deviation_m : largest deviation in the run [m]; location_m : where it occurs [m].
    """

    start_m: float
    end_m: float
    max_deviation_m: float
    location_m: float

    def as_dict(self) -> dict:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class StraightedgeResult:
    """Deviation under a straightedge placed at every station.

    Attributes
    ----------
    start_m : ndarray, shape (nplace,)
        Station of the straightedge's first end [m]; it spans [start_m, start_m + length_m].
    deviation_m : ndarray, shape (nplace,)
        Deviation of the profile below the straightedge [m] (>= 0 except for ``midpoint``, signed:
        positive when the profile is below the chord).
    location_m : ndarray, shape (nplace,)
        Station of that deviation [m].
    length_m : float
        Straightedge length [m].
    limit_m : float or None
        Deviation limit [m].
    mode : str
        One of :data:`STRAIGHTEDGE_MODES`.
    exceedances : tuple of Exceedance
        Runs of placements with |deviation| > limit (empty without a limit).
    """

    start_m: np.ndarray
    deviation_m: np.ndarray
    location_m: np.ndarray
    length_m: float
    limit_m: float | None
    mode: str
    exceedances: tuple = field(default_factory=tuple)

    @property
    def max_deviation_m(self) -> float:
        """Largest |deviation| [m]."""
        return float(np.max(np.abs(self.deviation_m)))

    def as_dict(self) -> dict:
        """JSON-ready summary: mode, length, limit, largest deviation and where, exceedances."""
        k = int(np.argmax(np.abs(self.deviation_m)))
        return {"mode": self.mode, "length_m": self.length_m, "limit_m": self.limit_m,
                "n_placements": int(self.start_m.size), "max_deviation_m": float(self.deviation_m[k]),
                "max_at_m": float(self.location_m[k]),
                "exceedances": [e.as_dict() for e in self.exceedances]}


def _windows(x, length_m, count_start, count_stop):
    """Index matrix (nwin, K) of the stations strictly inside [x_i, x_i + Ls] for windows i in a chunk."""
    ends = x[count_start:count_stop] + length_m
    e = np.searchsorted(x, ends - 1e-9 * np.maximum(1.0, np.abs(ends)), side="left")
    i = np.arange(count_start, count_stop)
    kmax = int(max(1, np.max(e - i - 1)))
    J = i[:, None] + 1 + np.arange(kmax)[None, :]
    mask = J < e[:, None]
    return np.minimum(J, x.size - 1), mask, ends


def _chunks(nwin, width):
    step = max(1, _CHUNK_ELEMENTS // max(1, width))
    for a in range(0, nwin, step):
        yield a, min(nwin, a + step)


def _bridge(Xp, Zp, valid, m):
    """Upper-hull edge over x = m of each window's points: indices (l, r) of the two supports.

    Coordinate ascent on the line height at m: r = steepest point from l among points right of m,
    l = least steep point to r among points left of m; a fixed point is a supporting line of all points
    touching one point on each side of m, i.e. the straightedge resting under gravity.
    """
    left = valid & (Xp <= m[:, None])
    right = valid & (Xp > m[:, None])
    rows = np.arange(Xp.shape[0])
    l = np.argmax(np.where(left, Zp, -np.inf), axis=1)
    r = np.zeros_like(l)
    for _ in range(Xp.shape[1] + 2):
        with np.errstate(divide="ignore", invalid="ignore"):
            sr = np.where(right, (Zp - Zp[rows, l][:, None]) / (Xp - Xp[rows, l][:, None]), -np.inf)
            r_new = np.argmax(sr, axis=1)
            sl = np.where(left, (Zp[rows, r_new][:, None] - Zp) / (Xp[rows, r_new][:, None] - Xp), np.inf)
            l_new = np.argmin(sl, axis=1)
        if np.array_equal(l_new, l) and np.array_equal(r_new, r):
            break
        l, r = l_new, r_new
    return l, r


def _straightedge_vectorised(x, zz, Ls, nwin, width, mode, dev, loc):
    """:func:`straightedge`'s windows as numpy matrices, chunk by chunk (:func:`_windows`): the midpoint
    mode, and the form the compiled loop (:func:`_straightedge_compiled`) reproduces to the last bit for
    the other modes (tests/test_indices.py; bench/bench_assess.py's baseline). Writes dev, loc."""
    for a, b in _chunks(nwin, width):
        J, mask, ends = _windows(x, Ls, a, b)
        xs, zs = x[a:b], zz[a:b]
        ze = np.interp(ends, x, zz)
        if mode == "midpoint":
            xm = xs + Ls / 2.0
            dev[a:b] = 0.5 * (zs + ze) - np.interp(xm, x, zz)
            loc[a:b] = xm
            continue
        Xp = np.concatenate([xs[:, None], x[J], ends[:, None]], axis=1)
        Zp = np.concatenate([zs[:, None], zz[J], ze[:, None]], axis=1)
        valid = np.concatenate([np.ones((b - a, 1), bool), mask, np.ones((b - a, 1), bool)], axis=1)
        if mode == "rolling":
            line = zs[:, None] + (ze - zs)[:, None] * (Xp - xs[:, None]) / Ls
            use = valid
        else:
            rows = np.arange(b - a)
            l, r = _bridge(Xp, Zp, valid, xs + Ls / 2.0)
            xl, zl, xr, zr = Xp[rows, l], Zp[rows, l], Xp[rows, r], Zp[rows, r]
            line = zl[:, None] + (zr - zl)[:, None] * (Xp - xl[:, None]) / (xr - xl)[:, None]
            use = valid if mode == "physical" else valid & (Xp >= xl[:, None]) & (Xp <= xr[:, None])
        gap = np.where(use, line - Zp, -np.inf)
        k = np.argmax(gap, axis=1)
        g = gap[np.arange(b - a), k]
        dev[a:b] = np.maximum(g, 0.0)
        loc[a:b] = np.where(g > 0, Xp[np.arange(b - a), k], xs)


def _straightedge_compiled(x, z, Ls, nwin, width, mode, dev, loc):
    """The rolling and physical straightedges of :func:`straightedge` window by window, compiled
    (:func:`profiles._straightedge_kernel.straightedge_kernel`): the same points, expressions and ties as
    the vectorised form over :func:`_windows` chunks (:func:`_straightedge_vectorised`), so the same
    results to the last bit. The support search (coordinate ascent,
    :func:`_bridge`) gets the vectorised form's cap of iterations, its chunk's matrix width + 2."""
    from ._straightedge_kernel import straightedge_kernel

    ends = x[:nwin] + Ls
    e = np.searchsorted(x, ends - 1e-9 * np.maximum(1.0, np.abs(ends)), side="left")
    cap = np.empty(nwin, dtype=np.int64)
    for a, b in _chunks(nwin, width):
        cap[a:b] = int(max(1, np.max(e[a:b] - np.arange(a, b) - 1))) + 4
    straightedge_kernel(x, z, float(Ls), ends, np.interp(ends, x, z), e.astype(np.int64), cap,
                        {"rolling": 0, "physical": 1, "physical_between_supports": 2}[mode], dev, loc)


def straightedge(profile_or_x, z=None, length_m=None, limit_m=None, *, preset=None, mode: str = "rolling",
                 track: int = 0) -> StraightedgeResult:
    """Deviation of the profile from a straightedge of length Ls rolled along it, and the exceedances.

    Parameters
    ----------
    profile_or_x, z, track
        The profile line, as :func:`profile_xz` takes it (irregular station spacing allowed).
    length_m : float, optional
        Straightedge length Ls [m] (at least two median station spacings, at most the profile length;
        a 120 m straightedge is fine). Default: from ``preset``.
    limit_m : float, optional
        Deviation limit [m] for the exceedance list. Default: from ``preset``, else none.
    preset : {"icao", "faa"}, optional
        :data:`STRAIGHTEDGE_PRESETS`: ICAO Annex 14 Attachment A (3 m, 3 mm, new surfaces) or the FAA
        construction tolerance (12 ft = 3.6576 m, 1/4 in = 6.35 mm); explicit arguments override it.
    mode : {"rolling", "physical", "physical_between_supports", "midpoint"}
        Straightedge definition (ProFAA, Hayhoe 2012), see Notes.

    Returns
    -------
    StraightedgeResult
        Deviation and its location for the placement at every station x_i with x_i + Ls within the
        profile, and the runs of placements exceeding the limit (start, end, max deviation, location).

    Notes
    -----
    Placements start at every station x_i; the far end x_i + Ls is interpolated on the profile. The
    profile being piecewise linear and the straightedge straight, the extreme deviations are at stations
    or at the ends, so evaluating those is exact.

    ``rolling`` (ProFAA "rolling straightedge"): both ends on the profile, chord from (x_i, z(x_i)) to
    (x_i + Ls, z(x_i + Ls)); the straightedge may cut the profile; deviation = largest (chord - z) along
    the full length (>= 0, profile below the chord).
    ``midpoint`` (ProFAA "two-wheel profilograph"): the same chord, deviation at its centre,
    chord(x_i + Ls/2) - z(x_i + Ls/2), signed.
    ``physical`` (ProFAA "physical straightedge, type 1", the FAA standard there): the straightedge rests
    under gravity on the two highest support points, i.e. on the edge of the upper convex hull of the
    profile over [x_i, x_i + Ls] that spans the centre x_i + Ls/2; deviation = largest (line - z) along
    the full length, cantilevered ends included. If the centre falls on a hull vertex the straightedge
    is taken resting on that vertex and the next support to the right.
    ``physical_between_supports`` (ProFAA "type 2"): the same line, deviation only between the supports.

    References
    ----------
    Hayhoe G.F. (2012), "ProFAA Update", FAA Airport Pavement Working Group (slides: physical
    straightedge types 1 and 2, rolling straightedge, two-wheel profilograph). ICAO Annex 14 Vol. I
    Attachment A; FAA AC 150/5370-10 (construction smoothness, 1/4 in in 12 ft). SPEC.md section 13.
    """
    x, zz = profile_xz(profile_or_x, z, track)
    if preset is not None:
        if preset not in STRAIGHTEDGE_PRESETS:
            raise IndexInputError(f"preset: expected one of {', '.join(STRAIGHTEDGE_PRESETS)}, got {preset!r}")
        p = STRAIGHTEDGE_PRESETS[preset]
        length_m = p.length_m if length_m is None else length_m
        limit_m = p.limit_m if limit_m is None else limit_m
    if length_m is None:
        raise IndexInputError("length_m: a straightedge length [m] (or a preset) is needed")
    Ls = _positive("length_m", length_m)
    lim = None if limit_m is None else _positive("limit_m", limit_m)
    if mode not in STRAIGHTEDGE_MODES:
        raise IndexInputError(f"mode: expected one of {', '.join(STRAIGHTEDGE_MODES)}, got {mode!r}")
    dx = float(np.median(np.diff(x)))
    if Ls < 2 * dx * (1 - 1e-9):
        raise IndexLengthError(f"length_m={Ls:g} m: a straightedge needs at least two station spacings "
                               f"(2 x {dx:g} m)")
    total = float(x[-1] - x[0])
    if Ls > total * (1 + 1e-12):
        raise IndexLengthError(f"length_m={Ls:g} m is longer than the profile ({total:g} m)")
    nwin = int(np.searchsorted(x, x[-1] - Ls + 1e-9 * max(1.0, abs(x[-1])), side="right"))
    dev = np.empty(nwin)
    loc = np.empty(nwin)
    width = int(np.max(np.searchsorted(x, x[:nwin] + Ls) - np.arange(nwin))) + 2
    (_straightedge_vectorised if mode == "midpoint" else _straightedge_compiled)(x, zz, Ls, nwin, width, mode,
                                                                                   dev, loc)
    exc = ()
    if lim is not None:
        runs = _runs(np.abs(dev) > lim)
        exc = tuple(Exceedance(start_m=float(x[i]), end_m=float(x[j] + Ls),
                               max_deviation_m=float(dev[i + np.argmax(np.abs(dev[i:j + 1]))]),
                               location_m=float(loc[i + np.argmax(np.abs(dev[i:j + 1]))]))
                    for i, j in runs)
    return StraightedgeResult(start_m=x[:nwin].copy(), deviation_m=dev, location_m=loc, length_m=Ls,
                              limit_m=lim, mode=mode, exceedances=exc)


# ---------------------------------------------------------------------------------------------------------
# Boeing bump

@dataclass(frozen=True)
class BumpCriteria:
    """A bump criteria curve: acceptable bump height H [m] against bump length L [m].

    Parameters
    ----------
    length_m, height_m : array_like, shape (npoints,)
        Table of L [m] (strictly increasing, > 0) and H [m] (> 0), at least two points.
    interpolation : {"linear", "loglog"}
        Interpolation between the points: linear in (L, H) or linear in (log L, log H). Outside
        [length_m[0], length_m[-1]] the curve is undefined (NaN: no extrapolation).
    source : str
        Where the numbers come from (file, document).

    Notes
    -----
    The shipped acceptable limit (:func:`boeing_bump_criteria`) is a reconstruction from ProFAA 3.1.0
    results (SPEC.md section 16), not Boeing's D6-81746 or the FAA's table; the excessive / unacceptable
    boundary was found in no source and is not shipped (docs/INDICES.md).
    """

    length_m: np.ndarray
    height_m: np.ndarray
    interpolation: str = "linear"
    source: str = ""

    def __post_init__(self):
        L = np.array(self.length_m, dtype=float)
        H = np.array(self.height_m, dtype=float)
        where = f"bump criteria{' ' + self.source if self.source else ''}"
        if L.ndim != 1 or L.size < 2 or H.shape != L.shape:
            raise BumpCriteriaError(f"{where}: need two 1-D columns L [m], H [m] of the same length >= 2, "
                                    f"got shapes {L.shape} and {H.shape}")
        if not (np.all(np.isfinite(L)) and np.all(np.isfinite(H))):
            raise BumpCriteriaError(f"{where}: L and H must be finite")
        if np.any(L <= 0) or np.any(np.diff(L) <= 0):
            raise BumpCriteriaError(f"{where}: bump lengths L must be > 0 m and strictly increasing")
        if np.any(H <= 0):
            raise BumpCriteriaError(f"{where}: acceptable heights H must be > 0 m")
        if self.interpolation not in ("linear", "loglog"):
            raise BumpCriteriaError(f"{where}: interpolation must be 'linear' or 'loglog', "
                                    f"got {self.interpolation!r}")
        L.setflags(write=False)
        H.setflags(write=False)
        object.__setattr__(self, "length_m", L)
        object.__setattr__(self, "height_m", H)

    def acceptable_height_m(self, bump_length_m) -> np.ndarray:
        """H_acceptable(L) [m]; NaN outside the table's range of L."""
        L = np.asarray(bump_length_m, dtype=float)
        inside = (L >= self.length_m[0]) & (L <= self.length_m[-1])
        Lc = np.clip(np.where(np.isfinite(L), L, self.length_m[0]), self.length_m[0], self.length_m[-1])
        if self.interpolation == "linear":
            H = np.interp(Lc, self.length_m, self.height_m)
        else:
            H = np.exp(np.interp(np.log(Lc), np.log(self.length_m), np.log(self.height_m)))
        return np.where(inside, H, np.nan)

    def as_dict(self) -> dict:
        return {"length_m": self.length_m.tolist(), "height_m": self.height_m.tolist(),
                "interpolation": self.interpolation, "source": self.source}


def boeing_bump_criteria() -> BumpCriteria:
    """The shipped Boeing bump acceptable-limit curve (BBI = 1), linear in L, with its source stated.

    Read from :data:`BOEING_CURVE_PATH`; ``source`` is :data:`BOEING_CURVE_SOURCE`. The curve is the
    reconstruction of SPEC.md section 16 from ProFAA 3.1.0 results, not Boeing's (D6-81746) or the FAA's
    table; outside its 0.5-54 m of bump length it gives no BBI. No excessive / unacceptable boundary.

    References
    ----------
    SPEC.md section 16 (the numbers and their provenance); FAA AC 150/5380-9 (the Boeing bump method).
    """
    c = read_bump_criteria(BOEING_CURVE_PATH, interpolation="linear")
    return BumpCriteria(c.length_m, c.height_m, interpolation="linear", source=BOEING_CURVE_SOURCE)


def resolve_bump_criteria(criteria, interpolation: str = "linear"):
    """A :class:`BumpCriteria` from ``"boeing"`` (the shipped curve), a BumpCriteria, a (2, n) table
    L [m], H [m], or None (no BBI)."""
    if criteria is None or isinstance(criteria, BumpCriteria):
        return criteria
    if isinstance(criteria, str):
        if criteria == "boeing":
            return boeing_bump_criteria()
        raise BumpCriteriaError(f"criteria: expected 'boeing', a BumpCriteria or a (2, n) table L [m], H [m], "
                                f"got {criteria!r}")
    c = np.asarray(criteria, dtype=float)
    if c.ndim != 2 or 2 not in c.shape:
        raise BumpCriteriaError(f"criteria: expected a BumpCriteria or a (2, n) table L [m], H [m], "
                                f"got shape {c.shape}")
    c = c if c.shape[0] == 2 else c.T
    return BumpCriteria(c[0], c[1], interpolation=interpolation, source="array")


def read_bump_criteria(path, interpolation: str = "linear") -> BumpCriteria:
    """Read a two-column bump criteria table: bump length L [m], acceptable height H [m].

    Parameters
    ----------
    path : str or Path
        Text file read by :func:`profiles.tables.read_two_columns` (UTF-8, else Latin-1; a binary file
        is refused naming it): one ``L H`` pair a line, separated by comma, semicolon, tab or spaces;
        blank lines and lines starting with ``#``, ``%`` or ``//`` are skipped; a first line with a
        non-numeric field is a header.
    interpolation : {"linear", "loglog"}
        See :class:`BumpCriteria`.

    Returns
    -------
    BumpCriteria

    Raises
    ------
    BumpCriteriaError
        Naming the file, the line, the field and what was expected.
    """
    path = Path(path)
    table = read_two_columns(path, ("L [m]", "H [m]"), what="a text table of bump criteria, two columns L [m], "
                             "H [m]", error=BumpCriteriaError)
    arr = table.values
    for row, vals in enumerate(arr):
        for k in (0, 1):
            if vals[k] <= 0:
                raise BumpCriteriaError(f"{table.where(row, k)}: expected a value > 0, got {vals[k]:g}")
        if row and vals[0] <= arr[row - 1, 0]:
            raise BumpCriteriaError(f"{table.where(row, 0)}: expected a length greater than {arr[row - 1, 0]:g} "
                                    f"on line {table.lines[row - 1]} (L strictly increasing), got {vals[0]:g}")
    return BumpCriteria(arr[:, 0], arr[:, 1], interpolation=interpolation, source=str(path))


@dataclass(frozen=True)
class BumpResult:
    """Boeing bump height and length for every (start station, straightedge length).

    Attributes
    ----------
    start_m : ndarray, shape (nstart,)
        Station of the straightedge's first end [m].
    straightedge_m : ndarray, shape (nlen,)
        Straightedge lengths [m].
    deviation_m : ndarray, shape (nstart, nlen)
        Profile minus chord at the point of largest |deviation| [m] (positive: bump above the chord,
        negative: dip); NaN where the straightedge runs past the profile end. Bump height H = |deviation|.
    location_m : ndarray, shape (nstart, nlen)
        Station of that point [m] (NaN when the chord spans no interior station).
    bump_length_m : ndarray, shape (nstart, nlen)
        Bump length L: distance from that point to the nearer end of the straightedge [m].
    bbi : ndarray, shape (nstart, nlen) or None
        H / H_acceptable(L) [-] when criteria were given (NaN where L is outside the criteria table).
    criteria : BumpCriteria or None
    """

    start_m: np.ndarray
    straightedge_m: np.ndarray
    deviation_m: np.ndarray
    location_m: np.ndarray
    bump_length_m: np.ndarray
    bbi: np.ndarray | None = None
    criteria: BumpCriteria | None = None

    @property
    def height_m(self) -> np.ndarray:
        """Bump height H = |deviation| [m]."""
        return np.abs(self.deviation_m)

    @property
    def bbi_max(self) -> np.ndarray | None:
        """Largest BBI over the straightedge lengths at each start station (NaN if none defined)."""
        if self.bbi is None:
            return None
        b = np.where(np.isnan(self.bbi), -np.inf, self.bbi)
        out = np.max(b, axis=1)
        return np.where(np.isfinite(out), out, np.nan)

    def worst(self) -> dict:
        """The (start, length) with the largest BBI (largest H without criteria), as a dict."""
        key = self.bbi if self.bbi is not None else self.height_m
        k = np.where(np.isnan(key), -np.inf, key)
        if not np.any(np.isfinite(k)):
            return {}
        i, j = np.unravel_index(int(np.argmax(k)), k.shape)
        out = {"start_m": float(self.start_m[i]), "straightedge_m": float(self.straightedge_m[j]),
               "height_m": float(self.height_m[i, j]), "deviation_m": float(self.deviation_m[i, j]),
               "bump_length_m": float(self.bump_length_m[i, j]), "location_m": float(self.location_m[i, j])}
        if self.bbi is not None:
            out["bbi"] = float(self.bbi[i, j])
        return out

    def as_dict(self) -> dict:
        """JSON-ready summary: lengths used, the worst bump, stations with BBI > 1, the criteria."""
        out = {"straightedge_m": self.straightedge_m.tolist(), "n_start": int(self.start_m.size),
               "worst": self.worst()}
        if self.bbi is not None:
            bm = self.bbi_max
            out["n_start_bbi_over_1"] = int(np.sum(bm > 1.0))
            out["criteria"] = self.criteria.as_dict()
        return out


#: stations per block of the bump kernel's pruning, and its square per superblock (profiles._bump_kernel)
_BUMP_BLOCK = 16


def _bump_blocks(x, z, B):
    """Per whole block of B stations, for the pruning of :func:`profiles._bump_kernel.bump_kernel`: the
    largest and smallest residual of the elevations from the block's own end-to-end line (>= 0 and <= 0)
    and the stations where they are."""
    nb = z.size // B
    xb, zb = x[:nb * B].reshape(nb, B), z[:nb * B].reshape(nb, B)
    r = zb - (zb[:, :1] + (zb[:, -1:] - zb[:, :1]) * (xb - xb[:, :1]) / (xb[:, -1:] - xb[:, :1]))
    base = B * np.arange(nb)
    return (r.max(axis=1), r.min(axis=1), (base + np.argmax(r, axis=1)).astype(np.int64),
            (base + np.argmin(r, axis=1)).astype(np.int64))


def bump_analysis(profile_or_x, z=None, criteria="boeing", *, lengths_m=None,
                  max_length_m: float = BUMP_MAX_LENGTH_M, lengths_per_decade: int = BUMP_LENGTHS_PER_DECADE,
                  interpolation: str = "linear", track: int = 0) -> BumpResult:
    """Boeing bump analysis: bump height H and length L under straightedges of many lengths, and BBI.

    Parameters
    ----------
    profile_or_x, z, track
        The profile line, as :func:`profile_xz` takes it (irregular station spacing allowed).
    criteria : "boeing", BumpCriteria, array_like (2, npoints) or None
        Acceptable-height curve (L [m], H [m]); default ``"boeing"``, the shipped reconstruction of the
        Boeing acceptable limit (:func:`boeing_bump_criteria`, SPEC.md section 16); None: no BBI.
    lengths_m : array_like, optional
        Straightedge lengths [m]; default: ``lengths_per_decade`` geometric steps from two median station
        spacings to ``min(max_length_m, profile length)``, both ends included.
    max_length_m : float
        Longest default straightedge [m] (120 m).
    lengths_per_decade : int
        Density of the default geometric set (20: ratio 1.12 between lengths).
    interpolation : {"linear", "loglog"}
        Interpolation of an array ``criteria``.

    Returns
    -------
    BumpResult

    Notes
    -----
    For every start station x_i and length Ls the straightedge is the chord between the profile points at
    x_i and x_i + Ls (the far end interpolated); H = largest |z - chord| over the stations strictly inside,
    L = distance from that station to the nearer end, BBI = H / H_acceptable(L). Exact for the
    piecewise-linear profile for each length used. The Boeing method uses every length from two survey
    increments to 120 m; the geometric set samples them, so the worst bump may be under-estimated where
    the critical length falls between two lengths of the set (pass ``lengths_m`` to refine).

    References
    ----------
    FAA AC 150/5380-9 (2009) (Boeing bump method); DeBord K.J., Boeing document D6-81746, "Runway
    Roughness Measurement, Quantification, and Application - The Boeing Method"; description of H, L and
    the 2 increments - 120 m range in Freeman M. (2012), "A Quick Lesson on the Boeing Bump Method",
    APR Consultants. SPEC.md section 13.
    """
    x, zz = profile_xz(profile_or_x, z, track)
    total = float(x[-1] - x[0])
    dx = float(np.median(np.diff(x)))
    criteria = resolve_bump_criteria(criteria, interpolation)
    if lengths_m is None:
        lmax = min(_positive("max_length_m", max_length_m), total)
        lmin = 2 * dx
        if lmax < lmin * (1 - 1e-12):
            raise IndexLengthError(f"profile: {total:g} m long; the bump analysis needs at least two station "
                                   f"spacings ({lmin:g} m)")
        npd = int(lengths_per_decade)
        if npd < 1:
            raise IndexInputError(f"lengths_per_decade: expected a positive integer, got {lengths_per_decade!r}")
        n = max(1, math.ceil(math.log10(lmax / lmin) * npd - 1e-9) + 1) if lmax > lmin else 1
        lengths = np.geomspace(lmin, lmax, n) if n > 1 else np.array([lmin])
    else:
        lengths = np.atleast_1d(np.asarray(lengths_m, dtype=float))
        if lengths.ndim != 1 or lengths.size == 0 or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            raise IndexInputError("lengths_m: expected positive straightedge lengths [m]")
        if np.max(lengths) > total * (1 + 1e-12):
            raise IndexLengthError(f"lengths_m: a {np.max(lengths):g} m straightedge is longer than the profile "
                                   f"({total:g} m)")
    nst, nl = x.size, lengths.size
    dev = np.full((nst, nl), np.nan)
    loc = np.full((nst, nl), np.nan)
    blen = np.full((nst, nl), np.nan)
    from ._bump_kernel import bump_kernel as kernel

    blocks = (_bump_blocks(x, zz, _BUMP_BLOCK), _bump_blocks(x, zz, _BUMP_BLOCK ** 2))
    for j, Ls in enumerate(lengths):
        nwin = int(np.searchsorted(x, x[-1] - Ls + 1e-9 * max(1.0, abs(x[-1])), side="right"))
        if nwin == 0:
            continue
        ends = x[:nwin] + Ls
        # stations strictly inside [x_i, x_i + Ls]: i + 1 .. e_i - 1 (as _windows)
        e = np.searchsorted(x, ends - 1e-9 * np.maximum(1.0, np.abs(ends)), side="left")
        kernel(x, zz, float(Ls), ends, np.interp(ends, x, zz), e, dev[:, j], loc[:, j], blen[:, j], *blocks,
               _BUMP_BLOCK)
    bbi = None
    if criteria is not None:
        with np.errstate(invalid="ignore", divide="ignore"):
            bbi = np.abs(dev) / criteria.acceptable_height_m(blen)
        bbi = np.where(np.isfinite(dev) & (dev == 0), 0.0, bbi)
    return BumpResult(start_m=x.copy(), straightedge_m=lengths, deviation_m=dev, location_m=loc,
                      bump_length_m=blen, bbi=bbi, criteria=criteria)
