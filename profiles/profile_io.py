"""The Profile object, its CSV/NPZ files, and readers for measured profiles.

A :class:`Profile` holds wheel-track elevations on a uniform longitudinal grid. It is written by
:func:`save_profile` as CSV (a ``# taxisim profile`` header with the metadata as JSON) or NPZ and read back
by :func:`load_profile` with identical arrays and metadata. Measured profiles are read from delimited text
(:func:`read_delimited`) or the UMTRI ERD text format (:func:`read_erd`); :func:`read_profile` picks the
reader from the file's content.

Units are never guessed. taxisim's own files are in metres; ERD files and delimited files whose column
header names units (``distance_m``, ``elevation_ft``, ``station [m]``, ``z (mm)``) are read in those units;
otherwise the caller gives them. A file whose units cannot be known, or whose elevations are implausible
in the unit stated, raises :class:`ProfileUnitError` with the evidence (station spacing and detrended
elevation standard deviation, read as metres and as feet).

Errors in a file raise :class:`ProfileFormatError` (a ``ValueError``) naming the file, the line, the field
and what was expected. Suspicious but readable input gives a warning (:class:`ProfileWarning`).

References
----------
SPEC.md section 6 (tracks y = 0, +b, -a), section 11 (profiles for time-domain runs).
UMTRI, "The ERD file format", Engineering Research Division, University of Michigan Transportation
Research Institute.
"""
from __future__ import annotations

import json
import math
import operator
import re
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import tables
from .errors import InputError

FORMAT_TAG = "taxisim profile v1"
#: the measured profile shipped with taxisim (a road, MIT, licence beside it: profiles/data/README.md)
MEASURED_PROFILE = Path(__file__).parent / "data" / "measured_road_profile_1.txt"

#: survey directions of a file (:func:`parse_direction`)
DIRECTIONS = ("forward", "reverse")
#: length units accepted for distance and elevation, in metres
UNITS_M = {"m": 1.0, "mm": 1e-3, "ft": 0.3048, "in": 0.0254}
_UNIT_ALIASES = {"m": "m", "meter": "m", "meters": "m", "metre": "m", "metres": "m",
                 "mm": "mm", "millimeter": "mm", "millimeters": "mm", "millimetre": "mm", "millimetres": "mm",
                 "ft": "ft", "feet": "ft", "foot": "ft",
                 "in": "in", "inch": "in", "inches": "in"}
#: unit words used in messages
_UNIT_WORDS = {"m": "metres", "mm": "millimetres", "ft": "feet", "in": "inches"}
#: length units a header may name that taxisim does not read (an error, not a column without a unit)
_OTHER_LENGTH_UNITS = {"cm", "dm", "km", "um", "\u00b5m", "\u03bcm", "micron", "microns", "nm", "mil", "mils",
                       "thou", "yd", "yard", "yards", "mi", "mile", "miles"}
#: a unit at the end of a column name: ``name_unit``, ``name [unit]``, ``name (unit)``
_UNIT_SUFFIX = re.compile(r"(?:_([^\W\d_]+)|[\[(]\s*([^\[\]()]+?)\s*[\])])\s*$")
#: delimiter names accepted by the readers; None splits on runs of whitespace
_DELIMITERS = {",": ",", "comma": ",", ";": ";", "semicolon": ";", "\t": "\t", "\\t": "\t", "tab": "\t",
               " ": None, "space": None, "whitespace": None}

#: plausible range of the detrended standard deviation of a runway/road profile [m]
PLAUSIBLE_STD_M = (1e-5, 0.5)
#: IRI [m/km] outside which elevations read in a stated unit are warned of as implausible for that unit: a
#: fifth of the smoothest surfaces (airport runways and superhighways, from about 0.5 m/km) and twice the
#: roughest (erosion gullies, about 24 m/km) on the World Bank IRI scale (Sayers, Gillespie, Paterson 1986,
#: World Bank Technical Paper 46). Reading metres as millimetres divides the IRI by 1000 (outside for any
#: real surface); millimetres as inches multiplies it by 25.4 (outside for surfaces rougher than 2 m/km).
#: The detrended standard deviation (PLAUSIBLE_STD_M) includes the vertical alignment and so cannot be
#: bounded this tightly.
PLAUSIBLE_IRI_M_PER_KM = (0.1, 50.0)
#: a station step longer than this many times the median spacing is a gap (stations missing), not jitter
GAP_FACTOR = 1.5
#: the longest gap in the stations bridged (by a straight line) without ``fill="interpolate"`` [m]. The
#: IRI's quarter car responds to wavelengths from about 1.2 m (Sayers 1995) and the ICAO straightedge is
#: 3 m long: a longer gap can hide a bump that decides an index, so bridging it must be asked for.
MAX_GAP_M = 1.0



class ProfileFormatError(InputError):
    """A profile file or array that cannot be used: the message names file, line, field and expectation."""


class ProfileLengthError(InputError):
    """A profile too short (or too coarse) for the requested segment or band; names the required length."""


class ProfileUnitError(ProfileFormatError):
    """The units of a measured profile are unknown, or implausible for its elevations; the message gives the
    evidence (station spacing, detrended elevation standard deviation) as read and in candidate units."""


class ProfileWarning(UserWarning):
    """Readable but suspicious input (resampled or filled stations)."""


def _jsonable(obj):
    """Provenance normalised to JSON types, so that a saved and reloaded profile compares equal."""
    def default(o):
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, (set, frozenset)):
            return sorted(o)
        return str(o)
    return json.loads(json.dumps(obj, default=default, allow_nan=True))


