"""Aircraft parameter sets: TOML files loaded into validated frozen dataclasses.

References
----------
SPEC.md sections 3-5 (Table 2 data, static loads, nonlinear gear laws).
"""
from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

import numpy as np

from profiles.coherence import COHERENCE_KINDS
from profiles.errors import InputError
from profiles.psd_models import preset_names

from .laws import DEFAULT_STRUT_LAW, CubicStrut, LawError, strut_law

G = 9.80665  # standard gravity [m/s^2]
KMH = 1.0 / 3.6  # one km/h in m/s (km/h only at the edges)
DATA_DIR = Path(__file__).parent / "data"
MASS_CASES = ("taxi", "takeoff", "landing")
#: the built-in aircraft every command uses unless told otherwise
DEFAULT_AIRCRAFT = "b737-800"
GEAR_NAMES = ("n", "r", "l")  # nose, right main, left main: the order of every per-gear array
#: plausibility bound on a strut stroke limit [m]: airliner struts travel well under 1 m in all
MAX_STROKE_M = 2.0

#: (TOML table, key) of every linear parameter, in dataclass field order
_LINEAR_FIELDS = {
    "Ip": "inertia", "Ir": "inertia",
    "mn": "unsprung", "mr": "unsprung", "ml": "unsprung",
    "a": "geometry", "b": "geometry", "d": "geometry", "e": "geometry", "xp": "geometry",
    "Kn": "strut", "Kr": "strut", "Kl": "strut", "Cn": "strut", "Cr": "strut", "Cl": "strut",
    "kn": "tyre", "kr": "tyre", "kl": "tyre", "cn": "tyre", "cr": "tyre", "cl": "tyre",
}
#: every aircraft value the gear-law calibration depends on (SPEC section 5), Ms being the taxi mass: the
#: strut statistics of the linear PEM. xp only moves the pilot-station response and the static loads
#: enter no stroke, so neither is an input.
CALIBRATION_INPUTS = ("Ms", "Ip", "Ir", "mn", "mr", "ml", "a", "b", "d", "e",
                      "Kn", "Kr", "Kl", "Cn", "Cr", "Cl", "kn", "kr", "kl", "cn", "cr", "cl")
#: the calibration condition recorded beside them: speed [m/s], pavement preset, coherence, band [Hz],
#: frequency step [Hz]; the record then holds the strut law's shape (its ``SHAPE`` keys)
CALIBRATION_CONDITION = ("speed_mps", "pavement", "coherence", "band_hz", "df_hz")
#: the [nonlinear] fields beside the laws "nose" and "main" and the law's shape keys (``SHAPE``)
_NONLINEAR_META = ("calibration", "calibrated_from")
#: the optional per-gear tyre-law tables ([tyre_law.nose], [tyre_law.main]: ``law = name`` and the law's
#: own parameters; default the point tyre)
TYRE_LAW_GEARS = ("nose", "main")
#: the [strut_limits] tables and their fields: stroke available from the static position at rest [m]
STRUT_LIMIT_GEARS = ("nose", "main")
STRUT_LIMIT_FIELDS = ("compression", "extension")
#: the [aero] fields: lift at the CG on the ground ``F_L = 0.5 rho S CL v^2`` (SPEC section 9), the lift
#: coefficient per scenario (taxi, takeoff roll, landing roll)
AERO_FIELDS = ("wing_area_m2", "air_density_kgm3", "cl_taxi", "cl_takeoff", "cl_landing")
#: the [rolls] tables and their fields (SPEC section 9): a takeoff accelerates uniformly from rest over a
#: length, a landing decelerates uniformly from its touchdown speed
ROLL_FIELDS = {"takeoff": ("accel_mps2", "length_m"), "landing": ("speed_mps", "decel_mps2")}
#: the [touchdown] fields (SPEC section 17, 14 CFR 25.473 vertical case): pitch attitude at contact [deg]
#: (nose up, main gears first), how long the impact's lift (``--lift-ratio`` x weight) is held after
#: contact [s], and the time over which it then blends into the landing roll's lift [s]
TOUCHDOWN_FIELDS = ("pitch_deg", "lift_hold_s", "lift_dump_s")
#: the largest touchdown pitch attitude accepted [deg] (a transport's tail strikes the runway near 10-11 deg)
MAX_TOUCHDOWN_PITCH_DEG = 15.0


