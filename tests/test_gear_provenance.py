"""Gear laws record what they were calibrated from; stale laws are recalibrated on load (SPEC section 5)."""
import json

import numpy as np
import pytest

from profiles.psd_models import ScaledPSD, get_preset
from psd_reference.aircraft import DATA_DIR, MASS_CASES, ParameterError, load_aircraft
from psd_reference.statlin import (
    GearLawResolution,
    calibrate_gear_laws,
    calibration_aircraft,
    nonlinear_toml_section,
    resolve_gear_laws,
    statistical_linearisation,
)
from tests.canonical import SPEED_REF

ROAD = get_preset("asphalt-china")
SHIPPED = (DATA_DIR / "b737-800.toml").read_text()


def _copy(tmp_path, *edits, name="edited.toml", text=SHIPPED):
    """The shipped file with each (old, new) edit applied once (old must occur)."""
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / name
    path.write_text(text)
    return path


HALVED = (("Kn = 58027.0\n", "Kn = 29013.5\n"), ("Cn = 131500.0\n", "Cn = 65750.0\n"))


def _assert_reproduces_struts(ac, laws):
    """The calibration's defining property: at the reference condition, at the taxi mass, the statistical
    linearisation of the laws returns the aircraft's [strut] values."""
    taxi = calibration_aircraft(ac)
    res = statistical_linearisation(taxi, ROAD, SPEED_REF, laws=laws)
    np.testing.assert_allclose(res.K_eq, taxi.strut_stiffness, rtol=1e-6)
    np.testing.assert_allclose(res.C_eq, taxi.strut_damping, rtol=1e-6)


@pytest.mark.parametrize("case", MASS_CASES)
def test_shipped_file_runs_its_own_laws_at_every_mass_case(case):
    ac = load_aircraft(mass_case=case)
    res = resolve_gear_laws(ac)
    assert res.source == "file" and res.mismatch == {} and res.calibration_s == 0.0
    assert res.laws == (ac.nonlinear["nose"], ac.nonlinear["main"], ac.nonlinear["main"])
    assert calibration_aircraft(ac).Ms == 78472.0 and ac.mass_cases["taxi"] == 78472.0
    json.dumps(res.as_dict())


def test_halved_nose_strut_is_recalibrated(tmp_path):
    ac = load_aircraft(_copy(tmp_path, *HALVED), "takeoff")  # the laws are calibrated at the taxi mass
    res = resolve_gear_laws(ac)
    assert res.source == "recalibrated" and set(res.mismatch) == {"Kn", "Cn"}
    # (file value, what the file's laws linearise to: the Table 2 value they were calibrated to, rel. diff)
    assert res.mismatch["Kn"] == (29013.5, pytest.approx(58027.0, rel=1e-6), pytest.approx(0.5))
    assert set(res.changed) == {"Kn", "Cn"}  # and the record names them as changed since the calibration
    assert "[strut] Kn 58027 -> 29013.5, Cn 131500 -> 65750" in res.note and "edited.toml" in res.note
    assert res.laws[0].k1 < 0.5 * ac.nonlinear["nose"].k1  # the mains' laws move too: the gears are coupled
    _assert_reproduces_struts(ac, res.laws)
    assert res.calibrated_from["Kn"] == 29013.5 and res.calibrated_from["Ms"] == 78472.0


def test_written_recalibration_is_then_the_files(tmp_path):
    path = _copy(tmp_path, *HALVED)
    ac = load_aircraft(path)
    laws, stats = calibrate_gear_laws(ac, ROAD, SPEED_REF)
    from psd_reference.statlin import replace_nonlinear_section
    path.write_text(replace_nonlinear_section(path.read_text(), nonlinear_toml_section(laws, stats, "x")))
    res = resolve_gear_laws(load_aircraft(path, "landing"))
    assert res.source == "file" and res.laws[0] == laws["nose"]


def test_keep_file_laws_warns_with_the_size(tmp_path):
    ac = load_aircraft(_copy(tmp_path, *HALVED))
    res = resolve_gear_laws(ac, keep_file_laws=True)
    assert res.source == "file (kept, stale)" and res.calibration_s == 0.0
    assert res.laws == (ac.nonlinear["nose"], ac.nonlinear["main"], ac.nonlinear["main"])
    assert res.note.startswith("warning:")
    assert "[strut] Kn differs by 50 %" in res.note and "largest of 2: Kn, Cn" in res.note
    assert "[strut] Kn 29013.5 in the file vs 58027 from the laws" in res.note
    assert "[strut] Cn 65750 in the file vs 131500 from the laws" in res.note


