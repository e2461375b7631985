"""User-facing definitions pinned by inputs whose answer is derived by hand here (issue 26).

A mutation audit found definitions that no test pinned: the ISO 2631 MTVV window, which criterion governs
a runway section and the direction of the ranking, where a straightedge exceedance is reported and whether
the last placement counts, the file modes and the edit check of the output folder, the ERD header fields,
and the criteria of ``taxisim reproduce``. Each test below builds its input, derives the expected number
in the test (never from the code under test) and fails on the wrong change listed for it in
bench/mutations.py. The assess tests run one short replay (a 300 m profile at 40 km/h) and come last.
"""
from __future__ import annotations

import math
import os
import stat
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from mbs.cli.common import UsageError
from mbs.cli.output import MANIFEST, check_out_folder, claim_folder, read_manifest, safe_file, safe_output
from mbs.studies import assess as A
from mbs.studies import reproduce as rp
from profiles import indices
from profiles.profile_io import Profile, read_erd, read_profile
from psd_reference.comfort import mtvv_of_weighted, ride_comfort, running_rms, wk
from tests.conftest import folder_digest

RESPONSES = ("CGA", "PSA", "NGDLC", "MGDLC")


# --- 1. ISO 2631-1 MTVV: the largest running rms over 1 s (SPEC section 13) -----------------------------------
def burst(fs=400.0, amplitude=2.0, freq=4.0, start_s=3.0, length_s=0.5, record_s=10.0):
    """A weighted record a_w(t): zero except a ``length_s`` burst of a sine of whole periods.

    By hand (fs = 400 Hz, 4 Hz, 0.5 s): the burst is 200 samples holding 2 whole periods, so sum(a_w^2) =
    200 A^2 / 2 = 100 A^2 exactly (sum of cos(2 pi 8 k / 400) over 4 whole periods is 0) and its mean is 0.
    A 1 s window (400 samples) holding the whole burst has mean square 100 A^2 / 400 = A^2 / 4: MTVV = A/2.
    A 0.5 s window would give A/sqrt(2), a 2 s window A/(2 sqrt(2)).
    """
    t = np.arange(round(record_s * fs)) / fs
    on = (t >= start_s - 1e-12) & (t < start_s + length_s - 1e-12)
    return t, np.where(on, amplitude * np.sin(2 * np.pi * freq * (t - start_s)), 0.0)


def test_mtvv_running_rms_window_is_one_second():
    fs, amplitude = 400.0, 2.0
    t, aw = burst(fs, amplitude)
    rr = running_rms(aw, fs)  # default integration time: SPEC's 1 s
    assert rr.size == t.size - 400 + 1  # one value per full window of N = 1 s x 400 Hz samples
    assert mtvv_of_weighted(aw, fs) == pytest.approx(amplitude / 2, rel=1e-12)
    # where the window holds the whole burst the running rms is A/2; 0.25 s into the burst it is A/(2 sqrt 2)
    # (the window's last sample n ends a window from n - 399 to n; the first 100 burst samples: 50 A^2 / 400)
    k_full = round(3.5 * fs) - 1 - (400 - 1)  # the window ending with the burst's last sample
    assert rr[k_full] == pytest.approx(amplitude / 2, rel=1e-12)
    k_quarter = round(3.25 * fs) - 1 - (400 - 1)
    assert rr[k_quarter] == pytest.approx(amplitude / (2 * math.sqrt(2)), rel=1e-12)


def test_ride_comfort_mtvv_of_a_raw_record_is_the_one_second_value():
    """The whole user path: a raw record whose Wk-weighted version (FFT weighting, exact on the DFT bins)
    is the burst above. Its raw spectrum is the burst's divided by Wk bin by bin (Wk(0) = 0: the burst's
    mean is 0), so ride_comfort must weight it back and report MTVV = A/2 over 1 s."""
    fs, amplitude = 400.0, 2.0
    t, aw = burst(fs, amplitude)
    freq = np.fft.rfftfreq(t.size, 1.0 / fs)
    spec = np.fft.rfft(aw)
    raw = np.fft.irfft(np.where(freq > 0, spec / np.where(freq > 0, wk(freq), 1.0), 0.0), n=t.size)
    res = ride_comfort(raw, fs, method="fft")
    assert res.mtvv_m_per_s2 == pytest.approx(amplitude / 2, rel=1e-9)
    # the weighted rms over the 10 s record: sqrt(100 A^2 / 4000)
    assert res.weighted_rms_m_per_s2 == pytest.approx(math.sqrt(100 * amplitude**2 / 4000), rel=1e-9)


