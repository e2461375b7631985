"""The fast engine (numba RK4 of SPEC sections 1, 2, 5): equilibrium, the linear system's exact solution,
agreement with the Exudyn engine (SPEC section 12), batches, failures, compile errors, interruption."""
from __future__ import annotations

import _thread
import threading
import time

import numpy as np
import pytest
from scipy.linalg import expm

from mbs import excitation, scenarios, simulate
from mbs import fast_engine as fe
from mbs.gear import gear_laws
from mbs.model import static_state
from profiles.errors import InputError
from profiles.psd_models import get_preset
from psd_reference.aircraft import load_aircraft, static_loads
from psd_reference.linear_model import system_matrices

MODES = ("nonlinear", "linear")
#: SPEC section 12: the engines agree to 0.1 % relative rms on the same input
ENGINE_RTOL = 1e-3

#: the B737-800 (its rolls and lift model are SPEC section 9's)
AC = load_aircraft()


@pytest.fixture(scope="module")
def ac():
    return load_aircraft("b737-800", "taxi")


@pytest.fixture(scope="module", autouse=True)
def compiled():
    """Compile (or load) every kernel once, so that the tests time nothing but themselves."""
    return fe.warm_up()


def flat_pieces(nsteps, step, road=(0.0, 0.0, 0.0)):
    """Pieces of a constant road (n, r, l) [m] on the step grid."""
    p = np.zeros((nsteps, 13))
    p[:, 0] = step * np.arange(nsteps)
    p[:, [1, 5, 9]] = road
    return p


def first_order_matrix(ac):
    """A of y' = A y, y = [X, X'], for SPEC section 2's linear system with no road input."""
    s = system_matrices(ac)
    minv = np.linalg.inv(s.M)
    return np.block([[np.zeros((6, 6)), np.eye(6)], [-minv @ s.K, -minv @ s.C]]), s, minv


def force_residual(ac, dy):
    """Unbalanced forces [N] of an ODE right-hand side dy: mass x acceleration, the pitch and roll moments
    divided by the arms d and b (forces at the gears)."""
    return np.array([ac.Ms, ac.Ip / ac.d, ac.Ir / ac.b, *ac.unsprung_masses]) * dy[6:]


def rel_rms(a, b):
    """rms(a - b) / rms(b) per column."""
    return np.sqrt(np.mean((a - b) ** 2, axis=0)) / np.sqrt(np.mean(b**2, axis=0))


def test_packed_parameters_follow_param_names(ac):
    from mbs.gear import damper_split
    from psd_reference.aircraft import static_strut_loads

    laws = gear_laws(ac)
    for mode in MODES:
        lawset = fe.lawset_of(ac, mode, laws)
        p = dict(zip(lawset.names(), fe.pack_parameters(ac, mode, laws)))
        assert len(p) == lawset.size() == fe.pack_parameters(ac, mode, laws).size
        assert (p["Ms"], p["Ip"], p["Ir"], p["d"], p["e"], p["a"], p["b"]) == \
            (ac.Ms, ac.Ip, ac.Ir, ac.d, ac.e, ac.a, ac.b)
        for i, g in enumerate("nrl"):
            assert p[f"m_{g}"] == ac.unsprung_masses[i]
            assert p[f"strut_preload_{g}"] == static_strut_loads(ac)[i]
            assert p[f"tyre_rest_deflection_{g}"] == static_loads(ac)[i] / ac.tyre_stiffness[i]
            assert (p[f"tyre_k_{g}"], p[f"tyre_c_{g}"]) == (ac.tyre_stiffness[i], ac.tyre_damping[i])
            if mode == "linear":
                assert (p[f"k_{g}"], p[f"c_{g}"]) == (ac.strut_stiffness[i], ac.strut_damping[i])
            else:
                assert (p[f"k1_{g}"], p[f"k3_{g}"]) == (laws[i].k1, laws[i].k3)
                assert (p[f"c_mean_{g}"], p[f"c_diff_{g}"]) == damper_split(laws[i])
    # the offsets the kernels read
    assert fe.PARAM_NAMES == fe.default_lawset("nonlinear").names()
    b_l = fe.default_lawset("nonlinear").gear_offsets()[2][0]
    assert fe.PARAM_NAMES[b_l + fe._Y0] == "tyre_rest_deflection_l"
    assert fe.PARAM_NAMES[fe.default_lawset("nonlinear").gear_offsets()[1][0] + fe._WS] == "strut_preload_r"


