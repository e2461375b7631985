"""The oleo-pneumatic strut law (SPEC section 17) and the B737-800 oleo file.

Expected values come from outside the law's code: SPEC 17's polytropic formulas written again below
from the parameters the aircraft file prints, SPEC section 3's static loads from the file's masses and
geometry, Table 2's K and C of the file, numerical derivatives and roots taken here (scipy), and the
closed-form damper expectation of SPEC section 7.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
import tomllib

from psd_reference import laws as registry
from psd_reference.aircraft import DATA_DIR, KMH, load_aircraft
from psd_reference.laws import OleoStrut
from psd_reference.statlin import DEFAULT_CALIBRATION

OLEO_FILE = DATA_DIR / "b737-800-oleo.toml"
G = 9.80665  # SPEC section 3
P_ATM = 101325.0
#: SPEC section 12: the engines agree to 0.1 % relative rms on the same input
ENGINE_RTOL = 1e-3


@pytest.fixture(scope="module")
def ac():
    return load_aircraft(OLEO_FILE)


@pytest.fixture(scope="module")
def printed():
    """The oleo parameters as the shipped file prints them, and its [strut_limits]."""
    with open(OLEO_FILE, "rb") as fh:
        data = tomllib.load(fh)
    return data


def strut_loads(data, case="taxi"):
    """SPEC section 3 tripod statics: static strut loads (nose, main) at rest = wheel load - unsprung weight."""
    Ms = data["mass_cases"][case]
    g = data["geometry"]
    d, e, a, b = g["d"], g["e"], g["a"], g["b"]
    return G * Ms * e / (d + e), G * Ms * d / (d + e) * a / (a + b)


def spec_force(s, u, p):
    """SPEC 17 written again: gas on s clipped to [0, S], orifice Cc/Ce, friction, Kelvin-Voigt stops."""
    sg = np.clip(s, 0.0, p["S"])
    gas = p["A_a"] * (p["p0"] * (p["V0"] / (p["V0"] - p["A_a"] * sg)) ** p["n"] - p["p_atm"])
    orifice = np.where(u >= 0, p["Cc"], p["Ce"]) * u * np.abs(u)
    seal = p["friction"] * gas * u / (np.abs(u) + p["friction_v"])
    pen_b, pen_t = s - p["S"], -s
    bottom = np.where(pen_b > 0, np.maximum(p["k_stop"] * pen_b + p["c_stop"] * u, 0.0), 0.0)
    top = np.where(pen_t > 0, np.maximum(p["k_stop"] * pen_t - p["c_stop"] * u, 0.0), 0.0)
    return gas + orifice + seal + bottom - top


def static_stroke(p, W):
    """Closed-form polytropic static stroke from full extension of a load W [N]."""
    return p["V0"] / p["A_a"] * (1.0 - (p["p0"] / (W / p["A_a"] + p["p_atm"])) ** (1.0 / p["n"]))


def test_registry_and_default_law_unchanged():
    assert registry.strut_law("oleo") is OleoStrut and OleoStrut.FROM_FULL_EXTENSION
    assert registry.DEFAULT_STRUT_LAW == "cubic"
    assert {type(v).name for v in load_aircraft("b737-800").nonlinear.values()} == {"cubic"}


def test_file_selects_the_law_and_its_values(ac, printed):
    for key in ("nose", "main"):
        law = ac.nonlinear[key]
        assert type(law) is OleoStrut and printed["nonlinear"][key]["law"] == "oleo"
        assert law.values() == {k: float(printed["nonlinear"][key][k]) for k in law.parameter_names()}


def test_force_is_spec17_in_every_binding(ac):
    """numpy, numba and the Exudyn symbolic binding evaluate the polytropic power, the clips and the stops
    like SPEC 17 written again here (stroke range beyond both stops, both stroke-rate signs)."""
    import exudyn as exu

    from mbs.gear import bind
    fn = {b: bind(OleoStrut.force, b) for b in ("numpy", "numba", "symbolic")}
    for key, W in zip(("nose", "main"), strut_loads(tomllib.loads(OLEO_FILE.read_text()))):
        law = ac.nonlinear[key]
        p = law.values()
        s_w = static_stroke(p, W)
        for s in (-0.01, -1e-4, 0.0, 0.3 * law.S, s_w, law.S - 1e-4, law.S + 1e-4, law.S + 0.02):
            for u in (-2.0, -0.03, 0.0, 0.05, 3.0):
                want = float(spec_force(np.float64(s), np.float64(u), p))
                x = s - s_w
                got_np = float(fn["numpy"](np.float64(x), np.float64(u), W, *law.force_args()))
                got_nb = fn["numba"](x, u, W, *law.force_args())
                got_sy = fn["symbolic"](exu.symbolic.Real(x), exu.symbolic.Real(u), W, *law.force_args())
                got_sy = got_sy.Evaluate() if hasattr(got_sy, "Evaluate") else float(got_sy)
                for got in (got_np, got_nb, got_sy):
                    assert got == pytest.approx(want, rel=1e-12, abs=1e-6), (key, s, u)


def test_friction_when_switched_on(ac):
    """friction > 0 (off by default): the seal term of SPEC 17 written here, both stroke-rate signs."""
    from psd_reference.laws.base import numpy_force
    law = OleoStrut(**{**ac.nonlinear["main"].values(), "friction": 0.05})
    p = law.values()
    W = 3.0e5
    for u in (-0.5, -0.004, 0.02, 1.0):
        got = float(numpy_force(OleoStrut.force)(0.0, u, W, *law.force_args()))
        assert got == pytest.approx(float(spec_force(static_stroke(p, W), u, p)), rel=1e-12)
    assert float(numpy_force(OleoStrut.force)(0.0, 1.0, W, *law.force_args())) > float(
        numpy_force(OleoStrut.force)(0.0, 1.0, W, *ac.nonlinear["main"].force_args())) + 0.04 * W


def test_static_stroke_of_the_taxi_mass_is_the_closed_form(ac, printed):
    """The stroke at which the law (a root of its force, found here) carries the static strut load of
    the taxi mass (SPEC 3) is the closed-form polytropic solution and the file's [strut_limits] extension;
    other loads likewise."""
    for key, W in zip(("nose", "main"), strut_loads(printed)):
        law = ac.nonlinear[key]
        p = printed["nonlinear"][key]
        s_closed = static_stroke(p, W)
        assert s_closed == pytest.approx(printed["strut_limits"][key]["extension"], rel=1e-12)
        assert p["S"] == pytest.approx(printed["strut_limits"][key]["extension"]
                                       + printed["strut_limits"][key]["compression"], rel=1e-15)
        # the law's own stroke origin: x = 0 is the static point of the preload W
        assert float(law.spring(0.0, W)) == pytest.approx(W, rel=1e-12)
        for dW in (-0.15 * W, 0.05 * W, 0.08 * W):  # within the gas range of both gears (F(0) > 0.83 W, F(S) > 1.09 W)
            root = scipy.optimize.brentq(lambda x, law=law, W=W, dW=dW: float(law.spring(x, W)) - W - dW,
                                         -0.2, 0.2, xtol=1e-14)
            assert root == pytest.approx(static_stroke(p, W + dW) - s_closed, abs=1e-11)
            assert law.static_stroke(dW, W) == pytest.approx(root, abs=1e-11)
        # beyond the gas range: the stop carries the rest (root of SPEC 17's force)
        x_top = law.static_stroke(-W, W)  # zero force: on the top stop
        s_top = scipy.optimize.brentq(lambda s, p=p: float(spec_force(s, 0.0, p)), -0.1, 0.0, xtol=1e-15)
        assert x_top + s_closed == pytest.approx(s_top, abs=1e-12)
        assert law.end_stops(W) == pytest.approx((-s_closed, p["S"] - s_closed), abs=1e-12)


def test_tangent_stiffness_at_static(ac, printed):
    """SPEC 17's closed form sets the tangent stiffness at static to Table 2's K exactly; the calibrated
    law's tangent is K where the strut rides at the reference condition (static + the mean stroke mu of
    SPEC section 7 that the recoil orifice pumps it in), so at static it is K ((V_st - A_a mu)/V_st)^(n+1)
    (the polytropic tangent n A^2 p/V goes as V^-(n+1)): 3.6 % (nose) and 1.0 % (main) below K."""
    from profiles.psd_models import get_preset
    from psd_reference.statlin import statistical_linearisation
    res = statistical_linearisation(ac, get_preset(DEFAULT_CALIBRATION["pavement"]), DEFAULT_CALIBRATION["speed_mps"])
    shape = printed["nonlinear"]
    ratio = {}
    for i, (key, W) in enumerate(zip(("nose", "main"), strut_loads(printed))):
        K = printed["strut"]["K" + "nr"[i]]
        C = printed["strut"]["C" + "nr"[i]]
        law = ac.nonlinear[key]
        p = printed["nonlinear"][key]

        def tangent(lw, x, W=W):
            h = 1e-6
            return (float(lw.spring(x + h, W)) - float(lw.spring(x - h, W))) / (2 * h)
        spec = OleoStrut.closed_form(K, C, res.su[i], W, {**shape, "extension_m": printed["strut_limits"][key]["extension"],
                                                           "compression_m": printed["strut_limits"][key]["compression"]})
        A = W / (shape["p_static_pa"] - P_ATM)
        assert spec.A_a == pytest.approx(A, rel=1e-14)
        assert tangent(spec, 0.0) == pytest.approx(K, rel=1e-7)
        mu = res.mu[i]
        V_st = p["V0"] - p["A_a"] * static_stroke(p, W)
        expect = K * ((V_st - p["A_a"] * mu) / V_st) ** (p["n"] + 1.0)
        # the Gaussian spread sx (~3 mm) adds (1/2) K'' sx^2 / K ~ 1e-5
        assert tangent(law, 0.0) == pytest.approx(expect, rel=2e-4)
        assert tangent(law, mu) == pytest.approx(K, rel=2e-4)
        ratio[key] = tangent(law, 0.0) / K
    assert ratio["nose"] == pytest.approx(0.964, abs=0.002) and ratio["main"] == pytest.approx(0.990, abs=0.002)


def test_linearisation_at_the_reference_condition_returns_table2(ac, printed):
    """The PEM reference linearises the oleo law (Gauss-Hermite) to the file's [strut] values (the issue's
    1 %; SPEC section 5's file check holds it to 1e-6), and a run takes the file's laws as they are."""
    from profiles.psd_models import get_preset
    from psd_reference.statlin import resolve_gear_laws, statistical_linearisation
    res = statistical_linearisation(ac, get_preset("asphalt-china"), 100.0 * KMH)
    s = printed["strut"]
    np.testing.assert_allclose(res.K_eq, (s["Kn"], s["Kr"], s["Kl"]), rtol=1e-6)
    np.testing.assert_allclose(res.C_eq, (s["Cn"], s["Cr"], s["Cl"]), rtol=1e-6)
    assert resolve_gear_laws(ac).source == "file"


def test_expectations_against_direct_integration(ac):
    """E[dF/dx], E[dF/du] and E[F] - W by scipy quadrature of the force written here (SPEC 17) over the
    Gaussians, against the law's (closed-form orifice + Gauss-Hermite gas)."""
    law = ac.nonlinear["main"]
    p = law.values()
    W = 3.6e5
    s_w = static_stroke(p, W)
    mu, sx, su = 0.004, 0.006, 0.05

    def gauss(v, m, sd):
        return math.exp(-0.5 * ((v - m) / sd) ** 2) / (sd * math.sqrt(2 * math.pi))

    def spring(x):
        return float(spec_force(s_w + x, 0.0, p))
    h = 1e-6
    kx = scipy.integrate.quad(lambda x: (spring(x + h) - spring(x - h)) / (2 * h) * gauss(x, mu, sx),
                              mu - 10 * sx, mu + 10 * sx, epsabs=0, epsrel=1e-11)[0]
    mean_spring = scipy.integrate.quad(lambda x: spring(x) * gauss(x, mu, sx), mu - 10 * sx, mu + 10 * sx,
                                       epsabs=0, epsrel=1e-12)[0]
    cu = (p["Cc"] + p["Ce"]) * su * math.sqrt(2 / math.pi)
    mean_orifice = 0.5 * (p["Cc"] - p["Ce"]) * su ** 2
    k, c, m = law.expectations(mu, sx, su, W)
    assert k == pytest.approx(kx, rel=1e-8)
    assert c == pytest.approx(cu, rel=1e-12)
    assert m == pytest.approx(mean_spring - W + mean_orifice, rel=1e-9)