def _frozen_array(a, ndim=None):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Profile:
    """Elevations of one or more wheel tracks on a uniform grid.

    Parameters
    ----------
    x : array_like, shape (nx,)
        Longitudinal stations [m], uniformly spaced, increasing.
    tracks : array_like, shape (ntracks, nx)
        Elevation of each track [m] (a 1-D array is one track).
    y_offsets : array_like, shape (ntracks,)
        Lateral offset of each track, y to the right [m] (SPEC section 1).
    provenance : dict
        Where the profile came from: model, parameters, seed, band, amplitudes, source file, processing
        steps. Stored as JSON types.

    Notes
    -----
    Arrays are stored read-only; processing functions return new profiles.
    """

    x: np.ndarray
    tracks: np.ndarray
    y_offsets: np.ndarray
    provenance: dict = field(default_factory=dict)

    def __post_init__(self):
        x = _frozen_array(self.x)
        tracks = np.array(self.tracks, dtype=float)
        if tracks.ndim == 1:
            tracks = tracks[None, :]
        tracks.setflags(write=False)
        y = _frozen_array(np.atleast_1d(self.y_offsets))
        if x.ndim != 1 or x.size < 2:
            raise ProfileFormatError(f"profile: x must be a 1-D array of at least 2 stations, got shape {x.shape}")
        if tracks.ndim != 2 or tracks.shape[1] != x.size:
            raise ProfileFormatError(f"profile: tracks must have shape (ntracks, {x.size}), got {tracks.shape}")
        if y.shape != (tracks.shape[0],):
            raise ProfileFormatError(f"profile: {tracks.shape[0]} tracks need {tracks.shape[0]} y offsets, "
                                     f"got {y.size}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(tracks)) and np.all(np.isfinite(y))):
            raise ProfileFormatError("profile: x, tracks and y offsets must be finite")
        dxs = np.diff(x)
        dx = (x[-1] - x[0]) / (x.size - 1)
        if dx <= 0 or np.max(np.abs(dxs - dx)) > 1e-6 * dx:
            raise ProfileFormatError("profile: stations x must be uniformly spaced and increasing "
                                     "(resample measured profiles first)")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "tracks", tracks)
        object.__setattr__(self, "y_offsets", y)
        object.__setattr__(self, "provenance", _jsonable(dict(self.provenance)))

    @property
    def dx(self) -> float:
        """Station spacing [m]."""
        return float((self.x[-1] - self.x[0]) / (self.x.size - 1))

    @property
    def length(self) -> float:
        """Length covered by the stations, x[-1] - x[0] [m]."""
        return float(self.x[-1] - self.x[0])

    @property
    def ntracks(self) -> int:
        return int(self.tracks.shape[0])

    def replace(self, tracks=None, provenance_step: dict | None = None, **kwargs) -> "Profile":
        """A new profile with other tracks (same grid), appending a processing step to the provenance."""
        prov = dict(self.provenance)
        if provenance_step is not None:
            prov["processing"] = list(prov.get("processing", [])) + [provenance_step]
        return Profile(x=kwargs.get("x", self.x), tracks=self.tracks if tracks is None else tracks,
                       y_offsets=kwargs.get("y_offsets", self.y_offsets), provenance=prov)


# ---------------------------------------------------------------------------------------------------------
# taxisim's own files
# ---------------------------------------------------------------------------------------------------------

def _track_names(n):
    return [f"track{j}_m" for j in range(n)]


