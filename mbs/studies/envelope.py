"""Design load envelope: the extremes of the gear loads and accelerations over a matrix of conditions.

A matrix (SPEC section 18, last item) is a product of axes: scenarios x speeds x mass cases x surfaces
(synthesised pavements x seeds, a level runway, or replayed profiles) x discrete-event sets. Every axis is
one row of :data:`AXES`; a scenario kind is one row of :data:`SCENARIO_KINDS` and says which axes apply
to it (a takeoff or a landing has its own speed history and mass case, so the speed and mass axes do not
multiply it). A new axis is a row of AXES and the line of :func:`_case_inputs` that applies it (as the
events axis is); a new scenario (touchdown) is a row of SCENARIO_KINDS.

Each case is one fast-engine run set up exactly as ``taxisim run`` sets it up (the scenario with its
settling lead-in before t = 0 and a run-out after it, the synthesised or replayed profile, the file's gear
laws), run in compiled batches (:func:`mbs.simulate.run_batch`) over worker processes or a
``dask.distributed`` cluster through the resumable runner (:func:`mbs.studies.runner.run_resumable`):
each finished case is appended to a results file, and rerunning the same matrix resumes it.

Per case, over the statistics window ``0 <= t <= duration`` (the scenario, not its lead-in or run-out),
on the raw (full-band) record: the max and min of the vertical ground load of each gear (tyre force,
n/r/l) [N] and over its static wheel load at rest [-], of CGA and PSA [m/s^2] and of the strut stroke
(compression +, from static at rest) [m], each with its time [s] and CG position [m]; the bottoming
onsets per gear (stroke beyond the compression limit of ``[strut_limits]``) and the time of the first.
The envelope is the max (min) of each over the cases, with the case and the time that produced it.

Matrix file (TOML; every key optional; the command-line lists of ``taxisim loads`` are the same keys)::

    aircraft    = "b737-800"                 # built-in name or TOML file
    mode        = "nonlinear"                # or "linear" (Table 2 gear)
    duration_s  = 60                         # taxi: analysed time per run [s] (>= 10)
    scenarios   = ["taxi", "takeoff", "landing"]
    speeds_kmh  = [40, 80, 120]              # taxi only
    mass_cases  = ["taxi", "landing"]        # taxi only; a takeoff/landing runs at its own mass case
    pavements   = ["asphalt-china", "iso-c"] # synthesised surfaces (presets; "flat": a level runway) ...
    seeds       = [1, 2]                     # ... each with these profile seeds
    events      = ["none", "1-cosine:height=0.03,length=10,at=200",      # discrete-event sets: "none", a
                   ["1-cosine:height=0.02,length=5,at=150", "step:height=-0.02,ramp=0.5,at=300"]]  # spec, or a list
    coherence   = "isotropic"
    tyre_envelope_m = 0.3                    # tyre enveloping over a contact length [m] (default: point tyre)
    profiles    = ["runway.csv"]             # replayed surfaces (paths relative to the matrix file)
    [profile_reading]                        # how the profiles are read (as taxisim run --profile)
    units = "m"                              # or distance_units / elevation_units; also fill = "interpolate",
                                             # despike = true, delimiter = ";", columns = [0, 1] (as run --profile)
    highpass_m = 100                         # high-pass cutoff wavelength [m], 0 = none

References
----------
SPEC.md sections 3, 5, 11, 12, 14, 18.
"""
from __future__ import annotations

import hashlib
import itertools
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

import numpy as np

from profiles.errors import InputError
from profiles.preprocess import DEFAULT_HIGHPASS_M
from profiles.psd_models import DEFAULT_PRESET
from psd_reference.aircraft import DEFAULT_AIRCRAFT, GEAR_NAMES, KMH, MASS_CASES
from psd_reference.laws import LINEAR, NONLINEAR
from psd_reference.pem import DEFAULT_BAND_HZ, MAX_SPEED_KMH, REFERENCE_SPEED_KMH
from psd_reference.processes import in_worker

# StudyMismatch, ResultsFileError: what a resume can refuse (part of this module's API)
from ..excitation import MAX_CONTACT_LENGTH_M
from .runner import ResultsFileError, StudyMismatch, read_records, run_resumable  # noqa: F401

FORMAT = "taxisim-loads-envelope"
FORMAT_VERSION = 1
KIND = "load-envelope"
#: default analysed time of a taxi case [s]
DEFAULT_DURATION_S = 60.0
#: the shortest analysed time: one period of the band's lower edge (as taxisim run)
MIN_DURATION_S = 1.0 / DEFAULT_BAND_HZ[0]
#: cases per compiled batch call (a chunk of the runner is one batch)
BATCH_CASES = 16


class MatrixError(InputError):
    """A bad matrix: one line naming the file (or option), the key and what was expected."""


