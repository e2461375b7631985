"""One time-domain run, orchestrated: inputs checked, the run built, computed and reduced (``taxisim run``).

:class:`RunRequest` holds a run's inputs as the user gives them (the ``taxisim run`` options, None for a
default); :func:`prepare_run` checks every one of them once, with the command line's wording (a
:class:`RunInputError` naming the option, exit status 2 on the command line), and builds the run: the
profile read, the aircraft at the scenario's mass case, the scenario with its lead-in, the gear laws, the
wheel inputs with the discrete events. :func:`execute_run` runs it on either engine and reduces it: the
statistics, the PEM reference of the same condition, the load spectra, a touchdown's per-gear loads, the
summary and the parameter record (:class:`RunOutcome`, which also gives the tables the command writes).
:func:`single_run` is both. The command line (:mod:`mbs.cli.run`) only parses the options into a
request, prints, and writes the outcome through :mod:`mbs.cli.output`.

The aircraft is given as every study takes it (docs/ARCHITECTURE.md): a loaded
:class:`~psd_reference.aircraft.Aircraft` (at any mass case of its file), or a built-in name or TOML path,
loaded here; either way the run uses the file's scenario mass case.

References
----------
SPEC sections 9 (scenarios), 11 (lead-in, statistics window), 12 (engines), 13 (statistics), 17
(touchdown), 18 (load spectra, discrete events).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from profiles import errors as checks
from profiles.errors import InputError
from profiles.preprocess import DEFAULT_HIGHPASS_M
from profiles.psd_models import DEFAULT_PRESET, get_preset
from profiles.synthesis import DEFAULT_BAND
from psd_reference.aircraft import DEFAULT_AIRCRAFT, GEAR_NAMES, KMH, G, static_loads, static_strut_loads
from psd_reference.laws import LINEAR, NONLINEAR
from psd_reference.laws import law_record as law_values
from psd_reference.pem import DEFAULT_BAND_HZ, REFERENCE_SPEED_KMH

from ..excitation import MAX_CONTACT_LENGTH_M

DEFAULT_DURATION_S = 120.0
DEFAULT_SEED = 1
#: the largest run held in memory: inputs on the step grid and outputs (8-byte floats) [bytes]
MAX_RUN_BYTES = 8e9
#: --threshold names: the summary's responses (MGDLC is the right main gear) and the left main
THRESHOLD_NAMES = {"CGA": "CGA", "PSA": "PSA", "NGDLC": "NGDLC", "MGDLC": "MGDLC_R", "MGDLC_L": "MGDLC_L"}
ACCELERATIONS = ("CGA", "PSA")
#: the --pavement name of a level runway (no roughness): the base of a run on discrete events alone
FLAT = "flat"
#: the mass case of each scenario (a speed history: taxi)
SCENARIO_MASS_CASES = {"takeoff": "takeoff", "landing": "landing", "touchdown": "landing"}


class RunInputError(InputError):
    """Bad input to a run: one line naming the ``taxisim run`` option and what was expected (exit status 2)."""


def _positive(value, flag, unit="", allow_zero=False):
    return checks.positive(value, flag, unit, allow_zero, error=RunInputError)


def _at_most(value, flag, limit, unit, why):
    return checks.at_most(value, flag, limit, unit, why, error=RunInputError)


def _check_shared(req) -> None:
    """The options ``taxisim run`` shares with other commands (``mbs.cli.options`` declares them), checked
    here too with the same functions and wording, so that a run built from Python is refused as the command
    refuses it: ``--speed``, ``--seed``, ``--pavement``, ``--coherence``, ``--engine``."""
    from profiles.coherence import COHERENCE_KINDS
    from psd_reference.pem import MAX_SPEED_KMH

    from ..simulate import ENGINES

    checks.speed_kmh(req.speed, "--speed", MAX_SPEED_KMH, error=RunInputError)
    checks.seed(req.seed, error=RunInputError)
    if req.pavement is not None:
        from profiles.psd_models import preset_names

        checks.choice(req.pavement, (*preset_names(), FLAT), "pavement preset", error=RunInputError)
    if req.coherence is not None:
        checks.choice(req.coherence, COHERENCE_KINDS, "coherence model", error=RunInputError)
    checks.choice(req.engine, ENGINES, "engine", error=RunInputError)


@dataclass(frozen=True)
class RunRequest:
    """The inputs of one run as given; None is the default. Field names are the ``taxisim run`` options'.

    Attributes
    ----------
    scenario : {"taxi", "takeoff", "landing", "touchdown"}
    sink, lift_ratio, pitch : touchdown sink rate [m/s], lift over weight [-], pitch [deg] (SPEC section 17)
    speed : taxi or replay speed [km/h]; duration : analysed time [s]; speed_file : v(t) file (t [s], v [m/s])
    pavement : roughness preset or ``"flat"``; seed : its synthesis seed; coherence : track coherence model
    profile : a measured profile to replay (path), read with ``units``, ``distance_units``,
        ``elevation_units``, ``fill``, ``despike``, ``delimiter``, ``columns``; highpass : its high-pass
        cutoff wavelength [m] (0: none)
    event : discrete event specs (``--event`` text, SPEC section 18)
    linear, keep_gear_laws : Table 2 linear gear; run the file's nonlinear laws as written
    aircraft : built-in name, TOML path or a loaded Aircraft (any mass case of its file)
    engine : {"exudyn", "fast"}; step : RK4 step [s]; tyre_envelope : contact length [m]
    segment_s : Welch segment [s]; threshold : ``NAME=VALUE`` texts; output_step : written-row interval [s]
    sn_slope : S-N slope of the relative Miner damage
    """

    scenario: str = "taxi"
    sink: float | None = None
    lift_ratio: float | None = None
    pitch: float | None = None
    speed: float | None = None
    duration: float | None = None
    speed_file: str | None = None
    pavement: str | None = None
    seed: int | None = None
    coherence: str | None = None
    profile: str | None = None
    units: str | None = None
    distance_units: str | None = None
    elevation_units: str | None = None
    fill: str | None = None
    despike: bool = False
    delimiter: str | None = None
    columns: tuple | None = None
    highpass: float | None = None
    event: tuple = ()
    linear: bool = False
    keep_gear_laws: bool = False
    aircraft: object = DEFAULT_AIRCRAFT
    engine: str = "exudyn"
    step: float | None = None
    tyre_envelope: float | None = None
    segment_s: float | None = None
    threshold: tuple = ()
    output_step: float | None = None
    sn_slope: float | None = None

    @classmethod
    def from_options(cls, options) -> RunRequest:
        """The request of a parsed command line (any object with the options as attributes)."""
        return cls(**{f.name: _as_tuple(getattr(options, f.name)) if f.name in ("event", "threshold", "columns")
                      else getattr(options, f.name) for f in fields(cls)})

    @property
    def touchdown(self) -> bool:
        return self.scenario == "touchdown" and not self.speed_file

    @property
    def mass_case(self) -> str:
        """The aircraft's mass case of the run (SPEC section 9)."""
        return "taxi" if self.speed_file else SCENARIO_MASS_CASES.get(self.scenario, "taxi")


