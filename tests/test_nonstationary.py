import numpy as np
import pytest

from profiles.psd_models import ISO8608PSD, TabulatedPSD, get_preset
from psd_reference.aircraft import load_aircraft, static_loads
from psd_reference.linear_model import response_key
from psd_reference.nonstationary import (
    RunwayRun,
    chi2_interval,
    constant_speed_run,
    default_positions,
    evolutionary_psd,
    finite_window_factor,
    memory_time,
    roll,
    scenario_aircraft,
    uniform_motion,
    variance_confidence_interval,
    window_edges,
    window_prediction,
)
from psd_reference.pem import pem_response
from tests.canonical import SPEED_REF

MAIN = ("CGA", "PSA", "NGDLC", "MGDLC")
AC = load_aircraft()  # the B737-800: its [rolls] and [aero] are SPEC section 9's
TAKEOFF, LANDING = roll("takeoff", AC), roll("landing", AC)


def test_scenarios_follow_spec_section_9():
    assert TAKEOFF.speed(2500.0) * 3.6 == pytest.approx(260.0, rel=2e-3)
    assert TAKEOFF.speed(0.0) == 0.0 and TAKEOFF.mass_case == "takeoff"
    assert LANDING.v0_mps * 3.6 == pytest.approx(220.0) and LANDING.accel_mps2 == -1.86
    assert LANDING.stop_distance_m == pytest.approx(1003.9, abs=0.1)  # "about 1000 m to rest"
    assert LANDING.speed(LANDING.length_m) == pytest.approx(0.0, abs=1e-6)
    for run in (TAKEOFF, LANDING):
        s = np.linspace(0, run.length_m, 7)
        t = run.time(s)
        np.testing.assert_allclose(run.position(t), s, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(run.speed_at_time(t), run.speed(s), atol=1e-9)
    # lift 0.5 rho S CL v^2 at the end of the takeoff roll: about a fifth of the takeoff weight
    lift = TAKEOFF.lift(2500.0)
    assert lift == pytest.approx(0.5 * 1.225 * 124.6 * 0.4 * TAKEOFF.speed(2500.0) ** 2)
    assert 0.20 < lift / (78245 * 9.80665) < 0.21
    assert roll("landing", AC) == LANDING
    with pytest.raises(ValueError, match="unknown roll 'ferry'; valid: takeoff, landing"):
        roll("ferry", AC)


@pytest.mark.parametrize("kw,match", [
    (dict(v0_mps=0.0, accel_mps2=-1.0), "starts at rest"),
    (dict(v0_mps=10.0, accel_mps2=-1.0, length_m=100.0), "exceeds the stop distance 50 m"),
    (dict(v0_mps=-1.0), "need v0 >= 0"),
    (dict(length_m=float("nan")), "length_m must be finite"),
])
def test_run_validation(kw, match):
    args = dict(name="x", v0_mps=10.0, accel_mps2=1.0, length_m=10.0, mass_case="taxi") | kw
    with pytest.raises(ValueError, match=match):
        RunwayRun(**args)


def _spec_matrices(ac):
    """M, C, K of SPEC section 2 written out here: sum_i K_i g_i g_i^T plus the tyres (not linear_model)."""
    g = {"n": np.array([1, ac.d, 0, -1, 0, 0.0]), "r": np.array([1, -ac.e, ac.b, 0, -1, 0.0]),
         "l": np.array([1, -ac.e, -ac.a, 0, 0, -1.0])}
    K = sum(k * np.outer(g[i], g[i]) for i, k in zip("nrl", (ac.Kn, ac.Kr, ac.Kl)))
    C = sum(c * np.outer(g[i], g[i]) for i, c in zip("nrl", (ac.Cn, ac.Cr, ac.Cl)))
    K = K + np.diag([0, 0, 0, ac.kn, ac.kr, ac.kl])
    C = C + np.diag([0, 0, 0, ac.cn, ac.cr, ac.cl])
    M = np.diag([ac.Ms, ac.Ip, ac.Ir, ac.mn, ac.mr, ac.ml])
    return M, C, K


def test_scenario_masses_and_memory_time():
    """The memory time is the longest decay time 1/|Re lambda| of the underdamped modes: derived here from
    the generalised eigenproblem ``(lambda^2 M + lambda C + K) x = 0`` of SPEC section 2's matrices, as the
    pencil ``[[0, I], [-K, -C]] - lambda [[I, 0], [0, M]]`` (no inverse of M, no linear_model)."""
    from scipy import linalg

    assert scenario_aircraft(TAKEOFF, AC).Ms == 78245 and scenario_aircraft(LANDING, AC).Ms == 65317
    for run in (TAKEOFF, LANDING):
        ac = scenario_aircraft(run, AC)
        M, C, K = _spec_matrices(ac)
        I, Z = np.eye(6), np.zeros((6, 6))
        lam = linalg.eig(np.block([[Z, I], [-K, -C]]), np.block([[I, Z], [Z, M]]), right=False)
        osc = lam[np.abs(lam.imag) > 1e-9 * np.abs(lam)]
        slow = osc[np.argmax(-1.0 / osc.real)]
        tau = -1.0 / slow.real
        print(f"{run.name}: slowest underdamped mode {abs(slow) / (2 * np.pi):.3f} Hz, zeta "
              f"{-slow.real / abs(slow):.3f}: tau = {tau:.4f} s")
        assert memory_time(ac) == pytest.approx(tau, rel=1e-9)


def test_default_positions_and_landing_stop():
    ac = scenario_aircraft(TAKEOFF, AC)
    tau = memory_time(ac)
    s = default_positions(TAKEOFF, 10.0, tau)
    assert s.size == 250 and s[0] == 10.0 and s[-1] == 2500.0  # s = 0 is at rest
    s = default_positions(LANDING, 10.0, memory_time(scenario_aircraft(LANDING, AC)))
    v = LANDING.speed(s)
    assert s[0] == 0.0 and s[-1] == 990.0
    # the next grid point would violate |a| tau / v <= 0.2
    assert abs(LANDING.accel_mps2) * tau / LANDING.speed(1000.0) > 0.2 >= abs(LANDING.accel_mps2) * tau / v[-1]
    with pytest.raises(ValueError, match="ds must be positive"):
        default_positions(TAKEOFF, 0.0)


@pytest.mark.parametrize("pavement", ["asphalt-china", "cement-china", "iso-c"])
@pytest.mark.parametrize("coherence", ["isotropic", "full", "independent"])
def test_constant_speed_equals_stationary_pem_at_every_s(pavement, coherence):
    """a = 0: S_y(f; s) is the stationary PEM (eigen pseudo-excitations) at every position."""
    ac = load_aircraft("b737-800", "takeoff")
    road = get_preset(pavement)
    run = constant_speed_run(SPEED_REF, 500.0, "takeoff")
    pem = pem_response(ac, road, SPEED_REF, coherence)
    for exact, rtol in ((True, 1e-10), (False, 1e-6)):
        evo = evolutionary_psd(ac, road, run, ds=50.0, coherence_kind=coherence, exact_coherence=exact)
        assert evo.s_m.size == 11 and np.all(evo.speed_mps == SPEED_REF)
        for name in MAIN:
            key = response_key(name)
            scale = pem.psd[key].max()
            np.testing.assert_allclose(evo.psd[name], np.broadcast_to(pem.psd[key], evo.psd[name].shape),
                                       rtol=rtol, atol=rtol * 1e-3 * scale)
            np.testing.assert_allclose(evo.variance[name], pem.variance[key], rtol=rtol)


def test_accelerating_run_is_pem_at_the_local_speed():
    """Frozen method: the row at s is the stationary PEM at v(s), for takeoff and landing."""
    road = get_preset("cement-abroad")
    for run in (TAKEOFF, LANDING):
        ac = scenario_aircraft(run, AC)
        evo = evolutionary_psd(ac, road, run, spatial_band=(0.01, 10.0))
        for i in (0, evo.s_m.size // 3, -1):
            pem = pem_response(ac, road, float(evo.speed_mps[i]), spatial_band=(0.01, 10.0))
            for name in MAIN:
                np.testing.assert_allclose(evo.psd[name][i], pem.psd[response_key(name)], rtol=1e-6,
                                           atol=1e-9 * pem.psd[response_key(name)].max())
                assert evo.sigma[name][i] == pytest.approx(pem.rms[response_key(name)], rel=1e-6)


def test_tabulated_psd_slope_jumps_are_evaluated_exactly():
    """Interpolated coherence stays accurate at the slope discontinuities of a tabulated PSD."""
    n = np.geomspace(0.005, 20, 9)
    road = TabulatedPSD(n, 1e-6 * 0.1 / (0.0009**2.24 + n**2.24) * (1 + 0.3 * np.sin(np.arange(9))))
    ac = scenario_aircraft(LANDING, AC)
    a = evolutionary_psd(ac, road, LANDING, ds=50.0)
    b = evolutionary_psd(ac, road, LANDING, ds=50.0, exact_coherence=True)
    for name in MAIN:
        np.testing.assert_allclose(a.psd[name], b.psd[name], rtol=1e-6, atol=1e-9 * b.psd[name].max())


def test_result_fields_and_lift():
    evo = evolutionary_psd(scenario_aircraft(TAKEOFF, AC), get_preset("asphalt-china"), TAKEOFF, ds=100.0,
                           responses=("CGA", "stroke_n"))
    assert evo.responses == ("CGA", "stroke_n") and evo.psd["CGA"].shape == (25, 2991)
    np.testing.assert_allclose(evo.time_s, np.sqrt(2 * evo.s_m / 1.04))
    np.testing.assert_allclose(evo.epsilon, 1.04 * evo.condition["memory_time_s"] / evo.speed_mps)
    # lift lowers the static loads, the sum by exactly the lift
    rest = np.sum(static_loads(scenario_aircraft(TAKEOFF, AC)))
    np.testing.assert_allclose(rest - evo.static_loads_N.sum(axis=1), evo.lift_N, rtol=1e-12)
    with pytest.raises(AttributeError):
        evo.scenario = "x"  # frozen
    s = evo.summary()
    assert s["scenario"] == "takeoff" and len(s["sigma"]["CGA"]) == 25


@pytest.mark.parametrize("kw,match", [
    (dict(positions=[10, 3000]), "beyond the run length"),
    (dict(positions=[-1.0]), "finite positions >= 0"),
    (dict(positions=[0.0]), "speed is zero at s = 0 m"),
    (dict(responses=("CGA", "XYZ")), "unknown response 'XYZ'"),
    (dict(coherence_kind="partial"), "unknown coherence model 'partial'"),
])
def test_evolutionary_psd_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        evolutionary_psd(scenario_aircraft(TAKEOFF, AC), get_preset("asphalt-china"), TAKEOFF, **kw)


def test_window_prediction_stationary_closed_form():
    """At constant speed the window mean is sigma^2 and the dof is 2 B_e T (Bendat and Piersol 8.2)."""
    road = ISO8608PSD(gd0=256e-6)
    run = constant_speed_run(20.0, 400.0)
    evo = evolutionary_psd(load_aircraft(), road, run, ds=10.0)
    edges = window_edges(0.0, 400.0, 100.0)
    assert edges.tolist() == [[0, 100], [100, 200], [200, 300], [300, 400]]
    assert window_edges(0.0, 400.0, 400.0).tolist() == [[0, 400]]
    with pytest.raises(ValueError, match=r"window of 500 m is longer than the run's 400 m \(from 0 to 400 m\)"):
        window_edges(0.0, 400.0, 500.0)
    pred = window_prediction(evo, edges)
    long = window_prediction(evo, edges, finite_window=False)
    np.testing.assert_allclose(pred.duration_s, 5.0)
    for name in MAIN:
        np.testing.assert_allclose(pred.variance[name], evo.variance[name][0], rtol=1e-12)
        np.testing.assert_allclose(long.dof[name], 2 * evo.stat_bandwidth_hz[name][0] * 5.0, rtol=1e-12)
        # a 5 s window is not much longer than the correlation time: fewer samples of scatter, more dof
        c = finite_window_factor(evo.freq, evo.psd[name][0], 5.0)
        assert 0.5 < c[0] < 1.0
        np.testing.assert_allclose(pred.dof[name], long.dof[name] / c[0], rtol=1e-12)
        # B_e = (int S)^2 / int S^2 lies between 0 and the band width
        assert 0 < evo.stat_bandwidth_hz[name][0] < 29.9
    lo, hi = pred.interval("CGA", n_runs=4)
    var, nu = pred.variance["CGA"], 4 * pred.dof["CGA"]
    assert np.all(lo < var) and np.all(var < hi)
    # the two interval forms are dual: the prediction lies inside the estimate's interval iff the
    # estimate lies inside the prediction's acceptance interval
    for est in (lo * 0.999, lo * 1.001, hi * 0.999, hi * 1.001):
        a, b = variance_confidence_interval(est, nu)
        inside_acc = (lo <= est) & (est <= hi)
        np.testing.assert_array_equal((a <= var) & (var <= b), inside_acc)
    with pytest.raises(ValueError, match="not covered"):
        window_prediction(evo, [[350.0, 450.0]])
    with pytest.raises(ValueError, match="confidence"):
        chi2_interval(1.0, 10.0, 1.5)


def test_window_prediction_weights_time_not_distance():
    """Takeoff: a window's mean is the time average of sigma^2 (slow metres count more)."""
    ac = scenario_aircraft(TAKEOFF, AC)
    evo = evolutionary_psd(ac, get_preset("asphalt-china"), TAKEOFF, ds=1.0, positions=np.arange(100, 301.0))
    pred = window_prediction(evo, [[100.0, 300.0]])
    t = TAKEOFF.time(np.array([100.0, 300.0]))
    assert pred.duration_s[0] == pytest.approx(t[1] - t[0], rel=1e-5)
    tt = np.linspace(t[0], t[1], 20001)
    ref = np.trapezoid(np.interp(TAKEOFF.position(tt), evo.s_m, evo.variance["CGA"]), tt) / (t[1] - t[0])
    assert pred.variance["CGA"][0] == pytest.approx(ref, rel=1e-5)
    distance_mean = np.trapezoid(evo.variance["CGA"], evo.s_m) / 200.0
    assert abs(pred.variance["CGA"][0] / distance_mean - 1) > 1e-3  # the weighting matters


def test_uniform_motion_is_the_one_roll_kinematics():
    """Issue 21: one roll kinematics. From 10 m/s at -2 m/s^2: at 2 s, 16 m and 6 m/s; rest at 5 s after
    25 m, held there (v = 0, a = 0); from rest at +1.5 m/s^2: 3 m and 3 m/s at 2 s (closed form)."""
    s, v, a = uniform_motion(10.0, -2.0, np.array([0.0, 2.0, 5.0, 6.0]))
    np.testing.assert_allclose(s, [0.0, 16.0, 25.0, 25.0], rtol=1e-15)
    np.testing.assert_allclose(v, [10.0, 6.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_array_equal(a, [-2.0, -2.0, 0.0, 0.0])
    s, v, a = uniform_motion(0.0, 1.5, np.array([2.0]))
    assert (s[0], v[0], a[0]) == (3.0, 3.0, 1.5)
    # the roll and the time-domain scenario are views of it: v(s(t)) = sqrt(v0^2 + 2 a s) is v(t)
    from mbs.scenarios import from_roll
    run = RunwayRun("landing", v0_mps=61.0, accel_mps2=-1.86, length_m=1000.0, mass_case="landing")
    t = np.linspace(0.0, 30.0, 61)
    np.testing.assert_allclose(run.speed(run.position(t)), run.speed_at_time(t), rtol=1e-12, atol=1e-9)
    sc_s, sc_v, _ = from_roll(run).kinematics(t)
    np.testing.assert_array_equal(sc_s, run.position(t))
    np.testing.assert_array_equal(sc_v, run.speed_at_time(t))
    assert run.position_at_speed(30.0) == pytest.approx((30.0**2 - 61.0**2) / (2 * -1.86), rel=1e-15)
