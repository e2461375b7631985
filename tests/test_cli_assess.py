"""Tests of ``taxisim assess`` and ``taxisim profile iri`` through mbs.cli.main (issue 14)."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from mbs.cli.assess import load_sections
from mbs.cli.output import MANIFEST
from profiles import indices
from profiles.profile_io import MEASURED_PROFILE, read_profile
from tests.conftest import folder_digest

MEASURED = MEASURED_PROFILE
ISSUE_COLUMNS = ["start_m", "end_m", "iri_m_per_km", "straightedge_max_mm", "bbi_max", "psa_peak_g", "cga_peak_g",
                 "psa_aw", "exceed_04g"]


@pytest.fixture(scope="module")
def measured():
    return read_profile(MEASURED, distance_unit="m", elevation_unit="m")


def _rows(path):
    with open(path) as fh:
        return [r for r in csv.reader(line for line in fh if not line.startswith("#"))]


def test_assess_measured_profile_writes_the_report(cli, tmp_path, measured):
    out = tmp_path / "a"
    code, stdout, err = cli("assess", MEASURED, "--units", "m", "--takeoff", "--landing", "--out", out)
    assert code == 0, err
    assert {p.name for p in out.iterdir()} == {"sections.csv", "stations.csv", "report.md", "summary.json",
                                                "assess.png", MANIFEST}
    head = _rows(out / "sections.csv")[0]
    assert head[:9] == ISSUE_COLUMNS and {"psa_peak_run", "cga_peak_run", "psa_aw_run", "exceed_04g_run"} <= set(head)
    s = load_sections(out)
    ref = indices.iri(measured, segment_m=100.0)
    # 544 m = 5 x 100 m + the 44 m remainder, the last (shorter) row
    remainder = float(measured.x[-1] - ref.end_m[-1])
    assert s["start_m"].size == 6 and s["start_m"][-1] == ref.end_m[-1] and s["end_m"][-1] == measured.x[-1]
    np.testing.assert_allclose(s["length_m"], np.r_[np.full(5, 100.0), remainder])
    np.testing.assert_allclose(s["iri_m_per_km"][:5], ref.iri_m_per_km, rtol=1e-9)
    icao = indices.straightedge(measured, preset="icao", mode="physical")
    assert np.max(s["straightedge_max_mm"]) == pytest.approx(1e3 * icao.max_deviation_m, rel=1e-9)
    runs = {"taxi-40kmh", "taxi-80kmh", "taxi-120kmh", "takeoff", "landing"}
    assert set(s["psa_peak_run"]) <= runs and set(s["cga_peak_run"]) <= runs
    summary = json.loads((out / "summary.json").read_text())
    assert [r["name"] for r in summary["runs"]] == ["taxi-40kmh", "taxi-80kmh", "taxi-120kmh", "takeoff", "landing"]
    # each section's worst PSA peak is the largest over the runs' own peaks, and no run peaks higher overall
    assert np.max(s["psa_peak_g"]) <= max(r["psa_peak_g"] for r in summary["runs"]) + 1e-12
    st = _rows(out / "stations.csv")
    names = st[0]
    data = np.array(st[1:], dtype=float)
    assert data.shape[0] == measured.x.size and "psa_g_takeoff" in names and "cga_max_g" in names
    # the station envelope bounds every run's column
    for key in ("psa", "cga"):
        cols = data[:, [names.index(f"{key}_g_{r}") for r in runs]]
        np.testing.assert_array_equal(np.nanmax(cols, axis=1), data[:, names.index(f"{key}_max_g")])
    report = (out / "report.md").read_text()
    assert "## Worst sections" in report and "## Assumptions" in report and "point contact" in report
    worst = summary["worst_sections"][0]
    assert f"| 1 | {worst['start_m']:g}-{worst['end_m']:g} |" in report
    for f in worst["fails"]:
        assert f["criterion"] in report
    assert "#1 " in stdout and "wrote" in stdout
    assert f"5 sections of 100 m + remainder {remainder:g} m" in stdout


def test_assess_bump_criteria_file_gives_bbi(cli, tmp_path, measured):
    crit = tmp_path / "crit.txt"
    crit.write_text("# L [m], H [m]: a made-up test curve\n0.1 0.005\n200 0.2\n")
    out = tmp_path / "a"
    code, _, err = cli("assess", MEASURED, "--units", "m", "--speeds", "80", "--bump-criteria", crit, "--no-plots",
                       "--out", out)
    assert code == 0, err
    s = load_sections(out)
    bump = indices.bump_analysis(measured, criteria=indices.read_bump_criteria(crit))
    assert np.nanmax(s["bbi_max"]) == pytest.approx(bump.worst()["bbi"], rel=1e-9)
    assert "Boeing bump (BBI)" in (out / "report.md").read_text()


def test_profile_iri_writes_segments_and_remainder(cli, tmp_path, measured):
    out = tmp_path / "iri"
    code, stdout, err = cli("profile", "iri", MEASURED, "--units", "m", "--segment-m", "20", "--out", out)
    assert code == 0, err
    assert {p.name for p in out.iterdir()} == {"iri.csv", "iri.png", "summary.json", MANIFEST}
    rows = _rows(out / "iri.csv")
    assert rows[0] == ["start_m", "end_m", "length_m", "iri_m_per_km"]
    data = np.array(rows[1:], dtype=float)
    ref = indices.iri(measured, segment_m=20.0)
    np.testing.assert_allclose(data[:-1, 3], ref.iri_m_per_km, rtol=1e-9)
    assert data[0, 0] == 478.0 and np.allclose(np.diff(data[:, 0]), 20.0)
    summary = json.loads((out / "summary.json").read_text())
    # 544 m = 27 x 20 m + 4 m: the remainder is a 28th, shorter row (issue 21: the rule of assess)
    assert summary["n_segments"] == 27 and summary["remainder_m"] == pytest.approx(4.0) and len(data) == 28
    np.testing.assert_allclose(data[-1, :3], [1018.0, 1022.0, 4.0])
    # the rows' integrals add up to the overall IRI (the remainder's own average over its 4 m)
    assert np.sum(data[:, 2] * data[:, 3]) == pytest.approx(ref.overall_m_per_km * 544.0, rel=1e-9)
    assert summary["overall_m_per_km"] == pytest.approx(ref.overall_m_per_km)
    assert "remainder 4 m" in stdout


def test_profile_iri_and_assess_cut_a_profile_into_the_same_segments(cli, tmp_path):
    """Issue 21: a 322 m profile in 100 m segments: profile iri and assess give the same four rows, the
    22 m remainder the last, with the same IRI; the remainder's IRI is that of its stations alone, checked
    against the quarter car run over the whole profile and cut at 300 m by an independent integration
    (the IRI integral is additive: 322 x overall - 100 x (sum of the complete segments))."""
    x = np.arange(0.0, 322.0 + 0.125, 0.25)
    rng = np.random.default_rng(21)
    z = np.cumsum(rng.normal(0.0, 4e-4, x.size)) + 0.02 * np.exp(-((x - 311.0) / 2.0) ** 2)
    path = tmp_path / "p.txt"
    np.savetxt(path, np.column_stack([x, z]), fmt="%.6f")
    code, _, err = cli("profile", "iri", path, "--units", "m", "--segment-m", "100", "--out", tmp_path / "iri")
    assert code == 0, err
    rows = np.array(_rows(tmp_path / "iri" / "iri.csv")[1:], dtype=float)
    code, _, err = cli("assess", path, "--units", "m", "--speeds", "80", "--no-plots", "--highpass", "0",
                       "--out", tmp_path / "a")
    assert code == 0, err
    s = load_sections(tmp_path / "a")
    np.testing.assert_allclose(rows[:, 0], s["start_m"])
    np.testing.assert_allclose(rows[:, 1], s["end_m"])
    np.testing.assert_allclose(rows[:, 3], s["iri_m_per_km"], rtol=1e-12)
    np.testing.assert_allclose(rows[:, :2], [[0, 100], [100, 200], [200, 300], [300, 322]])
    whole = indices.iri(x, np.loadtxt(path)[:, 1])
    assert rows[-1, 3] == pytest.approx((322.0 * whole.overall_m_per_km - 100.0 * rows[:3, 3].sum()) / 22.0,
                                        rel=1e-9)


def test_assess_remainder_has_its_row_and_a_bump_there_leads_the_ranking(cli, tmp_path):
    """Issue 19 item 5 from the command line: a 322 m profile in 100 m sections; a 40 mm x 10 m bump in
    the middle of its 22 m remainder is in sections.csv, in report.md and first in the console ranking."""
    length, seg = 322.0, 100.0
    remainder = length - seg * (length // seg)
    centre = length - remainder / 2
    x = np.arange(0.0, length + 0.125, 0.25)
    u = (x - (centre - 5.0)) / 10.0
    bump = np.where((u >= 0) & (u <= 1), 0.02 * (1 - np.cos(2 * np.pi * u)), 0.0)
    ranks = {}
    for name, z in (("flat", 100.0 + 0.005 * x), ("bump", 100.0 + 0.005 * x + bump)):
        path = tmp_path / f"{name}.txt"
        np.savetxt(path, np.column_stack([x, z]), fmt="%.6f")
        out = tmp_path / name
        code, stdout, err = cli("assess", path, "--units", "m", "--speeds", "80", "--no-plots", "--criteria",
                                "construction", "--out", out)
        assert code == 0, err
        s = load_sections(out)
        assert s["start_m"].size == 4 and s["start_m"][-1] == length - remainder and s["end_m"][-1] == length
        assert s["length_m"][-1] == pytest.approx(remainder)
        summary = json.loads((out / "summary.json").read_text())
        assert summary["remainder_m"] == pytest.approx(remainder) and summary["n_sections"] == 4
        ranks[name] = (s, summary["worst_sections"], stdout, (out / "report.md").read_text())
    s, worst, stdout, report = ranks["bump"]
    assert centre - 5.0 <= s["bump_station_m"][-1] <= centre + 5.0 and s["straightedge_max_mm"][-1] > 3.0
    assert worst[0]["start_m"] == length - remainder and worst[0]["fails"]
    label = f"{length - remainder:g}-{length:g} m (remainder, {remainder:g} m)"
    assert f"#1 {label}: governing" in stdout
    assert f"| 1 | {length - remainder:g}-{length:g} (remainder, {remainder:g} m) |" in report
    # without the bump nothing fails, in the remainder or anywhere
    assert not any(r["fails"] for r in ranks["flat"][1])


def _short_profile(path, length=100.0):
    x = np.arange(0.0, length + 0.125, 0.25)
    np.savetxt(path, np.column_stack([x, 0.001 * np.sin(x)]))
    return path


@pytest.mark.parametrize("argv, message", [
    (["--segment-m", "600"], "a 600 m segment needs a profile at least 600 m long"),
    (["--segment-m", "0"], "--segment-m must be positive"),
    (["--takeoff", "--start-station", "5000"], "start station 5000 m is outside the profile (478 to 1022 m)"),
    (["--landing", "--touchdown-station", "100"], "touchdown station 100 m is outside the profile"),
    (["--start-station", "500"], "--start-station is the brake-release station of --takeoff"),
    (["--speeds"], "--speeds: give at least one speed"),
    (["--speeds", "80", "0"], "--speeds must be positive [km/h], got 0"),
    (["--speeds", "-40"], "--speeds must be positive [km/h], got -40"),
    (["--straightedge", "150", "3"], "a 150 m straightedge is longer than 120 m"),
    (["--straightedge-mode", "laser"], "unknown straightedge mode 'laser'"),
    (["--engine", "abaqus"], "unknown engine 'abaqus'"),
    (["--criteria", "in-servce"], "--criteria: unknown criterion 'in-servce'"),
    (["--criteria", "bbi,iri"], "--criteria: iri cannot be applied: IRI: no limit given (--iri-limit)"),
    (["--criteria", "bbi", "--iri-limit", "3"], "--iri-limit gives a limit, but --criteria bbi does not name iri"),
    (["--repair", "600:500"], "--repair 600:500: START (600 m) must be before END (500 m)"),
    (["--repair", "100:200"], "--repair 100:200: outside the profile (478 to 1022 m)"),
    (["--repair", "600:700", "--repair", "650:750"], "--repair 650:750 overlaps --repair 600:700"),
    (["--repair", "600:700:sand"], "--repair 600:700:sand: unknown method 'sand'"),
])
def test_assess_bad_input_is_exit_2_one_line_nothing_written(cli, tmp_path, argv, message):
    before = folder_digest(tmp_path)
    code, _, err = cli("assess", MEASURED, "--units", "m", *argv, "--out", tmp_path / "out")
    assert code == 2 and message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert folder_digest(tmp_path) == before


def test_assess_profile_too_short_for_a_straightedge_or_segment(cli, tmp_path):
    prof = _short_profile(tmp_path / "short.txt")
    before = folder_digest(tmp_path)
    code, _, err = cli("assess", prof, "--units", "m", "--segment-m", "50", "--straightedge", "110", "3",
                       "--highpass", "0", "--out", tmp_path / "out")
    assert code == 2 and "a 110 m straightedge is longer than the profile (100 m)" in err, err
    code, _, err = cli("assess", prof, "--units", "m", "--out", tmp_path / "out")
    assert code == 2 and "a high-pass at 100 m needs at least 300 m" in err and len(err.strip().splitlines()) == 1
    code, _, err = cli("profile", "iri", prof, "--units", "m", "--segment-m", "200", "--out", tmp_path / "out")
    assert code == 2 and "segment_m=200 m is longer than the analysed profile" in err
    code, _, err = cli("profile", "iri", prof, "--units", "m", "--segment-m", "-1", "--out", tmp_path / "out")
    assert code == 2 and "--segment-m must be positive" in err
    assert folder_digest(tmp_path) == before


def test_assess_defaults_to_the_shipped_boeing_curve_and_astm_iri_and_says_so(cli, tmp_path, measured):
    """Issue 20 parts 1-2: without options, BBI against the shipped curve (source stated in report.md,
    sections.csv, stations.csv, summary.json and the console) and the ASTM IRI; --bump-criteria none and
    --iri-method exact switch them."""
    out = tmp_path / "a"
    code, stdout, err = cli("assess", MEASURED, "--units", "m", "--speeds", "80", "--no-plots", "--out", out)
    assert code == 0, err
    src = indices.BOEING_CURVE_SOURCE
    assert "a reconstruction, not Boeing's D6-81746 or the FAA's table" in src
    for text in (stdout, (out / "report.md").read_text(), (out / "sections.csv").read_text(),
                 (out / "stations.csv").read_text()):
        assert src in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["indices"]["bump"]["criteria"]["source"] == src
    assert summary["criteria"]["limits"]["Boeing bump (BBI)"]["source"] == src
    assert "IRI method astm" in stdout and "stations: the file's, 2177 at 0.25 m" in stdout
    s = load_sections(out)
    ref = indices.bump_analysis(measured)  # the library's default is the same shipped curve
    assert np.nanmax(s["bbi_max"]) == pytest.approx(ref.worst()["bbi"], rel=1e-9)
    np.testing.assert_allclose(s["iri_m_per_km"][:5], indices.iri(measured, segment_m=100.0).iri_m_per_km,
                               rtol=1e-9)
    out2 = tmp_path / "b"
    code, stdout, err = cli("assess", MEASURED, "--units", "m", "--speeds", "80", "--no-plots", "--bump-criteria",
                            "none", "--iri-method", "exact", "--out", out2)
    assert code == 0, err
    s2 = load_sections(out2)
    assert np.isnan(s2["bbi_max"]).all() and "Boeing bump (BBI)" not in json.loads(
        (out2 / "summary.json").read_text())["criteria"]["limits"]
    assert "IRI method exact" in stdout and "no BBI (--bump-criteria none)" in stdout
    np.testing.assert_allclose(s2["iri_m_per_km"][:5],
                               indices.iri(measured, segment_m=100.0, method="exact").iri_m_per_km, rtol=1e-9)
    assert np.max(np.abs(s2["iri_m_per_km"][:5] / s["iri_m_per_km"][:5] - 1)) > 1e-3  # the methods differ


def test_profile_iri_method_option_and_console(cli, tmp_path, measured):
    for method in ("astm", "exact"):
        out = tmp_path / method
        code, stdout, err = cli("profile", "iri", MEASURED, "--units", "m", "--segment-m", "20", "--iri-method",
                                method, "--out", out)
        assert code == 0, err
        data = np.array(_rows(out / "iri.csv")[1:], dtype=float)
        np.testing.assert_allclose(data[:, 3], indices.iri(measured, segment_m=20.0, method=method).segments()[2],
                                   rtol=1e-9)
        summary = json.loads((out / "summary.json").read_text())
        assert summary["method"] == method and f"IRI method {method}" in summary["definition"]
        assert summary["definition"] in stdout and "stations: the file's, 2177 at 0.25 m" in stdout


def test_assess_report_lists_the_chosen_criteria_with_their_sources(cli, tmp_path):
    """Issue 20 part 3: report.md names the set chosen and every criterion with its limit and public
    source; the construction set carries the note that in-service runways fail it; the console says which."""
    from mbs.studies.criteria import CONSTRUCTION_NOTE, CRITERION_SOURCE_PSA

    out = tmp_path / "s"
    code, stdout, err = cli("assess", MEASURED, "--units", "m", "--speeds", "80", "--no-plots", "--iri-limit", "4",
                            "--out", out)
    assert code == 0, err
    report = (out / "report.md").read_text()
    assert "Criteria chosen: the in-service set" in report and CONSTRUCTION_NOTE not in report
    assert f"| PSA 0.4 g | 0.4 g | {CRITERION_SOURCE_PSA} |" in report
    assert f"| Boeing bump (BBI) | 1 - | {indices.BOEING_CURVE_SOURCE} |" in report
    assert "| IRI | 4 m/km | user (--iri-limit) |" in report
    assert "Reported, not judged (not chosen): ICAO 3 m straightedge, FAA 12 ft straightedge." in report
    assert "criteria: in-service (Boeing bump (BBI) <= 1 -, PSA 0.4 g <= 0.4 g, CGA 0.4 g <= 0.4 g, IRI <= 4 m/km)" \
        in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["criteria"]["applied"]) == {"Boeing bump (BBI)", "PSA 0.4 g", "CGA 0.4 g", "IRI"}
    out = tmp_path / "c"
    code, stdout, err = cli("assess", MEASURED, "--units", "m", "--speeds", "80", "--no-plots", "--criteria",
                            "construction", "--out", out)
    assert code == 0, err
    report = (out / "report.md").read_text()
    assert "Criteria chosen: the construction set" in report and CONSTRUCTION_NOTE in report
    src = indices.STRAIGHTEDGE_PRESETS["icao"].source
    assert f"| ICAO 3 m straightedge | 3 mm | {src} |" in report
    assert "tolerances for new surfaces, which almost every in-service runway fails" in stdout
    s = load_sections(out)
    assert set(s["governing_criterion"]) <= {"ICAO 3 m straightedge", "FAA 12 ft straightedge"}


def test_assess_png_curves_keep_every_pixel_columns_extremes():
    """Issue 20 part 6: at 0.05 m (60 001 stations for 3 km) assess.png draws each curve through the smallest
    and largest value of each of PLOT_COLUMNS bins, in station order: every bin's extremes, at their own
    stations, survive; a short record is drawn whole."""
    from mbs.plots.assess import PLOT_COLUMNS, _thin, _thin_band

    rng = np.random.default_rng(2)
    x = 0.05 * np.arange(60001)
    y = rng.normal(size=x.size)
    y[1234] = np.nan
    xt, yt = _thin(x, y)
    assert xt.size < 2 * PLOT_COLUMNS + 30 and np.all(np.diff(xt) > 0)
    m = x.size // PLOT_COLUMNS
    for b in (0, 41, 1999):
        sl = slice(b * m, (b + 1) * m)
        inside = (xt >= x[sl][0]) & (xt <= x[sl][-1])
        assert np.nanmax(yt[inside]) == np.nanmax(y[sl]) and np.nanmin(yt[inside]) == np.nanmin(y[sl])
        k = np.nanargmax(y[sl])
        assert x[sl][k] in xt
    assert np.array_equal(_thin(x[:5000], y[:5000])[1], y[:5000], equal_nan=True)
    xb, lo, hi = _thin_band(x, y - 1, y + 1)
    assert np.nanmin(lo) == np.nanmin(y - 1) and np.nanmax(hi) == np.nanmax(y + 1)


# --- a survey (issue 20 part 4) ----------------------------------------------------------------------------
SURVEY_OFFSETS = [-4.5, -1.5, 1.5, 4.5]


def _survey_lines(length=400.0):
    """Four smooth lines on 0..length m every 0.25 m, a 60 mm x 10 m 1-cos bump at 250-260 m on the third."""
    rng = np.random.default_rng(7)
    x = np.arange(0.0, length + 0.125, 0.25)
    z = np.cumsum(rng.normal(0.0, 2e-4, (4, x.size)), axis=1)
    u = (x - 250.0) / 10.0
    z[2] += np.where((u >= 0) & (u <= 1), 0.03 * (1 - np.cos(2 * np.pi * u)), 0.0)
    return x, z


def _save(path, x, *cols):
    np.savetxt(path, np.column_stack([x, *cols]), fmt="%.6f")
    return path


def test_assess_survey_as_columns_or_as_files_some_reversed_gives_the_same_map(cli, tmp_path):
    """The same four lines given (a) as one four-column file and (b) as a two-column file, the third line in
    two overlapping pieces of which one runs toward the threshold (stations decreasing) and the fourth line
    counted from its start at 400 m toward the threshold (reverse:400): identical section x line maps, the
    bump's line L3 governs 200-300 m and ranks it first."""
    x, z = _survey_lines()
    one = _save(tmp_path / "all.txt", x, *z)
    k = int(np.searchsorted(x, 220.0))
    files = [_save(tmp_path / "l12.txt", x, z[0], z[1]),
             _save(tmp_path / "l3a.txt", x[:k + 40], z[2][:k + 40]),
             _save(tmp_path / "l3b_rev.txt", x[k:][::-1], z[2][k:][::-1]),
             _save(tmp_path / "l4_rev.txt", 400.0 - x[::-1], z[3][::-1])]
    offsets = [f"{v:g}" for v in SURVEY_OFFSETS]  # negative numbers as separate words (or --offsets=-4.5,...)
    code, out_a, err = cli("assess", one, "--units", "m", "--offsets", *offsets, "--speeds", "80", "--out",
                           tmp_path / "a")
    assert code == 0, err
    code, out_b, err = cli("assess", *files, "--units", "m", "--offsets=-4.5,-1.5,1.5,1.5,4.5", "--direction",
                           "forward", "forward", "reverse", "reverse:400", "--speeds", "80", "--no-plots", "--out",
                           tmp_path / "b")
    assert code == 0, err
    assert {p.name for p in (tmp_path / "a").iterdir()} == {"sections.csv", "lines.csv", "stations.csv", "report.md",
                                                            "summary.json", "assess.png", MANIFEST}
    from tests.conftest import assert_png
    assert_png(tmp_path / "a" / "assess.png")
    ma, mb = _rows(tmp_path / "a" / "lines.csv"), _rows(tmp_path / "b" / "lines.csv")
    assert ma == mb and len(ma) == 1 + 4 * 4
    sa, sb = load_sections(tmp_path / "a"), load_sections(tmp_path / "b")
    for col in ("iri_m_per_km", "bbi_max", "psa_peak_g", "governing_ratio"):
        np.testing.assert_array_equal(sa[col], sb[col])
    assert sa["worst_index_line"][2] == "L3" and sa["governing_line"][2] == "L3" and sa["bbi_max"][2] > 1.0
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["worst_sections"][0]["start_m"] == 200.0
    pieces = summary["survey"]["lines"][2]["pieces"]
    assert [p["direction"] for p in pieces] == ["forward", "reverse"] and summary["survey"]["notes"]
    # the console says how the aircraft was paired with the lines
    assert "P1 (pair): centreline at y = -1.5 m, left main on L1 (-4.5 m), right main on L3 (+1.5 m), nose on L2" in out_a
    assert "#1 200-300 m: governing Boeing bump (BBI) x" in out_b and "on L3" in out_b
    assert "L3 (+1.5 m): l3a.txt elevation1 forward (0-229.75 m); l3b_rev.txt elevation1 reverse (220-400 m)" in out_b