def save_profile(profile: Profile, path) -> Path:
    """Write a profile as CSV (``.csv``) or NPZ (``.npz``); full float64 precision.

    The CSV starts with comment lines ``# taxisim profile v1``, ``# y_offsets_m: [...]`` and
    ``# provenance: {...}`` (JSON), then the column header ``x_m,track0_m,...``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npz":
        with open(path, "wb") as fh:
            np.savez(fh, x=np.asarray(profile.x), tracks=np.asarray(profile.tracks),
                     y_offsets=np.asarray(profile.y_offsets),
                     provenance=np.array(json.dumps(profile.provenance)), format=np.array(FORMAT_TAG))
    elif suffix == ".csv":
        header = [f"# {FORMAT_TAG}",
                  f"# y_offsets_m: {json.dumps(profile.y_offsets.tolist())}",
                  f"# provenance: {json.dumps(profile.provenance)}",
                  ",".join(["x_m"] + _track_names(profile.ntracks))]
        data = np.column_stack([profile.x, profile.tracks.T]).tolist()
        with open(path, "w", newline="") as fh:
            fh.write("\n".join(header) + "\n")
            # repr: the shortest text that reads back as the same float64
            fh.write("\n".join(",".join(map(repr, row)) for row in data) + "\n")
    else:
        raise ProfileFormatError(f"{path}: unknown profile file type {suffix!r}; expected .csv or .npz")
    return path


def load_profile(path) -> Profile:
    """Read a profile written by :func:`save_profile` (CSV or NPZ)."""
    path = Path(path)
    if path.suffix.lower() == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                return Profile(x=z["x"], tracks=z["tracks"], y_offsets=z["y_offsets"],
                               provenance=json.loads(str(z["provenance"])))
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:  # a corrupt or foreign file
            if isinstance(exc, ProfileFormatError):
                raise
            raise ProfileFormatError(f"{path}: not a taxisim profile NPZ file ({exc})") from None
    lines = _read_lines(path)
    if not lines or lines[0].strip() != f"# {FORMAT_TAG}":
        raise ProfileFormatError(f"{path}, line 1: expected '# {FORMAT_TAG}' (a file written by taxisim)")
    meta = {}
    start = None
    for i, line in enumerate(lines[1:], start=2):
        if line.startswith("# "):
            key, _, value = line[2:].partition(": ")
            try:
                meta[key] = json.loads(value)
            except json.JSONDecodeError:
                raise ProfileFormatError(f"{path}, line {i}: field {key!r}: expected JSON, got {value[:40]!r}") \
                    from None
        else:
            start = i
            break
    if start is None or "y_offsets_m" not in meta:
        raise ProfileFormatError(f"{path}: missing 'y_offsets_m' metadata or column header")
    ncol = 1 + len(meta["y_offsets_m"])
    rows = []
    for i, line in enumerate(lines[start:], start=start + 1):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) != ncol:
            raise ProfileFormatError(f"{path}, line {i}: expected {ncol} columns, found {len(fields)}")
        try:
            row = [float(f) for f in fields]
        except ValueError:
            raise ProfileFormatError(f"{path}, line {i}: expected numbers, got {line.strip()[:60]!r}") from None
        for k, v in enumerate(row):
            if not math.isfinite(v):
                name = "x_m" if k == 0 else f"track{k - 1}_m"
                raise ProfileFormatError(f"{path}, line {i}, column {k + 1} ({name!r}): expected a finite number, "
                                         f"got {fields[k].strip()!r}")
        rows.append(row)
    data = np.array(rows, dtype=float).reshape(-1, ncol)
    return Profile(x=data[:, 0], tracks=data[:, 1:].T, y_offsets=meta["y_offsets_m"],
                   provenance=meta.get("provenance", {}))


# ---------------------------------------------------------------------------------------------------------
# measured profiles
# ---------------------------------------------------------------------------------------------------------

def normalise_unit(unit: str, what: str = "unit") -> str:
    """Canonical unit name ('m', 'mm', 'ft', 'in') or a ProfileFormatError listing the valid names."""
    key = str(unit).strip().lower().strip("[]()")
    if key not in _UNIT_ALIASES:
        raise ProfileFormatError(f"unknown {what} {unit!r}; valid: {', '.join(UNITS_M)}")
    return _UNIT_ALIASES[key]


def _optional_unit(unit, what):
    return None if unit is None else normalise_unit(unit, what)


def normalise_delimiter(delimiter: str) -> str | None:
    """The string to split fields on (None: runs of whitespace), or a one-line ProfileFormatError.

    Accepted: ``","`` (``"comma"``), ``";"`` (``"semicolon"``), ``"\\t"`` (``"tab"``, or the two characters
    backslash-t as typed on a command line), ``" "`` (``"space"``, ``"whitespace"``: any run of spaces/tabs).
    """
    key = delimiter.lower() if isinstance(delimiter, str) and delimiter.strip() else delimiter
    if not isinstance(key, str) or key not in _DELIMITERS:
        raise ProfileFormatError(f"unknown delimiter {delimiter!r}; valid: ',' (comma), ';' (semicolon), "
                                 f"'\\t' (tab), ' ' (whitespace)")
    return _DELIMITERS[key]


def _normalise_columns(columns) -> tuple[int, ...] | None:
    """0-based column indices (distance, then one or more elevation columns: 1 or 3 for a replay, any number
    for the lines of a survey), distinct and >= 0."""
    if columns is None:
        return None
    expected = "expected 0-based column indices (distance, then the elevation columns), distinct and >= 0"
    try:
        cols = tuple(operator.index(c) for c in columns)
    except TypeError:
        raise ProfileFormatError(f"columns: {expected}, got {columns!r}") from None
    if len(cols) < 2 or min(cols) < 0 or len(set(cols)) != len(cols):
        raise ProfileFormatError(f"columns: {expected}, got {columns!r}")
    return cols


def read_text_lines(path, what: str = "a text profile", error=None) -> list[str]:
    """The lines of a text file (:func:`profiles.tables.read_text_lines`; default error
    :class:`ProfileFormatError`)."""
    return tables.read_text_lines(path, what, error or ProfileFormatError)


def _read_lines(path) -> list[str]:
    return read_text_lines(path)


_is_comment = tables.is_comment
_parse_number = tables.parse_number


def header_unit(name: str) -> str | None:
    """The length unit a column name ends with (``distance_m``, ``station [m]``, ``z (mm)``, ``elev[ft]``).

    Returns the canonical unit, or None when the name names none (``elevation``, ``track_left``). A known
    length unit that taxisim does not read (``z [cm]``) raises :class:`ProfileFormatError`.
    """
    m = _UNIT_SUFFIX.search(name)
    if not m:
        return None
    token = (m.group(1) or m.group(2)).strip().lower()
    if token in _UNIT_ALIASES:
        return _UNIT_ALIASES[token]
    if token in _OTHER_LENGTH_UNITS:
        raise ProfileFormatError(f"column {name!r} is in {token}; taxisim reads {', '.join(UNITS_M)}: "
                                 f"convert the column")
    return None


def _reconcile_unit(given, named, what, field, where):
    """The unit to read a quantity in, and where it came from; a header unit contradicted by the caller
    is an error naming both. ``field`` says where the header names it (``column 'z (mm)'``)."""
    if named is not None and given is not None and named != given:
        raise ProfileFormatError(f"{where}: the header names the {what} unit {named} ({field}) but "
                                 f"{given} was given; drop the {what} unit option or correct the file")
    if named is not None:
        return named, "header"
    return given, (None if given is None else "given")


def _header_units(path, lineno, names):
    """(distance unit or None, elevation unit or None) named by a delimited file's column header."""
    where = f"{path}, line {lineno}"
    try:
        dist = header_unit(names[0])
        elev = [(n, header_unit(n)) for n in names[1:]]
    except ProfileFormatError as exc:
        raise ProfileFormatError(f"{where}: {exc}") from None
    named = {u for _, u in elev if u is not None}
    if len(named) > 1:
        listed = ", ".join(f"{n!r} ({u})" for n, u in elev)
        raise ProfileFormatError(f"{where}: elevation columns name different units: {listed}; expected one "
                                 f"elevation unit")
    if named and any(u is None for _, u in elev):
        without = ", ".join(repr(n) for n, u in elev if u is None)
        raise ProfileFormatError(f"{where}: the header names the unit of some elevation columns but not of "
                                 f"{without}; name it for every elevation column or for none")
    return dist, (named.pop() if named else None)


def _detrended_std(values, x=None) -> float:
    """Largest standard deviation, over columns, of ``values`` (nx, ncol) about a least-squares line in x
    (default: the sample index); NaNs are left out."""
    v = np.asarray(values, dtype=float).reshape(len(values), -1)
    s = np.arange(v.shape[0], dtype=float) if x is None else np.asarray(x, dtype=float)
    stds = []
    for col in v.T:
        ok = np.isfinite(col) & np.isfinite(s)
        if ok.sum() < 3:
            continue
        A = np.column_stack([np.ones(ok.sum()), s[ok] - s[ok].mean()])
        coef, *_ = np.linalg.lstsq(A, col[ok], rcond=None)
        stds.append(float(np.std(col[ok] - A @ coef)))
    return max(stds) if stds else 0.0