def test_run_ride_indices_use_the_one_second_window(monkeypatch):
    """mbs.statistics.ride_indices (taxisim run's ride.json) on the burst, the weighting set aside (the
    identity) so that the indices' own definitions show: MTVV = A/2 over 1 s, a_w = sqrt(100 A^2 / 4000)
    over the 10 s, VDV = (sum a_w^4 / fs)^(1/4) = (75 A^4 / 400)^(1/4) (sum of sin^4 over 200 samples of 2
    whole periods = 200 x 3/8); a record shorter than the 1 s window has no MTVV."""
    from mbs.statistics import ride_indices
    from psd_reference import comfort

    monkeypatch.setattr(comfort, "weight_signal", lambda a, fs, method="iir", sosfilt=None: np.asarray(a, dtype=float))
    fs, amplitude = 400.0, 2.0
    _, aw = burst(fs, amplitude)
    out = ride_indices(aw, fs, slice(None))
    assert out["mtvv"] == pytest.approx(amplitude / 2, rel=1e-12)
    assert out["aw"] == pytest.approx(math.sqrt(100 * amplitude**2 / 4000), rel=1e-12)
    assert out["vdv"] == pytest.approx((75 * amplitude**4 / 400) ** 0.25, rel=1e-12)
    assert ride_indices(aw, fs, slice(1200, 1200 + 399))["mtvv"] is None  # 399 samples < 1 s
    assert ride_indices(aw, fs, slice(1200, 1200 + 400))["mtvv"] == pytest.approx(amplitude / 2, rel=1e-12)


# --- 2. straightedge placements (profiles.indices.straightedge) --------------------------------------------------
def end_dip_profile(depth=0.006):
    """0-10 m every 0.25 m, level except a V dip from 7 m to 10 m with its bottom (-depth) at 8.5 m.

    Under a 3 m rolling straightedge starting at s (5.5 <= s <= 7), the chord runs from z(s) = 0 to z(s + 3)
    = -depth (7 - s) / 1.5 and the largest gap is at the bottom, 8.5 m: depth (1 - (7 - s)(8.5 - s) / 4.5).
    s = 7 (the last placement, ending at the profile's end): depth; s = 6.75: 0.90278 depth; s = 6.5:
    0.77778 depth. The worst placement is the last one.
    """
    x = np.arange(0.0, 10.0 + 0.125, 0.25)
    return x, -depth * np.clip(1.0 - np.abs(x - 8.5) / 1.5, 0.0, None)


def test_straightedge_keeps_the_last_placement_and_reports_the_deviations_station():
    depth = 0.006
    x, z = end_dip_profile(depth)
    res = indices.straightedge(x, z, preset="icao", mode="rolling", limit_m=0.8 * depth)
    # one placement per station x_i with x_i + 3 m within the profile: 0, 0.25, ..., 7.0 m
    assert res.start_m.size == 29 and res.start_m[-1] == pytest.approx(7.0, abs=1e-12)
    def gap(s):
        return depth * (1.0 - (7.0 - s) * (8.5 - s) / 4.5)
    np.testing.assert_allclose(res.deviation_m[-3:], [gap(6.5), gap(6.75), gap(7.0)], rtol=1e-12)
    np.testing.assert_allclose(res.location_m[-3:], 8.5, atol=1e-12)
    assert res.max_deviation_m == pytest.approx(depth, rel=1e-12)
    assert res.as_dict()["max_at_m"] == pytest.approx(8.5, abs=1e-12)
    # above 0.8 depth: the placements at 6.75 and 7.0 m (6.5 m gives 0.778 depth): one run, from the start
    # of its first placement to the end of its last, its largest deviation at the bottom of the dip
    assert len(res.exceedances) == 1
    e = res.exceedances[0]
    assert (e.start_m, e.end_m) == pytest.approx((6.75, 10.0), abs=1e-12)
    assert e.max_deviation_m == pytest.approx(depth, rel=1e-12)
    assert e.location_m == pytest.approx(8.5, abs=1e-12)  # the deviation's station, not the run's 6.75 m


def test_straightedge_exceedance_location_is_where_the_deviation_is_in_a_long_run():
    """A 9 mm V dip 1 m wide (20-21 m) in a level 40 m profile: every 3 m placement holding the whole dip
    (starts 18.0-20.0 m) has the full 9 mm at 20.5 m. Rolling, one end in the dip: the placement from 17.75 m
    has its chord at -4.5 mm x 2.75/3 at 20.5 m, a 4.875 mm gap, still above 3 mm. The run starts before
    18 m and ends after 23 m; its location is 20.5 m, where the deviation is, not the run's start."""
    x = np.arange(0.0, 40.0 + 0.125, 0.25)
    z = -0.009 * np.clip(1.0 - np.abs(x - 20.5) / 0.5, 0.0, None)
    res = indices.straightedge(x, z, preset="icao", mode="rolling")
    assert len(res.exceedances) == 1
    e = res.exceedances[0]
    assert e.max_deviation_m == pytest.approx(0.009, rel=1e-12) and e.location_m == pytest.approx(20.5, abs=1e-12)
    assert e.start_m <= 17.75 + 1e-12 and e.end_m > 23.0


# --- 3. ERD header fields (profiles.profile_io.read_erd) -----------------------------------------------------
PROVAL_ERD = """ERDFILEV2.00
      2,      9,      1,      1,      4,       0.5000,   1250.0000,
TITLE   ProVAL export, left and right wheel paths
SHORTNAM Left    Right
UNITSNAM in      in
XUNITS  ft
SCALFACT 0.01    0.02
END
"""
RAW_COUNTS = ((0, 0), (12, -3), (25, -7), (31, 4), (18, 11), (-6, 9), (-22, 0), (-30, -8), (-11, -15))