@pytest.mark.parametrize("argv, message", [
    (["--speeds", "80"], "2 profile files are a survey: give --offsets"),
    (["--offsets", "0"], "offsets: 1 given for 2 lines"),
    (["--offsets", "0,1", "--track", "1"], "--track: a survey assesses every line"),
    (["--offsets", "0,1", "--repair", "10:20"], "--repair applies to one profile line, not to a survey"),
    (["--offsets", "0,1", "--direction", "reverse"], "--direction: give one per file (2 files), got 1"),
    (["--offsets", "0,1", "--direction", "forward,sideways"], "direction: expected forward, reverse"),
    (["--offsets", "0,a"], "--offsets: expected comma-separated lateral offsets"),
])
def test_assess_survey_bad_input_is_exit_2_one_line(cli, tmp_path, argv, message):
    x, z = _survey_lines(320.0)
    f1, f2 = _save(tmp_path / "a.txt", x, z[0]), _save(tmp_path / "b.txt", x, z[1])
    before = folder_digest(tmp_path)
    code, _, err = cli("assess", f1, f2, "--units", "m", *argv, "--out", tmp_path / "out")
    assert code == 2 and message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert folder_digest(tmp_path) == before


def test_assess_survey_refuses_lines_at_another_spacing_naming_the_file(cli, tmp_path):
    x, z = _survey_lines(320.0)
    xf = np.arange(0.0, 320.0 + 0.025, 0.05)
    f1, f2 = _save(tmp_path / "a.txt", x, z[0]), _save(tmp_path / "fine.txt", xf, np.interp(xf, x, z[1]))
    code, _, err = cli("assess", f1, f2, "--units", "m", "--offsets", "-1", "1", "--out", tmp_path / "out")
    assert code == 2 and "fine.txt: stations every 0.05 m" in err and "a.txt every 0.25 m" in err, err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


