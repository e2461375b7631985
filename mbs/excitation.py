"""Wheel inputs of a time-domain run: each wheel's track profile at the wheel's current position.

A :class:`WheelExcitation` holds one C1 (cubic-spline) interpolant per profile track and which track each
wheel (n, r, l) rolls on. The aircraft's CG is at runway position ``s`` (``s = 0`` at the scenario's start);
wheel i is at ``x_start + s + x_i`` on the profile, ``x_i = +d`` (nose) or ``-e`` (mains); the mains see
the nose's track (d + e)/v later when the tracks are equal.

Two layouts:

- without a lead-in before the scenario (``lead_in_m=None``, the studies' runs): ``x_start`` puts the main
  wheels on the profile's first station at ``s = 0`` and the profile is tapered in over its first 50 m,
  which the statistics skip (SPEC section 11);
- with a lead-in of ``lead_in_m`` metres before ``s = 0`` (``taxisim run``): the nose wheel is on the
  runway's first station at ``s = 0`` (station 0 of a synthesised profile, the file's first station of a
  replay) and the run-up behind it carries the taper, so every metre of the runway is analysed.
  A replay's run-up is the measured profile point-mirrored about its first station,
  ``z(x0 - u) = 2 z(x0) - z(x0 + u)`` (continuous in value and slope, the same PSD: the aircraft arrives in
  its stationary response, not at rest), tapered in at its far end; a run-out mirrored likewise about the
  last station lets the main wheels reach the last station.

Sources: a profile synthesised on the fly from a PSD preset and a seed (:func:`synthesised`), or a
measured profile replayed (:func:`measured`): one track for every wheel, or one column per wheel track.

References
----------
SPEC.md sections 6 and 11.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import scipy  # submodules load on first use (scipy's lazy loading): the CLI starts without them

from profiles.errors import InputError
from profiles.events import wheel_elevation
from profiles.profile_io import Profile, ProfileLengthError
from profiles.synthesis import DEFAULT_BAND, DEFAULT_DX, DEFAULT_TAPER, cosine_taper, synthesize

#: extra profile beyond the front wheel at the end of a run [m] (room for the last interpolation piece)
LENGTH_MARGIN = 1.0
#: the longest tyre-enveloping (contact) length accepted [m]: a tyre's contact length is well below a
#: metre (the bound of run --tyre-envelope, assess and the load-envelope matrix)
MAX_CONTACT_LENGTH_M = 5.0


class ProfileTooShortError(InputError):
    """The profile does not cover the distance the run needs; the message states both lengths."""


def required_length(ac, distance: float) -> float:
    """Profile length a run of CG travel ``distance`` [m] needs: distance + wheelbase (d + e)."""
    return float(distance) + ac.d + ac.e


def _too_short(distance: float, wheelbase: float, have: float):
    raise ProfileTooShortError(
        f"profile is too short: the run needs {distance + wheelbase:.2f} m of profile (CG travel {distance:.2f} m "
        f"+ wheelbase {wheelbase:.2f} m), the profile gives {have:.2f} m")


@dataclass(frozen=True)
class WheelExcitation:
    """Ground elevation under each wheel as a function of the CG runway position s.

    Attributes
    ----------
    profile : Profile
        The tracks actually used (after any preprocessing), x [m], tracks [m].
    wheel_tracks : (int, int, int)
        Track index of the nose, right-main and left-main wheel.
    wheel_x : (float, float, float)
        Wheel positions relative to the CG, x forward [m].
    x_start : float
        Profile station under the CG at s = 0, minus the CG offset: wheel i is at ``x_start + s + x_i``.
    provenance : dict
        Where the profile came from and what was done to it.
    contact_length : float or None
        Tyre-enveloping length already applied to the tracks [m] (SPEC section 11).
    events : tuple of profiles.events.Event
        Discrete events added to the wheel inputs after all preprocessing of the profile, evaluated in
        closed form at each wheel's station (tyre-enveloped over ``contact_length`` like the profile);
        :func:`with_events`.
    """

    profile: Profile
    wheel_tracks: tuple
    wheel_x: tuple
    x_start: float
    provenance: dict = field(default_factory=dict)
    contact_length: float | None = None
    events: tuple = ()
    _splines: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self):
        if not self._splines:
            splines = tuple(scipy.interpolate.CubicSpline(self.profile.x, tr) for tr in self.profile.tracks)
            object.__setattr__(self, "_splines", splines)

    @property
    def available_distance(self) -> float:
        """CG travel the profile covers [m]."""
        return float(self.profile.x[-1] - (self.x_start + max(self.wheel_x)))

    def check_distance(self, distance: float) -> None:
        """Raise :class:`ProfileTooShortError` if the profile cannot carry a run of CG travel ``distance``."""
        if distance > self.available_distance + 1e-9:
            _too_short(distance, max(self.wheel_x) - min(self.wheel_x), self.profile.length)

    def check_range(self, s_min: float, s_max: float) -> None:
        """Raise :class:`ProfileTooShortError` unless every wheel stays on the profile for s in [s_min, s_max].

        A cubic spline extrapolates without bound: a wheel beyond either end must be an error.
        """
        self.check_distance(s_max)
        rear = float(self.wheel_positions([s_min])[0].min())
        if rear < self.profile.x[0] - 1e-9:
            raise ProfileTooShortError(
                f"profile starts at station {self.profile.x[0]:.2f} m; the run's start (CG at {s_min:.2f} m) puts "
                f"the main wheels at {rear:.2f} m")

    def nose_station(self, s) -> np.ndarray:
        """Profile station under the nose wheel at CG positions s [m] (the runway station of a run)."""
        return self.wheel_positions(s)[:, 0]

    def wheel_positions(self, s) -> np.ndarray:
        """Profile stations of the three wheels at CG positions s, shape (len(s), 3) [m]."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return self.x_start + s[:, None] + np.asarray(self.wheel_x)[None, :]

    def elevation(self, s, derivative: int = 0) -> np.ndarray:
        """Elevation (or its ``derivative``-th derivative along x) under each wheel, shape (len(s), 3):
        the profile's tracks plus the events (:meth:`event_elevation`)."""
        x = self.wheel_positions(s)
        base = np.column_stack([self._splines[j](x[:, i], derivative) for i, j in enumerate(self.wheel_tracks)])
        if self.events:
            base += wheel_elevation(self.events, x, derivative, self.contact_length)
        return base

    def event_elevation(self, s, derivative: int = 0) -> np.ndarray:
        """The events' part alone of :meth:`elevation`, shape (len(s), 3) [m] (zeros without events)."""
        return wheel_elevation(self.events, self.wheel_positions(s), derivative, self.contact_length)

    def time_inputs(self, s, v, a=None):
        """Wheel inputs q [m], q' [m/s] (and q'' [m/s^2] if the acceleration a is given) at CG states s, v."""
        v = np.atleast_1d(np.asarray(v, dtype=float))[:, None]
        q = self.elevation(s)
        slope = self.elevation(s, 1)
        dq = slope * v
        if a is None:
            return q, dq
        a = np.atleast_1d(np.asarray(a, dtype=float))[:, None]
        return q, dq, self.elevation(s, 2) * v * v + slope * a