def _length(v_m: float) -> str:
    """A length [m] in a readable unit: km, m, mm or um, 3 significant digits."""
    a = abs(v_m)
    for lower, scale, unit in ((1e3, 1e3, "km"), (0.1, 1.0, "m"), (1e-4, 1e-3, "mm"), (0.0, 1e-6, "um")):
        if a >= lower and a > 0:
            return f"{v_m / scale:.3g} {unit}"
    return "0 m"


def _readings(raw: float, units) -> str:
    """``12.3 mm if metres, 3.75 mm if feet``: a number as read, taken in each of ``units``."""
    return ", ".join(f"{_length(raw * UNITS_M[u])} if {_UNIT_WORDS[u]}" for u in units)


def _unknown_unit_error(path, x, values, distance: bool, elevation: bool) -> ProfileUnitError:
    """The unit(s) cannot be known: refuse, with the evidence as read and in metres and feet."""
    what, option = (("units", "--units") if distance and elevation else
                    ("distance unit", "--distance-units") if distance else ("elevation unit", "--elevation-units"))
    evidence = []
    if distance:
        spacing = float(np.median(np.diff(np.asarray(x, dtype=float))))
        evidence.append(f"stations every {spacing:.3g} ({_readings(spacing, ('m', 'ft'))})")
    if elevation:
        std = _detrended_std(values, x)
        evidence.append(f"detrended elevation std {std:.3g} ({_readings(std, ('m', 'ft'))})")
    return ProfileUnitError(f"{path}: the file does not name its {what}; give {option} ({', '.join(UNITS_M)}): "
                            f"{', '.join(evidence)}")


def check_elevation_unit(tracks_m, unit: str, source: str = "profile", origin: str = "given") -> float:
    """Refuse elevations whose detrended standard deviation is implausible in the unit they were read in.

    The plausible range of a road or runway profile's detrended standard deviation is ``PLAUSIBLE_STD_M``
    (10 um to 0.5 m); outside it the unit is wrong (or the file is not a profile), and no other unit is
    guessed: the error gives the standard deviation as read and in each unit. A numerically flat profile
    (standard deviation below 1e-9 of its largest elevation) has no roughness to judge by and passes.

    Parameters
    ----------
    tracks_m : array_like, shape (ntracks, nx)
        Elevations on a uniform grid [m], converted from ``unit``.
    unit : {"m", "mm", "ft", "in"}
        The unit the elevations were read in.
    source : str
        The file, for the message.
    origin : str
        Where the unit came from (``"given"``, ``"header"``), for the message.

    Returns
    -------
    float
        The detrended standard deviation [m] (largest over tracks).

    Raises
    ------
    ProfileUnitError
        The standard deviation is outside ``PLAUSIBLE_STD_M``.
    """
    t = np.atleast_2d(np.asarray(tracks_m, dtype=float))
    if t.shape[1] < 3:
        return 0.0
    std = _detrended_std(t.T)
    lo, hi = PLAUSIBLE_STD_M
    if lo <= std <= hi or std <= 1e-9 * float(np.max(np.abs(t))):
        return std
    raw = std / UNITS_M[unit]
    raise ProfileUnitError(f"{source}: elevations read as {unit} ({origin}) have a detrended standard deviation of "
                           f"{_length(std)}, outside the plausible {_length(lo)} to {_length(hi)} of a road or "
                           f"runway profile; check the elevation unit (--elevation-units {', '.join(UNITS_M)}): "
                           f"detrended elevation std {raw:.3g} as read ({_readings(raw, UNITS_M)})")


def parse_direction(spec) -> tuple:
    """(direction, origin_m or None) of a survey direction ``forward``, ``reverse``, ``forward:S0``,
    ``reverse:S0`` (S0 in metres); see :func:`station_map`. ProfileFormatError naming the value otherwise."""
    text = "forward" if spec is None else str(spec).strip().lower()
    name, _, origin = text.partition(":")
    if name not in DIRECTIONS:
        raise ProfileFormatError(f"direction: expected forward, reverse, forward:S0 or reverse:S0 (S0 the runway "
                                 f"station [m] where the run's distance is 0), got {spec!r}")
    if not origin:
        return name, None
    try:
        s0 = float(origin)
    except ValueError:
        s0 = math.nan
    if not math.isfinite(s0):
        raise ProfileFormatError(f"direction {spec!r}: expected a finite station [m] after ':', got {origin!r}")
    return name, s0


def station_map(path, x_m, direction: str = "forward", origin_m: float | None = None):
    """Runway stations [m] of a file's distance column and the row order that makes them increase.

    ``forward``: the distance is the runway station (``forward:S0``: the station is S0 + distance).
    ``reverse``: the run went toward the threshold, the distance column holds runway stations, decreasing
    (``reverse:S0``: the distance counts from the run's start at station S0, the station is S0 - distance).

    Returns
    -------
    (stations_m, order) : ndarray, ndarray of int
        ``stations_m[order]`` is the file's rows in increasing station order.
    """
    x = np.asarray(x_m, dtype=float)
    if direction == "forward":
        return (x if origin_m is None else origin_m + x), np.arange(x.size)
    if origin_m is None:
        if x.size > 1 and x[-1] > x[0]:
            raise ProfileFormatError(f"{path}: direction reverse, but its distances increase ({x[0]:g} to {x[-1]:g} "
                                     f"m): a reverse run's file holds runway stations, decreasing; give "
                                     f"reverse:S0 when its distance counts from the run's start at station S0, or "
                                     f"forward")
        return x, np.arange(x.size)[::-1]
    return origin_m - x, np.arange(x.size)[::-1]