class ParameterError(InputError):
    """A parameter file or value is invalid; the message names the file and the field."""


def _number(value, where: str, field_name: str, allow_zero: bool = False, allow_negative: bool = False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where}: field '{field_name}' must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{where}: field '{field_name}' must be finite, got {value!r}")
    if not allow_negative and (value < 0 or (value == 0 and not allow_zero)):
        need = "non-negative" if allow_zero else "positive"
        raise ParameterError(f"{where}: field '{field_name}' must be {need}, got {value!r}")
    return value


def _per_gear(symbol: str, doc: str) -> property:
    """A read-only (n, r, l) view of the fields ``symbol + g`` for g in :data:`GEAR_NAMES` (e.g. Kn, Kr, Kl)."""
    return property(lambda self: tuple(getattr(self, symbol + g) for g in GEAR_NAMES), doc=doc)


#: the cubic strut law of SPEC section 5 under its historical name (one law of the registry,
#: :mod:`psd_reference.laws`)
GearLaw = CubicStrut


@dataclass(frozen=True)
class Aircraft:
    """One aircraft parameter set at one mass case (SPEC section 4); SI units.

    Gear order everywhere is nose, right main, left main (n, r, l).
    """

    name: str
    mass_case: str
    Ms: float
    Ip: float
    Ir: float
    mn: float
    mr: float
    ml: float
    a: float
    b: float
    d: float
    e: float
    xp: float
    Kn: float
    Kr: float
    Kl: float
    Cn: float
    Cr: float
    Cl: float
    kn: float
    kr: float
    kl: float
    cn: float
    cr: float
    cl: float
    #: nonlinear laws per gear key "nose" and "main" (None when the file has none)
    nonlinear: dict | None = field(default=None, compare=False)
    #: nonlinear-law metadata (shape assumptions, calibration condition), carried into outputs
    nonlinear_meta: dict | None = field(default=None, compare=False)
    source: str = field(default="<memory>", compare=False)
    #: sprung mass [kg] of every mass case of the file (``mass_cases[mass_case] == Ms``); the gear laws
    #: are calibrated at ``mass_cases["taxi"]`` whatever the mass case (SPEC section 5)
    mass_cases: dict | None = field(default=None, compare=False)
    #: strut stroke limits from the static position at rest [m]: ``{"nose"|"main": {"compression": c,
    #: "extension": x}}`` (None when the file has none); checked by time-domain runs, not by the model
    strut_limits: dict | None = field(default=None, compare=False)
    #: the lift model's wing area [m^2], air density [kg/m^3] and ground lift coefficients per scenario
    #: (:data:`AERO_FIELDS`; None when the file has no [aero]: no lift can be computed)
    aero: dict | None = field(default=None, compare=False)
    #: takeoff and landing roll parameters (:data:`ROLL_FIELDS`; None when the file has no [rolls])
    rolls: dict | None = field(default=None, compare=False)
    #: the [tyre_law.nose|main] tables (``law`` and the law's own parameters; None: the default tyre)
    tyre_law_tables: dict | None = field(default=None, compare=False)
    #: the touchdown case (:data:`TOUCHDOWN_FIELDS`; None when the file has no [touchdown])
    touchdown: dict | None = field(default=None, compare=False)

    def __post_init__(self):
        where = self.source
        for f in ("Ms", *_LINEAR_FIELDS):
            object.__setattr__(self, f, _number(getattr(self, f), where, f))
        cases = {self.mass_case: self.Ms} if self.mass_cases is None else dict(self.mass_cases)
        for case, value in cases.items():
            cases[case] = _number(value, where, f"mass_cases.{case}")
        if cases.get(self.mass_case) != self.Ms:
            raise ParameterError(f"{where}: field 'Ms' = {self.Ms!r} differs from 'mass_cases.{self.mass_case}'"
                                 f" = {cases.get(self.mass_case)!r}")
        object.__setattr__(self, "mass_cases", cases)
        if self.strut_limits is not None:
            object.__setattr__(self, "strut_limits", _strut_limits(self.strut_limits, where))
        if self.aero is not None:
            object.__setattr__(self, "aero", _aero(self.aero, where))
        if self.rolls is not None:
            object.__setattr__(self, "rolls", _rolls(self.rolls, where))
        if self.touchdown is not None:
            object.__setattr__(self, "touchdown", _touchdown(self.touchdown, where))

    def replace(self, **changes) -> Aircraft:
        """A copy with some parameters changed (validated again).

        ``mass_cases`` follows: a new Ms is the Ms of the (new) mass case, and a new mass case alone
        takes that case's Ms from ``mass_cases``.
        """
        if "mass_cases" not in changes:
            case = changes.get("mass_case", self.mass_case)
            if "Ms" in changes:
                changes["mass_cases"] = {**self.mass_cases, case: changes["Ms"]}
            elif case != self.mass_case:
                if case not in self.mass_cases:
                    raise ParameterError(f"{self.source}: missing field 'mass_cases.{case}'")
                changes["Ms"] = self.mass_cases[case]
        return dataclasses.replace(self, **changes)

    def at_mass_case(self, mass_case: str) -> Aircraft:
        """The same aircraft file at another of its mass cases (equal to ``load_aircraft(file, mass_case)``).

        How every study moves between mass cases (docs/ARCHITECTURE.md: an aircraft reaches a study as a
        loaded Aircraft; a worker process gets the object itself, never a name to load again).

        Raises
        ------
        ParameterError
            An unknown mass case, or one the file does not give (the loader's wording).
        """
        if mass_case == self.mass_case:
            return self
        if mass_case not in MASS_CASES:
            raise ParameterError(f"unknown mass case {mass_case!r}; valid: {', '.join(MASS_CASES)}")
        return self.replace(mass_case=mass_case)

    # --- gear-ordered views (n, r, l) ---
    unsprung_masses = _per_gear("m", "Unsprung masses [kg].")
    strut_stiffness = _per_gear("K", "Linear strut stiffnesses [N/m].")
    strut_damping = _per_gear("C", "Linear strut damping coefficients [N s/m].")
    tyre_stiffness = _per_gear("k", "Tyre stiffnesses [N/m].")
    tyre_damping = _per_gear("c", "Tyre damping coefficients [N s/m].")

    @property
    def wheel_x(self):
        """Longitudinal wheel positions relative to the CG, x forward [m]."""
        return (self.d, -self.e, -self.e)

    @property
    def wheel_y(self):
        """Lateral wheel positions (track offsets), y right [m]."""
        return (0.0, self.b, -self.a)

    @property
    def stroke_limits(self):
        """(max compression, max extension) from static at rest [m] of each gear (n, r, l), or None."""
        if not self.strut_limits:
            return None
        return tuple((self.strut_limits[k]["compression"], self.strut_limits[k]["extension"])
                     for k in ("nose", "main", "main"))

    def gear_law(self, gear: str):
        """Nonlinear law of gear 'n', 'r' or 'l' (mains share the 'main' law)."""
        if not self.nonlinear:
            raise ParameterError(f"{self.source}: no [nonlinear] gear laws in this aircraft file")
        return self.nonlinear["nose" if gear == "n" else "main"]

    def lift_coefficient(self, scenario: str) -> float:
        """Ground lift coefficient of a scenario ("taxi", "takeoff", "landing") from [aero].

        A taxi without an [aero] section has no lift (CL = 0); a roll needs the section.
        """
        if self.aero is None:
            if scenario == "taxi":
                return 0.0
            raise ParameterError(f"{self.source}: no [aero] section: a {scenario} roll needs the lift model "
                                 f"({', '.join(AERO_FIELDS)})")
        return self.aero[f"cl_{scenario}"]

    def lift_model(self, scenario: str) -> dict:
        """The lift model of a scenario from [aero]: ``lift_coefficient`` (:meth:`lift_coefficient`),
        ``wing_area_m2``, ``air_density_kgm3`` (0 without [aero]: a taxi without lift), the arguments of
        :func:`lift_force` after the speed (SPEC section 9). The one place a run or a roll gets its lift
        model from the aircraft file."""
        cl = self.lift_coefficient(scenario)
        if self.aero is None:
            return {"lift_coefficient": cl, "wing_area_m2": 0.0, "air_density_kgm3": 0.0}
        return {"lift_coefficient": cl, "wing_area_m2": self.aero["wing_area_m2"],
                "air_density_kgm3": self.aero["air_density_kgm3"]}

    def roll(self, scenario: str) -> dict:
        """The [rolls.<scenario>] parameters of a "takeoff" or "landing" roll (:data:`ROLL_FIELDS`)."""
        if scenario not in ROLL_FIELDS:
            raise ParameterError(f"unknown roll {scenario!r}; valid: {', '.join(ROLL_FIELDS)}")
        if self.rolls is None:
            raise ParameterError(f"{self.source}: no [rolls] section: a {scenario} roll needs [rolls.{scenario}] "
                                 f"({', '.join(ROLL_FIELDS[scenario])})")
        return dict(self.rolls[scenario])

    @property
    def source_label(self) -> str:
        """Where the parameters came from: "built-in b737-800" for a shipped file, else the file's path.

        A built-in file is named, not given by the absolute path of the machine it ran on.
        """
        p = Path(self.source)
        if p.parent.resolve() == DATA_DIR.resolve() and p.suffix == ".toml":
            return f"built-in {p.stem} (psd_reference/data/{p.name})"
        return self.source

    def as_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
               if f.name not in ("nonlinear", "nonlinear_meta")}
        out["source"] = self.source_label
        if self.nonlinear:
            from .laws import law_record
            out["nonlinear"] = {k: law_record(v) for k, v in self.nonlinear.items()}
        if self.nonlinear_meta:
            out["nonlinear_meta"] = dict(self.nonlinear_meta)
        if self.touchdown:
            out["touchdown"] = dict(self.touchdown)
        for name in ("strut_limits", "rolls"):
            if getattr(self, name):
                out[name] = {k: dict(v) for k, v in getattr(self, name).items()}
        if self.aero:
            out["aero"] = dict(self.aero)
        if self.tyre_law_tables:
            out["tyre_law"] = {k: dict(v) for k, v in self.tyre_law_tables.items()}
        return out


