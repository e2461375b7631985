"""Time-domain runs: step response against an independent matrix-exponential solution, lift-off,
statistics definitions, solver failure."""
from __future__ import annotations

import exudyn  # noqa: E402,F401 (a hard dependency: a broken install fails, never skips)
import numpy as np
import pytest
from scipy.linalg import expm

from mbs import excitation, scenarios, simulate, statistics  # noqa: E402
from profiles.profile_io import Profile  # noqa: E402
from profiles.psd_models import get_preset  # noqa: E402
from psd_reference.aircraft import load_aircraft, static_loads  # noqa: E402
from psd_reference.linear_model import system_matrices  # noqa: E402


@pytest.fixture(scope="module")
def ac():
    return load_aircraft("b737-800", "taxi")


class SmoothStepInputs:
    """Analytic wheel inputs: q_j = Q_j (3 s^2 - 2 s^3), s = t/Tr on [0, Tr], then Q_j (a C1 step)."""

    provenance = {"source": "test: smooth step"}
    contact_length = None

    def __init__(self, amplitude, rise, speed):
        self.Q = np.asarray(amplitude, float)
        self.rise = rise
        self.speed = speed

    def check_distance(self, distance):
        pass

    def time_inputs(self, s, v):
        t = np.asarray(s, float) / self.speed
        x = np.clip(t / self.rise, 0.0, 1.0)[:, None]
        q = self.Q * (3 * x**2 - 2 * x**3)
        dq = self.Q * (6 * x - 6 * x**2) / self.rise
        return q, dq


def _reference_step_response(ac, amplitude, rise, t):
    """SPEC section 2's linear model under the smooth step, integrated exactly by matrix exponentials.

    State y = [X, X'] with y' = A y + B u, u = [q, q']; on [0, Tr] u is a cubic in t, carried exactly by
    the augmented system z = [y, 1, t, t^2, t^3]; after Tr, u is constant.
    """
    sysm = system_matrices(ac)
    n = 6
    Minv = np.linalg.inv(sysm.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ sysm.K, -Minv @ sysm.C]])
    B = np.vstack([np.zeros((n, 6)), Minv @ np.hstack([sysm.Kt, sysm.Ct])])
    Q = np.asarray(amplitude, float)
    # q = Q (3 t^2/Tr^2 - 2 t^3/Tr^3), q' = Q (6 t/Tr^2 - 6 t^2/Tr^3) in the basis [1, t, t^2, t^3]
    U = np.zeros((6, 4))
    U[:3, 2] = 3 * Q / rise**2
    U[:3, 3] = -2 * Q / rise**3
    U[3:, 1] = 6 * Q / rise**2
    U[3:, 2] = -6 * Q / rise**3
    N = np.diag([1.0, 2.0, 3.0], k=-1)  # d/dt [1, t, t^2, t^3] = N @ [1, t, t^2, t^3]
    Aug = np.block([[A, B @ U], [np.zeros((4, 12)), N]])
    z0 = np.concatenate([np.zeros(12), [1.0, 0.0, 0.0, 0.0]])
    u_end = np.concatenate([Q, np.zeros(3)])
    A2 = np.block([[A, (B @ u_end)[:, None]], [np.zeros((1, 13))]])
    dt = t[1] - t[0]
    n_rise = int(round(rise / dt))
    assert abs(n_rise * dt - rise) < 1e-12 and np.allclose(np.diff(t), dt)
    step1, step2 = expm(Aug * dt), expm(A2 * dt)  # exact one-interval propagators
    out = np.empty((t.size, 12))
    acc = np.empty((t.size, 6))
    z = z0.copy()
    w = None
    for k in range(t.size):
        if k <= n_rise:
            y, u = z[:12], U @ z[12:]
            if k == n_rise:
                w = np.concatenate([z[:12], [1.0]])
            z = step1 @ z
        else:
            w = step2 @ w
            y, u = w[:12], u_end
        out[k] = y
        acc[k] = (A @ y + B @ u)[6:]
    return out, acc