def _finish_measured(path, x, values, lines, names, distance_unit, elevation_unit, fill, y_offsets, fmt,
                     extra=None, unit_origin=None, despike=False, direction=None) -> Profile:
    """Common checks of measured stations and elevations; fill, despike, bridge gaps and resample as
    requested, then judge the elevations' plausibility (on the despiked values).

    ``distance_unit`` or ``elevation_unit`` None means the unit cannot be known: ProfileUnitError.
    ``direction``: None (the distances are increasing stations) or a survey direction
    (:func:`parse_direction`, :func:`station_map`): the rows are put in increasing runway-station order.
    """
    path = str(path)
    if fill not in (None, "none", "interpolate"):
        raise ProfileFormatError(f"unknown fill method {fill!r}; valid: interpolate")
    if len(x) < 2:
        raise ProfileFormatError(f"{path}: expected at least 2 data lines, found {len(x)}")
    if distance_unit is None or elevation_unit is None:
        raise _unknown_unit_error(path, x, values, distance_unit is None, elevation_unit is None)
    unit_origin = dict(unit_origin or {"distance": "given", "elevation": "given"})
    x = np.asarray(x, dtype=float) * UNITS_M[distance_unit]
    values = np.asarray(values, dtype=float) * UNITS_M[elevation_unit]  # (nx, ntracks), NaN = missing
    lines = np.asarray(lines)
    info = dict(extra or {})
    how = "increase"
    if direction is not None:
        name, origin = parse_direction(direction)
        x, order = station_map(path, x, name, origin)
        x, values, lines = x[order], values[order], lines[order]
        how = "increase" if name == "forward" and origin is None else (
            "decrease" if origin is None else "increase (from the run's start)")
        info["direction"] = {"direction": name, "origin_m": origin,
                             "rule": "forward: station = distance (+ S0); reverse: station = distance, decreasing "
                                     "(or S0 - distance); rows put in increasing station order"}
    bad = np.nonzero(np.diff(x) <= 0)[0]
    if bad.size:
        pairs = ", ".join(f"lines {lines[i]} and {lines[i + 1]} (x = {x[i]:g}, {x[i + 1]:g} m)" for i in bad[:5])
        more = f" and {bad.size - 5} more" if bad.size > 5 else ""
        raise ProfileFormatError(f"{path}: distance must {how} strictly; non-increasing or duplicate "
                                 f"stations at {pairs}{more}")
    missing = ~np.isfinite(values)
    if missing.any():
        rows = np.nonzero(missing.any(axis=1))[0]
        where = ", ".join(str(lines[i]) for i in rows[:10]) + (" ..." if rows.size > 10 else "")
        if fill != "interpolate":
            raise ProfileFormatError(f"{path}: {int(missing.sum())} missing elevation values (lines {where}); "
                                     f"expected numbers, or fill them with --fill interpolate")
        for j in range(values.shape[1]):
            ok = ~missing[:, j]
            if ok.sum() < 2:
                raise ProfileFormatError(f"{path}: column {names[j]!r} has fewer than 2 values")
            values[~ok, j] = np.interp(x[~ok], x[ok], values[ok, j])
        info["filled"] = {"count": int(missing.sum()), "x_m": x[rows].tolist(), "lines": lines[rows].tolist(),
                          "method": "linear interpolation (nearest value beyond the ends)"}
        warnings.warn(f"{path}: filled {int(missing.sum())} missing elevation values by linear interpolation "
                      f"at x = {', '.join(f'{v:g}' for v in x[rows][:10])} m (lines {where})", ProfileWarning,
                      stacklevel=3)
    processing = []
    if despike:
        from .preprocess import despike_tracks  # preprocess imports this module

        tracks, step = despike_tracks(x, values.T)
        values = tracks.T
        processing.append(step)
    x, values = _uniform_grid(path, x, values, lines, fill, info)
    check_elevation_unit(values.T, elevation_unit, path, unit_origin["elevation"])
    ntr = values.shape[1]
    if y_offsets is None:
        y_offsets = [0.0] * ntr
    y_offsets = list(np.atleast_1d(np.asarray(y_offsets, dtype=float)))
    if len(y_offsets) != ntr:
        raise ProfileFormatError(f"{path}: {ntr} elevation columns but {len(y_offsets)} track offsets given")
    prov = {"source": path, "format": fmt, "columns": list(names), "distance_unit": distance_unit,
            "elevation_unit": elevation_unit, "units_from": unit_origin, **info}
    if processing:
        prov["processing"] = processing
    prof = Profile(x=x, tracks=values.T, y_offsets=y_offsets, provenance=prov)
    check_roughness(prof, elevation_unit, path, unit_origin["elevation"])
    return prof