# ------------------------------------------------------------------------------------------ the responses
@dataclass(frozen=True)
class Response:
    """One enveloped response: its name, the run series it is read from, its unit and divisor."""

    name: str
    series: str
    unit: str
    per_static: int | None = None  # divide by the static wheel load at rest of this gear (index n, r, l)


#: the enveloped responses (SPEC section 3): vertical ground load per gear [N] and per static, CGA, PSA,
#: strut stroke per gear (compression +, from static at rest) [m]
RESPONSES = (
    *(Response(f"load_{g}", f"tyre_force_{g}", "N") for g in GEAR_NAMES),
    *(Response(f"load_{g}_static", f"tyre_force_{g}", "-", i) for i, g in enumerate(GEAR_NAMES)),
    Response("CGA", "CGA", "m/s^2"),
    Response("PSA", "PSA", "m/s^2"),
    *(Response(f"stroke_{g}", f"stroke_{g}", "m") for g in GEAR_NAMES),
)
RESPONSE_NAMES = tuple(r.name for r in RESPONSES)
BOTTOMING = tuple(f"bottoming_{g}" for g in GEAR_NAMES)


# --------------------------------------------------------------------------------------- scenarios and axes
def _taxi(ac, case: dict, duration_s: float):
    from .. import scenarios
    return scenarios.taxi(case["speed_kmh"] * KMH, duration_s, mass_case=case["mass_case"], ac=ac).with_lead_in()


def _takeoff(ac, case: dict, duration_s: float):
    from .. import scenarios
    return scenarios.takeoff(ac).with_lead_in()


def _landing(ac, case: dict, duration_s: float):
    from .. import scenarios
    return scenarios.landing(ac).with_lead_in()


@dataclass(frozen=True)
class ScenarioKind:
    """A scenario of the matrix: which axes multiply it and how its run's scenario is built.

    ``speeds``: the speed axis applies (a constant-speed run); ``mass_case``: its own mass case (None: the
    mass axis applies); ``build(ac, case, duration_s)``: the :class:`mbs.scenarios.Scenario` with its
    lead-in, as ``taxisim run`` builds it.
    """

    name: str
    speeds: bool
    mass_case: str | None
    build: object


#: the scenarios a matrix can name (touchdown: one more row)
SCENARIO_KINDS = {
    "taxi": ScenarioKind("taxi", True, None, _taxi),
    "takeoff": ScenarioKind("takeoff", False, "takeoff", _takeoff),
    "landing": ScenarioKind("landing", False, "landing", _landing),
}


def _number_list(value, what: str, where: str, lo=None, hi=None, integer=False, unit="", positive=False) -> tuple:
    expected = (f"a list of {'positive ' if positive else ''}{'integers' if integer else 'numbers'}"
                + (f" {unit}" if unit else "") + (f" >= {lo:g}" if lo is not None else "")
                + (f" {'and ' if lo is not None else ''}<= {hi:g}" if hi is not None else ""))
    if not isinstance(value, (list, tuple)) or not value:
        raise MatrixError(f"{where}: expected {expected}, got {value!r}")
    out = []
    for v in value:
        ok = isinstance(v, int) if integer else isinstance(v, (int, float))
        if isinstance(v, bool) or not ok or not math.isfinite(v) or (lo is not None and v < lo) or (
                hi is not None and v > hi) or (positive and v <= 0):
            raise MatrixError(f"{where}: expected {expected}, got {v!r}")
        out.append(int(v) if integer else float(v))
    if len(set(out)) != len(out):
        raise MatrixError(f"{where}: {what} is listed twice in {value!r}")
    return tuple(out)


def _name_list(value, valid, what: str, where: str) -> tuple:
    if not isinstance(value, (list, tuple)) or not value or not all(isinstance(v, str) for v in value):
        raise MatrixError(f"{where}: expected a list of {what} names ({', '.join(valid)}), got {value!r}")
    for v in value:
        if v not in valid:
            raise MatrixError(f"{where}: unknown {what} {v!r}; expected one of {', '.join(valid)}")
    if len(set(value)) != len(value):
        raise MatrixError(f"{where}: a {what} is listed twice in {value!r}")
    return tuple(value)


#: the pavement name of a level runway (as taxisim run --pavement flat): the base of events alone
FLAT = "flat"
NO_EVENT = "none"


def _presets():
    from profiles.psd_models import preset_names
    return (*preset_names(), FLAT)