def _as_tuple(v):
    return None if v is None else tuple(v)


def _sc():
    from .. import scenarios
    return scenarios


def refuse_conflicts(req: RunRequest) -> None:
    """Options that the chosen run would silently ignore are refused (SPEC section 14: no silent input)."""
    if req.speed_file and (req.scenario != "taxi" or req.speed is not None):
        raise RunInputError("--speed-file gives the speed history: drop --scenario/--speed")
    if req.scenario in ("takeoff", "landing", "touchdown") and req.speed is not None:
        raise RunInputError(f"--scenario {req.scenario} has its own speed history (SPEC section 9): drop --speed")
    if not req.touchdown:
        given = [f for f, v in (("--sink", req.sink), ("--lift-ratio", req.lift_ratio), ("--pitch", req.pitch))
                 if v is not None]
        if given:
            raise RunInputError(f"{', '.join(given)} describe(s) a touchdown: add --scenario touchdown or drop "
                                f"{'it' if len(given) == 1 else 'them'}")
    else:
        if not req.profile and req.pavement is None and (req.seed is not None or req.coherence is not None):
            raise RunInputError("a touchdown runs on a flat runway unless --pavement or --profile is given: --seed "
                                "and --coherence describe a synthesised profile; add --pavement PRESET or drop them")
        sc = _sc()
        _positive(req.sink, "--sink", "m/s", allow_zero=True)
        _at_most(req.sink, "--sink", sc.MAX_SINK_MPS, "m/s", "three times the 10 ft/s limit descent velocity; "
                 "a value in ft/s?")
        _positive(req.lift_ratio, "--lift-ratio", "", allow_zero=True)
        _at_most(req.lift_ratio, "--lift-ratio", sc.MAX_LIFT_RATIO, "x weight",
                 "a lift above the weight lifts the aircraft off again")
        if req.pitch is not None:
            from psd_reference.aircraft import MAX_TOUCHDOWN_PITCH_DEG
            _positive(req.pitch, "--pitch", "deg", allow_zero=True)
            _at_most(req.pitch, "--pitch", MAX_TOUCHDOWN_PITCH_DEG, "deg",
                     "a transport's tail strikes the runway near 10-11 deg")
    if req.pavement == FLAT:
        given = [f for f, v in (("--seed", req.seed), ("--coherence", req.coherence)) if v is not None]
        if given:
            raise RunInputError(f"--pavement {FLAT} is a level runway: {', '.join(given)} would be ignored; drop "
                                f"{'it' if len(given) == 1 else 'them'}")
        if not req.event and not req.touchdown:  # a touchdown excites the aircraft itself
            raise RunInputError(f"--pavement {FLAT} without --event: nothing would excite the aircraft; add an "
                                "--event (e.g. --event 1-cosine:height=0.03,length=10,at=200)")
    if req.profile:
        given = [f for f, v in (("--pavement", req.pavement), ("--seed", req.seed),
                                ("--coherence", req.coherence)) if v is not None]
        if given:
            raise RunInputError(f"--profile replays a measured profile: {', '.join(given)} would be ignored; drop "
                                f"{'it' if len(given) == 1 else 'them'}")
    else:
        reading = [f for f, v in (("--units", req.units), ("--distance-units", req.distance_units),
                                  ("--elevation-units", req.elevation_units), ("--fill", req.fill),
                                  ("--delimiter", req.delimiter), ("--columns", req.columns),
                                  ("--despike", req.despike or None), ("--highpass", req.highpass))
                   if v is not None]
        if reading:
            raise RunInputError(f"{', '.join(reading)} describe(s) a --profile file; none is given")