def test_erd_first_station_increment_and_scale_factor(tmp_path):
    """Line 2: 2 channels, 9 scans, increment 0.5 (6th), first station 1250 (7th), in XUNITS ft; elevations
    are the counts times SCALFACT in UNITSNAM in. By hand: station k = (1250 + 0.5 k) x 0.3048 m, i.e.
    381.0 m, 381.1524 m, ...; left = count x 0.01 x 0.0254 m, right = count x 0.02 x 0.0254 m."""
    path = tmp_path / "proval.erd"
    path.write_text(PROVAL_ERD + "\n".join(f"{a:5d},{b:5d}" for a, b in RAW_COUNTS) + "\n")
    for p in (read_erd(path), read_profile(path)):
        k = np.arange(9)
        np.testing.assert_allclose(p.x, (1250.0 + 0.5 * k) * 0.3048, rtol=0, atol=1e-9)
        assert p.x[0] == pytest.approx(381.0, abs=1e-9) and p.dx == pytest.approx(0.1524, abs=1e-12)
        counts = np.array(RAW_COUNTS, dtype=float)
        np.testing.assert_allclose(p.tracks[0], counts[:, 0] * 0.01 * 0.0254, rtol=0, atol=1e-12)
        np.testing.assert_allclose(p.tracks[1], counts[:, 1] * 0.02 * 0.0254, rtol=0, atol=1e-12)
        assert p.provenance["columns"] == ["Left", "Right"]
        assert (p.provenance["distance_unit"], p.provenance["elevation_unit"]) == ("ft", "in")


# --- 4. output folder and file modes, and the edit check (mbs.cli.output, SPEC section 14) ---------------------
def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002], ids=["umask022", "umask077", "umask002"])
def test_every_writer_follows_the_users_umask(tmp_path, umask):
    """Folders 0777 & ~umask, files 0666 & ~umask (0755/0644 at 022, 0700/0600 at 077, 0775/0664 at 002),
    for safe_output's folders (new parents included), its files and manifest, safe_file's file and parent,
    and claim_folder's folder and manifest."""
    dir_mode, file_mode = 0o777 & ~umask, 0o666 & ~umask
    old = os.umask(umask)
    try:
        with safe_output(tmp_path / "new" / "result", "test") as staging:
            (staging / "table.csv").write_text("a,b\n1,2\n")
        with safe_file(tmp_path / "one" / "profile.csv") as tmp:
            Path(tmp).write_text("x,z\n0,0\n")
        with safe_file(tmp_path / "one" / "profile.csv", force=True) as tmp:  # replacing a file: same rule
            Path(tmp).write_text("x,z\n0,1\n")
        claim_folder(tmp_path / "study", "test", keep=("samples.jsonl",))
    finally:
        os.umask(old)
    for d in ("new", "new/result", "one", "study"):
        assert _mode(tmp_path / d) == dir_mode, (d, oct(_mode(tmp_path / d)))
    for f in ("new/result/table.csv", f"new/result/{MANIFEST}", "one/profile.csv", f"study/{MANIFEST}"):
        assert _mode(tmp_path / f) == file_mode, (f, oct(_mode(tmp_path / f)))
    assert sorted(p.name for p in (tmp_path / "new" / "result").iterdir()) == sorted(["table.csv", MANIFEST])


def _same_size_edit(path: Path) -> bytes:
    old = path.read_bytes()
    new = old.replace(b"1", b"7")
    assert len(new) == len(old) and new != old
    path.write_bytes(new)
    return new


def test_an_edit_in_place_keeping_the_size_is_the_users(tmp_path):
    """The manifest's SHA-256 decides, not the size: an edited taxisim file of the same size is the user's.
    Refused without --force (nothing touched); with --force it is neither overwritten nor removed."""
    out = tmp_path / "o"
    with safe_output(out, "test") as staging:
        (staging / "summary.json").write_text('{"a": 1}\n')
        (staging / "psd.csv").write_text("f,psd\n1,2\n")
    mine = _same_size_edit(out / "summary.json")
    before = folder_digest(tmp_path)
    with pytest.raises(UsageError, match=r"holds files taxisim did not write \(summary\.json\)"):
        check_out_folder(out)
    with (pytest.raises(UsageError, match=r"holds files taxisim did not write \(summary\.json\)"),
          safe_output(out, "test") as staging):
        (staging / "summary.json").write_text("new")
    assert folder_digest(tmp_path) == before
    # --force: a result with another name goes beside it; the unchanged old psd.csv (taxisim's) goes, the
    # edited summary.json (the user's now) stays; the same name again is refused
    with safe_output(out, "test", force=True) as staging:
        (staging / "other.csv").write_text("x\n")
    assert (out / "summary.json").read_bytes() == mine and not (out / "psd.csv").exists()
    assert set(read_manifest(out)["files"]) == {"other.csv"}
    with pytest.raises(UsageError, match="never overwrites a user's file"), safe_output(out, "test", force=True) as st:
        (st / "summary.json").write_text("new")
    assert (out / "summary.json").read_bytes() == mine


