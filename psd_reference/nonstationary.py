"""Non-stationary taxiing (takeoff, landing): evolutionary PSDs by the instantaneous frequency response.

At every runway position s the aircraft is "frozen" at its current speed v(s): the response PSD is the
stationary one of SPEC section 8 with the wheel-input matrix of section 6 at v = v(s),

``S_y(f; s) = T(f) S_q(f; v(s)) T(f)^H``,  ``sigma^2(s) = integral of S_y(f; s) over the band``,

with ``v(s) = sqrt(v0^2 + 2 a s)`` (SPEC section 9). The frequency response ``H(f)`` and the output rows
``T(f)`` do not depend on speed, so they are computed once; only the input matrix changes along the runway.
Written out for real symmetric track spectra ``G_jk(n) = Gd(n) rho(n, |y_j - y_k|)`` and longitudinal wheel
lags ``x_j - x_k``, the quadratic form is

``S_y(f; s) = w(n)/v * sum_{j<=k} c_jk G_jk(n) Re(T_j conj(T_k) exp(i 2 pi n (x_j - x_k)))``,
``n = f/v``, ``c_jj = 1``, ``c_jk = 2``,

so per position only Gd, rho and one cosine/sine per distinct wheel lag are evaluated on the (s, f) grid,
and combined with speed-independent weights ``T_j conj(T_k)`` (grouped by (separation, lag): for the
B737-800 three terms instead of nine). This equals the PEM sum ``sum_j |T p_j|^2`` (SPEC section 8), which
is the reference it is tested against.

The approximation is quasi-stationary: it holds while the speed changes little within the memory of the
aircraft, measured here by ``epsilon(s) = |a| tau / v(s)`` with tau the longest decay time of the
oscillatory modes (0.58 s for the B737-800: the pitch/heave mode pair at 0.59 Hz). Positions where epsilon
exceeds ``eps_max`` (default 0.2) are left out of the default grid: a landing map stops at 990 m
(v = 7.2 m/s; epsilon passes 0.2 below 5.3 m/s, about 14 m before rest); a takeoff from rest starts at the
first grid point (10 m, epsilon = 0.13).

References
----------
SPEC.md sections 3, 6, 8, 9; Hou et al. (2023), Appl. Sci. 13, 7386 (instantaneous frequency response in
spatial frequency); M. B. Priestley (1965), "Evolutionary spectra and non-stationary processes", J. R. Stat.
Soc. B 27(2), 204-237; J. S. Bendat and A. G. Piersol (2010), Random Data, 4th ed., section 8.2 (equivalent
degrees of freedom of a variance estimate, ``nu = 2 B_e T``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from profiles.coherence import check_coherence_kind, coherence, input_weight
from profiles.errors import InputError

from .aircraft import ROLL_FIELDS, Aircraft, lift_force, static_loads
from .batch import trapezoid_weights
from .linear_model import (
    MAIN_RESPONSES,
    RESPONSES,
    GearParams,
    frf_condensed,
    output_rows,
    response_key,
    system_matrices,
)
from .pem import DEFAULT_BAND_HZ, DEFAULT_DF_HZ, frequency_grid

#: default limit of the quasi-stationarity index |a| tau / v (see module docstring)
DEFAULT_EPS_MAX = 0.2
DEFAULT_DS_M = 10.0
#: the largest (s, f) grid evaluated: about 24 working arrays of 8-byte floats (a few GB)
MAX_GRID_POINTS = 2e7


# --------------------------------------------------------------------------- scenarios (SPEC section 9)
def uniform_motion(v0_mps: float, accel_mps2: float, t) -> tuple:
    """Position s [m], speed v [m/s] and acceleration [m/s^2] at times t [s] of a uniformly accelerated roll
    from ``v0_mps`` (SPEC section 9): ``s = v0 t + a t^2 / 2``, ``v = v0 + a t``; a braking roll is held at
    its stop point once at rest (v = 0, a = 0). The one roll kinematics of the frozen-speed maps
    (:class:`RunwayRun`) and of the time-domain scenarios (:class:`mbs.scenarios.Scenario`).
    """
    t = np.asarray(t, dtype=float)
    a = np.full_like(t, accel_mps2)
    v = np.maximum(v0_mps + accel_mps2 * t, 0.0)
    if accel_mps2 < 0:
        t_rest = v0_mps / -accel_mps2
        a = np.where(t >= t_rest, 0.0, a)
        t = np.minimum(t, t_rest)
    return v0_mps * t + 0.5 * accel_mps2 * t * t, v, a


@dataclass(frozen=True)
class RunwayRun:
    """A uniformly accelerated ground run ``v(s) = sqrt(v0^2 + 2 a s)`` (SPEC section 9).

    Attributes
    ----------
    name : str
    v0_mps : float
        Speed at s = 0 [m/s].
    accel_mps2 : float
        Constant longitudinal acceleration a [m/s^2] (negative: braking; 0: constant speed).
    length_m : float
        Distance covered [m]; for braking at most the stop distance ``v0^2 / (2 |a|)``.
    mass_case : str
        Aircraft mass case ("taxi", "takeoff", "landing").
    lift_coefficient : float
        CL of the lift model ``F_L = 0.5 rho S_w CL v^2`` [-].
    wing_area_m2, air_density_kgm3 : float
        S_w [m^2] and rho [kg/m^3] of the lift model (the aircraft file's [aero]; needed when CL > 0).
    """

    name: str
    v0_mps: float
    accel_mps2: float
    length_m: float
    mass_case: str
    lift_coefficient: float = 0.0
    wing_area_m2: float = 0.0
    air_density_kgm3: float = 0.0

    def __post_init__(self):
        for k in ("v0_mps", "accel_mps2", "length_m", "lift_coefficient", "wing_area_m2", "air_density_kgm3"):
            if not math.isfinite(getattr(self, k)):
                raise InputError(f"run {self.name!r}: {k} must be finite, got {getattr(self, k)!r}")
        if self.v0_mps < 0 or self.length_m <= 0 or self.lift_coefficient < 0:
            raise InputError(f"run {self.name!r}: need v0 >= 0, length > 0 and CL >= 0")
        if self.lift_coefficient > 0 and not (self.wing_area_m2 > 0 and self.air_density_kgm3 > 0):
            raise InputError(f"run {self.name!r}: a lift coefficient needs a positive wing area and air density")
        if self.v0_mps == 0 and self.accel_mps2 <= 0:
            raise InputError(f"run {self.name!r}: starts at rest, so the acceleration must be positive")
        if self.accel_mps2 < 0 and self.length_m > self.stop_distance_m * (1 + 1e-12):
            raise InputError(f"run {self.name!r}: length {self.length_m:g} m exceeds the stop distance "
                             f"{self.stop_distance_m:g} m")

    @property
    def stop_distance_m(self) -> float:
        """Distance to rest ``v0^2 / (2 |a|)`` for a < 0, infinite otherwise [m]."""
        return self.v0_mps**2 / (-2.0 * self.accel_mps2) if self.accel_mps2 < 0 else math.inf

    @property
    def duration_s(self) -> float:
        return float(self.time(self.length_m))

    def speed(self, s):
        """v(s) [m/s] (clipped at 0 beyond the stop point)."""
        s = np.asarray(s, dtype=float)
        return np.sqrt(np.clip(self.v0_mps**2 + 2.0 * self.accel_mps2 * s, 0.0, None))

    def time(self, s):
        """Time at which position s is reached [s]."""
        s = np.asarray(s, dtype=float)
        if self.accel_mps2 == 0.0:
            return s / self.v0_mps
        return (self.speed(s) - self.v0_mps) / self.accel_mps2

    def position(self, t):
        """s(t) = v0 t + a t^2 / 2 [m] (held at the stop point; :func:`uniform_motion`)."""
        return uniform_motion(self.v0_mps, self.accel_mps2, t)[0]

    def speed_at_time(self, t):
        """v(t) = v0 + a t [m/s] (0 once at rest; :func:`uniform_motion`)."""
        return uniform_motion(self.v0_mps, self.accel_mps2, t)[1]

    def position_at_speed(self, v):
        """Position [m] where the speed is v [m/s]: ``(v^2 - v0^2) / (2 a)`` (a != 0)."""
        v = np.asarray(v, dtype=float)
        return (v * v - self.v0_mps**2) / (2.0 * self.accel_mps2)

    def lift(self, s):
        """Lift at the CG ``0.5 rho_air S_w CL v(s)^2`` [N] (:func:`psd_reference.aircraft.lift_force`)."""
        return lift_force(self.speed(s), self.lift_coefficient, self.wing_area_m2, self.air_density_kgm3)

    def as_dict(self) -> dict:
        return {"name": self.name, "v0_mps": self.v0_mps, "accel_mps2": self.accel_mps2,
                "length_m": self.length_m, "mass_case": self.mass_case,
                "lift_coefficient": self.lift_coefficient, "wing_area_m2": self.wing_area_m2,
                "air_density_kgm3": self.air_density_kgm3}


#: the rolls of SPEC section 9, each built from the aircraft file's [rolls] and [aero] by :func:`roll`
ROLLS = tuple(ROLL_FIELDS)


def roll(name: str, ac: Aircraft) -> RunwayRun:
    """The takeoff or landing roll of an aircraft (SPEC section 9), from its [rolls] and [aero].

    Takeoff: from rest at ``accel_mps2`` over ``length_m``, takeoff mass; landing: from ``speed_mps`` at
    ``-decel_mps2`` to rest, landing mass. The lift coefficient is the file's ``cl_<name>``.

    Raises
    ------
    ParameterError
        An unknown roll, or an aircraft file without the [rolls] or [aero] it needs (naming the file).
    """
    p = ac.roll(name)
    aero = ac.lift_model(name)
    if name == "takeoff":
        return RunwayRun("takeoff", v0_mps=0.0, accel_mps2=p["accel_mps2"], length_m=p["length_m"],
                         mass_case="takeoff", **aero)
    v0, decel = p["speed_mps"], p["decel_mps2"]
    return RunwayRun("landing", v0_mps=v0, accel_mps2=-decel, length_m=v0 * v0 / (2.0 * decel),
                     mass_case="landing", **aero)


def constant_speed_run(speed: float, length_m: float, mass_case: str = "taxi") -> RunwayRun:
    """A run at constant speed (a = 0), e.g. to compare with the stationary PEM."""
    return RunwayRun("constant", v0_mps=float(speed), accel_mps2=0.0, length_m=float(length_m),
                     mass_case=mass_case)


def memory_time(ac: Aircraft) -> float:
    """Longest decay time ``1/|Re lambda|`` of the oscillatory (underdamped) modes of the linear aircraft [s].

    Overdamped real modes are left out: the slowest (0.07 Hz for the B737-800, the heavily damped nose
    strut) lies below the response band and carries almost none of the band-limited variance.
    """
    sys_ = system_matrices(ac)
    Minv = np.linalg.inv(sys_.M)
    n = sys_.M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ sys_.K, -Minv @ sys_.C]])
    lam = np.linalg.eigvals(A)
    osc = lam[np.abs(lam.imag) > 1e-9 * np.abs(lam)]
    return float(np.max(-1.0 / osc.real))


def quasi_stationarity(run: RunwayRun, s, tau: float):
    """Index ``epsilon(s) = |a| tau / v(s)``: relative speed change within the aircraft's memory time."""
    v = run.speed(s)
    with np.errstate(divide="ignore"):
        return np.where(v > 0, abs(run.accel_mps2) * tau / np.where(v > 0, v, 1.0), np.inf)


def default_positions(run: RunwayRun, ds: float = DEFAULT_DS_M, tau: float | None = None,
                      eps_max: float = DEFAULT_EPS_MAX) -> np.ndarray:
    """Positions k*ds (k >= 0) up to the run length where v > 0 and epsilon(s) <= eps_max [m]."""
    if not math.isfinite(ds) or ds <= 0:
        raise InputError(f"position step ds must be positive, got {ds!r}")
    s = ds * np.arange(int(math.floor(run.length_m / ds + 1e-9)) + 1)
    keep = run.speed(s) > 0
    if tau is not None:
        keep &= quasi_stationarity(run, s, tau) <= eps_max
    return s[keep]


# --------------------------------------------------------------------------- coherence on the (s, f) grid

class _CoherenceTable:
    """rho(n, B) for several separations by linear interpolation in ln n, exact where that is not accurate.

    One fine grid in ln n (``per_decade`` points a decade) covers the queried range; rho is evaluated
    exactly at the nodes and at every cell midpoint. Cells whose midpoint error exceeds ``jump_tol`` hold a
    slope discontinuity of the PSD model (the cement PSD at n0, the nodes of a tabulated PSD): query points
    that fall in them are evaluated exactly. Elsewhere rho is smooth and the largest midpoint error,
    ``max_error`` (about 2e-8 at 4000 points a decade), bounds the interpolation error (h^2/8 |rho''|).
    """

    def __init__(self, model, separations, kind, nmin, nmax, per_decade=4000, jump_tol=1e-6):
        self.model, self.kind = model, kind
        lo, hi = math.log(nmin) - 1e-9, math.log(nmax) + 1e-9
        m = max(2, int(math.ceil((hi - lo) / math.log(10.0) * per_decade)) + 1)
        self.lo, self.h = lo, (hi - lo) / (m - 1)
        grid = np.exp(lo + self.h * np.arange(m))
        mid = np.exp(lo + self.h * (np.arange(m - 1) + 0.5))
        self.values, self.rough, errors = {}, {}, [0.0]
        for sep in separations:
            val = coherence(model, grid, sep, kind)
            err = np.abs(coherence(model, mid, sep, kind) - 0.5 * (val[:-1] + val[1:]))
            self.values[sep] = val
            self.rough[sep] = err > jump_tol
            errors.append(float(np.max(np.where(self.rough[sep], 0.0, err))))
        self.max_error = max(errors)

    def evaluate(self, n) -> dict:
        """rho at every point of n for every separation: dict separation -> array of n's shape."""
        u = np.log(n)
        u -= self.lo
        u /= self.h
        i = np.clip(u.astype(np.intp), 0, next(iter(self.values.values())).size - 2)
        frac = u
        frac -= i
        out = {}
        for sep, val in self.values.items():
            left = val[i]
            rho = val[i + 1] - left
            rho *= frac
            rho += left
            if self.rough[sep].any():
                bad = self.rough[sep][i]
                if bad.any():
                    rho[bad] = coherence(self.model, n[bad], sep, self.kind)
            out[sep] = rho
        return out


# --------------------------------------------------------------------------- the frozen-speed method

@dataclass(frozen=True)
class FrozenWeights:
    """Speed-independent weights of the quadratic form (see the module docstring).

    keys : list of (separation [m], lag [m]) of each term; weights[name] : complex (nterms, nfreq) with
    ``sum_{pairs of the term} c_jk T_j conj(T_k)``.
    """

    freq: np.ndarray
    keys: tuple
    weights: dict


def frozen_weights(ac: Aircraft, freq, responses=MAIN_RESPONSES, strut_stiffness=None,
                   strut_damping=None) -> FrozenWeights:
    """Compute H(f) once and group the products ``T_j conj(T_k)`` by (lateral separation, wheel lag)."""
    p = GearParams.from_aircraft(ac, strut_stiffness, strut_damping)
    H = frf_condensed(p, freq)
    rows = output_rows(H, freq, p)
    y, x = np.asarray(ac.wheel_y, float), np.asarray(ac.wheel_x, float)
    groups: dict = {}
    for j in range(3):
        for k in range(j, 3):
            key = (round(abs(y[j] - y[k]), 12), round(x[j] - x[k], 12))
            groups.setdefault(key, []).append((j, k))
    keys = tuple(sorted(groups))
    weights = {}
    for name in responses:
        T = rows[response_key(name)]  # (nfreq, 3)
        W = np.zeros((len(keys), T.shape[0]), dtype=complex)
        for i, key in enumerate(keys):
            for j, k in groups[key]:
                W[i] += (1.0 if j == k else 2.0) * T[:, j] * np.conj(T[:, k])
        weights[name] = W
    return FrozenWeights(freq=np.asarray(freq, float), keys=keys, weights=weights)


@dataclass(frozen=True)
class EvolutionaryPSD:
    """Evolutionary (frozen-speed) response PSDs along a takeoff or landing run (SPEC section 9).

    Attributes
    ----------
    scenario : str
    s_m : ndarray (npos,)
        Runway positions [m].
    speed_mps, time_s : ndarray (npos,)
        v(s) [m/s] and the time at which s is reached [s].
    freq : ndarray (nfreq,) [Hz]
    psd : dict name -> ndarray (npos, nfreq)
        One-sided PSD S_y(f; s) [(m/s^2)^2/Hz for CGA, PSA; 1/Hz for DLCs].
    variance, sigma : dict name -> ndarray (npos,)
        Band variance (trapezoid over the grid) and its square root.
    stat_bandwidth_hz : dict name -> ndarray (npos,)
        Statistical bandwidth ``B_e = (integral S df)^2 / integral S^2 df`` [Hz] (equivalent degrees of
        freedom of a variance estimate over a duration T: ``nu = 2 B_e T``).
    epsilon : ndarray (npos,)
        Quasi-stationarity index ``|a| tau / v(s)`` [-].
    lift_N : ndarray (npos,)
        Lift at the CG [N] (changes static loads and the nonlinear operating point, not these PSDs).
    static_loads_N : ndarray (npos, 3)
        Static wheel loads (n, r, l) under that lift [N]. DLCs are normalised by the loads at rest.
    condition : dict
        Run, aircraft, mass case, pavement, coherence, band, df, spatial band, memory time, eps_max and
        where the position grid stops and why.
    """

    scenario: str
    s_m: np.ndarray
    speed_mps: np.ndarray
    time_s: np.ndarray
    freq: np.ndarray
    psd: dict
    variance: dict
    sigma: dict
    stat_bandwidth_hz: dict
    epsilon: np.ndarray
    lift_N: np.ndarray
    static_loads_N: np.ndarray
    condition: dict = field(default_factory=dict)

    @property
    def responses(self) -> tuple:
        return tuple(self.psd)

    def summary(self) -> dict:
        """Machine-readable summary: scenario, s_m, speed and sigma of every response along the run."""
        return {"scenario": self.scenario, "s_m": self.s_m.tolist(),
                "speed_mps": self.speed_mps.tolist(),
                "sigma": {k: v.tolist() for k, v in self.sigma.items()},
                "max_sigma": {k: float(np.max(v)) for k, v in self.sigma.items()},
                "s_at_max_sigma_m": {k: float(self.s_m[np.argmax(v)]) for k, v in self.sigma.items()},
                "condition": self.condition}


def evolutionary_psd(ac: Aircraft, roughness, run: RunwayRun, positions=None, ds: float = DEFAULT_DS_M,
                     coherence_kind: str = "isotropic", band=DEFAULT_BAND_HZ, df: float = DEFAULT_DF_HZ,
                     spatial_band=None, contact_length=None, responses=MAIN_RESPONSES,
                     eps_max: float = DEFAULT_EPS_MAX, exact_coherence: bool = False,
                     pavement_name: str | None = None) -> EvolutionaryPSD:
    """Evolutionary PSD S_y(f; s) and sigma(s) by the frozen-speed instantaneous frequency response.

    Parameters
    ----------
    ac : Aircraft
        At the run's mass case (see :func:`scenario_aircraft`); the caller's mass case is used as given.
    roughness : PSD model (``gd(n)`` [m^3], ``local_slope(n)``)
    run : RunwayRun
        v(s) of the run (:func:`roll` or :func:`constant_speed_run`).
    positions : array_like or None
        Runway positions [m]; default :func:`default_positions` (every ``ds`` m, v > 0, epsilon <= eps_max).
    ds : float
        Default position step [m].
    coherence_kind : {"isotropic", "full", "independent"}
    band : (fmin, fmax) [Hz]; df : float [Hz]
    spatial_band : (nmin, nmax) [cycles/m] or None
        Roughness limited to this band (as a synthesised profile is).
    contact_length : float or None
        Tyre-enveloping length [m] (Gd multiplied by sinc(n Lc)^2).
    responses : names among CGA, PSA, NGDLC, MGDLC and :data:`psd_reference.linear_model.RESPONSES`
    eps_max : float
        Limit of the quasi-stationarity index for the default positions.
    exact_coherence : bool
        Evaluate the isotropic coherence exactly at every (s, f) point (a modified Bessel function per point,
        about 4 times slower) instead of interpolating it in ln n (absolute error below 1e-8).

    Returns
    -------
    EvolutionaryPSD

    References
    ----------
    SPEC.md sections 6, 8, 9.
    """
    check_coherence_kind(coherence_kind)
    valid = set(MAIN_RESPONSES) | set(RESPONSES)
    for name in responses:
        if name not in valid:
            raise InputError(f"unknown response {name!r}; valid: {', '.join(MAIN_RESPONSES + RESPONSES)}")
    freq = frequency_grid(band, df)
    tau = memory_time(ac)
    if positions is None:
        s = default_positions(run, ds, tau, eps_max)
        stop = _stop_note(run, s, tau, eps_max)
    else:
        s = np.atleast_1d(np.asarray(positions, dtype=float))
        if s.ndim != 1 or s.size == 0 or not np.all(np.isfinite(s)) or np.any(s < 0):
            raise InputError("positions must be a non-empty 1-D array of finite positions >= 0 [m]")
        if np.any(s > run.length_m * (1 + 1e-12)):
            raise InputError(f"positions beyond the run length {run.length_m:g} m")
        stop = "positions given by the caller"
    v = run.speed(s)
    if np.any(v <= 0):
        raise InputError(f"the speed is zero at s = {s[v <= 0][0]:g} m: the frozen-speed PSD needs v > 0")
    if s.size == 0:
        raise InputError("no runway position satisfies v > 0 and epsilon <= eps_max")

    if s.size * freq.size > MAX_GRID_POINTS:
        raise InputError(f"{s.size} positions x {freq.size} frequencies = {s.size * freq.size:.3g} grid points "
                         f"(about {s.size * freq.size * 8 * 24 / 1e9:.3g} GB of working arrays) exceed the limit "
                         f"of {MAX_GRID_POINTS:.3g}; use a larger position step ds or frequency step df")
    fw = frozen_weights(ac, freq, responses)
    n = freq[None, :] / v[:, None]  # (npos, nfreq) spatial frequency seen at each position
    gd = np.asarray(roughness.gd(n), dtype=float) * input_weight(n, spatial_band, contact_length) / v[:, None]

    # rho of each distinct separation and cos/sin of each distinct lag, once on the (s, f) grid
    seps = sorted({k[0] for k in fw.keys if k[0] != 0.0})
    rho_of: dict = {0.0: None}
    coh_error = 0.0
    if coherence_kind == "full":
        rho_of.update({sep: None for sep in seps})
    elif coherence_kind == "independent":
        rho_of.update({sep: 0.0 for sep in seps})
    elif exact_coherence:
        rho_of.update({sep: coherence(roughness, n, sep, coherence_kind) for sep in seps})
    elif seps:
        table = _CoherenceTable(roughness, seps, coherence_kind, n.min(), n.max())
        rho_of.update(table.evaluate(n))
        coh_error = table.max_error
    trig_of = {}
    for lag in sorted({k[1] for k in fw.keys if k[1] != 0.0}):
        ph = (2.0 * np.pi * lag) * n
        trig_of[lag] = (np.cos(ph), np.sin(ph))
    # basis arrays shared by every response: term i contributes Re(W_i) A_i - Im(W_i) B_i
    basis = []
    for i, (sep, lag) in enumerate(fw.keys):
        rho = rho_of[sep]
        if isinstance(rho, float):  # independent tracks: no cross term
            continue
        if lag == 0.0:
            basis.append((i, rho, None))
        else:
            c, sn = trig_of[lag]
            basis.append((i, c if rho is None else rho * c, sn if rho is None else rho * sn))

    psd, variance, sigma, bandwidth = {}, {}, {}, {}
    wts = trapezoid_weights(freq)
    tmp = np.empty_like(n)
    for name in responses:
        W = fw.weights[name]
        acc = np.zeros_like(n)
        for i, A, B in basis:
            if A is None:
                acc += W[i].real
            else:
                np.multiply(A, W[i].real, out=tmp)
                acc += tmp
            if B is not None:
                np.multiply(B, W[i].imag, out=tmp)
                acc -= tmp
        acc *= gd
        np.maximum(acc, 0.0, out=acc)  # a PSD; rounding can leave -1e-30 where the tracks cancel
        var = acc @ wts
        np.multiply(acc, acc, out=tmp)
        sq = tmp @ wts
        psd[name] = acc
        variance[name] = var
        sigma[name] = np.sqrt(var)
        with np.errstate(invalid="ignore", divide="ignore"):
            bandwidth[name] = np.where(sq > 0, var * var / np.where(sq > 0, sq, 1.0), 0.0)

    lift = run.lift(s)
    loads = np.array([static_loads(ac, float(L)) for L in lift])
    condition = {"run": run.as_dict(), "aircraft": ac.name, "mass_case": ac.mass_case,
                 "Ms_kg": ac.Ms, "pavement": pavement_name or getattr(roughness, "name", "custom"),
                 "coherence": coherence_kind, "band_hz": [float(band[0]), float(band[1])], "df_hz": float(df),
                 "spatial_band_cpm": None if spatial_band is None else [float(x) for x in spatial_band],
                 "contact_length_m": contact_length, "memory_time_s": tau, "eps_max": eps_max,
                 "positions": stop, "coherence_evaluation": "exact" if exact_coherence or coherence_kind != "isotropic" else
                 f"interpolated in ln n, abs. error <= {coh_error:.1e}"}
    return EvolutionaryPSD(scenario=run.name, s_m=s, speed_mps=v, time_s=np.asarray(run.time(s), float),
                           freq=freq, psd=psd, variance=variance, sigma=sigma, stat_bandwidth_hz=bandwidth,
                           epsilon=quasi_stationarity(run, s, tau), lift_N=lift, static_loads_N=loads,
                           condition=condition)


def _stop_note(run: RunwayRun, s, tau, eps_max) -> str:
    """Say where the default grid ends and why."""
    if s.size == 0:
        return "empty"
    if run.accel_mps2 < 0:
        v_lim = abs(run.accel_mps2) * tau / eps_max
        return (f"every grid point up to s = {s[-1]:g} m (v = {float(run.speed(s[-1])):.2f} m/s); stops where "
                f"v < |a| tau / eps_max = {v_lim:.2f} m/s, {run.stop_distance_m - s[-1]:.1f} m before rest: "
                f"below that speed the speed changes by more than {eps_max:g} of itself within the memory "
                f"time tau = {tau:.3f} s, so the frozen-speed (quasi-stationary) PSD is not valid")
    return f"grid points {s[0]:g}-{s[-1]:g} m with v > 0 (s = 0 is at rest for a takeoff)"


def scenario_aircraft(run: RunwayRun, ac: Aircraft) -> Aircraft:
    """The aircraft ``ac`` at the run's mass case (takeoff 78 245 kg, landing 65 317 kg for the B737-800)."""
    return ac if ac.mass_case == run.mass_case else ac.replace(mass_case=run.mass_case)


# --------------------------------------------------------------------------- windowed statistics

@dataclass(frozen=True)
class WindowPrediction:
    """Frozen-method prediction of time-averaged variances over windows of the runway.

    For a window [s0, s1) crossed in time T, the estimate ``(1/T) integral y^2 dt`` of a locally
    stationary Gaussian y has mean ``(1/T) integral sigma^2(s(t)) dt`` and variance
    ``(1/T^2) integral dt integral S_y(f; s(t))^2 df``; matching a scaled chi-square gives the equivalent
    degrees of freedom ``nu = 2 (integral sigma^2 dt)^2 / integral dt integral S_y^2 df`` (for a stationary
    window ``nu = 2 B_e T``, Bendat and Piersol section 8.2).

    Attributes
    ----------
    edges_m : ndarray (nwin, 2)
    centre_m, duration_s : ndarray (nwin,)
    variance : dict name -> (nwin,) predicted mean of the window variance
    dof : dict name -> (nwin,) equivalent degrees of freedom of one run's window estimate
    """

    edges_m: np.ndarray
    centre_m: np.ndarray
    duration_s: np.ndarray
    variance: dict
    dof: dict

    def interval(self, name: str, n_runs: int = 1, confidence: float = 0.95):
        """Acceptance interval (lo, hi) of the mean of n_runs independent window estimates if the frozen
        prediction holds: ``variance * chi2_nu(q)/nu`` with ``nu = n_runs * dof``."""
        return chi2_interval(self.variance[name], n_runs * self.dof[name], confidence)


def chi2_interval(variance, dof, confidence: float = 0.95):
    """Central interval of ``variance * chi2_dof / dof`` at the given confidence, arrays (lo, hi)."""
    from scipy.stats import chi2

    if not 0 < confidence < 1:
        raise InputError(f"confidence must be in (0, 1), got {confidence!r}")
    dof = np.asarray(dof, dtype=float)
    q = (1.0 - confidence) / 2.0
    return (np.asarray(variance) * chi2.ppf(q, dof) / dof, np.asarray(variance) * chi2.ppf(1 - q, dof) / dof)


def variance_confidence_interval(estimate, dof, confidence: float = 0.95):
    """Confidence interval of a variance from its estimate with ``dof`` equivalent degrees of freedom:
    ``(estimate nu / chi2_nu(1-q), estimate nu / chi2_nu(q))``."""
    from scipy.stats import chi2

    dof = np.asarray(dof, dtype=float)
    q = (1.0 - confidence) / 2.0
    est = np.asarray(estimate, dtype=float)
    return est * dof / chi2.ppf(1 - q, dof), est * dof / chi2.ppf(q, dof)


def window_edges(start_m: float, stop_m: float, length_m: float, step_m: float | None = None) -> np.ndarray:
    """Windows [s0, s0 + length) from start to stop every step (default: contiguous), shape (nwin, 2).

    Raises
    ------
    ValueError
        For length <= 0, step <= 0, stop <= start, or a window longer than stop - start (no window fits).
    """
    step = length_m if step_m is None else step_m
    if not (length_m > 0 and step > 0 and stop_m > start_m):
        raise InputError("windows need length > 0, step > 0 and stop > start")
    nwin = int(math.floor((stop_m - start_m - length_m) / step + 1e-9)) + 1
    if nwin < 1:
        raise InputError(f"window of {length_m:g} m is longer than the run's {stop_m - start_m:g} m "
                         f"(from {start_m:g} to {stop_m:g} m): no window fits")
    s0 = start_m + step * np.arange(nwin)
    return np.column_stack([s0, s0 + length_m])


def window_prediction(evo: EvolutionaryPSD, edges_m, finite_window: bool = True) -> WindowPrediction:
    """Mean and equivalent degrees of freedom of window variances from an evolutionary PSD.

    ``evo`` should be computed on a position grid much finer than the windows (e.g. ds = 2 m for 50 m
    windows) and cover them; integrals over time use ``dt = ds / v(s)`` (trapezoid in s).

    finite_window : bool
        The asymptotic variance ``(1/T^2) integral dt integral S^2 df`` assumes windows much longer than the
        response's correlation time. With ``finite_window`` it is multiplied by the exact finite-duration
        factor of the PSD at the window centre, ``c = 4 integral_0^T (1 - tau/T) R(tau)^2 dtau /
        integral S^2 df`` (<= 1; R the autocorrelation, ``R(tau) = integral S cos(2 pi f tau) df``), since
        ``Var = (2/T) integral_-T^T (1 - |tau|/T) R(tau)^2 dtau`` for a stationary window.
    """
    edges = np.atleast_2d(np.asarray(edges_m, dtype=float))
    s, v = evo.s_m, evo.speed_mps
    if edges.min() < s[0] - 1e-9 or edges.max() > s[-1] + 1e-9:
        raise InputError(f"windows {edges.min():g}-{edges.max():g} m are not covered by the evolutionary PSD "
                         f"({s[0]:g}-{s[-1]:g} m)")
    inv_v = 1.0 / v
    variance = {k: np.empty(len(edges)) for k in evo.responses}
    dof = {k: np.empty(len(edges)) for k in evo.responses}
    dur = np.empty(len(edges))
    sq = {}
    for k in evo.responses:
        be = evo.stat_bandwidth_hz[k]
        sq[k] = np.where(be > 0, evo.variance[k] ** 2 / np.where(be > 0, be, 1.0), 0.0)
    for w, (a, b) in enumerate(edges):
        grid = np.unique(np.concatenate([[a, b], s[(s > a) & (s < b)]]))
        iv = np.interp(grid, s, inv_v)
        dur[w] = np.trapezoid(iv, grid)
        for k in evo.responses:
            m1 = np.trapezoid(np.interp(grid, s, evo.variance[k]) * iv, grid)
            m2 = np.trapezoid(np.interp(grid, s, sq[k]) * iv, grid)
            variance[k][w] = m1 / dur[w]
            dof[k][w] = 2.0 * m1 * m1 / m2 if m2 > 0 else np.inf
    if finite_window:
        mid = np.argmin(np.abs(s[None, :] - edges.mean(axis=1)[:, None]), axis=1)
        for k in evo.responses:
            dof[k] = dof[k] / finite_window_factor(evo.freq, evo.psd[k][mid], dur)
    return WindowPrediction(edges_m=edges, centre_m=edges.mean(axis=1), duration_s=dur, variance=variance,
                            dof=dof)


def finite_window_factor(freq, psd, duration_s) -> np.ndarray:
    """Ratio of the exact variance of a mean-square estimate over T to its long-record form, per row.

    ``c = 4 integral_0^T (1 - tau/T) R(tau)^2 dtau / integral S^2 df`` with the one-sided PSD S (rows of
    ``psd``, shape (nrow, nfreq)) and ``R(tau) = integral S cos(2 pi f tau) df``; c -> 1 as T -> infinity.

    References
    ----------
    Bendat and Piersol (2010), Random Data, section 8.2.2 (variance of mean-square estimates).
    """
    freq = np.asarray(freq, dtype=float)
    psd = np.atleast_2d(np.asarray(psd, dtype=float))
    T = np.atleast_1d(np.asarray(duration_s, dtype=float))
    if psd.shape[0] == 1 and T.size > 1:
        psd = np.repeat(psd, T.size, axis=0)
    T = np.broadcast_to(T, (psd.shape[0],))
    wts = trapezoid_weights(freq)
    dtau = 1.0 / (8.0 * freq[-1])  # 8 points a period of the highest frequency: trapezoid error ~1e-3
    # R from a grid of step df repeats every 1/df: integrate lags up to half of that (R has decayed there
    # for any PSD the grid resolves)
    tau_cap = 0.5 / float(np.min(np.diff(freq)))
    ntau = int(math.ceil(min(T.max(), tau_cap) / dtau)) + 1
    out = np.empty(psd.shape[0])
    chunk = max(1, int(4e6 // freq.size))
    R = np.empty((psd.shape[0], ntau))
    for j0 in range(0, ntau, chunk):
        tau = dtau * np.arange(j0, min(ntau, j0 + chunk))
        R[:, j0:j0 + tau.size] = (psd * wts) @ np.cos(2.0 * np.pi * np.outer(freq, tau))
    full = (psd * psd) @ wts
    tau = dtau * np.arange(ntau)
    for i in range(psd.shape[0]):
        sel = tau <= min(T[i], tau_cap)
        g = (1.0 - tau[sel] / T[i]) * R[i, sel] ** 2
        out[i] = 4.0 * np.trapezoid(g, tau[sel]) / full[i] if full[i] > 0 else 1.0
    return out