def parse_threshold(text: str):
    """A ``--threshold NAME=VALUE`` as a :class:`mbs.statistics.Threshold` (one wording for every bad value)."""
    from ..statistics import Threshold

    bad = RunInputError(f"--threshold {text!r}: expected NAME=VALUE with NAME one of {', '.join(THRESHOLD_NAMES)} "
                        "and VALUE a positive number (m/s^2, or with a g suffix, for CGA and PSA; DLCs are "
                        "dimensionless), e.g. PSA=0.3g")
    name, sep, value = str(text).partition("=")
    name, value = name.strip().upper(), value.strip().lower()
    if not sep or name not in THRESHOLD_NAMES:
        raise bad
    scale = 1.0
    if value.endswith("g"):
        if name not in ACCELERATIONS:
            raise bad
        value, scale = value[:-1].strip(), G
    try:
        number = float(value)
    except ValueError:
        raise bad from None
    if not (math.isfinite(number) and number > 0):
        raise bad
    return Threshold(THRESHOLD_NAMES[name], number * scale, f"--threshold {text.strip()}")


def parse_events(texts) -> tuple:
    """The ``--event`` specs as :class:`profiles.events.Event` (one-line errors naming the field)."""
    from profiles.events import parse_event
    return tuple(parse_event(text, "--event") for text in texts)


def output_every(step) -> int:
    """Rows per written row of --output-step S (a whole multiple of the 1 ms output interval)."""
    from ..simulate import OUTPUT_DT

    if step is None:
        return 1
    _positive(step, "--output-step", "s")
    k = round(step / OUTPUT_DT)
    if k < 1 or abs(k * OUTPUT_DT - step) > 1e-9 * max(step, 1.0):
        raise RunInputError(f"--output-step {step:g} s must be a whole multiple of the {OUTPUT_DT * 1e3:g} ms "
                            "output interval")
    return int(k)


def _read_profile(req: RunRequest, say):
    """The --profile file as read (``--despike``: despiked on reading, the spikes named)."""
    from profiles.preprocess import spike_note
    from profiles.profile_io import read_profile, reading_options

    if req.highpass < 0:
        raise RunInputError(f"--highpass must be >= 0, got {req.highpass:g}")
    if not Path(req.profile).is_file():
        raise RunInputError(f"--profile {req.profile}: no such file")
    prof = read_profile(req.profile, **reading_options(req))
    if req.despike:
        say(spike_note(req.profile, prof.provenance))
    return prof


