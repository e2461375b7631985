"""Tests of mbs.studies.survey: the section x line map, the governing line, the aircraft on pairs of lines.

Expected values come from the test's construction (one line with a known bump in a known section, the
others smooth; offsets whose pairing is worked out by hand below) and from the single-line assessment of
the same line (mbs.studies.assess.assess, an independent reduction of the same indices).
"""
from __future__ import annotations

import numpy as np
import pytest

from mbs.studies import assess as A
from mbs.studies.survey import pair_lines, assess_survey
from profiles.profile_io import Profile
from profiles.survey import survey_from_profiles

DX = 0.25
OFFSETS = [-4.5, -1.5, 1.5, 4.5]
BUMP_LINE, BUMP_SECTION = 2, 2  # L3 (+1.5 m), 200-300 m


def survey_lines(length=400.0, seed=1, bump_line=BUMP_LINE):
    """Four smooth random-walk lines (2e-4 m steps: BBI about 0.06), a 60 mm x 10 m 1-cosine bump at
    250-260 m on ``bump_line`` (BBI 1.28 against the shipped curve)."""
    rng = np.random.default_rng(seed)
    x = np.arange(0.0, length + DX / 2, DX)
    out = []
    for k in range(len(OFFSETS)):
        z = np.cumsum(rng.normal(0.0, 2e-4, x.size))
        if k == bump_line:
            u = (x - 250.0) / 10.0
            z = z + np.where((u >= 0) & (u <= 1), 0.03 * (1 - np.cos(2 * np.pi * u)), 0.0)
        out.append(Profile(x=x, tracks=z, y_offsets=[OFFSETS[k]], provenance={"source": f"line {k}"}))
    return out


@pytest.fixture(scope="module")
def result():
    lines = survey_lines()
    return lines, assess_survey(survey_from_profiles(lines, OFFSETS), speeds_kmh=[80])


def test_pairing_matches_the_main_gear_track():
    # B737-800: a = b = 2.86 m, track 5.72 m; lines 3 m apart: (L1, L3) and (L2, L4) are 6.0 m apart, 0.28 m off
    p1, p2 = pair_lines(OFFSETS, 2.86, 2.86)
    # centre midway between the two mains' fits: ((-4.5 + 2.86) + (1.5 - 2.86)) / 2 = -1.5 m; nose on L2 there
    assert (p1.left, p1.right, p1.nose, p1.rule) == (0, 2, 1, "pair") and p1.centre_m == pytest.approx(-1.5)
    assert (p2.left, p2.right, p2.nose) == (1, 3, 2) and p2.centre_m == pytest.approx(1.5)
    assert p1.misfit_m["left"] == pytest.approx(-0.14) and p1.misfit_m["right"] == pytest.approx(0.14)
    assert p1.misfit_m["nose"] == pytest.approx(0.0)
    # an aircraft with a = 2, b = 3 on lines at -2, 0, +3: the mains exactly on L1 and L3, the nose on L2
    (p,) = pair_lines([-2.0, 0.0, 3.0], 2.0, 3.0)
    assert (p.left, p.right, p.nose, p.centre_m) == (0, 2, 1, 0.0)
    # the tolerance: 6 m apart is 0.28 m off 5.72 m: a pair within 0.5 m, not within 0.2 m
    assert pair_lines([-3.0, 3.0], 2.86, 2.86)[0].rule == "pair"
    (q,) = pair_lines([-3.0, 3.0], 2.86, 2.86, tolerance_m=0.2)
    assert q.rule == "nearest" and q.centre_m == 0.0 and (q.left, q.right) == (0, 1)
    # lines too close for any pair: the centreline, each gear on its nearest line, misfits stated
    (r,) = pair_lines([-1.0, 1.0], 2.86, 2.86)
    assert r.rule == "nearest" and (r.left, r.right) == (0, 1) and r.misfit_m["left"] == pytest.approx(1.86)


def test_the_bump_line_governs_its_section_and_ranks_first(result):
    lines, res = result
    s, lm = res.sections, res.line_map
    assert lm["bbi_max"].shape == (4, 4)
    # the bump's cell fails, every other cell passes
    assert lm["bbi_max"][BUMP_SECTION, BUMP_LINE] > 1.0
    others = np.ones((4, 4), bool)
    others[BUMP_SECTION, BUMP_LINE] = False
    assert np.all(lm["bbi_max"][others] < 0.3)
    assert s["worst_index_line"][BUMP_SECTION] == "L3" and s["bbi_max_line"][BUMP_SECTION] == "L3"
    top = res.ranking[0]
    assert top["section"] == BUMP_SECTION and top["governing"]["criterion"] == "Boeing bump (BBI)"
    assert top["governing_line"] == "L3" and any(f["run"] == "L3" for f in top["fails"])
    # the map's rows: exactly one governing line per section, the bump's for its section
    cols = res.map_columns()
    assert cols["governs"].sum() == 4
    k = np.flatnonzero((cols["section"] == BUMP_SECTION) & (cols["governs"] == 1))[0]
    assert cols["line"][k] == "L3" and cols["offset_m"][k] == 1.5