def _uniform_grid(path, x, values, lines, fill, info):
    """Stations and elevations (nx, ntracks) on the uniform grid of the median spacing.

    Gaps (steps longer than ``GAP_FACTOR`` spacings) are bridged by a straight line between the stations
    either side; a gap longer than ``MAX_GAP_M`` only with ``fill="interpolate"``. Other non-uniform
    stations are resampled by a cubic spline. Each is warned of (where, how long, how filled) and recorded
    in ``info`` (``"gaps"``, ``"resampled"``).
    """
    steps = np.diff(x)
    dx = float(np.median(steps))
    gap = steps > GAP_FACTOR * dx
    jitter = bool(np.any(np.abs(steps[~gap] - dx) > 1e-3 * dx))
    if not gap.any() and not jitter:
        # snap printing round-off onto the uniform grid through the first and last stations
        return x[0] + (x[-1] - x[0]) / (x.size - 1) * np.arange(x.size), values
    gaps = [{"from_m": float(x[i]), "to_m": float(x[i + 1]), "length_m": float(steps[i]),
             "lines": [int(lines[i]), int(lines[i + 1])]} for i in np.nonzero(gap)[0]]
    too_long = [g for g in gaps if g["length_m"] > MAX_GAP_M]
    if too_long and fill != "interpolate":
        g = too_long[0]
        more = f" ({len(too_long) - 1} more such gap{'s' * (len(too_long) > 2)} after it)" if len(too_long) > 1 else ""
        raise ProfileFormatError(
            f"{path}, lines {g['lines'][0]}-{g['lines'][1]}: a {g['length_m']:g} m gap in the stations "
            f"({g['from_m']:g} to {g['to_m']:g} m; spacing {dx:g} m){more}, longer than the {MAX_GAP_M:g} m "
            f"bridged unasked (a longer gap can hide a bump that decides an index); give --fill interpolate to "
            f"bridge it by a straight line, or split the profile there")
    from scipy.interpolate import CubicSpline

    nx = math.floor((x[-1] - x[0]) / dx + 1e-9) + 1
    xu = x[0] + dx * np.arange(nx)
    vu = CubicSpline(x, values, axis=0)(xu)
    if jitter:
        others = steps[~gap]
        info["resampled"] = {"method": "cubic spline", "dx_m": dx, "spacing_min_m": float(others.min()),
                             "spacing_max_m": float(others.max())}
        warnings.warn(f"{path}: stations are not uniformly spaced ({others.min():g}-{others.max():g} m"
                      f"{', gaps aside' if gaps else ''}); resampled to a uniform {dx:g} m grid by cubic "
                      f"interpolation", ProfileWarning, stacklevel=4)
    if gaps:
        k = np.clip(np.searchsorted(x, xu, side="right") - 1, 0, x.size - 2)
        inside = gap[k] & (xu > x[k]) & (xu < x[k + 1])
        for j in range(values.shape[1]):
            vu[inside, j] = np.interp(xu[inside], x, values[:, j])
        info["gaps"] = {"method": "linear interpolation (a straight line between the stations either side)",
                        "dx_m": dx, "gap_factor": GAP_FACTOR, "limit_m": MAX_GAP_M, "gaps": gaps}
        listed = ", ".join(f"{g['length_m']:g} m from {g['from_m']:g} to {g['to_m']:g} m (lines "
                           f"{g['lines'][0]}-{g['lines'][1]})" for g in gaps[:5])
        more = f" and {len(gaps) - 5} more" if len(gaps) > 5 else ""
        warnings.warn(f"{path}: {len(gaps)} gap{'s' * (len(gaps) > 1)} in the stations (spacing {dx:g} m) bridged "
                      f"by linear interpolation on the {dx:g} m grid: {listed}{more}", ProfileWarning,
                      stacklevel=4)
    return xu, vu


def check_roughness(profile: Profile, unit: str, source: str = "profile", origin: str = "given"):
    """Warn when a profile's IRI is implausible for any surface, a sign of a wrong elevation unit.

    The IRI (:func:`profiles.indices.iri`) of each track is compared with ``PLAUSIBLE_IRI_M_PER_KM``;
    outside it a :class:`ProfileWarning` gives the IRI as read and in each unit. Profiles shorter than the
    IRI needs, and numerically flat ones, are not judged. The IRI is taken on at most 40 000 stations at a
    spacing of at least 0.25 m (a judgement of orders of magnitude, not a result).

    Returns
    -------
    list of float or None
        The IRI of each track [m/km], None when not judged.
    """
    from .indices import IndexLengthError, iri

    t = np.asarray(profile.tracks)
    if np.ptp(t) <= 1e-9 * max(float(np.max(np.abs(t))), 1e-300) or profile.length <= 12.0:
        return None
    step = max(1, math.floor(0.25 / profile.dx + 1e-9))
    x = profile.x[::step][:40000]
    try:
        values = [iri(x, z[::step][:40000]).overall_m_per_km for z in t]
    except IndexLengthError:
        return None
    lo, hi = PLAUSIBLE_IRI_M_PER_KM
    bad = [v for v in values if not lo <= v <= hi]
    if bad:
        v = bad[0]
        side = f"below the {lo:g} m/km" if v < lo else f"above the {hi:g} m/km"
        raw = v / UNITS_M[unit]
        readings = ", ".join(f"{raw * UNITS_M[u]:.3g} if {_UNIT_WORDS[u]}" for u in UNITS_M)
        fix = ("the unit the file's header names" if origin == "header" else
               f"the elevation unit (--elevation-units {', '.join(UNITS_M)})")
        warnings.warn(f"{source}: elevations read as {unit} ({origin}) give an IRI of {v:.3g} m/km, {side} "
                      f"plausible for any surface (the smoothest runways about 0.5, the roughest unpaved tracks "
                      f"about 24); check {fix}: IRI [m/km] {readings}", ProfileWarning, stacklevel=4)
    return values


