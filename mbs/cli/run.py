"""``taxisim run``: a time-domain run of the nonlinear aircraft on a synthesised or measured profile."""
from __future__ import annotations

import json
import math
from pathlib import Path

from profiles.psd_models import DEFAULT_PRESET, get_preset
from profiles.synthesis import DEFAULT_BAND
from psd_reference.aircraft import GEAR_NAMES, KMH, G, static_loads, static_strut_loads
from psd_reference.laws import LINEAR, NONLINEAR
from psd_reference.laws import law_record as law_values
from psd_reference.linear_model import MAIN_RESPONSES, RESPONSE_UNITS
from psd_reference.pem import DEFAULT_BAND_HZ, REFERENCE_SPEED_KMH

from . import command_help
from .common import RunFailure, UsageError, at_most, choice, load_aircraft_arg, positive
from .options import (
    add_aircraft,
    add_coherence,
    add_engine,
    add_out,
    add_pavement,
    add_profile_reading,
    add_renamed,
    add_seed,
    add_speed,
    read_profile_arg,
)
from .output import BackgroundCSV, safe_output, write_csv, write_json

DEFAULT_DURATION_S = 120.0
DEFAULT_SEED = 1
#: the largest run held in memory: inputs on the step grid and outputs (8-byte floats) [bytes]
MAX_RUN_BYTES = 8e9
#: the longest tyre-enveloping length accepted [m]
MAX_CONTACT_LENGTH_M = 5.0
#: --threshold names: the summary's responses (MGDLC is the right main gear) and the left main
THRESHOLD_NAMES = {"CGA": "CGA", "PSA": "PSA", "NGDLC": "NGDLC", "MGDLC": "MGDLC_R", "MGDLC_L": "MGDLC_L"}
ACCELERATIONS = ("CGA", "PSA")
#: the --pavement name of a level runway (no roughness): the base of a run on discrete events alone
FLAT = "flat"