def test_an_edit_keeping_the_size_during_a_run_is_kept_at_commit(tmp_path):
    out = tmp_path / "o"
    with safe_output(out, "test") as staging:
        (staging / "summary.json").write_text('{"a": 1}\n')
    with pytest.raises(UsageError, match="summary.json"), safe_output(out, "test") as staging:
        mine = _same_size_edit(out / "summary.json")  # the user edits it while the command runs
        (staging / "summary.json").write_text('{"a": 2}\n')
    assert (out / "summary.json").read_bytes() == mine


# --- 5. reproduce criteria (mbs.studies.reproduce), each passed and failed by a small margin ------------------------
class FakeMC:
    """What the Monte Carlo findings read of a study: a {group: {response: CoV}} table, and for S5b the
    Ms/NGDLC CoV with its standard error (and the samples, for the what-if that explains a failure)."""

    def __init__(self, table, cov_ms_ngdlc=0.113, stderr=0.01, samples=1000):
        self.table = {g: dict(row) for g, row in table.items()}
        self.cases = tuple(self.table)
        self.responses = RESPONSES
        self.cov = np.array([[self.table[g][r] for r in RESPONSES] for g in self.cases])
        self.cov[self.cases.index("Ms"), RESPONSES.index("NGDLC")] = cov_ms_ngdlc
        self.table["Ms"]["NGDLC"] = cov_ms_ngdlc
        self.cov_stderr = np.full_like(self.cov, stderr)
        self.study = SimpleNamespace(samples=samples)
        rng = np.random.default_rng(0)
        self.factors = {"Ms": {"Ms": 1.0 + 0.05 * rng.standard_normal(samples)}}
        self.variance = 1.0 + 0.1 * rng.random((len(self.cases), samples, len(RESPONSES)))

    def cov_table(self):
        return {g: dict(row) for g, row in self.table.items()}


def base_table():
    """Every group 0.01 for every response, except what makes each statement hold with a margin of a few %
    (the tests below move one number across its criterion)."""
    t = {g: {r: 0.01 for r in RESPONSES} for g in rp.SINGLE_GROUPS}
    t["Ms"] = {r: 0.20 for r in RESPONSES}
    t["Ip"] = {"CGA": 0.03, "PSA": 0.06, "NGDLC": 0.04, "MGDLC": 0.02}
    t["Cn"] = {"CGA": 0.05, "PSA": 0.09, "NGDLC": 0.08, "MGDLC": 0.06}
    t["Cmain"] = {"CGA": 0.09, "PSA": 0.05, "NGDLC": 0.06, "MGDLC": 0.08}
    t["Kn"] = {r: 0.04 for r in RESPONSES}
    t["Kmain"] = {r: 0.04 for r in RESPONSES}
    t["kn"] = {r: 0.04 for r in RESPONSES}
    t["kmain"] = {r: 0.05 for r in RESPONSES}
    t["cn"] = {r: 0.02 for r in RESPONSES}
    t["cmain"] = {r: 0.02 for r in RESPONSES}
    return t


def scatter(table, **kw):
    return rp.ParameterScatter(pem=FakeMC(table, **kw), nonlinear=FakeMC(table, **kw))


def verdicts(table, **kw):
    sc = scatter(table, **kw)
    return {f.statement.key: f.holds for f in (
        rp.finding_ms_largest(sc, None), rp.finding_ngdlc_cov(sc, None), rp.finding_ip_psa(sc),
        rp.finding_strut_damping(sc), rp.finding_strut_targets(sc), rp.finding_tyre_damping(sc, None),
        rp.finding_main_tyre(sc, None))}


def test_monte_carlo_criteria_hold_on_the_base_table():
    assert verdicts(base_table()) == {k: True for k in ("S5a", "S5b", "S6", "S7", "S8", "S9", "S10")}


@pytest.mark.parametrize("key, group, response, value, holds", [
    # S6: Ip: PSA the largest CoV of the four and > 0.05
    ("S6", "Ip", "PSA", 0.0505, True), ("S6", "Ip", "PSA", 0.0495, False),
    ("S6", "Ip", "NGDLC", 0.0606, False),  # PSA (0.06) no longer the largest
    # S7, every response: max(Cn, Cmain) > max(Kn, Kmain) (0.04); CGA's max damping is Cmain 0.09
    ("S7", "Kmain", "CGA", 0.0891, True), ("S7", "Kmain", "CGA", 0.0909, False),
    ("S7", "Kn", "MGDLC", 0.0792, True), ("S7", "Kn", "MGDLC", 0.0808, False),
    # S8: the two largest of Cn are PSA, NGDLC (0.09, 0.08); of Cmain CGA, MGDLC (0.09, 0.08)
    ("S8", "Cn", "MGDLC", 0.0792, True), ("S8", "Cn", "MGDLC", 0.0808, False),
    ("S8", "Cmain", "NGDLC", 0.0808, False),
    # S9, every response: max(cn, cmain) <= 0.5 max(kn, kmain) = 0.5 x 0.05
    ("S9", "cn", "NGDLC", 0.02475, True), ("S9", "cn", "NGDLC", 0.02525, False),
    ("S9", "cmain", "CGA", 0.02525, False),
])
def test_a_monte_carlo_criterion_by_a_small_margin(key, group, response, value, holds):
    table = base_table()
    table[group][response] = value
    assert verdicts(table)[key] is holds


