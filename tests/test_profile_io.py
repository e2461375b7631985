"""Tests of profiles.profile_io: Profile round trips and measured-profile readers."""
import warnings
from pathlib import Path

import numpy as np
import pytest

from profiles.profile_io import (Profile, ProfileFormatError, ProfileWarning, load_profile, read_delimited,
                                 read_erd, read_profile, save_profile)
from profiles.psd_models import get_preset
from profiles.synthesis import synthesize

DATA = Path(__file__).parent / "data"
MEASURED = DATA / "measured_road_profile_1.txt"


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_round_trip_identical(tmp_path, suffix):
    p = synthesize(get_preset("cement-china"), [0.0, 2.86, -2.86], length=200.0, seed=4)
    path = save_profile(p, tmp_path / f"p{suffix}")
    q = load_profile(path)
    np.testing.assert_array_equal(q.x, p.x)
    np.testing.assert_array_equal(q.tracks, p.tracks)
    np.testing.assert_array_equal(q.y_offsets, p.y_offsets)
    assert q.provenance == p.provenance
    assert read_profile(path).provenance == p.provenance


def test_profile_validation():
    with pytest.raises(ProfileFormatError, match="uniformly spaced"):
        Profile([0.0, 1.0, 3.0], [1.0, 2.0, 3.0], [0.0])
    with pytest.raises(ProfileFormatError, match="need 1 y offsets"):
        Profile([0.0, 1.0, 2.0], [1.0, 2.0, 3.0], [0.0, 1.0])
    with pytest.raises(ProfileFormatError, match="finite"):
        Profile([0.0, 1.0, 2.0], [1.0, np.nan, 3.0], [0.0])
    p = Profile([0.0, 1.0, 2.0], [1.0, 2.0, 3.0], [0.0])
    with pytest.raises(ValueError):
        p.tracks[0, 0] = 5.0  # read-only


def test_read_measured_profile():
    p = read_delimited(MEASURED)
    assert p.x.size == 2177 and p.dx == pytest.approx(0.25) and p.x[0] == pytest.approx(478.0)
    assert p.tracks[0, 0] == pytest.approx(583.1370)
    assert p.provenance["format"] == "delimited"


def _write(tmp_path, text, name="p.txt"):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_delimited_header_comments_delimiters_and_units(tmp_path):
    x = np.arange(50) * 0.1
    z = 1e-3 * np.sin(x)
    body = "\n".join(f"{a:.4f},{1e3 * b:.6f},{2e3 * b:.6f}" for a, b in zip(x / 0.3048, z))
    f = _write(tmp_path, "# measured 2024\n% operator X\ndist_ft,left_mm,right_mm\n\n" + body + "\n")
    p = read_delimited(f, distance_unit="ft", elevation_unit="mm")
    assert p.ntracks == 2 and p.provenance["columns"] == ["left_mm", "right_mm"]
    np.testing.assert_allclose(p.x, x, atol=1e-4)
    np.testing.assert_allclose(p.tracks[0], z, atol=1e-9)
    np.testing.assert_allclose(p.tracks[1], 2 * z, atol=1e-9)
    tab = _write(tmp_path, "\n".join(f"{a}\t{b}" for a, b in zip(x, z)), "tab.txt")
    np.testing.assert_allclose(read_delimited(tab).tracks[0], z)


def test_missing_values_error_or_fill(tmp_path):
    lines = [f"{i * 0.5},{0.001 * i}" for i in range(10)]
    lines[3] = "1.5,"
    lines[6] = "3.0,NaN"
    f = _write(tmp_path, "\n".join(lines))
    with pytest.raises(ProfileFormatError, match=r"2 missing elevation values \(lines 4, 7\).*--fill interpolate"):
        read_delimited(f)
    with pytest.warns(ProfileWarning, match=r"filled 2 missing .* x = 1.5, 3 m"):
        p = read_delimited(f, fill="interpolate")
    np.testing.assert_allclose(p.tracks[0], 0.001 * np.arange(10), atol=1e-12)
    assert p.provenance["filled"]["count"] == 2 and p.provenance["filled"]["lines"] == [4, 7]


def test_non_increasing_and_duplicate_stations(tmp_path):
    f = _write(tmp_path, "0,1\n1,2\n1,3\n2,4\n1.5,5\n")
    with pytest.raises(ProfileFormatError, match=r"lines 2 and 3 \(x = 1, 1 m\), lines 4 and 5"):
        read_delimited(f)


