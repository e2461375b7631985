"""Speed histories of time-domain runs: constant-speed taxi, takeoff, landing, and v(t) from a file.

A :class:`Scenario` gives the CG runway position s(t) [m], speed v(t) [m/s] and acceleration a(t) [m/s^2]
on any time grid, the mass case of the aircraft, and the lift at the CG (SPEC section 9):
``F_L = 0.5 rho_air S_w CL v^2`` with the wing area, air density and ground lift coefficient of each
scenario from the aircraft file's [aero] (B737-800: 124.6 m^2, 1.225 kg/m^3, CL = 0.4 on the takeoff roll,
0.1 on the landing roll with spoilers out, 0 when taxiing), and the rolls from its [rolls].

References
----------
SPEC.md section 9 (uniformly accelerated motion, lift) and section 11.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from profiles.errors import InputError
from profiles.tables import read_two_columns

# SPEC section 9 has one definition: the rolls of psd_reference.nonstationary (built from the aircraft
# file) and the lift formula of psd_reference.aircraft; the time-domain scenarios are views of them
from psd_reference.aircraft import Aircraft, G, lift_force
from psd_reference.nonstationary import ROLLS, RunwayRun, roll, uniform_motion

#: a landing run ends when the speed has fallen to this [m/s] (the PSD of a standing aircraft is empty);
#: a choice of the time-domain runs, which cannot run to rest (the frozen maps stop earlier, by epsilon)
LANDING_END_SPEED = 1.0
#: the rolls of psd_reference.nonstationary (their one home), then the scenarios of a time-domain run
ROLL_SCENARIOS = ROLLS
#: the 14 CFR 25.473 vertical touchdown of SPEC section 17 (:func:`touchdown`)
TOUCHDOWN = "touchdown"
RUN_SCENARIOS = ("taxi", *ROLL_SCENARIOS, TOUCHDOWN)
SCENARIOS = (*RUN_SCENARIOS, "speed-file")
#: the settling lead-in of SPEC section 11: 10 s or 50 m, whichever is longer, at the initial speed
LEAD_IN_S = 10.0  # [s]
LEAD_IN_M = 50.0  # [m]
#: a lead-in that starts slower than this [m/s] is spent at rest (see :func:`settling_lead_in`)
LEAD_IN_MIN_SPEED = 1.0
#: length of a lead-in at rest [s]
LEAD_IN_AT_REST_S = 2.0
#: the run-out simulated after a scenario with a lead-in, at its end speed [s]: the zero-phase band-pass
#: of the statistics (mbs.statistics.band_limit) needs the record's future; with 2 s of it the window's
#: last samples are filtered like the others (white noise: end error 0.7 rms without, < 0.05 rms with)
RUN_OUT_S = 2.0
#: the columns of a speed history file (``--speed-file``)
SPEED_HISTORY_COLUMNS = ("t [s]", "v [m/s]")


def settling_lead_in(v0: float) -> float:
    """Length [s] of the settling lead-in run before a scenario that starts at speed ``v0`` [m/s].

    Rolling (``v0 >= LEAD_IN_MIN_SPEED``): ``max(10 s, 50 m / v0)`` at the constant speed v0 (SPEC section
    11), long enough to pass the profile's 50 m taper and to let the gear modes settle. At rest (a takeoff):
    the aircraft stands on its first station in the exact static equilibrium on the road under its wheels
    (:func:`mbs.model.static_state`), where nothing is left to settle; ``LEAD_IN_AT_REST_S`` of standing
    still are simulated and shown (a check that the start is clean), and the roll starts from rest as a
    real takeoff does. A slow roll before a standing start would be an input the scenario does not have;
    below 1 m/s rolling 50 m would take minutes at an excitation that is quasi-static anyway.
    """
    v0 = float(v0)
    if not math.isfinite(v0) or v0 < 0:
        raise InputError(f"initial speed must be finite and >= 0 m/s, got {v0!r}")
    if v0 < LEAD_IN_MIN_SPEED:
        return LEAD_IN_AT_REST_S
    return max(LEAD_IN_S, LEAD_IN_M / v0)


@dataclass(frozen=True)
class Scenario:
    """A speed history over ``duration`` seconds.

    Kinds: ``constant`` (v0), ``uniform`` (v = v0 + a t, SPEC section 9) and ``table`` (piecewise-linear
    v(t) through the points ``table_t``, ``table_v``; s is its exact integral).

    ``lead_in_s``: None (the settling lead-in lies inside the first seconds of the record and the
    statistics skip it: SPEC section 11's rule for the studies that size their runs that way), or the
    length [s] of a lead-in simulated *before* t = 0 at the lead-in speed (:attr:`lead_in_speed`), so that
    the statistics cover the whole scenario (:meth:`with_lead_in`). Before t = 0 the kinematics are
    ``s = v_lead t`` (negative), ``v = v_lead``, ``a = 0``. ``run_out_s``: seconds simulated after
    ``duration`` at the end speed (``a = 0``), outside the statistics window (:data:`RUN_OUT_S`).
    """

    name: str
    kind: str
    duration: float
    mass_case: str
    cl: float
    v0: float = 0.0
    accel: float = 0.0
    table_t: np.ndarray | None = field(default=None, repr=False)
    table_v: np.ndarray | None = field(default=None, repr=False)
    source: str | None = None
    lead_in_s: float | None = None
    run_out_s: float = 0.0
    #: wing area [m^2] and air density [kg/m^3] of the lift model (the aircraft's [aero]; needed if cl > 0)
    wing_area_m2: float = 0.0
    air_density_kgm3: float = 0.0
    #: where the lift acts, ahead of the airframe's CG [m]: 0 (SPEC section 9: at the CG) except for a
    #: touchdown, whose lift acts at the whole aircraft's CG (:class:`TouchdownScenario`)
    lift_arm_m: float = 0.0

    def __post_init__(self):
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(f"scenario duration must be positive, got {self.duration!r}")
        if self.cl and not (self.wing_area_m2 > 0 and self.air_density_kgm3 > 0):
            raise InputError(f"scenario {self.name!r}: a lift coefficient needs a wing area and an air density")
        if self.lead_in_s is not None and not (math.isfinite(self.lead_in_s) and self.lead_in_s >= 0):
            raise InputError(f"scenario lead-in must be >= 0 s, got {self.lead_in_s!r}")
        if not (math.isfinite(self.run_out_s) and self.run_out_s >= 0):
            raise InputError(f"scenario run-out must be >= 0 s, got {self.run_out_s!r}")

    @property
    def start_speed(self) -> float:
        """Speed at t = 0 [m/s]."""
        return float(self.table_v[0]) if self.kind == "table" else float(self.v0)

    @property
    def lead_in_speed(self) -> float:
        """Speed of the lead-in before t = 0 [m/s]: the start speed, or 0 (at rest) below 1 m/s."""
        v0 = self.start_speed
        return v0 if v0 >= LEAD_IN_MIN_SPEED else 0.0

    @property
    def lead_in_distance(self) -> float:
        """CG travel of the lead-in before t = 0 [m] (0 without one, or at rest)."""
        return 0.0 if self.lead_in_s is None else self.lead_in_speed * self.lead_in_s

    @property
    def run_out_distance(self) -> float:
        """CG travel of the run-out after ``duration`` [m]."""
        return self.end_speed * self.run_out_s

    @property
    def end_speed(self) -> float:
        """Speed at ``duration`` [m/s]."""
        return float(self._kinematics(np.array([self.duration]))[1][0])

    def with_lead_in(self, lead_in_s: float | None = None, run_out_s: float = RUN_OUT_S) -> Scenario:
        """This scenario with its settling lead-in run before t = 0 (default :func:`settling_lead_in`) and a
        run-out after its end (default :data:`RUN_OUT_S`)."""
        import dataclasses
        length = settling_lead_in(self.start_speed) if lead_in_s is None else float(lead_in_s)
        return dataclasses.replace(self, lead_in_s=length, run_out_s=float(run_out_s))

    def kinematics(self, t):
        """CG position s [m], speed v [m/s] and acceleration a [m/s^2] at times t [s].

        Before t = 0 (a lead-in) the aircraft rolls at :attr:`lead_in_speed`: ``s = v t``, ``a = 0``; after
        ``duration`` (a run-out) at the end speed.
        """
        t = np.asarray(t, dtype=float)
        neg, late = t < 0, t > self.duration
        if not (np.any(neg) or np.any(late)):
            return self._kinematics(t)
        s, v, a = self._kinematics(np.clip(t, 0.0, self.duration))
        vl = self.lead_in_speed
        s = np.where(neg, vl * t, np.where(late, s + v * (t - self.duration), s))
        return s, np.where(neg, vl, v), np.where(neg | late, 0.0, a)

    def _kinematics(self, t):
        if self.kind in ("constant", "uniform"):  # a constant speed is a = 0
            return uniform_motion(self.v0, self.accel if self.kind == "uniform" else 0.0, t)
        tt, vv = self.table_t, self.table_v
        v = np.interp(t, tt, vv)
        slopes = np.diff(vv) / np.diff(tt)
        idx = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, tt.size - 2)
        s_nodes = np.concatenate([[0.0], np.cumsum(0.5 * (vv[1:] + vv[:-1]) * np.diff(tt))])
        tau = t - tt[idx]
        s = s_nodes[idx] + vv[idx] * tau + 0.5 * slopes[idx] * tau * tau
        a = slopes[idx]
        return s, v, a

    @property
    def distance(self) -> float:
        """CG travel over the run [m]."""
        return float(self.kinematics(np.array([self.duration]))[0][0])

    def lift(self, t):
        """Lift at the CG [N] at times t."""
        return lift_force(self.kinematics(t)[1], self.cl, self.wing_area_m2, self.air_density_kgm3)

    @property
    def has_lift(self) -> bool:
        """Whether the scenario has any lift (the engines skip the lift input without)."""
        return bool(self.cl)

    def initial_state(self, ac, mode, laws, road, road_velocity, exact: bool):
        """None: the run starts in the static equilibrium at rest under the initial lift (SPEC section 11);
        a scenario that starts elsewhere (a touchdown) returns ``(X, V)`` in SPEC DOFs."""
        return None

    @property
    def reference_speed(self) -> float | None:
        """The constant speed of a taxi run [m/s] (None for a varying speed)."""
        return self.v0 if self.kind == "constant" else None

    def describe(self) -> dict:
        out = {"name": self.name, "kind": self.kind, "duration_s": self.duration, "mass_case": self.mass_case,
               "lift_coefficient": self.cl, "distance_m": self.distance}
        if self.kind in ("constant", "uniform"):
            out["v0_mps"] = self.v0
            out["accel_mps2"] = self.accel
        if self.source:
            out["source"] = self.source
        if self.lead_in_s is not None:
            out["lead_in_s"] = self.lead_in_s
            out["lead_in_speed_mps"] = self.lead_in_speed
            out["lead_in_m"] = self.lead_in_distance
        if self.run_out_s:
            out["run_out_s"] = self.run_out_s
            out["run_out_m"] = self.run_out_distance
        return out


def _lift_model(ac: Aircraft | None, name: str) -> dict:
    """Scenario keywords of the lift model of scenario ``name`` from the aircraft's [aero] (none: no lift)."""
    if ac is None:
        return {"cl": 0.0}
    model = ac.lift_model(name)
    return {"cl": model.pop("lift_coefficient"), **model}


def taxi(speed: float, duration: float = 120.0, mass_case: str = "taxi", ac: Aircraft | None = None) -> Scenario:
    """Constant-speed taxi at ``speed`` [m/s] for ``duration`` [s]; with the lift of ``ac``'s ``cl_taxi``
    (no lift without an aircraft, or when its file has no [aero])."""
    if not (math.isfinite(speed) and speed > 0):
        raise InputError(f"taxi speed must be positive, got {speed!r}")
    return Scenario(name="taxi", kind="constant", duration=float(duration), mass_case=mass_case,
                    v0=float(speed), **_lift_model(ac, "taxi"))


def from_roll(run: RunwayRun, duration: float | None = None) -> Scenario:
    """The time-domain scenario of a roll of SPEC section 9 (:func:`psd_reference.nonstationary.roll`).

    Default duration: a takeoff to the end of its length, a landing until the speed has fallen to
    :data:`LANDING_END_SPEED`; a landing longer than its stop time is refused.
    """
    v0, a = run.v0_mps, run.accel_mps2
    if a < 0:
        t_rest = v0 / -a
        if duration is not None and duration > t_rest:
            raise InputError(f"a {run.name} roll stops after {t_rest:.1f} s; duration {duration:g} s is longer")
        t_end = (v0 - LANDING_END_SPEED) / -a
    else:
        t_end = float(run.time(run.length_m))
    return Scenario(name=run.name, kind="constant" if a == 0 else "uniform", duration=float(duration or t_end),
                    mass_case=run.mass_case, cl=run.lift_coefficient, v0=v0, accel=a, wing_area_m2=run.wing_area_m2,
                    air_density_kgm3=run.air_density_kgm3)


def takeoff(ac: Aircraft, duration: float | None = None) -> Scenario:
    """The aircraft's takeoff roll (B737-800: from rest at +1.04 m/s^2 until 2500 m, 260 km/h there)."""
    return from_roll(roll("takeoff", ac), duration)


def landing(ac: Aircraft, duration: float | None = None) -> Scenario:
    """The aircraft's landing roll (B737-800: from 220 km/h at -1.86 m/s^2 until 1 m/s, ~1000 m)."""
    return from_roll(roll("landing", ac), duration)


def read_speed_history(path) -> tuple:
    """Read a speed history: two columns t [s], v [m/s] (:func:`profiles.tables.read_two_columns`: comma,
    semicolon, tab or whitespace separated, '#' comments, an optional header line, UTF-8 or Latin-1).

    Raises
    ------
    InputError
        Naming the file (and the line and column): unreadable or binary, fewer than 2 rows, a field that is
        not a finite number, times not strictly increasing, negative speeds.
    """
    table = read_two_columns(path, SPEED_HISTORY_COLUMNS, what="a text table of a speed history, two columns "
                             "t [s], v [m/s]", error=InputError)
    t, v = table.values[:, 0], table.values[:, 1]
    if np.any(np.diff(t) <= 0):
        row = int(np.argmax(np.diff(t) <= 0)) + 1
        raise InputError(f"{table.where(row, 0)}: expected a time greater than {t[row - 1]:g} s on line "
                         f"{table.lines[row - 1]} (times strictly increasing), got {t[row]:g}")
    if np.any(v < 0):
        row = int(np.argmax(v < 0))
        raise InputError(f"{table.where(row, 1)}: expected a speed >= 0 m/s, got {v[row]:g}")
    return t, v


def from_speed_history(path, duration: float | None = None, mass_case: str = "taxi",
                       ac: Aircraft | None = None) -> Scenario:
    """Scenario following the (t, v) table of a file, from t = 0 (the table is shifted to start there)."""
    t, v = read_speed_history(path)
    t = t - t[0]
    if duration is None:
        duration = float(t[-1])
    if duration > t[-1] + 1e-9:
        raise InputError(f"{path}: speed history covers {t[-1]:g} s, the run needs {duration:g} s")
    return Scenario(name="speed-file", kind="table", duration=float(duration), mass_case=mass_case,
                    table_t=t, table_v=v, source=str(path), **_lift_model(ac, "taxi"))


#: SPEC section 17 / 14 CFR 25.473(a)(2): the limit descent velocity at the design landing weight [m/s]
#: (10 ft/s; 6 ft/s = 1.83 m/s at the design takeoff weight)
DEFAULT_SINK_MPS = 3.05
#: the default lift during the impact, as a fraction of the weight (25.473(a)(3): lift = weight allowed)
DEFAULT_LIFT_RATIO = 1.0
#: the highest sink rate accepted [m/s]: three times the limit descent velocity (a value in ft/s would
#: be about three times larger than the m/s one)
MAX_SINK_MPS = 3.0 * DEFAULT_SINK_MPS
#: the lift ratios accepted: 0 (no lift) up to 1.5 x weight (a ratio above 1 lifts the aircraft off)
MAX_LIFT_RATIO = 1.5
#: the note every touchdown result carries (console and summary.json)
DRAG_LOADS_NOTE = ("spin-up and spring-back drag loads (25.479, the wheels' spin-up friction and the gear's "
                   "fore-aft spring-back) are not in this vertical model: the ground loads are vertical only")


@dataclass(frozen=True)
class TouchdownScenario(Scenario):
    """A touchdown (SPEC section 17, 14 CFR 25.473 vertical case) then the landing roll-out.

    Kinematics: the aircraft's landing roll (forward speed, deceleration from [rolls.landing], SPEC
    section 9) from the instant of main-gear contact t = 0. Initial state (:meth:`initial_state`):
    airborne at ``pitch_rad`` nose up, every strut fully extended (its in-air equilibrium, the wheel
    hanging on its top-out stop), the main tyres just touching the ground (zero deflection), everything
    descending at ``sink_mps``, no pitch or roll rate. Lift (:meth:`lift`): ``lift_ratio`` x the
    aircraft's weight (airframe and wheels) held for ``hold_s``, then a half-cosine blend over ``dump_s``
    into the landing roll's ``0.5 rho S cl v^2``; it acts at the whole aircraft's CG (``lift_arm_m``
    ahead of the airframe's), so that before contact the descent is steady in heave and in pitch.
    """

    sink_mps: float = DEFAULT_SINK_MPS
    lift_ratio: float = DEFAULT_LIFT_RATIO
    pitch_rad: float = 0.0
    weight_N: float = 0.0
    hold_s: float = 0.0
    dump_s: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        if not (math.isfinite(self.sink_mps) and 0.0 <= self.sink_mps <= MAX_SINK_MPS):
            raise InputError(f"sink rate must be 0-{MAX_SINK_MPS:g} m/s, got {self.sink_mps!r}")
        if not (math.isfinite(self.lift_ratio) and 0.0 <= self.lift_ratio <= MAX_LIFT_RATIO):
            raise InputError(f"lift ratio must be 0-{MAX_LIFT_RATIO:g}, got {self.lift_ratio!r}")

    @property
    def has_lift(self) -> bool:
        return True

    def impact_lift(self) -> float:
        """The lift held during the impact [N]: ``lift_ratio`` x weight."""
        return self.lift_ratio * self.weight_N

    def lift_weight(self, t):
        """Share [0, 1] of the impact lift at times t (1 up to ``hold_s``, half-cosine to 0 over ``dump_s``)."""
        t = np.asarray(t, dtype=float)
        if self.dump_s <= 0.0:
            return np.where(t <= self.hold_s, 1.0, 0.0)
        tau = np.clip((t - self.hold_s) / self.dump_s, 0.0, 1.0)
        return 0.5 * (1.0 + np.cos(math.pi * tau))

    def lift(self, t):
        """Lift [N] at times t: the impact lift blended into the landing roll's (class docstring)."""
        w = self.lift_weight(t)
        roll = lift_force(self.kinematics(t)[1], self.cl, self.wing_area_m2, self.air_density_kgm3)
        return w * self.impact_lift() + (1.0 - w) * roll

    def initial_state(self, ac, mode, laws, road, road_velocity, exact: bool):
        from .touchdown import touchdown_state
        return touchdown_state(ac, mode, laws, self, road, road_velocity, exact=exact)

    def describe(self) -> dict:
        out = super().describe()
        out.update({"sink_mps": self.sink_mps, "lift_ratio": self.lift_ratio,
                    "pitch_deg": math.degrees(self.pitch_rad), "weight_N": self.weight_N,
                    "impact_lift_N": self.impact_lift(), "lift_hold_s": self.hold_s, "lift_dump_s": self.dump_s,
                    "lift_arm_m": self.lift_arm_m,
                    "lift_law": (f"{self.lift_ratio:g} x weight at the aircraft's CG until {self.hold_s:g} s after "
                                 f"contact, then a half-cosine blend over {self.dump_s:g} s into the landing "
                                 f"roll's 0.5 rho S CL v^2 (CL {self.cl:g})")})
        return out


def touchdown(ac: Aircraft, sink: float = DEFAULT_SINK_MPS, lift_ratio: float = DEFAULT_LIFT_RATIO,
              duration: float | None = None, pitch_deg: float | None = None) -> TouchdownScenario:
    """The touchdown of ``ac`` (at its landing mass) at sink rate ``sink`` [m/s] (SPEC section 17).

    Pitch attitude, lift hold and blend times from the aircraft file's [touchdown] (``pitch_deg``
    overrides the file's); forward speed and deceleration from its landing roll (SPEC section 9);
    default duration: the roll until :data:`LANDING_END_SPEED`. No lead-in (the run starts in the air at
    contact) and a :data:`RUN_OUT_S` run-out.
    """
    import dataclasses
    if ac.touchdown is None:
        raise InputError(f"{ac.source}: no [touchdown] section: a touchdown needs its "
                         f"{', '.join(('pitch_deg', 'lift_hold_s', 'lift_dump_s'))}")
    if ac.mass_case != "landing":
        raise InputError(f"a touchdown is at the landing mass; the aircraft is at its {ac.mass_case} mass")
    base = landing(ac, duration)
    td = ac.touchdown
    pitch = td["pitch_deg"] if pitch_deg is None else float(pitch_deg)
    weight = (ac.Ms + ac.mn + ac.mr + ac.ml) * G
    arm = (ac.mn * ac.d - (ac.mr + ac.ml) * ac.e) / (ac.Ms + ac.mn + ac.mr + ac.ml)
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(Scenario)}
    fields.update(name=TOUCHDOWN, lead_in_s=0.0, run_out_s=RUN_OUT_S, lift_arm_m=arm)
    return TouchdownScenario(**fields, sink_mps=float(sink), lift_ratio=float(lift_ratio),
                             pitch_rad=math.radians(pitch), weight_N=weight, hold_s=td["lift_hold_s"],
                             dump_s=td["lift_dump_s"])
