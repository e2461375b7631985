"""``taxisim assess``: which runway section is too rough, for which aircraft, by which criterion (issue 14)."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from . import command_help
from .common import RunFailure, UsageError, load_aircraft_arg
from .options import (
    add_aircraft,
    add_engine,
    add_out,
    add_profile_reading,
    add_renamed,
    add_workers,
    read_profile_arg,
    reading_options,
)
from .output import safe_output, write_csv, write_json
from .profile import add_iri_method, grid_note


def register(sub):
    from profiles.indices import STRAIGHTEDGE_MODES

    from ..studies.assess import DEFAULT_HIGHPASS_M, DEFAULT_SEGMENT_M, DEFAULT_SPEEDS_KMH, DEFAULT_STRAIGHTEDGE_MODE
    from ..studies.criteria import CRITERIA, DEFAULT_CRITERIA

    p = sub.add_parser("assess", help=command_help("assess"),
                       description="IRI, ICAO/FAA straightedges and the Boeing bump analysis of a profile, and "
                                   "replays of the aircraft over it (constant speeds, takeoff, landing) with the "
                                   "pilot-station and CG accelerations against the 0.4 g criterion; writes "
                                   "sections.csv, stations.csv, assess.png, report.md and summary.json.")
    p.add_argument("profile", metavar="PROFILE", nargs="+",
                   help="profile file (1 track for every wheel, or 3: nose, right, left); or the files of a survey "
                        "(with --offsets: every elevation column one line)")
    add_profile_reading(p, survey=True)
    p.add_argument("--offsets", default=None, nargs="+", metavar="Y",
                   help="a survey: the lateral offset [m] of every line from the centreline, y to the right looking "
                        "toward increasing station, in file then column order (lines at the same offset are "
                        "pieces of one line), separated by spaces (--offsets -4.5 -1.5 1.5 4.5) or commas "
                        "(--offsets=-4.5,-1.5,1.5,4.5); required with several files")
    p.add_argument("--direction", default=None, nargs="+", metavar="DIR",
                   help="a survey: one per file, forward (default: the distance column is the runway station), "
                        "reverse (run toward the threshold: stations decreasing), forward:S0 or reverse:S0 (the "
                        "distance counts from the run's start at runway station S0 [m])")
    p.add_argument("--pair-tolerance", type=float, default=None, metavar="M",
                   help="a survey: largest misfit [m] between the main-gear track a + b and a pair of lines for "
                        "the aircraft to ride them (default 0.5)")
    add_renamed(p, "--segment-m", "--segment", "the section length in metres", type=float, default=DEFAULT_SEGMENT_M,
                metavar="M", help=f"section length [m] (default {DEFAULT_SEGMENT_M:g}; complete sections from the first "
                                  "station, the remainder as a shorter last section)")
    p.add_argument("--speeds", type=float, nargs="*", default=None, metavar="KMH",
                   help=f"constant replay speeds [km/h] (default {' '.join(f'{v:g}' for v in DEFAULT_SPEEDS_KMH)})")
    p.add_argument("--takeoff", action="store_true", help="also replay a takeoff roll (SPEC section 9)")
    p.add_argument("--landing", action="store_true", help="also replay a landing roll (SPEC section 9)")
    p.add_argument("--start-station", type=float, default=None, metavar="S",
                   help="station of the main gear at brake release [m] (--takeoff; default the first station)")
    p.add_argument("--touchdown-station", type=float, default=None, metavar="S",
                   help="station of the main gear at touchdown [m] (--landing; default the first station)")
    p.add_argument("--track", type=int, default=None,
                   help="profile track the indices are computed on (default 0; a survey assesses every line)")
    p.add_argument("--highpass", type=float, default=DEFAULT_HIGHPASS_M, metavar="WAVELENGTH",
                   help="replay high-pass cutoff wavelength [m] after detrending, as taxisim run "
                        f"(default {DEFAULT_HIGHPASS_M:g}; 0: none)")
    p.add_argument("--tyre-envelope", type=float, default=None, metavar="LC",
                   help="tyre enveloping: moving average of each track over LC [m] (default point contact)")
    p.add_argument("--bump-criteria", metavar="boeing|none|FILE", default="boeing",
                   help="acceptable bump curve (BBI = 1): boeing (default), the shipped curve reconstructed from "
                        "ProFAA 3.1.0 results (not Boeing's D6-81746 or the FAA's table, docs/INDICES.md section "
                        "3), linear in L; or a file of two columns L [m], H [m]; none: H/L only, no BBI")
    p.add_argument("--straightedge-mode", default=DEFAULT_STRAIGHTEDGE_MODE,
                   help=f"straightedge definition: {', '.join(STRAIGHTEDGE_MODES)} (default {DEFAULT_STRAIGHTEDGE_MODE})")
    p.add_argument("--straightedge", type=float, nargs=2, default=None, metavar=("LENGTH_M", "LIMIT_MM"),
                   help="an extra straightedge: length [m] (up to 120) and deviation limit [mm]")
    p.add_argument("--iri-limit", type=float, default=None, metavar="M_PER_KM",
                   help="IRI that makes a section fail [m/km] (default none: IRI is reported, not judged); joins "
                        "the criteria set")
    p.add_argument("--criteria", default=DEFAULT_CRITERIA, metavar="in-service|construction|LIST",
                   help="criteria the ranking and the verdict use: in-service (default: Boeing bump BBI <= 1, "
                        "band-limited PSA and CGA within 0.4 g in every run, an IRI limit if --iri-limit gives one), "
                        "construction (ICAO 3 mm under 3 m, FAA 1/4 in under 12 ft: tolerances for new surfaces, "
                        f"which almost every in-service runway fails), or a comma list of {','.join(CRITERIA)}; "
                        "the other indices are reported, not judged")
    p.add_argument("--repair", action="append", default=None, metavar="START:END[:grind|overlay:LEVEL]",
                   help="what a repair buys: assess again with the profile over START..END [m] replaced (every "
                        "track): grind (default), the straight line between the elevations at START and END "
                        "(grinding to a straightedge); overlay:LEVEL, a new surface LEVEL m above that line with "
                        "half-cosine tapers of 200 x LEVEL at each end; repeatable; report.md shows before / after, "
                        "repair.csv per section; the input file is not changed")
    add_iri_method(p)
    add_aircraft(p)
    add_engine(p, "fast")
    add_workers(p, 1)
    p.add_argument("--no-plots", action="store_true", help="skip assess.png")
    add_out(p, "taxisim-out/assess")
    p.set_defaults(func=run_assess)


def _read(args):
    """The profile as read (``--despike``: despiked on reading, before the plausibility checks)."""
    if not Path(args.profile).is_file():
        raise UsageError(f"{args.profile}: no such file")
    return read_profile_arg(args, args.profile)


def _check_survey(args) -> None:
    """A survey's options: --offsets with several files, no --track or --repair, --direction per file."""
    from profiles.survey import SurveyInputError, parse_offsets

    files = args.profile
    args.survey = args.offsets is not None or len(files) > 1
    if not args.survey:
        args.profile = files[0]
        for flag, v in (("--direction", args.direction), ("--pair-tolerance", args.pair_tolerance),
                        ("--workers", None if args.workers == 1 else args.workers)):
            if v is not None:
                raise UsageError(f"{flag} applies to a survey: give --offsets (one lateral offset per line)")
        args.track = 0 if args.track is None else args.track
        return
    for f in files:
        if not Path(f).is_file():
            raise UsageError(f"{f}: no such file")
    if args.offsets is None:
        raise UsageError(f"{len(files)} profile files are a survey: give --offsets, the lateral offset [m] of every "
                         "line (one per elevation column, in file then column order)")
    try:
        args.offsets = parse_offsets(",".join(args.offsets))
    except SurveyInputError as err:
        raise UsageError(f"--{err}") from None
    if args.track is not None:
        raise UsageError("--track: a survey assesses every line; drop --track")
    if args.repair:
        raise UsageError("--repair applies to one profile line, not to a survey (yet): assess the line alone")
    args.directions = (None if args.direction is None else
                       [d.strip() for d in ",".join(args.direction).split(",")])
    if args.directions is not None and len(args.directions) != len(files):
        raise UsageError(f"--direction: give one per file ({len(files)} files), got {len(args.directions)}: "
                         f"{' '.join(args.directions)}")
    if args.directions is not None:
        from profiles.profile_io import ProfileFormatError, parse_direction

        for d in args.directions:
            try:
                parse_direction(d)
            except ProfileFormatError as err:
                raise UsageError(f"--{err}") from None