def test_linear_step_response_matches_matrix_exponential(ac):
    """Linear mode (Table 2 laws) under a 20 ms smooth step of the nose and right-main roads."""
    amplitude = (0.01, 0.004, 0.0)
    rise, speed, duration = 0.02, 1.0, 3.0
    inputs = SmoothStepInputs(amplitude, rise, speed)
    res = simulate.run(ac, scenarios.taxi(speed, duration), inputs, mode="linear", output_dt=1e-3)
    ref, acc = _reference_step_response(ac, amplitude, rise, res.t)
    pairs = {"zs": ref[:, 0], "theta": ref[:, 1], "phi": ref[:, 2], "CGA": acc[:, 0],
             "PSA": acc[:, 0] + ac.xp * acc[:, 1],
             "stroke_n": ref[:, 3] - (ref[:, 0] + ac.d * ref[:, 1]),
             "stroke_r": ref[:, 4] - (ref[:, 0] - ac.e * ref[:, 1] + ac.b * ref[:, 2])}
    W = static_loads(ac)
    q, dq = inputs.time_inputs(res.t * speed, np.full(res.t.size, speed))
    pairs["NGDLC"] = (ac.kn * (q[:, 0] - ref[:, 3]) + ac.cn * (dq[:, 0] - ref[:, 9])) / W[0]
    for name, expect in pairs.items():
        err = np.max(np.abs(res.series[name] - expect)) / np.max(np.abs(expect))
        assert err < 1e-3, f"{name}: max error {err:.2e} of its peak"
    # the applied inputs are the analytic ones
    assert np.max(np.abs(res.q - q)) < 1e-15


def _bump_excitation(ac, height, length=2.0, at=60.0, total=400.0):
    x = np.arange(0.0, total, 0.05)
    z = np.where(np.abs(x - at) < length / 2, 0.5 * height * (1 + np.cos(2 * np.pi * (x - at) / length)), 0.0)
    prof = Profile(x=x, tracks=np.vstack([z, z, z]), y_offsets=np.array(ac.wheel_y),
                   provenance={"test": f"cosine bump {height} m"})
    return excitation.from_profile(ac, prof)


def test_huge_bump_lifts_the_wheels_off_and_is_counted(ac):
    exc = _bump_excitation(ac, height=0.25)
    res = simulate.run(ac, scenarios.taxi(100 / 3.6, 6.0), exc, mode="nonlinear")
    # a 25 cm bump at 100 km/h throws the light nose wheel (static tyre deflection 8 cm) off the ground
    assert res.liftoff_events["n"] >= 1
    assert res.liftoff_total == sum(res.liftoff_events.values())
    for g in "nrl":
        off = res.series[f"tyre_deflection_{g}"] <= 0
        assert np.all(res.series[f"tyre_force_{g}"][off] == 0.0)  # an airborne tyre carries nothing
    # the linear mode's tyre pulls instead (counted the same way, force negative)
    lin = simulate.run(ac, scenarios.taxi(100 / 3.6, 6.0), exc, mode="linear")
    assert lin.liftoff_total >= 1
    assert np.min(lin.series["tyre_force_n"]) < 0


def test_typical_roughness_has_no_liftoff_and_matches_pem_roughly(ac):
    """Default condition for 40 s: no lift-off; band-limited rms near the PEM's (statistical check).

    The rms from ~30 s of record (Welch, 20 s segments) scatters by roughly 1/sqrt(nu/2) ~ 30 % at one
    sigma for the narrowest-band response (CGA); a factor-2 window is > 2 sigma for every response.
    """
    from psd_reference.pem import pem_response
    sc = scenarios.taxi(100 / 3.6, 40.0)
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=3)
    res = simulate.run(ac, sc, exc)
    assert res.liftoff_total == 0
    st = statistics.response_statistics(res)
    pem = pem_response(ac, get_preset("asphalt-china"), 100 / 3.6, spatial_band=(0.01, 10.0))
    for k in ("CGA", "PSA", "NGDLC", "MGDLC_R"):
        assert 0.5 < st.rms[k] / pem.rms[k] < 2.0, k
    # SPEC section 11: the full-band NGDLC is several times its 0.1-30 Hz value (tyre damping)
    assert st.rms_full["NGDLC"] > 2.0 * st.rms["NGDLC"]