def test_file_without_laws_is_calibrated(tmp_path):
    path = tmp_path / "bare.toml"
    path.write_text(SHIPPED[:SHIPPED.index("# --- generated")])
    ac = load_aircraft(path, "takeoff")
    assert ac.nonlinear is None
    res = resolve_gear_laws(ac, keep_file_laws=True)  # nothing to keep
    assert res.source == "calibrated (file has none)" and "bare.toml has no [nonlinear]" in res.note
    assert "xc 0.1 m, Ce/Cc 2" in res.note
    _assert_reproduces_struts(ac, res.laws)
    shipped = load_aircraft()  # the same calibration as the shipped laws
    for law, ref in zip(res.laws, (shipped.nonlinear["nose"], shipped.nonlinear["main"])):
        for f in ("k1", "k2", "k3", "Cc", "Ce"):
            assert getattr(law, f) == pytest.approx(getattr(ref, f), rel=1e-9)


def test_laws_without_provenance_are_recalibrated(tmp_path):
    path = tmp_path / "old.toml"
    path.write_text(SHIPPED[:SHIPPED.index("# what the laws above")].replace("Kn = 58027.0\n", "Kn = 40000.0\n"))
    ac = load_aircraft(path)
    res = resolve_gear_laws(ac)
    assert res.source == "recalibrated" and "no [nonlinear.calibrated_from]" in res.note
    _assert_reproduces_struts(ac, res.laws)
    kept = resolve_gear_laws(ac, keep_file_laws=True)
    assert kept.source == "file (kept, stale)" and kept.note.startswith("warning:")
    assert kept.laws[0] == ac.nonlinear["nose"] and kept.calibrated_from is None


def test_shape_and_mass_edits(tmp_path):
    # a new shape asks for new laws: k3 = k1/(3 xc^2) at the new xc
    ac = load_aircraft(_copy(tmp_path, ("xc_m = 0.1\n", "xc_m = 0.2\n")))
    res = resolve_gear_laws(ac)
    assert res.source == "recalibrated" and set(res.mismatch) == {"xc_m"} and "[nonlinear] xc_m" in res.note
    assert res.laws[0].k3 == pytest.approx(res.laws[0].k1 / (3 * 0.2**2))
    _assert_reproduces_struts(ac, res.laws)
    # the taxi mass is an input even at another mass case; the takeoff mass is not
    taxi = resolve_gear_laws(load_aircraft(_copy(tmp_path, ("taxi = 78472.0", "taxi = 70000.0")), "takeoff"))
    assert taxi.source == "recalibrated" and set(taxi.changed) == {"Ms"} and "[mass_cases] taxi" in taxi.note
    assert set(taxi.mismatch) <= {"Kn", "Kr", "Kl", "Cn", "Cr", "Cl"} and taxi.mismatch  # seen by the laws
    other = resolve_gear_laws(load_aircraft(_copy(tmp_path, ("takeoff = 78245.0", "takeoff = 70000.0")),
                                            "takeoff"))
    assert other.source == "file"


def test_pilot_station_is_no_calibration_input(tmp_path):
    """Why xp is not recorded: the strut statistics, hence the laws, do not depend on it."""
    ac = load_aircraft()
    laws, _ = calibrate_gear_laws(ac, ROAD, SPEED_REF)
    moved, _ = calibrate_gear_laws(ac.replace(xp=5.0), ROAD, SPEED_REF)
    assert moved == laws
    assert resolve_gear_laws(load_aircraft(_copy(tmp_path, ("xp = 16.6", "xp = 5.0")))).source == "file"


def test_in_memory_changes_are_seen():
    ac = load_aircraft(mass_case="landing")
    assert resolve_gear_laws(ac.replace(Ms=60000.0)).source == "file"  # the landing mass: no input
    res = resolve_gear_laws(ac.replace(Kl=900000.0))
    assert res.source == "recalibrated" and set(res.mismatch) == {"Kl"}