def _moving_average(profile: Profile, contact_length: float) -> np.ndarray:
    """Each track averaged over a window of length Lc centred on every station (exact for the spline).

    The continuous moving average multiplies the PSD by ``sinc(n Lc)^2`` (SPEC section 11).
    """
    out = []
    half = 0.5 * float(contact_length)
    x0, x1 = float(profile.x[0]), float(profile.x[-1])
    for tr in profile.tracks:
        anti = scipy.interpolate.CubicSpline(profile.x, tr).antiderivative()
        z0, z1 = float(tr[0]), float(tr[-1])

        def integral(u):
            # beyond its ends the profile is held at its end values: the spline's own extrapolation is a
            # cubic that grows without bound over a window reaching past the last station
            inner = anti(np.clip(u, x0, x1))
            return inner + z0 * np.minimum(u - x0, 0.0) + z1 * np.maximum(u - x1, 0.0)

        out.append((integral(profile.x + half) - integral(profile.x - half)) / contact_length)
    return np.array(out)


def _finish(ac, profile: Profile, wheel_tracks, provenance: dict, contact_length,
            x_start: float | None = None) -> WheelExcitation:
    if contact_length:
        if not np.isfinite(contact_length) or contact_length <= 0:
            raise InputError(f"tyre contact length must be positive, got {contact_length!r}")
        profile = profile.replace(tracks=_moving_average(profile, contact_length),
                                  provenance_step={"step": "tyre envelope", "moving_average_m": contact_length})
    if x_start is None:  # the main wheels on the first station at s = 0
        x_start = float(profile.x[0]) + ac.e
    return WheelExcitation(profile=profile, wheel_tracks=tuple(wheel_tracks), wheel_x=tuple(ac.wheel_x),
                           x_start=x_start, provenance=provenance, contact_length=contact_length or None)