def register(sub):
    from ..spectra import DEFAULT_SEGMENT_S

    p = sub.add_parser("run", help=command_help("run"),
                       description="Simulate the B737-800 multibody model (SPEC sections 1-5, 9, 11) on a "
                                   "synthesised or measured runway profile and write time series, Welch "
                                   "PSDs over the PEM reference, and a summary.")
    p.add_argument("--scenario", default="taxi",
                   help="taxi (constant speed), takeoff, landing, or touchdown (14 CFR 25.473 vertical: main gears "
                        "first at a sink rate, then the landing roll-out; SPEC section 17) (default taxi)")
    p.add_argument("--sink", type=float, default=None, metavar="MPS",
                   help=f"touchdown sink rate [m/s] (default {_sc().DEFAULT_SINK_MPS:g} = 10 ft/s, the limit descent "
                        "velocity at the design landing weight)")
    p.add_argument("--lift-ratio", type=float, default=None, metavar="R",
                   help=f"touchdown lift during the impact over the weight (default {_sc().DEFAULT_LIFT_RATIO:g}: "
                        "lift = weight, 25.473)")
    p.add_argument("--pitch", type=float, default=None, metavar="DEG",
                   help="touchdown pitch attitude [deg], nose up (default: the aircraft file's [touchdown] pitch_deg)")
    add_speed(p, None, f"taxi speed [km/h] (default {REFERENCE_SPEED_KMH:g}; taxi and replays only)")
    p.add_argument("--duration", type=float, default=None,
                   help=f"analysed time [s] from the scenario's start; the settling lead-in is run before it "
                        f"(default: {DEFAULT_DURATION_S:g} for taxi, the whole roll for takeoff/landing, the whole "
                        "profile for a replay)")
    p.add_argument("--speed-file", metavar="FILE", default=None,
                   help="speed history, two columns t [s], v [m/s]; replaces --scenario/--speed")
    add_pavement(p, None, extra=(FLAT,), extra_help=f"; {FLAT}: a level runway, for --event alone")
    add_seed(p, None, f"seed of the synthesised profile (default {DEFAULT_SEED})")
    add_coherence(p, None)
    p.add_argument("--profile", metavar="FILE", default=None,
                   help="replay a measured profile instead (1 track for every wheel, or 3: nose, right, left)")
    add_profile_reading(p)
    p.add_argument("--highpass", type=float, default=None, metavar="WAVELENGTH",
                   help="high-pass cutoff wavelength [m] for a replayed profile after detrending "
                        f"(default {1.0 / DEFAULT_BAND[0]:g}; 0: none)")
    p.add_argument("--event", action="append", default=[], metavar="SPEC",
                   help="a discrete event added to the wheel inputs after any preprocessing of the profile "
                        "(repeatable): 1-cosine:height=H,length=L,at=X0, double-1-cosine:height=H,length=L,gap=G,"
                        "at=X0, step:height=H,ramp=R,at=X0 [m]; negative H for a dip; track=all|nose|mains|right|"
                        "left (default all); X0 a runway station (SPEC section 18)")
    p.add_argument("--linear", action="store_true", help="linear Table 2 gear laws (validation mode)")
    p.add_argument("--keep-gear-laws", action="store_true",
                   help="run the aircraft file's [nonlinear] laws as written even if they were calibrated from "
                        "other [strut]/[tyre]/mass values (default: recalibrate them, SPEC section 5)")
    add_aircraft(p)
    add_engine(p, "exudyn")
    p.add_argument("--step", type=float, default=None,
                   help="RK4 step [s], dividing 1 ms (default 0.5 ms at up to 100 km/h, shorter above)")
    p.add_argument("--tyre-envelope", type=float, default=None, metavar="LC",
                   help="tyre enveloping: moving average of each track over LC [m] (PEM uses sinc^2)")
    add_renamed(p, "--segment-s", "--segment", "the Welch segment length in seconds", type=float, default=None,
                metavar="S", help=f"Welch segment length [s] (default {DEFAULT_SEGMENT_S:g}, or a quarter of a "
                                  f"record shorter than {4 * DEFAULT_SEGMENT_S:g} s)")
    p.add_argument("--threshold", action="append", default=[], metavar="NAME=VALUE",
                   help="count exceedances of |NAME| > VALUE (band-limited and full record), repeatable; NAME "
                        f"one of {', '.join(THRESHOLD_NAMES)}; a g suffix for CGA/PSA (e.g. PSA=0.3g); "
                        "the 0.4 g cockpit criterion on PSA and CGA is always counted")
    p.add_argument("--output-step", type=float, default=None, metavar="S",
                   help="write timeseries.csv and inputs.csv every S seconds, a multiple of the 1 ms output "
                        "interval (default 0.001; statistics always use every sample)")
    p.add_argument("--sn-slope", type=float, default=None, metavar="M",
                   help="S-N slope m for a relative Miner damage per km of the rainflow cycles, sum n S^m / km "
                        "with C = 1 in the response's unit (SPEC section 18; e.g. 4; default: no damage)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    add_out(p, "taxisim-out/run")
    p.set_defaults(func=run_cli)


def _sc():
    from .. import scenarios
    return scenarios


def _is_touchdown(args) -> bool:
    return args.scenario == "touchdown" and not args.speed_file


def _refuse_conflicts(args) -> None:
    """Options that the chosen run would silently ignore are refused (SPEC section 14: no silent input)."""
    if args.speed_file and (args.scenario != "taxi" or args.speed is not None):
        raise UsageError("--speed-file gives the speed history: drop --scenario/--speed")
    if args.scenario in ("takeoff", "landing", "touchdown") and args.speed is not None:
        raise UsageError(f"--scenario {args.scenario} has its own speed history (SPEC section 9): drop --speed")
    if not _is_touchdown(args):
        given = [f for f, v in (("--sink", args.sink), ("--lift-ratio", args.lift_ratio), ("--pitch", args.pitch))
                 if v is not None]
        if given:
            raise UsageError(f"{', '.join(given)} describe(s) a touchdown: add --scenario touchdown or drop "
                             f"{'it' if len(given) == 1 else 'them'}")
    else:
        if not args.profile and args.pavement is None and (args.seed is not None or args.coherence is not None):
            raise UsageError("a touchdown runs on a flat runway unless --pavement or --profile is given: --seed and "
                             "--coherence describe a synthesised profile; add --pavement PRESET or drop them")
        sc = _sc()
        positive(args.sink, "--sink", "m/s", allow_zero=True)
        at_most(args.sink, "--sink", sc.MAX_SINK_MPS, "m/s", "three times the 10 ft/s limit descent velocity; "
                "a value in ft/s?")
        positive(args.lift_ratio, "--lift-ratio", "", allow_zero=True)
        at_most(args.lift_ratio, "--lift-ratio", sc.MAX_LIFT_RATIO, "x weight",
                "a lift above the weight lifts the aircraft off again")
        if args.pitch is not None:
            from psd_reference.aircraft import MAX_TOUCHDOWN_PITCH_DEG
            positive(args.pitch, "--pitch", "deg", allow_zero=True)
            at_most(args.pitch, "--pitch", MAX_TOUCHDOWN_PITCH_DEG, "deg",
                    "a transport's tail strikes the runway near 10-11 deg")
    if args.pavement == FLAT:
        given = [f for f, v in (("--seed", args.seed), ("--coherence", args.coherence)) if v is not None]
        if given:
            raise UsageError(f"--pavement {FLAT} is a level runway: {', '.join(given)} would be ignored; drop "
                             f"{'it' if len(given) == 1 else 'them'}")
        if not args.event and not _is_touchdown(args):  # a touchdown excites the aircraft itself
            raise UsageError(f"--pavement {FLAT} without --event: nothing would excite the aircraft; add an "
                             "--event (e.g. --event 1-cosine:height=0.03,length=10,at=200)")
    if args.profile:
        given = [f for f, v in (("--pavement", args.pavement), ("--seed", args.seed),
                                ("--coherence", args.coherence)) if v is not None]
        if given:
            raise UsageError(f"--profile replays a measured profile: {', '.join(given)} would be ignored; drop "
                             f"{'it' if len(given) == 1 else 'them'}")
    else:
        reading = [f for f, v in (("--units", args.units), ("--distance-units", args.distance_units),
                                  ("--elevation-units", args.elevation_units), ("--fill", args.fill),
                                  ("--delimiter", args.delimiter), ("--columns", args.columns),
                                  ("--despike", args.despike or None), ("--highpass", args.highpass))
                   if v is not None]
        if reading:
            raise UsageError(f"{', '.join(reading)} describe(s) a --profile file; none is given")


def _scenario(args, prof=None, ac=None):
    """The scenario with its settling lead-in before t = 0 (SPEC section 11)."""
    from .. import scenarios
    from ..excitation import replay_distance
    positive(args.duration, "--duration", "s")
    if args.speed_file:
        return scenarios.from_speed_history(args.speed_file, args.duration, ac=ac).with_lead_in()
    choice(args.scenario, scenarios.RUN_SCENARIOS, "scenario")
    if args.scenario == "taxi":
        speed = (args.speed or REFERENCE_SPEED_KMH) * KMH
        duration = args.duration
        if duration is None:
            duration = DEFAULT_DURATION_S
            if prof is not None:  # the whole profile: nose on the first station to the mains on the last
                duration = math.floor(1e3 * (replay_distance(ac, prof) - 1e-6) / speed) / 1e3
        return scenarios.taxi(speed, duration, ac=ac).with_lead_in()
    if args.scenario == "takeoff":
        return scenarios.takeoff(ac, args.duration).with_lead_in()
    if args.scenario == "touchdown":  # no lead-in: it starts in the air at contact (SPEC section 17)
        sink = scenarios.DEFAULT_SINK_MPS if args.sink is None else args.sink
        ratio = scenarios.DEFAULT_LIFT_RATIO if args.lift_ratio is None else args.lift_ratio
        return scenarios.touchdown(ac, sink, ratio, args.duration, args.pitch)
    return scenarios.landing(ac, args.duration).with_lead_in()


def _read_profile(args):
    """The --profile file as read (``--despike``: despiked on reading, the spikes named)."""
    if args.highpass is None:
        args.highpass = 1.0 / DEFAULT_BAND[0]
    if args.highpass < 0:
        raise UsageError(f"--highpass must be >= 0, got {args.highpass:g}")
    if not Path(args.profile).is_file():
        raise UsageError(f"--profile {args.profile}: no such file")
    return read_profile_arg(args, args.profile)


def _excitation(args, ac, scenario, prof, events=()):
    from .. import excitation
    positive(args.tyre_envelope, "--tyre-envelope", "m")
    at_most(args.tyre_envelope, "--tyre-envelope", MAX_CONTACT_LENGTH_M, "m",
            "a tyre's contact length is well below a metre")
    if prof is not None:
        exc = excitation.measured(ac, prof, scenario.distance, highpass_wavelength=args.highpass or None,
                                  contact_length=args.tyre_envelope, lead_in_m=scenario.lead_in_distance,
                                  run_out_m=scenario.run_out_distance)
    elif args.pavement == FLAT:
        exc = excitation.flat(ac, scenario.distance + scenario.run_out_distance,
                              contact_length=args.tyre_envelope, lead_in_m=scenario.lead_in_distance)
    else:
        exc = excitation.synthesised(ac, get_preset(args.pavement), scenario.distance + scenario.run_out_distance,
                                     seed=args.seed,
                                     coherence=args.coherence, contact_length=args.tyre_envelope,
                                     lead_in_m=scenario.lead_in_distance)
    return excitation.with_events(exc, events)


def parse_events(args) -> tuple:
    """The ``--event`` specs as :class:`profiles.events.Event` (one-line errors naming the field)."""
    from profiles.events import parse_event
    return tuple(parse_event(text, "--event") for text in args.event)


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
        raise UsageError(f"--duration {scenario.duration:g} s at a {h * 1e3:g} ms step needs about "
                         f"{nbytes / 1e9:.3g} GB of memory, above the limit of {MAX_RUN_BYTES / 1e9:g} GB; "
                         "split the run into shorter ones")


def _progress_bar(total_hint: str):
    from tqdm import tqdm
    state = {"bar": None}

    def update(done, total):
        if state["bar"] is None:
            state["bar"] = tqdm(total=total, unit="step", desc=total_hint, disable=None, leave=False,
                                mininterval=0.5)
        bar = state["bar"]
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update


def _check_record(scenario, args) -> None:
    """The analysed record must hold one period of the band's lower edge (10 s at 0.1 Hz)."""
    need = 1.0 / DEFAULT_BAND_HZ[0]
    if scenario.duration < need - 1e-9:
        what = (f"--duration {scenario.duration:g} s" if args.duration is not None else
                f"the whole profile ({scenario.duration:g} s at {scenario.start_speed / KMH:g} km/h)")
        raise UsageError(f"{what} leaves no statistics: the analysed record must hold one period of the band's "
                         f"lower edge ({DEFAULT_BAND_HZ[0]:g} Hz: {need:g} s); the lead-in is run before it")


def parse_threshold(text: str):
    """A ``--threshold NAME=VALUE`` as a :class:`mbs.statistics.Threshold` (one wording for every bad value)."""
    from ..statistics import Threshold

    bad = UsageError(f"--threshold {text!r}: expected NAME=VALUE with NAME one of {', '.join(THRESHOLD_NAMES)} "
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


def _output_every(step) -> int:
    """Rows per written row of --output-step S (a whole multiple of the 1 ms output interval)."""
    from ..simulate import OUTPUT_DT

    if step is None:
        return 1
    positive(step, "--output-step", "s")
    k = round(step / OUTPUT_DT)
    if k < 1 or abs(k * OUTPUT_DT - step) > 1e-9 * max(step, 1.0):
        raise UsageError(f"--output-step {step:g} s must be a whole multiple of the {OUTPUT_DT * 1e3:g} ms "
                         "output interval")
    return int(k)


def _fmt(x, width: int = 9) -> str:
    return f"{'-':>{width}}" if x is None else f"{x:{width}.4g}"


def _per_gear(d, fmt="{:d}") -> str:
    return "/".join(fmt.format(d[g]) for g in GEAR_NAMES)


def _report(title, result, summary, stats, pem) -> None:
    """The console table: band-limited and full statistics, exceedances, events, ride, warnings."""
    lead = summary["lead_in"]
    lead_text = (f"after a {lead['duration_s']:g} s lead-in at "
                 + (f"{lead['speed_kmh']:g} km/h ({lead['distance_m']:.0f} m)" if lead["speed_kmh"] else "rest")
                 if lead["duration_s"] else "no lead-in")
    print(f"{title}: {summary['duration_s']:g} s analysed ({summary['distance_m']:.0f} m"
          + (f", stations {summary['station_range_m'][0]:.1f}-{summary['station_range_m'][1]:.1f} m"
             if summary.get("station_range_m") and summary.get("profile") else "")
          + f") {lead_text}; engine {result.settings['engine']}, step {summary['step_s'] * 1e3:g} ms, "
          f"build {result.timing['build_s']:.2f} s, solve {result.timing['solve_s']:.2f} s")
    if summary["speed_range_kmh"][1] > summary["speed_range_kmh"][0]:
        print(f"  analysed: {summary['analysed']}")
    b0, b1 = stats.band
    print(f"  band {b0:g}-{b1:g} Hz (Welch {stats.segment_s:g} s segments, {stats.dof:.1f} dof)          full record")
    print(f"  {'response':<8} {'rms':>9} {'peak':>9} {'PEM rms':>9}   {'rms_full':>9} {'peak_full':>9}  unit")
    for name in MAIN_RESPONSES:
        pem_val = summary["pem_rms"][name] if pem is not None else None
        print(f"  {name:<8} {_fmt(summary['rms'][name])} {_fmt(summary['peak'][name])} {_fmt(pem_val)}   "
              f"{_fmt(summary['rms_full'][name])} {_fmt(summary['peak_full'][name])}  {RESPONSE_UNITS[name]}")
    b = f"band {b0:g}-{b1:g} Hz"
    print(f"  exceedances of |x| > threshold: onsets (time above)   {b:>16}   {'full record':>16}")
    for e in summary["exceedances"]:
        label = f"{e['threshold_g']:.3g} g" if "threshold_g" in e else f"{e['threshold']:.4g}"
        what = f"{e['response']} {label}, {e['source']}"
        print(f"    {what:<48} {e['count']:>6d} ({e['time_above_s']:6.3g} s)   "
              f"{e['count_full']:>6d} ({e['time_above_full_s']:6.3g} s)")
    if "strut" in summary:
        st = summary["strut"]
        print(f"  tyre events (n/r/l): lift-offs {_per_gear(summary['liftoff_events_per_gear'])}, zero-force "
              f"{_per_gear(summary['zero_force_events_per_gear'])}; max tyre force / static "
              + (_per_gear(summary["tyre_force_max_over_static"], "{:.2f}")
                 if summary["tyre_force_max_over_static"] else "-"))
        lim = st["limits_m"]
        lim_text = "" if lim is None else "; limits " + "/".join(
            f"+{lim[g]['compression']:.3f}-{lim[g]['extension']:.3f}" for g in GEAR_NAMES)
        events = "" if st["bottoming_events"] is None else (
            f"; bottoming {_per_gear(st['bottoming_events'])}, topping {_per_gear(st['topping_events'])}")
        print(f"  strut strokes from static (n/r/l) [m]: max compression "
              f"{_per_gear(st['max_compression_m'], '{:.3f}')}, max extension "
              f"{_per_gear(st['max_extension_m'], '{:.3f}')}{lim_text}{events}")
    if summary["aw"]:
        print("  ride (ISO 2631-1 Wk): " + "; ".join(
            f"{k} aw {summary['aw'][k]:.3g} m/s^2, VDV {summary['vdv'][k]:.3g} m/s^1.75, MTVV "
            f"{_fmt(summary['mtvv'][k], 0).strip()} m/s^2" for k in summary["aw"]))
    for w in summary["warnings"]:
        print(f"warning: {w}")


def run_cli(args) -> int:
    from .. import simulate

    _refuse_conflicts(args)
    if args.step is not None:
        positive(args.step, "--step", "s")
    positive(args.segment_s, "--segment-s", "s")
    thresholds = [parse_threshold(t) for t in args.threshold]
    from ..loadspectra import check_sn_slope
    args.sn_slope = check_sn_slope(args.sn_slope)
    events = parse_events(args)
    every = _output_every(args.output_step)
    prof = _read_profile(args) if args.profile else None
    touchdown = _is_touchdown(args)
    if touchdown and not args.profile and args.pavement is None:
        args.pavement = FLAT  # SPEC section 17: a touchdown's default runway is flat
    if not args.profile and args.pavement != FLAT:
        args.pavement = args.pavement or DEFAULT_PRESET
        args.seed = DEFAULT_SEED if args.seed is None else args.seed
        args.coherence = args.coherence or "isotropic"
    mass_case = {"takeoff": "takeoff", "landing": "landing", "touchdown": "landing"}.get(args.scenario, "taxi") \
        if not args.speed_file else "taxi"
    ac = load_aircraft_arg(args.aircraft, mass_case)
    scenario = _scenario(args, prof, ac)
    _check_record(scenario, args)
    _check_size(scenario, args.step)
    mode = LINEAR if args.linear else NONLINEAR
    laws, law_record = None, None
    if mode == NONLINEAR:
        from psd_reference.statlin import resolve_gear_laws
        resolution = resolve_gear_laws(ac, keep_file_laws=args.keep_gear_laws)
        laws, law_record = resolution.laws, resolution.as_dict()
        if resolution.source != "file":
            # a kept-laws note is itself a warning line ("warning: kept gear laws ...")
            print(resolution.note if resolution.note.startswith("warning:") else f"note: {resolution.note}")
    elif args.keep_gear_laws:
        raise UsageError("--keep-gear-laws is about the nonlinear gear laws; --linear runs Table 2's linear gear")
    if touchdown:
        from ..touchdown import check_touchdown_laws
        check_touchdown_laws(ac, mode, laws)  # SPEC section 17: struts from full extension, before any work
    exc = _excitation(args, ac, scenario, prof, events)
    check_event_stations(events, exc, scenario, prof)
    label = f"{scenario.name} {mode} ({args.engine})"
    try:
        result = simulate.run(ac, scenario, exc, mode=mode, laws=laws, step=args.step,
                              progress=_progress_bar(label), engine=args.engine)
    except simulate.SimulationError as err:
        raise RunFailure(str(err)) from None
    from ..statistics import cockpit_thresholds
    stats = result.statistics(segment_s=args.segment_s, thresholds=(*cockpit_thresholds(), *thresholds))

    pem = None
    pem_note = None
    speed_ref = scenario.reference_speed
    if args.profile:
        pem_note = "measured profile replayed: no roughness model for a PEM reference"
    elif args.pavement == FLAT:
        pem_note = "flat runway: no roughness, no PEM reference"
    elif speed_ref is None:
        pem_note = "speed varies: the stationary PEM reference does not apply"
    else:
        from psd_reference.pem import pem_response
        pem = pem_response(ac, get_preset(args.pavement), speed_ref, args.coherence, band=stats.band,
                           spatial_band=tuple(exc.provenance.get("band_cpm", DEFAULT_BAND)),
                           contact_length=args.tyre_envelope, pavement_name=args.pavement)

    import time

    from ..loadspectra import level_crossings, rainflow_spectra, sigma_counts
    t_spectra = time.perf_counter()
    crossings = level_crossings(result, stats, pem)
    at_sigma = crossings.sigma_table(sigma_counts(result, crossings, stats))
    cycles = rainflow_spectra(result, sn_slope=args.sn_slope)
    t_spectra = time.perf_counter() - t_spectra

    summary = result.summary(stats)
    summary["timing"]["load_spectra_s"] = round(t_spectra, 4)
    summary["load_spectra"] = _spectra_summary(crossings, at_sigma, cycles)
    summary.update({"seed": None if args.profile else args.seed, "pavement": None if args.profile else args.pavement,
                    "profile": args.profile, "output_step_s": every * simulate.OUTPUT_DT})
    summary["events"] = [ev.as_dict() for ev in events]
    if events:
        summary["events_note"] = exc.provenance["events_note"]
    loads = None
    if touchdown:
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
                "gear_law_source": law_record,
                "static_wheel_loads_at_rest_N": list(static_loads(ac)),
                "static_strut_loads_at_rest_N": list(static_strut_loads(ac)),
                "mode": mode, "scenario": scenario.describe(), "excitation": exc.provenance,
                "engine": result.settings["engine"], "solver": result.settings["solver"],
                "step_s": result.settings["step_s"]}

    speeds, analysed = _analysed(scenario, args, summary["speed_range_kmh"], ac)
    summary["analysed"] = analysed
    summary["statistics"]["ci95_applies"] = speed_ref is not None
    ground = (Path(args.profile).name if args.profile else "flat runway" if args.pavement == FLAT
              else f"{args.pavement} seed {args.seed}")
    title = (f"{ac.name} {scenario.name} ({mode}), {ground}, "
             + (f"sink {scenario.sink_mps:g} m/s, lift {scenario.lift_ratio:g} W, pitch "
                f"{math.degrees(scenario.pitch_rad):g} deg, " if touchdown else "") + speeds
             + (f", {len(events)} event{'s' * (len(events) > 1)}" if events else ""))
    nonstationary = None if speed_ref is not None else f"speed {speeds}"
    from ..outputs import SERIES, SERIES_UNITS
    with safe_output(args.out, "run", args.force) as tmp:
        units = ", ".join(f"{k} [{SERIES_UNITS[k]}]" for k in SERIES)
        lead = (f"t = 0, s = 0 at the scenario's start; the {result.lead_in_s:g} s lead-in has t < 0, the "
                f"{summary['run_out_s']:g} s run-out t > {result.stats_end:g} s (neither is in the statistics)"
                + ("; station_m: profile station under the nose wheel" if result.station is not None else ""))
        # the long table is formatted in a thread (compiled, GIL released) while the plots are drawn
        timeseries = BackgroundCSV(tmp / "timeseries.csv", result.as_dict(every),
                                   header_comment=f"taxisim run: {title}\n{lead}; every "
                                                  f"{every * simulate.OUTPUT_DT:g} s\nunits: {units}")
        inputs = result.inputs(every)
        event_note = ""
        if events:
            event_q = exc.event_elevation(result.s)[result._rows(every)]
            inputs.update({f"event_{g}": event_q[:, i] for i, g in enumerate(GEAR_NAMES)})
            event_note = ("\nq includes the discrete events (" + "; ".join(ev.spec() for ev in events) + "), added "
                          "after all preprocessing of the profile; event_n, event_r, event_l [m]: the events alone")
        write_csv(tmp / "inputs.csv", inputs,
                  header_comment="wheel inputs applied: ground elevation q [m] and rate dq [m/s] under the nose, "
                                 f"right-main and left-main wheels\n{lead.split(';')[0]}{event_note}")
        write_json(tmp / "aircraft.json", aircraft)
        welch_cols = {"freq_hz": stats.freq, **{k: stats.psd[k] for k in SERIES
                                                 if k in ("CGA", "PSA", "NGDLC", "MGDLC_R", "MGDLC_L")
                                                 or k.startswith("stroke")}}
        write_csv(tmp / "welch.csv", welch_cols,
                  header_comment=f"Welch PSDs (one-sided, Hann, 50 % overlap, {stats.segment_s:g} s segments, "
                                 f"{stats.dof:.1f} dof), window {stats.window[0]:g}-{stats.window[1]:g} s; "
                                 + (f"95 % band = PSD x [{stats.ci_low:.4g}, {stats.ci_high:.4g}]"
                                    if nonstationary is None else
                                    f"{nonstationary}: a non-stationary record, the PSD is the window's average "
                                    "of a changing spectrum and has no chi-square band"))
        write_json(tmp / "summary.json", summary)
        _write_spectra(tmp, crossings, cycles, title)
        if not args.no_plots:
            from ..plots.run import plot_time_histories, plot_welch
            fig = plot_time_histories(result, title, stats=stats,
                                      events=exc.event_elevation(result.s) if events else None)
            fig.savefig(tmp / "timeseries.png", dpi=100)
            fig = plot_welch(stats, pem, title, nonstationary=nonstationary)
            fig.savefig(tmp / "welch.png", dpi=100)
            from ..plots.loadspectra import plot_crossings, plot_rainflow
            plot_crossings(crossings, title).savefig(tmp / "crossings.png", dpi=100)
            plot_rainflow(cycles, title).savefig(tmp / "rainflow.png", dpi=100)
        if touchdown:
            from ..touchdown import touchdown_series
            write_csv(tmp / "touchdown.csv", touchdown_series(result, ac, scenario, laws),
                      header_comment=f"taxisim run: {title}\ntouchdown: vertical ground load over the static wheel "
                                     "load at rest, stroke from full extension [m], load factors n = 1 + a/g, "
                                     "lift [N]; t = 0 at main-gear contact")
            if not args.no_plots:
                from ..plots.run import plot_touchdown
                fig = plot_touchdown(result, ac, scenario, loads, title, laws=laws)
                fig.savefig(tmp / "touchdown.png", dpi=100)
        timeseries.wait()
    if events:
        print(f"events ({len(events)}), added to the wheel inputs after all preprocessing of the profile"
              + (" (the replay's detrend and high-pass never touch them)" if args.profile else "") + ": "
              + "; ".join(ev.spec() for ev in events))
    _report(title, result, summary, stats, pem)
    _report_spectra(summary["load_spectra"])
    if touchdown:
        _report_touchdown(loads)
    print(f"wrote {args.out}/: timeseries.csv, inputs.csv, aircraft.json, welch.csv, summary.json, crossings.csv, "
          "rainflow.csv" + (", touchdown.csv" if touchdown else "")
          + ("" if args.no_plots else ", timeseries.png, welch.png, crossings.png, rainflow.png"
             + (", touchdown.png" if touchdown else "")))
    return 0


def _report_touchdown(loads) -> None:
    """The console lines of a touchdown: per gear loads and strokes, load factors, what is not modelled."""
    print(f"  touchdown (SPEC section 17, 14 CFR 25.473 vertical): sink {loads['sink_mps']:g} m/s, lift "
          f"{loads['lift_ratio']:g} x weight ({loads['impact_lift_N'] / 1e3:.0f} kN) held {loads['lift_hold_s']:g} s "
          f"then blended over {loads['lift_dump_s']:g} s into the landing roll's, pitch {loads['pitch_deg']:g} deg")
    print(f"  {'gear':<11} {'contact':>8} {'max load':>10} {'/static':>8} {'at':>7}   {'max stroke':>10} {'at':>7} "
          f"{'S':>6}  bottoming topping")
    for g in GEAR_NAMES:
        d = loads["gears"][g]
        contact = "-" if d["first_contact_s"] is None else f"{d['first_contact_s']:.3f} s"
        S = "-" if d["total_stroke_m"] is None else f"{d['total_stroke_m']:.3f}"
        bott = "-" if d["bottoming_events"] is None else str(d["bottoming_events"])
        print(f"  {d['gear']:<11} {contact:>8} {d['max_vertical_load_N'] / 1e3:>7.0f} kN {d['max_vertical_load_over_static']:>8.2f} "
              f"{d['max_vertical_load_time_s']:>5.3f} s   {d['max_stroke_from_full_extension_m']:>8.3f} m "
              f"{d['max_stroke_time_s']:>5.3f} s {S:>6}  {bott:>9} {d['topping_events']:>7}")
    lf = loads["load_factor"]
    print(f"  load factor n = 1 + a/g: CG max {lf['cg']['max']:.2f} at {lf['cg']['max_time_s']:.3f} s (min "
          f"{lf['cg']['min']:.2f}), pilot station max {lf['pilot']['max']:.2f} at {lf['pilot']['max_time_s']:.3f} s "
          f"(min {lf['pilot']['min']:.2f})")


def _spectra_summary(crossings, at_sigma, cycles) -> dict:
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


def _write_spectra(tmp, crossings, cycles, title) -> None:
    """crossings.csv and rainflow.csv (SPEC section 18)."""
    from ..outputs import SERIES_UNITS
    from .output import write_table

    units = ", ".join(f"{k} [{SERIES_UNITS[k]}]" for k in crossings.names)
    rice = ("; rice_pem_per_km_*: Rice's formula from the PEM reference, rice_welch_per_km_*: from the run's Welch "
            "PSD (both over the band, mean added)" if crossings.speed_mps is not None else "")
    write_csv(tmp / "crossings.csv", crossings.columns(),
              header_comment=f"taxisim run: {title}\nup-crossings per km of each level (x[i] < a <= x[i+1]) over "
                             f"{crossings.distance_km:.6g} km, band_per_km_*: the {crossings.band[0]:g}-"
                             f"{crossings.band[1]:g} Hz band-limited record, full_per_km_*: the full record"
                             f"{rice}\n{crossings.note}\nlevels: {units} (DLC in static wheel loads)")
    header, rows = cycles.rows()
    damage = ("" if cycles.sn_slope is None else
              "\nrelative Miner damage per km (sum n S^m / km, C = 1 in the response's unit, S-N slope m = "
              f"{cycles.sn_slope:g}): " + ", ".join(f"{k} {m.damage_per_km:.6g}" for k, m in cycles.matrices.items()))
    write_table(tmp / "rainflow.csv", header, rows,
                header_comment=f"taxisim run: {title}\nrainflow cycles (ASTM E1049-85, half cycles count 0.5) of the "
                               f"full record over {cycles.distance_km:.6g} km, per km, binned by range and mean "
                               "(bin edges in the response's unit; non-empty bins only)\ntotal cycles per km: "
                               + ", ".join(f"{k} {m.total_per_km:.6g}" for k, m in cycles.matrices.items())
                               + damage)


def _report_spectra(ls: dict) -> None:
    """Console lines: crossings at 1-3 sigma against Rice, and the rainflow totals."""
    at = ls["at_sigma_pem"]
    if at:
        print("  up-crossings per km, band-limited, at mean + 1/2/3 PEM sigma: counted / Rice (PEM)")
        for k, rows in at.items():
            print(f"    {k:<8} " + "   ".join(f"{r['counted_per_km']:8.4g} / {r['rice_pem_per_km']:<8.4g}"
                                             for r in rows))
    elif ls["note"]:
        print(f"  level crossings: {ls['note']}")
    rf = ls["rainflow"]
    names = [k for k in rf if isinstance(rf[k], dict)]
    print("  rainflow cycles per km (full record): " + ", ".join(f"{k} {rf[k]['cycles_per_km']:.4g}" for k in names))
    if rf["sn_slope"] is not None:
        print(f"  relative damage per km (sum n S^m, m = {rf['sn_slope']:g}, C = 1): "
              + ", ".join(f"{k} {rf[k]['damage_per_km']:.4g}" for k in names))


def _analysed(scenario, args, speed_range_kmh, ac) -> tuple:
    """(speeds, sentence): the speeds of the analysed window in time order, and what was analysed and why.

    A takeoff is analysed from rest to 2500 m, a landing from 220 km/h to 1 m/s (SPEC section 9;
    :data:`mbs.scenarios.LANDING_END_SPEED`: a time-domain landing cannot run to rest), or their first
    ``--duration`` seconds; a taxi at its speed; a speed file over its range.
    """
    from .. import scenarios

    if scenario.kind == "constant":
        v = scenario.v0 / KMH
        return f"{v:g} km/h", f"{v:g} km/h for {scenario.duration:g} s"
    if scenario.kind != "uniform":  # a speed history: any order, give its range
        v0, v1 = speed_range_kmh
        return f"{v0:.3g}-{v1:.3g} km/h", f"the speed history of {args.speed_file}, {v0:.3g}-{v1:.3g} km/h"
    v0, v1 = scenario.start_speed / KMH, scenario.end_speed / KMH
    speeds = f"{v0:.3g} -> {v1:.3g} km/h"
    landing = scenario.name in ("landing", "touchdown")
    whole = scenarios.landing(ac) if landing else scenarios.takeoff(ac)
    end = (f"to {scenarios.LANDING_END_SPEED:g} m/s, where a time-domain landing ends (it cannot run to rest)"
           if landing else f"to {ac.roll('takeoff')['length_m']:g} m")
    if args.duration is None:
        return speeds, (f"{speeds}: the whole {scenario.name} roll, {end} ({scenario.duration:.1f} s, "
                        f"{scenario.distance:.0f} m)")
    return speeds, (f"{speeds}: the first {scenario.duration:g} s of the {scenario.name} roll (--duration); the "
                    f"whole roll, {end}, takes {whole.duration:.1f} s ({whole.distance:.0f} m)")


def load_summary(out_dir) -> dict:
    """Read a run's summary.json (for tests and scripts)."""
    return json.loads((Path(out_dir) / "summary.json").read_text())