def _aircraft(aircraft, mass_case: str):
    """The run's aircraft at ``mass_case``: a loaded Aircraft moved to it, or a name or file loaded at it."""
    from psd_reference.aircraft import Aircraft, load_aircraft

    if isinstance(aircraft, Aircraft):
        return aircraft.at_mass_case(mass_case)
    return load_aircraft(aircraft, mass_case)


def make_scenario(req: RunRequest, prof=None, ac=None):
    """The scenario with its settling lead-in before t = 0 (SPEC section 11)."""
    from .. import scenarios
    from ..excitation import replay_distance
    _positive(req.duration, "--duration", "s")
    if req.speed_file:
        return scenarios.from_speed_history(req.speed_file, req.duration, ac=ac).with_lead_in()
    checks.choice(req.scenario, scenarios.RUN_SCENARIOS, "scenario", error=RunInputError)
    if req.scenario == "taxi":
        speed = (req.speed or REFERENCE_SPEED_KMH) * KMH
        duration = req.duration
        if duration is None:
            duration = DEFAULT_DURATION_S
            if prof is not None:  # the whole profile: nose on the first station to the mains on the last
                duration = math.floor(1e3 * (replay_distance(ac, prof) - 1e-6) / speed) / 1e3
        return scenarios.taxi(speed, duration, ac=ac).with_lead_in()
    if req.scenario == "takeoff":
        return scenarios.takeoff(ac, req.duration).with_lead_in()
    if req.scenario == "touchdown":  # no lead-in: it starts in the air at contact (SPEC section 17)
        sink = scenarios.DEFAULT_SINK_MPS if req.sink is None else req.sink
        ratio = scenarios.DEFAULT_LIFT_RATIO if req.lift_ratio is None else req.lift_ratio
        return scenarios.touchdown(ac, sink, ratio, req.duration, req.pitch)
    return scenarios.landing(ac, req.duration).with_lead_in()


def _check_record(scenario, req: RunRequest) -> None:
    """The analysed record must hold one period of the band's lower edge (10 s at 0.1 Hz)."""
    need = 1.0 / DEFAULT_BAND_HZ[0]
    if scenario.duration < need - 1e-9:
        what = (f"--duration {scenario.duration:g} s" if req.duration is not None else
                f"the whole profile ({scenario.duration:g} s at {scenario.start_speed / KMH:g} km/h)")
        raise RunInputError(f"{what} leaves no statistics: the analysed record must hold one period of the band's "
                            f"lower edge ({DEFAULT_BAND_HZ[0]:g} Hz: {need:g} s); the lead-in is run before it")


def _check_size(scenario, step) -> None:
    """Refuse a run whose inputs and outputs would not fit in memory, with the estimate and the limit."""
    import numpy as np

    from ..outputs import SERIES
    from ..simulate import OUTPUT_DT, default_step

    vmax = float(np.max(scenario.kinematics(np.linspace(0.0, scenario.duration, 2001))[1]))
    h = step or default_step(vmax)
    total = scenario.duration + (scenario.lead_in_s or 0.0) + scenario.run_out_s
    nbytes = 8.0 * (total / h * 24 + total / OUTPUT_DT * (len(SERIES) + 12))
    if nbytes > MAX_RUN_BYTES:
        raise RunInputError(f"--duration {scenario.duration:g} s at a {h * 1e3:g} ms step needs about "
                            f"{nbytes / 1e9:.3g} GB of memory, above the limit of {MAX_RUN_BYTES / 1e9:g} GB; "
                            "split the run into shorter ones")


def _excitation(req: RunRequest, ac, scenario, prof, events=()):
    from .. import excitation
    _positive(req.tyre_envelope, "--tyre-envelope", "m")
    _at_most(req.tyre_envelope, "--tyre-envelope", MAX_CONTACT_LENGTH_M, "m",
             "a tyre's contact length is well below a metre")
    if prof is not None:
        exc = excitation.measured(ac, prof, scenario.distance, highpass_wavelength=req.highpass or None,
                                  contact_length=req.tyre_envelope, lead_in_m=scenario.lead_in_distance,
                                  run_out_m=scenario.run_out_distance)
    elif req.pavement == FLAT:
        exc = excitation.flat(ac, scenario.distance + scenario.run_out_distance,
                              contact_length=req.tyre_envelope, lead_in_m=scenario.lead_in_distance)
    else:
        exc = excitation.synthesised(ac, get_preset(req.pavement), scenario.distance + scenario.run_out_distance,
                                     seed=req.seed, coherence=req.coherence, contact_length=req.tyre_envelope,
                                     lead_in_m=scenario.lead_in_distance)
    return excitation.with_events(exc, events)