def _table(tab, where: str, name: str, valid=None, kind: str = "field") -> dict:
    """``tab`` checked to be a TOML table and, given ``valid``, to hold no other key (``name`` in messages)."""
    if not isinstance(tab, dict):
        raise ParameterError(f"{where}: field '{name}' must be a table")
    unknown = sorted(set(tab) - set(tab if valid is None else valid))
    if unknown:
        raise ParameterError(f"{where}: unknown {kind} '{name}.{unknown[0]}'; valid: {', '.join(valid)}")
    return tab


def _strut_limits(tab, where: str) -> dict:
    """The validated ``[strut_limits]`` tables: nose and main, each a positive compression and extension [m]."""
    _table(tab, where, "strut_limits", STRUT_LIMIT_GEARS, kind="table")
    out = {}
    for gear in STRUT_LIMIT_GEARS:
        sub = tab.get(gear)
        if not isinstance(sub, dict):
            raise ParameterError(f"{where}: missing table 'strut_limits.{gear}'")
        _table(sub, where, f"strut_limits.{gear}", STRUT_LIMIT_FIELDS)
        vals = {}
        for key in STRUT_LIMIT_FIELDS:
            if key not in sub:
                raise ParameterError(f"{where}: missing field 'strut_limits.{gear}.{key}'")
            vals[key] = _number(sub[key], where, f"strut_limits.{gear}.{key}")
            if vals[key] > MAX_STROKE_M:
                raise ParameterError(f"{where}: field 'strut_limits.{gear}.{key}' = {vals[key]:g} m is above "
                                     f"{MAX_STROKE_M:g} m (a value in metres from the static position)")
        out[gear] = vals
    return out