# --- (a) equilibrium ------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", MODES)
def test_rest_state_is_a_fixed_point(ac, mode):
    step = 5e-4
    x0 = static_state(ac, mode, gear_laws(ac) if mode == "nonlinear" else None).X
    X, V = fe.solve(ac, mode, None, flat_pieces(2000, step), step, 10, None, x0, np.zeros(6))
    assert np.max(np.abs(X - x0)) <= 1e-12
    assert np.max(np.abs(V)) <= 1e-12


@pytest.mark.parametrize("mode", MODES)
def test_small_angle_tripod_statics_are_an_equilibrium_under_lift_and_road(ac, mode):
    """The tripod statics (SPEC section 3, 9) in small-angle geometry are the ODE's equilibrium: it stays
    there for 1 s under a constant lift on a constant, uneven road."""
    laws = gear_laws(ac) if mode == "nonlinear" else None
    lift, road = 1.2e5, np.array([0.01, -0.02, 0.005])
    st = static_state(ac, mode, laws, lift, road)  # strokes and loads; its pose uses exact rotations
    z = road - (np.array(static_loads(ac, lift)) - np.array(static_loads(ac))) / np.array(ac.tyre_stiffness)
    tripod = np.array([[1.0, ac.d, 0.0], [1.0, -ac.e, ac.b], [1.0, -ac.e, -ac.a]])  # SPEC section 1
    x_small = np.concatenate([np.linalg.solve(tripod, z - st.strut_stroke), z])
    dy = fe.derivatives(ac, mode, laws, x_small, np.zeros(6), road, (0, 0, 0), lift)
    assert np.max(np.abs(force_residual(ac, dy))) <= 1e-12 * max(static_loads(ac))
    step = 5e-4
    X, V = fe.solve(ac, mode, laws, flat_pieces(2000, step, road), step, 10, np.full(2000, lift), x_small,
                    np.zeros(6))
    assert np.max(np.abs(X - x_small)) <= 1e-12
    assert np.max(np.abs(V)) <= 1e-12


def test_model_static_state_is_an_equilibrium_at_the_runs_starts():
    """mbs.model.static_state (what run() starts from) at rest and under a landing's initial lift: forces
    balance to 1e-9 of the static wheel load (its exact-rotation pose differs from the small-angle one by
    O(theta^3), about 5e-10 here)."""
    for sc in (scenarios.taxi(27.8, 10.0), scenarios.takeoff(AC, 10.0), scenarios.landing(AC, 10.0)):
        ac = load_aircraft("b737-800", sc.mass_case)
        lift = float(sc.lift(np.array([0.0]))[0]) if sc.cl else 0.0
        st = static_state(ac, "nonlinear", gear_laws(ac), lift)
        dy = fe.derivatives(ac, "nonlinear", None, st.X, np.zeros(6), (0, 0, 0), (0, 0, 0), lift)
        assert np.max(np.abs(force_residual(ac, dy))) <= 1e-9 * max(static_loads(ac)), sc.name