def test_solver_divergence_is_an_error_with_the_time_reached(ac):
    """RK4 at 20 ms is beyond the overdamped wheel modes' stability limit (~5 ms): it must not return NaN."""
    sc = scenarios.taxi(100 / 3.6, 4.0)
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=1)
    with pytest.raises(simulate.SimulationError, match=r"at t = [0-9.]+ s.*smaller step"):
        simulate.run(ac, sc, exc, step=0.02, output_dt=0.02)


def test_step_must_divide_output_interval(ac):
    sc = scenarios.taxi(10.0, 1.0)
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=1)
    with pytest.raises(ValueError, match="must divide the output interval"):
        simulate.run(ac, sc, exc, step=3e-4)


def _fake_result(t, series, stats_start=0.0, dt=1e-3, stats_end=None):
    return simulate.RunResult(t=t, s=t, v=np.ones_like(t), q=np.zeros((t.size, 3)), dq=np.zeros((t.size, 3)),
                              series=series, liftoff_events={}, zero_force_events={}, stats_start=stats_start,
                              timing={}, settings={"output_dt_s": dt}, stats_end=stats_end)


def test_statistics_of_a_sine_in_and_out_of_band():
    """A 5 Hz sine of amplitude A: band rms = rms_full = A/sqrt 2, peak = peak_full = A; at 50 Hz the band rms
    and peak are ~0.

    The record ends on a steep sine: a zero-phase filter's end effect there (44 % of the 50 Hz amplitude in
    the band-limited record's last samples) is why a run has a run-out after its statistics window; here
    the window ends 2 s before the record (as a run's). The band peak's tolerance: the sines are not on the
    mirrored record's DFT grid and its ends have a slope jump, whose leakage below 0.1 Hz the brick wall
    removes everywhere (a slow ripple): measured 9e-3, allowed 2e-2.
    """
    t = np.arange(0, 70.0, 1e-3)
    A = 0.3
    series = {"CGA": A * np.sin(2 * np.pi * 5 * t), "PSA": A * np.sin(2 * np.pi * 50 * t)}
    st = statistics.response_statistics(_fake_result(t, series, stats_start=10.0, stats_end=68.0),
                                        names=("CGA", "PSA"))
    # 20 s segments hold whole periods: the Hann-windowed density integrates to the mean square exactly,
    # up to the window's leakage beyond 30 Hz (none for a line at 5 Hz)
    assert st.rms["CGA"] == pytest.approx(A / np.sqrt(2), rel=1e-6)
    assert st.rms_full["CGA"] == pytest.approx(A / np.sqrt(2), rel=1e-4)
    assert st.peak_full["CGA"] == pytest.approx(A, rel=1e-4)
    assert st.peak["CGA"] == pytest.approx(A, rel=2e-2)
    assert st.rms["PSA"] < 1e-6 * A and st.peak["PSA"] < 1e-2 * A
    assert st.window == pytest.approx((10.0, 68.0))
    assert st.window[0] == pytest.approx(10.0)


def test_default_step_follows_speed():
    # the rule: 0.5 ms up to 100 km/h, 0.5 ms x 100/v above, rounded down to a whole division of 1 ms
    for kmh in (50.0, 100.0, 150.0, 260.0):
        target = 5e-4 * min(1.0, 100.0 / kmh)
        expected = 1e-3 / np.ceil(1e-3 / target - 1e-9)  # 260 km/h: 0.192 ms -> 1 ms / 6
        assert simulate.default_step(kmh / 3.6) == pytest.approx(expected, rel=1e-12)
        assert simulate.default_step(kmh / 3.6) <= target * (1 + 1e-12)