def _event_sets(value, where: str) -> tuple:
    """The events axis: each entry "none", one event spec, or a list of specs (the events of one case);
    specs read by :func:`profiles.events.parse_event` and kept in its canonical form."""
    from profiles.events import parse_event

    expected = (f'a list whose entries are "{NO_EVENT}", an event spec (e.g. '
                '"1-cosine:height=0.03,length=10,at=200") or a list of specs')
    if not isinstance(value, (list, tuple)) or not value:
        raise MatrixError(f"{where}: expected {expected}, got {value!r}")
    out = []
    for entry in value:
        specs = [] if entry == NO_EVENT else [entry] if isinstance(entry, str) else entry
        if not isinstance(specs, (list, tuple)) or not all(isinstance(x, str) for x in specs) or (
                entry != NO_EVENT and not specs):
            raise MatrixError(f"{where}: expected {expected}, got {entry!r}")
        out.append(tuple(parse_event(x, where).spec() for x in specs))
    if len(set(out)) != len(out):
        raise MatrixError(f"{where}: an event set is listed twice in {value!r}")
    return tuple(out)


@dataclass(frozen=True)
class Axis:
    """One axis of the matrix: its key (matrix file) and option (command line), its check.

    ``values(matrix, kind)``: the axis' values for a scenario kind (a one-value tuple where it does not
    apply); ``field``: the case key it sets.
    """

    key: str
    option: str
    field: str
    check: object
    values: object
    help: str


def _surfaces(m, kind):
    return (*({"pavement": p, "seed": s} for p in m.pavements if p != FLAT for s in m.seeds),
            *({"pavement": FLAT} for p in m.pavements if p == FLAT),
            *({"profile": p} for p in m.profiles))


#: the axes of a matrix, in the order a case is labelled (events: one more row, applied in _case_inputs)
AXES = (
    Axis("scenarios", "--scenarios", "scenario",
         lambda v, w: _name_list(v, tuple(SCENARIO_KINDS), "scenario", w),
         lambda m, k: (k.name,), "scenarios: " + ", ".join(SCENARIO_KINDS)),
    Axis("speeds_kmh", "--speeds", "speed_kmh",
         lambda v, w: _number_list(v, "a speed", w, hi=MAX_SPEED_KMH, unit="[km/h]", positive=True),
         lambda m, k: m.speeds_kmh if k.speeds else (None,), "taxi speeds [km/h]"),
    Axis("mass_cases", "--mass-cases", "mass_case",
         lambda v, w: _name_list(v, MASS_CASES, "mass case", w),
         lambda m, k: m.mass_cases if k.mass_case is None else (k.mass_case,),
         "taxi mass cases (a takeoff/landing runs at its own)"),
    Axis("pavements", "--pavements", "surface",
         lambda v, w: _name_list(v, _presets(), "pavement preset", w), _surfaces,
         "synthesised pavements (roughness presets)"),
    Axis("seeds", "--seeds", "surface",
         lambda v, w: _number_list(v, "a seed", w, 0, 2**32 - 1, integer=True), None,
         "profile seeds of every synthesised pavement"),
    Axis("profiles", "--profiles", "surface",
         lambda v, w: _paths(v, w), None, "replayed profile files"),
    Axis("events", "--events", "events", _event_sets, lambda m, k: m.events,
         "discrete-event sets added to every surface (SPEC section 18)"),
)
AXIS_KEYS = tuple(a.key for a in AXES)
#: the other keys of a matrix file (settings shared by every case)
SETTING_KEYS = ("aircraft", "mode", "duration_s", "coherence", "tyre_envelope_m", "profile_reading")
READING_KEYS = ("units", "distance_units", "elevation_units", "fill", "despike", "delimiter", "columns", "highpass_m")
#: the command-line option of each setting and reading key (errors name it when the matrix comes from there)
OPTION_OF = {"aircraft": "--aircraft", "mode": "--linear", "duration_s": "--duration", "coherence": "--coherence",
             "tyre_envelope_m": "--tyre-envelope",
             "profile_reading": "--units", "units": "--units", "distance_units": "--distance-units",
             "elevation_units": "--elevation-units", "fill": "--fill", "despike": "--despike",
             "delimiter": "--delimiter", "columns": "--columns", "highpass_m": "--highpass"}


def _paths(value, where: str) -> tuple:
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) and v for v in value):
        raise MatrixError(f"{where}: expected a list of profile file names, got {value!r}")
    return tuple(value)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass(frozen=True)