def test_section_needs_its_record():
    ac = load_aircraft()
    laws, stats = calibrate_gear_laws(ac, ROAD, SPEED_REF)
    with pytest.raises(ValueError, match="no 'calibrated_from' record"):
        nonlinear_toml_section(laws, {k: v for k, v in stats.items() if k != "calibrated_from"}, "x")
    with pytest.raises(ValueError, match="calibrated with xc = 0.1 m"):
        nonlinear_toml_section(laws, stats, "x", xc_m=0.2)
    laws, stats = calibrate_gear_laws(ac, ScaledPSD(ROAD, 2.0), SPEED_REF)
    with pytest.raises(ValueError, match="no pavement preset"):
        nonlinear_toml_section(laws, stats, "x")


def test_missing_taxi_mass(tmp_path):
    ac = load_aircraft(_copy(tmp_path, ("taxi = 78472.0\n", "")), "takeoff")
    with pytest.raises(ParameterError, match=r"edited\.toml: missing field 'mass_cases\.taxi'"):
        resolve_gear_laws(ac)


def test_resolution_is_a_frozen_result():
    res = resolve_gear_laws(load_aircraft())
    assert isinstance(res, GearLawResolution)
    with pytest.raises(AttributeError):
        res.source = "x"
    d = res.as_dict()
    assert d["source"] == "file" and set(d["laws"]) == {"n", "r", "l"}
    assert d["calibrated_from"]["band_hz"] == [0.1, 30.0]


# --- staleness is decided from the laws themselves (issue 19, item 4) -------------------------------------
MAIN_K1 = "k1 = 995668.0378779607"
MAIN_K3 = "k3 = 33188934.595932018"


def _stiffer_main_law(tmp_path):
    """The shipped file with the main law's spring (k1 and k3, so its shape) made 10 % stiffer by hand."""
    ac = load_aircraft()
    law = ac.nonlinear["main"]
    assert MAIN_K1 == f"k1 = {law.k1!r}" and MAIN_K3 == f"k3 = {law.k3!r}"
    return _copy(tmp_path, (MAIN_K1, f"k1 = {1.1 * law.k1!r}"), (MAIN_K3, f"k3 = {1.1 * law.k3!r}"),
                 name="stiff.toml")


def test_hand_edited_gear_law_is_seen_and_recalibrated(tmp_path):
    ac = load_aircraft(_stiffer_main_law(tmp_path))
    assert ac.nonlinear["main"].k1 == pytest.approx(1.1 * load_aircraft().nonlinear["main"].k1)
    res = resolve_gear_laws(ac)
    assert res.source == "recalibrated" and res.changed == {}  # the record still matches the file
    # what the edited laws linearise to (SPEC section 7), against the file's unchanged [strut] values
    lin = statistical_linearisation(ac, ROAD, SPEED_REF, laws=(ac.nonlinear["nose"], ac.nonlinear["main"],
                                                                 ac.nonlinear["main"]), tol=1e-10)
    assert res.mismatch["Kr"][0] == 996531.0 and res.mismatch["Kr"][1] == pytest.approx(lin.K_eq[1], rel=1e-7)
    # K_eq = k1 (1 + (mu^2 + sx^2)/xc^2) scales with the spring at a fixed operating point: about +10 %
    assert 1.05 < res.mismatch["Kr"][1] / 996531.0 < 1.15 and "Kl" in res.mismatch
    assert "stiff.toml's values differ from what its laws linearise to" in res.note and "Kr 1.09612e+06 -> 996531" \
        in res.note
    # [strut] is unchanged, so the recalibration gives back the shipped laws
    shipped = load_aircraft()
    for law, ref in zip(res.laws, (shipped.nonlinear["nose"], shipped.nonlinear["main"])):
        for f in ("k1", "k3", "Cc", "Ce"):
            assert getattr(law, f) == pytest.approx(getattr(ref, f), rel=1e-9)
    kept = resolve_gear_laws(ac, keep_file_laws=True)
    assert kept.source == "file (kept, stale)" and kept.laws[1] == ac.nonlinear["main"]
    assert kept.note.startswith("warning:") and "[strut] Kr 996531 in the file vs 1.09612e+06 from the laws" \
        in kept.note