@pytest.mark.parametrize("value, verdict", [(0.198, "reproduced"), (0.202, "partly")])
def test_S5a_ms_has_the_largest_cov_per_response(value, verdict):
    """S5a per response (issue 25: three-valued): Ms (0.20) the largest of the single groups; Kn's PSA CoV
    just above it makes S5a hold for three responses of four: partly, naming PSA as the one that fails."""
    table = base_table()
    table["Kn"]["PSA"] = value
    f = rp.finding_ms_largest(scatter(table), None)
    assert f.verdict == verdict
    assert f.parts == {"CGA": True, "PSA": value < 0.2, "NGDLC": True, "MGDLC": True}
    if verdict == "partly":
        assert f.verdict_text == "partly (holds for CGA, NGDLC, MGDLC; not for PSA)"
    for r in RESPONSES:
        table["Kn"][r] = 0.25
    assert rp.finding_ms_largest(scatter(table), None).verdict == "not reproduced"


@pytest.mark.parametrize("response, value, verdict", [
    ("CGA", 0.0495, "reproduced"), ("CGA", 0.0505, "not reproduced"),
    ("PSA", 0.0505, "reproduced"),  # PSA (a point at an ASSUMED position) is reported, not judged
    ("NGDLC", 0.0600, "reproduced")])
def test_S10_main_tyre_over_nose_tyre_for_the_fuselage_cga(response, value, verdict):
    """S10 (issue 25): CoV(kmain) (0.05) > CoV(kn) for CGA, the fuselage's response, only."""
    table = base_table()
    table["kn"][response] = value
    f = rp.finding_main_tyre(scatter(table), None)
    assert f.verdict == verdict and list(f.parts) == ["CGA"]
    assert "PSA" in f.measured and "not judged" in f.measured


def test_S5b_tolerance_is_three_sqrt2_standard_errors():
    """|CoV(Ms, NGDLC) - 0.113| <= 3 sqrt(2) x stderr: with stderr 0.01 the tolerance is 0.042426."""
    tol = 3.0 * math.sqrt(2.0) * 0.01
    for factor, holds in ((0.99, True), (1.01, False), (-0.99, True), (-1.01, False)):
        assert verdicts(base_table(), cov_ms_ngdlc=0.113 + factor * tol)["S5b"] is holds, factor
    f = rp.finding_ngdlc_cov(scatter(base_table(), cov_ms_ngdlc=0.12), None)
    assert f.values["tolerance"] == pytest.approx(tol, rel=1e-12)


class FakeEvo(SimpleNamespace):
    pass


def fake_rolls(landing_over_takeoff, window_over_takeoff=None):
    """Frozen-speed sigma(s) = 1 for the takeoff and ``landing_over_takeoff[response]`` for the landing (flat
    in s); ensemble windows likewise (variances the squares)."""
    window_over_takeoff = window_over_takeoff or landing_over_takeoff
    s = np.linspace(0.0, 2500.0, 26)
    speed = np.linspace(0.0, 70.0, 26)

    def evo(sig, v):
        return FakeEvo(s_m=s, speed_mps=v, sigma={k: np.full(s.size, sig[k]) for k in RESPONSES})

    def ens(ratio):
        n = 5
        var = {k: np.full(n, ratio[k] ** 2) for k in RESPONSES}
        return SimpleNamespace(mean=var, analysed=np.ones(n, bool), prediction=SimpleNamespace(variance=var),
                               meta={"analysis_range_m": [0.0, 2500.0]}, seeds=(1,))
    ones = {k: 1.0 for k in RESPONSES}
    return rp.RollResponses(evo={"takeoff": evo(ones, speed), "landing": evo(landing_over_takeoff, speed[::-1])},
                            ensembles={"takeoff": ens(ones), "landing": ens(window_over_takeoff)})


def test_S4_every_response_of_the_landing_exceeds_the_takeoff():
    """max sigma landing > max sigma takeoff for every response (the frozen maps), and the same for the
    nonlinear windows: 1.01 for all four holds; one response at 0.99 fails the statement."""
    up = {k: 1.01 for k in RESPONSES}
    f = rp.finding_landing_over_takeoff(fake_rolls(up), None)
    assert f.holds is True and f.nonlinear_holds is True
    for k in RESPONSES:
        one_down = dict(up, **{k: 0.99})
        f = rp.finding_landing_over_takeoff(fake_rolls(one_down, up), None)
        assert f.holds is False and f.nonlinear_holds is True, k
        assert f.verdict == "partly" and [r for r, ok in f.parts.items() if not ok] == [k]
        f = rp.finding_landing_over_takeoff(fake_rolls(up, one_down), None)
        assert f.holds is True and f.nonlinear_holds is False, k
    # "exceeds": equal is not enough
    f = rp.finding_landing_over_takeoff(fake_rolls(dict(up, PSA=1.0), dict(up, PSA=1.0)), None)
    assert f.holds is False and f.nonlinear_holds is False