def test_monte_carlo_scaling_is_exact_at_any_static_load(ac):
    """scaled(fk, fc): the tangent stiffness at the static point of any load times fk, the orifice's
    equivalent damping times fc (SPEC section 10)."""
    law = ac.nonlinear["main"]
    two = law.scaled(1.07, 0.9)
    for W in (2.5e5, 3.6e5, 4.2e5):  # within the gas range (0.55 to 1.24 x 3.6e5 N)
        def tangent(lw, W=W):
            return (float(lw.spring(1e-6, W)) - float(lw.spring(-1e-6, W))) / 2e-6
        assert tangent(two) == pytest.approx(1.07 * tangent(law), rel=1e-7)
        assert float(two.spring(0.0, W)) == pytest.approx(W, rel=1e-12)
    assert two.expectations(0.0, 0.003, 0.02, 3.6e5)[1] == pytest.approx(
        0.9 * law.expectations(0.0, 0.003, 0.02, 3.6e5)[1], rel=1e-12)


def test_bad_parameters_are_refused(tmp_path, printed):
    from psd_reference.aircraft import ParameterError
    from psd_reference.laws import LawError
    good = OLEO_FILE.read_text()
    with pytest.raises(LawError, match="'n' .* outside 1-2"):
        OleoStrut(**{**load_aircraft(OLEO_FILE).nonlinear["main"].values(), "n": 0.5})
    with pytest.raises(LawError, match="sweeps .* not less than the gas volume"):
        OleoStrut(**{**load_aircraft(OLEO_FILE).nonlinear["main"].values(), "V0": 0.01})
    bad = tmp_path / "bad.toml"
    bad.write_text(good.replace("p_atm = 101325.0   # Pa\nS = 0.25", "S = 0.25", 1))
    with pytest.raises(ParameterError, match="missing field 'nonlinear.nose.p_atm'"):
        load_aircraft(bad)
    nolimits = tmp_path / "nolimits.toml"
    head = good[:good.index("[strut_limits]")] + good[good.index("[aero]"):]
    nolimits.write_text(head)
    with pytest.raises(ParameterError, match="missing table 'strut_limits.nose' .*oleo"):
        OleoStrut.calibration_inputs(load_aircraft(nolimits), "nose")