def _check(args) -> None:
    """The options, checked before the profile is read: a survey's here, the others by the library's one
    check (:func:`mbs.studies.assess.check_options`, the command's wording), then the repairs."""
    from ..studies.assess import check_options

    _check_survey(args)
    check_options(speeds_kmh=args.speeds if args.speeds is not None else _default_speeds(), takeoff=args.takeoff,
                  landing=args.landing, start_station_m=args.start_station, touchdown_station_m=args.touchdown_station,
                  segment_m=args.segment_m, highpass_m=args.highpass, contact_length_m=args.tyre_envelope,
                  straightedge_mode=args.straightedge_mode, straightedge_user=_user_straightedge(args),
                  iri_limit_m_per_km=args.iri_limit)
    if args.repair:
        from ..studies.repair import RepairInputError, parse_repair

        try:
            args.repairs = [parse_repair(r) for r in args.repair]
        except RepairInputError as err:
            raise UsageError(str(err)) from None
    else:
        args.repairs = []


def _user_straightedge(args):
    """``--straightedge LENGTH_M LIMIT_MM`` as (length [m], limit [m]), or None."""
    return None if args.straightedge is None else (args.straightedge[0], 1e-3 * args.straightedge[1])


def write_sections_csv(path: Path, sections: dict, comment: str, columns=None) -> None:
    """sections.csv: one row per section, SECTION_COLUMNS order (or ``columns``); numbers to 10 digits, runs by
    name."""
    from ..studies.assess import SECTION_COLUMNS

    order = columns or SECTION_COLUMNS
    n = len(sections["start_m"])
    with open(path, "w", newline="") as fh:
        fh.write("".join(f"# {line}\n" for line in comment.splitlines()))
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(order)
        for i in range(n):
            row = []
            for c in order:
                v = sections[c][i]
                row.append(v if isinstance(v, str) else f"{float(v):.10g}")
            w.writerow(row)