def read_delimited(path, distance_unit: str | None = None, elevation_unit: str | None = None,
                   fill: str | None = None, y_offsets=None, delimiter: str | None = None,
                   columns=None, despike: bool = False, direction=None) -> Profile:
    """Read a measured profile from delimited text: distance, then one elevation column per track.

    Comment lines (starting with ``#``, ``%`` or ``//``) and blank lines are skipped. The delimiter (comma,
    tab, semicolon or whitespace) is detected from the first non-comment line unless given; a first
    non-comment line with non-numeric fields is the column header. Missing values (empty, ``nan``, ``NA``)
    are an error unless ``fill="interpolate"``; an infinite value is an error. A gap in the stations (a
    step longer than ``GAP_FACTOR`` spacings) is bridged by a straight line with a warning naming it; a
    gap longer than ``MAX_GAP_M`` is an error unless ``fill="interpolate"``. Other non-uniform stations
    are resampled (cubic) with a warning. ``despike`` replaces isolated spikes
    (:func:`profiles.preprocess.despike_tracks`) before the plausibility checks: a hard one on the
    detrended standard deviation (:func:`check_elevation_unit`) and a warning on the IRI
    (:func:`check_roughness`).

    Units are never guessed: a header naming them (``distance_ft``, ``station [m]``, ``z (mm)``: a ``_unit``,
    `` [unit]`` or ``(unit)`` suffix) is honoured, else the units given are used; distance and elevation
    may differ.

    Parameters
    ----------
    path : path-like
    distance_unit, elevation_unit : {"m", "mm", "ft", "in"}, optional
        Units of the distance column and of the elevation columns; needed when the header does not name
        them, and must agree with it when it does.
    fill : None or "interpolate"
        Fill missing values and bridge gaps longer than ``MAX_GAP_M``, by linear interpolation.
    y_offsets : sequence of float, optional
        Lateral offsets [m] of the elevation columns (default 0 for each).
    delimiter : {",", ";", "\\t", " " or "whitespace"}, optional
        Field delimiter (default: detected); see :func:`normalise_delimiter`.
    columns : sequence of int, optional
        0-based indices of the distance column and of the elevation columns (1 or 3 for a replay, any
        number for a survey's lines), selecting them from a wider
        file (other columns are not read). Default: all columns, distance first.
    despike : bool
        Replace isolated spikes before the plausibility checks (recorded in ``provenance["processing"]``).
    direction : str, optional
        A survey line's direction (``forward``, ``reverse``, ``forward:S0``, ``reverse:S0``;
        :func:`station_map`): the distances become runway stations, the rows increasing. Default: the
        distances are increasing stations.

    Raises
    ------
    ProfileUnitError
        A unit neither named by the header nor given, or elevations implausible in their unit (the message
        gives the station spacing and detrended standard deviation as read, in metres and in feet).
    ProfileFormatError
        Unreadable file, unknown unit, delimiter or columns, a given unit contradicting the header, wrong
        column count or a column index beyond the line, text or an infinite value in a numeric column,
        missing values, non-increasing or duplicate stations, a gap longer than ``MAX_GAP_M`` (with the
        line numbers).
    """
    distance_unit = _optional_unit(distance_unit, "distance unit")
    elevation_unit = _optional_unit(elevation_unit, "elevation unit")
    auto = delimiter is None
    delim = None if auto else normalise_delimiter(delimiter)
    cols = _normalise_columns(columns)
    table = tables.read_columns(path, ("distance", "elevation"), what="a text profile", error=ProfileFormatError,
                                delimiter=tables.WHITESPACE if delim is None and not auto else delim,
                                delimiter_text=delimiter, columns=cols, fixed=False,
                                allow_missing=range(1, 10**6), description="distance, then one elevation per track")
    if not table.lines:
        raise ProfileFormatError(f"{path}: no data lines; expected columns of distance and elevation")
    rows, linenos, names, header_line = table.values, list(table.lines), list(table.names), table.header_line
    origin = {"distance": "given", "elevation": "given"}
    if header_line is not None:
        named_d, named_e = _header_units(path, header_line, names)
        where = f"{path}, line {header_line}"
        distance_unit, origin["distance"] = _reconcile_unit(distance_unit, named_d, "distance",
                                                            f"column {names[0]!r}", where)
        elevation_unit, origin["elevation"] = _reconcile_unit(elevation_unit, named_e, "elevation",
                                                              f"column {names[1]!r}", where)
    data = rows
    extra = {} if cols is None else {"column_indices": list(cols)}
    return _finish_measured(path, data[:, 0], data[:, 1:], linenos, names[1:], distance_unit, elevation_unit,
                            fill, y_offsets, "delimited", extra=extra, unit_origin=origin, despike=despike,
                            direction=direction)


def read_erd(path, distance_unit: str | None = None, elevation_unit: str | None = None,
             fill: str | None = None, y_offsets=None, despike: bool = False, direction=None) -> Profile:
    """Read a profile in the UMTRI ERD text format (one channel per track, evenly spaced).

    Header: line 1 ``ERDFILEV2.00``; line 2 seven comma-separated numbers of which taxisim uses the
    number of channels (1st), the number of samples per channel (2nd), the station increment (6th) and
    the first station (7th; -1 or missing is read as 0); keyword lines (``TITLE``, ``UNITSNAM``/``UNITS``,
    ``XUNITS``, ``SCALFACT``, ``SHORTNAM``/``LABELS``); ``END``. The data section follows as text, one scan
    (all channels) after another. Units come from ``XUNITS``/``UNITSNAM``; a unit given must agree with
    them, and a unit the header lacks must be given (:class:`ProfileUnitError` otherwise). Binary ERD data
    (a separate .bin file) is not supported. ``fill``, ``despike`` and ``direction`` as for
    :func:`read_delimited` (ERD stations increase: a reverse run needs ``reverse:S0``).
    """
    distance_unit = _optional_unit(distance_unit, "distance unit")
    elevation_unit = _optional_unit(elevation_unit, "elevation unit")
    lines = _read_lines(path)
    if not lines or not lines[0].strip().upper().startswith("ERDFILE"):
        raise ProfileFormatError(f"{path}, line 1: expected 'ERDFILEV2.00' (an ERD file)")
    if len(lines) < 3:
        raise ProfileFormatError(f"{path}: truncated ERD header; expected line 2 with 7 numbers and END")
    fields = [f.strip() for f in lines[1].split(",") if f.strip()]
    try:
        nums = [float(f) for f in fields]
    except ValueError:
        raise ProfileFormatError(f"{path}, line 2: expected comma-separated numbers (NCHAN, NSAMP, ..., DX, X0), "
                                 f"got {lines[1].strip()[:60]!r}") from None
    if len(nums) < 6:
        raise ProfileFormatError(f"{path}, line 2: expected 7 numbers (NCHAN, NSAMP, ..., DX, X0), found {len(nums)}")
    nchan, nsamp, dx = int(nums[0]), int(nums[1]), nums[5]
    x0 = nums[6] if len(nums) > 6 and nums[6] >= 0 else 0.0
    if nchan < 1 or nsamp < 2 or not (dx > 0):
        raise ProfileFormatError(f"{path}, line 2: expected NCHAN >= 1, NSAMP >= 2 and DX > 0, got "
                                 f"{nchan}, {nsamp}, {dx:g}")
    keys, key_lines = {}, {}
    end = None
    for i, line in enumerate(lines[2:], start=3):
        s = line.strip()
        if s.upper() == "END":
            end = i
            break
        if s:
            # ERD keywords fill the first 8 columns and may run into their values ("UNITSNAMmm")
            key, rest = line[:8].strip().upper(), line[8:]
            if key.isalpha():
                keys[key], key_lines[key] = rest.split(), i
    if end is None:
        raise ProfileFormatError(f"{path}: no END line; expected the ERD header to end with END")
    origin = {}
    ukey = "UNITSNAM" if keys.get("UNITSNAM") else "UNITS"
    try:
        named = {normalise_unit(u, f"elevation unit ({ukey})") for u in keys.get(ukey, [])[:nchan]}
        xunit = normalise_unit(keys["XUNITS"][0], "distance unit (XUNITS)") if keys.get("XUNITS") else None
    except ProfileFormatError as exc:
        raise ProfileFormatError(f"{path}: {exc}") from None
    if len(named) > 1:
        raise ProfileFormatError(f"{path}, line {key_lines[ukey]}: {ukey}: channels name different units "
                                 f"{sorted(named)}; expected one elevation unit")
    elevation_unit, origin["elevation"] = _reconcile_unit(elevation_unit, named.pop() if named else None,
                                                          "elevation", f"keyword {ukey}",
                                                          f"{path}, line {key_lines.get(ukey)}")
    distance_unit, origin["distance"] = _reconcile_unit(distance_unit, xunit, "distance", "keyword XUNITS",
                                                        f"{path}, line {key_lines.get('XUNITS')}")
    values, owner = [], []
    for i, line in enumerate(lines[end:], start=end + 1):
        for tok in line.replace(",", " ").split():
            try:
                v = _parse_number(tok)
            except ValueError:
                raise ProfileFormatError(f"{path}, line {i}: expected a number in the ERD data section, "
                                         f"got {tok!r}") from None
            if v is not None and math.isinf(v):
                raise ProfileFormatError(f"{path}, line {i}, channel {len(values) % nchan + 1}: expected a finite "
                                         f"number in the ERD data section, got {tok!r}")
            values.append(np.nan if v is None else v)
            owner.append(i)
    if not values and Path(str(path) + ".bin").exists():
        raise ProfileFormatError(f"{path}: binary ERD data (.bin) is not supported; expected text data after END")
    if len(values) != nchan * nsamp:
        raise ProfileFormatError(f"{path}: expected {nchan} x {nsamp} = {nchan * nsamp} values after END "
                                 f"(line {end}), found {len(values)}")
    data = np.array(values).reshape(nsamp, nchan)
    scale = keys.get("SCALFACT")
    if scale:
        try:
            data = data * np.array([float(s) for s in scale[:nchan]])
        except ValueError:
            raise ProfileFormatError(f"{path}: SCALFACT: expected {nchan} numbers, got {scale}") from None
    names = keys.get("SHORTNAM") or keys.get("LABELS") or [f"channel{j + 1}" for j in range(nchan)]
    x = x0 + dx * np.arange(nsamp)
    scan_lines = np.array(owner)[::nchan]
    return _finish_measured(path, x, data, scan_lines, names[:nchan], distance_unit, elevation_unit, fill,
                            y_offsets, "erd", extra={"title": " ".join(keys.get("TITLE", []))},
                            unit_origin=origin, despike=despike, direction=direction)