@pytest.mark.parametrize("case", ["typical", "bump", "linear"])
def test_outputs_from_states_equal_exudyn_connector_forces_and_accelerations(ac, case):
    """Forces formed in numpy from the written state equal Exudyn's connector forces; CGA its heave
    acceleration. PSA uses SPEC's small-angle pitch, so it differs from the rigid body's rotation
    accelerations by terms of order (angle) ~ 1e-3 of the response."""
    sc = scenarios.taxi(100 / 3.6, 6.0)
    if case == "bump":
        exc = _bump_excitation(ac, 0.25)
    else:
        exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=2)
    res = simulate.run(ac, sc, exc, mode="linear" if case == "linear" else "nonlinear", check_forces=True)
    worst = res.settings["force_check_max_rel"]
    for g in "nrl":
        assert worst[f"strut_{g}"] < 1e-12
        # the tyre sees the Hermite piece's end value, the output the spline's sample: rounding of q
        assert worst[f"tyre_{g}"] < 1e-8
    assert worst["CGA"] < 1e-12
    assert worst["PSA"] < 1e-3


def test_binary_solution_reader_equals_exudyn_loader(ac, tmp_path):
    import exudyn as exu
    from exudyn.utilities import LoadSolutionFile

    from mbs.model import build_model
    model = build_model(ac, "linear", road=(0.01, 0.0, 0.0))
    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps = 200
    ss.timeIntegration.endTime = 0.2
    path = str(tmp_path / "sol.bin")
    simulate._solution_file_settings(ss, path, 0.002)
    model.mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.RK44)
    ours = simulate.read_binary_solution(path)
    ref = LoadSolutionFile(path, verbose=False)["data"]
    assert ours.shape == (101, 19)
    assert np.array_equal(ours, ref)
    assert np.max(np.abs(ours[:, 7])) > 1e-3  # the nose wheel moved: not a file of zeros


def _accuracy(ac, duration, seed=1, refine=8):
    """max |CGA(h) - CGA(h / refine)| / max |CGA(h / refine)| at the default step h, and h."""
    sc = scenarios.taxi(100 / 3.6, duration)
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=seed)
    coarse = simulate.run(ac, sc, exc)  # the default step
    step = coarse.settings["step_s"]
    fine = simulate.run(ac, sc, exc, step=step / refine)
    a, b = coarse.series["CGA"], fine.series["CGA"]
    return np.max(np.abs(a - b)) / np.max(np.abs(b)), step


def rk4_share(refine: int) -> float:
    """The share of the step-h error that the difference to a run at h / refine shows: RK4's global error
    is C h^4, so CGA(h) - CGA(h / r) = (1 - r^-4) (CGA(h) - CGA(exact))."""
    return 1.0 - refine**-4.0


def test_default_step_accuracy_against_a_quarter_of_the_step(ac):
    """Issue 4: max |delta CGA| <= 1 % of peak |CGA| at the default step (15 s of the default taxi), the
    error of the default step measured against a quarter step: its difference shows 1 - 4^-4 = 99.6 % of
    the error, so the bound on it is 1 % x that (the 60 s slow check uses an eighth, 99.98 %)."""
    err, step = _accuracy(ac, 15.0, refine=4)
    print(f"max |delta CGA| / peak: {err:.2e}")
    assert step == pytest.approx(5e-4)
    assert err <= 0.01 * rk4_share(4)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_default_step_accuracy_60_s(ac, seed):
    err, _ = _accuracy(ac, 60.0, seed, refine=8)
    assert err <= 0.01 * rk4_share(8)


# --- scenarios (SPEC section 9) ---

