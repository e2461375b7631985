"""``taxisim run``: a time-domain run of the nonlinear aircraft on a synthesised or measured profile."""
from __future__ import annotations

import json
from pathlib import Path

from profiles.preprocess import DEFAULT_HIGHPASS_M
from psd_reference.aircraft import GEAR_NAMES
from psd_reference.linear_model import MAIN_RESPONSES, RESPONSE_UNITS
from psd_reference.pem import REFERENCE_SPEED_KMH

from ..studies.run import DEFAULT_DURATION_S, DEFAULT_SEED, FLAT, MAX_CONTACT_LENGTH_M, THRESHOLD_NAMES, parse_threshold  # noqa: F401 (the run's constants and parsers, re-exported for the command's users)
from . import command_help
from .common import RunFailure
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
)
from .output import BackgroundCSV, on_abort, safe_output, write_csv, write_json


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
                        f"(default {DEFAULT_HIGHPASS_M:g}; 0: none)")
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
    """``taxisim run``: the options as a request, the run orchestrated by :mod:`mbs.studies.run`, its files
    written through :mod:`mbs.cli.output` and its console lines printed."""
    from .. import simulate
    from ..studies.run import RunRequest, execute_run, prepare_run

    prepared = prepare_run(RunRequest.from_options(args), say=lambda text: print(text, flush=True))
    from ..plots.render import PngRenderer
    pngs = None if args.no_plots else PngRenderer()  # a child imports matplotlib while this one solves
    try:
        run = execute_run(prepared, progress=_progress_bar(prepared.label))
    except simulate.SimulationError as err:
        raise RunFailure(str(err)) from None
    req, result, summary, stats, title = prepared.request, run.result, run.summary, run.stats, run.title
    touchdown, events = prepared.touchdown, prepared.events
    with safe_output(args.out, "run", args.force) as tmp:
        if pngs is not None:  # drawn by the child while this process writes the tables
            from ..plots.run import png_jobs
            on_abort(pngs.kill)  # a failure stops the child before the staging folder goes
            pngs.submit(png_jobs(tmp, result, stats, run.pem, run.crossings, run.cycles, title, run.nonstationary,
                                 events=run.event_elevation(),
                                 touchdown=(prepared.aircraft, prepared.scenario, run.loads, prepared.laws)
                                 if touchdown else None))
        # the long table is formatted in a thread (compiled, GIL released) while the plots are drawn
        timeseries = BackgroundCSV(tmp / "timeseries.csv", run.timeseries_table(),
                                   header_comment=run.timeseries_comment()[1])
        inputs, comment = run.inputs_table()
        write_csv(tmp / "inputs.csv", inputs, header_comment=comment)
        write_json(tmp / "aircraft.json", run.aircraft_record)
        welch, comment = run.welch_table()
        write_csv(tmp / "welch.csv", welch, header_comment=comment)
        write_json(tmp / "summary.json", summary)
        _write_spectra(tmp, run.crossings, run.cycles, title)
        if touchdown:
            series, comment = run.touchdown_table()
            write_csv(tmp / "touchdown.csv", series, header_comment=comment)
        timeseries.wait()
        if pngs is not None:
            pngs.wait()
    if events:
        print(f"events ({len(events)}), added to the wheel inputs after all preprocessing of the profile"
              + (" (the replay's detrend and high-pass never touch them)" if req.profile else "") + ": "
              + "; ".join(ev.spec() for ev in events))
    _report(title, result, summary, stats, run.pem)
    _report_spectra(summary["load_spectra"])
    if touchdown:
        _report_touchdown(run.loads)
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


def load_summary(out_dir) -> dict:
    """Read a run's summary.json (for tests and scripts)."""
    return json.loads((Path(out_dir) / "summary.json").read_text())