def _aero(tab, where: str) -> dict:
    """The validated ``[aero]`` table: every field of :data:`AERO_FIELDS`, area and density positive."""
    _table(tab, where, "aero", AERO_FIELDS)
    out = {}
    for key in AERO_FIELDS:
        if key not in tab:
            raise ParameterError(f"{where}: missing field 'aero.{key}'")
        out[key] = _number(tab[key], where, f"aero.{key}", allow_zero=key.startswith("cl_"))
    return out


def _rolls(tab, where: str) -> dict:
    """The validated ``[rolls]`` tables: takeoff and landing, each with its :data:`ROLL_FIELDS`, positive."""
    _table(tab, where, "rolls", tuple(ROLL_FIELDS), kind="table")
    out = {}
    for roll, fields in ROLL_FIELDS.items():
        sub = tab.get(roll)
        if not isinstance(sub, dict):
            raise ParameterError(f"{where}: missing table 'rolls.{roll}'")
        _table(sub, where, f"rolls.{roll}", fields)
        out[roll] = {}
        for key in fields:
            if key not in sub:
                raise ParameterError(f"{where}: missing field 'rolls.{roll}.{key}'")
            out[roll][key] = _number(sub[key], where, f"rolls.{roll}.{key}")
    return out


def _touchdown(tab, where: str) -> dict:
    """The validated ``[touchdown]`` table: every field of :data:`TOUCHDOWN_FIELDS`, each >= 0, the pitch
    attitude at most :data:`MAX_TOUCHDOWN_PITCH_DEG` (SPEC section 17)."""
    _table(tab, where, "touchdown", TOUCHDOWN_FIELDS)
    out = {}
    for key in TOUCHDOWN_FIELDS:
        if key not in tab:
            raise ParameterError(f"{where}: missing field 'touchdown.{key}'")
        out[key] = _number(tab[key], where, f"touchdown.{key}", allow_zero=True)
    if out["pitch_deg"] > MAX_TOUCHDOWN_PITCH_DEG:
        raise ParameterError(f"{where}: field 'touchdown.pitch_deg' = {out['pitch_deg']:g} deg is above "
                             f"{MAX_TOUCHDOWN_PITCH_DEG:g} deg (a transport's tail strikes the runway near 10-11 deg)")
    return out