def fake_takeoff_map(dip_factor, dip_s=1200.0, after=1.0):
    """A takeoff CGA map S(s, f) = a(s) g(f): g peaks at 1.5 Hz, a(s) = 1 before dip_s, ``after`` beyond it,
    a(dip_s) = 1/dip_factor. f_r = 1.5 Hz and S_r(s) is proportional to a(s): the dip is dip_factor deep
    before it and dip_factor x ``after`` deep after it."""
    s = np.arange(0.0, 2501.0, 50.0)
    freq = np.round(np.arange(0.5, 3.0001, 0.05), 10)
    g = 1.0 / (1.0 + ((freq - 1.5) / 0.2) ** 2)
    a = np.where(s > dip_s, after, 1.0)
    a[np.isclose(s, dip_s)] = 1.0 / dip_factor
    psd = {k: np.outer(a if k == "CGA" else np.ones(s.size), g) for k in RESPONSES}
    return FakeEvo(s_m=s, freq=freq, psd=psd, speed_mps=np.sqrt(2 * 1.04 * s))


@pytest.mark.parametrize("dip_factor, dip_s, after, holds", [
    (2.02, 1200.0, 1.0, True), (1.98, 1200.0, 1.0, False), (2.02, 1000.0, 1.0, True), (2.02, 1550.0, 1.0, False),
    (2.04, 1200.0, 0.99, True), (2.04, 1200.0, 0.97, False),  # x2.02 and x1.98 deep after the dip
])
def test_S3_a_dip_at_least_x2_deep_between_1000_and_1500_m(dip_factor, dip_s, after, holds):
    """S_r has a local minimum at s* in 1000-1500 m at least x2 below its maximum over [200 m, s*] and
    below its maximum over [s*, 2500 m]."""
    rolls = rp.RollResponses(evo={"takeoff": fake_takeoff_map(dip_factor, dip_s, after)}, ensembles={})
    f = rp.finding_takeoff_dip(rolls, None)
    assert f.values["f_r_hz"] == pytest.approx(1.5, abs=1e-9)
    assert f.holds is holds


def fake_spectra(asphalt, cement, freq, step_hz=2.78):
    """TaxiSpectra from ``{response: psd}`` per pavement on one grid: the PEM results, and the same PSDs as
    the nonlinear runs' Welch mean (one seed, dof 1e6: the chi-square band adds next to no prominence)."""
    def pem(psd):
        return SimpleNamespace(freq=freq, psd={("MGDLC_R" if k == "MGDLC" else k): v for k, v in psd.items()})
    welch = {p: {k: v[None, :] for k, v in psd.items()} for p, psd in zip(rp.PAVEMENTS, (asphalt, cement))}
    return rp.TaxiSpectra(speed_mps=100 / 3.6, pem={rp.PAVEMENTS[0]: pem(asphalt), rp.PAVEMENTS[1]: pem(cement)},
                          welch_freq=freq, welch_psd=welch, welch_dof=1e6, welch_rms={}, seeds=(1,),
                          duration_s=100.0, step_hz=step_hz)


def step_psd(freq, at_hz, factor, asphalt_per_step=1.0):
    """Cement: 1 below ``at_hz``, ``factor`` from there up; asphalt: ``asphalt_per_step`` ** k at the k-th
    0.01 Hz grid point (flat bases: the factors between adjacent points are exactly these)."""
    base = np.ones_like(freq)
    cement = np.where(freq >= at_hz - 1e-9, factor, 1.0) * base
    asphalt = base * asphalt_per_step ** np.arange(freq.size)
    return ({k: asphalt for k in RESPONSES}, {k: cement for k in RESPONSES})


@pytest.mark.parametrize("at_hz, factor, asphalt_per_step, holds", [
    (2.78, 1 / 2.02, 1.0, True), (2.78, 1 / 1.98, 1.0, False),
    (2.78, 2.02, 1.0, False), (2.78, 4.47, 1.0, False),  # a PSD that steps up does not "drop"
    (2.87, 1 / 2.02, 1.0, True),   # the fall from 2.86 to 2.87 Hz: its lower point is in 2.34-2.86 Hz
    (2.88, 1 / 2.02, 1.0, False),  # from 2.87 Hz: outside
    (2.78, 1 / 2.02, 1.099, True), (2.78, 1 / 2.02, 1.101, False),  # asphalt: < 10 % per 0.01 Hz step
])
def test_S2_a_x2_drop_within_10_percent_of_2_6_hz(at_hz, factor, asphalt_per_step, holds):
    """S2 (issue 25: "drops" is a direction): every response's cement PSD falls by >= x2, going up in
    frequency, between adjacent 0.01 Hz grid frequencies whose lower one lies in 2.34-2.86 Hz; asphalt
    changes by < 10 % per step there. The nonlinear column's band-mean ratio follows the same direction."""
    freq = np.round(np.arange(2.0, 3.5001, 0.01), 10)
    asphalt, cement = step_psd(freq, at_hz, factor, asphalt_per_step)
    f = rp.finding_cement_step(fake_spectra(asphalt, cement, freq))
    assert f.holds is holds and f.verdict == ("reproduced" if holds else "not reproduced")
    if factor > 1:  # the step up: the nonlinear column does not see a drop either
        assert f.nonlinear_verdict == "not reproduced"


