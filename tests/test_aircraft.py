import pytest

from psd_reference.aircraft import G, ParameterError, load_aircraft, static_loads, static_strut_loads


def test_b737_table2_values():
    ac = load_aircraft("b737-800", "taxi")
    assert (ac.Ms, ac.mn, ac.mr, ac.Kn, ac.Kr, ac.cn, ac.cr, ac.Ip, ac.Ir) == (
        78472.0, 578.0, 1150.0, 58027.0, 996531.0, 131500.0, 4066.0, 3394953.0, 1866711.0)
    assert ac.d + ac.e == pytest.approx(15.6) and ac.a + ac.b == pytest.approx(5.72)
    assert load_aircraft("b737-800", "takeoff").Ms == 78245.0
    assert load_aircraft("b737-800", "landing").Ms == 65317.0
    assert ac.nonlinear["nose"].k1 > 0 and ac.nonlinear["main"].Ce == pytest.approx(2 * ac.nonlinear["main"].Cc)


@pytest.mark.parametrize("case", ["taxi", "takeoff", "landing"])
def test_static_loads_sum_to_weight(case):
    ac = load_aircraft(mass_case=case)
    assert sum(static_loads(ac)) == pytest.approx((ac.Ms + ac.mn + ac.mr + ac.ml) * G, rel=1e-14)
    wn, wr, wl = static_loads(ac)
    # moment balance about the CG of the sprung mass
    assert (wn - ac.mn * G) * ac.d == pytest.approx(((wr - ac.mr * G) + (wl - ac.ml * G)) * ac.e, rel=1e-12)
    lift = 1e5
    assert sum(static_strut_loads(ac, lift)) == pytest.approx(ac.Ms * G - lift, rel=1e-14)


def _write(tmp_path, replace_from, replace_to):
    from psd_reference.aircraft import DATA_DIR
    text = (DATA_DIR / "b737-800.toml").read_text()
    assert replace_from in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(replace_from, replace_to, 1))
    return p


@pytest.mark.parametrize("src,dst,match", [
    ("Kn = 58027.0", "", r"bad\.toml: missing field 'strut\.Kn'"),
    ("Kn = 58027.0", 'Kn = "stiff"', r"bad\.toml: field 'strut\.Kn' must be a number"),
    ("Kn = 58027.0", "Kn = nan", r"bad\.toml: field 'strut\.Kn' must be finite"),
    ("Kn = 58027.0", "Kn = inf", r"bad\.toml: field 'strut\.Kn' must be finite"),
    ("Kn = 58027.0", "Kn = -5.0", r"bad\.toml: field 'strut\.Kn' must be positive"),
    ("mn = 578.0", "mn = 0.0", r"bad\.toml: field 'unsprung\.mn' must be positive"),
    ("taxi = 78472.0", "taxi = 0", r"bad\.toml: field 'mass_cases\.taxi' must be positive"),
    ("Cc = ", "Cx = ", r"bad\.toml: missing field 'nonlinear\.nose\.Cc'"),
    ("landing = 65317.0", "landing = -1.0", r"bad\.toml: field 'mass_cases\.landing' must be positive"),
    ("xc_m = 0.1", "xc_m = 0.0", r"bad\.toml: field 'nonlinear\.xc_m' must be positive"),
    ("[nonlinear.calibrated_from]", "[nonlinear.calibrated_frm]",
     r"bad\.toml: unknown field 'nonlinear\.calibrated_frm'; valid: calibration, xc_m"),
    ("Kn = 58027.0   # [strut]", 'Kn = "x"', r"bad\.toml: field 'nonlinear\.calibrated_from\.Kn' must be a number"),
    ("Kn = 58027.0   # [strut]", "", r"bad\.toml: missing field 'nonlinear\.calibrated_from\.Kn'"),
    ("Kn = 58027.0   # [strut]", "Kn = 58027.0\nxp = 16.6",
     r"bad\.toml: unknown field 'nonlinear\.calibrated_from\.xp'"),
    ("cl = 4066.0   # [tyre]", "cl = 0.0", r"bad\.toml: field 'nonlinear\.calibrated_from\.cl' must be positive"),
    ('pavement = "asphalt-china"', 'pavement = "gravel"',
     r"bad\.toml: field 'nonlinear\.calibrated_from\.pavement' must be one of asphalt-china"),
    ('coherence = "isotropic"', 'coherence = "partial"',
     r"bad\.toml: field 'nonlinear\.calibrated_from\.coherence' must be one of isotropic"),
    ("band_hz = [0.1, 30.0]", "band_hz = [30.0, 0.1]",
     r"bad\.toml: field 'nonlinear\.calibrated_from\.band_hz' must have fmin < fmax"),
    ("band_hz = [0.1, 30.0]", "band_hz = 30.0",
     r"bad\.toml: field 'nonlinear\.calibrated_from\.band_hz' must be \[fmin, fmax\]"),
    ("df_hz = 0.01", "df_hz = nan", r"bad\.toml: field 'nonlinear\.calibrated_from\.df_hz' must be finite"),
    # strut stroke limits (issue 13)
    ("compression = 0.075", "", r"bad\.toml: missing field 'strut_limits\.nose\.compression'"),
    ("compression = 0.075", "compression = -0.075",
     r"bad\.toml: field 'strut_limits\.nose\.compression' must be positive"),
    ("extension = 0.288", 'extension = "long"', r"bad\.toml: field 'strut_limits\.main\.extension' must be a number"),
    ("extension = 0.288", "extension = 28.8", r"strut_limits\.main\.extension' = 28\.8 m is above 2 m"),
    ("extension = 0.288", "extension = 0.288\ntravel = 0.36",
     r"unknown field 'strut_limits\.main\.travel'; valid: compression, extension"),
    ("[strut_limits.main]", "[strut_limits.mains]", r"unknown table 'strut_limits\.mains'; valid: nose, main"),
])
def test_bad_aircraft_files(tmp_path, src, dst, match):
    with pytest.raises(ParameterError, match=match):
        load_aircraft(_write(tmp_path, src, dst))


