"""Assessment of a runway survey (issue 20 part 4): indices per section x line, the aircraft on pairs of lines.

:func:`assess_survey` takes a :class:`profiles.survey.Survey` (several lines on one station axis) and:

1. computes every index of :func:`mbs.studies.assess.profile_indices` on every line, per section: the
   section x line map (IRI, straightedges, Boeing bump);
2. names the governing line of each section: the line with the largest ratio value / limit over the chosen
   index criteria (BBI, IRI, straightedges; by BBI when none is chosen);
3. replays the aircraft on pairs of lines (:func:`pair_lines`): each pass puts the main gears on two lines
   whose separation matches the aircraft's main-gear track a + b (``[geometry]``) within
   ``tolerance_m``, the nose on the line nearest the aircraft's centreline; without such a pair, one pass on
   the runway centreline with each gear on the line nearest its track (misfits stated);
4. reduces per section: each index its largest value over the lines (and the line), each response its worst
   over passes and runs (and the pass and run), and ranks the sections by the chosen criteria as
   :func:`mbs.studies.assess.assess` does.

References
----------
SPEC.md sections 1 (y to the right, mains at -a and +b), 9, 11, 13, 16; README ``taxisim assess`` (a survey).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from profiles import errors as checks
from profiles import indices
from profiles.profile_io import Profile
from profiles.survey import Survey
from psd_reference.laws import NONLINEAR
from psd_reference.pem import DEFAULT_BAND_HZ

from . import assess as A
from .criteria import DEFAULT_CRITERIA, CriteriaContext, resolve_criteria

#: largest misfit [m] between a main-gear track and the line it rides for a pair to be a pass (taxisim's
#: choice: about a quarter of a metre either way of the pairs' mean is well inside a taxiing aircraft's
#: lateral wander, and narrower than the spacing of a dense survey's lines)
PAIR_TOLERANCE_M = 0.5
#: the index columns of the section x line map, with the columns of the per-line values at stations
LINE_INDEX_COLUMNS = ("iri_m_per_km", "straightedge_max_mm", "straightedge_faa_max_mm", "straightedge_user_max_mm",
                      "bbi_max", "bump_h_over_l_max", "bump_height_mm", "bump_length_m", "bump_station_m")
#: columns of sections.csv for a survey: assess's, then the line of each index and the governing line
SURVEY_SECTION_COLUMNS = A.SECTION_COLUMNS + ("iri_m_per_km_line", "straightedge_max_mm_line",
                                              "straightedge_faa_max_mm_line", "straightedge_user_max_mm_line",
                                              "bbi_max_line", "worst_index_line", "worst_index_ratio",
                                              "governing_line")
PAIRING_RULE = ("each pass puts the main gears on two lines whose separation matches the main-gear track a + b "
                "within the pairing tolerance (left main at y = yc - a, right main at yc + b, yc the aircraft's "
                "centreline midway between the pair's fit), the nose on the line nearest yc; every such pair is a "
                "pass; without one, a single pass on the runway centreline (yc = 0) with each gear on the line "
                "nearest its track, misfits stated")


@dataclass(frozen=True)
class SurveyPass:
    """One lateral position of the aircraft on the survey: which line each gear rides.

    name : ``P1``...; centre_m : the aircraft's centreline y [m]; nose, right, left : line indices;
    misfit_m : {"nose", "right", "left"} distance of each gear's track from its line [m]; rule : ``pair``
    (the mains' separation matches a + b) or ``nearest`` (no pair did: the centreline, nearest lines).
    """

    name: str
    centre_m: float
    nose: int
    right: int
    left: int
    misfit_m: dict
    rule: str

    def label(self, names) -> str:
        return (f"{self.name}: mains {names[self.left]}/{names[self.right]}, nose {names[self.nose]}")

    def as_dict(self, survey: Survey) -> dict:
        return {"name": self.name, "centre_m": self.centre_m, "rule": self.rule,
                "nose": survey.names[self.nose], "right": survey.names[self.right], "left": survey.names[self.left],
                "offsets_m": {"nose": float(survey.offsets_m[self.nose]), "right": float(survey.offsets_m[self.right]),
                              "left": float(survey.offsets_m[self.left])},
                "misfit_m": {k: float(v) for k, v in self.misfit_m.items()}}


def pair_lines(offsets_m, a_m: float, b_m: float, tolerance_m: float = PAIR_TOLERANCE_M) -> tuple:
    """The passes of the aircraft over survey lines at ``offsets_m`` (:data:`PAIRING_RULE`).

    Parameters
    ----------
    offsets_m : sequence of float
        Line offsets, y to the right [m].
    a_m, b_m : float
        Left and right main-gear lateral offsets of the aircraft [m] (its ``[geometry]`` a, b).
    tolerance_m : float
        Largest misfit of the separation of a pair from a + b [m].

    Returns
    -------
    tuple of SurveyPass
        Ordered by |centre| (the pass nearest the runway centreline first).
    """
    y = np.asarray(offsets_m, dtype=float)
    track = a_m + b_m
    passes = []
    for i in range(y.size):
        for j in range(y.size):
            sep = y[j] - y[i]
            if sep <= 0 or abs(sep - track) > tolerance_m:
                continue
            yc = 0.5 * ((y[i] + a_m) + (y[j] - b_m))  # the centre that fits both mains best
            nose = int(np.argmin(np.abs(y - yc)))
            passes.append((abs(yc), yc, nose, j, i, {"nose": float(y[nose] - yc), "right": float(y[j] - (yc + b_m)),
                                                     "left": float(y[i] - (yc - a_m))}, "pair"))
    if not passes:
        yc = 0.0
        left = int(np.argmin(np.abs(y - (yc - a_m))))
        right = int(np.argmin(np.abs(y - (yc + b_m))))
        nose = int(np.argmin(np.abs(y - yc)))
        passes.append((0.0, yc, nose, right, left, {"nose": float(y[nose] - yc), "right": float(y[right] - b_m),
                                                    "left": float(y[left] + a_m)}, "nearest"))
    passes.sort(key=lambda p: (p[0], p[1]))
    return tuple(SurveyPass(f"P{k}", float(p[1]), p[2], p[3], p[4], p[5], p[6]) for k, p in enumerate(passes, 1))


@dataclass(frozen=True)
class SurveyResult(A.AssessResult):
    """An assessment of a survey: :class:`mbs.studies.assess.AssessResult` (sections reduced over the lines
    and the passes, ranking, runs) and the section x line map.

    Attributes (beyond AssessResult's)
    ----------
    survey : dict
        :meth:`profiles.survey.Survey.as_dict` (lines, offsets, pieces, notes).
    line_map : dict name -> ndarray (nsections, nlines)
        Every index of every line per section (:data:`LINE_INDEX_COLUMNS`) and ``ratio`` (the line's
        largest value / limit over the chosen index criteria), ``criterion`` (which).
    passes : tuple of dict
        :meth:`SurveyPass.as_dict` of every pass.
    pass_peaks : dict name -> ndarray (nsections, npasses)
        ``psa_peak_g``, ``cga_peak_g``: the worst over each pass's runs.
    """

    survey: dict = dataclasses.field(default_factory=dict)
    line_map: dict = dataclasses.field(default_factory=dict)
    passes: tuple = ()
    pass_peaks: dict = dataclasses.field(default_factory=dict)

    def summary(self, n_ranked: int = A.DEFAULT_RANKED) -> dict:
        out = super().summary(n_ranked)
        out["survey"] = self.survey
        out["passes"] = list(self.passes)
        out["pairing_rule"] = PAIRING_RULE
        return out

    def map_columns(self) -> dict:
        """lines.csv: one row per section x line (section first, lines left to right)."""
        names = [ln["name"] for ln in self.survey["lines"]]
        offs = [ln["offset_m"] for ln in self.survey["lines"]]
        nsec, nl = self.n_sections, len(names)
        gov = np.asarray(self.sections["worst_index_line"], dtype=object)
        cols = {"section": np.repeat(np.arange(nsec), nl), "start_m": np.repeat(self.sections["start_m"], nl),
                "end_m": np.repeat(self.sections["end_m"], nl), "line": np.tile(np.array(names, dtype=object), nsec),
                "offset_m": np.tile(np.asarray(offs, dtype=float), nsec)}
        for c in LINE_INDEX_COLUMNS:
            cols[c] = self.line_map[c].ravel()
        cols["ratio"] = self.line_map["ratio"].ravel()
        cols["criterion"] = np.asarray(self.line_map["criterion"], dtype=object).ravel()
        cols["governs"] = (np.repeat(gov, nl) == cols["line"]).astype(int)
        return cols

    def report_markdown(self, n_ranked: int = A.DEFAULT_RANKED) -> str:
        return _survey_report(self, n_ranked)


def _index_criteria(criteria: dict) -> dict:
    """label -> spec of the chosen criteria that are indices of a line (no run column)."""
    return {lab: spec for lab, spec in criteria["limits"].items() if not spec.get("run_column")}


def assess_survey(survey: Survey, *, segment_m: float = A.DEFAULT_SEGMENT_M, speeds_kmh=A.DEFAULT_SPEEDS_KMH,
                  takeoff: bool = False, landing: bool = False, start_station_m: float | None = None,
                  touchdown_station_m: float | None = None, aircraft=None, engine: str = "fast",
                  bump_criteria="boeing", highpass_m: float | None = A.DEFAULT_HIGHPASS_M,
                  contact_length_m: float | None = None, straightedge_mode: str = A.DEFAULT_STRAIGHTEDGE_MODE,
                  straightedge_user=None, iri_limit_m_per_km: float | None = None, band=DEFAULT_BAND_HZ,
                  progress=None, iri_method: str = indices.DEFAULT_IRI_METHOD, criteria=DEFAULT_CRITERIA,
                  pair_tolerance_m: float = PAIR_TOLERANCE_M, workers: int = 1) -> SurveyResult:
    """Indices per section x line and aircraft replays on pairs of lines, reduced per section.

    Parameters are those of :func:`mbs.studies.assess.assess` (no ``track``: every line is assessed), and

    survey : profiles.survey.Survey
        The lines on one station axis.
    pair_tolerance_m : float
        Pairing tolerance of :func:`pair_lines` [m].
    workers : int
        Worker processes (:func:`mbs.studies.runner.run_tasks`): the lines' indices and the passes' replays
        are independent tasks; the result does not depend on the number of workers.

    Returns
    -------
    SurveyResult

    Raises
    ------
    profiles.errors.InputError
        Bad input, checked before anything is computed (as :func:`mbs.studies.assess.assess`).
    mbs.simulate.SimulationError
        A replay that failed.
    """
    from psd_reference.aircraft import study_aircraft

    say = progress or (lambda msg: None)
    aircraft = study_aircraft(aircraft)
    t_all = time.perf_counter()
    A.check_options(speeds_kmh=speeds_kmh, takeoff=takeoff, landing=landing, start_station_m=start_station_m,
                    touchdown_station_m=touchdown_station_m, segment_m=segment_m, highpass_m=highpass_m,
                    contact_length_m=contact_length_m, straightedge_mode=straightedge_mode,
                    straightedge_user=straightedge_user, iri_limit_m_per_km=iri_limit_m_per_km, engine=engine)
    checks.positive(pair_tolerance_m, "--pair-tolerance", "m", error=A.AssessInputError)
    bump_criteria = indices.resolve_bump_criteria(bump_criteria)
    chosen = resolve_criteria(criteria, CriteriaContext(straightedge_mode, bump_criteria, straightedge_user,
                                                        iri_limit_m_per_km))
    x = np.asarray(survey.x, dtype=float)
    x0, x1, dx, nst = float(x[0]), float(x[-1]), survey.dx, x.size
    runs = A.plan_runs(speeds_kmh, takeoff, landing, start_station_m, touchdown_station_m, x0)
    seg, n_complete = A.check_inputs(survey.line_profile(0), segment_m, runs, 0, straightedge_user)
    acs = {case: aircraft.at_mass_case(case) for case in sorted({r.mass_case for r in runs})}
    ac_taxi = aircraft.at_mass_case("taxi")
    passes = pair_lines(survey.offsets_m, ac_taxi.a, ac_taxi.b, pair_tolerance_m)
    edges = A.section_edges(x0, x1, seg, dx)
    nsec, nl = edges.size - 1, survey.n_lines
    remainder = float(edges[-1] - edges[-2]) if nsec > n_complete else 0.0
    timing = {}

    # 1. the indices of every line and 2. the replays of every pass: one task each, over the task runner
    common = {"x": x, "edges": edges, "straightedge_mode": straightedge_mode, "bump_criteria": bump_criteria,
              "straightedge_user": straightedge_user, "iri_method": iri_method, "aircraft": aircraft,
              "engine": engine, "runs": runs, "highpass_m": highpass_m, "contact_length_m": contact_length_m,
              "band": band}
    tasks = [{**common, "kind": "line", "index": i, "z": survey.lines[i]} for i in range(nl)]
    tasks += [{**common, "kind": "pass", "pass": p, "tracks": survey.lines[[p.nose, p.right, p.left]],
               "y": survey.offsets_m[[p.nose, p.right, p.left]], "label": p.label(survey.names),
               "pass_dict": p.as_dict(survey)} for p in passes]

    def done(task, out):
        if task["kind"] == "line":
            say(f"indices of {survey.label(task['index'])} ({out['seconds']:.1f} s)")
        else:
            for name, _, summary, sec_s in out["runs"]:
                say(f"{task['label']}, {name}: {summary['duration_s']:.1f} s simulated ({engine}); PSA peak "
                    f"{summary['psa_peak_g']:.3f} g ({sec_s:.1f} s)")

    from .runner import run_tasks

    t0 = time.perf_counter()
    results = run_tasks(_survey_task, tasks, workers=max(1, min(int(workers), len(tasks))), on_result=done)
    timing["tasks_s"] = time.perf_counter() - t0
    timing["indices_s"] = sum(r["seconds"] for r in results[:nl])
    timing["replays_s"] = sum(r["seconds"] for r in results[nl:])
    per_line = [r["sections"] for r in results[:nl]]
    st_line = [r["stations"] for r in results[:nl]]
    summ_line = [r["summaries"] for r in results[:nl]]
    say(f"indices of {nl} lines: {n_complete} sections of {seg:g} m"
        + (f" + the remainder ({remainder:g} m)" if remainder else "") + f" ({timing['indices_s']:.1f} s of work); "
        f"{len(passes)} passes x {len(runs)} runs ({timing['replays_s']:.1f} s); {timing['tasks_s']:.1f} s on "
        f"{max(1, min(int(workers), len(tasks)))} worker(s)")

    line_map = {c: np.column_stack([per_line[i][c] for i in range(nl)]) for c in LINE_INDEX_COLUMNS}
    idx_crit = _index_criteria(chosen)
    ratio = np.full((nsec, nl), -np.inf)
    which = np.full((nsec, nl), "", dtype=object)
    score_rule = "the largest value / limit over the chosen index criteria"
    for lab, spec in idx_crit.items():
        r = line_map[spec["column"]] / spec["limit"]
        better = np.isfinite(r) & (r > ratio)
        ratio = np.where(better, r, ratio)
        which = np.where(better, lab, which)
    ratio = np.where(np.isfinite(ratio), ratio, np.nan)
    if not idx_crit:  # only responses chosen: the governing line by the bump index (or H/L)
        col = "bbi_max" if bump_criteria is not None else "bump_h_over_l_max"
        score_rule = f"no index criterion chosen: the line of the largest {col}"
        score = line_map[col]
    else:
        score = ratio
    line_map["ratio"], line_map["criterion"] = ratio, which

    def best_line(values):
        ok = np.isfinite(values)
        j = np.argmax(np.where(ok, values, -np.inf), axis=1)
        return j, ok.any(axis=1)

    sections = {"start_m": edges[:-1].copy(), "end_m": edges[1:].copy(), "length_m": np.diff(edges)}
    for c in ("iri_m_per_km", "straightedge_max_mm", "straightedge_faa_max_mm", "straightedge_user_max_mm",
              "bbi_max", "bump_h_over_l_max"):
        j, ok = best_line(line_map[c])
        sections[c] = np.where(ok, line_map[c][np.arange(nsec), j], np.nan)
        sections[f"{c}_line"] = [survey.names[jj] if o else "" for jj, o in zip(j, ok)]
    j_bump, ok_bump = best_line(line_map["bbi_max" if bump_criteria is not None else "bump_h_over_l_max"])
    for c in ("bump_height_mm", "bump_length_m", "bump_station_m"):
        sections[c] = np.where(ok_bump, line_map[c][np.arange(nsec), j_bump], np.nan)
    j_gov, ok_gov = best_line(score)
    sections["worst_index_line"] = [survey.names[jj] if o else "" for jj, o in zip(j_gov, ok_gov)]
    sections["worst_index_ratio"] = np.where(ok_gov, ratio[np.arange(nsec), j_gov], np.nan)

    per_run, run_summaries, pass_of = {}, [], {}
    for p, r in zip(passes, results[nl:]):
        for name, sec_run, summary, _ in r["runs"]:
            key = f"{p.name}:{name}"
            per_run[key] = sec_run
            pass_of[key] = p
            run_summaries.append({**summary, "name": key, "run": name, "pass": p.name, "lines": p.as_dict(survey)})
    names = list(per_run)
    for key, run_key in (("psa_peak_g", "psa_peak_run"), ("cga_peak_g", "cga_peak_run"), ("psa_aw", "psa_aw_run"),
                         ("exceed_04g", "exceed_04g_run")):
        sections[key], sections[run_key] = A._worst_over_runs(per_run, names, key)
    sections["exceed_04g_run"] = [r if v > 0 else "" for r, v in zip(sections["exceed_04g_run"], sections["exceed_04g"])]
    pass_peaks = {}
    for key in ("psa_peak_g", "cga_peak_g"):
        cols = []
        for p in passes:
            own = [n for n in names if pass_of[n] is p]
            cols.append(A._worst_over_runs(per_run, own, key)[0])
        pass_peaks[key] = np.column_stack(cols)

    # 3. the ranking: an index criterion's "run" is the line that gave it
    crit_rank = {**chosen, "limits": {lab: ({**spec, "run_column": f"{spec['column']}_line"}
                                            if lab in idx_crit and f"{spec['column']}_line" in sections else spec)
                                      for lab, spec in chosen["limits"].items()}}
    ranking = A._rank(sections, crit_rank)
    for r in ranking:
        r["remainder"] = bool(remainder) and r["section"] == nsec - 1
    gov = {r["section"]: r["governing"] for r in ranking}
    sections["governing_criterion"] = [gov[i]["criterion"] if gov[i] else "" for i in range(nsec)]
    sections["governing_ratio"] = np.array([gov[i]["ratio"] if gov[i] else np.nan for i in range(nsec)])
    gl = []
    for i in range(nsec):
        g = gov[i]
        if not g:
            gl.append("")
        elif g["criterion"] in idx_crit:
            gl.append(g["run"] or "")
        else:
            p = pass_of.get(g["run"])
            gl.append(p.label(survey.names) if p else "")
    sections["governing_line"] = gl
    for r in ranking:
        r["governing_line"] = sections["governing_line"][r["section"]]
        r["worst_index_line"] = sections["worst_index_line"][r["section"]]

    stations = {"station_m": x.copy()}
    for i, n in enumerate(survey.names):
        stations[f"elevation_m_{n}"] = survey.lines[i].copy()
        stations[f"bump_bbi_{n}"] = st_line[i]["bump_bbi"]
        stations[f"straightedge_icao_mm_{n}"] = st_line[i]["straightedge_icao_mm"]
    for key in ("psa", "cga"):
        stack = np.vstack([per_run[n][f"{key}_station_g"] for n in names])
        any_run = np.isfinite(stack).any(axis=0)
        stations[f"{key}_max_g"] = np.where(any_run, np.max(np.where(np.isfinite(stack), stack, -np.inf), axis=0), np.nan)
        stations[f"{key}_min_g"] = np.where(any_run, np.min(np.where(np.isfinite(stack), stack, np.inf), axis=0), np.nan)

    info = {"file": ", ".join(sorted({pc["file"] for src in survey.sources for pc in src})), "stations": int(nst),
            "from_m": x0, "to_m": x1, "length_m": x1 - x0, "dx_m": dx, "tracks": nl, "index_track": None,
            "lines": nl, "segment_m": seg, "complete_sections": int(n_complete), "remainder_m": remainder,
            "remainder_rule": A.REMAINDER_RULE, "processing_as_read": [], "replay_processing": [],
            "governing_line_rule": score_rule, "pair_tolerance_m": pair_tolerance_m}
    summ = {"iri": {k: v for k, v in summ_line[0]["iri"].items() if k in ("definition", "method")},
            "straightedge_mode": straightedge_mode,
            "lines": {survey.names[i]: {"iri_overall_m_per_km": summ_line[i]["iri"]["overall_m_per_km"],
                                        "bump_worst": summ_line[i]["bump"].get("worst")} for i in range(nl)}}
    assumptions = [
        f"Survey: {nl} lines on one station axis ({x0:g}-{x1:g} m at {dx:g} m, the stations every line covers), "
        "offsets y to the right of the centreline looking toward increasing station; every line analysed in "
        "increasing station (a line run toward the threshold is reversed onto the axis).",
        f"Indices on every line ({summ['iri']['definition']}; straightedges in `{straightedge_mode}` mode; Boeing "
        "bump BBI); per section the largest over the lines, and the line. The governing line of a section: "
        f"{score_rule}.",
        f"Aircraft passes: {PAIRING_RULE} (tolerance {pair_tolerance_m:g} m; main-gear track a + b = "
        f"{ac_taxi.a + ac_taxi.b:g} m from the aircraft file's [geometry]). Each pass replays the runs on its "
        "three lines (nose, right main, left main); the responses per section are the worst over passes and runs.",
    ]
    base = A._assumptions(ac_taxi, acs, engine, band, contact_length_m, highpass_m,
                          A.replay_profile(survey.line_profile(0), highpass_m, *A.replay_extension(ac_taxi)),
                          {**info, "index_track": 0}, straightedge_mode, bump_criteria, summ["iri"]["definition"])
    assumptions += [a for a in base if not a.startswith("Indices on track")]
    timing["total_s"] = time.perf_counter() - t_all
    return SurveyResult(sections=sections, stations=stations, runs=tuple(run_summaries), profile_info=info,
                        indices=summ, criteria=chosen, assumptions=tuple(assumptions), ranking=ranking,
                        timing={k: round(v, 3) for k, v in timing.items()}, survey=survey.as_dict(),
                        line_map=line_map, passes=tuple(p.as_dict(survey) for p in passes), pass_peaks=pass_peaks)


def _survey_report(res: SurveyResult, n_ranked: int) -> str:
    """report.md of a survey: lines, passes, then assess's report with the governing line of each section."""
    fmt = A._fmt
    info, sv = res.profile_info, res.survey
    lines = [f"# Runway survey assessment: {len(sv['lines'])} lines", "",
             f"{info['length_m']:g} m ({info['from_m']:g} to {info['to_m']:g} m at {info['dx_m']:g} m, the stations "
             f"every line covers), {info['complete_sections']} sections of {info['segment_m']:g} m"
             + (f" and the remainder ({info['remainder_m']:g} m), a shorter section with its own row"
                if info["remainder_m"] > 0 else "") + ".", "",
             "## Lines", "", "| line | offset [m] | file(s), column, direction |", "|---|---|---|"]
    for ln in sv["lines"]:
        pieces = "; ".join(f"{p['file']} `{p.get('column', '')}` {p.get('direction', 'forward')}"
                           + (f":{p['origin_m']:g}" if p.get("origin_m") is not None else "")
                           + (f" ({p['from_m']:g}-{p['to_m']:g} m)" if "from_m" in p else "") for p in ln["pieces"])
        lines.append(f"| {ln['name']} | {ln['offset_m']:+g} | {pieces} |")
    if sv["notes"]:
        lines += [""] + [f"- {n}" for n in sv["notes"]]
    lines += ["", "## Aircraft passes", "", f"Rule: {PAIRING_RULE}.", "",
              "| pass | rule | centre y [m] | left main | right main | nose | misfit left / right / nose [m] |",
              "|---|---|---|---|---|---|---|"]
    for p in res.passes:
        off = p["offsets_m"]
        mis = p["misfit_m"]
        lines.append(f"| {p['name']} | {p['rule']} | {p['centre_m']:+.3g} | {p['left']} ({off['left']:+g}) | "
                     f"{p['right']} ({off['right']:+g}) | {p['nose']} ({off['nose']:+g}) | "
                     f"{mis['left']:+.2f} / {mis['right']:+.2f} / {mis['nose']:+.2f} |")
    s = res.sections
    lines += ["", f"## Sections by line (the governing line: {info['governing_line_rule']})", "",
              "| section [m] | governing line | its ratio | BBI max (line) | IRI max [m/km] (line) | ICAO 3 m [mm] (line) | "
              "PSA peak [g] (pass:run) |", "|---|---|---|---|---|---|---|"]
    for i in range(res.n_sections):
        lines.append(f"| {res.section_label(i)} | {s['worst_index_line'][i]} | {fmt(s['worst_index_ratio'][i])} | "
                     f"{fmt(s['bbi_max'][i])} ({s['bbi_max_line'][i]}) | {fmt(s['iri_m_per_km'][i])} "
                     f"({s['iri_m_per_km_line'][i]}) | {fmt(s['straightedge_max_mm'][i])} "
                     f"({s['straightedge_max_mm_line'][i]}) | {fmt(s['psa_peak_g'][i])} ({s['psa_peak_run'][i]}) |")
    body = A._report(res, n_ranked).split("\n")
    # assess's report from its Runs line on (criteria, ranking, assumptions), the title replaced above
    start = next(k for k, t in enumerate(body) if t.startswith("## Criteria"))
    lines += [""] + body[start:]
    text = "\n".join(lines)
    return text.replace("Files: sections.csv (one row per section, the remainder included; length_m), stations.csv",
                        "Files: sections.csv (one row per section, the remainder included; length_m; the line of each "
                        "index and the governing line), lines.csv (the section x line map), stations.csv")


def _survey_task(task: dict) -> dict:
    """One task of :func:`assess_survey` (module level, for worker processes): the indices of a line, or the
    replays of a pass on its three lines (nose, right main, left main)."""
    from .. import simulate
    from ..gear import gear_laws

    t0 = time.perf_counter()
    x, edges = task["x"], task["edges"]
    if task["kind"] == "line":
        prof = Profile(x=x, tracks=task["z"][None, :], y_offsets=[0.0])
        sec, st, summ = A.profile_indices(prof, edges, 0, task["straightedge_mode"], task["bump_criteria"],
                                          task["straightedge_user"], task["iri_method"])
        return {"sections": sec, "stations": st, "summaries": summ, "seconds": time.perf_counter() - t0}
    runs = task["runs"]
    acs = {case: task["aircraft"].at_mass_case(case) for case in sorted({r.mass_case for r in runs} | {"taxi"})}
    laws = gear_laws(acs["taxi"])  # calibrated at the file's taxi mass whatever the mass case (SPEC section 5)
    prof = Profile(x=x, tracks=task["tracks"], y_offsets=task["y"],
                   provenance={"source": f"survey pass {task['pass'].name}", "pass": task["pass_dict"]})
    replay = A.replay_profile(prof, task["highpass_m"], *A.replay_extension(acs["taxi"]))
    x0, x1, dx, nst = float(x[0]), float(x[-1]), float((x[-1] - x[0]) / (x.size - 1)), x.size
    out = []
    for spec in runs:
        tr = time.perf_counter()
        ac = acs[spec.mass_case]
        sc, exc = A.replay_setup(ac, spec, replay, x1, task["contact_length_m"])
        result = simulate.run(ac, sc, exc, mode=NONLINEAR, laws=laws, engine=task["engine"])
        resp = A.reduce_run(spec, result, exc, ac, task["band"], last_station_m=x1)
        out.append((spec.name, A.run_sections(resp, edges, x0, dx, nst), resp.summary, time.perf_counter() - tr))
        del result
    return {"runs": out, "seconds": time.perf_counter() - t0}