# --- (b) linear mode against the exact solution of SPEC section 2 ------------------------------------------
def test_linear_free_decay_is_rk4_of_spec_matrices(ac):
    """Free decay: the engine equals the RK4 map R(hA)^n y0 of SPEC's linear matrices (to roundoff), and
    differs from expm(A t) y0 by no more than RK4's own error, mode by mode: |R(h lam)^n - exp(n h lam)|."""
    A, _, _ = first_order_matrix(ac)
    y0 = np.array([0.02, 0.002, -0.003, 0.01, -0.005, 0.004, 0.1, 0.01, 0.0, -0.2, 0.3, 0.0])
    step, ratio, T = 5e-4, 20, 2.0
    n = int(round(T / step))
    X, V = fe.solve(ac, "linear", None, flat_pieces(n, step), step, ratio, None, y0[:6], y0[6:])
    Y = np.hstack([X, V])
    t = step * ratio * np.arange(Y.shape[0])
    exact = np.array([expm(A * tt) @ y0 for tt in t])
    scale = np.abs(exact).max(axis=0)
    # the RK4 map of a linear system: y_{k+1} = R(hA) y_k, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24
    hA = step * A
    R = np.eye(12) + hA @ (np.eye(12) + hA @ (np.eye(12) / 2 + hA @ (np.eye(12) / 6 + hA / 24)))
    Rr = np.linalg.matrix_power(R, ratio)
    rk4 = [y0]
    for _ in range(t.size - 1):
        rk4.append(Rr @ rk4[-1])
    assert np.all(np.abs(Y - np.array(rk4)) <= 1e-11 * scale)
    # RK4's error, mode by mode (eigen-decomposition A = W diag(lam) W^-1), bounds |engine - exact|
    lam, W = np.linalg.eig(A)
    c = np.linalg.solve(W, y0)
    z, k = step * lam, np.rint(t / step).astype(int)[:, None]
    rz = 1 + z * (1 + z * (1 / 2 + z * (1 / 6 + z / 24)))
    modal_err = np.abs(rz**k - np.exp(z * k)) * np.abs(c)  # (nt, 12)
    bound = modal_err @ np.abs(W).T
    assert np.all(np.abs(Y - exact) <= bound + 1e-11 * scale)


def _sine_road_error(ac, step, T=2.0, freq=3.0):
    """Max relative error of the linear engine against the exact response to a sinusoidal road.

    q_j = Q_j sin(w t + p_j) enters as [q, q'] through SPEC's Kt, Ct; the exact solution is the matrix
    exponential of the system augmented with (sin wt, cos wt).
    """
    A, s, minv = first_order_matrix(ac)
    w = 2 * np.pi * freq
    Q, ph = np.array([0.010, 0.008, 0.012]), np.array([0.0, 0.7, 1.9])
    # [q, q'] = U [sin wt, cos wt]
    U = np.vstack([np.column_stack([Q * np.cos(ph), Q * np.sin(ph)]),
                   np.column_stack([-Q * w * np.sin(ph), Q * w * np.cos(ph)])])
    B = np.vstack([np.zeros((6, 6)), minv @ np.hstack([s.Kt, s.Ct])])
    Aug = np.zeros((14, 14))
    Aug[:12, :12] = A
    Aug[:12, 12:] = B @ U
    Aug[12:, 12:] = [[0.0, w], [-w, 0.0]]
    n, ratio = int(round(T / step)), int(round(1e-2 / step))
    tg = step * np.arange(n + 1)
    q = np.sin(w * tg[:, None] + ph) * Q
    dq = np.cos(w * tg[:, None] + ph) * Q * w
    X, V = fe.solve(ac, "linear", None, simulate.hermite_pieces(tg, q, dq), step, ratio, None, np.zeros(6),
                    np.zeros(6))
    t = tg[::ratio]
    z0 = np.concatenate([np.zeros(12), [0.0, 1.0]])
    exact = np.array([expm(Aug * tt) @ z0 for tt in t])[:, :12]
    return np.max(np.abs(np.hstack([X, V]) - exact).max(axis=0) / np.abs(exact).max(axis=0))


def test_linear_sinusoidal_road_converges_at_fourth_order(ac):
    """Both RK4 and the Hermite road pieces are fourth order: halving h divides the error by 2^4 (+-30 %)."""
    e1 = _sine_road_error(ac, 5e-4)
    e2 = _sine_road_error(ac, 2.5e-4)
    assert e1 < 1e-4
    assert 16 / 1.3 < e1 / e2 < 16 * 1.3, (e1, e2)