def test_unknown_names(tmp_path):
    with pytest.raises(ParameterError, match="unknown aircraft 'a380'; valid: b737-800"):
        load_aircraft("a380")
    with pytest.raises(ParameterError, match="not found"):
        load_aircraft(tmp_path / "none.toml")
    with pytest.raises(ParameterError, match="unknown mass case 'ferry'"):
        load_aircraft("b737-800", "ferry")
    p = tmp_path / "broken.toml"
    p.write_text("name = [")
    with pytest.raises(ParameterError, match="broken.toml: cannot read"):
        load_aircraft(p)
    with pytest.raises(ParameterError, match="field 'Ms' must be positive"):
        load_aircraft().replace(Ms=-1.0)


def test_mass_cases_follow_replace():
    ac = load_aircraft("b737-800", "takeoff")
    assert ac.mass_cases == {"taxi": 78472.0, "takeoff": 78245.0, "landing": 65317.0}
    taxi = ac.replace(mass_case="taxi")
    assert (taxi.mass_case, taxi.Ms) == ("taxi", 78472.0)
    heavy = ac.replace(Ms=80000.0)
    assert heavy.mass_cases["takeoff"] == 80000.0 and heavy.mass_cases["taxi"] == 78472.0
    assert ac.mass_cases["takeoff"] == 78245.0  # the original is untouched
    with pytest.raises(ParameterError, match=r"field 'Ms' = 1\.0 differs from 'mass_cases\.takeoff'"):
        ac.replace(Ms=1.0, mass_cases={"takeoff": 2.0})
    with pytest.raises(ParameterError, match="missing field 'mass_cases.ferry'"):
        ac.replace(mass_case="ferry")


# --- strut stroke limits (issue 13: topping / bottoming checks of time-domain runs) ---

def test_strut_limits_are_loaded_per_gear_and_carried_by_replace():
    ac = load_aircraft("b737-800", "landing")
    assert ac.stroke_limits == ((0.075, 0.175), (0.072, 0.288), (0.072, 0.288))  # n, r, l (mains share)
    assert ac.as_dict()["strut_limits"]["main"] == {"compression": 0.072, "extension": 0.288}
    assert ac.replace(Ms=70000.0).stroke_limits == ac.stroke_limits


def test_a_file_without_strut_limits_loads_without_them(tmp_path):
    from psd_reference.aircraft import DATA_DIR
    text = (DATA_DIR / "b737-800.toml").read_text()
    head, tail = text.split("[strut_limits]", 1)
    p = tmp_path / "nolimits.toml"
    p.write_text(head + tail[tail.index("# --- generated"):])
    assert load_aircraft(p).stroke_limits is None


def test_calibrate_keeps_the_strut_limits_before_the_generated_part():
    """`taxisim calibrate` rewrites everything from its marker line: the limits sit before it."""
    from psd_reference.aircraft import DATA_DIR
    from psd_reference.statlin import replace_nonlinear_section
    text = (DATA_DIR / "b737-800.toml").read_text()
    new = replace_nonlinear_section(text, "# --- generated by `taxisim calibrate`\n[nonlinear]\n")
    assert "[strut_limits.nose]" in new and "extension = 0.288" in new


def test_lift_model_is_the_files_aero_and_lift_force_its_formula():
    """Issue 21: one lift model per scenario from [aero] (tests/data/toy-aircraft.toml: S = 80 m^2,
    rho = 1.1 kg/m^3, CL 0.6 on takeoff), and one formula: 0.5 rho S CL v^2 = 0.5 x 1.1 x 80 x 0.6 x 30^2
    = 23 760 N at 30 m/s; without [aero] a taxi has no lift and a roll is refused naming the section."""
    from pathlib import Path

    from psd_reference.aircraft import lift_force

    toy = load_aircraft(Path(__file__).parent / "data" / "toy-aircraft.toml")
    model = toy.lift_model("takeoff")
    assert model == {"lift_coefficient": 0.6, "wing_area_m2": 80.0, "air_density_kgm3": 1.1}
    assert float(lift_force(30.0, **{"cl": model["lift_coefficient"], "wing_area_m2": 80.0,
                                     "air_density_kgm3": 1.1})) == pytest.approx(23760.0, rel=1e-12)
    bare = toy.replace(aero=None)
    assert bare.lift_model("taxi") == {"lift_coefficient": 0.0, "wing_area_m2": 0.0, "air_density_kgm3": 0.0}
    with pytest.raises(ParameterError, match=r"no \[aero\] section: a landing roll needs the lift model"):
        bare.lift_model("landing")