def from_profile(ac, profile: Profile, wheel_tracks=None, provenance: dict | None = None,
                 contact_length: float | None = None) -> WheelExcitation:
    """Use a profile as it is (no preprocessing): 3 tracks are (n, r, l), 1 track serves every wheel."""
    if wheel_tracks is None:
        wheel_tracks = (0, 0, 0) if profile.ntracks == 1 else (0, 1, 2)
    if max(wheel_tracks) >= profile.ntracks:
        raise InputError(f"wheel tracks {wheel_tracks} need {max(wheel_tracks) + 1} profile tracks, "
                         f"the profile has {profile.ntracks}")
    prov = {**profile.provenance, "source": "profile"} if provenance is None else provenance
    return _finish(ac, profile, wheel_tracks, prov, contact_length)


def synthesised(ac, model, distance: float, seed=1, dx: float = DEFAULT_DX, band=DEFAULT_BAND,
                coherence: str = "isotropic", amplitudes: str = "random-phase",
                taper_length: float = DEFAULT_TAPER, contact_length: float | None = None,
                lead_in_m: float | None = None) -> WheelExcitation:
    """Synthesise the three wheel tracks (y = 0, +b, -a) for a run of CG travel ``distance`` [m].

    Parameters follow :func:`profiles.synthesis.synthesize` (SPEC section 11 defaults: band 0.01-10
    cycles/m, dx 0.05 m, random-phase amplitudes, isotropic coherence, 50 m cosine taper).

    ``lead_in_m``: None, or the CG travel [m] of a lead-in before s = 0 (0 for a lead-in at rest). Then
    station 0 is under the nose wheel at s = 0 and the profile starts ``max(lead_in_m, taper_length)``
    behind the main wheels' position at s = 0, so the taper lies in the lead-in (or, at rest, behind the
    standing aircraft) and the whole scenario runs on untapered roughness.
    """
    if lead_in_m is not None:
        behind = max(float(lead_in_m), float(taper_length))
        length = max(behind + required_length(ac, distance) + LENGTH_MARGIN, 2.0 * taper_length + LENGTH_MARGIN)
        prof = synthesize(model, ac.wheel_y, length=length, dx=dx, band=band, seed=seed, amplitudes=amplitudes,
                          coherence=coherence, taper_length=taper_length)
        origin = behind + ac.e + ac.d  # profile x of the nose wheel at s = 0
        prof = prof.replace(x=prof.x - origin, provenance_step={
            "step": "stations", "origin": "station 0 under the nose wheel at the scenario's start",
            "lead_in_m": float(lead_in_m)})
        prov = {**prof.provenance, "source": "synthesised"}
        exc = _finish(ac, prof, (0, 1, 2), prov, contact_length, x_start=-ac.d)
        exc.check_range(-float(lead_in_m), distance)
        return exc
    length = required_length(ac, distance) + LENGTH_MARGIN
    length = max(length, 2.0 * taper_length + LENGTH_MARGIN)
    prof = synthesize(model, ac.wheel_y, length=length, dx=dx, band=band, seed=seed, amplitudes=amplitudes,
                      coherence=coherence, taper_length=taper_length)
    prov = {**prof.provenance, "source": "synthesised"}
    exc = _finish(ac, prof, (0, 1, 2), prov, contact_length)
    exc.check_distance(distance)
    return exc


def replay_distance(ac, profile: Profile) -> float:
    """CG travel [m] of a whole replay with a lead-in: the nose wheel from the first station until the main
    wheels reach the last one, ``length + d + e``."""
    return profile.length + ac.d + ac.e