def test_takeoff_and_landing_kinematics_follow_spec_9():
    to = scenarios.takeoff(load_aircraft())
    s, v, a = to.kinematics(np.array([to.duration]))
    assert s[0] == pytest.approx(2500.0, rel=1e-12) and v[0] * 3.6 == pytest.approx(260.0, abs=0.5)  # SPEC rounds 259.6
    assert to.mass_case == "takeoff" and to.cl == 0.4
    ld = scenarios.landing(load_aircraft())
    s, v, _ = ld.kinematics(np.array([0.0, ld.duration]))
    assert v[0] * 3.6 == pytest.approx(220.0) and v[1] == pytest.approx(1.0)
    # v(s) = sqrt(v0^2 + 2 a s)
    t = np.linspace(0, ld.duration, 7)
    s, v, _ = ld.kinematics(t)
    assert np.allclose(v, np.sqrt((220 / 3.6) ** 2 - 2 * 1.86 * s))
    assert ld.lift(np.array([0.0]))[0] == pytest.approx(0.5 * 1.225 * 124.6 * 0.1 * (220 / 3.6) ** 2)


@pytest.mark.parametrize("name", ["takeoff", "landing"])
def test_time_domain_scenarios_are_the_frozen_speed_runs(name):
    """mbs.scenarios and psd_reference.nonstationary describe the same takeoff and landing (one definition)."""
    from psd_reference.nonstationary import roll
    run, sc = roll(name, load_aircraft()), getattr(scenarios, name)(load_aircraft())
    assert (sc.v0, sc.accel, sc.cl, sc.mass_case) == (run.v0_mps, run.accel_mps2, run.lift_coefficient,
                                                      run.mass_case)
    s, v, _ = sc.kinematics(np.linspace(0.0, sc.duration, 9))
    np.testing.assert_allclose(run.speed(s), v, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(sc.lift(np.linspace(0.0, sc.duration, 9)), run.lift(s), rtol=1e-9)


def test_speed_history_is_integrated_exactly(tmp_path):
    path = tmp_path / "v.csv"
    path.write_text("t_s,v_mps\n0,10\n4,30\n10,30\n")
    sc = scenarios.from_speed_history(path)
    s, v, a = sc.kinematics(np.array([2.0, 4.0, 10.0]))
    assert v.tolist() == [20.0, 30.0, 30.0]
    assert s.tolist() == pytest.approx([30.0, 80.0, 260.0])
    assert a[0] == pytest.approx(5.0)


@pytest.mark.parametrize("text, message", [
    ("0 10\n", r"expected at least 2 data lines \(t \[s\], v \[m/s\]\), found 1"),
    ("0 10\n0 12\n", r"line 2, column 1 \('t \[s\]'\): expected a time greater than 0 s on line 1 \(times "
                     r"strictly increasing\)"),
    ("0 10\n1 -1\n", r"line 2, column 2 \('v \[m/s\]'\): expected a speed >= 0 m/s, got -1"),
    ("0 10 3\n1 2 3\n", r"line 1: expected 2 columns \(t \[s\], v \[m/s\]\), found 3"),
    ("0 10\n1 fast\n", r"line 2, column 2 \('v \[m/s\]'\): expected a number, got 'fast'"),
    ("0 10\n1 inf\n", r"line 2, column 2 \('v \[m/s\]'\): expected a finite number, got 'inf'"),
])
def test_bad_speed_history_names_the_problem(tmp_path, text, message):
    """One wording with the other table readers (profiles.tables, issue 21): file, line, column, expected."""
    path = tmp_path / "v.txt"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        scenarios.from_speed_history(path)


def test_speed_history_encodings_as_every_table(tmp_path):
    """Issue 21: a speed history is read as the bump criteria and profiles are (profiles.tables): a Latin-1
    file (a degree sign in a comment) is read (it was refused), a binary one is refused naming it."""
    latin = tmp_path / "v.txt"
    latin.write_bytes("# ground speed at 15 \xb0C\nt [s]; v [m/s]\n0; 10\n4; 30\n".encode("latin-1"))
    t, v = scenarios.read_speed_history(latin)
    assert t.tolist() == [0.0, 4.0] and v.tolist() == [10.0, 30.0]
    binary = tmp_path / "v.bin"
    binary.write_bytes(b"\x00\x01\xff\xfe" * 16)
    with pytest.raises(ValueError, match=r"v.bin: binary file; expected a text table of a speed history"):
        scenarios.read_speed_history(binary)


# --- the lead-in before the scenario (SPEC section 11, issue 13) ---

def _with_lead_in(ac, sc):
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance + sc.run_out_distance, seed=4,
                                 lead_in_m=sc.lead_in_distance)
    return simulate.run(ac, sc, exc, engine="fast"), exc