# --- (c) agreement with the Exudyn engine ------------------------------------------------------------------
CASES = {
    "taxi": lambda: scenarios.taxi(100 / 3.6, 20.0),
    "takeoff": lambda: scenarios.takeoff(AC, duration=20),
    "landing": lambda: scenarios.landing(AC, duration=20),
}


@pytest.mark.parametrize("case", list(CASES))
def test_agrees_with_exudyn(case):
    """SPEC section 12: every DOF's X and V within 0.1 % relative rms of Exudyn's on the same input."""
    sc = CASES[case]()
    ac = load_aircraft("b737-800", sc.mass_case)
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=1)
    ref = simulate.run(ac, sc, exc)
    inp = simulate.run_inputs(ac, sc, exc)
    # the mirror of run()'s set-up is in step with it
    np.testing.assert_array_equal(inp.t, ref.t)
    np.testing.assert_array_equal(inp.q, ref.q)
    np.testing.assert_array_equal(inp.dq, ref.dq)
    assert inp.step == ref.settings["step_s"]
    X, V = fe.solve(ac, "nonlinear", None, *inp.solve_args())
    ex, ev = rel_rms(X, ref.X), rel_rms(V, ref.V)
    print(f"\n{case}: rel rms X {np.array2string(ex, precision=2)}, V {np.array2string(ev, precision=2)}")
    assert np.all(ex < ENGINE_RTOL) and np.all(ev < ENGINE_RTOL)


# --- (d) batch == single ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def short_taxi(ac):
    sc = scenarios.taxi(100 / 3.6, 3.0)
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=2, taper_length=5.0)
    return simulate.run_inputs(ac, sc, exc)


@pytest.mark.parametrize("parallel", [True, False])
@pytest.mark.parametrize("mode", MODES)
def test_batch_equals_single_runs_bit_for_bit(ac, short_taxi, mode, parallel):
    inp = short_taxi
    acs = [ac.replace(Ms=ac.Ms * f, Kn=ac.Kn * f) for f in (0.95, 1.0, 1.07)]
    laws = gear_laws(ac)
    scale = np.array([0.5, 1.0, 1.6])
    pieces = np.repeat(inp.pieces[None], 3, axis=0)
    pieces[:, :, 1:] *= scale[:, None, None]  # a different road per run (the time column unchanged)
    lift = np.outer([0.0, 2e4, 5e4], np.ones(inp.pieces.shape[0]))
    x0 = np.outer(scale, inp.x0) + 1e-3  # any start: the point is the equality
    P = np.stack([fe.pack_parameters(a, mode, laws) for a in acs])
    Xb, Vb = fe.solve_batch(P, mode, pieces, inp.step, inp.ratio, lift, x0, inp.v0, parallel=parallel)
    for r, a in enumerate(acs):
        X, V = fe.solve(a, mode, laws, pieces[r], inp.step, inp.ratio, lift[r], x0[r], inp.v0)
        np.testing.assert_array_equal(Xb[r], X)
        np.testing.assert_array_equal(Vb[r], V)
    # shared inputs broadcast to every run
    Xs, _ = fe.solve_batch(P[1], mode, inp.pieces, inp.step, inp.ratio, None, inp.x0, inp.v0, parallel=parallel)
    X1, _ = fe.solve(acs[1], mode, laws, *inp.solve_args())
    np.testing.assert_array_equal(Xs[0], X1)


def test_batch_lanes_blocks_and_scratch_bit_for_bit(ac, short_taxi):
    """Six runs fill one block of fe.LANES lanes and part of the next (the shared-road path of the lanes
    kernel, per-run parameters and starts); each equals its single run bit for bit, and a second call
    through the same scratch memory gives the same states as a call with fresh memory."""
    inp = short_taxi
    laws = gear_laws(ac)
    acs = [ac.replace(Ms=ac.Ms * f, Cn=ac.Cn * (2.0 - f)) for f in (0.9, 0.95, 1.0, 1.03, 1.07, 1.12)]
    P = np.stack([fe.pack_parameters(a, "nonlinear", laws) for a in acs])
    x0 = np.outer(np.linspace(0.5, 1.5, len(acs)), inp.x0)
    scratch = {}
    for _ in range(2):
        Xb, Vb = fe.solve_batch(P, "nonlinear", inp.pieces, inp.step, inp.ratio, None, x0, inp.v0,
                                parallel=False, scratch=scratch)
        for r, a in enumerate(acs):
            X, V = fe.solve(a, "nonlinear", laws, inp.pieces, inp.step, inp.ratio, None, x0[r], inp.v0)
            np.testing.assert_array_equal(Xb[r], X)
            np.testing.assert_array_equal(Vb[r], V)
    assert np.shares_memory(Xb, scratch["X"])