SECTIONS_COMMENT = """\
taxisim assess: one row per runway section (complete sections from the first station; the remainder, if the \
profile is not a whole number of sections long, is the last row, shorter: see length_m)
units: start_m, end_m, length_m [m]; iri_m_per_km [m/km]; straightedge_max_mm = largest deviation under the ICAO 3 m straightedge [mm]; \
straightedge_faa_max_mm under the FAA 12 ft one; straightedge_user_max_mm under --straightedge [mm]; \
bbi_max = largest H / H_acceptable(L) [-] (nan with --bump-criteria none, or no bump length inside the curve's range); bump_h_over_l_max [-]; \
bump_height_mm, bump_length_m, bump_station_m of the governing bump
psa_peak_g, cga_peak_g: largest |band-limited acceleration| [g] over the runs; psa_aw: ISO 2631-1 weighted rms \
PSA [m/s^2], largest over the runs; exceed_04g: excursions beyond +/-0.4 g of PSA and CGA, largest over the runs; \
*_run: the run that gave it; governing_ratio = largest value / limit over the criteria chosen (--criteria; report.md lists them)"""


def run_assess(args) -> int:
    from profiles.indices import boeing_bump_criteria, read_bump_criteria

    from ..simulate import SimulationError
    from ..studies.assess import assess
    from ..studies.criteria import CriteriaContext, CriteriaInputError, resolve_criteria

    _check(args)
    if args.survey:
        return run_survey(args)
    prof = _read(args)
    facts = []
    if args.repairs:  # checked against the profile before anything is computed
        from ..studies.repair import RepairInputError, repair_profile

        try:
            repaired, facts = repair_profile(prof, args.repairs)
        except RepairInputError as err:
            raise UsageError(str(err)) from None
    criteria = (boeing_bump_criteria() if args.bump_criteria == "boeing" else None if args.bump_criteria == "none"
                else read_bump_criteria(args.bump_criteria))
    user = _user_straightedge(args)
    try:  # the criteria checked against the options before anything is computed
        chosen = resolve_criteria(args.criteria, CriteriaContext(args.straightedge_mode, criteria, user, args.iri_limit))
    except CriteriaInputError as err:
        raise UsageError(f"--{err}") from None
    options = dict(segment_m=args.segment_m, speeds_kmh=args.speeds if args.speeds is not None else
                   _default_speeds(), takeoff=args.takeoff, landing=args.landing,
                   start_station_m=args.start_station, touchdown_station_m=args.touchdown_station,
                   aircraft=load_aircraft_arg(args.aircraft), engine=args.engine, bump_criteria=criteria,
                   highpass_m=args.highpass or None, contact_length_m=args.tyre_envelope, track=args.track,
                   straightedge_mode=args.straightedge_mode, straightedge_user=user,
                   iri_limit_m_per_km=args.iri_limit, iri_method=args.iri_method, criteria=args.criteria)
    try:
        res = assess(prof, progress=lambda msg: print(f"  {msg}", flush=True), **options)
        after = comp = None
        if facts:
            from ..studies.repair import compare

            print("repaired: " + "; ".join(f["description"] for f in facts), flush=True)
            after = assess(repaired, progress=lambda msg: print(f"  repaired, {msg}", flush=True), **options)
            comp = compare(res, after, facts)
    except SimulationError as err:
        raise RunFailure(str(err)) from None
    summary = res.summary()
    summary["command"] = {"despike": args.despike, "tyre_envelope_m": args.tyre_envelope,
                          "highpass_m": args.highpass or None, "bump_criteria": args.bump_criteria,
                          "iri_method": args.iri_method, "criteria": args.criteria}
    bump_note = (f"BBI against the {criteria.source}" if criteria is not None
                 else "no BBI (--bump-criteria none): bump H/L only")
    info = res.profile_info
    title = (f"{Path(args.profile).name}: {info['complete_sections']} sections of {args.segment_m:g} m"
             + (f" + remainder {info['remainder_m']:g} m" if info["remainder_m"] > 0 else ""))
    with safe_output(args.out, "assess", args.force) as tmp:
        write_sections_csv(tmp / "sections.csv", res.sections, SECTIONS_COMMENT + "\n" + bump_note)
        write_csv(tmp / "stations.csv", res.stations,
                  header_comment="taxisim assess: every index and response against station\n"
                                 "elevation_m as read, elevation_replay_m detrended/high-passed [m]; iri_m_per_km of "
                                 "the station's section; straightedge_*_mm largest deviation located at the "
                                 "station; bump_bbi, bump_h_over_l largest located at the station; psa_g_RUN, "
                                 "cga_g_RUN band-limited acceleration [g] of each run (sample of largest "
                                 "magnitude within half a spacing); *_max_g, *_min_g envelope over the runs\n"
                                 + bump_note)
        report = res.report_markdown()
        if comp is not None:
            from ..studies.repair import report_markdown as repair_markdown

            write_csv(tmp / "repair.csv", comp["columns"],
                      header_comment="taxisim assess --repair: one row per section, before (the profile as read) "
                                     "and after (repaired), every index and run recomputed on the repaired profile\n"
                                     "repaired_m: length of the section a repair covers [m]; *_before, *_after: "
                                     "sections.csv's columns (units there); KEY_ratio_*: value / limit of each chosen "
                                     "criterion; governing_ratio_*, rank_*, criteria_failed_*: the verdict\n"
                                     + "; ".join(f["description"] for f in facts))
            summary["repair"] = {"repairs": facts, "affected_sections": comp["affected"],
                                 "worst_stations": comp["worst_stations"], "runs": comp["runs"],
                                 "sections_after": {k: (list(map(float, v)) if not isinstance(v, list) else v)
                                                    for k, v in after.sections.items()},
                                 "worst_sections_after": after.worst()}
            report = report.rstrip("\n") + "\n\n" + repair_markdown(res, after, comp)
        write_json(tmp / "summary.json", summary)
        (tmp / "report.md").write_text(report)
        if not args.no_plots:
            from ..plots.assess import plot_assessment
            plot_assessment(res, title).savefig(tmp / "assess.png", dpi=100)
    print(f"{title}; {len(res.runs)} runs ({args.engine}) in {res.timing['total_s']:.1f} s")
    print(f"  {res.indices['iri']['definition']}")
    print(f"  {bump_note}")
    print(f"  {grid_note(prof)}")
    print(f"  criteria: {chosen['set'] if chosen['set'] != 'list' else 'list'} ("
          + ", ".join(f"{c} <= {v['limit']:g} {v['unit']}" for c, v in chosen["limits"].items()) + ")"
          + (": tolerances for new surfaces, which almost every in-service runway fails" if chosen["note"] else ""))
    for r in res.worst(5):
        fails = ", ".join(f"{f['criterion']}" + (f" ({f['run']})" if f["run"] else "") for f in r["fails"])
        print(f"  #{r['rank']} {res.section_label(r['section'])}: governing {r['governing']['criterion']} "
              f"x{r['governing_ratio']:.2f}" + (f"; fails {fails}" if fails else "; passes every criterion"))
    if comp is not None:
        for i in comp["affected"]:
            rb = next(r for r in res.ranking if r["section"] == i)
            ra = next(r for r in after.ranking if r["section"] == i)
            print(f"  repaired {res.section_label(i)}: governing x{rb['governing_ratio']:.2f} -> "
                  f"x{ra['governing_ratio']:.2f}, rank #{rb['rank']} -> #{ra['rank']}, "
                  f"{len(rb['fails'])} -> {len(ra['fails'])} criteria failed")
    written = ("sections.csv, stations.csv, report.md, summary.json" + (", repair.csv" if comp is not None else "")
               + ("" if args.no_plots else ", assess.png"))
    print(f"wrote {args.out}/: {written}")
    return 0