def test_S2_partly_when_one_response_rises():
    freq = np.round(np.arange(2.0, 3.5001, 0.01), 10)
    asphalt, cement = step_psd(freq, 2.78, 1 / 3.0)
    cement["PSA"] = np.where(freq >= 2.78 - 1e-9, 3.0, 1.0)
    f = rp.finding_cement_step(fake_spectra(asphalt, cement, freq))
    assert f.verdict == "partly" and f.parts["PSA"] is False and f.parts["CGA"] is True


def two_peaks(freq, f1, f2):
    """Two Gaussian bumps x11 over a flat floor, centred on grid points f1 and f2: each a local maximum
    there, log10(11) = 1.04 decade prominent."""
    return 1.0 + 10.0 * np.exp(-(((freq - f1) / 0.1) ** 2)) + 10.0 * np.exp(-(((freq - f2) / 0.2) ** 2))


@pytest.mark.parametrize("cement_f1, holds", [(2.08, True), (2.09, False), (1.92, True), (1.91, False)])
def test_S1_peaks_pair_inside_each_others_half_power_band(cement_f1, holds):
    """S1 (issue 25): the peaks (>= 0.1 decade) of asphalt and cement pair one-to-one, each inside the other's
    half-power band. The 2 Hz bump 1 + 10 exp(-((f - 2)/0.1)^2) is above half its peak (5.5) within
    0.1 sqrt(ln(10/4.5)) = 0.0894 Hz of it: a cement peak at 2.08 Hz is the same peak, at 2.09 Hz not."""
    freq = np.round(np.arange(0.1, 12.0, 0.01), 10)
    asphalt = {k: two_peaks(freq, 2.0, 7.0) for k in RESPONSES}
    cement = {k: two_peaks(freq, cement_f1, 7.0) for k in RESPONSES}
    f = rp.finding_same_peaks(fake_spectra(asphalt, cement, freq, step_hz=10.0), None)
    assert f.values["PSA"]["asphalt_hz"] == pytest.approx([2.0, 7.0], abs=1e-9)
    assert f.holds is holds and f.verdict == ("reproduced" if holds else "not reproduced")


def test_S1_partly_and_a_peak_on_one_pavement_only():
    freq = np.round(np.arange(0.1, 12.0, 0.01), 10)
    asphalt = {k: two_peaks(freq, 2.0, 7.0) for k in RESPONSES}
    cement = dict(asphalt, PSA=two_peaks(freq, 2.3, 7.0))
    f = rp.finding_same_peaks(fake_spectra(asphalt, cement, freq, step_hz=10.0), None)
    assert f.verdict == "partly" and f.parts == {"CGA": True, "PSA": False, "NGDLC": True, "MGDLC": True}
    cement = dict(asphalt, CGA=1.0 + 10.0 * np.exp(-(((freq - 2.0) / 0.1) ** 2)))  # no 7 Hz peak on cement
    f = rp.finding_same_peaks(fake_spectra(asphalt, cement, freq, step_hz=10.0), None)
    assert f.parts["CGA"] is False and f.verdict == "partly"


# --- 6. assess: the governing criterion, the ranking, and the section of a straightedge deviation ----------------
def v_dip(x, centre, half_width, depth):
    return -depth * np.clip(1.0 - np.abs(x - centre) / half_width, 0.0, None)


@pytest.fixture(scope="module")
def three_sections():
    """0-300 m, level, every 0.25 m, three 100 m sections; a 10 m straightedge with a 4 mm limit is added.

    - section 0: a 4.5 mm V dip 1 m wide inside a 1.5 mm V dip 8 m wide, both with their bottom at 50.5 m.
      3 m straightedge centred on it (ends at 49-52 m, on the wide dip's flanks at -0.9375 mm): 4.5 + 1.5 -
      0.9375 = 5.0625 mm, ratio 5.0625/3 = 1.6875. 10 m straightedge (ends on the level): 6.0 mm, ratio
      6/4 = 1.5. The largest value is the 10 m straightedge's; the largest ratio, which governs, the ICAO's.
    - section 1: a 9 mm V dip 1 m wide from 100.0 to 101.0 m, just after the section's start: 9 mm under
      every straightedge: ICAO 3.0, 10 m 2.25, FAA 12 ft 9/6.35 = 1.417. Placements starting in section 0
      (98-100 m) hold it whole: it belongs to section 1 because the deviation is there.
    - section 2: an 8 mm V dip 8 m wide at 250 m (slope 2 mm/m): 3 m straightedge 1.5 x 2 = 3.0 mm (ratio
      1.0), 10 m straightedge 8 mm (ratio 2.0, governs).
    Ranking, worst first: section 1 (3.0), section 2 (2.0), section 0 (1.6875). At 40 km/h the replayed
    accelerations stay far below these ratios x 0.4 g (checked below, the premise of the derivation); a
    Boeing bump criterion, if applied, stays below too (at most 9 mm against the curve's 2.10 cm at 0.5 m).
    """
    x = np.arange(0.0, 300.0 + 0.125, 0.25)
    z = (v_dip(x, 50.5, 0.5, 0.0045) + v_dip(x, 50.5, 4.0, 0.0015) + v_dip(x, 100.5, 0.5, 0.009)
         + v_dip(x, 250.0, 4.0, 0.008))
    prof = Profile(x=x, tracks=z, y_offsets=[0.0], provenance={"source": "three hand-derived sections"})
    # the straightedges are judged: the construction set (issue 20 part 3 made in-service the default)
    return A.assess(prof, segment_m=100.0, speeds_kmh=[40], straightedge_user=(10.0, 0.004),
                    criteria="construction")