def test_batch_failure_names_only_the_failed_run(ac):
    """A non-finite road in run 5 (lane 1 of the second block) fails run 5 alone, at its own step."""
    step = 5e-4
    batch = np.stack([flat_pieces(2000, step)] * 6)
    batch[5, 700, 3] = np.nan  # step 700 starts at 0.35 s
    with pytest.raises(fe.FastEngineError, match=r"in run\(s\) 5 at t = 0\.3500 s") as err:
        fe.solve_batch(fe.pack_parameters(ac), "nonlinear", batch, step, 10, None, np.zeros(6), np.zeros(6),
                       parallel=False)
    assert err.value.runs == (5,)


def test_batch_sizes_must_agree(ac, short_taxi):
    inp = short_taxi
    P = np.stack([fe.pack_parameters(ac)] * 3)
    with pytest.raises(InputError, match="batch sizes disagree"):
        fe.solve_batch(P, "nonlinear", inp.pieces, inp.step, inp.ratio, None, np.zeros((2, 6)), inp.v0)


# --- (e) failures -------------------------------------------------------------------------------------------
def test_non_finite_input_names_the_time(ac):
    step = 5e-4
    pieces = flat_pieces(2000, step)
    pieces[500, 3] = np.nan  # the nose road's c2 in step 500, which starts at 0.25 s
    with pytest.raises(fe.FastEngineError, match=r"stopped being finite at t = 0\.2500 s \(step 500 of 2000\)") \
            as err:
        fe.solve(ac, "nonlinear", None, pieces, step, 10, None, np.zeros(6), np.zeros(6))
    assert err.value.t_reached == pytest.approx(0.25)
    assert isinstance(err.value, simulate.SimulationError)  # handled like a failed Exudyn run
    batch = np.stack([flat_pieces(2000, step), pieces])
    with pytest.raises(fe.FastEngineError, match=r"in run\(s\) 1 at t = 0\.2500 s") as err:
        fe.solve_batch(fe.pack_parameters(ac), "nonlinear", batch, step, 10, None, np.zeros(6), np.zeros(6))
    assert err.value.runs == (1,)


def test_unstable_step_raises(ac):
    """RK4 is unstable for h |lambda| > 2.79; the wheel modes at ~510 1/s diverge at h = 20 ms."""
    step = 0.02
    with pytest.raises(fe.FastEngineError, match="stopped being finite at t = .* try a smaller step") as err:
        fe.solve(ac, "linear", None, flat_pieces(1000, step), step, 1, None, np.full(6, 1e-3), np.zeros(6))
    assert 0.0 < err.value.t_reached < 20.0


def test_compile_failure_is_one_line():
    import numba

    @numba.njit
    def broken(x):
        return x + "not a number"

    with pytest.raises(fe.FastEngineCompileError, match=r"^numba could not compile the fast engine's test "
                                                        r"kernel: TypingError: ") as err:
        fe._compiled_call("test", broken, 1.0)
    assert "\n" not in str(err.value)
    assert err.value.__cause__ is None and err.value.__suppress_context__


