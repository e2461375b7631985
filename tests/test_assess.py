"""Tests of mbs.studies.assess: indices and replays reduced per runway section and station (issue 14).

Every expected value comes from theory (a straight profile excites nothing; a lone bump makes its own
section the worst) or from an independent path (profiles.indices on the same profile; mbs.simulate.run on
the same inputs, band-limited by mbs.statistics.band_limit and reduced here with plain masks).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mbs import simulate
from mbs.statistics import band_limit
from mbs.studies import assess as A
from mbs.studies.criteria import CriteriaContext, resolve_criteria
from profiles import indices
from profiles.profile_io import MEASURED_PROFILE, Profile, read_profile
from psd_reference.aircraft import G, load_aircraft
from psd_reference.comfort import weight_signal

MEASURED = MEASURED_PROFILE
DX = 0.25


def line_profile(length=600.0, bump=None):
    """A straight graded line (583 m, 1 % grade) on a 0.25 m grid, with an optional 1-cos bump
    ``(centre_m, length_m, height_m)``."""
    x = np.arange(0.0, length + DX / 2, DX)
    z = 583.0 + 0.01 * x
    if bump is not None:
        c, L, H = bump
        u = (x - (c - L / 2)) / L
        z = z + np.where((u >= 0) & (u <= 1), 0.5 * H * (1 - np.cos(2 * np.pi * u)), 0.0)
    return Profile(x=x, tracks=z, y_offsets=[0.0], provenance={"source": "test line"})


@pytest.fixture(scope="module")
def measured():
    return read_profile(MEASURED, distance_unit="m", elevation_unit="m")


@pytest.fixture(scope="module")
def one_bump():
    """A 30 mm, 5 m bump at 330 m in section 3 (300-400 m) of a 600 m straight line."""
    prof = line_profile(bump=(330.0, 5.0, 0.03))
    return prof, A.assess(prof, speeds_kmh=[80], takeoff=True, landing=True, keep_responses=True)


def test_a_straight_line_gives_zero_everywhere():
    res = A.assess(line_profile(400.0), speeds_kmh=[40, 120], takeoff=True, landing=True, keep_responses=True)
    s = res.sections
    assert s["start_m"].size == 4
    # indices of a straight line are zero to the rounding of 583 m elevations
    assert np.all(np.abs(s["iri_m_per_km"]) < 1e-8)
    for col in ("straightedge_max_mm", "straightedge_faa_max_mm", "bump_height_mm"):
        assert np.all(s[col] < 1e-6), col
    for r in res.indices["_responses"]:
        if r.spec.kind == "taxi":
            # at constant speed on a level run-up the static equilibrium is the steady state: nothing moves
            assert np.max(np.abs(r.psa)) < 1e-9 and np.max(np.abs(r.cga)) < 1e-9, r.spec.name
        else:
            # the rolls change the lift as v^2 (SPEC section 9): the gear follows it quasi-statically
            assert np.max(np.abs(r.psa)) < 1e-3 * G and np.max(np.abs(r.cga)) < 1e-3 * G, r.spec.name
    assert np.all(s["exceed_04g"] == 0) and all(run == "" for run in s["exceed_04g_run"])
    assert all(not r["fails"] for r in res.ranking)


def test_a_single_bump_makes_its_section_the_worst(one_bump):
    _prof, res = one_bump
    s = res.sections
    assert res.ranking[0]["section"] == 3
    for col in ("iri_m_per_km", "straightedge_max_mm", "straightedge_faa_max_mm", "bump_h_over_l_max",
                "bump_height_mm", "psa_peak_g", "cga_peak_g", "psa_aw"):
        assert int(np.nanargmax(s[col])) == 3, col
    # the straightedges and the bump analysis see nothing outside the bump's section
    others = np.arange(6) != 3
    assert np.all(s["straightedge_max_mm"][others] < 1e-6) and np.all(s["bump_height_mm"][others] < 1e-6)
    # a 30 mm bump under a 3 m straightedge resting on its flanks: the deviation is well over 3 mm, so the
    # construction set fails it there (the default in-service set judges BBI and 0.4 g instead)
    cons = A._rank(s, resolve_criteria("construction", CriteriaContext("physical", indices.boeing_bump_criteria())))
    assert cons[0]["section"] == 3
    assert {"ICAO 3 m straightedge", "FAA 12 ft straightedge"} <= {f["criterion"] for f in cons[0]["fails"]}
    assert 325.0 <= s["bump_station_m"][3] <= 335.0


def test_section_iri_is_profiles_indices_iri_of_the_same_segments(measured):
    res = A.assess(measured, segment_m=100.0, speeds_kmh=[80])
    ref = indices.iri(measured, segment_m=100.0)
    x0, x1 = float(measured.x[0]), float(measured.x[-1])
    remainder = (x1 - x0) - 100.0 * ref.start_m.size  # 544 m = 5 x 100 m + 44 m
    assert remainder == pytest.approx(44.0)
    # the complete sections are profiles.indices.iri's segments; the remainder is one more, shorter section
    np.testing.assert_array_equal(res.sections["start_m"], np.r_[ref.start_m, ref.end_m[-1]])
    np.testing.assert_array_equal(res.sections["end_m"], np.r_[ref.end_m, x1])
    np.testing.assert_allclose(res.sections["length_m"], np.r_[np.full(ref.start_m.size, 100.0), remainder])
    np.testing.assert_allclose(res.sections["iri_m_per_km"][:-1], ref.iri_m_per_km, rtol=1e-12)
    assert res.profile_info["remainder_m"] == pytest.approx(remainder)
    # the section integrals add up to the overall one: the remainder's IRI is its own part of it
    assert np.sum(res.sections["iri_m_per_km"] * res.sections["length_m"]) == pytest.approx(
        ref.overall_m_per_km * (x1 - x0), rel=1e-9)
    # every station carries the IRI of its own section, the remainder's included
    st = res.stations
    k = np.minimum(np.searchsorted(res.sections["start_m"], st["station_m"], side="right") - 1, res.n_sections - 1)
    np.testing.assert_allclose(st["iri_m_per_km"], res.sections["iri_m_per_km"][k])


def test_the_remainder_is_a_section_and_a_bump_there_moves_the_ranking():
    """Issue 19 item 5: a 422 m line in 100 m sections leaves 22 m; a 40 mm x 10 m bump in the middle of
    those 22 m must give the remainder its own row and make it the worst section."""
    length, seg = 422.0, 100.0
    n_complete = int(length // seg)
    remainder = length - n_complete * seg
    centre = n_complete * seg + remainder / 2  # 411 m: the bump (406-416 m) lies wholly in the remainder
    flat = A.assess(line_profile(length), segment_m=seg, speeds_kmh=[80], criteria="construction")
    bumped = A.assess(line_profile(length, bump=(centre, 10.0, 0.04)), segment_m=seg, speeds_kmh=[80],
                      criteria="construction")
    for res in (flat, bumped):
        s = res.sections
        assert res.n_sections == n_complete + 1
        assert s["start_m"][-1] == n_complete * seg and s["end_m"][-1] == length
        assert s["length_m"][-1] == pytest.approx(remainder)
        assert res.profile_info["remainder_m"] == pytest.approx(remainder)
        # every station is in a section: none without its section's IRI
        assert np.all(np.isfinite(res.stations["iri_m_per_km"]))
    # without the bump nothing fails anywhere; with it the remainder is the worst section, failing the
    # straightedges, with the bump located in it and the largest responses there
    assert all(not r["fails"] for r in flat.ranking)
    top = bumped.ranking[0]
    assert top["section"] == n_complete and top["remainder"] and top["length_m"] == pytest.approx(remainder)
    assert {"ICAO 3 m straightedge", "FAA 12 ft straightedge"} <= {f["criterion"] for f in top["fails"]}
    s = bumped.sections
    assert centre - 5.0 <= s["bump_station_m"][-1] <= centre + 5.0
    for col in ("straightedge_max_mm", "iri_m_per_km", "psa_peak_g", "cga_peak_g"):
        assert int(np.nanargmax(s[col])) == n_complete, col
    assert f"(remainder, {remainder:g} m)" in bumped.report_markdown()
    assert bumped.section_label(n_complete) == f"{n_complete * seg:g}-{length:g} m (remainder, {remainder:g} m)"


@pytest.mark.parametrize("method", ["astm", "exact"])
def test_section_iri_with_the_moving_average_adds_up_to_the_overall_iri(method):
    """At 0.1 m spacing the 250 mm moving average is on (ASTM: 3 samples) and, since issue 20, shortens
    nothing: the analysed range ends at the last station, the three sections cover it and their integrals
    add up to the overall IRI."""
    rng = np.random.default_rng(3)
    x = np.arange(0.0, 300.0 + 0.05, 0.1)
    z = np.cumsum(rng.normal(0.0, 2e-4, x.size))
    ref = indices.iri(x, z, method=method)
    iri_sec, res = A._section_iri(x, z, 100.0, 3, 0.0, method)
    assert res.moving_average_m > 0 and res.method == method
    assert res.iri_m_per_km.size == 3 and res.remainder_m == 0.0 and res.analysed_to_m == x[-1]
    assert np.sum(iri_sec * 100.0) == pytest.approx(ref.overall_m_per_km * 300.0, rel=1e-9)


def test_a_replay_peak_is_the_band_limited_peak_of_the_same_simulate_run(one_bump):
    prof, res = one_bump
    ac = load_aircraft("b737-800", "landing")
    spec = next(r for r in A.plan_runs([80], landing=True, first_station_m=0.0) if r.kind == "landing")
    sc, exc = A.replay_setup(ac, spec, A.replay_profile(prof, A.DEFAULT_HIGHPASS_M, *A.replay_extension(ac)),
                             float(prof.x[-1]))
    run = simulate.run(ac, sc, exc, engine="fast")
    fs = 1.0 / run.settings["output_dt_s"]
    # SPEC section 11's band-limited record is mbs.statistics.band_limit's (its own tests check the filter)
    psa = band_limit(run.series["PSA"], fs, (0.1, 30.0))
    cga = band_limit(run.series["CGA"], fs, (0.1, 30.0))
    pilot = exc.x_start + run.s + ac.xp
    aw = weight_signal(run.series["PSA"], fs)
    mine = next(r for r in res.indices["_responses"] if r.spec.name == "landing")
    np.testing.assert_allclose(mine.psa, psa, atol=1e-9 * np.max(np.abs(psa)))
    per_run = A.run_sections(mine, np.r_[res.sections["start_m"], res.sections["end_m"][-1]], 0.0, DX, prof.x.size)
    for k in range(6):
        sel = (pilot >= 100.0 * k) & (pilot < 100.0 * (k + 1))
        assert per_run["psa_peak_g"][k] == pytest.approx(np.max(np.abs(psa[sel])) / G, rel=1e-9)
        assert per_run["psa_aw"][k] == pytest.approx(np.sqrt(np.mean(aw[sel] ** 2)), rel=1e-9)
        flag = np.abs(psa) > 0.4 * G
        on = np.flatnonzero(flag & ~np.r_[False, flag[:-1]])
        flag_c = np.abs(cga) > 0.4 * G
        on_c = np.flatnonzero(flag_c & ~np.r_[False, flag_c[:-1]])
        cg = exc.x_start + run.s
        expected = np.sum((pilot[on] >= 100 * k) & (pilot[on] < 100 * (k + 1))) \
            + np.sum((cg[on_c] >= 100 * k) & (cg[on_c] < 100 * (k + 1)))
        assert per_run["exceed_04g"][k] == expected
    # the section table holds the worst over the runs: never below this run's value
    assert np.all(res.sections["psa_peak_g"] >= per_run["psa_peak_g"] - 1e-15)


def test_rolls_cut_by_the_profile_are_labelled_with_the_speeds_they_cover(one_bump):
    """Issue 19 item 13: on the 600 m line the rolls start with the mains at 0 m and stop when the mains are
    100 m past the last station (700 m of roll): the landing covers 220 km/h down to sqrt(v0^2 - 2 a 700),
    not its whole roll to 1 m/s, and every label says so in time order with the cut."""
    prof, res = one_bump
    travel = float(prof.x[-1] - prof.x[0]) + A.RUN_OUT_M
    v0, a_land, a_take = 220.0 / 3.6, 1.86, 1.04  # SPEC section 9
    expected = {"landing": (220.0, math.sqrt(v0 ** 2 - 2 * a_land * travel) * 3.6),
                "takeoff": (0.0, math.sqrt(2 * a_take * travel) * 3.6)}
    report = res.report_markdown()
    for run in res.runs:
        if run["kind"] == "taxi":
            assert run["speed_from_kmh"] == run["speed_to_kmh"] == pytest.approx(80.0)
            continue
        v_from, v_to = expected[run["kind"]]
        # the record ends on the 1 ms output grid: |dv| <= a dt
        assert run["speed_from_kmh"] == pytest.approx(v_from, abs=1e-9)
        assert run["speed_to_kmh"] == pytest.approx(v_to, abs=3.6 * 2.0 * 1e-3)
        assert run["cut_by_profile"] is True
        text = f"{v_from:.0f} -> {v_to:.0f} km/h, the first {run['duration_s']:.1f} s of the {run['kind']} roll"
        assert run["analysed"].startswith(text) and "100 m past the last station (600 m)" in run["analysed"]
        assert text in report
    assert "132-220" not in report and f"{expected['landing'][1]:.0f}-220 km/h" not in report


def test_a_landing_on_a_long_enough_profile_is_labelled_whole():
    """A 1200 m line: the mains would be 1300 m from the touchdown station at the cut, beyond the whole
    landing roll (220 km/h to 1 m/s at -1.86 m/s^2, SPEC section 9): the label says the roll is whole."""
    v0, a = 220.0 / 3.6, 1.86
    t_stop = (v0 - 1.0) / a
    whole_m = v0 * t_stop - 0.5 * a * t_stop ** 2
    assert whole_m < 1200.0 + A.RUN_OUT_M
    res = A.assess(line_profile(1200.0), speeds_kmh=[80], landing=True)
    run = next(r for r in res.runs if r["kind"] == "landing")
    assert run["cut_by_profile"] is False and run["full_roll_s"] == pytest.approx(t_stop, rel=1e-9)
    assert run["full_roll_m"] == pytest.approx(whole_m, rel=1e-9)
    assert run["speed_from_kmh"] == pytest.approx(220.0) and run["speed_to_kmh"] == pytest.approx(3.6, abs=0.01)
    assert run["analysed"] == f"220 -> 4 km/h, the whole landing roll (to 1 m/s over {whole_m:.0f} m, {t_stop:.1f} s)"
    assert run["analysed"] in res.report_markdown()


def test_report_cites_public_sources_not_the_internal_spec(one_bump):
    """Issue 19 item 12: report.md names the public source of the 0.4 g criterion (NASA, Hall & Morris 1965,
    docs/INDICES.md section 6) and cites no internal document (SPEC)."""
    _, res = one_bump
    report = res.report_markdown()
    assert "SPEC" not in report
    psa = res.criteria["limits"]["PSA 0.4 g"]["source"]
    cga = res.criteria["limits"]["CGA 0.4 g"]["source"]
    assert "Hall & Morris 1965" in psa and "docs/INDICES.md section 6" in psa and "Gerardi" in cga
    assert f"| PSA 0.4 g | 0.4 g | {psa} |" in report
    from pathlib import Path
    docs = (Path(A.__file__).resolve().parents[2] / "docs" / "INDICES.md").read_text()
    assert "## 6. Cockpit and CG acceleration criterion" in docs and "Hall A.W., Morris G.J. (1965)" in docs


def test_takeoff_starts_at_rest_with_the_mains_at_the_start_station(one_bump):
    prof, _ = one_bump
    res = A.assess(prof, speeds_kmh=[80], takeoff=True, start_station_m=250.0, keep_responses=True)
    r = next(r for r in res.indices["_responses"] if r.spec.kind == "takeoff")
    ac = load_aircraft("b737-800", "takeoff")
    assert r.speed_mps[0] == 0.0 and r.station_cg_m[0] == pytest.approx(250.0 + ac.e)
    col = res.stations["psa_g_takeoff"]
    x = res.stations["station_m"]
    assert np.all(np.isnan(col[x < 250.0 + ac.e + ac.xp - DX])) and np.all(np.isfinite(col[x > 300.0]))
    # sections 0 and 1 lie behind the brake-release point: the takeoff gives them nothing
    assert res.sections["psa_peak_run"][0] == "taxi-80kmh" and res.sections["psa_peak_run"][1] == "taxi-80kmh"


def test_replay_profile_is_the_high_pass_of_the_profile_on_an_endless_line():
    """A bump 30 m from the first station of a graded line: the replay is the 4th-order zero-phase
    Butterworth high-pass (taxisim run's) of the bump on an endless level line, here filtered by scipy on
    a record padded with 4 km of zeros: no edge transient, no mirrored bump at the near end."""
    from scipy import signal

    prof = line_profile(400.0, bump=(30.0, 5.0, 0.02))
    rep = A.replay_profile(prof, 100.0, 300.0)
    n = round((prof.x[0] - rep.x[0]) / DX)
    data = np.asarray(rep.tracks[0][n:n + prof.x.size])
    bump = np.asarray(prof.tracks[0]) - (583.0 + 0.01 * prof.x)
    pad = int(4000 / DX)
    sos = signal.butter(4, 1 / 100.0, btype="highpass", fs=1 / DX, output="sos")
    ref = signal.sosfiltfilt(sos, np.r_[np.zeros(pad), bump, np.zeros(pad)])[pad:pad + bump.size]
    # detrend leaves the line fitted to the bump (slope ~1e-6 here): the high-pass removes a line up to its
    # far-end transients, 300 m away. Filtering the profile as it is (scipy's short padding) is off by
    # 5.5e-6 m at the near end on this case; the extension by 4e-9 m
    np.testing.assert_allclose(data, ref, rtol=0, atol=5e-8)
    # the extensions end level at zero, so a run starting there is in its steady state
    assert np.all(rep.tracks[0][:int(25.0 / DX)] == 0.0) and np.all(rep.tracks[0][-int(25.0 / DX):] == 0.0)
    # without a high-pass the run-up is level: the start grade is removed everywhere
    flat = A.replay_profile(line_profile(400.0), None, 300.0)
    assert np.max(np.abs(flat.tracks[0] - flat.tracks[0][0])) < 1e-9


@pytest.mark.parametrize("kwargs, error, match", [
    ({"speeds_kmh": []}, A.AssessInputError, "--speeds: give at least one speed"),
    ({"speeds_kmh": [80, 0]}, A.AssessInputError, "must be positive"),
    ({"speeds_kmh": [-40]}, A.AssessInputError, "must be positive"),
    ({"speeds_kmh": [80, 80]}, A.AssessInputError, "given twice"),
    ({"segment_m": 700.0}, indices.IndexLengthError, "a 700 m segment needs a profile at least 700 m"),
    ({"segment_m": 0.0}, A.AssessInputError, "--segment-m must be positive"),
    ({"takeoff": True, "start_station_m": 601.0}, A.AssessInputError, "start station 601 m is outside"),
    ({"landing": True, "touchdown_station_m": -5.0}, A.AssessInputError, "touchdown station -5 m is outside"),
    ({"straightedge_user": (130.0, 0.003)}, indices.IndexLengthError, "longer than 120 m"),
    ({"track": 1}, A.AssessInputError, "has 1 track"),
    ({"engine": "abaqus"}, A.AssessInputError, "engine"),
])
def test_bad_input_raises_before_anything_runs(kwargs, error, match, monkeypatch):
    def no_run(*a, **k):
        raise AssertionError("a replay started")
    monkeypatch.setattr(simulate, "run", no_run)
    monkeypatch.setattr(A, "profile_indices", no_run)
    with pytest.raises(error, match=match):
        A.assess(line_profile(), **kwargs)


def test_profile_too_short_for_a_straightedge_is_a_length_error():
    short = line_profile(100.0)
    with pytest.raises(indices.IndexLengthError, match="longer than the profile"):
        A.check_inputs(short, 50.0, (), 0, (110.0, 0.003))
    with pytest.raises(A.AssessInputError, match="1 track .* or 3"):
        A.check_inputs(Profile(x=short.x, tracks=np.vstack([short.tracks[0]] * 2), y_offsets=[0, 1]), 50.0, (), 0)


@pytest.mark.slow
def test_exudyn_engine_gives_the_same_sections_as_the_fast_engine(one_bump):
    """SPEC section 12: the engines agree to 0.1 %; the section peaks of a replay inherit that."""
    prof, _ = one_bump
    fast = A.assess(prof, speeds_kmh=[120], engine="fast")
    exu = A.assess(prof, speeds_kmh=[120], engine="exudyn")
    for col in ("psa_peak_g", "cga_peak_g", "psa_aw"):
        k = 3  # the bump's section, where the responses are far above rounding
        assert exu.sections[col][k] == pytest.approx(fast.sections[col][k], rel=2e-3), col
    assert exu.runs[0]["engine"] == "exudyn" and fast.runs[0]["engine"] == "fast"


def test_the_governing_bump_is_the_one_with_the_largest_bbi_not_h_over_l():
    """Issue 20 part 2: in one 100 m section a 1 cm spike one station wide (H/L 0.04 under the shortest
    straightedge) and a 40 mm x 10 m 1-cosine bump (H/L 0.008): H/L picks the spike; the shipped Boeing
    curve (the default) judges the bump, 4 cm at L = 5 m against 5.00 cm acceptable (4.73 cm at 4.5 m,
    5.51 at 6 m, linear in L): BBI >= 0.8 there, while the spike stays near 1 cm / 2.10 cm."""
    prof = line_profile(300.0, bump=(150.0, 10.0, 0.04))
    z = np.array(prof.tracks[0])
    z[int(round(120.0 / DX))] += 0.01  # the spike at 120 m
    prof = Profile(x=prof.x, tracks=z, y_offsets=[0.0], provenance={"source": "test line"})
    edges = np.array([0.0, 100.0, 200.0, 300.0])
    sec, st, summ = A.profile_indices(prof, edges)
    assert summ["bump"]["criteria"]["source"] == indices.BOEING_CURVE_SOURCE
    accept_5m = 0.0473 + (5.0 - 4.5) / (6.0 - 4.5) * (0.0551 - 0.0473)
    assert sec["bbi_max"][1] >= 0.04 / accept_5m * (1 - 1e-9)
    assert 145.0 <= sec["bump_station_m"][1] <= 155.0  # the bump governs its section, not the spike
    i_spike = int(round(120.0 / DX))
    # the section's largest H/L is the spike's, 1 cm over L = 0.25 m (the chord lies on the graded line)
    assert sec["bump_h_over_l_max"][1] == pytest.approx(0.04, rel=1e-9) == st["bump_h_over_l"][i_spike]
    assert st["bump_bbi"][i_spike] < 0.01 / 0.021 * 1.05 < sec["bbi_max"][1]
    # without a curve there is no BBI and H/L picks the spike, as before
    sec0, _, _ = A.profile_indices(prof, edges, bump_criteria=None)
    assert np.isnan(sec0["bbi_max"]).all() and abs(sec0["bump_station_m"][1] - 120.0) <= 0.5


def one_cosine(x, start, length, height):
    """SPEC section 18's 1-cosine bump: z = (H/2)(1 - cos(2 pi (x - x0)/L)) for x0 <= x <= x0 + L."""
    inside = (x >= start) & (x <= start + length)
    return np.where(inside, 0.5 * height * (1 - np.cos(2 * np.pi * (x - start) / length)), 0.0)


def test_a_4_cm_bump_on_the_shipped_profile_under_the_two_criteria_sets(measured):
    """Issue 20 part 3, tried as a new user would: a 4 cm x 10 m 1-cosine bump added at 620 m (section
    578-678 m). Under the construction tolerances it ranks last (ICAO 6.07 x 3 mm, as the issue measured:
    every section of this road profile is far over 3 mm). Under the in-service set it is judged by what the
    bump does: BBI over 1, located on the bump, where the same section without the bump passes BBI; so it
    ranks higher. (It does not rank first: sections 478-578, 778-878 and 978-1022 exceed 0.4 g more, from
    one-station spikes of this road profile; see the report of issue 20.)"""
    x = measured.x
    bumped = measured.replace(tracks=(np.asarray(measured.tracks[0]) + one_cosine(x, 620.0, 10.0, 0.04))[None, :])
    serv = A.assess(bumped, speeds_kmh=[40, 80, 120])
    cons = A._rank(serv.sections, resolve_criteria("construction", CriteriaContext("physical",
                                                                                     indices.boeing_bump_criteria())))
    k = 1  # 578-678 m
    assert serv.sections["start_m"][k] == 578.0 and serv.criteria["set"] == "in-service"
    assert cons[-1]["section"] == k and cons[-1]["governing"]["criterion"] == "ICAO 3 m straightedge"
    assert cons[-1]["governing_ratio"] == pytest.approx(6.07, abs=0.005)
    edges = np.r_[serv.sections["start_m"], serv.sections["end_m"][-1]]
    plain, _, _ = A.profile_indices(measured, edges)
    assert plain["bbi_max"][k] < 1.0 < serv.sections["bbi_max"][k]
    assert 620.0 <= serv.sections["bump_station_m"][k] <= 630.0
    rank = {r["section"]: r for r in serv.ranking}
    assert "Boeing bump (BBI)" in {f["criterion"] for f in rank[k]["fails"]}
    assert rank[k]["rank"] < next(r["rank"] for r in cons if r["section"] == k)
    # only the chosen criteria judge: no straightedge among the in-service failures
    assert all(f["criterion"] in ("Boeing bump (BBI)", "PSA 0.4 g", "CGA 0.4 g") for r in serv.ranking
               for f in r["fails"])


def test_a_dip_and_a_long_bump_rank_in_opposite_orders_under_the_two_sets():
    """A 6 mm x 2 m 1-cosine dip (section 0) and an 8 cm x 20 m bump (section 2) on a graded line, by hand:
    the 3 m straightedge bridges the dip on the line either side, 6 mm = 2.00 x 3 mm; over the long bump's
    crest (curvature (H/2)(2 pi/L)^2 = 3.95e-3 /m) it reads about 4.4 mm, 1.48 x. The chord centred on the
    bump, 21.59 m (one of the default lengths), has both ends on the line: H = 8 cm at L = 10.8 m, against
    6.96 + 1.29/5.5 x 1.59 = 7.33 cm acceptable (SPEC 16, linear in L): BBI >= 1.09, while the dip's is at
    most 0.6 cm / 2.10 cm = 0.29. Construction ranks the dip first, in service the bump."""
    x = np.arange(0.0, 400.0 + DX / 2, DX)
    z = 583.0 + 0.01 * x - one_cosine(x, 49.0, 2.0, 0.006) + one_cosine(x, 240.0, 20.0, 0.08)
    prof = Profile(x=x, tracks=z, y_offsets=[0.0], provenance={"source": "test line"})
    serv = A.assess(prof, speeds_kmh=[40])
    s = serv.sections
    assert s["straightedge_max_mm"][0] == pytest.approx(6.0, rel=1e-6)
    assert 1.2 < s["straightedge_max_mm"][2] / 3.0 < 2.0
    accept = 0.0696 + (10.795 - 9.5) / 5.5 * (0.0855 - 0.0696)
    assert s["bbi_max"][2] >= 0.08 / accept * (1 - 1e-9) and s["bbi_max"][0] <= 0.006 / 0.021
    cons = A._rank(s, resolve_criteria("construction", CriteriaContext("physical", indices.boeing_bump_criteria())))
    assert [r["section"] for r in cons][:2] == [0, 2] and cons[0]["governing_ratio"] == pytest.approx(2.0, rel=1e-6)
    assert [r["section"] for r in serv.ranking][:2] == [2, 0]
    assert serv.ranking[0]["governing"]["criterion"] == "Boeing bump (BBI)"


#: (assess keywords, taxisim assess options, the one error line): each option check made once, in the library
LIBRARY_WORDING = [
    ({"speeds_kmh": []}, ["--speeds"],
     "--speeds: give at least one speed [km/h], or leave the option out for the default (40 80 120)"),
    ({"speeds_kmh": [80, 0]}, ["--speeds", "80", "0"], "--speeds must be positive [km/h], got 0"),
    ({"speeds_kmh": [600]}, ["--speeds", "600"], "--speeds 600 km/h is above 500 km/h: give ground speeds in km/h"),
    ({"speeds_kmh": [80, 80]}, ["--speeds", "80", "80"], "--speeds: 80 km/h is given twice"),
    ({"start_station_m": 500.0}, ["--start-station", "500"],
     "--start-station is the brake-release station of --takeoff; add --takeoff or drop it"),
    ({"landing": True, "touchdown_station_m": float("inf")}, ["--landing", "--touchdown-station", "inf"],
     "--touchdown-station must be a finite station [m], got inf"),
    ({"segment_m": 0.0}, ["--segment-m", "0"], "--segment-m must be positive [m], got 0"),
    ({"highpass_m": -1.0}, ["--highpass", "-1"], "--highpass must be >= 0 [m], got -1"),
    ({"contact_length_m": 6.0}, ["--tyre-envelope", "6"],
     "--tyre-envelope 6 m is above 5 m (a tyre's contact length is well below a metre)"),
    ({"straightedge_mode": "laser"}, ["--straightedge-mode", "laser"],
     "unknown straightedge mode 'laser'; valid: " + ", ".join(indices.STRAIGHTEDGE_MODES)),
    ({"straightedge_user": (3.0, -0.003)}, ["--straightedge", "3", "-3"],
     "--straightedge LIMIT_MM must be positive [mm], got -3"),
    ({"iri_limit_m_per_km": -2.0}, ["--iri-limit", "-2"], "--iri-limit must be positive [m/km], got -2"),
]


@pytest.mark.parametrize("kwargs, argv, message", LIBRARY_WORDING, ids=[c[1][0] for c in LIBRARY_WORDING])
def test_an_option_is_checked_once_in_the_library_with_the_commands_wording(kwargs, argv, message, monkeypatch,
                                                                            tmp_path, capsys):
    """assess() refuses a bad option with exactly the line taxisim assess prints (one check, one wording)."""
    from mbs.cli import main
    from profiles.profile_io import MEASURED_PROFILE

    def no_run(*a, **k):
        raise AssertionError("a replay started")
    monkeypatch.setattr(simulate, "run", no_run)
    monkeypatch.setattr(A, "profile_indices", no_run)
    with pytest.raises(A.AssessInputError) as err:
        A.assess(line_profile(), **kwargs)
    assert str(err.value) == message
    assert main(["assess", str(MEASURED_PROFILE), "--units", "m", *argv, "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == f"taxisim: error: {message}\n"


# --- issue 20 part 3, the engineer's question: at what background roughness does a 4 cm x 10 m bump govern?
# (bench/study_bump_background.py measures it; these two cases check the answer from the physics.)
PSA_LIMIT_G = CGA_LIMIT_G = 0.4  # Hall & Morris (1965), SPEC section 13
BBI_LIMIT = 1.0  # SPEC section 16


def _superposed_sections(base, bump, comb):
    """Expected in-service ratios per section of base + bump, from the two assessed separately.

    The replay input is linear in the profile (detrend, high-pass, run-up extension) and the aircraft's
    response at these amplitudes nearly so, so each run's band-limited PSA (CGA) of the sum is predicted as
    the sum of the two runs' time histories, reduced here per section by the pilot's (CG's) station with
    plain masks; the limits are the sources' (0.4 g, BBI 1), not the code's. BBI is not additive (its
    bump length moves): it is the index of the summed profile itself (``comb``'s, profiles.indices), which
    is not what these tests are about (the ranking is)."""
    st, en = np.asarray(comb.sections["start_m"]), np.asarray(comb.sections["end_m"])
    ratio = np.asarray(comb.sections["bbi_max"], dtype=float) / BBI_LIMIT
    for rb, rp in zip(base.indices["_responses"], bump.indices["_responses"]):
        assert np.array_equal(rb.t, rp.t) and np.array_equal(rb.station_pilot_m, rp.station_pilot_m)
        for a, where, lim in ((rb.psa + rp.psa, rb.station_pilot_m, PSA_LIMIT_G),
                              (rb.cga + rp.cga, rb.station_cg_m, CGA_LIMIT_G)):
            for k in range(st.size):
                inside = (where >= st[k]) & ((where < en[k]) | ((k == st.size - 1) & (where <= en[k])))
                if inside.any():
                    ratio[k] = max(ratio[k], np.max(np.abs(a[inside])) / G / lim)
    return ratio


@pytest.fixture(scope="module")
def bump_alone(measured):
    """The 4 cm x 10 m 1-cosine bump at 620-630 m on a level line on the shipped profile's stations."""
    x = np.asarray(measured.x)
    return one_cosine(x, 620.0, 10.0, 0.04), A.assess(measured.replace(tracks=np.full((1, x.size), 583.0)
                                                                        + one_cosine(x, 620.0, 10.0, 0.04)),
                                                       takeoff=True, landing=True, keep_responses=True)


def test_on_a_runway_grade_base_the_bump_section_ranks_first_in_service(measured, bump_alone):
    """A runway-grade base: the SPEC default pavement (asphalt, China, typical), synthesised at 0.25 m on the
    shipped profile's stations (seed 1, 0.01-2 cycles/m, no taper): IRI 1.93 m/km, a smooth in-service
    runway. Alone it stays below 0.31 g PSA and BBI 0.31 everywhere; the bump alone gives 0.62 g PSA behind
    it (1.55 x 0.4 g). The superposed responses therefore put the bump's section 578-678 m first, failing
    PSA, by a clear margin; assess on the summed profile must agree (--takeoff --landing)."""
    from profiles.psd_models import get_preset
    from profiles.synthesis import synthesize

    x = np.asarray(measured.x)
    rough = synthesize(get_preset("asphalt-china"), [0.0], length=float(x[-1] - x[0]), dx=0.25, band=(0.01, 2.0),
                       seed=1, taper_length=0.0).tracks[0][: x.size]
    assert indices.iri(x, rough).overall_m_per_km == pytest.approx(1.93, abs=0.01)  # the base named above
    bump, lone = bump_alone
    kw = {"takeoff": True, "landing": True, "keep_responses": True}
    base = A.assess(measured.replace(tracks=(583.0 + rough)[None, :]), **kw)
    comb = A.assess(measured.replace(tracks=(583.0 + rough + bump)[None, :]), **kw)
    k = 1  # 578-678 m holds the bump
    assert comb.sections["start_m"][k] == 578.0
    expected = _superposed_sections(base, lone, comb)
    others = np.delete(expected, k)
    assert expected[k] > 1.0 and expected[k] > 1.1 * others.max()  # predicted first, by more than 10 %
    top = comb.ranking[0]
    assert top["section"] == k and top["rank"] == 1
    assert top["governing"]["criterion"] == "PSA 0.4 g" and top["governing"]["value"] > PSA_LIMIT_G
    assert "PSA 0.4 g" in [f["criterion"] for f in top["fails"]]
    assert not any(r["fails"] for r in comb.ranking[1:])  # every other section passes (ratios 0.52-0.77)
    assert top["governing_ratio"] == pytest.approx(expected[k], rel=0.15)  # near-linear: within 15 %
    assert all(r["governing_ratio"] < top["governing_ratio"] for r in comb.ranking[1:])


def test_on_the_road_base_scaled_to_where_the_road_governs_the_bump_does_not_rank_first(measured, bump_alone):
    """The shipped road profile with its roughness (the 100 m high-pass of the detrended profile) scaled by
    0.8 (IRI 2.67 m/km; bench/study_bump_background.py: the bump is first up to s = 0.59 with --takeoff
    --landing). Alone, this base already gives about 0.9 g PSA at 778-878 m, 150 m past the bump, where the
    bump's own response has died out (0.003 g); the bump's section gets the bump's 0.62 g on top of the
    base's 0.41 g, not in phase. The superposed responses rank 778-878 m above the bump's section, and
    assess on the summed profile must agree: the bump's section is not first, 778-878 m governs on PSA."""
    from profiles.preprocess import detrend, highpass

    x = np.asarray(measured.x)
    z = np.asarray(measured.tracks[0], dtype=float)
    rough = np.asarray(highpass(detrend(measured), 100.0).tracks[0])
    base_z = z - rough + 0.8 * rough
    assert indices.iri(x, base_z).overall_m_per_km == pytest.approx(2.67, abs=0.01)
    bump, lone = bump_alone
    kw = {"takeoff": True, "landing": True, "keep_responses": True}
    base = A.assess(measured.replace(tracks=base_z[None, :]), **kw)
    comb = A.assess(measured.replace(tracks=(base_z + bump)[None, :]), **kw)
    k, road = 1, 3  # 578-678 m holds the bump; 778-878 m
    assert comb.sections["start_m"][road] == 778.0
    expected = _superposed_sections(base, lone, comb)
    assert int(np.argmax(expected)) == road and expected[road] > 1.2 * expected[k]  # predicted, by > 20 %
    rank = {r["section"]: r for r in comb.ranking}
    assert rank[k]["rank"] > 1 and rank[road]["rank"] == 1
    assert rank[road]["governing"]["criterion"] == "PSA 0.4 g"
    assert rank[road]["governing_ratio"] == pytest.approx(expected[road], rel=0.15)
    assert rank[k]["governing_ratio"] < rank[road]["governing_ratio"]