def test_landing_lead_in_is_run_before_the_scenario_at_220_kmh():
    """The statistics window starts at the scenario's first instant, where the speed is 220 km/h; the 10 s
    lead-in (t < 0, s < 0) runs at 220 km/h with its lift, and a 2 s run-out follows the window."""
    from psd_reference.aircraft import lift_force
    ac = load_aircraft("b737-800", "landing")
    sc = scenarios.landing(ac, 12.0).with_lead_in()
    res, _ = _with_lead_in(ac, sc)
    assert sc.lead_in_s == pytest.approx(10.0) and sc.lead_in_distance == pytest.approx(10 * 220 / 3.6)
    assert res.t[0] == pytest.approx(-10.0) and res.s[0] == pytest.approx(-sc.lead_in_distance)
    i0 = int(np.argmin(np.abs(res.t)))
    assert res.t[i0] == 0.0 and res.s[i0] == 0.0 and res.station[i0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(res.v[res.t <= 0] == pytest.approx(220 / 3.6))
    assert res.t[-1] == pytest.approx(14.0) and res.stats_end == 12.0
    st = statistics.response_statistics(res)
    assert st.window == pytest.approx((0.0, 12.0))
    s = res.summary(st)
    assert s["speed_range_kmh"][1] == pytest.approx(220.0) and s["duration_s"] == pytest.approx(12.0)
    assert s["lead_in"]["speed_kmh"] == pytest.approx(220.0) and s["run_out_s"] == pytest.approx(2.0)
    assert [e["response"] for e in res.summary()["exceedances"]] == ["PSA", "CGA"]  # the 0.4 g default
    # the lift of the lead-in (the run reads scenario.lift on its grid) is that of 220 km/h
    assert res.settings["scenario"]["lead_in_speed_mps"] == pytest.approx(220 / 3.6)
    assert np.allclose(sc.lift(res.t[res.t < 0]), lift_force(220 / 3.6, sc.cl, 124.6, 1.225), rtol=1e-12)


def test_takeoff_lead_in_at_rest_is_the_static_equilibrium():
    """A takeoff starts from rest: its lead-in stands still on untapered roughness (2 s), in the exact static
    equilibrium on the road under the wheels, so nothing moves before t = 0."""
    ac = load_aircraft("b737-800", "takeoff")
    sc = scenarios.takeoff(ac, 12.0).with_lead_in()
    res, _ = _with_lead_in(ac, sc)
    rest = res.t < 0
    assert sc.lead_in_s == scenarios.LEAD_IN_AT_REST_S and np.all(res.v[rest] == 0.0)
    assert np.ptp(res.q[rest], axis=0).max() == 0.0 and np.max(np.abs(res.q[0])) > 1e-4  # rough, still
    # to the static solver's tolerance (1e-6 m/s^2 = 1e-7 g; the solve is exact to ~1e-9)
    assert np.max(np.abs(res.series["CGA"][rest])) < 1e-6 and np.max(np.abs(res.series["PSA"][rest])) < 1e-6
    st = statistics.response_statistics(res)
    assert st.window[0] == 0.0 and st.rms["CGA"] > 0.05


def test_lead_in_of_a_scenario_follows_spec_11():
    assert scenarios.settling_lead_in(100 / 3.6) == 10.0
    assert scenarios.settling_lead_in(4.0) == pytest.approx(12.5)  # 50 m at 4 m/s
    assert scenarios.settling_lead_in(0.5) == scenarios.LEAD_IN_AT_REST_S
    slow = scenarios.taxi(0.5, 20.0).with_lead_in()  # below 1 m/s the lead-in stands still
    assert slow.lead_in_speed == 0.0 and slow.kinematics(np.array([-1.0]))[1][0] == 0.0
    sc = scenarios.taxi(20.0, 30.0)
    assert simulate.lead_in_time(sc) == 10.0 and simulate.lead_in_time(sc.with_lead_in()) == 0.0
    s, v, _ = sc.with_lead_in().kinematics(np.array([-5.0, 31.0]))
    assert s.tolist() == [-100.0, 620.0] and v.tolist() == [20.0, 20.0]


def _measured_profile(ac, n=2001, dx=0.25):
    rng = np.random.default_rng(11)
    x = 478.0 + dx * np.arange(n)
    z = np.cumsum(rng.standard_normal(n)) * 2e-3
    return Profile(x=x, tracks=z[None, :], y_offsets=np.array([0.0]), provenance={"source": "test walk"})


def test_replay_run_up_is_the_point_mirror_and_keeps_every_measured_metre(ac):
    """No measured metre is tapered: the processed profile is unchanged on the file's stations, the run-up is
    z(x0 - u) = 2 z(x0) - z(x0 + u) (tapered at its far end), the run-out likewise, and the nose wheel is on
    the file's first station at s = 0."""
    prof = _measured_profile(ac)
    D = excitation.replay_distance(ac, prof)
    assert D == pytest.approx(prof.length + ac.d + ac.e)
    lead = 200.0
    exc = excitation.measured(ac, prof, D, highpass_wavelength=100.0, lead_in_m=lead, run_out_m=40.0)
    ref = excitation.measured(ac, prof, prof.length - ac.d - ac.e, highpass_wavelength=100.0, taper_length=0.0)
    x, z = exc.profile.x, exc.profile.tracks[0]
    i0 = int(np.argmin(np.abs(x - prof.x[0])))
    inner = z[i0:i0 + prof.x.size]
    processed = ref.profile.tracks[0] + (inner[0] - ref.profile.tracks[0][0])  # the same up to the offset
    assert np.max(np.abs(inner - processed)) < 1e-12
    u = np.arange(1, 200)
    assert np.max(np.abs(z[i0 - u] - (2 * z[i0] - z[i0 + u]))) < 1e-12
    iend = i0 + prof.x.size - 1
    assert np.max(np.abs(z[iend + u] - (2 * z[iend] - z[iend - u]))) < 1e-12
    assert z[0] == 0.0  # the run-up is tapered in at its far end
    assert exc.nose_station([0.0])[0] == pytest.approx(prof.x[0])
    assert exc.wheel_positions([D])[0, 1] == pytest.approx(prof.x[-1])  # the mains reach the last station
    exc.check_range(-lead, D + 40.0)
    with pytest.raises(excitation.ProfileTooShortError, match=r"the run needs 600\.00 m of profile"):
        excitation.measured(ac, prof, 615.6, highpass_wavelength=100.0, lead_in_m=lead)


def test_output_thinning_keeps_the_scenario_start():
    t = np.round(np.arange(-1000, 2001) * 1e-3, 12)
    res = _fake_result(t, {k: np.zeros(t.size) for k in simulate.SERIES})
    cols = res.as_dict(every=7)
    assert 0.0 in cols["t_s"] and np.allclose(np.diff(cols["t_s"]), 7e-3)
    assert res.inputs(every=7)["t_s"].size == cols["t_s"].size
    with pytest.raises(ValueError, match="n >= 1"):
        res.as_dict(every=0)