def test_bad_files(tmp_path):
    with pytest.raises(ProfileFormatError, match="cannot read file"):
        read_delimited(tmp_path / "absent.txt")
    f = _write(tmp_path, "0 1\n1 2 3\n")
    with pytest.raises(ProfileFormatError, match=r"line 2: expected 2 columns .* found 3"):
        read_delimited(f)
    f = _write(tmp_path, "0 1\n1 abc\n")
    with pytest.raises(ProfileFormatError, match=r"line 2, column 2 \('elevation1'\): expected a number, got 'abc'"):
        read_delimited(f)
    f = _write(tmp_path, "5\n6\n")
    with pytest.raises(ProfileFormatError, match="at least 2 columns"):
        read_delimited(f)
    f = _write(tmp_path, "# only comments\n")
    with pytest.raises(ProfileFormatError, match="no data lines"):
        read_delimited(f)
    f = tmp_path / "bin.dat"
    f.write_bytes(b"\x00\x01\x02\xff\xfe" * 10)
    with pytest.raises(ProfileFormatError, match="binary file"):
        read_delimited(f)
    with pytest.raises(ProfileFormatError, match="unknown elevation unit 'cm'"):
        read_delimited(MEASURED, elevation_unit="cm")


def test_non_uniform_stations_resampled_with_warning(tmp_path):
    x = np.sort(np.concatenate([np.arange(0, 20, 0.5), [3.3]]))
    f = _write(tmp_path, "\n".join(f"{a},{0.01 * np.sin(a)}" for a in x))
    with pytest.warns(ProfileWarning, match="not uniformly spaced .* resampled to a uniform 0.5 m grid"):
        p = read_delimited(f)
    assert p.dx == pytest.approx(0.5)
    np.testing.assert_allclose(p.tracks[0], 0.01 * np.sin(p.x), atol=2e-5)


def test_wrong_unit_warning_names_likely_unit(tmp_path):
    d = np.loadtxt(MEASURED)
    f = _write(tmp_path, "\n".join(f"{a} {1e3 * b}" for a, b in d))  # elevations in mm
    with pytest.warns(ProfileWarning, match=r"elevations look like mm, not m: detrended standard deviation 301 m"):
        read_delimited(f)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_delimited(f, elevation_unit="mm")  # no warning with the right unit


ERD = """ERDFILEV2.00
      2,     40,     -1,      1,      5,       0.2500,     -1,
TITLE   test section
SHORTNAM  left  right
UNITSNAM mm      mm
XUNITS  m
END
"""


def test_read_erd(tmp_path):
    z = np.sin(np.arange(40) * 0.3)
    f = _write(tmp_path, ERD + "\n".join(f" {a:.5f} {2 * a:.5f}" for a in z), "p.erd")
    p = read_profile(f)
    assert p.ntracks == 2 and p.dx == pytest.approx(0.25) and p.provenance["format"] == "erd"
    np.testing.assert_allclose(p.tracks[0], 1e-3 * z, atol=1e-8)
    np.testing.assert_allclose(p.tracks[1], 2e-3 * z, atol=1e-8)
    assert p.provenance["columns"] == ["left", "right"] and p.provenance["title"] == "test section"


def test_read_erd_keywords_run_into_values(tmp_path):
    """ERD keywords are 8 columns wide: real LTPP files write 'UNITSNAMmm      mm'."""
    header = ERD.replace("UNITSNAM mm      mm", "UNITSNAMmm      mm").replace("SHORTNAM  left", "SHORTNAMleft   ")
    z = np.cos(np.arange(40) * 0.2)
    p = read_erd(_write(tmp_path, header + "\n".join(f" {a:.5f} {a:.5f}" for a in z), "ltpp.erd"))
    np.testing.assert_allclose(p.tracks[0], 1e-3 * z, atol=1e-8)
    assert p.provenance["elevation_unit"] == "mm" and p.provenance["columns"][0] == "left"


def test_erd_errors(tmp_path):
    f = _write(tmp_path, ERD + "1 2\n3 4\n", "short.erd")
    with pytest.raises(ProfileFormatError, match=r"expected 2 x 40 = 80 values after END .* found 4"):
        read_erd(f)
    f = _write(tmp_path, ERD.replace("END\n", ""), "noend.erd")
    with pytest.raises(ProfileFormatError, match="no END line"):
        read_erd(f)
    f = _write(tmp_path, ERD + "1 x\n", "text.erd")
    with pytest.raises(ProfileFormatError, match=r"line 8: expected a number in the ERD data section, got 'x'"):
        read_erd(f)
    f = _write(tmp_path, "ERDFILEV2.00\na, b\nEND\n", "hdr.erd")
    with pytest.raises(ProfileFormatError, match="line 2: expected comma-separated numbers"):
        read_erd(f)