@pytest.mark.parametrize("bad, match", [
    (dict(pieces=np.zeros((100, 12))), "pieces has shape"),
    (dict(ratio=3), "not a positive multiple of ratio 3"),
    (dict(step=1e-3), "not spaced by the step"),
    (dict(x0=np.zeros(5)), "x0 has shape"),
    (dict(mode="stiff"), "unknown fast-engine mode"),
])
def test_input_errors(ac, bad, match):
    args = dict(mode="nonlinear", pieces=flat_pieces(100, 5e-4), step=5e-4, ratio=10, x0=np.zeros(6))
    args.update(bad)
    with pytest.raises(InputError, match=match):
        fe.solve(ac, args["mode"], None, args["pieces"], args["step"], args["ratio"], None, args["x0"],
                 np.zeros(6))


# --- progress, Ctrl-C, caching ------------------------------------------------------------------------------
def test_progress_and_interrupt_stop_the_run(ac, monkeypatch):
    """Python is re-entered after every chunk: progress sees each, and a KeyboardInterrupt (Ctrl-C) raised
    during a long run stops it before its end. The bound here is ten times the 1 s target, which
    bench/bench_interrupt.py measures (a timed test with the target itself fails on a busy machine)."""
    monkeypatch.setattr(fe, "CHUNK_STEPS", 20_000)
    step, nsteps = 5e-4, 1_000_000  # ~0.1 s per 1e6 steps at best; the interrupt comes after 0.05 s
    pieces = flat_pieces(nsteps, step)
    calls, state = [], {}

    def fire():
        state["fired"] = time.perf_counter()
        _thread.interrupt_main()

    def progress(done, total):
        calls.append((done, total))
        if "timer" not in state:
            state["timer"] = threading.Timer(0.05, fire)
            state["timer"].start()

    with pytest.raises(KeyboardInterrupt):
        fe.solve(ac, "nonlinear", None, pieces, step, 1000, None, np.zeros(6), np.zeros(6), progress=progress)
        state["finished"] = True
        time.sleep(2.0)  # a late interrupt lands here (and fails the assertion below), not in pytest
    latency = time.perf_counter() - state["fired"]
    assert "finished" not in state
    assert latency < 10.0
    done = [d for d, _ in calls]
    assert done == list(range(20_000, 20_000 * (len(done) + 1), 20_000))
    assert all(t == nsteps for _, t in calls)


def test_kernels_are_keyed_on_the_laws():
    """numba's cache does not see a change in a called function: the kernels carry the laws' fingerprint."""
    key = fe.law_fingerprint()
    assert key == fe.law_fingerprint()
    for name in ("derivs", "advance", "batch_parallel", "batch_serial"):
        cells = [c.cell_contents for c in getattr(fe._kernels(), name).py_func.__closure__]
        assert key in cells, name


def test_compile_time_reports_every_kernel():
    info = fe.compile_time()
    assert {"single", "batch_parallel", "batch_serial"} <= set(info)
    assert all(v["seconds"] > 0 for v in info.values())


@pytest.mark.parametrize("case", ["taxi", "takeoff", "landing"])
def test_engines_agree_on_every_output_series_and_event_count(case):
    """SPEC section 12: the same responses to 0.1 % relative rms on the same input, events identical."""
    from mbs import excitation, scenarios
    from mbs.outputs import SERIES

    sc = {"taxi": lambda: scenarios.taxi(100 / 3.6, 20.0), "takeoff": lambda: scenarios.takeoff(AC, 20.0),
          "landing": lambda: scenarios.landing(AC, 20.0)}[case]()
    ac = load_aircraft("b737-800", sc.mass_case)
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=1)
    ref = simulate.run(ac, sc, exc, engine="exudyn")
    fast = simulate.run(ac, sc, exc, engine="fast")
    assert fast.settings["engine"] == "fast" and ref.settings["engine"] == "exudyn"
    np.testing.assert_array_equal(fast.t, ref.t)
    for name in SERIES:
        a, b = ref.series[name], fast.series[name]
        scale = np.sqrt(np.mean(a ** 2))
        assert np.sqrt(np.mean((a - b) ** 2)) <= 1e-3 * scale, name
    assert fast.liftoff_events == ref.liftoff_events
    assert fast.zero_force_events == ref.zero_force_events
    assert fast.summary().keys() == ref.summary().keys()