def _one_cosine(x, x0, length, height):
    """SPEC section 18's 1-cosine bump z = (H/2)(1 - cos(2 pi (x - x0)/L)) on x0 <= x <= x0 + L [m]."""
    u = (x - x0) / length
    return np.where((u >= 0) & (u <= 1), 0.5 * height * (1 - np.cos(2 * np.pi * u)), 0.0)


def test_assess_in_service_ranks_a_bump_on_a_smooth_runway_first(cli, tmp_path):
    """Issue 20 part 3 on a smooth base: a level runway on the shipped profile's stations (478-1022 m at
    0.25 m) with a 4 cm x 10 m 1-cosine bump at 620 m. Under the in-service set at 120 km/h the bump's
    section 578-678 m ranks first and fails PSA 0.4 g: the other sections get no input of their own
    (their stations are level), so their responses are only the bump's decaying tail and must stay far
    below 0.4 g, whereas the bump excites the pilot station beyond it (0.46 g measured)."""
    x = np.arange(478.0, 1022.0 + 0.125, 0.25)
    path = tmp_path / "runway.txt"
    np.savetxt(path, np.column_stack([x, 583.0 + _one_cosine(x, 620.0, 10.0, 0.04)]), fmt="%.6f")
    out = tmp_path / "a"
    code, stdout, err = cli("assess", path, "--units", "m", "--speeds", "120", "--no-plots", "--out", out)
    assert code == 0, err
    worst = json.loads((out / "summary.json").read_text())["worst_sections"]
    assert (worst[0]["start_m"], worst[0]["end_m"]) == (578.0, 678.0)
    assert "PSA 0.4 g" in [f["criterion"] for f in worst[0]["fails"]]
    assert not any(w["fails"] for w in worst[1:])
    assert "#1 578-678 m: governing PSA 0.4 g" in stdout


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "issue 20 part 3 target NOT met, and not reachable by a principled change (measured 2026-12-18): on the "
    "shipped road profile the bump's section 578-678 m ranks 5th of 6 under in-service (PSA 0.68 g, BBI 1.15, "
    "CGA 0.43 g) behind 778-878 m (PSA 1.14 g) and 478-578 m (PSA 1.12 g, BBI 1.64); removing the three "
    "one-station spikes by hand and a 0.5 m tyre envelope together still leave 1.01 g and 0.91 g there, and "
    "BBI alone ranks 478-578 m first. See README, taxisim assess, the repair paragraph."))
def test_assess_bump_at_620_on_the_shipped_profile_ranks_first_in_service(cli, tmp_path, measured):
    """Issue 20 part 3 as written: the shipped profile plus a 4 cm x 10 m 1-cosine bump at 620 m; the bump's
    section must rank first under the in-service criteria (--takeoff --landing). Strict xfail: it fails
    today for the reasons in the marker, and turns into a failure the day it passes."""
    path = tmp_path / "bump.txt"
    np.savetxt(path, np.column_stack([measured.x, measured.tracks[0] + _one_cosine(measured.x, 620.0, 10.0, 0.04)]),
               fmt="%.6f")
    out = tmp_path / "a"
    code, _, err = cli("assess", path, "--units", "m", "--takeoff", "--landing", "--no-plots", "--out", out)
    assert code == 0, err
    worst = json.loads((out / "summary.json").read_text())["worst_sections"][0]
    assert (worst["start_m"], worst["end_m"]) == (578.0, 678.0)