def lift_force(speed, cl: float, wing_area_m2: float, air_density_kgm3: float):
    """Lift at the CG ``0.5 rho S CL v^2`` [N] at ground speed ``speed`` [m/s] (SPEC section 9: still air,
    a ground lift coefficient per scenario); the one lift formula of every run and reference."""
    v = np.asarray(speed, dtype=float)
    return 0.5 * air_density_kgm3 * wing_area_m2 * cl * v * v


def tripod_loads(Ms, mn, mr, ml, a: float, b: float, d: float, e: float, lift=0.0):
    """Static wheel loads (Wn, Wr, Wl) [N] of the tripod; masses may be arrays (Monte Carlo samples).

    SPEC section 3 (at rest, lift = 0) and section 9 (lift at the CG reduces the sprung weight).
    """
    w_s = Ms * G - lift
    total = d + e
    return (w_s * e / total + mn * G,
            w_s * d / total * a / (a + b) + mr * G,
            w_s * d / total * b / (a + b) + ml * G)


def static_loads(ac: Aircraft, lift: float = 0.0):
    """Static wheel loads (Wn, Wr, Wl) [N] of an aircraft with a lift force at the CG [N]."""
    return tripod_loads(ac.Ms, ac.mn, ac.mr, ac.ml, ac.a, ac.b, ac.d, ac.e, lift)