def check_event_stations(events, exc, scenario, prof) -> None:
    """Refuse an event that the wheels on its track do not pass in the analysed time.

    The analysed runway starts at station 0 (synthesised or flat: the nose wheel's station at t = 0) or at
    a replay's first station, and ends, for each wheel, at its station at the scenario's end (a replay's
    last station at most): an event must lie within the range of every wheel on its track.
    """
    import numpy as np

    from profiles.events import check_within

    if not events:
        return
    ends = exc.wheel_positions([0.0, scenario.distance])
    first = 0.0 if prof is None else float(prof.x[0])
    last = ends[1] if prof is None else np.minimum(ends[1], float(prof.x[-1]))
    what = "the profile" if prof is not None else "the analysed runway"
    for ev in events:
        on = [i for i, w in enumerate(ev.wheels) if w]
        check_within([ev], first, float(min(last[i] for i in on)),
                     f"{what} that every wheel on track={ev.track} passes in the analysed {scenario.duration:g} s")


@dataclass(frozen=True)
class PreparedRun:
    """A run built from checked inputs, before anything is computed (:func:`prepare_run`).

    ``request`` has its defaults resolved (pavement, seed, coherence, high-pass); ``every``: rows per
    written row (``--output-step``); ``law_record``: where the nonlinear laws come from (None: linear).
    """

    request: RunRequest
    aircraft: object
    scenario: object
    excitation: object
    mode: str
    laws: tuple | None
    law_record: dict | None
    profile: object | None
    events: tuple
    thresholds: tuple
    every: int

    @property
    def touchdown(self) -> bool:
        return self.request.touchdown

    @property
    def label(self) -> str:
        """The progress bar's label: scenario, mode, engine."""
        return f"{self.scenario.name} {self.mode} ({self.request.engine})"


def prepare_run(request: RunRequest, say=None) -> PreparedRun:
    """Check every input of a run once, with the command line's wording, and build the run.

    Parameters
    ----------
    request : RunRequest
    say : callable(str), optional
        Called with each note the inputs give rise to, in order (the spikes ``--despike`` replaced, gear
        laws recalibrated or kept with a warning); the command line prints them.

    Raises
    ------
    profiles.errors.InputError
        A :class:`RunInputError` naming the option, or the reader's, loader's or event parser's own
        subclass naming the file, line and field; raised before anything is computed.
    """
    say = say or (lambda text: None)
    req = request
    _check_shared(req)
    refuse_conflicts(req)
    if req.step is not None:
        _positive(req.step, "--step", "s")
    _positive(req.segment_s, "--segment-s", "s")
    thresholds = tuple(parse_threshold(t) for t in req.threshold)
    from ..loadspectra import check_sn_slope
    req = replace(req, sn_slope=check_sn_slope(req.sn_slope))
    events = parse_events(req.event)
    every = output_every(req.output_step)
    prof = None
    if req.profile:
        if req.highpass is None:
            req = replace(req, highpass=DEFAULT_HIGHPASS_M)
        prof = _read_profile(req, say)
    if req.touchdown and not req.profile and req.pavement is None:
        req = replace(req, pavement=FLAT)  # SPEC section 17: a touchdown's default runway is flat
    if not req.profile and req.pavement != FLAT:
        req = replace(req, pavement=req.pavement or DEFAULT_PRESET,
                      seed=DEFAULT_SEED if req.seed is None else req.seed, coherence=req.coherence or "isotropic")
    ac = _aircraft(req.aircraft, req.mass_case)
    scenario = make_scenario(req, prof, ac)
    _check_record(scenario, req)
    _check_size(scenario, req.step)
    mode = LINEAR if req.linear else NONLINEAR
    laws, law_record = None, None
    if mode == NONLINEAR:
        from psd_reference.statlin import resolve_gear_laws
        resolution = resolve_gear_laws(ac, keep_file_laws=req.keep_gear_laws)
        laws, law_record = resolution.laws, resolution.as_dict()
        if resolution.source != "file":
            # a kept-laws note is itself a warning line ("warning: kept gear laws ...")
            say(resolution.note if resolution.note.startswith("warning:") else f"note: {resolution.note}")
    elif req.keep_gear_laws:
        raise RunInputError("--keep-gear-laws is about the nonlinear gear laws; --linear runs Table 2's linear gear")
    if req.touchdown:
        from ..touchdown import check_touchdown_laws
        check_touchdown_laws(ac, mode, laws)  # SPEC section 17: struts from full extension, before any work
    exc = _excitation(req, ac, scenario, prof, events)
    check_event_stations(events, exc, scenario, prof)
    return PreparedRun(request=req, aircraft=ac, scenario=scenario, excitation=exc, mode=mode, laws=laws,
                       law_record=law_record, profile=prof, events=events, thresholds=thresholds, every=every)