class Matrix:
    """A checked matrix of conditions (see the module docstring for the keys and their meaning).

    ``profiles`` are absolute paths; ``reading`` the profile-reading options; ``profile_sha256`` the
    files' digests (a changed file is another study).
    """

    scenarios: tuple = ("taxi",)
    speeds_kmh: tuple = (REFERENCE_SPEED_KMH,)
    mass_cases: tuple = ("taxi",)
    pavements: tuple = (DEFAULT_PRESET,)
    seeds: tuple = (1,)
    profiles: tuple = ()
    events: tuple = ((),)
    aircraft: str = DEFAULT_AIRCRAFT
    mode: str = NONLINEAR
    duration_s: float = DEFAULT_DURATION_S
    coherence: str = "isotropic"
    tyre_envelope_m: float | None = None
    reading: dict = field(default_factory=dict)
    profile_sha256: tuple = ()

    @classmethod
    def from_dict(cls, raw: dict, source: str, base_dir=None, options: bool = False) -> Matrix:
        """Check a matrix given as a dict (a parsed file, or the command-line lists) and build it.

        ``source``: the file name (or "command line") that error messages name; ``options``: name the
        command-line option instead of the file key; ``base_dir``: where relative profile paths start.
        """
        from profiles.coherence import COHERENCE_KINDS

        axis_by_key = {a.key: a for a in AXES}

        def where(key):
            if options:
                return axis_by_key[key].option if key in axis_by_key else OPTION_OF[key]
            return f"{source}: key {key!r}"

        unknown = [k for k in raw if k not in AXIS_KEYS + SETTING_KEYS]
        if unknown:
            raise MatrixError(f"{source}: unknown key {unknown[0]!r}; expected one of "
                              f"{', '.join(AXIS_KEYS + SETTING_KEYS)}")
        kw = {}
        for a in AXES:
            if a.key in raw and raw[a.key] is not None:
                kw[a.key] = a.check(raw[a.key], where(a.key))
        if "profiles" in kw and "pavements" not in kw:
            kw["pavements"] = ()
        if not (kw.get("pavements", cls.pavements) or kw.get("profiles")):
            raise MatrixError(f"{where('pavements')}: no surface: give at least one pavement or profile")
        if FLAT in kw.get("pavements", ()) and not any(kw.get("events", cls.events)):
            raise MatrixError(f"{where('pavements')}: {FLAT} is a level runway: without an event nothing excites "
                              f"the aircraft; give events or drop {FLAT}")
        if "seeds" in kw and not [p for p in kw.get("pavements", cls.pavements) if p != FLAT]:
            raise MatrixError(f"{where('seeds')}: seeds are for synthesised pavements; none is given")
        aircraft = raw.get("aircraft", DEFAULT_AIRCRAFT)
        if not isinstance(aircraft, str) or not aircraft:
            raise MatrixError(f"{where('aircraft')}: expected a built-in aircraft name or a TOML file, "
                              f"got {aircraft!r}")
        if base_dir is not None and aircraft.endswith(".toml") and not Path(aircraft).is_absolute():
            aircraft = str((Path(base_dir) / aircraft).resolve())
        kw["aircraft"] = aircraft
        mode = raw.get("mode", NONLINEAR)
        if mode not in (NONLINEAR, LINEAR):
            raise MatrixError(f"{where('mode')}: expected {NONLINEAR!r} or {LINEAR!r}, got {mode!r}")
        kw["mode"] = mode
        dur = raw.get("duration_s", DEFAULT_DURATION_S)
        if isinstance(dur, bool) or not isinstance(dur, (int, float)) or not math.isfinite(dur) \
                or dur < MIN_DURATION_S:
            raise MatrixError(f"{where('duration_s')}: expected the analysed time of a taxi case in s, a number "
                              f">= {MIN_DURATION_S:g} (one period of the band's {DEFAULT_BAND_HZ[0]:g} Hz edge), "
                              f"got {dur!r}")
        if "duration_s" in raw and "taxi" not in kw.get("scenarios", cls.scenarios):
            raise MatrixError(f"{where('duration_s')}: the duration is a taxi case's; takeoff and landing run "
                              "their whole roll: drop it or add taxi to the scenarios")
        kw["duration_s"] = float(dur)
        coh = raw.get("coherence", "isotropic")
        if coh not in COHERENCE_KINDS:
            raise MatrixError(f"{where('coherence')}: expected one of {', '.join(COHERENCE_KINDS)}, got {coh!r}")
        kw["coherence"] = coh
        lc = raw.get("tyre_envelope_m")
        if lc is not None:
            if isinstance(lc, bool) or not isinstance(lc, (int, float)) or not math.isfinite(lc) or not (
                    0 < lc <= MAX_CONTACT_LENGTH_M):
                raise MatrixError(f"{where('tyre_envelope_m')}: expected a tyre contact length in m, > 0 and <= "
                                  f"{MAX_CONTACT_LENGTH_M:g}, got {lc!r}")
            kw["tyre_envelope_m"] = float(lc)
        scen = kw.get("scenarios", cls.scenarios)
        kinds = [SCENARIO_KINDS[s] for s in scen]
        for key, applies in (("speeds_kmh", any(k.speeds for k in kinds)),
                             ("mass_cases", any(k.mass_case is None for k in kinds))):
            if key in kw and not applies:
                raise MatrixError(f"{where(key)}: applies to taxi cases only (takeoff and landing have their own "
                                  "speed history and mass case): drop it or add taxi to the scenarios")
        reading = raw.get("profile_reading", {})
        if not isinstance(reading, dict):
            raise MatrixError(f"{where('profile_reading')}: expected a table of {', '.join(READING_KEYS)}")
        for k, v in reading.items():
            w = OPTION_OF.get(k, k) if options else f"{source}: key 'profile_reading.{k}'"
            if k not in READING_KEYS:
                raise MatrixError(f"{w}: unknown key; expected one of {', '.join(READING_KEYS)}")
            if k == "highpass_m":
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                    raise MatrixError(f"{w}: expected a cutoff wavelength in m >= 0 (0: none), got {v!r}")
            elif k == "fill":
                if v != "interpolate":
                    raise MatrixError(f"{w}: expected \"interpolate\", got {v!r}")
            elif k == "despike":
                if not isinstance(v, bool):
                    raise MatrixError(f"{w}: expected true or false, got {v!r}")
            elif k == "delimiter":
                if not isinstance(v, str) or not v:
                    raise MatrixError(f"{w}: expected a delimiter character, got {v!r}")
            elif k == "columns":
                if (not isinstance(v, (list, tuple)) or len(v) not in (2, 4) or len(set(v)) != len(v)
                        or not all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in v)):
                    raise MatrixError(f"{w}: expected the distance and 1 or 3 elevation column numbers "
                                      f"(distinct, >= 0), got {v!r}")
            else:
                from profiles.profile_io import UNITS_M
                if v not in UNITS_M:
                    raise MatrixError(f"{w}: expected one of {', '.join(UNITS_M)}, got {v!r}")
        if reading and not kw.get("profiles"):
            raise MatrixError(f"{where('profile_reading')}: says how profiles are read; no profile is given")
        if kw.get("profiles"):
            paths = []
            for p in kw["profiles"]:
                path = Path(p) if base_dir is None or Path(p).is_absolute() else Path(base_dir) / p
                if not path.is_file():
                    raise MatrixError(f"{where('profiles')}: {p}: no such file")
                paths.append(str(path.resolve()))
            kw["profiles"] = tuple(paths)
            kw["profile_sha256"] = tuple(_digest(Path(p)) for p in paths)
        kw["reading"] = {k: (float(v) if k == "highpass_m" else list(v) if k == "columns" else v)
                         for k, v in reading.items()}
        return cls(**kw)

    @classmethod
    def from_toml(cls, path) -> Matrix:
        """Read and check a matrix file (one-line :class:`MatrixError` naming the file and the key)."""
        path = Path(path)
        try:
            raw = tomllib.loads(path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise MatrixError(f"{path}: cannot read the matrix file: {exc.strerror or exc}") from None
        except UnicodeDecodeError:
            raise MatrixError(f"{path}: not a text file; a matrix is a TOML file") from None
        except tomllib.TOMLDecodeError as exc:
            raise MatrixError(f"{path}: not valid TOML: {str(exc).splitlines()[0]}") from None
        return cls.from_dict(raw, str(path), base_dir=path.parent)

    def as_dict(self) -> dict:
        """The matrix as JSON values (the results file's header: everything that fixes the results)."""
        return {"scenarios": list(self.scenarios), "speeds_kmh": list(self.speeds_kmh),
                "mass_cases": list(self.mass_cases), "pavements": list(self.pavements), "seeds": list(self.seeds),
                "profiles": list(self.profiles), "profile_sha256": list(self.profile_sha256),
                "events": [list(e) for e in self.events],
                "aircraft": self.aircraft, "mode": self.mode, "duration_s": self.duration_s,
                "coherence": self.coherence, "tyre_envelope_m": self.tyre_envelope_m,
                "profile_reading": dict(self.reading), "engine": "fast"}

    def header(self) -> dict:
        return {"format": FORMAT, "version": FORMAT_VERSION, "matrix": self.as_dict()}

    def cases(self) -> list:
        """Every case, in matrix order (scenario, speed, mass case, surface, events), without repeats (and
        without a level runway with no event)."""
        out, seen = [], set()
        for s in self.scenarios:
            kind = SCENARIO_KINDS[s]
            axes = [a for a in AXES if a.values is not None]
            for combo in itertools.product(*(a.values(self, kind) for a in axes)):
                case = {a.field: v for a, v in zip(axes, combo)}
                if case["surface"].get("pavement") == FLAT and not case["events"]:
                    continue  # a level runway without an event: nothing excites the aircraft
                key = repr(sorted(case.items()))
                if key not in seen:
                    seen.add(key)
                    out.append(case)
        return out

    def tasks(self) -> list:
        """One task per case: its label, index, spec, the matrix's settings (JSON, the identity) and the
        aircraft the matrix names, loaded here once (in this process: the tasks carry the object, a worker
        never reads the file; docs/ARCHITECTURE.md)."""
        from psd_reference.aircraft import load_aircraft

        settings = self.as_dict()
        ac = load_aircraft(self.aircraft)
        return [{"case": case_label(c), "index": i, "spec": c, "settings": settings, "aircraft": ac}
                for i, c in enumerate(self.cases())]


def case_label(case: dict) -> str:
    """A case in words: ``taxi 80 km/h, taxi mass, asphalt-china seed 1``."""
    parts = [case["scenario"]]
    if case.get("speed_kmh") is not None:
        parts[0] += f" {case['speed_kmh']:g} km/h"
    parts.append(f"{case['mass_case']} mass")
    surf = case["surface"]
    parts.append(Path(surf["profile"]).name if "profile" in surf else
                 f"{surf['pavement']} seed {surf['seed']}" if "seed" in surf else surf["pavement"])
    if case.get("events"):
        parts.append(" + ".join(case["events"]))
    return ", ".join(parts)


# ---------------------------------------------------------------------------------------------- the runs
def _read_profile(path: str, reading: dict):
    from profiles.profile_io import read_profile
    units = reading.get("units")
    columns = reading.get("columns")
    return read_profile(path, distance_unit=reading.get("distance_units") or units,
                        elevation_unit=reading.get("elevation_units") or units, fill=reading.get("fill"),
                        delimiter=reading.get("delimiter"), columns=None if columns is None else tuple(columns),
                        despike=bool(reading.get("despike", False)))


def _case_inputs(case: dict, settings: dict, cache: dict, aircraft):
    """(aircraft, scenario, excitation) of one case, built as ``taxisim run`` builds its run.

    ``aircraft``: the matrix's, loaded (a task's ``"aircraft"``), at any mass case of its file; ``cache``
    shares the aircraft at each mass case, profiles read and scenarios between the cases of one batch.
    """
    from profiles.psd_models import get_preset

    from .. import excitation

    kind = SCENARIO_KINDS[case["scenario"]]
    ac_key = ("aircraft", settings["aircraft"], case["mass_case"])
    if ac_key not in cache:
        cache[ac_key] = aircraft.at_mass_case(case["mass_case"])
    ac = cache[ac_key]
    sc_key = ("scenario", case["scenario"], case.get("speed_kmh"), case["mass_case"])
    if sc_key not in cache:
        cache[sc_key] = kind.build(ac, case, settings["duration_s"])
    scenario = cache[sc_key]
    surf = case["surface"]
    if surf.get("pavement") == FLAT:
        exc = excitation.flat(ac, scenario.distance + scenario.run_out_distance,
                              contact_length=settings["tyre_envelope_m"], lead_in_m=scenario.lead_in_distance)
    elif "pavement" in surf:
        exc = excitation.synthesised(ac, get_preset(surf["pavement"]),
                                     scenario.distance + scenario.run_out_distance, seed=surf["seed"],
                                     coherence=settings["coherence"], contact_length=settings["tyre_envelope_m"],
                                     lead_in_m=scenario.lead_in_distance)
    else:
        pr_key = ("profile", surf["profile"])
        if pr_key not in cache:
            cache[pr_key] = _read_profile(surf["profile"], settings["profile_reading"])
        hp = settings["profile_reading"].get("highpass_m", DEFAULT_HIGHPASS_M)
        exc = excitation.measured(ac, cache[pr_key], scenario.distance, highpass_wavelength=hp or None,
                                  contact_length=settings["tyre_envelope_m"], lead_in_m=scenario.lead_in_distance,
                                  run_out_m=scenario.run_out_distance)
    return ac, scenario, excitation.with_events(exc, _events(case))


def _events(case: dict) -> tuple:
    from profiles.events import parse_event
    return tuple(parse_event(s, "events") for s in case.get("events", ()))


def _window(result) -> np.ndarray:
    """Rows of the statistics window 0 <= t <= duration (the scenario without lead-in and run-out)."""
    sel = result.t >= result.stats_start - 1e-12
    if result.stats_end is not None:
        sel &= result.t <= result.stats_end + 1e-12
    return sel


def case_extremes(result) -> dict:
    """What a case records (JSON values): each response's max and min with its time and CG position, the
    bottoming onsets per gear and the time of the first, over the statistics window of ``result``."""
    from ..outputs import count_onsets

    sel = _window(result)
    t, s = result.t[sel], result.s[sel]
    static = result.settings["static_wheel_loads_N"]
    out = {}
    for r in RESPONSES:
        x = np.asarray(result.series[r.series])[sel]
        if r.per_static is not None:
            x = x / static[r.per_static]
        i, j = int(np.argmax(x)), int(np.argmin(x))
        # + 0.0: a zero load (a wheel off the ground) is written 0, not -0
        out[r.name] = {"max": float(x[i]) + 0.0, "t_max": float(t[i]), "s_max": float(s[i]),
                       "min": float(x[j]) + 0.0, "t_min": float(t[j]), "s_min": float(s[j])}
    limits = result.settings.get("stroke_limits_m")
    bottoming = {}
    for g in GEAR_NAMES:
        if limits is None:
            bottoming[g] = {"count": None, "t_first": None}
            continue
        beyond = np.asarray(result.series[f"stroke_{g}"])[sel] > limits[g][0]
        n = count_onsets(beyond)
        bottoming[g] = {"count": n, "t_first": float(t[int(np.argmax(beyond))]) if n else None}
    return {"extremes": out, "bottoming": bottoming, "static_wheel_loads_N": list(static),
            "liftoff_events": int(sum(result.liftoff_events.values())),
            "solve_s": float(result.timing["solve_s"])}


class CaseFailure(RuntimeError):
    """A case's run failed (the solver diverged): names the case."""

    def __init__(self, label: str, message: str):
        super().__init__(label, message)  # all in args, so that it pickles back from a worker
        self.label, self.message = label, message

    def __str__(self) -> str:
        return f"case {self.label!r}: {self.message}"


def run_case_batch(tasks: list) -> list:
    """The records of many cases, in compiled batch calls of the fast engine (:func:`mbs.simulate.run_batch`).

    A module-level function of the tasks only (worker processes and cluster workers import it).
    """
    from .. import simulate

    cache = {}
    specs = []
    for t in tasks:
        ac, sc, exc = _case_inputs(t["spec"], t["settings"], cache, t["aircraft"])
        specs.append(simulate.RunSpec(ac, sc, exc, mode=t["settings"]["mode"]))
    # in a worker process of a pool (one per core) a case is one serial compiled call: numba's threads on
    # top of the workers would only oversubscribe the cores, and a batch of cases on distinct roads would
    # only copy their road pieces into one array; in the main process (--workers 1) the cases of a batch
    # share the cores in one prange call
    worker = in_worker()
    try:
        return simulate.run_batch(specs, engine="fast", reduce=case_extremes,
                                  max_runs=1 if worker else len(specs), parallel=False if worker else None)
    except simulate.BatchRunError as err:
        raise CaseFailure(tasks[err.runs[0]]["case"], str(err)) from None


# ------------------------------------------------------------------------------------------ the envelope
@dataclass(frozen=True)
class EnvelopeResult:
    """The envelope of a matrix.

    Attributes
    ----------
    matrix : Matrix
    cases : tuple of dict (matrix order; each ``spec`` and ``label``)
    records : tuple of dict (per case: :func:`case_extremes`)
    envelope : dict
        ``{response: {"max": {value, case, index, t, s}, "min": {...}}}`` and
        ``{"bottoming_<g>": {"total", "max": {value, case, index, t}}}``.
    """

    matrix: Matrix
    cases: tuple
    records: tuple
    envelope: dict

    def table(self, name: str, which: str) -> np.ndarray:
        """Per case, the ``which`` ("max"/"min") of response ``name``."""
        return np.array([r["extremes"][name][which] for r in self.records])


def envelope_of(matrix: Matrix, records: dict) -> EnvelopeResult:
    """The envelope from the finished records ``{(label, index): record}`` of every case."""
    tasks = matrix.tasks()
    missing = [t["case"] for t in tasks if (t["case"], t["index"]) not in records]
    if missing:
        raise InputError(f"{len(missing)} cases are not finished, e.g. {missing[0]!r}")
    recs = tuple(records[(t["case"], t["index"])] for t in tasks)
    env = {}
    for name in RESPONSE_NAMES:
        env[name] = {}
        for which, pick in (("max", np.argmax), ("min", np.argmin)):
            vals = np.array([r["extremes"][name][which] for r in recs])
            k = int(pick(vals))  # the first case in matrix order on a tie
            e = recs[k]["extremes"][name]
            env[name][which] = {"value": float(vals[k]), "case": tasks[k]["case"], "index": k,
                                "t": e[f"t_{which}"], "s": e[f"s_{which}"]}
    for g, name in zip(GEAR_NAMES, BOTTOMING):
        counts = [r["bottoming"][g]["count"] for r in recs]
        if any(c is None for c in counts):
            env[name] = None
            continue
        k = int(np.argmax(counts))
        env[name] = {"total": int(sum(counts)), "cases_with": int(sum(c > 0 for c in counts)),
                     "max": {"value": int(counts[k]), "case": tasks[k]["case"], "index": k,
                             "t": recs[k]["bottoming"][g]["t_first"]}}
    return EnvelopeResult(matrix=matrix, cases=tuple({"label": t["case"], **t["spec"]} for t in tasks),
                          records=recs, envelope=env)


def check_matrix(matrix: Matrix) -> None:
    """Check what every case needs before anything runs: the aircraft at each mass case, its gear laws, the
    replayed profiles (readable, long enough for every scenario). One-line InputError naming the problem."""
    from psd_reference.aircraft import load_aircraft

    from .. import excitation

    cases = matrix.cases()
    settings = matrix.as_dict()
    cache = {}
    base = load_aircraft(matrix.aircraft)  # the file read once; each mass case from it
    for mc in sorted({c["mass_case"] for c in cases}):
        ac = base.at_mass_case(mc)
        if matrix.mode == NONLINEAR:
            from ..gear import gear_laws
            gear_laws(ac)
        cache[mc] = ac
    for c in cases:
        surf = c["surface"]
        if c.get("events"):
            _check_event_stations(c, cache[c["mass_case"]], matrix, settings, cache)
        if "profile" not in surf:
            continue
        ac = cache[c["mass_case"]]
        sc = SCENARIO_KINDS[c["scenario"]].build(ac, c, matrix.duration_s)
        key = ("profile", surf["profile"])
        if key not in cache:
            try:
                cache[key] = _read_profile(surf["profile"], settings["profile_reading"])
            except InputError as exc:
                raise MatrixError(f"profile {surf['profile']}: {exc}") from None
        have = excitation.replay_distance(ac, cache[key])
        if have < sc.distance - 1e-6:
            raise MatrixError(f"profile {surf['profile']}: {have:.0f} m of CG travel, the case {case_label(c)!r} "
                              f"needs {sc.distance:.0f} m"
                              + (" (shorten duration_s or drop the speed)" if SCENARIO_KINDS[c["scenario"]].speeds
                                 else f" (the whole {c['scenario']} roll)"))


def _check_event_stations(case: dict, ac, matrix: Matrix, settings: dict, cache: dict) -> None:
    """Refuse an event that the wheels on its track do not pass in the case's analysed time (as ``taxisim
    run --event``): the runway from station 0 (synthesised or flat: the nose wheel's station at t = 0; a
    replay: its first station) to each wheel's station at the scenario's end (a replay's last at most)."""
    from profiles.events import check_within

    from .. import excitation

    sc_key = ("scenario", case["scenario"], case.get("speed_kmh"), case["mass_case"])
    if sc_key not in cache:
        cache[sc_key] = SCENARIO_KINDS[case["scenario"]].build(ac, case, matrix.duration_s)
    sc = cache[sc_key]
    surf = case["surface"]
    if "profile" in surf:  # the replay's own stations
        key = ("profile", surf["profile"])
        if key not in cache:
            cache[key] = _read_profile(surf["profile"], settings["profile_reading"])
        prof = cache[key]
        exc_key = ("replay layout", surf["profile"], sc_key)
        if exc_key not in cache:
            cache[exc_key] = excitation.measured(ac, prof, sc.distance, lead_in_m=sc.lead_in_distance,
                                                 run_out_m=sc.run_out_distance)
        first, limit = float(prof.x[0]), float(prof.x[-1])
    else:  # a synthesised runway is laid out as the flat one
        prof, exc_key = None, ("flat layout", sc_key)
        if exc_key not in cache:
            cache[exc_key] = excitation.flat(ac, sc.distance + sc.run_out_distance, lead_in_m=sc.lead_in_distance)
        first, limit = 0.0, math.inf
    last = np.minimum(cache[exc_key].wheel_positions([0.0, sc.distance])[1], limit)
    what = "the profile" if prof is not None else "the analysed runway"
    for ev in _events(case):
        on = [i for i, w in enumerate(ev.wheels) if w]
        check_within([ev], first, float(min(last[i] for i in on)),
                     f"{what} that every wheel on track={ev.track} passes in the case {case_label(case)!r}",
                     source="events")


def run_envelope(matrix: Matrix, path, executor=None, workers: int = 1, progress=None, mp_context=None,
                 batch_size: int = BATCH_CASES) -> EnvelopeResult:
    """Run (or resume) the cases of a matrix, appending each case's record to ``path``; the envelope.

    Dispatch, interrupt and resume rules: :func:`mbs.studies.runner.run_resumable` (rerun on the same
    file to resume; a file of another matrix is refused). Raises :class:`CaseFailure` for a case whose run
    failed (the cases finished before it are kept).
    """
    def record(task, out):
        return {"case": task["case"], "index": task["index"], "spec": task["spec"], **out}

    records = run_resumable(matrix.tasks(), path, matrix.header(), record, batch_fn=run_case_batch,
                            batch_size=batch_size, executor=executor, workers=workers, progress=progress,
                            mp_context=mp_context, kind=KIND)
    return envelope_of(matrix, records)


def read_cases(path, matrix: Matrix | None = None) -> dict:
    """Finished cases of a results file (``{(label, index): record}``)."""
    return read_records(path, None if matrix is None else matrix.header(), kind=KIND)