def static_strut_loads(ac: Aircraft, lift: float = 0.0):
    """Static strut loads (wheel load minus unsprung weight) [N]."""
    return tuple(w - m * G for w, m in zip(static_loads(ac, lift), ac.unsprung_masses))


def builtin_aircraft() -> list[str]:
    """Names of the aircraft files shipped with taxisim."""
    return sorted(p.stem for p in DATA_DIR.glob("*.toml"))


def resolve_aircraft_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ParameterError(f"{p}: aircraft file not found")
        return p
    builtin = DATA_DIR / f"{name_or_path}.toml"
    if not builtin.is_file():
        raise ParameterError(f"unknown aircraft {str(name_or_path)!r}; valid: {', '.join(builtin_aircraft())} "
                             "or the path of a .toml file")
    return builtin


def load_aircraft(name_or_path: str | Path = DEFAULT_AIRCRAFT, mass_case: str = "taxi") -> Aircraft:
    """Load an aircraft parameter file (a built-in name or a TOML path) at one mass case.

    Raises
    ------
    ParameterError
        Naming the file and the field for a missing, non-numeric, non-finite or non-positive value.
    """
    path = resolve_aircraft_path(name_or_path)
    where = str(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError(f"{where}: cannot read aircraft file: {exc}") from None
    if mass_case not in MASS_CASES:
        raise ParameterError(f"unknown mass case {mass_case!r}; valid: {', '.join(MASS_CASES)}")

    def get(table: str, key: str):
        tab = data.get(table)
        if not isinstance(tab, dict) or key not in tab:
            raise ParameterError(f"{where}: missing field '{table}.{key}'")
        return _number(tab[key], where, f"{table}.{key}")

    values = {"Ms": get("mass_cases", mass_case)}
    cases = data.get("mass_cases")
    mass_cases = {c: get("mass_cases", c) for c in MASS_CASES if c in cases}
    for key, table in _LINEAR_FIELDS.items():
        values[key] = get(table, key)
    nonlinear = None
    meta = None
    nl = data.get("nonlinear")
    if nl is not None:
        _table(nl, where, "nonlinear")
        nonlinear = {}
        for gear in ("nose", "main"):
            tab = nl.get(gear)
            if not isinstance(tab, dict):
                raise ParameterError(f"{where}: missing table 'nonlinear.{gear}'")
            try:
                cls = strut_law(tab.get("law", DEFAULT_STRUT_LAW))
            except LawError as exc:
                raise ParameterError(f"{where}: field 'nonlinear.{gear}.law': {exc}") from None
            nonlinear[gear] = cls.from_toml(tab, where, f"nonlinear.{gear}")
        shape_keys = _shape_keys(nonlinear)
        _table(nl, where, "nonlinear", _NONLINEAR_META[:1] + shape_keys + _NONLINEAR_META[1:] + ("nose", "main"))
        meta = {k: v for k, v in nl.items() if k not in ("nose", "main")}
        for key in shape_keys:
            if key in meta:
                meta[key] = _number(meta[key], where, f"nonlinear.{key}", allow_zero=key != shape_keys[0])
        if "calibrated_from" in meta:
            meta["calibrated_from"] = _calibration_record(meta["calibrated_from"], where, shape_keys)
    tyre_tables = data.get("tyre_law")
    if tyre_tables is not None:
        _table(tyre_tables, where, "tyre_law", TYRE_LAW_GEARS, kind="table")
        tyre_tables = {k: dict(_table(v, where, f"tyre_law.{k}")) for k, v in tyre_tables.items()}
        from .laws import tyre_law
        for key, tab in tyre_tables.items():
            try:
                tyre_law(tab.get("law", "point"))
            except LawError as exc:
                raise ParameterError(f"{where}: field 'tyre_law.{key}.law': {exc}") from None
    limits, aero, rolls = data.get("strut_limits"), data.get("aero"), data.get("rolls")
    touchdown = data.get("touchdown")
    return Aircraft(name=str(data.get("name", path.stem)), mass_case=mass_case, nonlinear=nonlinear,
                    nonlinear_meta=meta, source=where, mass_cases=mass_cases,
                    strut_limits=None if limits is None else _strut_limits(limits, where),
                    aero=None if aero is None else _aero(aero, where),
                    rolls=None if rolls is None else _rolls(rolls, where), tyre_law_tables=tyre_tables,
                    touchdown=None if touchdown is None else _touchdown(touchdown, where),
                    **values)


def study_aircraft(aircraft) -> Aircraft:
    """The aircraft a study was given, in the one convention of every study (docs/ARCHITECTURE.md): a loaded
    :class:`Aircraft`, at any mass case of its file (the study moves it with :meth:`Aircraft.at_mass_case`;
    a worker process gets the object in its task). None: the default built-in aircraft at taxi mass.

    Raises
    ------
    TypeError
        Anything else (a name or a path: load it first with :func:`load_aircraft`, which checks the file).
    """
    if aircraft is None:
        return load_aircraft()
    if not isinstance(aircraft, Aircraft):
        raise TypeError(f"a study takes a loaded Aircraft (psd_reference.aircraft.load_aircraft), got {aircraft!r}")
    return aircraft


def _shape_keys(nonlinear: dict) -> tuple:
    """The calibration-shape keys of the file's strut laws (the nose law's ``SHAPE``, then the main's)."""
    keys = []
    for law in nonlinear.values():
        keys += [k for k in type(law).SHAPE if k not in keys]
    return tuple(keys)


def _calibration_record(tab, where: str, shape_keys: tuple = tuple(CubicStrut.SHAPE)) -> dict:
    """The validated ``[nonlinear.calibrated_from]`` table: CALIBRATION_INPUTS, CALIBRATION_CONDITION, then
    the strut law's shape keys (positive numbers; the second and later may be zero)."""
    name = "nonlinear.calibrated_from"
    _table(tab, where, name, CALIBRATION_INPUTS + CALIBRATION_CONDITION + tuple(shape_keys))
    for key in CALIBRATION_INPUTS + CALIBRATION_CONDITION + tuple(shape_keys):
        if key not in tab:
            raise ParameterError(f"{where}: missing field '{name}.{key}'")
    out = {key: _number(tab[key], where, f"{name}.{key}") for key in CALIBRATION_INPUTS}
    for key in ("speed_mps", "df_hz"):
        out[key] = _number(tab[key], where, f"{name}.{key}")
    for i, key in enumerate(shape_keys):
        out[key] = _number(tab[key], where, f"{name}.{key}", allow_zero=i > 0)
    for key, valid in (("pavement", preset_names()), ("coherence", COHERENCE_KINDS)):
        if tab[key] not in valid:
            raise ParameterError(f"{where}: field '{name}.{key}' must be one of {', '.join(valid)}, "
                                 f"got {tab[key]!r}")
        out[key] = tab[key]
    band = tab["band_hz"]
    if not isinstance(band, list) or len(band) != 2:
        raise ParameterError(f"{where}: field '{name}.band_hz' must be [fmin, fmax], got {band!r}")
    band = tuple(_number(f, where, f"{name}.band_hz") for f in band)
    if band[1] <= band[0]:
        raise ParameterError(f"{where}: field '{name}.band_hz' must have fmin < fmax, got {list(band)}")
    out["band_hz"] = band
    return out