@dataclass
class RunOutcome:
    """A computed run and everything ``taxisim run`` reports and writes about it (:func:`execute_run`).

    Attributes
    ----------
    prepared : PreparedRun
    result : mbs.simulate.RunResult
    stats : mbs.statistics.Statistics (the cockpit criterion and the requested thresholds counted)
    pem : the PEM reference of the same condition, or None (``summary["pem_note"]`` says why)
    crossings, cycles : level crossings and rainflow spectra (SPEC section 18)
    loads : a touchdown's per-gear loads (SPEC section 17), or None
    summary : summary.json; aircraft_record : aircraft.json
    title : the run's one-line title (plots, CSV headers, console)
    nonstationary : None for a stationary record, else what varies (the Welch PSD then has no band)
    """

    prepared: PreparedRun
    result: object
    stats: object
    pem: object
    crossings: object
    cycles: object
    loads: dict | None
    summary: dict
    aircraft_record: dict
    title: str
    nonstationary: str | None
    extra: dict = field(default_factory=dict)

    def timeseries_comment(self) -> tuple:
        """(lead, header comment) of timeseries.csv: the time origin, lead-in and run-out, the interval, units."""
        from ..outputs import SERIES, SERIES_UNITS
        from ..simulate import OUTPUT_DT

        result = self.result
        units = ", ".join(f"{k} [{SERIES_UNITS[k]}]" for k in SERIES)
        lead = (f"t = 0, s = 0 at the scenario's start; the {result.lead_in_s:g} s lead-in has t < 0, the "
                f"{self.summary['run_out_s']:g} s run-out t > {result.stats_end:g} s (neither is in the statistics)"
                + ("; station_m: profile station under the nose wheel" if result.station is not None else ""))
        return lead, (f"taxisim run: {self.title}\n{lead}; every {self.prepared.every * OUTPUT_DT:g} s\n"
                      f"units: {units}")

    def timeseries_table(self) -> dict:
        """timeseries.csv's columns (every ``--output-step``)."""
        return self.result.as_dict(self.prepared.every)

    def inputs_table(self) -> tuple:
        """(columns, header comment) of inputs.csv: the wheel inputs applied, and the events alone."""
        every, events, exc = self.prepared.every, self.prepared.events, self.prepared.excitation
        inputs = self.result.inputs(every)
        event_note = ""
        if events:
            event_q = exc.event_elevation(self.result.s)[self.result.rows(every)]
            inputs.update({f"event_{g}": event_q[:, i] for i, g in enumerate(GEAR_NAMES)})
            event_note = ("\nq includes the discrete events (" + "; ".join(ev.spec() for ev in events) + "), added "
                          "after all preprocessing of the profile; event_n, event_r, event_l [m]: the events alone")
        lead = self.timeseries_comment()[0]
        return inputs, ("wheel inputs applied: ground elevation q [m] and rate dq [m/s] under the nose, "
                        f"right-main and left-main wheels\n{lead.split(';')[0]}{event_note}")

    def welch_table(self) -> tuple:
        """(columns, header comment) of welch.csv: the Welch PSDs and their degrees of freedom or why none."""
        from ..outputs import SERIES

        stats = self.stats
        cols = {"freq_hz": stats.freq, **{k: stats.psd[k] for k in SERIES
                                          if k in ("CGA", "PSA", "NGDLC", "MGDLC_R", "MGDLC_L")
                                          or k.startswith("stroke")}}
        return cols, (f"Welch PSDs (one-sided, Hann, 50 % overlap, {stats.segment_s:g} s segments, "
                      f"{stats.dof:.1f} dof), window {stats.window[0]:g}-{stats.window[1]:g} s; "
                      + (f"95 % band = PSD x [{stats.ci_low:.4g}, {stats.ci_high:.4g}]"
                         if self.nonstationary is None else
                         f"{self.nonstationary}: a non-stationary record, the PSD is the window's average "
                         "of a changing spectrum and has no chi-square band"))

    def event_elevation(self):
        """The events alone under each wheel on the output rows [m] (None without events), for the plot."""
        return self.prepared.excitation.event_elevation(self.result.s) if self.prepared.events else None

    def touchdown_table(self) -> tuple:
        """(columns, header comment) of touchdown.csv (a touchdown only)."""
        from ..touchdown import touchdown_series

        p = self.prepared
        return (touchdown_series(self.result, p.aircraft, p.scenario, p.laws),
                (f"taxisim run: {self.title}\ntouchdown: vertical ground load over the static wheel load at rest, "
                 "stroke from full extension [m], load factors n = 1 + a/g, lift [N]; t = 0 at main-gear contact"))