def _point_mirror(z, n_out: int, at_start: bool) -> np.ndarray:
    """``n_out`` values continuing a track beyond one end by the point reflection about that end's sample.

    ``z(x_end + j dx) = 2 z(x_end) - z(x_end - j dx)``: continuous in value and slope, and the same PSD as
    the track. Beyond one profile length the last reflected value is held. Returned in station order.
    """
    z = np.asarray(z, dtype=float)
    if at_start:
        end, inner = z[0], z[1:]
    else:
        end, inner = z[-1], z[-2::-1]
    refl = 2.0 * end - inner[:n_out]
    if refl.size < n_out:
        refl = np.concatenate([refl, np.full(n_out - refl.size, refl[-1] if refl.size else end)])
    return refl[::-1] if at_start else refl


def _with_run_up(ac, prof: Profile, lead_in_m: float, taper_length: float, run_out_m: float = 0.0) -> Profile:
    """A replayed profile with a mirrored, tapered run-up and a mirrored run-out (module docstring)."""
    dx = prof.dx
    back = max(float(lead_in_m), float(taper_length)) + ac.d + ac.e + LENGTH_MARGIN
    fwd = ac.d + ac.e + float(run_out_m) + LENGTH_MARGIN
    nb, nf = int(np.ceil(back / dx)), int(np.ceil(fwd / dx))
    n = prof.x.size
    x = prof.x[0] + dx * np.arange(-nb, n + nf)
    tracks = np.array([np.concatenate([_point_mirror(tr, nb, True), tr, _point_mirror(tr, nf, False)])
                       for tr in prof.tracks])
    tracks = tracks * cosine_taper(x, taper_length)
    step = {"step": "run-up and run-out", "run_up_m": nb * dx, "run_out_m": nf * dx,
            "kind": "point mirror about the first / last station (C1, same PSD)",
            "run_up_taper_m": taper_length, "measured_stations_m": [float(prof.x[0]), float(prof.x[-1])]}
    return prof.replace(tracks=tracks, x=x, provenance_step=step)


def measured(ac, profile: Profile, distance: float, highpass_wavelength: float | None = None,
             taper_length: float = DEFAULT_TAPER, contact_length: float | None = None,
             lead_in_m: float | None = None, run_out_m: float = 0.0) -> WheelExcitation:
    """Replay a measured profile: one track for all wheels (with the wheelbase lag), or one per wheel.

    Before use every track is detrended (least-squares line, :func:`profiles.preprocess.detrend`),
    optionally high-passed (:func:`profiles.preprocess.highpass`: zero-phase Butterworth, 4th order, at
    ``highpass_wavelength`` [m]) and tapered in over ``taper_length`` (or, without a taper, shifted to start
    at 0), so that the run starts at static equilibrium. A profile of 3 tracks is taken as (nose/centre,
    right, left); any other number of tracks other than 1 is an error.

    With ``lead_in_m`` (the CG travel [m] of a lead-in before s = 0) no measured metre is tapered: the
    nose wheel is on the first station at s = 0, the lead-in runs on a point-mirrored run-up tapered in
    over its first ``taper_length``, and a mirrored run-out lets the main wheels reach the last station
    (``distance`` up to :func:`replay_distance`) and carries ``run_out_m`` more of CG travel (the
    scenario's run-out, outside the statistics).

    Raises
    ------
    ProfileTooShortError
        With the length required and given.
    profiles.profile_io.ProfileLengthError
        If the profile is too short for the high-pass (fewer than 3 cutoff wavelengths).
    ValueError
        For a track count other than 1 or 3.
    """
    from profiles.preprocess import detrend, highpass

    ntr = profile.ntracks
    if ntr == 1:
        wheel_tracks = (0, 0, 0)
    elif ntr == 3:
        wheel_tracks = (0, 1, 2)
    else:
        raise InputError(f"a replayed profile needs 1 track (used by every wheel) or 3 (nose, right, left), "
                         f"got {ntr}")
    if lead_in_m is not None:
        if distance > replay_distance(ac, profile) + 1e-9:
            raise ProfileTooShortError(
                f"profile is too short: the run needs {distance - ac.d - ac.e:.2f} m of profile (CG travel "
                f"{distance:.2f} m from the nose wheel on the first station to the main wheels on the last, "
                f"less the wheelbase {ac.d + ac.e:.2f} m), the profile gives {profile.length:.2f} m")
    elif required_length(ac, distance) > profile.length + 1e-9:
        _too_short(float(distance), ac.d + ac.e, profile.length)
    done = len(profile.provenance.get("processing", []))
    prof = detrend(profile)
    if highpass_wavelength:
        try:
            prof = highpass(prof, highpass_wavelength, order=4)
        except ProfileLengthError as err:
            raise ProfileLengthError(f"replayed {err}: use a shorter high-pass wavelength, or none") from None
    if lead_in_m is not None:
        prof = _with_run_up(ac, prof, lead_in_m, taper_length, run_out_m)
        steps = prof.provenance["processing"][done:]
        prov = {**profile.provenance, "file": profile.provenance.get("source"), "source": "measured",
                "preprocessing": steps}
        exc = _finish(ac, prof, wheel_tracks, prov, contact_length, x_start=float(profile.x[0]) - ac.d)
        exc.check_range(-float(lead_in_m), distance + float(run_out_m))
        return exc
    if taper_length > 0:
        tracks = np.asarray(prof.tracks) * cosine_taper(profile.x, taper_length)
        last = {"step": "taper", "length_m": taper_length}
    else:
        tracks = prof.tracks - prof.tracks[:, :1]  # start on the level of the first station
        last = {"step": "offset", "to": "first station"}
    prof = prof.replace(tracks=tracks, provenance_step=last)
    steps = prof.provenance["processing"][done:]
    prov = {**profile.provenance, "file": profile.provenance.get("source"), "source": "measured",
            "preprocessing": steps}
    return _finish(ac, prof, wheel_tracks, prov, contact_length)