def test_edit_of_a_value_and_its_record_alike_is_seen(tmp_path):
    """A search-and-replace of `Kn = 58027.0` edits [strut] and [nonlinear.calibrated_from] alike."""
    assert SHIPPED.count("Kn = 58027.0") == 2
    path = tmp_path / "replaced.toml"
    path.write_text(SHIPPED.replace("Kn = 58027.0", "Kn = 40000.0"))
    ac = load_aircraft(path, "landing")
    assert ac.Kn == 40000.0 and ac.nonlinear_meta["calibrated_from"]["Kn"] == 40000.0
    res = resolve_gear_laws(ac)
    assert res.source == "recalibrated" and res.changed == {} and set(res.mismatch) == {"Kn"}
    # the laws were calibrated to Table 2's Kn = 58027 N/m (SPEC section 4), and still linearise to it
    assert res.mismatch["Kn"] == (40000.0, pytest.approx(58027.0, rel=1e-6), pytest.approx(18027 / 58027, rel=1e-5))
    assert "[strut] Kn 58027 -> 40000" in res.note and res.note.count("\n") == 0
    _assert_reproduces_struts(ac, res.laws)
    kept = resolve_gear_laws(ac, keep_file_laws=True)
    assert kept.laws[0] == ac.nonlinear["nose"]
    assert "[strut] Kn 40000 in the file vs 58027 from the laws" in kept.note


def test_laws_that_reproduce_the_file_need_no_record(tmp_path):
    """Laws without [nonlinear.calibrated_from] are checked at the default calibration condition."""
    path = tmp_path / "norecord.toml"
    path.write_text(SHIPPED[:SHIPPED.index("# what the laws above")])
    res = resolve_gear_laws(load_aircraft(path))
    assert res.source == "file" and res.mismatch == {} and "default calibration condition" in res.note


def test_edited_laws_in_a_run_say_so_in_one_line(cli, tmp_path):
    soft = _copy(tmp_path, *HALVED)
    text = soft.read_text().replace("Kn = 58027.0", "Kn = 29013.5").replace("Cn = 131500.0", "Cn = 65750.0")
    soft.write_text(text)  # the record edited alike: only the laws can tell
    code, stdout, _ = cli("run", "--aircraft", soft, "--keep-gear-laws", "--duration", "12", "--no-plots",
                          "--out", tmp_path / "kept")
    lines = [line for line in stdout.splitlines() if "gear laws" in line]
    assert code == 0 and len(lines) == 1 and lines[0].startswith("warning: kept gear laws of edited.toml")
    assert "[strut] Kn 29013.5 in the file vs 58027 from the laws" in lines[0]
    code, stdout, _ = cli("run", "--aircraft", soft, "--duration", "12", "--no-plots", "--out", tmp_path / "new")
    lines = [line for line in stdout.splitlines() if "gear laws" in line]
    assert code == 0 and len(lines) == 1 and lines[0].startswith("note: recalibrated the gear laws")


def test_the_law_check_is_kept_on_disk_for_the_same_inputs_only(tmp_path, monkeypatch):
    """statlin.cached_check_file_laws: a second process (the in-process cache cleared) takes the shipped
    file's check from disk without linearising, with the same resolution; an aircraft edited in memory
    (a strut value) or a different file is checked afresh (and its stale laws are seen)."""
    import psd_reference.statlin as sl

    monkeypatch.setenv("TAXISIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(sl, "_RESOLVED", {})
    calls = []
    real = sl.check_file_laws
    monkeypatch.setattr(sl, "check_file_laws", lambda *a: calls.append(1) or real(*a))
    ac = load_aircraft()
    first = resolve_gear_laws(ac)
    assert len(calls) == 1 and len(list((tmp_path / "cache" / "gear-law-checks").glob("*.json"))) == 1
    sl._RESOLVED.clear()
    again = resolve_gear_laws(load_aircraft())
    assert len(calls) == 1  # from the disk
    assert again.as_dict() == first.as_dict() and again.source == "file"
    sl._RESOLVED.clear()
    edited = resolve_gear_laws(ac.replace(Kn=0.5 * ac.Kn), keep_file_laws=True)
    assert len(calls) == 2 and edited.source == "file (kept, stale)"
    sl._RESOLVED.clear()
    other = resolve_gear_laws(load_aircraft(_copy(tmp_path, *HALVED)), keep_file_laws=True)
    assert len(calls) == 3 and other.source == "file (kept, stale)"
