"""Runway assessment (issue 14): roughness indices and aircraft replays of one profile, section by section.

:func:`assess` answers "which section is too rough, for which aircraft, by which criterion":

1. Indices of the profile as read (one track, ``track``): IRI per section (:func:`profiles.indices.iri`),
   the ICAO 3 m / 3 mm and FAA 12 ft / 1/4 in straightedges (:func:`profiles.indices.straightedge`,
   ``physical`` mode by default: the straightedge resting on the surface, as a site test is made) and the
   Boeing bump analysis (:func:`profiles.indices.bump_analysis`, BBI against the shipped acceptable curve
   reconstructed from ProFAA 3.1.0 results, or a user's).
2. Replays of the profile with the aircraft (:func:`mbs.simulate.run`, the fast engine by default): a
   constant-speed taxi at each speed, and optionally a takeoff roll from brake release and a landing roll
   from touchdown (SPEC section 9 kinematics). The pilot-station (PSA) and CG (CGA) accelerations are
   band-limited zero-phase to the PEM band (0.1-30 Hz, as SPEC section 11's ``peak``) and the PSA is
   ISO 2631-1 Wk-weighted (:mod:`psd_reference.comfort`).
3. Reduction against runway station: per section the largest index values and the worst value of each
   acceleration over the runs (with the run that gave it), per station every index and response, and a
   ranking of the sections by their governing criterion.

Replay set-up (how the profile meets the aircraft):

- preprocessing as ``taxisim run`` replays: every track detrended (least-squares line) and high-passed
  (4th-order zero-phase Butterworth at ``highpass_m``, default 100 m), but with no taper and no metre of
  the profile lost: the detrended profile is first extended at each end by :data:`EXTENSION_M` of straight
  line continuing its end grade, so the high-pass's edge transients fall on the extensions; their outer
  ends are then brought to a level zero (:func:`replay_profile`);
- a taxi run starts with every wheel on the level start of the run-up, where the static equilibrium of
  :func:`mbs.simulate.run_inputs` is the exact steady state at constant speed, rolls over the rest of the
  run-up (the settling lead-in of SPEC section 11, ahead of the first station) and ends when the mains are
  :data:`RUN_OUT_M` beyond the last station;
- a takeoff roll starts at rest with the main gear at ``start_station_m``; a landing roll starts at
  220 km/h, in static equilibrium under the landing lift, with the main gear at ``touchdown_station_m``
  (the model has no sink rate: no touchdown impact). Both follow SPEC section 9 and are cut when the mains
  reach :data:`RUN_OUT_M` beyond the last station;
- a response is placed at the station of the point where it is measured: PSA at the pilot station (``xp``
  ahead of the CG), CGA at the CG.

Indices use the profile as read (grades and alignment do not change IRI, straightedge or bump results of
a straight line; their long waves are part of the bump analysis), optionally despiked first.

References
----------
SPEC.md sections 9, 11, 13, 14; docs/INDICES.md (index definitions and sources).
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from profiles import errors as checks
from profiles import indices
from profiles.errors import InputError
from profiles.preprocess import DEFAULT_HIGHPASS_M
from profiles.profile_io import Profile
from psd_reference.aircraft import KMH, G
from psd_reference.laws import NONLINEAR
from psd_reference.pem import DEFAULT_BAND_HZ, MAX_SPEED_KMH

from ..statistics import COCKPIT_LIMIT_G, band_limit
from .criteria import CRITERION_SOURCE_CGA, CRITERION_SOURCE_PSA, DEFAULT_CRITERIA, CriteriaContext, resolve_criteria  # noqa: F401 (the sources, re-exported)

#: default section length [m]
DEFAULT_SEGMENT_M = 100.0
#: default constant replay speeds [km/h]
DEFAULT_SPEEDS_KMH = (40.0, 80.0, 120.0)
#: cockpit / CG vertical acceleration criterion [g] (SPEC section 13; its one definition is mbs.statistics')
CRITERION_G = COCKPIT_LIMIT_G
#: default straightedge definition (docs/INDICES.md section 2)
DEFAULT_STRAIGHTEDGE_MODE = "physical"
#: the straightedge presets assessed, in column order
STRAIGHTEDGE_PRESETS = ("icao", "faa")
#: length of the replay extension at each end of the profile [m] (at least 3 high-pass wavelengths)
EXTENSION_M = 300.0
#: the extensions continue the grade of the last GRADE_FIT_M at each end [m]
GRADE_FIT_M = 20.0
#: outer part of each high-passed extension that is exactly level, and the cosine blend inside it [m]
EXTENSION_FLAT_M = 25.0
EXTENSION_BLEND_M = 100.0
#: distance the mains roll beyond the last station before a run ends [m]
RUN_OUT_M = 100.0
#: number of sections ranked in the report by default
DEFAULT_RANKED = 10
#: how a profile is cut into sections (report.md, summary.json, README)
REMAINDER_RULE = indices.SEGMENT_RULE
RUN_KINDS = ("taxi", "takeoff", "landing")


class AssessInputError(InputError):
    """Bad input to an assessment (segment, speeds, stations, track count): names the parameter."""


# ---------------------------------------------------------------------------------------------------------
# the runs

@dataclass(frozen=True)
class RunSpec:
    """One replay: a constant-speed taxi, a takeoff or a landing roll.

    name : label used in the tables (``taxi-80kmh``, ``takeoff``, ``landing``); kind : one of RUN_KINDS;
    mass_case : the aircraft's mass case; speed_kmh : taxi speed [km/h] (None for the rolls);
    station_m : station of the main gear at t = 0 [m] (None: on the run-up ahead of the first station).
    """

    name: str
    kind: str
    mass_case: str
    speed_kmh: float | None = None
    station_m: float | None = None


def plan_runs(speeds_kmh=DEFAULT_SPEEDS_KMH, takeoff: bool = False, landing: bool = False,
              start_station_m: float | None = None, touchdown_station_m: float | None = None,
              first_station_m: float = 0.0) -> tuple:
    """The replays of an assessment, checked: taxi at each speed, then takeoff and landing if asked.

    The one check of the runs' inputs, worded with ``taxisim assess``'s options (the command calls it
    through :func:`check_options` before it reads the profile).

    Raises
    ------
    AssessInputError
        An empty speed list, a speed that is not a positive finite number of km/h (or above
        MAX_SPEED_KMH), a speed given twice; a start (touchdown) station without a takeoff (landing) or
        not a finite number.
    """
    speeds = [] if speeds_kmh is None else list(speeds_kmh)
    if not speeds:
        raise AssessInputError("--speeds: give at least one speed [km/h], or leave the option out for the default "
                               f"({' '.join(f'{v:g}' for v in DEFAULT_SPEEDS_KMH)})")
    if start_station_m is not None and not takeoff:
        raise AssessInputError("--start-station is the brake-release station of --takeoff; add --takeoff or drop it")
    if touchdown_station_m is not None and not landing:
        raise AssessInputError("--touchdown-station is the touchdown station of --landing; add --landing or drop it")
    for flag, v in (("--start-station", start_station_m), ("--touchdown-station", touchdown_station_m)):
        if v is not None and not math.isfinite(v):
            raise AssessInputError(f"{flag} must be a finite station [m], got {v:g}")
    runs = []
    for v in speeds:
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise AssessInputError(f"--speeds: expected positive numbers of km/h, got {v!r}") from None
        checks.positive(v, "--speeds", "km/h", error=AssessInputError)
        if v > MAX_SPEED_KMH:
            raise AssessInputError(f"--speeds {v:g} km/h is above {MAX_SPEED_KMH:g} km/h: give ground speeds "
                                   "in km/h")
        name = f"taxi-{v:g}kmh"
        if any(r.name == name for r in runs):
            raise AssessInputError(f"--speeds: {v:g} km/h is given twice")
        runs.append(RunSpec(name, "taxi", "taxi", speed_kmh=v))
    if takeoff:
        runs.append(RunSpec("takeoff", "takeoff", "takeoff",
                            station_m=first_station_m if start_station_m is None else float(start_station_m)))
    if landing:
        runs.append(RunSpec("landing", "landing", "landing",
                            station_m=first_station_m if touchdown_station_m is None else float(touchdown_station_m)))
    return tuple(runs)


def check_options(*, speeds_kmh=DEFAULT_SPEEDS_KMH, takeoff: bool = False, landing: bool = False,
                  start_station_m: float | None = None, touchdown_station_m: float | None = None,
                  segment_m: float = DEFAULT_SEGMENT_M, highpass_m: float | None = DEFAULT_HIGHPASS_M,
                  contact_length_m: float | None = None, straightedge_mode: str = DEFAULT_STRAIGHTEDGE_MODE,
                  straightedge_user=None, iri_limit_m_per_km: float | None = None,
                  engine: str | None = None) -> tuple:
    """Check an assessment's inputs that do not depend on the profile, once, with ``taxisim assess``'s
    wording; returns the runs (:func:`plan_runs`, stations still to be checked against the profile).
    ``engine``: the replays' engine, checked when given (the command's ``--engine`` is checked by its option).

    :func:`assess` and :func:`mbs.studies.survey.assess_survey` call it first; the command calls it before
    it reads the profile, so that a bad option is refused before a file is read.

    Raises
    ------
    AssessInputError
        Naming the option: the speeds and stations (:func:`plan_runs`), a section length that is not
        positive, a negative high-pass wavelength, a tyre-enveloping length that is not positive or above
        :data:`mbs.excitation.MAX_CONTACT_LENGTH_M`, an unknown straightedge mode, a user straightedge or
        an IRI limit that is not positive.
    """
    from ..excitation import MAX_CONTACT_LENGTH_M

    if engine is not None:
        from .. import simulate

        if engine not in simulate.ENGINES:
            raise AssessInputError(f"engine: expected one of {', '.join(simulate.ENGINES)}, got {engine!r}")
    runs = plan_runs(speeds_kmh, takeoff, landing, start_station_m, touchdown_station_m)
    try:
        segment = float(segment_m)
    except (TypeError, ValueError):
        raise AssessInputError(f"--segment-m: expected a positive length [m], got {segment_m!r}") from None
    checks.positive(segment, "--segment-m", "m", error=AssessInputError)
    if highpass_m is not None and (not math.isfinite(highpass_m) or highpass_m < 0):
        raise AssessInputError(f"--highpass must be >= 0 [m], got {highpass_m:g}")
    checks.positive(contact_length_m, "--tyre-envelope", "m", error=AssessInputError)
    checks.at_most(contact_length_m, "--tyre-envelope", MAX_CONTACT_LENGTH_M, "m",
                   "a tyre's contact length is well below a metre", error=AssessInputError)
    checks.positive(iri_limit_m_per_km, "--iri-limit", "m/km", error=AssessInputError)
    if straightedge_user is not None:
        length_m, limit_m = straightedge_user
        checks.positive(length_m, "--straightedge LENGTH_M", "m", error=AssessInputError)
        checks.positive(None if limit_m is None else 1e3 * limit_m, "--straightedge LIMIT_MM", "mm",
                        error=AssessInputError)
    checks.choice(straightedge_mode, indices.STRAIGHTEDGE_MODES, "straightedge mode", error=AssessInputError)
    return runs


def replay_profile(profile: Profile, highpass_m: float | None, extension_m: float = EXTENSION_M,
                   flat_m: float = EXTENSION_FLAT_M) -> Profile:
    """The replayed profile: detrended, extended at both ends, high-passed, on the same station grid.

    Parameters
    ----------
    profile : Profile
        As read [m].
    highpass_m : float or None
        High-pass cutoff wavelength [m] (:func:`profiles.preprocess.highpass`, 4th-order Butterworth, zero
        phase, as ``taxisim run``); None or 0: detrend only.
    extension_m : float
        Length of each extension [m] (rounded up to whole spacings; at least 3 cutoff wavelengths are used).
    flat_m : float
        Level outer end of each high-passed extension [m] (longer than the wheelbase).

    Returns
    -------
    Profile
        Stations from ``x0 - extension`` to ``x_end + extension``.

    Notes
    -----
    Each end is continued by a straight line through its end value with the grade of its last
    :data:`GRADE_FIT_M` (least squares): a constant grade excites nothing, and the high-pass, applied to
    the extended profile, then has its edge transients (scipy's short default padding) out on the
    extensions instead of on the first and last measured tens of metres. The outer part of each filtered
    extension is then brought to zero: flat for ``flat_m``, a cosine blend over
    :data:`EXTENSION_BLEND_M`, so a run starting on the run-up starts in the exact steady state. Without a
    high-pass the straight run-up is made level instead (the start grade is subtracted everywhere: a
    constant grade changes no acceleration).

    Raises
    ------
    profiles.profile_io.ProfileLengthError
        If the profile is shorter than 3 cutoff wavelengths (as ``taxisim run``).
    """
    from profiles.preprocess import HIGHPASS_MIN_WAVELENGTHS, detrend, highpass
    from profiles.profile_io import ProfileLengthError

    prof = detrend(profile)
    dx = prof.dx
    if highpass_m:
        need = HIGHPASS_MIN_WAVELENGTHS * highpass_m
        if prof.length < need:
            raise ProfileLengthError(f"replayed profile is {prof.length:g} m long; a high-pass at {highpass_m:g} m "
                                     f"needs at least {need:g} m: use a shorter --highpass wavelength, or 0 for none")
        extension_m = max(extension_m, HIGHPASS_MIN_WAVELENGTHS * highpass_m)
    n = math.ceil(extension_m / dx - 1e-9)
    m = max(2, min(prof.x.size, round(GRADE_FIT_M / dx) + 1))
    tr = np.asarray(prof.tracks)
    k = dx * np.arange(m)
    kc = k - k.mean()
    g0 = (tr[:, :m] @ kc) / (kc @ kc)
    g1 = (tr[:, -m:] @ kc) / (kc @ kc)
    up = tr[:, :1] + g0[:, None] * dx * np.arange(-n, 0)[None, :]
    out = tr[:, -1:] + g1[:, None] * dx * np.arange(1, n + 1)[None, :]
    x = prof.x[0] + dx * np.arange(-n, prof.x.size + n)
    ext = Profile(x=x, tracks=np.concatenate([up, tr, out], axis=1), y_offsets=prof.y_offsets,
                  provenance=prof.provenance)
    step = {"step": "extended", "length_m": n * dx, "grade_fit_m": (m - 1) * dx}
    if highpass_m:
        ext = highpass(ext, highpass_m, order=4)
        # the outer ends of the filtered extensions to zero: flat, then a cosine blend
        d = np.minimum(np.arange(x.size), np.arange(x.size)[::-1]) * dx
        w = np.clip((d - flat_m) / EXTENSION_BLEND_M, 0.0, 1.0)
        w = 0.5 - 0.5 * np.cos(np.pi * w)
        ext = ext.replace(tracks=np.asarray(ext.tracks) * w[None, :],
                          provenance_step={**step, "ends_to_zero": {"flat_m": flat_m,
                                                                     "cosine_blend_m": EXTENSION_BLEND_M}})
    else:
        ext = ext.replace(tracks=np.asarray(ext.tracks) - g0[:, None] * (x - prof.x[0])[None, :],
                          provenance_step={**step, "start_grade_removed": g0.tolist()})
    return ext


def replay_extension(ac) -> tuple:
    """(extension_m, flat_m) of :func:`replay_profile` for an aircraft: the level end longer than its
    wheelbase, and the extension long enough that the run-out carries the nose :data:`RUN_OUT_M` + wheelbase
    past the last station clear of the level end's blend."""
    from ..excitation import LENGTH_MARGIN

    wheelbase = ac.d + ac.e
    flat = max(EXTENSION_FLAT_M, wheelbase + 5.0)
    return max(EXTENSION_M, RUN_OUT_M + wheelbase + LENGTH_MARGIN + flat + EXTENSION_BLEND_M), flat


def _roll_duration(spec: RunSpec, distance_m: float, ac) -> float:
    """Duration [s] of the aircraft's takeoff or landing roll cut at CG travel ``distance_m`` (SPEC section 9):
    the roll's own kinematics, no longer than its time-domain scenario (a landing ends at 1 m/s)."""
    from psd_reference.nonstationary import roll

    from .. import scenarios

    run = roll(spec.kind, ac)
    return min(scenarios.from_roll(run).duration, float(run.time(min(distance_m, run.length_m))))


def run_extent(spec: RunSpec, ac, duration_s: float, speed_from_mps: float, speed_to_mps: float,
               last_station_m: float) -> dict:
    """What a replay covered and why it ends there: speeds in time order and one sentence for the labels.

    A taxi runs at its speed until the mains are :data:`RUN_OUT_M` past the last station. A roll (SPEC
    section 9, from the aircraft file; b737-800: takeoff from rest to 2500 m, landing from 220 km/h to 1 m/s) is
    cut there too when the profile ends first: it then covers only the first part of the roll, and the label
    says so.

    Returns
    -------
    dict
        ``speed_from_kmh``, ``speed_to_kmh`` [km/h], ``cut_by_profile`` (bool), ``full_roll_s``,
        ``full_roll_m`` (the whole roll; None for a taxi) and ``analysed`` (the label).
    """
    from .. import scenarios
    from ..simulate import OUTPUT_DT

    v0, v1 = speed_from_mps / KMH, speed_to_mps / KMH
    out = {"speed_from_kmh": float(v0), "speed_to_kmh": float(v1), "cut_by_profile": False,
           "full_roll_s": None, "full_roll_m": None}
    if spec.kind == "taxi":
        out["analysed"] = (f"{v0:.0f} km/h until the mains are {RUN_OUT_M:g} m past the last station "
                           f"({last_station_m:g} m)")
        return out
    full = scenarios.takeoff(ac) if spec.kind == "takeoff" else scenarios.landing(ac)
    full_s, full_m = full.duration, full.distance
    if spec.kind == "takeoff":
        whole = f"to {full_m:g} m and {full.end_speed / KMH:.0f} km/h"
    else:
        whole = f"to {scenarios.LANDING_END_SPEED:g} m/s over {full_m:.0f} m"
    cut = duration_s < full_s - OUTPUT_DT  # a record ends on the output grid
    out.update(cut_by_profile=bool(cut), full_roll_s=float(full_s), full_roll_m=float(full_m))
    if cut:
        out["analysed"] = (f"{v0:.0f} -> {v1:.0f} km/h, the first {duration_s:.1f} s of the {spec.kind} roll (the "
                           f"whole roll, {whole}, takes {full_s:.1f} s): cut when the mains are "
                           f"{RUN_OUT_M:g} m past the last station ({last_station_m:g} m), where the profile ends")
    else:
        out["analysed"] = f"{v0:.0f} -> {v1:.0f} km/h, the whole {spec.kind} roll ({whole}, {duration_s:.1f} s)"
    return out


def replay_setup(ac, spec: RunSpec, replay: Profile, last_station_m: float, contact_length_m=None,
                 output_dt: float | None = None):
    """Scenario and excitation of one replay on the extended profile of :func:`replay_profile`.

    The main gear starts on the first point of the run-up (taxi) or at ``spec.station_m`` (rolls) and the
    run ends when it is :data:`RUN_OUT_M` beyond ``last_station_m`` (or a roll ends earlier by itself).

    Returns
    -------
    (scenario, excitation)
        For :func:`mbs.simulate.run`.
    """
    from .. import excitation, scenarios
    from ..simulate import OUTPUT_DT

    dt = OUTPUT_DT if output_dt is None else output_dt
    exc = excitation.from_profile(ac, replay, contact_length=contact_length_m,
                                  provenance={**replay.provenance, "source": "measured"})
    if spec.station_m is not None:
        # the mains at the start station at s = 0: wheel i is at x_start + s + x_i, the mains at x_i = -e
        exc = dataclasses.replace(exc, x_start=float(spec.station_m) + ac.e)
    distance = last_station_m + RUN_OUT_M - (exc.x_start - ac.e)
    if spec.kind == "taxi":
        v = spec.speed_kmh * KMH
        duration = math.floor(distance / v / dt) * dt
        sc = scenarios.taxi(v, duration, ac=ac)
    elif spec.kind == "takeoff":
        sc = scenarios.takeoff(ac, _roll_duration(spec, distance, ac))
    else:
        sc = scenarios.landing(ac, _roll_duration(spec, distance, ac))
    return sc, exc


@dataclass(frozen=True)
class RunResponse:
    """The reduced response of one replay, sampled every output interval.

    Attributes
    ----------
    spec : RunSpec
    t, station_cg_m, station_pilot_m, speed_mps : ndarray (nt,)
        Time [s], runway station of the CG and of the pilot station [m], ground speed [m/s].
    psa, cga : ndarray (nt,)
        Pilot-station and CG vertical accelerations band-limited to ``band`` [m/s^2].
    psa_weighted : ndarray (nt,)
        ISO 2631-1 Wk-weighted PSA a_w(t) [m/s^2] (causal filter of the raw PSA).
    summary : dict
        Engine, mass case, duration, distance, speed range, stations covered, whole-run ride indices,
        lift-off events, timing.
    """

    spec: RunSpec
    t: np.ndarray = field(repr=False)
    station_cg_m: np.ndarray = field(repr=False)
    station_pilot_m: np.ndarray = field(repr=False)
    speed_mps: np.ndarray = field(repr=False)
    psa: np.ndarray = field(repr=False)
    cga: np.ndarray = field(repr=False)
    psa_weighted: np.ndarray = field(repr=False)
    summary: dict = field(default_factory=dict)


def reduce_run(spec: RunSpec, result, exc, ac, band=DEFAULT_BAND_HZ, last_station_m: float | None = None) -> RunResponse:
    """Band-limit and weight the accelerations of a :class:`mbs.simulate.RunResult`, place them on stations.

    ``last_station_m`` (the profile's end [m]) adds :func:`run_extent`'s description to the summary."""
    from psd_reference.comfort import ride_comfort, weight_signal

    fs = 1.0 / result.settings["output_dt_s"]
    x_cg = exc.x_start + result.s
    psa_raw, cga_raw = result.series["PSA"], result.series["CGA"]
    psa, cga = band_limit(psa_raw, fs, band), band_limit(cga_raw, fs, band)
    aw = weight_signal(psa_raw, fs, "iir")
    ride = ride_comfort(psa_raw, fs).as_dict() if result.t.size > fs else {}
    st = result.settings
    summary = {"name": spec.name, "kind": spec.kind, "mass_case": st.get("mass_case"), "engine": st.get("engine"),
               "mode": st.get("mode"), "step_s": st.get("step_s"), "output_dt_s": st.get("output_dt_s"),
               "speed_kmh": spec.speed_kmh, "start_station_m": spec.station_m,
               "speed_range_kmh": [float(result.v.min() / KMH), float(result.v.max() / KMH)],
               **(run_extent(spec, ac, float(result.t[-1]), float(result.v[0]), float(result.v[-1]), last_station_m)
                  if last_station_m is not None else {}),
               "duration_s": float(result.t[-1]), "cg_travel_m": float(result.s[-1]),
               "cg_stations_m": [float(x_cg[0]), float(x_cg[-1])],
               "pilot_stations_m": [float(x_cg[0] + ac.xp), float(x_cg[-1] + ac.xp)],
               "psa_peak_g": float(np.max(np.abs(psa)) / G), "cga_peak_g": float(np.max(np.abs(cga)) / G),
               "psa_ride_iso2631": ride, "liftoff_events": result.liftoff_total,
               "timing": {k: round(float(v), 4) for k, v in result.timing.items()}}
    return RunResponse(spec=spec, t=result.t, station_cg_m=x_cg, station_pilot_m=x_cg + ac.xp, speed_mps=result.v,
                       psa=psa, cga=cga, psa_weighted=aw, summary=summary)


# ---------------------------------------------------------------------------------------------------------
# grouping helpers

def _group_argmax(group, values, n: int) -> np.ndarray:
    """Per group 0..n-1 the index (into ``values``) of its largest finite value; -1 for an empty group.

    On a tie the last index holding the group's maximum. One compiled pass
    (:func:`mbs.studies._group_kernel.group_argmax_kernel`; the bump analysis gives it millions of values
    per line: a sort of them took seconds, two ``ufunc.at`` passes a few tenths, this pass hundredths).
    """
    from ._group_kernel import group_argmax_kernel

    group = np.ascontiguousarray(np.asarray(group), dtype=np.int64).ravel()
    values = np.ascontiguousarray(np.asarray(values, dtype=float)).ravel()
    out = np.full(n, -1, dtype=np.int64)
    group_argmax_kernel(group, values, int(n), out)
    return out


def _take(values, idx) -> np.ndarray:
    """values[idx] with NaN where idx is -1."""
    values = np.asarray(values, dtype=float)
    return np.where(idx >= 0, values[np.maximum(idx, 0)], np.nan)


def section_index(station_m, edges_m) -> np.ndarray:
    """Section of each station: k for edges[k] <= x < edges[k+1] (the last section includes its end), -1 outside."""
    x = np.asarray(station_m, dtype=float)
    n = edges_m.size - 1
    k = np.searchsorted(edges_m, x, side="right") - 1
    k = np.where(np.isclose(x, edges_m[-1], rtol=0, atol=1e-9 * max(1.0, abs(edges_m[-1]))), n - 1, k)
    return np.where((k >= 0) & (k < n) & np.isfinite(x), k, -1)


def station_index(station_m, x0: float, dx: float, nst: int) -> np.ndarray:
    """Nearest profile station of each position (bins of width dx centred on the stations), -1 outside."""
    b = np.rint((np.asarray(station_m, dtype=float) - x0) / dx)
    b = np.where(np.isfinite(b), b, -1).astype(np.int64)
    return np.where((b >= 0) & (b < nst), b, -1)


def _signed_extreme_per_bin(bins, values, n: int) -> np.ndarray:
    """The sample of largest |value| in each bin, with its sign; NaN for an empty bin."""
    return _take(values, _group_argmax(bins, np.abs(values), n))


def _onsets(flag) -> np.ndarray:
    """Indices where a boolean record turns True (an onset at the first sample counts)."""
    f = np.asarray(flag, dtype=bool)
    return np.flatnonzero(f & ~np.r_[False, f[:-1]])


# ---------------------------------------------------------------------------------------------------------
# the assessment

@dataclass(frozen=True)
class AssessResult:
    """An assessment of one profile: sections, stations, runs, indices, criteria, assumptions.

    Attributes
    ----------
    sections : dict name -> ndarray or list
        One entry per section (:data:`SECTION_COLUMNS` order, see :meth:`section_columns`): limits [m],
        IRI [m/km], straightedge maxima [mm], BBI, H/L, governing bump, worst PSA / CGA peak [g] and PSA
        a_w [m/s^2] over the runs with the run that gave each, 0.4 g excursions, governing criterion.
    stations : dict name -> ndarray
        Every profile station: elevations [m], the section's IRI, straightedge deviations [mm] and bump
        values located there, each run's band-limited PSA and CGA [g] (the sample of largest magnitude
        placed at that station), their envelopes over the runs.
    runs : tuple of dict
        Summary of each replay (:class:`RunResponse` ``summary``).
    profile_info, indices, criteria : dict
        The profile (file, stations, length, spacing, track, processing), the index results' summaries, the
        criteria applied (limits and sources).
    assumptions : tuple of str
        Tyre model, band, aircraft, preprocessing, station reference, section rule (written in report.md).
    ranking : tuple of dict
        Every section, worst first (:meth:`worst`).
    timing : dict
        Wall times [s] of the steps.
    """

    sections: dict
    stations: dict
    runs: tuple
    profile_info: dict
    indices: dict
    criteria: dict
    assumptions: tuple
    ranking: tuple
    timing: dict

    @property
    def n_sections(self) -> int:
        return int(np.asarray(self.sections["start_m"]).size)

    def section_label(self, i: int) -> str:
        """``start-end m``, with ``(remainder, L m)`` for the shorter last section (:func:`section_edges`)."""
        start, end = float(self.sections["start_m"][i]), float(self.sections["end_m"][i])
        rem = self.profile_info.get("remainder_m", 0.0) > 0 and i == self.n_sections - 1
        return f"{start:g}-{end:g} m" + (f" (remainder, {end - start:g} m)" if rem else "")

    def worst(self, n: int = DEFAULT_RANKED) -> list:
        """The ``n`` worst sections: governing ratio (largest value / limit over the criteria) first."""
        return list(self.ranking[:n])

    def summary(self, n_ranked: int = DEFAULT_RANKED) -> dict:
        """JSON-ready summary: profile, sections, criteria, runs, indices, worst sections, timing."""
        return {"profile": self.profile_info, "n_sections": self.n_sections,
                "segment_m": self.profile_info["segment_m"], "remainder_m": self.profile_info["remainder_m"],
                "criteria": self.criteria, "runs": list(self.runs), "indices": self.indices,
                "worst_sections": self.worst(n_ranked),
                "sections_failing": {c: int(sum(1 for r in self.ranking if any(f["criterion"] == c
                                                                               for f in r["fails"])))
                                     for c in self.criteria["applied"]},
                "assumptions": list(self.assumptions), "timing": self.timing}

    def report_markdown(self, n_ranked: int = DEFAULT_RANKED) -> str:
        """report.md: the worst sections ranked with the criteria they fail and in which run; assumptions."""
        return _report(self, n_ranked)


#: the columns of sections.csv, in order (the first 13 are those of issue 14)
SECTION_COLUMNS = ("start_m", "end_m", "iri_m_per_km", "straightedge_max_mm", "bbi_max", "psa_peak_g",
                   "cga_peak_g", "psa_aw", "exceed_04g", "psa_peak_run", "cga_peak_run", "psa_aw_run",
                   "exceed_04g_run", "straightedge_faa_max_mm", "straightedge_user_max_mm", "bump_h_over_l_max",
                   "bump_height_mm", "bump_length_m", "bump_station_m", "governing_criterion", "governing_ratio",
                   "length_m")


def section_edges(first_station_m: float, last_station_m: float, segment_m: float, dx_m: float = 0.0) -> np.ndarray:
    """Section limits [m]: complete ``segment_m`` sections from the first station, then the remainder.

    Every station belongs to a section: when the profile's length is not a whole number of sections, the
    remainder (shorter than ``segment_m``) is a section of its own, ending at the last station (its
    indices and responses are those of its own stations). The rule is ``profile iri``'s
    (:func:`profiles.indices.segment_bounds`, :data:`profiles.indices.SEGMENT_RULE`); ``dx_m`` is the
    station spacing its tolerance is relative to.
    """
    return indices.segment_bounds(first_station_m, last_station_m, segment_m, dx_m)[0]


def check_inputs(profile: Profile, segment_m, runs, track: int, straightedge_user=None) -> tuple:
    """Check an assessment's inputs against the profile before anything is computed.

    Returns
    -------
    (segment_m, n_complete_sections)

    Raises
    ------
    AssessInputError, profiles.indices.IndexLengthError
        A non-positive segment, a profile shorter than a segment or than a straightedge, a start or
        touchdown station outside the profile, a track that does not exist, a track count other than 1 or 3.
    """
    x0, x1 = float(profile.x[0]), float(profile.x[-1])
    length = x1 - x0
    seg = float(segment_m)  # checked by check_options
    if length < seg * (1 - 1e-12):
        raise indices.IndexLengthError(f"profile: {length:g} m long; a {seg:g} m segment needs a profile at "
                                       f"least {seg:g} m long")
    if profile.ntracks not in (1, 3):
        raise AssessInputError(f"profile: a replayed profile needs 1 track (used by every wheel) or 3 (nose, "
                               f"right, left), got {profile.ntracks}")
    if not (isinstance(track, (int, np.integer)) and 0 <= track < profile.ntracks):
        raise AssessInputError(f"track: the profile has {profile.ntracks} track(s) (0-based), got {track!r}")
    for name in STRAIGHTEDGE_PRESETS:
        p = indices.STRAIGHTEDGE_PRESETS[name]
        if p.length_m > length:
            raise indices.IndexLengthError(f"profile: {length:g} m long; the {name.upper()} straightedge needs "
                                           f"{p.length_m:g} m")
    if straightedge_user is not None:
        ls = straightedge_user[0]  # positive: checked by check_options
        if ls > min(length, indices.BUMP_MAX_LENGTH_M) * (1 + 1e-12):
            raise indices.IndexLengthError(f"straightedge: a {ls:g} m straightedge is longer than "
                                           f"{'the profile' if length < 120 else '120 m'} "
                                           f"({min(length, indices.BUMP_MAX_LENGTH_M):g} m)")
        if ls < 2 * profile.dx * (1 - 1e-9):
            raise indices.IndexLengthError(f"straightedge: a {ls:g} m straightedge is shorter than two station "
                                           f"spacings ({2 * profile.dx:g} m)")
    for r in runs:
        if r.station_m is not None and not (x0 - 1e-9 <= r.station_m <= x1 + 1e-9):
            what = "start station" if r.kind == "takeoff" else "touchdown station"
            raise AssessInputError(f"{what} {r.station_m:g} m is outside the profile ({x0:g} to {x1:g} m)")
    return seg, indices.segment_bounds(x0, x1, seg, profile.dx)[1]


def _section_iri(x, z, seg, nsec, x0, method: str = indices.DEFAULT_IRI_METHOD):
    """IRI of every section [m/km] and the IRI result: :func:`profiles.indices.iri`'s segments, the remainder
    (a segment of its own by the one rule, :data:`profiles.indices.SEGMENT_RULE`) last."""
    res = indices.iri(x, z, seg, method=method)
    values = res.segments()[2]
    out = np.full(nsec, np.nan)
    k = min(nsec, values.size)
    out[:k] = values[:k]
    return out, res


def profile_indices(profile: Profile, edges_m, track: int = 0, mode: str = DEFAULT_STRAIGHTEDGE_MODE,
                    bump_criteria="boeing", straightedge_user=None,
                    iri_method: str = indices.DEFAULT_IRI_METHOD) -> tuple:
    """Indices of one track, per section (by the station where each deviation is) and per station.

    ``bump_criteria``: as :func:`profiles.indices.bump_analysis` (default the shipped Boeing curve, None: no
    BBI); ``iri_method``: as :func:`profiles.indices.iri`.

    Returns
    -------
    (sections, stations, summaries) : dicts of columns and of JSON-ready index summaries.
    """
    x = np.asarray(profile.x, dtype=float)
    z = np.asarray(profile.tracks[track], dtype=float)
    nsec, nst, x0, dx = edges_m.size - 1, x.size, float(x[0]), profile.dx
    sec, st, summ = {}, {}, {}
    iri_sec, iri_res = _section_iri(x, z, edges_m[1] - edges_m[0], nsec, x0, iri_method)
    sec["iri_m_per_km"] = iri_sec
    k_station = section_index(x, edges_m)
    st["iri_m_per_km"] = np.where(k_station >= 0, iri_sec[np.maximum(k_station, 0)], np.nan)
    summ["iri"] = {k: v for k, v in iri_res.as_dict().items() if k not in ("start_m", "end_m", "iri_m_per_km")}
    sec_col = {"icao": "straightedge_max_mm", "faa": "straightedge_faa_max_mm", "user": "straightedge_user_max_mm"}
    stations_col = {"icao": "straightedge_icao_mm", "faa": "straightedge_faa_mm", "user": "straightedge_user_mm"}
    todo = [(name, {"preset": name}) for name in STRAIGHTEDGE_PRESETS]
    if straightedge_user is not None:
        todo.append(("user", {"length_m": straightedge_user[0], "limit_m": straightedge_user[1]}))
    for name, kw in todo:
        res = indices.straightedge(x, z, mode=mode, **kw)
        dev_mm = 1e3 * np.abs(res.deviation_m)
        sec[sec_col[name]] = _take(dev_mm, _group_argmax(section_index(res.location_m, edges_m), dev_mm, nsec))
        st[stations_col[name]] = _take(dev_mm, _group_argmax(station_index(res.location_m, x0, dx, nst), dev_mm, nst))
        d = res.as_dict()
        d["n_exceedances"] = len(d["exceedances"])
        d["exceedances"] = d["exceedances"][:200]  # the full list is in stations.csv, station by station
        summ[f"straightedge_{name}"] = d
    if straightedge_user is None:
        sec[sec_col["user"]] = np.full(nsec, np.nan)
    bump = indices.bump_analysis(x, z, bump_criteria)
    loc = bump.location_m.ravel()
    H = bump.height_m.ravel()
    L = bump.bump_length_m.ravel()
    with np.errstate(divide="ignore", invalid="ignore"):
        # a bump shorter than one station spacing is not resolved (the geometric lengths end between
        # stations, so L can be a fraction of a spacing): no H/L for it
        hl = np.where(L >= dx * (1 - 1e-9), H / L, np.nan)
    ks, kb = section_index(loc, edges_m), station_index(loc, x0, dx, nst)
    i_hl = _group_argmax(ks, hl, nsec)
    sec["bump_h_over_l_max"] = _take(hl, i_hl)
    st["bump_h_over_l"] = _take(hl, _group_argmax(kb, hl, nst))
    if bump.bbi is not None:
        bbi = bump.bbi.ravel()
        i_gov = _group_argmax(ks, bbi, nsec)
        sec["bbi_max"] = _take(bbi, i_gov)
        st["bump_bbi"] = _take(bbi, _group_argmax(kb, bbi, nst))
    else:
        i_gov = i_hl
        sec["bbi_max"] = np.full(nsec, np.nan)
        st["bump_bbi"] = np.full(nst, np.nan)
    sec["bump_height_mm"] = 1e3 * _take(H, i_gov)
    sec["bump_length_m"] = _take(L, i_gov)
    sec["bump_station_m"] = _take(loc, i_gov)
    summ["bump"] = bump.as_dict()
    return sec, st, summ


def run_sections(resp: RunResponse, edges_m, x0: float, dx: float, nst: int) -> dict:
    """Per section and per station values of one replay (see :class:`AssessResult`)."""
    nsec = edges_m.size - 1
    out = {}
    for name, a, xs in (("psa", resp.psa, resp.station_pilot_m), ("cga", resp.cga, resp.station_cg_m)):
        k = section_index(xs, edges_m)
        out[f"{name}_peak_g"] = _take(np.abs(a) / G, _group_argmax(k, np.abs(a), nsec))
        out[f"{name}_station_g"] = _signed_extreme_per_bin(station_index(xs, x0, dx, nst), a / G, nst)
        on = _onsets(np.abs(a) > CRITERION_G * G)
        out[f"{name}_exceed"] = np.bincount(k[on][k[on] >= 0], minlength=nsec)
        out[f"{name}_k"] = k
    k = out.pop("psa_k")
    out.pop("cga_k")
    inside = k >= 0
    n = np.bincount(k[inside], minlength=nsec)
    ss = np.bincount(k[inside], weights=resp.psa_weighted[inside] ** 2, minlength=nsec)
    with np.errstate(invalid="ignore", divide="ignore"):
        out["psa_aw"] = np.where(n > 0, np.sqrt(ss / np.maximum(n, 1)), np.nan)
    out["exceed_04g"] = (out.pop("psa_exceed") + out.pop("cga_exceed")).astype(float)
    # a section the run never reached has no count
    covered = (np.bincount(k[inside], minlength=nsec) > 0)
    out["exceed_04g"] = np.where(covered, out["exceed_04g"], np.nan)
    return out


def _worst_over_runs(per_run: dict, names, key: str):
    """Largest value of ``key`` over the runs per section (NaN-aware) and the run that gave it."""
    stack = np.vstack([per_run[r][key] for r in names])
    finite = np.isfinite(stack)
    filled = np.where(finite, stack, -np.inf)
    j = np.argmax(filled, axis=0)
    any_ok = finite.any(axis=0)
    value = np.where(any_ok, filled[j, np.arange(stack.shape[1])], np.nan)
    run = [names[jj] if ok else "" for jj, ok in zip(j, any_ok)]
    return value, run


def _rank(sections: dict, criteria: dict) -> tuple:
    """Every section, worst first: its ratios to each applied criterion, failures (ratio > 1) and runs."""
    nsec = np.asarray(sections["start_m"]).size
    rows = []
    for i in range(nsec):
        ratios, fails = [], []
        for c in criteria["applied"]:
            spec = criteria["limits"][c]
            value = float(sections[spec["column"]][i])
            if not math.isfinite(value):
                continue
            ratio = value / spec["limit"]
            run = sections[spec["run_column"]][i] if spec.get("run_column") else None
            item = {"criterion": c, "value": value, "limit": spec["limit"], "unit": spec["unit"],
                    "ratio": ratio, "run": run}
            ratios.append(item)
            if ratio > 1.0:
                fails.append(item)
        ratios.sort(key=lambda r: -r["ratio"])
        gov = ratios[0] if ratios else None
        rows.append({"section": i, "start_m": float(sections["start_m"][i]), "end_m": float(sections["end_m"][i]),
                     "length_m": float(sections["end_m"][i] - sections["start_m"][i]), "governing": gov, "governing_ratio": gov["ratio"] if gov else float("nan"),
                     "fails": sorted(fails, key=lambda r: -r["ratio"])})
    rows.sort(key=lambda r: -(r["governing_ratio"] if math.isfinite(r["governing_ratio"]) else -np.inf))
    for rank, r in enumerate(rows, 1):
        r["rank"] = rank
    return tuple(rows)


def assess(profile: Profile, *, segment_m: float = DEFAULT_SEGMENT_M, speeds_kmh=DEFAULT_SPEEDS_KMH,
           takeoff: bool = False, landing: bool = False, start_station_m: float | None = None,
           touchdown_station_m: float | None = None, aircraft=None, engine: str = "fast",
           bump_criteria="boeing", highpass_m: float | None = DEFAULT_HIGHPASS_M, contact_length_m: float | None = None,
           track: int = 0, straightedge_mode: str = DEFAULT_STRAIGHTEDGE_MODE, straightedge_user=None,
           iri_limit_m_per_km: float | None = None, band=DEFAULT_BAND_HZ, keep_responses: bool = False,
           progress=None, iri_method: str = indices.DEFAULT_IRI_METHOD, criteria=DEFAULT_CRITERIA) -> AssessResult:
    """Indices and aircraft replays of a profile, reduced per runway section and per station.

    Parameters
    ----------
    profile : Profile
        The profile as read [m]: 1 track (every wheel) or 3 (nose, right, left).
    segment_m : float
        Section length [m]; complete sections from the first station, then the remainder (shorter) as a
        section of its own (:func:`section_edges`).
    speeds_kmh : sequence of float
        Constant replay speeds [km/h] (at least one).
    takeoff, landing : bool
        Also replay a takeoff roll from brake release at ``start_station_m`` and a landing roll from
        touchdown at ``touchdown_station_m`` (default: the first station; the main gear's station).
    aircraft : psd_reference.aircraft.Aircraft, optional
        The aircraft, loaded, at any mass case of its file: the runs use its taxi, takeoff and landing
        cases (:meth:`~psd_reference.aircraft.Aircraft.at_mass_case`); default the built-in B737-800.
    engine : {"fast", "exudyn"}
        Time-domain engine (SPEC section 12).
    bump_criteria : "boeing", profiles.indices.BumpCriteria or None
        Acceptable bump height curve: default the shipped Boeing acceptable limit reconstructed from ProFAA
        3.1.0 results (:func:`profiles.indices.boeing_bump_criteria`), or a user's; None: no BBI (H/L instead).
    iri_method : {"astm", "exact"}
        IRI algorithm (:func:`profiles.indices.iri`; default the ASTM E1926 reference algorithm).
    highpass_m : float or None
        Replay high-pass cutoff wavelength [m] (None or 0: detrend only).
    contact_length_m : float, optional
        Tyre enveloping length [m] (default point contact).
    track : int
        Track the indices are computed on.
    straightedge_mode : str
        :data:`profiles.indices.STRAIGHTEDGE_MODES` (default ``physical``).
    straightedge_user : (length_m, limit_m), optional
        An extra straightedge [m], [m].
    iri_limit_m_per_km : float, optional
        IRI limit that makes a section fail; default none (IRI is reported, not judged). It joins a named
        criteria set; an explicit list must name ``iri``.
    criteria : str or sequence of str
        The criteria the ranking and the verdict use (:mod:`mbs.studies.criteria`): ``"in-service"``
        (default: BBI, PSA and CGA 0.4 g, an IRI limit if given), ``"construction"`` (the ICAO and FAA
        straightedges, tolerances for new surfaces), or criterion names (``"bbi,icao"``). The other indices
        are computed and reported, not judged.
    band : (fmin, fmax)
        Band of the acceleration peaks [Hz] (default the PEM's 0.1-30 Hz).
    keep_responses : bool
        Keep the :class:`RunResponse` objects in ``indices["_responses"]`` (tests).
    progress : callable(str), optional
        Called with one line per step.

    Returns
    -------
    AssessResult

    Raises
    ------
    profiles.errors.InputError
        Bad input (checked before anything is computed, see :func:`check_inputs`).
    mbs.simulate.SimulationError
        A replay that failed.
    """
    from psd_reference.aircraft import study_aircraft

    from .. import simulate
    from ..gear import gear_laws

    say = progress or (lambda msg: None)
    aircraft = study_aircraft(aircraft)
    t_all = time.perf_counter()
    check_options(speeds_kmh=speeds_kmh, takeoff=takeoff, landing=landing, start_station_m=start_station_m,
                  touchdown_station_m=touchdown_station_m, segment_m=segment_m, highpass_m=highpass_m,
                  contact_length_m=contact_length_m, straightedge_mode=straightedge_mode,
                  straightedge_user=straightedge_user, iri_limit_m_per_km=iri_limit_m_per_km, engine=engine)
    bump_criteria = indices.resolve_bump_criteria(bump_criteria)
    chosen = resolve_criteria(criteria, CriteriaContext(straightedge_mode, bump_criteria, straightedge_user,
                                                        iri_limit_m_per_km))
    x = np.asarray(profile.x, dtype=float)
    x0, x1, dx, nst = float(x[0]), float(x[-1]), profile.dx, x.size
    runs = plan_runs(speeds_kmh, takeoff, landing, start_station_m, touchdown_station_m, x0)
    seg, n_complete = check_inputs(profile, segment_m, runs, track, straightedge_user)
    acs = {case: aircraft.at_mass_case(case) for case in sorted({r.mass_case for r in runs})}
    ac_taxi = aircraft.at_mass_case("taxi")
    edges = section_edges(x0, x1, seg, dx)  # the remainder, if any, is the last section
    nsec = edges.size - 1
    remainder = float(edges[-1] - edges[-2]) if nsec > n_complete else 0.0
    replay = replay_profile(profile, highpass_m, *replay_extension(ac_taxi))
    timing = {}

    t0 = time.perf_counter()
    sec, st, summ = profile_indices(profile, edges, track, straightedge_mode, bump_criteria, straightedge_user,
                                    iri_method)
    timing["indices_s"] = time.perf_counter() - t0
    say(f"indices: {n_complete} sections of {seg:g} m" + (f" + the remainder ({remainder:g} m)" if remainder else "")
        + f" ({timing['indices_s']:.1f} s)")

    laws = gear_laws(ac_taxi)  # calibrated at the file's taxi mass whatever the mass case (SPEC section 5)
    per_run, responses, run_summaries = {}, [], []
    t0 = time.perf_counter()
    for spec in runs:
        ac = acs[spec.mass_case]
        sc, exc = replay_setup(ac, spec, replay, x1, contact_length_m)
        tr = time.perf_counter()
        result = simulate.run(ac, sc, exc, mode=NONLINEAR, laws=laws, engine=engine)
        resp = reduce_run(spec, result, exc, ac, band, last_station_m=x1)
        per_run[spec.name] = run_sections(resp, edges, x0, dx, nst)
        run_summaries.append(resp.summary)
        if keep_responses:
            responses.append(resp)
        say(f"{spec.name}: {resp.summary['duration_s']:.1f} s simulated ({engine}), {resp.summary['analysed']}; "
            f"PSA peak {resp.summary['psa_peak_g']:.3f} g ({time.perf_counter() - tr:.1f} s)")
        del result
    timing["replays_s"] = time.perf_counter() - t0

    names = [r.name for r in runs]
    sections = {"start_m": edges[:-1].copy(), "end_m": edges[1:].copy(), **sec, "length_m": np.diff(edges)}
    for key, run_key in (("psa_peak_g", "psa_peak_run"), ("cga_peak_g", "cga_peak_run"), ("psa_aw", "psa_aw_run"),
                         ("exceed_04g", "exceed_04g_run")):
        sections[key], sections[run_key] = _worst_over_runs(per_run, names, key)
    # no run "gave" a count of zero excursions
    sections["exceed_04g_run"] = [r if v > 0 else "" for r, v in zip(sections["exceed_04g_run"], sections["exceed_04g"])]
    criteria = chosen
    ranking = _rank(sections, criteria)
    for r in ranking:
        r["remainder"] = bool(remainder) and r["section"] == nsec - 1
    gov = {r["section"]: r["governing"] for r in ranking}
    sections["governing_criterion"] = [gov[i]["criterion"] if gov[i] else "" for i in range(nsec)]
    sections["governing_ratio"] = np.array([gov[i]["ratio"] if gov[i] else np.nan for i in range(nsec)])

    z_replay = np.asarray(replay.tracks[track])
    n_up = round((x0 - replay.x[0]) / dx)
    stations = {"station_m": x.copy(), "elevation_m": np.asarray(profile.tracks[track], dtype=float).copy(),
                "elevation_replay_m": z_replay[n_up:n_up + nst].copy(), **st}
    for key in ("psa", "cga"):
        cols = []
        for name in names:
            stations[f"{key}_g_{name}"] = per_run[name][f"{key}_station_g"]
            cols.append(stations[f"{key}_g_{name}"])
        stack = np.vstack(cols)
        any_run = np.isfinite(stack).any(axis=0)  # nanmax of an all-NaN column warns: mask it
        stations[f"{key}_max_g"] = np.where(any_run, np.max(np.where(np.isfinite(stack), stack, -np.inf), axis=0),
                                            np.nan)
        stations[f"{key}_min_g"] = np.where(any_run, np.min(np.where(np.isfinite(stack), stack, np.inf), axis=0),
                                            np.nan)

    length = x1 - x0
    prov = profile.provenance
    profile_info = {"file": prov.get("source"), "stations": int(nst), "from_m": x0, "to_m": x1,
                    "length_m": length, "dx_m": dx, "tracks": profile.ntracks, "index_track": int(track),
                    "segment_m": seg, "complete_sections": int(n_complete), "remainder_m": remainder,
                    "remainder_rule": REMAINDER_RULE,
                    "processing_as_read": prov.get("processing", []),
                    "replay_processing": replay.provenance.get("processing", [])[len(prov.get("processing", [])):]}
    summ["straightedge_mode"] = straightedge_mode
    if keep_responses:
        summ["_responses"] = responses
    assumptions = _assumptions(ac_taxi, acs, engine, band, contact_length_m, highpass_m, replay,
                               profile_info, straightedge_mode, bump_criteria, iri_definition=summ["iri"]["definition"])
    timing["total_s"] = time.perf_counter() - t_all
    return AssessResult(sections=sections, stations=stations, runs=tuple(run_summaries), profile_info=profile_info,
                        indices=summ, criteria=criteria, assumptions=tuple(assumptions), ranking=ranking,
                        timing={k: round(v, 3) for k, v in timing.items()})


def _rolls_sentence(acs: dict) -> str:
    """The takeoff and landing rolls the replays used, from the aircraft file's [rolls] and [aero] (SPEC section 9).

    ``acs`` maps mass case -> aircraft as the replays loaded it; a roll not replayed is not described.
    """
    from psd_reference.nonstationary import roll

    from ..scenarios import LANDING_END_SPEED

    parts = []
    if "takeoff" in acs:
        run = roll("takeoff", acs["takeoff"])
        parts.append(f"Takeoff: from rest with the main gear at the start station, +{run.accel_mps2:g} m/s^2, lift "
                     f"CL {run.lift_coefficient:g}, to {run.length_m:g} m.")
    if "landing" in acs:
        run = roll("landing", acs["landing"])
        parts.append(f"Landing: from {run.v0_mps / KMH:.0f} km/h with the main gear at the touchdown station, "
                     f"{run.accel_mps2:g} m/s^2, CL {run.lift_coefficient:g}, starting in static equilibrium under "
                     f"that lift (no sink rate, no touchdown impact), to {LANDING_END_SPEED:g} m/s.")
    if not parts:
        return "Rolls: none replayed (constant-speed taxi runs only)."
    name = next(iter(acs.values())).name
    return (" ".join(parts) + f" The rolls and lift coefficients are {name}'s aircraft file's [rolls] and [aero] "
            "(b737-800: the rolls of Hou et al. 2023, Appl. Sci. 13, 7386; its lift coefficients are taxisim's "
            f"assumption). A roll is cut when the mains are {RUN_OUT_M:g} m past the last station: on a profile "
            "shorter than the roll only its first part is analysed, and Runs above gives the speeds covered and "
            "the cut.")


def _assumptions(ac, acs, engine, band, contact_length_m, highpass_m, replay, info, mode, criteria,
                 iri_definition) -> list:
    masses = ", ".join(f"{case} {a.Ms:,.0f} kg" for case, a in sorted(acs.items()))
    steps = replay.provenance.get("processing", [])
    ext = steps[-1] if steps else {}
    return [
        f"Aircraft: {ac.name} from {ac.source_label} (mass cases used: {masses}); nonlinear "
        f"gear laws (struts that never pull on their spring, tyres that leave the ground; calibrated from the "
        f"file's strut and tyre values at its taxi mass); engine `{engine}` "
        + ("(compiled RK4, small-angle geometry, the same equations as the Exudyn model)." if engine == "fast"
           else "(Exudyn multibody model of record)."),
        "Tyre model: " + (f"enveloping, a moving average of each track over {contact_length_m:g} m."
                          if contact_length_m else "point contact (no enveloping)."),
        (f"Accelerations: PSA at the pilot station ({ac.xp:g} m ahead of the CG) and CGA at the CG, band-limited "
        f"zero-phase to {band[0]:g}-{band[1]:g} Hz (FFT brick wall of the record mirrored at its end, as `peak` "
        f"of `taxisim run`); criterion +/-{CRITERION_G:g} g (NASA's cockpit criterion, Hall & Morris 1965, applied at "
        "the pilot station and the CG: docs/INDICES.md section 6). PSA a_w: ISO 2631-1 Wk-weighted (causal IIR) raw PSA, rms "
        "over the time the pilot station is in the section."),
        ("Stations: a response is placed at the station of the point where it is measured (PSA at the pilot "
        "station, CGA at the CG), so the response to a bump under the main gear appears "
        f"{ac.e + ac.xp:g} m (PSA) or {ac.e:g} m (CGA) past it, under the nose gear {ac.xp - ac.d:g} m past "
        f"(PSA) or {ac.d:g} m before it (CGA)."),
        "Replay preprocessing (as `taxisim run`): every track detrended (least-squares line)"
        + (f" and high-passed at {highpass_m:g} m (4th-order Butterworth, zero phase)" if highpass_m else "")
        + f"; no taper and no measured metre lost: the profile is extended by {ext.get('length_m', 0):g} m of "
        f"straight line at each end (the end grade over {GRADE_FIT_M:g} m) before filtering, so the filter's "
        "edge transients fall on the extensions, whose outer ends are then made level. Taxi runs start with "
        "every wheel on the level start of the run-up in static equilibrium (the exact steady state at constant "
        f"speed), settle over the run-up, and end with the mains {RUN_OUT_M:g} m past the last station.",
        _rolls_sentence(acs),
        f"Indices on track {info['index_track']} of the profile as read"
        + (f" (processing: {', '.join(s.get('step', '?') for s in info['processing_as_read'])})"
           if info["processing_as_read"] else "")
        + f": {iri_definition}; straightedges in `{mode}` mode (docs/INDICES.md section 2), a deviation counted "
        "in the section where it is; Boeing bump index BBI = H / H_acceptable(L), per station and per section "
        "(largest), "
        + (f"against the {criteria.source}"
           + ("" if criteria.source == indices.BOEING_CURVE_SOURCE else
              (" (interpolated linearly in L" if criteria.interpolation == "linear" else " (interpolated log-log")
              + f" between its points, {criteria.length_m[0]:g}-{criteria.length_m[-1]:g} m)")
           + "; no BBI for a bump length outside the curve" if criteria is not None else
           "not computed (--bump-criteria none): heights H and lengths L only, H/L (bumps at least one station "
           "spacing long) reported instead")
        + ".",
        (f"Sections: complete {info['segment_m']:g} m sections from the first station ({info['from_m']:g} m)"
         + (f"; the remainder, {info['to_m'] - info['remainder_m']:g}-{info['to_m']:g} m ({info['remainder_m']:g} m), "
            "is a shorter section of its own, ranked like the others on its own stations (its IRI is the "
            "average over its own length)" if info["remainder_m"] > 0 else
            f"; the profile is {info['complete_sections']} whole sections long, no remainder")
         + "."),
    ]


def _fmt(v, nd=3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{nd}g}"


def _report(res: AssessResult, n_ranked: int) -> str:
    info = res.profile_info
    lines = [f"# Runway assessment: {info['file']}", "",
             f"{info['length_m']:g} m ({info['from_m']:g} to {info['to_m']:g} m, {info['stations']} stations at "
             f"{info['dx_m']:g} m), {info['complete_sections']} sections of {info['segment_m']:g} m"
             + (f" and the remainder {info['to_m'] - info['remainder_m']:g}-{info['to_m']:g} m "
                f"({info['remainder_m']:g} m), a shorter section with its own row" if info["remainder_m"] > 0 else "")
             + f": every station is in a section ({res.n_sections} rows).", "",
             "Runs: " + "; ".join(f"`{r['name']}` ({r['mass_case']} mass, {r['analysed']}; PSA peak "
                                  f"{r['psa_peak_g']:.3f} g, CGA peak {r['cga_peak_g']:.3f} g)" for r in res.runs)
             + ".", ""]
    crit = res.criteria
    chosen = (f"the {crit['set']} set" if crit.get("set", "list") != "list"
              else "an explicit list (" + ", ".join(crit.get("keys", [])) + ")")
    lines += ["## Criteria", "",
              f"Criteria chosen: {chosen} (`--criteria`). The ranking and the verdict use these only; a section "
              "fails a criterion when its value exceeds the limit.", "",
              "| criterion | limit | source | sections failing |", "|---|---|---|---|"]
    failing = res.summary(n_ranked)["sections_failing"]
    for c in crit["applied"]:
        spec = crit["limits"][c]
        lines.append(f"| {c} | {spec['limit']:g} {spec['unit']} | {spec['source']} | {failing[c]} |")
    if crit.get("note"):
        lines += ["", crit["note"]]
    if crit.get("reported_not_judged"):
        lines += ["", "Reported, not judged (not chosen): " + ", ".join(crit["reported_not_judged"]) + "."]
    for note in crit["not_applied"]:
        lines.append(f"\nNot applied: {note}.")
    lines += ["", (f"## Worst sections (governing ratio = value / limit, largest first; {min(n_ranked, res.n_sections)}"
                  f" of {res.n_sections})"), "",
              ("| rank | section [m] | governing | fails (value, limit, run) | BBI | IRI [m/km] | ICAO 3 m [mm] | "
              "FAA 12 ft [mm] | PSA peak [g] (run) | CGA peak [g] (run) | PSA a_w [m/s^2] |"),
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    s = res.sections
    for r in res.worst(n_ranked):
        i = r["section"]
        gov = r["governing"]
        gov_txt = f"{gov['criterion']} x{gov['ratio']:.2f}" if gov else "-"
        fails = "; ".join(f"{f['criterion']}: {f['value']:.3g} > {f['limit']:g} {f['unit']}"
                          + (f" ({f['run']})" if f["run"] else "") for f in r["fails"]) or "none"
        where = f"{r['start_m']:g}-{r['end_m']:g}" + (f" (remainder, {r['length_m']:g} m)" if r.get("remainder") else "")
        lines.append(f"| {r['rank']} | {where} | {gov_txt} | {fails} | {_fmt(s['bbi_max'][i])} | "
                     f"{_fmt(s['iri_m_per_km'][i])} | {_fmt(s['straightedge_max_mm'][i])} | "
                     f"{_fmt(s['straightedge_faa_max_mm'][i])} | {_fmt(s['psa_peak_g'][i])} ({s['psa_peak_run'][i]}) | "
                     f"{_fmt(s['cga_peak_g'][i])} ({s['cga_peak_run'][i]}) | {_fmt(s['psa_aw'][i])} |")
    lines += ["", "## Assumptions", ""] + [f"- {a}" for a in res.assumptions]
    lines += ["", ("Files: sections.csv (one row per section, the remainder included; length_m), stations.csv (every index and response against "
                  "station), assess.png (plots against station), summary.json."), ""]
    return "\n".join(lines)
