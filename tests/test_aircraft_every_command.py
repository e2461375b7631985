"""Every command that takes ``--aircraft`` follows the file (issue 21: an aircraft is data).

tests/test_aircraft_data.py checks `run` and `nonstationary` against the toy fixture's numbers; this module
covers the other commands. The fixture (tests/data/toy-aircraft.toml) is the B737-800 file with other
masses, geometry (d 11 m, e 1.5 m against 14.6 m, 1.0 m), lift model and rolls, so a value that stayed the
B737's anywhere in a command's chain fails. Expected values are worked out by hand from the fixture's numbers
(tripod statics, uniform acceleration), never from the code under test.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from psd_reference.aircraft import G

HERE = Path(__file__).parent
TOY = HERE / "data" / "toy-aircraft.toml"
PROFILE = HERE.parent / "profiles" / "data" / "measured_road_profile_1.txt"
#: the fixture's numbers, as written in the file
NAME = "toy-trijet"
MS_TAXI, MN, MR = 60000.0, 578.0, 1150.0
D, E = 11.0, 1.5
A_TO, L_TO, V_LD, D_LD, CL_TO, CL_LD = 2.0, 1600.0, 50.0, 2.5, 0.6, 0.2


def test_loads_uses_the_files_statics(cli, tmp_path):
    """The envelope's load / (load per static) is the static wheel load of the toy's tripod at its taxi mass:
    nose (Ms e / (d + e) + mn) g, each main (Ms d / (2 (d + e)) + mr) g (no lift in a taxi)."""
    out = tmp_path / "loads"
    code, _, err = cli("loads", "--aircraft", TOY, "--scenarios", "taxi", "--speeds", "50", "--mass-cases", "taxi",
                       "--seeds", "1", "--duration", "10", "--out", out)
    assert code == 0, err
    env = json.loads((out / "envelope.json").read_text())
    assert env["matrix"]["aircraft"] == str(TOY)
    nose = (MS_TAXI * E / (D + E) + MN) * G
    main = (MS_TAXI * D / (2.0 * (D + E)) + MR) * G
    for key, static in (("load_n", nose), ("load_r", main), ("load_l", main)):
        for extreme in ("max", "min"):
            ratio = env["envelope"][key][extreme]["value"] / env["envelope"][f"{key}_static"][extreme]["value"]
            assert ratio == pytest.approx(static, rel=1e-9), (key, extreme)


def test_assess_replays_the_files_rolls_and_says_so(cli, tmp_path):
    """The takeoff roll is the toy's (2 m/s^2 to 1600 m: 40 s, 288 km/h), the landing too (50 m/s at
    -2.5 m/s^2: 500 m to rest, 19.6 s to 1 m/s), and report's assumption sentence states those numbers."""
    out = tmp_path / "assess"
    code, _, err = cli("assess", PROFILE, "--units", "m", "--speeds", "60", "--takeoff", "--landing",
                       "--aircraft", TOY, "--out", out)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    runs = {r["name"]: r for r in summary["runs"]}
    assert runs["takeoff"]["full_roll_m"] == pytest.approx(L_TO)
    assert runs["takeoff"]["full_roll_s"] == pytest.approx(math.sqrt(2.0 * L_TO / A_TO))
    v_end = runs["takeoff"]["speed_to_kmh"] / 3.6  # the cut roll's last speed is sqrt(2 a s) of its CG travel
    assert v_end == pytest.approx(math.sqrt(2.0 * A_TO * runs["takeoff"]["cg_travel_m"]), rel=1e-3)
    assert runs["landing"]["full_roll_m"] == pytest.approx(V_LD**2 / (2.0 * D_LD), rel=1e-3)
    assert runs["landing"]["full_roll_s"] == pytest.approx((V_LD - 1.0) / D_LD, rel=1e-6)
    rolls = next(a for a in summary["assumptions"] if a.startswith("Takeoff"))
    assert f"+{A_TO:g} m/s^2, lift CL {CL_TO:g}, to {L_TO:g} m" in rolls
    assert f"from {V_LD * 3.6:.0f} km/h" in rolls and f"-{D_LD:g} m/s^2, CL {CL_LD:g}" in rolls
    assert "1.04" not in rolls and "2500" not in rolls  # the B737's roll, not the file's
    assert f"Aircraft: {NAME}" in (out / "report.md").read_text()


@pytest.mark.parametrize("argv, output", [
    (["pem"], "summary.json"),
    (["mc", "--samples", "4"], "mc.json"),
])
def test_the_psd_commands_record_the_file(cli, tmp_path, argv, output):
    """pem and the linear Monte Carlo load the file given, at its taxi mass."""
    out = tmp_path / argv[0]
    code, _, err = cli(*argv, "--aircraft", TOY, "--out", out)
    assert code == 0, err
    record = json.loads((out / output).read_text())
    assert record["aircraft"] == NAME and record["mass_case"] == "taxi"


def test_calibrate_calibrates_the_file(cli):
    """calibrate reads the file given, not the built-in aircraft."""
    code, out, err = cli("calibrate", "--aircraft", TOY)
    assert code == 0, err
    assert f"for {NAME} (taxi mass" in out