def test_calibrate_law_oleo_writes_the_shipped_file(tmp_path, cli):
    """The shipped b737-800-oleo.toml is `taxisim calibrate --aircraft b737-800 --law oleo --write` of the
    B737-800 file, byte for byte: its copy of the B737-800 data cannot drift (if this fails, regenerate it
    with that command)."""
    out = tmp_path / "oleo.toml"
    code, text, err = cli("calibrate", "--aircraft", "b737-800", "--law", "oleo", "--write", str(out))
    assert code == 0, err
    assert "p_st = 1e+07 Pa, n = 1.1, Ce/Cc = 2" in text
    assert out.read_text() == OLEO_FILE.read_text()
    code, _, err = cli("calibrate", "--law", "linear")
    assert code == 2 and "not a strut law to calibrate; valid: cubic, oleo" in err


@pytest.fixture(scope="module")
def runs(ac):
    from mbs import excitation, scenarios, simulate
    from profiles.psd_models import get_preset
    sc = scenarios.taxi(100.0 * KMH, 3.0)
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=3, taper_length=5.0)
    return {e: simulate.run(ac, sc, exc, engine=e) for e in ("exudyn", "fast")}


def test_both_engines_run_the_oleo_law_and_agree(ac, runs, printed):
    """`taxisim run`'s engines on the oleo file agree to SPEC 12's 0.1 % relative rms on every series, and
    their strut forces are SPEC 17's force of their strokes."""
    from mbs.outputs import SERIES
    ex, fa = runs["exudyn"], runs["fast"]
    for name in SERIES:
        a, b = ex.series[name], fa.series[name]
        assert np.sqrt(np.mean((a - b) ** 2)) <= ENGINE_RTOL * np.sqrt(np.mean(a ** 2)), name
    for run in (ex, fa):
        for g, key, W in (("n", "nose", strut_loads(printed)[0]), ("r", "main", strut_loads(printed)[1])):
            p = printed["nonlinear"][key]
            s = static_stroke(p, W) + run.series[f"stroke_{g}"]
            np.testing.assert_allclose(run.series[f"strut_force_{g}"],
                                       spec_force(s, run.series[f"stroke_vel_{g}"], p), rtol=1e-10, atol=1e-3)