def with_events(exc: WheelExcitation, events) -> WheelExcitation:
    """The excitation with discrete events added to its wheel inputs (SPEC section 18).

    The events are added after every preprocessing step of the profile (a replay's detrend, high-pass,
    taper and run-up never touch them) and evaluated in closed form at each wheel's station
    (:func:`profiles.events.wheel_elevation`); with tyre enveloping they are averaged over the same
    contact length as the profile. The provenance lists them.
    """
    events = tuple(events)
    if not events:
        return exc
    prov = {**exc.provenance, "events": [ev.as_dict() for ev in events],
            "events_note": "discrete events added to the wheel inputs after all preprocessing of the profile "
                           "(closed form at each wheel's station; never high-passed, detrended or tapered)"}
    return replace(exc, events=(*exc.events, *events), provenance=prov)


def flat(ac, distance: float, dx: float = DEFAULT_DX, contact_length: float | None = None,
         lead_in_m: float | None = None) -> WheelExcitation:
    """A flat runway (zero elevation on every track) for a run of CG travel ``distance`` [m]: the base of
    a run on discrete events alone.

    Laid out as :func:`synthesised` lays out its profile: with ``lead_in_m`` (the CG travel of a lead-in
    before s = 0) station 0 is under the nose wheel at s = 0 and the profile reaches back behind the main
    wheels' start; without, the main wheels start on station 0. On a flat runway the static equilibrium
    is exact, so no settling is needed before an event.
    """
    dx = float(dx)
    if lead_in_m is not None:
        back = float(lead_in_m) + ac.d + ac.e + LENGTH_MARGIN
        n = int(np.ceil((back + float(distance) + LENGTH_MARGIN) / dx)) + 1
        x = -dx * np.ceil(back / dx) + dx * np.arange(n)
        x_start = -ac.d
    else:
        n = int(np.ceil((required_length(ac, distance) + LENGTH_MARGIN) / dx)) + 1
        x = dx * np.arange(n)
        x_start = None
    prof = Profile(x=x, tracks=np.zeros((1, n)), y_offsets=[0.0],
                   provenance={"model": "flat", "description": "flat runway: zero elevation on every track",
                               "dx_m": dx})
    exc = _finish(ac, prof, (0, 0, 0), {**prof.provenance, "source": "flat"}, contact_length, x_start=x_start)
    if lead_in_m is not None:
        exc.check_range(-float(lead_in_m), distance)
    else:
        exc.check_distance(distance)
    return exc