def execute_run(prepared: PreparedRun, progress=None) -> RunOutcome:
    """Run a prepared run and reduce it (statistics, PEM reference, load spectra, touchdown loads, records).

    Parameters
    ----------
    prepared : PreparedRun
    progress : callable(done, total), optional
        The solver's progress (:func:`mbs.simulate.run`).

    Raises
    ------
    mbs.simulate.SimulationError
        The solver failed.
    """
    from .. import simulate
    from ..statistics import cockpit_thresholds

    p, req = prepared, prepared.request
    ac, scenario, exc, mode, laws, events = p.aircraft, p.scenario, p.excitation, p.mode, p.laws, p.events
    result = simulate.run(ac, scenario, exc, mode=mode, laws=laws, step=req.step, progress=progress,
                          engine=req.engine)
    stats = result.statistics(segment_s=req.segment_s, thresholds=(*cockpit_thresholds(), *p.thresholds))

    pem = None
    pem_note = None
    speed_ref = scenario.reference_speed
    if req.profile:
        pem_note = "measured profile replayed: no roughness model for a PEM reference"
    elif req.pavement == FLAT:
        pem_note = "flat runway: no roughness, no PEM reference"
    elif speed_ref is None:
        pem_note = "speed varies: the stationary PEM reference does not apply"
    else:
        from psd_reference.pem import pem_response
        pem = pem_response(ac, get_preset(req.pavement), speed_ref, req.coherence, band=stats.band,
                           spatial_band=tuple(exc.provenance.get("band_cpm", DEFAULT_BAND)),
                           contact_length=req.tyre_envelope, pavement_name=req.pavement)

    from ..loadspectra import level_crossings, rainflow_spectra, sigma_counts
    t_spectra = time.perf_counter()
    crossings = level_crossings(result, stats, pem)
    at_sigma = crossings.sigma_table(sigma_counts(result, crossings, stats))
    cycles = rainflow_spectra(result, sn_slope=req.sn_slope)
    t_spectra = time.perf_counter() - t_spectra

    summary = result.summary(stats)
    summary["timing"]["load_spectra_s"] = round(t_spectra, 4)
    summary["load_spectra"] = spectra_summary(crossings, at_sigma, cycles)
    summary.update({"seed": None if req.profile else req.seed, "pavement": None if req.profile else req.pavement,
                    "profile": req.profile, "output_step_s": p.every * simulate.OUTPUT_DT})
    summary["events"] = [ev.as_dict() for ev in events]
    if events:
        summary["events_note"] = exc.provenance["events_note"]
    loads = None
    if p.touchdown:
        from ..touchdown import touchdown_loads
        loads = touchdown_loads(result, ac, scenario, laws)
        summary["touchdown"] = loads
        # the strokes of a law from full extension are limited by its own end stops: say where it bottomed
        # (the stroke from full extension reached S) instead of the taxi run's check against the static limits
        kept = [w for w in summary["warnings"] if not w.startswith("strut stroke beyond")]
        bottomed = {g: d["bottoming_events"] for g, d in loads["gears"].items() if d["bottoming_events"]}
        if bottomed:
            kept.append("strut bottoming (stroke from full extension beyond the total stroke S): "
                        + ", ".join(f"{g} {n}" for g, n in bottomed.items()))
        summary["warnings"] = [*kept, loads["not_modelled"]]
    if pem is not None:
        summary["pem_rms"] = pem.summary()["rms"]
    else:
        summary["pem_note"] = pem_note

    aircraft = {**ac.as_dict(),
                "gear_laws_used": None if laws is None else {g: law_values(law) for g, law in zip("nrl", laws)},
                "gear_law_source": p.law_record,
                "static_wheel_loads_at_rest_N": list(static_loads(ac)),
                "static_strut_loads_at_rest_N": list(static_strut_loads(ac)),
                "mode": mode, "scenario": scenario.describe(), "excitation": exc.provenance,
                "engine": result.settings["engine"], "solver": result.settings["solver"],
                "step_s": result.settings["step_s"]}

    speeds, analysed = analysed_text(scenario, req, summary["speed_range_kmh"], ac)
    summary["analysed"] = analysed
    summary["statistics"]["ci95_applies"] = speed_ref is not None
    ground = (Path(req.profile).name if req.profile else "flat runway" if req.pavement == FLAT
              else f"{req.pavement} seed {req.seed}")
    title = (f"{ac.name} {scenario.name} ({mode}), {ground}, "
             + (f"sink {scenario.sink_mps:g} m/s, lift {scenario.lift_ratio:g} W, pitch "
                f"{math.degrees(scenario.pitch_rad):g} deg, " if p.touchdown else "") + speeds
             + (f", {len(events)} event{'s' * (len(events) > 1)}" if events else ""))
    nonstationary = None if speed_ref is not None else f"speed {speeds}"
    return RunOutcome(prepared=p, result=result, stats=stats, pem=pem, crossings=crossings, cycles=cycles,
                      loads=loads, summary=summary, aircraft_record=aircraft, title=title,
                      nonstationary=nonstationary)