def _column_of(res, criterion):
    return res.criteria["limits"][criterion]["column"]


def test_assess_straightedge_deviation_belongs_to_the_section_where_it_is(three_sections):
    s = three_sections.sections
    assert np.asarray(s["start_m"]).tolist() == [0.0, 100.0, 200.0]
    np.testing.assert_allclose(s["straightedge_max_mm"], [5.0625, 9.0, 3.0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(s["straightedge_user_max_mm"], [6.0, 9.0, 8.0], rtol=0, atol=1e-9)
    # stations.csv: the 9 mm at the dip's bottom, 100.5 m; nothing at 97-100 m, where the placements holding
    # the dip start (the dip has level ground on both sides: every straightedge over it lies level)
    st = three_sections.stations
    x = np.asarray(st["station_m"])
    icao = np.nan_to_num(np.asarray(st["straightedge_icao_mm"], dtype=float))
    assert icao[np.isclose(x, 100.5)][0] == pytest.approx(9.0, abs=1e-9)
    assert np.all(icao[(x >= 97.0) & (x <= 100.0)] == 0.0)
    # FAA 12 ft: the whole narrow dip in sections 0 and 1 (9 mm); section 2 below 1.8288 m x 2 mm/m
    assert s["straightedge_faa_max_mm"][1] == pytest.approx(9.0, abs=1e-9)
    assert s["straightedge_faa_max_mm"][2] <= 1.8288 * 2.0 + 1e-9


def test_assess_governing_criterion_is_the_largest_value_over_limit(three_sections):
    res = three_sections
    s = res.sections
    # the premise: every response criterion is far below the straightedge ratios derived above
    for col in ("psa_peak_g", "cga_peak_g"):
        assert np.all(np.asarray(s[col]) / 0.4 < 1.0), (col, s[col])
    by_section = {r["section"]: r for r in res.ranking}
    expect = {0: ("straightedge_max_mm", 5.0625 / 3.0), 1: ("straightedge_max_mm", 9.0 / 3.0),
              2: ("straightedge_user_max_mm", 8.0 / 4.0)}
    for i, (column, ratio) in expect.items():
        gov = by_section[i]["governing"]
        assert _column_of(res, gov["criterion"]) == column, (i, gov)
        assert gov["ratio"] == pytest.approx(ratio, rel=1e-9) and by_section[i]["governing_ratio"] == gov["ratio"]
        assert s["governing_criterion"][i] == gov["criterion"]
        assert s["governing_ratio"][i] == pytest.approx(ratio, rel=1e-9)
    # whatever criteria apply (a bump curve among them, when one is given or shipped), the governing one is
    # the largest value / limit of the section's finite values
    for i, row in by_section.items():
        ratios = {c: float(s[spec["column"]][i]) / spec["limit"] for c, spec in res.criteria["limits"].items()
                  if c in res.criteria["applied"] and math.isfinite(float(s[spec["column"]][i]))}
        assert row["governing"]["criterion"] == max(ratios, key=ratios.get), (i, ratios)
    # section 0: the largest value (10 m straightedge, 6 mm) is not the governing criterion
    assert by_section[0]["governing"]["value"] < s["straightedge_user_max_mm"][0]
    # failures, largest ratio first: section 1 fails ICAO (3.0), the 10 m straightedge (2.25), FAA (1.417)
    fails = [(_column_of(res, f["criterion"]), round(f["ratio"], 9)) for f in by_section[1]["fails"]]
    assert fails[:3] == [("straightedge_max_mm", 3.0), ("straightedge_user_max_mm", 2.25),
                         ("straightedge_faa_max_mm", round(9.0 / 6.35, 9))]


def test_assess_ranking_is_worst_first(three_sections):
    ranking = three_sections.ranking
    assert [r["section"] for r in ranking] == [1, 2, 0]
    assert [r["rank"] for r in ranking] == [1, 2, 3]
    assert [r["section"] for r in three_sections.worst(2)] == [1, 2]