def _own_file_options(path, distance_unit, elevation_unit, delimiter, columns) -> None:
    """taxisim's own files are in metres with fixed columns: a contradicting option is an error."""
    for what, unit in (("distance", distance_unit), ("elevation", elevation_unit)):
        if unit is not None and normalise_unit(unit, f"{what} unit") != "m":
            raise ProfileFormatError(f"{path}: a taxisim profile file is in metres by definition, but the {what} "
                                     f"unit {unit} was given")
    if delimiter is not None or columns is not None:
        raise ProfileFormatError(f"{path}: a taxisim profile file has fixed columns; delimiter and columns apply "
                                 f"to delimited text only")


def reading_options(options) -> dict:
    """Keyword arguments of :func:`read_profile` from the reading options of a command (an object with the
    attributes ``units``, ``distance_units``, ``elevation_units``, ``fill``, ``delimiter``, ``columns``,
    ``despike``: the ``--units`` ... options; ``units`` gives both units unless one is given)."""
    return {"distance_unit": options.distance_units or options.units,
            "elevation_unit": options.elevation_units or options.units, "fill": options.fill,
            "delimiter": options.delimiter, "columns": options.columns, "despike": options.despike}


def read_profile(path, distance_unit: str | None = None, elevation_unit: str | None = None,
                 fill: str | None = None, y_offsets=None, delimiter: str | None = None,
                 columns=None, despike: bool = False, direction=None) -> Profile:
    """Read any supported profile file: taxisim CSV/NPZ, UMTRI ERD or delimited text (by content).

    The reading options are those of :func:`read_delimited`. taxisim's own files are in metres (a unit
    other than m is an error); ERD files take their units from the header; ``delimiter`` and ``columns``
    apply to delimited text only (an error with the other formats). ``despike`` applies to every format;
    ``direction`` (a survey line's, :func:`station_map`) to measured files (taxisim's own files are on
    increasing stations: only ``forward`` and ``forward:S0``, a shift, apply).
    """
    path = Path(path)
    if path.suffix.lower() != ".npz":
        lines = _read_lines(path)
        first = lines[0].strip() if lines else ""
    if path.suffix.lower() == ".npz" or first == f"# {FORMAT_TAG}":
        _own_file_options(path, distance_unit, elevation_unit, delimiter, columns)
        prof = load_profile(path)
        if direction is not None:
            name, origin = parse_direction(direction)
            if name != "forward":
                raise ProfileFormatError(f"{path}: a taxisim profile file is on increasing stations; direction "
                                         f"{direction!r} does not apply (forward or forward:S0)")
            if origin is not None:
                prof = prof.replace(x=origin + np.asarray(prof.x), provenance_step={"step": "stations",
                                                                                     "origin_m": origin})
        if despike:
            from .preprocess import despike as _despike  # preprocess imports this module
            prof = _despike(prof)
        return prof
    if first.upper().startswith("ERDFILE"):
        if delimiter is not None or columns is not None:
            raise ProfileFormatError(f"{path}: an ERD file has one channel per track; delimiter and columns "
                                     f"apply to delimited text only")
        return read_erd(path, distance_unit, elevation_unit, fill, y_offsets, despike, direction)
    return read_delimited(path, distance_unit, elevation_unit, fill, y_offsets, delimiter, columns, despike, direction)