def single_run(request: RunRequest, say=None, progress=None) -> RunOutcome:
    """:func:`prepare_run` then :func:`execute_run`: one run from its inputs to its results."""
    return execute_run(prepare_run(request, say), progress)


def spectra_summary(crossings, at_sigma, cycles) -> dict:
    """summary.json's ``load_spectra``: what was counted over which distance, Rice's parameters, the counted
    and predicted crossings at 1-3 PEM sigmas, and the rainflow totals (SPEC section 18)."""
    def rice(params):
        return None if params is None else {k: {"sigma": p.sigma, "sigma_dot": p.sigma_dot, "mean": p.mean,
                                                "nu0_per_s": p.nu0} for k, p in params.items()}

    return {"distance_km": crossings.distance_km, "band_hz": list(crossings.band),
            "speed_mps": crossings.speed_mps, "note": crossings.note,
            "crossings_definition": "up-crossings of level a (x[i] < a <= x[i+1]) in window_s per km travelled, on "
                                    "the band-limited and the full record; Rice: nu+(a) = (1/2 pi)(sigma_dot/sigma)"
                                    " exp(-(a - mean)^2 / 2 sigma^2) over band_hz, per km = nu+ 1000 / v",
            "rice_pem": rice(crossings.rice_pem), "rice_welch": rice(crossings.rice_welch),
            "at_sigma_pem": at_sigma, "rainflow": cycles.as_dict()}


def analysed_text(scenario, req: RunRequest, speed_range_kmh, ac) -> tuple:
    """(speeds, sentence): the speeds of the analysed window in time order, and what was analysed and why.

    A takeoff is analysed from rest to the end of the aircraft file's roll, a landing from its touchdown
    speed to 1 m/s (SPEC section 9; B737-800: to 2500 m, from 220 km/h;
    :data:`mbs.scenarios.LANDING_END_SPEED`: a time-domain landing cannot run to rest), or their first
    ``--duration`` seconds; a taxi at its speed; a speed file over its range.
    """
    from .. import scenarios

    if scenario.kind == "constant":
        v = scenario.v0 / KMH
        return f"{v:g} km/h", f"{v:g} km/h for {scenario.duration:g} s"
    if scenario.kind != "uniform":  # a speed history: any order, give its range
        v0, v1 = speed_range_kmh
        return f"{v0:.3g}-{v1:.3g} km/h", f"the speed history of {req.speed_file}, {v0:.3g}-{v1:.3g} km/h"
    v0, v1 = scenario.start_speed / KMH, scenario.end_speed / KMH
    speeds = f"{v0:.3g} -> {v1:.3g} km/h"
    landing = scenario.name in ("landing", "touchdown")
    whole = scenarios.landing(ac) if landing else scenarios.takeoff(ac)
    end = (f"to {scenarios.LANDING_END_SPEED:g} m/s, where a time-domain landing ends (it cannot run to rest)"
           if landing else f"to {ac.roll('takeoff')['length_m']:g} m")
    if req.duration is None:
        return speeds, (f"{speeds}: the whole {scenario.name} roll, {end} ({scenario.duration:.1f} s, "
                        f"{scenario.distance:.0f} m)")
    return speeds, (f"{speeds}: the first {scenario.duration:g} s of the {scenario.name} roll (--duration); the "
                    f"whole roll, {end}, takes {whole.duration:.1f} s ({whole.distance:.0f} m)")