def test_strut_limits_edited_after_the_calibration_make_the_laws_stale(tmp_path):
    """The oleo law takes its static stroke and stroke from [strut_limits] (SPEC section 17). Its [strut]
    linearisation does not see them, so an edit of [strut_limits] after the calibration is seen by comparing
    the law's own static stroke from full extension (at the taxi static strut load) and S minus it with the
    file's extension and compression: the nose extension 0.175 -> 0.15 m is named, the compression (0.075 m,
    which S - 0.175 still is) is not, the laws are recalibrated, and with keep_file_laws the warning names it."""
    from psd_reference.statlin import resolve_gear_laws

    text = OLEO_FILE.read_text()
    old = "[strut_limits.nose]\ncompression = 0.075   # to fully compressed (0.30 x 0.25 m)\nextension = 0.175"
    assert old in text
    path = tmp_path / "edited-oleo.toml"
    path.write_text(text.replace(old, old.replace("extension = 0.175", "extension = 0.15"), 1))
    assert resolve_gear_laws(load_aircraft(OLEO_FILE)).source == "file"  # the shipped file is consistent
    res = resolve_gear_laws(load_aircraft(path))
    assert res.source == "recalibrated"
    assert set(res.mismatch) == {"calibration_inputs.nose.extension_m"}
    declared, implied, rel = res.mismatch["calibration_inputs.nose.extension_m"]
    assert declared == 0.15 and implied == pytest.approx(0.175, rel=1e-12) and rel == pytest.approx(0.025 / 0.175)
    assert "[calibration_inputs.nose] extension_m 0.175 -> 0.15" in res.note
    assert res.laws[0].S == pytest.approx(0.225)  # recalibrated from the edited limits: 0.15 + 0.075 m
    kept = resolve_gear_laws(load_aircraft(path), keep_file_laws=True)
    assert kept.source == "file (kept, stale)" and "calibration_inputs.nose.extension_m" in kept.note