def test_a_line_of_the_survey_has_the_indices_it_has_alone(result):
    """The survey's map column of each line is the single-line assessment of that line (another reduction
    of the same indices: sections, bump grouping and IRI rows of mbs.studies.assess.assess)."""
    lines, res = result
    for j in (0, BUMP_LINE):
        alone = A.assess(lines[j], speeds_kmh=[80])
        for col in ("iri_m_per_km", "straightedge_max_mm", "straightedge_faa_max_mm", "bbi_max"):
            np.testing.assert_allclose(res.line_map[col][:, j], alone.sections[col], rtol=1e-12, err_msg=col)


def test_the_passes_ride_their_lines(result):
    """Pass P2 has its nose on the bump line L3 and P1 its right main: P2's PSA in the bump's section is the
    larger (PSA follows the nose, README), and each is the PSA of a three-track replay of those lines."""
    lines, res = result
    p1, p2 = res.passes
    assert (p1["left"], p1["right"], p1["nose"]) == ("L1", "L3", "L2")
    assert (p2["left"], p2["right"], p2["nose"]) == ("L2", "L4", "L3")
    psa = res.pass_peaks["psa_peak_g"]
    assert psa[BUMP_SECTION, 1] > psa[BUMP_SECTION, 0] > 2 * np.max(np.delete(psa[:, 0], BUMP_SECTION))
    # P2 alone: the same three lines as a (nose, right, left) profile through the single-line assessment
    x = lines[0].x
    three = Profile(x=x, tracks=np.vstack([lines[2].tracks[0], lines[3].tracks[0], lines[1].tracks[0]]),
                    y_offsets=[1.5, 4.5, -1.5])
    alone = A.assess(three, speeds_kmh=[80])
    np.testing.assert_allclose(psa[:, 1], alone.sections["psa_peak_g"], rtol=1e-9)
    assert res.sections["psa_peak_run"][BUMP_SECTION] == "P2:taxi-80kmh"


def test_without_index_criteria_the_governing_line_is_the_bump_line():
    lines = survey_lines(length=300.0)
    res = assess_survey(survey_from_profiles(lines, OFFSETS), speeds_kmh=[80], criteria="psa,cga")
    assert res.sections["worst_index_line"][BUMP_SECTION] == "L3"
    assert "no index criterion chosen" in res.profile_info["governing_line_rule"]


def test_two_workers_give_the_same_result(result):
    """The lines' indices and the passes' replays are independent tasks (mbs.studies.runner): the result
    does not depend on the number of worker processes."""
    lines, res = result
    two = assess_survey(survey_from_profiles(lines, OFFSETS), speeds_kmh=[80], workers=2)
    for key in ("bbi_max", "iri_m_per_km", "psa_peak_g", "cga_peak_g", "governing_ratio"):
        np.testing.assert_array_equal(two.sections[key], res.sections[key])
    assert two.sections["worst_index_line"] == res.sections["worst_index_line"]
    np.testing.assert_array_equal(two.line_map["ratio"], res.line_map["ratio"])


def test_each_main_rides_its_own_side(tmp_path):
    """An aircraft with a != b (left main 2.5 m, right main 3.2 m: a test file, not a real aircraft): roll
    couples into the PSA, so the pass's PSA is that of the replay with the right main on the right-hand line
    of its pair and differs from the one with the mains swapped."""
    from pathlib import Path

    from psd_reference.aircraft import load_aircraft

    src = (Path(__file__).parent / "data" / "toy-aircraft.toml").read_text()
    toml = tmp_path / "asym.toml"
    toml.write_text(src.replace("a = 2.86              # left", "a = 2.5               # left")
                    .replace("b = 2.86              # right", "b = 3.2               # right"))
    lines = survey_lines(length=300.0)
    res = assess_survey(survey_from_profiles(lines, OFFSETS), speeds_kmh=[80], aircraft=load_aircraft(toml))
    # pairs 6 m apart, 0.3 m off a + b = 5.7 m: centred at ((-1.5 + 2.5) + (4.5 - 3.2)) / 2 = +1.15 m (first:
    # nearer the runway centreline) and ((-4.5 + 2.5) + (1.5 - 3.2)) / 2 = -1.85 m
    assert [p["centre_m"] for p in res.passes] == pytest.approx([1.15, -1.85])
    p1 = res.passes[1]
    assert (p1["left"], p1["right"], p1["nose"]) == ("L1", "L3", "L2")
    x = lines[0].x

    def alone(nose, right, left):
        prof = Profile(x=x, tracks=np.vstack([lines[k].tracks[0] for k in (nose, right, left)]), y_offsets=[0, 1, -1])
        return A.assess(prof, speeds_kmh=[80], aircraft=load_aircraft(toml)).sections["psa_peak_g"]

    right_way, swapped = alone(1, 2, 0), alone(1, 0, 2)
    np.testing.assert_allclose(res.pass_peaks["psa_peak_g"][:, 1], right_way, rtol=1e-9)
    assert np.max(np.abs(swapped / right_way - 1)) > 1e-3
