"""Time-domain runs of the Exudyn aircraft: drive the model along a scenario, collect and reduce outputs.

How the road is fed (EXUDYN_NOTES: run time is set by how often Python is entered): the wheel inputs q and
q' are computed in numpy on the step grid, turned into one cubic Hermite piece per step, and a PreStep
function hands the 13 numbers of the next piece to the tyres' symbolic functions (one Python entry per
step, no Python in the force evaluations). The explicit RK4 stages therefore see the C1 input exactly
as tabulated, and the output samples are the profile's spline values themselves.

Outputs (SPEC section 3) are formed from the state Exudyn writes every output interval (one binary row of
all coordinates and velocities, cheaper than a sensor per quantity): the exact strut geometry, the same
force laws as the connectors (checked against Exudyn's connector forces in the tests), and the
accelerations from Newton's equations of SPEC section 2 with those forces: ``CGA = (sum Fz_i + F_L)/Ms - g`` (exact for the rigid body's
heave) and ``theta'' = (d Fn - e Fr - e Fl)/Ip`` (small-angle pitch), ``PSA = CGA + xp theta''``. This
avoids Exudyn's extra end-of-step acceleration evaluation (a fifth force evaluation per RK4 step).

References
----------
SPEC.md sections 3, 9, 11; EXUDYN_NOTES.md.
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import shutil
import signal
import tempfile
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from profiles.errors import InputError
from psd_reference.laws import LINEAR, NONLINEAR
from psd_reference.pem import DEFAULT_BAND_HZ, REFERENCE_SPEED_MPS
from psd_reference.processes import interrupt_for

from .model import GEAR_NAMES, MODES, build_model, theta_from_exudyn
from .outputs import (  # noqa: F401 (SimulationError and SERIES are part of this module's API)
    SERIES,
    SERIES_UNITS,
    SimulationError,
    exact_kinematics,
    gear_series,
    output_rows,
    read_binary_solution,
    small_angle_kinematics,
    tyre_events,
)
from .scenarios import LEAD_IN_M, LEAD_IN_S  # the lead-in rule of SPEC section 11, re-exported

#: the engines of a time-domain run (SPEC section 12)
ENGINES = ("exudyn", "fast")
#: default output interval [s]
OUTPUT_DT = 1e-3
#: RK4 step at the reference speed [s]: 0.5 ms keeps max |delta CGA| near 0.2 % of the peak at 100 km/h
#: (measured against 1/8 of the step); at 1 ms the quadratic strut dampers' tangent damping makes it ~2.5 %
REFERENCE_STEP = 5e-4

def default_step(max_speed: float, output_dt: float = OUTPUT_DT) -> float:
    """RK4 step [s]: 0.5 ms at 100 km/h, shorter in proportion above it, dividing ``output_dt`` evenly.

    The stiffest part of the model is the quadratic strut damper (tangent ``2 C |u|``), whose stroke rates
    grow with the ground speed, and the input's content reaches ``v * 10 cycles/m``.
    """
    target = REFERENCE_STEP * min(1.0, REFERENCE_SPEED_MPS / max(float(max_speed), 1e-9))
    ratio = max(1, math.ceil(output_dt / target - 1e-9))
    return output_dt / ratio


@dataclass(frozen=True)
class RunResult:
    """A time-domain run, sampled every ``output_dt``.

    Attributes
    ----------
    t, s, v : ndarray [s], [m], [m/s]
        Time, CG runway position and speed; t = 0 and s = 0 at the scenario's start (a lead-in run before
        the scenario, :attr:`mbs.scenarios.Scenario.lead_in_s`, has t < 0 and s <= 0).
    q, dq : ndarray (nt, 3) [m], [m/s]
        Wheel inputs actually applied (n, r, l) and their rates.
    series : dict name -> ndarray
        Every name of SERIES (units in SERIES_UNITS).
    liftoff_events : dict gear -> int
        Onsets of a zero tyre deflection over the whole record, lead-in included: the wheel leaves the
        ground (in linear mode the tyre then pulls). :class:`mbs.statistics.Statistics` counts the
        statistics window's.
    zero_force_events : dict gear -> int
        Onsets of a zero tyre force while the tyre is still deflected (the damping term ``c y'`` cancels the
        spring term, SPEC section 5's clip): not a lift-off. Whole record, as ``liftoff_events``.
    stats_start : float
        Start of the statistics window [s]: 0 after a lead-in run before the scenario, else the end of the
        lead-in inside the record (:func:`lead_in_time`).
    stats_end : float or None
        End of the statistics window [s]: the scenario's duration when a run-out follows it, else None
        (the record's end).
    timing : dict
        ``build_s``, ``solve_s``, ``post_s`` wall times [s].
    settings : dict
        mode, step, output_dt, solver, scenario description, excitation provenance.
    X, V : ndarray (nt, 6)
        The state in SPEC's DOFs [zs, theta, phi, zn, zr, zl] [m, rad] and its rates.
    station : ndarray or None [m]
        Profile station under the nose wheel (a replay's own distance column; a synthesised profile laid out
        for a lead-in has station 0 at the scenario's start).
    """

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    series: dict
    liftoff_events: dict
    zero_force_events: dict
    stats_start: float
    timing: dict
    settings: dict = field(default_factory=dict)
    X: np.ndarray | None = field(default=None, repr=False)
    V: np.ndarray | None = field(default=None, repr=False)
    station: np.ndarray | None = field(default=None, repr=False)
    stats_end: float | None = None

    @property
    def liftoff_total(self) -> int:
        return int(sum(self.liftoff_events.values()))

    @property
    def lead_in_s(self) -> float:
        """Length of the lead-in run before t = 0 [s] (0 without one)."""
        return float(max(0.0, -self.t[0]))

    def statistics(self, segment_s: float | None = None, band=DEFAULT_BAND_HZ, thresholds=None):
        """Statistics of the statistics window (:func:`mbs.statistics.response_statistics`; thresholds None:
        the 0.4 g cockpit criterion)."""
        from .statistics import response_statistics
        return response_statistics(self, band=band, segment_s=segment_s, thresholds=thresholds)

    def summary(self, stats=None) -> dict:
        """The machine-readable summary of the run (:func:`mbs.statistics.run_summary`)."""
        from .statistics import run_summary
        return run_summary(self, self.statistics() if stats is None else stats)

    def rows(self, every: int = 1) -> slice:
        """The output rows written with ``every``: every ``every``-th row, keeping the row at t = 0 (the
        scenario's start); ``as_dict(every)`` and ``inputs(every)`` hold these rows of every series."""
        every = int(every)
        if every < 1:
            raise InputError(f"output thinning must keep every n-th row with n >= 1, got {every}")
        i0 = int(np.argmin(np.abs(self.t)))
        return slice(i0 % every, None, every)

    def as_dict(self, every: int = 1) -> dict:
        """The time series as columns: t_s, s_m, (station_m), v_mps, then every name of SERIES.

        ``every``: keep every n-th row (the row at t = 0 is kept).
        """
        rows = self.rows(every)
        cols = {"t_s": self.t[rows], "s_m": self.s[rows]}
        if self.station is not None:
            cols["station_m"] = self.station[rows]
        cols["v_mps"] = self.v[rows]
        cols.update({k: self.series[k][rows] for k in SERIES})
        return cols

    def inputs(self, every: int = 1) -> dict:
        """The wheel inputs applied as columns: t_s, q_n, q_r, q_l [m], dq_n, dq_r, dq_l [m/s]."""
        rows = self.rows(every)
        cols = {"t_s": self.t[rows]}
        cols.update({f"q_{g}": self.q[rows, i] for i, g in enumerate(GEAR_NAMES)})
        cols.update({f"dq_{g}": self.dq[rows, i] for i, g in enumerate(GEAR_NAMES)})
        return cols


def hermite_pieces(t, q, dq) -> np.ndarray:
    """Rows [t0, c0..c3 (n), c0..c3 (r), c0..c3 (l)] of the cubic Hermite piece of every interval.

    On ``[t_k, t_k+1]`` with ``tau = t - t_k``: ``q = c0 + c1 tau + c2 tau^2 + c3 tau^3`` matching q and q' at
    both ends, so consecutive pieces join with continuous value and slope (C1).
    """
    h = np.diff(t)[:, None]
    q0, q1, d0, d1 = q[:-1], q[1:], dq[:-1], dq[1:]
    out = np.empty((h.shape[0], 13))  # filled in place: stacking copies cost more than the arithmetic
    out[:, 0] = t[:-1]
    out[:, 1::4] = q0
    out[:, 2::4] = d0
    out[:, 3::4] = (3.0 * (q1 - q0) - (2.0 * d0 + d1) * h) / h**2
    out[:, 4::4] = (2.0 * (q0 - q1) + (d0 + d1) * h) / h**3
    return out


def _row_setter(setters):
    """A function setting the 13 road variables from one row, unrolled (saves ~1 us per step)."""
    names = [f"s{i}" for i in range(len(setters))]
    src = "def set_row(r):\n    " + ", ".join(f"a{i}" for i in range(len(setters))) + " = r\n"
    src += "".join(f"    {n}(a{i})\n" for i, n in enumerate(names))
    ns = dict(zip(names, setters))
    exec(src, ns)  # noqa: S102 - generated from a fixed template
    return ns["set_row"]


def lead_in_time(scenario) -> float:
    """Start of the statistics window [s].

    0 for a scenario whose lead-in is run before t = 0 (``scenario.lead_in_s`` set); otherwise the lead-in
    is the record's first max(10 s, time at 50 m) (SPEC section 11).
    """
    if getattr(scenario, "lead_in_s", None) is not None:
        return 0.0
    t = np.linspace(0.0, scenario.duration, 20001)
    s = scenario.kinematics(t)[0]
    idx = np.searchsorted(s, LEAD_IN_M)
    t50 = t[min(idx, t.size - 1)]
    return float(min(max(LEAD_IN_S, t50), scenario.duration))


def _whole_rows(length: float, output_dt: float) -> int:
    """Output intervals covering ``length`` [s]: rounded up, unless it is a whole number to rounding."""
    x = length / output_dt
    return round(x) if abs(x - round(x)) < 1e-6 else math.ceil(x)


@dataclass(frozen=True)
class RunInputs:
    """The inputs of a run, the same for every engine (:func:`run_inputs`).

    t, s, v : (n_out+1,) output times [s] (from ``-lead_in_s``), CG positions [m], speeds [m/s]; q, dq :
    (n_out+1, 3) wheel inputs [m], [m/s] at the output rows; pieces : (nsteps, 13), column 0 the step's
    start in the same time as t; lift_per_step : (nsteps,) [N] or None; x0, v0 : (6,) static equilibrium
    under the initial lift on the initial road, at rest; step [s]; ratio; output_dt [s]; lead_in_s [s]:
    the lead-in run before t = 0 (a whole number of output intervals).
    """

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    pieces: np.ndarray
    lift_per_step: np.ndarray | None
    x0: np.ndarray
    v0: np.ndarray
    step: float
    ratio: int
    output_dt: float
    lead_in_s: float = 0.0

    def solve_args(self) -> tuple:
        """``(pieces, step, ratio, lift_per_step, x0, v0)``, the input arguments of :func:`solve`."""
        return self.pieces, self.step, self.ratio, self.lift_per_step, self.x0, self.v0


def check_mass_case(ac, scenario) -> None:
    """Refuse an aircraft at another mass case than its scenario's (a takeoff run at the taxi mass, say).

    Both carry one (the aircraft's Ms, the scenario's ``mass_case``); a run uses the aircraft's, so a
    mismatch would be a silently wrong mass.
    """
    if ac.mass_case != scenario.mass_case:
        raise InputError(f"the aircraft is at its {ac.mass_case} mass but the {scenario.name} scenario is at the "
                         f"{scenario.mass_case} mass: load the aircraft at mass case {scenario.mass_case!r}")


def run_inputs(ac, scenario, excitation, mode: str = NONLINEAR, laws=None, step: float | None = None,
               output_dt: float | None = None) -> RunInputs:
    """Step grid, road pieces, lift and initial state of a scenario: the set-up every engine runs from.

    Default step of the top speed (:func:`default_step`), whole output intervals, one cubic Hermite road
    piece per step (:func:`hermite_pieces`: every RK stage sees the C1 input exactly), lift at mid-step, the
    static state under the initial lift on the initial road (:func:`mbs.model.static_state`), at rest.
    A scenario's lead-in (``scenario.lead_in_s``, rounded up to whole output intervals) is simulated
    before t = 0 at its lead-in speed.
    """
    from .gear import gear_laws
    from .model import static_state

    check_mass_case(ac, scenario)
    output_dt = OUTPUT_DT if output_dt is None else float(output_dt)
    duration = float(scenario.duration)
    lead_req = float(getattr(scenario, "lead_in_s", None) or 0.0)
    n_lead = _whole_rows(lead_req, output_dt)
    n_tail = _whole_rows(float(getattr(scenario, "run_out_s", 0.0) or 0.0), output_dt)
    vmax = float(np.max(scenario.kinematics(np.linspace(-n_lead * output_dt, duration, 2001))[1]))
    step = default_step(vmax, output_dt) if step is None else float(step)
    ratio = output_dt / step
    if not (math.isfinite(step) and step > 0) or abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise InputError(f"step {step:g} s must divide the output interval {output_dt:g} s evenly")
    ratio = int(round(ratio))
    n_out = int(math.floor(duration / output_dt + 1e-9))
    if n_out < 1:
        raise InputError(f"duration {duration:g} s is shorter than one output interval ({output_dt:g} s)")
    n_out += n_lead + n_tail
    nsteps = n_out * ratio
    # integer step counts from the scenario's start: t = 0 is a grid point exactly
    t_grid = step * (np.arange(nsteps + 1) - n_lead * ratio)
    s_grid, v_grid, _ = scenario.kinematics(t_grid)
    if (n_lead or n_tail) and hasattr(excitation, "check_range"):
        excitation.check_range(float(s_grid[0]), float(s_grid[-1]))
    else:
        excitation.check_distance(scenario.distance)
    q_grid, dq_grid = excitation.time_inputs(s_grid, v_grid)
    pieces = hermite_pieces(t_grid, q_grid, dq_grid)
    lift = scenario.lift(t_grid[:-1] + 0.5 * step) if scenario.has_lift else None
    lift0 = float(scenario.lift(t_grid[:1])[0]) if scenario.has_lift else 0.0
    if mode == NONLINEAR:
        laws = tuple(laws) if laws is not None else gear_laws(ac)
    start = scenario.initial_state(ac, mode, laws if mode == NONLINEAR else None, q_grid[0], dq_grid[0],
                                   exact=False)
    if start is None:
        x0, v0 = static_state(ac, mode, laws if mode == NONLINEAR else None, lift0, q_grid[0]).X, np.zeros(6)
    else:
        x0, v0 = start
    rows = slice(None, None, ratio)
    # copies, so that the step-grid arrays are freed (a 1-hour run holds 7.2e6 steps)
    return RunInputs(t=t_grid[rows].copy(), s=s_grid[rows].copy(), v=v_grid[rows].copy(),
                     q=q_grid[rows].copy(), dq=dq_grid[rows].copy(), pieces=pieces, lift_per_step=lift,
                     x0=np.array(x0, dtype=float), v0=np.array(v0, dtype=float), step=step, ratio=ratio, output_dt=output_dt,
                     lead_in_s=n_lead * output_dt)


def run(ac, scenario, excitation, mode: str = NONLINEAR, laws=None, step: float | None = None,
        output_dt: float = OUTPUT_DT, progress=None, progress_every: int = 2000,
        check_forces: bool = False, solver: str = "RK44", engine: str = "exudyn") -> RunResult:
    """Simulate a scenario on an excitation.

    A scenario with a lead-in (:meth:`mbs.scenarios.Scenario.with_lead_in`) is simulated from
    ``-lead_in_s`` to ``duration + run_out_s``; the result's statistics window is ``[0, duration]``. The
    excitation must then cover the lead-in's run-up (``excitation.synthesised``/``measured`` with
    ``lead_in_m``).

    Parameters
    ----------
    ac : Aircraft
        At the scenario's mass case.
    scenario : mbs.scenarios.Scenario
    excitation : mbs.excitation.WheelExcitation
    mode : {"nonlinear", "linear"}
    laws : gear laws (n, r, l), optional (default: the aircraft file's)
    step : float, optional
        RK4 step [s]; must divide ``output_dt``; default :func:`default_step` of the highest speed.
    output_dt : float
        Output interval [s].
    progress : callable(done_steps, total_steps), optional
        Called every ``progress_every`` steps from the PreStep function.
    solver : str
        Exudyn explicit fixed-step solver (``RK44``; ``RK33``, ``ExplicitMidpoint`` for experiments): the road
        pieces are exact at every stage of any of them.
    engine : {"exudyn", "fast"}
        The Exudyn multibody model (the model of record, exact geometry) or the compiled small-angle engine
        of :mod:`mbs.fast_engine` (the same equations and laws, SPEC section 12; ~100x faster).
    check_forces : bool
        Also record Exudyn's connector forces and its end-of-step airframe accelerations, and store the
        largest relative differences from the forces and accelerations formed from the states in
        ``settings["force_check_max_rel"]`` (for tests).

    Raises
    ------
    mbs.excitation.ProfileTooShortError
        If the profile does not cover the run.
    SimulationError
        If the solver fails or the state stops being finite.
    """
    if engine not in ENGINES:
        raise InputError(f"unknown engine {engine!r}; valid: {', '.join(ENGINES)}")
    if mode not in MODES:
        raise InputError(f"unknown model mode {mode!r}; valid: {', '.join(MODES)}")
    t_wall = time.perf_counter()
    if mode == NONLINEAR and laws is None:
        from .gear import gear_laws
        laws = gear_laws(ac)
    inp = run_inputs(ac, scenario, excitation, mode, laws, step, output_dt)
    if engine == "fast":
        if check_forces or solver != "RK44":
            raise InputError("check_forces and solver are options of the Exudyn engine; the fast engine is RK4")
        return _run_fast(ac, scenario, excitation, mode, laws, inp, progress, t_wall)
    import exudyn as exu

    step, ratio, output_dt = inp.step, inp.ratio, inp.output_dt
    pieces, nsteps, n_out = inp.pieces, inp.pieces.shape[0], inp.t.size - 1
    duration = n_out * output_dt  # Exudyn's time runs from 0: t + lead
    lead = inp.lead_in_s
    pieces[:, 0] += lead  # the tyres evaluate their piece at tau = (Exudyn time) - t0
    lift_grid = inp.lift_per_step
    lift0 = float(scenario.lift(inp.t[:1])[0]) if scenario.has_lift else 0.0
    # a scenario that starts elsewhere than in the static equilibrium (a touchdown), in exact geometry
    start = scenario.initial_state(ac, mode, laws if mode == NONLINEAR else None, inp.q[0], inp.dq[0], exact=True)
    model = build_model(ac, mode, laws=laws, lift=lift0, road=inp.q[0], road_velocity=inp.dq[0], sensors=False,
                        initial=start, lift_arm=scenario.lift_arm_m)
    mbs = model.mbs
    if check_forces:
        _add_check_sensors(model, exu)
    mbs.Assemble()
    set_row = _row_setter(model.road.setters)
    set_row(pieces[0].tolist())
    chunk = 4096
    cache = [0, pieces[:chunk].tolist()]  # first step index of the cached chunk, its rows
    t_build = time.perf_counter() - t_wall

    inv_h = 1.0 / step
    state = {"t": 0.0}
    interrupted = []  # the signal number of a Ctrl-C (or SIGTERM) during the solve
    lift_list = lift_grid.tolist() if lift_grid is not None else None
    lift_load = model.loads["lift"]
    SLP = mbs.SetLoadParameter
    every = max(1, int(progress_every))

    def prestep(mbs_, t):
        k = int(t * inv_h + 0.5) - 1  # PreStep receives the time at the END of the coming step
        state["t"] = t - step
        if interrupted:
            return False  # stops the solver at this step (Ctrl-C: see _interruptible)
        if k >= nsteps:
            return True
        j = k - cache[0]
        if j >= chunk or j < 0:
            cache[0] = k - k % chunk
            cache[1] = pieces[cache[0]:cache[0] + chunk].tolist()
            j = k - cache[0]
        set_row(cache[1][j])
        if lift_list is not None:
            SLP(lift_load, "loadVector", [0.0, 0.0, lift_list[k]])
        if progress is not None and k % every == 0:
            progress(k, nsteps)
        return True

    mbs.SetPreStepUserFunction(prestep)
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.numberOfSteps = nsteps
    ti.endTime = duration
    ti.verboseMode = 0
    ti.explicit.computeEndOfStepAccelerations = bool(check_forces)  # a 5th evaluation per step
    ti.explicit.computeMassMatrixInversePerBody = True  # block inverses instead of one 9x9 LU (~5 %)
    tmpdir = tempfile.mkdtemp(prefix="taxisim-run-")
    solfile = os.path.join(tmpdir, "solution.bin")
    # Exudyn schedules writes against its accumulated time with a 1e-10 s tolerance, which drifts by a step
    # over long runs with small steps: write every step instead and pick the output rows by index
    _solution_file_settings(ss, solfile, 0.5 * step)
    ss.show.computationTime = False
    ss.show.statistics = False
    t0 = time.perf_counter()
    failure = None
    warn_state = exu.config.suppressWarnings
    try:
        exu.config.suppressWarnings = True  # e.g. "memory allocations in every step" (our PreStep)
        with _interruptible(interrupted):
            ok = mbs.SolveDynamic(ss, solverType=getattr(exu.DynamicSolverType, solver))
        if ok is False:
            failure = "the solver stopped"
    except Exception as exc:  # Exudyn raises its own error types from C++
        failure = f"the solver raised {type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc) else ''}"
    finally:
        exu.config.suppressWarnings = warn_state
    if interrupted:
        shutil.rmtree(tmpdir, ignore_errors=True)
        raise interrupt_for(interrupted[0])
    t_solve = time.perf_counter() - t0
    if progress is not None:
        progress(nsteps, nsteps)
    try:
        if failure:
            reached = state["t"] - lead
            raise SimulationError(f"{failure} at t = {reached:.4f} s of {duration - lead:g} s"
                                  + (f" (lead-in from {-lead:g} s)" if lead else "") + f"; {_hint(step, mode)}",
                                  reached)
        t1 = time.perf_counter()
        sol = output_rows(read_binary_solution(solfile), step, ratio, n_out)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
    sol[:, 0] -= lead
    result = _collect(model, scenario, excitation, inp.t, inp.s, inp.v, inp.q, inp.dq, sol, step, output_dt, mode,
                      check_forces, solver)
    t_post = time.perf_counter() - t1
    timing = {"build_s": t_build, "solve_s": t_solve, "post_s": t_post}
    return RunResult(**{**result, "timing": timing})


@contextlib.contextmanager
def _interruptible(flag: list):
    """Turn Ctrl-C (or SIGTERM) during an Exudyn solve into a flag the PreStep function sees (it then stops
    the solver).

    A KeyboardInterrupt raised inside a user function would reach Exudyn's C++ and come back as a solver
    error ("try a smaller step"); with the flag the solve ends at the next step (well under 1 s) and
    :func:`run` raises the interrupt itself (KeyboardInterrupt, or ``Terminated`` for SIGTERM). Only a
    signal that raises in this process is taken over (not an ignored one, as in a pool worker, whose
    main process decides); only the main thread can own the handler.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def handler(signum, frame):
        flag.append(signum)

    for s, h in previous.items():
        if callable(h):
            signal.signal(s, handler)
    try:
        yield
    finally:
        for s, h in previous.items():
            if callable(h):
                signal.signal(s, h)


def _hint(step, mode) -> str:
    return (f"try a smaller step (--step, now {step:g} s) or a smoother/lower roughness profile"
            + ("" if mode == LINEAR else "; a harsh input can also drive the quadratic strut dampers stiff"))


def _add_check_sensors(model, exu) -> None:
    """Connector force sensors (stored internally) to check the outputs formed from the states."""
    import exudyn.itemInterface as ei
    mbs = model.mbs
    ovt = exu.OutputVariableType
    for g, o_s, o_t in zip(GEAR_NAMES, model.objects["struts"], model.objects["tyres"]):
        model.sensors[f"strut_f_{g}"] = mbs.AddSensor(ei.SensorObject(
            objectNumber=o_s, writeToFile=False, storeInternal=True, outputVariableType=ovt.ForceLocal))
        model.sensors[f"tyre_f_{g}"] = mbs.AddSensor(ei.SensorObject(
            objectNumber=o_t, writeToFile=False, storeInternal=True, outputVariableType=ovt.Force))
    model.sensors["air_acc"] = mbs.AddSensor(ei.SensorNode(
        nodeNumber=model.nodes["airframe"], writeToFile=False, storeInternal=True,
        outputVariableType=ovt.Coordinates_tt))


def _solution_file_settings(ss, path: str, write_period: float) -> None:
    """Exudyn writes coordinates and velocities every output interval to a binary file, in C++.

    One write per output of the whole state is much cheaper than a sensor per quantity.
    """
    f = ss.solution.file
    f.write = True
    f.binary = True
    f.name = path
    f.writePeriod = write_period
    f.export.velocities = True
    f.export.accelerations = False
    f.export.algebraicCoordinates = False
    f.export.dataCoordinates = False
    f.export.ODE1Velocities = False
    ss.solution.sensors.writePeriod = write_period


def _run_fast(ac, scenario, excitation, mode, laws, inp, progress, t_wall) -> RunResult:
    """A run of the compiled engine from the shared inputs; the outputs formed as for the Exudyn engine."""
    from . import fast_engine

    t_build = time.perf_counter() - t_wall
    # compile or cache load of the run's law set, timed apart from the solve
    compiled = fast_engine.warm_up(batch=False, lawset=fast_engine.lawset_of(ac, mode, laws))["single"]
    t0 = time.perf_counter()
    X, V = fast_engine.solve(ac, mode, laws, *inp.solve_args(), progress=progress, lift_arm=scenario.lift_arm_m)
    t_solve = time.perf_counter() - t0
    t1 = time.perf_counter()
    result = fast_result(ac, scenario, excitation, mode, laws, inp, X, V,
                         {"build_s": t_build, "compile_s": compiled["seconds"], "solve_s": t_solve})
    result.timing["post_s"] = time.perf_counter() - t1
    result.settings["compiled_from_cache"] = compiled["from_cache"]
    return result


def fast_result(ac, scenario, excitation, mode, laws, inp, X, V, timing: dict, station=None) -> RunResult:
    """The RunResult of a fast-engine state X, V (SPEC DOFs at inp's output rows): outputs, events, settings.

    Shared by single runs and the Monte Carlo batches (:func:`mbs.studies.montecarlo.run_sample_batch`),
    so that a batched sample means exactly what a single run means. ``station``: the nose wheel's stations
    at ``inp.s`` if already known (runs of a batch on one road share them), else computed.
    """
    lift = scenario.lift(inp.t) if scenario.has_lift else np.zeros(inp.t.size)
    series = gear_series(ac, mode, laws, inp.q, inp.dq, X, V, *small_angle_kinematics(ac, X, V), lift,
                         lift_arm=scenario.lift_arm_m)
    _check_finite(series, inp.t, inp.step, mode)
    liftoff, zero_force = tyre_events(series)
    settings = _settings(ac, scenario, excitation, mode, inp.step, inp.output_dt, "fast",
                         "numba RK4 (fixed step, SPEC small-angle geometry)")
    return RunResult(t=inp.t, s=inp.s, v=inp.v, q=inp.q, dq=inp.dq, series=series, liftoff_events=liftoff,
                     zero_force_events=zero_force, stats_start=lead_in_time(scenario), timing=dict(timing),
                     settings=settings, X=X, V=V,
                     station=_station(excitation, inp.s) if station is None else station,
                     stats_end=_stats_end(scenario))


def _stats_end(scenario):
    """End of the statistics window: the scenario's end when a run-out follows it."""
    return float(scenario.duration) if getattr(scenario, "run_out_s", 0.0) else None


def _station(excitation, s):
    """The nose wheel's profile station at CG positions s (None for an excitation without stations)."""
    f = getattr(excitation, "nose_station", None)
    return None if f is None else np.asarray(f(s), dtype=float)


def _settings(ac, scenario, excitation, mode, step, output_dt, engine, solver) -> dict:
    """What a run records of its set-up; the stroke limits and static loads feed the plausibility checks."""
    from psd_reference.aircraft import static_loads
    limits = getattr(ac, "stroke_limits", None)
    return {"mode": mode, "step_s": step, "output_dt_s": output_dt, "engine": engine,
            "aircraft": ac.name, "mass_case": ac.mass_case, "solver": solver, "scenario": scenario.describe(),
            "excitation": getattr(excitation, "provenance", {}),
            "contact_length_m": getattr(excitation, "contact_length", None),
            "lead_in_s": float(getattr(scenario, "lead_in_s", None) or 0.0),
            "run_out_s": float(getattr(scenario, "run_out_s", 0.0) or 0.0),
            "static_wheel_loads_N": [float(w) for w in static_loads(ac)],
            "stroke_limits_m": None if limits is None else {g: list(lim) for g, lim in zip(GEAR_NAMES, limits)}}


def _collect(model, scenario, excitation, t, s, v, q, dq, sol, step, output_dt, mode, check, solver) -> dict:
    """The outputs of an Exudyn run from its solution rows (exact strut geometry)."""
    ac = model.ac
    nt = t.size
    # Exudyn accumulates time step by step: allow its rounding, not a shifted row
    if sol.shape[0] != nt or np.max(np.abs(sol[:, 0] - t)) > 1e-3 * output_dt:
        raise SimulationError(f"the solution holds {sol.shape[0]} samples at "
                              f"{sol[0, 0] if sol.size else 0:g}..{sol[-1, 0] if sol.size else 0:g} s, expected "
                              f"{nt} at 0..{t[-1]:g} s", float(sol[-1, 0]) if sol.size else 0.0)
    n2 = (sol.shape[1] - 1) // 2
    idx = [model.mbs.GetNodeODE2Index(model.nodes["airframe"]) + j for j in range(6)]
    idx += [model.mbs.GetNodeODE2Index(n) for n in model.nodes["wheels"]]
    X = sol[:, 1:1 + n2][:, idx]
    V = sol[:, 1 + n2:1 + 2 * n2][:, idx]
    to_spec = np.array([1.0, -1.0, -1.0, 1.0, 1.0, 1.0])
    Xs = X[:, [2, 4, 3, 6, 7, 8]] * to_spec
    Vs = V[:, [2, 4, 3, 6, 7, 8]] * to_spec
    lift = scenario.lift(t) if scenario.has_lift else np.zeros(nt)
    series = gear_series(ac, mode, model.laws, q, dq, Xs, Vs, *exact_kinematics(ac, X, V), lift,
                         lift_arm=scenario.lift_arm_m)
    _check_finite(series, t, step, mode)
    settings = _settings(ac, scenario, excitation, mode, step, output_dt, "exudyn",
                         f"Exudyn {solver} (explicit, fixed step)")
    if check:
        settings["force_check_max_rel"] = _force_check(model, series, step, output_dt, nt)
    liftoff, zero_force = tyre_events(series)
    return {"t": t, "s": s, "v": v, "q": q, "dq": dq, "series": series, "liftoff_events": liftoff,
            "zero_force_events": zero_force, "stats_start": lead_in_time(scenario), "settings": settings,
            "X": Xs, "V": Vs, "station": _station(excitation, s), "stats_end": _stats_end(scenario)}


def _check_finite(series, t, step, mode) -> None:
    for k, arr in series.items():
        # a finite sum means every value is finite (one pass, no temporary); an infinite or NaN one is
        # looked at value by value (finite values may overflow the sum)
        if not np.isfinite(np.sum(arr)) and not np.all(np.isfinite(arr)):
            bad = int(np.argmax(~np.isfinite(arr)))
            raise SimulationError(f"the state stopped being finite ({k}) at t = {t[bad]:.4f} s; "
                                  f"{_hint(step, mode)}", float(t[bad]))


def _force_check(model, series, step, output_dt, nt) -> dict:
    """Largest relative differences of Exudyn's connector forces and accelerations from the outputs."""
    ac, mbs = model.ac, model.mbs
    ratio = int(round(output_dt / step))

    def sensor(name):
        return output_rows(mbs.GetSensorStoredData(model.sensors[name]), step, ratio, nt - 1)[:, 1:]

    worst = {}
    for g in GEAR_NAMES:
        fs_x = -sensor(f"strut_f_{g}")[:, 0]
        ft_x = -sensor(f"tyre_f_{g}")[:, 0]
        worst[f"strut_{g}"] = float(np.max(np.abs(fs_x - series[f"strut_force_{g}"])) / np.max(np.abs(fs_x)))
        worst[f"tyre_{g}"] = float(np.max(np.abs(ft_x - series[f"tyre_force_{g}"])) / np.max(np.abs(ft_x)))
    acc = sensor("air_acc")
    cga, psa = series["CGA"], series["PSA"]
    worst["CGA"] = float(np.max(np.abs(acc[:, 2] - cga)) / np.max(np.abs(cga)))
    psa_exu = acc[:, 2] + ac.xp * theta_from_exudyn(acc[:, 4])
    worst["PSA"] = float(np.max(np.abs(psa_exu - psa)) / np.max(np.abs(psa)))
    return worst


# ------------------------------------------------------------------------------------------- batches of runs
#: runs of one compiled batch call at most (the state of every run of a call is held at once)
BATCH_RUNS = 32


@dataclass(frozen=True)
class RunSpec:
    """One run of a batch: the arguments of :func:`run` (SPEC sections 11, 12).

    Attributes
    ----------
    ac : Aircraft (at the scenario's mass case)
    scenario : mbs.scenarios.Scenario
    excitation : mbs.excitation.WheelExcitation
    mode : {"nonlinear", "linear"}
    laws : gear laws (n, r, l) or None (the aircraft file's)
    step : RK4 step [s] or None (:func:`default_step`)
    output_dt : output interval [s]
    """

    ac: object
    scenario: object
    excitation: object
    mode: str = NONLINEAR
    laws: tuple | None = None
    step: float | None = None
    output_dt: float = OUTPUT_DT


class BatchRunError(SimulationError):
    """A run of a batch failed; ``runs`` lists the failed runs' indices in the batch's list of specs."""

    def __init__(self, message: str, t_reached: float, runs=(0,)):
        super().__init__(message, t_reached)
        self.runs = tuple(int(r) for r in runs)

    def __reduce__(self):  # pickles back from a worker process with its run indices
        return (type(self), (str(self), self.t_reached, self.runs))


def run_batch(specs, engine: str = "fast", reduce=None, parallel=None, max_runs: int = BATCH_RUNS,
              scratch: dict | None = None) -> list:
    """Many runs: ``[reduce(run(spec)) for spec in specs]``, the fast engine's in compiled batches.

    The one batch entry of every study (Monte Carlo, the design load envelope, ...). With the fast engine
    the runs are set up as :func:`run` sets them up (:func:`run_inputs`; runs that share a scenario and an
    excitation object share its road pieces, their initial states are each run's own static equilibrium),
    grouped by law set and step grid, and each group is integrated by :func:`mbs.fast_engine.solve_batch`
    in calls of at most ``max_runs`` runs; run r's state equals a single fast run's bit for bit (the batch
    kernel is the single-run loop over runs), so its :class:`RunResult` (:func:`fast_result`) means exactly
    what :func:`run`'s means. With the Exudyn engine the runs are made one after the other.

    Parameters
    ----------
    specs : sequence of RunSpec
    engine : {"fast", "exudyn"}
    reduce : callable(RunResult) -> object, optional
        Applied to each run's result as soon as it is formed, so that a batch keeps only what a study
        needs (a run's series hold ~23 floats per output row); default: the RunResult itself.
    parallel : bool, optional
        numba ``prange`` over the runs of a call (default: :func:`mbs.fast_engine.solve_batch`'s rule).
    max_runs : int
        Runs per compiled call at most.
    scratch : dict, optional
        Memory of the compiled calls' states, reused from call to call and from batch to batch
        (:func:`mbs.fast_engine.solve_batch`): a run's ``X``, ``V`` and the series made from them are then
        valid only inside ``reduce``, which must keep none of them (a Monte Carlo sample keeps numbers).

    Returns
    -------
    list
        One entry per spec, in the order of ``specs``. Each RunResult's ``timing["solve_s"]`` is its
        call's solve time divided by the call's runs.

    Raises
    ------
    BatchRunError
        A run's solver failed or its state stopped being finite; ``runs`` gives its index in ``specs``.
    """
    specs = list(specs)
    reduce = (lambda r: r) if reduce is None else reduce
    if engine not in ENGINES:
        raise InputError(f"unknown engine {engine!r}; valid: {', '.join(ENGINES)}")
    if engine == "exudyn":
        out = []
        for k, sp in enumerate(specs):
            try:
                out.append(reduce(run(sp.ac, sp.scenario, sp.excitation, mode=sp.mode, laws=sp.laws,
                                      step=sp.step, output_dt=sp.output_dt, engine="exudyn")))
            except SimulationError as err:
                raise BatchRunError(str(err), err.t_reached, (k,)) from None
        return out
    from . import fast_engine
    from .gear import gear_laws
    from .model import static_state

    prepared = []  # (laws, inputs) per spec
    shared = {}  # (scenario, excitation, step, output_dt) -> inputs: the road pieces depend on these only
    for sp in specs:
        if sp.mode not in MODES:
            raise InputError(f"unknown model mode {sp.mode!r}; valid: {', '.join(MODES)}")
        laws = (tuple(sp.laws) if sp.laws is not None else gear_laws(sp.ac)) if sp.mode == NONLINEAR else None
        key = (id(sp.scenario), id(sp.excitation), sp.step, float(sp.output_dt))
        inp = shared.get(key)
        if inp is None:  # its initial state is this spec's (run_inputs: the static state under the initial lift)
            inp = shared[key] = run_inputs(sp.ac, sp.scenario, sp.excitation, sp.mode, laws, sp.step, sp.output_dt)
        else:  # another aircraft (a Monte Carlo draw) on the same road: its own static state, as run_inputs
            check_mass_case(sp.ac, sp.scenario)
            sc = sp.scenario
            lift0 = float(sc.lift(inp.t[:1])[0]) if sc.has_lift else 0.0
            start = sc.initial_state(sp.ac, sp.mode, laws, inp.q[0], inp.dq[0], exact=False)  # a touchdown's
            x0, v0 = (static_state(sp.ac, sp.mode, laws, lift0, inp.q[0]).X, np.zeros(6)) if start is None else start
            inp = dataclasses.replace(inp, x0=np.array(x0, dtype=float), v0=np.array(v0, dtype=float))
        prepared.append((laws, inp))
    groups = {}
    for k, (sp, (laws, inp)) in enumerate(zip(specs, prepared)):
        key = (fast_engine.lawset_of(sp.ac, sp.mode, laws), sp.mode, inp.pieces.shape[0], inp.step, inp.ratio,
               inp.lift_per_step is None)
        groups.setdefault(key, []).append(k)
    out = [None] * len(specs)
    for (lawset, mode, *_), members in groups.items():
        for c0 in range(0, len(members), max(1, int(max_runs))):
            call = members[c0:c0 + max(1, int(max_runs))]
            inputs = [prepared[k][1] for k in call]
            first = inputs[0]
            params = np.stack([fast_engine.pack_parameters(specs[k].ac, mode, prepared[k][0],
                                                           specs[k].scenario.lift_arm_m) for k in call])
            pieces = first.pieces if all(i.pieces is first.pieces for i in inputs) else \
                np.stack([i.pieces for i in inputs])
            if first.lift_per_step is None or all(i.lift_per_step is first.lift_per_step for i in inputs):
                lift = first.lift_per_step
            else:
                lift = np.stack([i.lift_per_step for i in inputs])
            x0 = np.stack([i.x0 for i in inputs])
            v0 = np.stack([i.v0 for i in inputs])  # zeros but for a touchdown's sink
            t0 = time.perf_counter()
            try:
                X, V = fast_engine.solve_batch(params, mode, pieces, first.step, first.ratio, lift, x0,
                                               v0, parallel=parallel, lawset=lawset, scratch=scratch)
            except SimulationError as err:
                runs = [call[r] for r in getattr(err, "runs", (0,))]
                raise BatchRunError(str(err), err.t_reached, runs) from None
            solve_s = (time.perf_counter() - t0) / len(call)
            del pieces, lift
            stations = {}  # per road (excitation and inputs): the nose wheel's stations, computed once
            for j, k in enumerate(call):
                sp = specs[k]
                road = (id(sp.excitation), id(inputs[j].s))
                if road not in stations:
                    stations[road] = _station(sp.excitation, inputs[j].s)
                try:
                    result = fast_result(sp.ac, sp.scenario, sp.excitation, mode, prepared[k][0], inputs[j],
                                         X[j], V[j], {"solve_s": solve_s}, station=stations[road])
                except SimulationError as err:
                    raise BatchRunError(str(err), err.t_reached, (k,)) from None
                out[k] = reduce(result)
            del X, V
    return out