def _default_speeds():
    from ..studies.assess import DEFAULT_SPEEDS_KMH
    return DEFAULT_SPEEDS_KMH


def load_sections(out_dir) -> dict:
    """Read sections.csv back as columns (numbers as float arrays, run names as lists), for tests and scripts."""
    with open(Path(out_dir) / "sections.csv") as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    head, body = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(head):
        col = [r[j] for r in body]
        try:
            out[name] = np.array(col, dtype=float)
        except ValueError:
            out[name] = col
    return out


LINES_COMMENT = """\
taxisim assess (survey): the section x line map, one row per section and line (sections in station order, lines \
left to right)
offset_m: the line's lateral offset, y to the right of the centreline looking toward increasing station [m]; \
index columns as sections.csv (units there) for this line alone; ratio: the line's largest value / limit over the \
chosen index criteria (criterion: which); governs = 1 for the section's governing line"""


def run_survey(args) -> int:
    """``taxisim assess`` of a survey: several lines (files and/or columns) at --offsets."""
    from profiles.indices import boeing_bump_criteria, read_bump_criteria
    from profiles.survey import read_survey

    from ..simulate import SimulationError
    from ..studies.criteria import CriteriaContext, CriteriaInputError, resolve_criteria
    from ..studies.survey import PAIR_TOLERANCE_M, PAIRING_RULE, SURVEY_SECTION_COLUMNS, assess_survey

    criteria = (boeing_bump_criteria() if args.bump_criteria == "boeing" else None if args.bump_criteria == "none"
                else read_bump_criteria(args.bump_criteria))
    user = _user_straightedge(args)
    try:
        chosen = resolve_criteria(args.criteria, CriteriaContext(args.straightedge_mode, criteria, user, args.iri_limit))
    except CriteriaInputError as err:
        raise UsageError(f"--{err}") from None
    opts = reading_options(args)
    survey = read_survey(args.profile, args.offsets, args.directions, distance_unit=opts["distance_unit"],
                         elevation_unit=opts["elevation_unit"], fill=opts["fill"], delimiter=opts["delimiter"],
                         columns=opts["columns"], despike=opts["despike"])
    tol = PAIR_TOLERANCE_M if args.pair_tolerance is None else args.pair_tolerance
    if args.despike:
        from .options import spike_note

        for path, prov in survey.files:
            print(spike_note(path, prov), flush=True)
    print(f"survey: {survey.n_lines} lines on one station axis, {survey.x[0]:g}-{survey.x[-1]:g} m at {survey.dx:g} m "
          "(the stations every line covers; offsets y to the right of the centreline looking toward increasing "
          "station)", flush=True)
    for i in range(survey.n_lines):
        pieces = "; ".join(f"{Path(p['file']).name} {p['column']} {p['direction']}"
                           + (f":{p['origin_m']:g}" if p["origin_m"] is not None else "")
                           + f" ({p['from_m']:g}-{p['to_m']:g} m)" for p in survey.sources[i])
        print(f"  {survey.label(i)}: {pieces}", flush=True)
    for note in survey.notes:
        print(f"  {note}", flush=True)
    try:
        res = assess_survey(survey, segment_m=args.segment_m, speeds_kmh=args.speeds if args.speeds is not None else
                            _default_speeds(), takeoff=args.takeoff, landing=args.landing,
                            start_station_m=args.start_station, touchdown_station_m=args.touchdown_station,
                            aircraft=load_aircraft_arg(args.aircraft), engine=args.engine, bump_criteria=criteria,
                            highpass_m=args.highpass or None, contact_length_m=args.tyre_envelope,
                            straightedge_mode=args.straightedge_mode, straightedge_user=user,
                            iri_limit_m_per_km=args.iri_limit, iri_method=args.iri_method, criteria=args.criteria,
                            pair_tolerance_m=tol, workers=args.workers,
                            progress=lambda msg: print(f"  {msg}", flush=True))
    except SimulationError as err:
        raise RunFailure(str(err)) from None
    summary = res.summary()
    summary["command"] = {"files": [str(f) for f in args.profile], "offsets_m": args.offsets,
                          "directions": args.directions, "despike": args.despike, "tyre_envelope_m": args.tyre_envelope,
                          "highpass_m": args.highpass or None, "bump_criteria": args.bump_criteria,
                          "iri_method": args.iri_method, "criteria": args.criteria, "pair_tolerance_m": tol}
    bump_note = (f"BBI against the {criteria.source}" if criteria is not None
                 else "no BBI (--bump-criteria none): bump H/L only")
    info = res.profile_info
    title = (f"survey of {survey.n_lines} lines: {info['complete_sections']} sections of {args.segment_m:g} m"
             + (f" + remainder {info['remainder_m']:g} m" if info["remainder_m"] > 0 else ""))
    with safe_output(args.out, "assess", args.force) as tmp:
        write_sections_csv(tmp / "sections.csv", res.sections,
                           SECTIONS_COMMENT + "\nsurvey: each index the largest over the lines, *_line the line that "
                           "gave it; accelerations the worst over the passes and runs (*_run = PASS:RUN); "
                           "worst_index_line: the governing line (" + info["governing_line_rule"] + "), "
                           "worst_index_ratio its ratio; governing_line: the line (or pass) of the governing "
                           "criterion\n" + bump_note, columns=SURVEY_SECTION_COLUMNS)
        cols = res.map_columns()
        write_sections_csv(tmp / "lines.csv", cols, LINES_COMMENT + "\n" + bump_note, columns=tuple(cols))
        write_csv(tmp / "stations.csv", res.stations,
                  header_comment="taxisim assess (survey): per line LINE its elevation as read [m] "
                                 "(elevation_m_LINE), the BBI of the bump located at the station (bump_bbi_LINE) and "
                                 "the ICAO 3 m deviation there [mm]; psa/cga_max_g, _min_g: envelope of the "
                                 "band-limited accelerations [g] over every pass and run\n" + bump_note)
        write_json(tmp / "summary.json", summary)
        (tmp / "report.md").write_text(res.report_markdown())
        if not args.no_plots:
            from ..plots.survey import plot_survey

            plot_survey(res, title).savefig(tmp / "assess.png", dpi=100)
    print(f"{title}; {len(res.passes)} passes x {len(res.runs) // max(1, len(res.passes))} runs ({args.engine}) in "
          f"{res.timing['total_s']:.1f} s")
    print(f"  pairing: {PAIRING_RULE} (tolerance {tol:g} m)")
    for p in res.passes:
        mis = p["misfit_m"]
        print(f"  {p['name']} ({p['rule']}): centreline at y = {p['centre_m']:+.3g} m, left main on {p['left']} "
              f"({p['offsets_m']['left']:+g} m), right main on {p['right']} ({p['offsets_m']['right']:+g} m), nose on "
              f"{p['nose']} ({p['offsets_m']['nose']:+g} m); misfits {mis['left']:+.2f}/{mis['right']:+.2f}/"
              f"{mis['nose']:+.2f} m")
    print(f"  {res.indices['iri']['definition']}")
    print(f"  {bump_note}")
    print(f"  criteria: {chosen['set'] if chosen['set'] != 'list' else 'list'} ("
          + ", ".join(f"{c} <= {v['limit']:g} {v['unit']}" for c, v in chosen["limits"].items()) + ")")
    print(f"  governing line per section: {info['governing_line_rule']}")
    for r in res.worst(5):
        fails = ", ".join(f"{f['criterion']}" + (f" ({f['run']})" if f["run"] else "") for f in r["fails"])
        print(f"  #{r['rank']} {res.section_label(r['section'])}: governing {r['governing']['criterion']} "
              f"x{r['governing_ratio']:.2f} on {r['governing_line']}; worst line {r['worst_index_line']}"
              + (f"; fails {fails}" if fails else "; passes every criterion"))
    print(f"wrote {args.out}/: sections.csv, lines.csv, stations.csv, report.md, summary.json"
          + ("" if args.no_plots else ", assess.png"))
    return 0
