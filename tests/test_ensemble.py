"""Tests of mbs.studies.ensemble: band limit, window variances, reference integrator, ensembles."""
import numpy as np
import pytest
from scipy import signal, stats

from mbs.statistics import band_limit
from mbs.studies.ensemble import (
    _foh_modal,
    default_windows,
    make_excitation,
    run_ensemble,
    simulate_reference,
    simulate_time_domain,
    windowed_variance,
)
from profiles.psd_models import get_preset
from psd_reference.aircraft import load_aircraft
from psd_reference.linear_model import system_matrices
from psd_reference.nonstationary import (
    EvolutionaryPSD,
    constant_speed_run,
    evolutionary_psd,
    finite_window_factor,
    roll,
    scenario_aircraft,
    window_edges,
    window_prediction,
)

MAIN = ("CGA", "PSA", "NGDLC", "MGDLC")
AC = load_aircraft()
TAKEOFF, LANDING = roll("takeoff", AC), roll("landing", AC)
ROAD = get_preset("asphalt-china")


def test_band_limit_is_a_zero_phase_brick_wall():
    """The ensembles' band limit is the run statistics' (mbs.statistics.band_limit, issue 21), checked here
    on what the ensemble statistics rely on: gain exactly 1 in the band and 0 outside, zero phase, the
    band's share of white-noise variance, and the axis argument."""
    fs, n = 200.0, 2**16  # n is a fast FFT length: no mirror prefix, the filter is the plain DCT-II brick wall
    m = np.arange(n)
    # closed form: cos(pi j (m + 1/2) / n) is DCT-II basis function j, of frequency j fs / 2n; the
    # filter returns it whole (f in band) or removes it (f outside), over the whole record, ends included
    line = lambda j: np.cos(np.pi * j * (m + 0.5) / n)  # noqa: E731
    j_in, j_out = (1311, 16384), (20, 29491)  # 2.0004 and 25.0 Hz; 0.0305 and 45.0 Hz
    assert all(0.1 < j * fs / (2 * n) < 30.0 for j in j_in) and not any(0.1 < j * fs / (2 * n) < 30.0 for j in j_out)
    inside = line(j_in[0]) + 0.5 * line(j_in[1])
    y = band_limit(inside + line(j_out[0]) + line(j_out[1]), fs, (0.1, 30.0))
    assert np.max(np.abs(y - inside)) < 1e-9  # round-off of two FFTs of 65536 points: ~1e-12
    # zero phase: filtering the time-reversed record gives the reversed result (a phase shift would not)
    rng = np.random.default_rng(5)
    x = rng.standard_normal(n)
    np.testing.assert_allclose(band_limit(x[::-1], fs, (0.1, 30.0)), band_limit(x, fs, (0.1, 30.0))[::-1],
                               atol=1e-12)
    # white noise: the orthogonal DCT of 4 x 32768 iid N(0,1) samples has iid N(0,1) coefficients, so the
    # kept share of the sum of squares is Beta(K/2, (4n - K)/2), K the kept coefficients (10-40 Hz of 0-100
    # Hz: 30 %); the mean of each record is coefficient 0 (not kept), removed from the total as var() does.
    # Two-sided 99.9999 % interval of that Beta (the shares of the four records' means are O(1e-5)).
    w = rng.standard_normal((4, 2**15))
    f = np.arange(2**15) * fs / (2 * 2**15)
    kept = 4 * int(np.sum((f >= 10.0) & (f <= 40.0)))
    dist = stats.beta(kept / 2, (w.size - 4 - kept) / 2)
    frac = band_limit(w, fs, (10.0, 40.0)).var() / w.var()
    assert dist.ppf(5e-7) < frac < dist.ppf(1 - 5e-7)
    # the axis argument: time along axis 0 is the transpose of time along the last axis
    np.testing.assert_allclose(band_limit(w.T, fs, (10.0, 40.0), axis=0), band_limit(w, fs, (10.0, 40.0)).T,
                               rtol=0, atol=1e-15)
    assert band_limit(w, fs, (10.0, 40.0), axis=-1).shape == w.shape


def test_windowed_variance_matches_a_direct_loop_and_errors():
    rng = np.random.default_rng(1)
    s = np.cumsum(rng.uniform(0.1, 1.0, 3000))
    y = rng.standard_normal((2, s.size))
    edges = window_edges(s[0], s[-1], 100.0)
    got = windowed_variance(s, y, edges)
    for w, (a, b) in enumerate(edges):
        sel = (s >= a) & (s < b)
        np.testing.assert_allclose(got[:, w], np.mean(y[:, sel] ** 2, axis=1), rtol=1e-12)
    with pytest.raises(ValueError, match="monotonic"):
        windowed_variance(np.r_[0.0, 2.0, 1.0, 3.0], np.ones(4), [[0, 3]])
    with pytest.raises(ValueError, match="fewer than 2 samples"):
        windowed_variance(s, y, [[s[5], s[5] + 1e-9]])
    with pytest.raises(ValueError, match="one position per sample"):
        windowed_variance(s, y[:, :-1], edges)


def _stationary_evo(freq, psd, speed, length):
    """An EvolutionaryPSD of a constant PSD (for checking the window statistics on synthetic noise)."""
    s = np.linspace(0.0, length, 11)
    var = np.trapezoid(psd, freq)
    be = var**2 / np.trapezoid(psd**2, freq)
    full = lambda x: np.full(s.size, x)  # noqa: E731
    return EvolutionaryPSD(scenario="synthetic", s_m=s, speed_mps=full(speed), time_s=s / speed, freq=freq,
                           psd={"y": np.tile(psd, (s.size, 1))}, variance={"y": full(var)},
                           sigma={"y": full(np.sqrt(var))}, stat_bandwidth_hz={"y": full(be)},
                           epsilon=full(0.0), lift_N=full(0.0), static_loads_N=np.zeros((s.size, 3)))


def test_window_dof_gives_95_percent_coverage_on_gaussian_noise():
    """Short windows of a Gaussian process with a resonant PSD: the 95 % chi-square interval with the
    finite-window dof covers the window estimates as often as it should; the long-record dof 2 B_e T alone
    overstates the scatter (too wide).

    Derived expectations (family-wise 99.9 % over the three statistical checks, Bonferroni: 3.42 sd each):
    - a window's mean square of m = 150 samples is exactly ``sum_i lambda_i chi2_1`` with lambda the
      eigenvalues of the window's covariance matrix / m (Toeplitz of R(tau) of the generated process): the
      interval's exact coverage p_exact, by 100 000 draws of that sum (sd 0.0007), is what the windows must
      show; the chi-square approximation itself is allowed 1.5 % from 95 % (Satterthwaite's error here:
      p_exact - 0.95 is about +1 %);
    - over N = 3495 windows, coverage has sd sqrt(p (1-p) / N (1 + 2 sum_k rho_k)) with rho_k the correlation
      of window variances k windows apart (from R(tau)^2: rho_1 = 0.065), which bounds the indicators';
    - np.var(y) over the FFT period: relative sd sqrt(int G^2 df / (T (int G df)^2)) = 1.07 %.
    """
    from scipy import linalg

    fs, n = 100.0, 2**19
    freq = np.fft.rfftfreq(n, 1 / fs)
    fn, zeta = 1.2, 0.3
    psd = 1.0 / ((1 - (freq / fn) ** 2) ** 2 + (2 * zeta * freq / fn) ** 2)
    psd[freq > 30] = 0.0
    rng = np.random.default_rng(11)
    df = freq[1]
    coef = np.sqrt(psd * df) / 2 * (rng.standard_normal(freq.size) + 1j * rng.standard_normal(freq.size))
    y = np.fft.irfft(coef, n) * n  # Gaussian, one-sided PSD = psd
    speed = 10.0
    s = speed * np.arange(n) / fs
    T = 1.5  # window [s]: a few correlation times of the 1.2 Hz, zeta 0.3 resonance
    edges = window_edges(0.0, s[-1] - 1.0, speed * T)
    f_pred = np.arange(0.0, 30.0 + 1e-9, 0.01)  # the prediction's grid (the PSD is smooth at 0.01 Hz)
    psd_pred = 1.0 / ((1 - (f_pred / fn) ** 2) ** 2 + (2 * zeta * f_pred / fn) ** 2)
    evo = _stationary_evo(f_pred, psd_pred, speed, s[-1])
    est = windowed_variance(s, y, edges)
    z = stats.norm.ppf(1 - 0.001 / 3 / 2)
    m = round(T * fs)
    # covariance of the generated y at lag k samples: sum_j>=1 G_j df cos(2 pi j k/n) + G_0 df/4 (the DC
    # coefficient is real: a quarter of the others' variance), by one inverse FFT
    R = (n / 2 * np.fft.irfft(psd * df, n) - psd[0] * df / 4)[: 3 * m]
    lam = np.linalg.eigvalsh(linalg.toeplitz(R[:m])) / m
    lags = np.arange(-(m - 1), m)

    def window_cov(k):  # covariance of the mean squares of windows k apart, up to a common factor
        return np.sum((m - np.abs(lags)) * R[np.abs(lags + k * m)] ** 2)

    rho = [window_cov(k) / window_cov(0) for k in (1, 2)]
    cover = {}
    for finite in (True, False):
        pred = window_prediction(evo, edges, finite_window=finite)
        lo, hi = pred.interval("y", 1)
        cover[finite] = np.mean((est >= lo) & (est <= hi))
        rel_sd = np.sqrt(np.sum(psd**2) * df / (n / fs)) / (np.sum(psd) * df)
        assert abs(pred.variance["y"][0] / np.var(y) - 1) < z * rel_sd
    pred = window_prediction(evo, edges)
    lo, hi = pred.interval("y", 1)
    draws_rng = np.random.default_rng(99)
    draws = np.concatenate([draws_rng.chisquare(1, (20_000, m)) @ lam for _ in range(5)])
    p_exact = np.mean((draws >= lo[0]) & (draws <= hi[0]))
    sd = np.sqrt(p_exact * (1 - p_exact) / edges.shape[0] * (1 + 2 * sum(rho)))
    print(f"coverage {cover[True]:.4f} (exact {p_exact:.4f} +- {z * sd:.4f}), long-record dof {cover[False]:.4f}")
    assert abs(p_exact - 0.95) < 0.015
    assert abs(cover[True] - p_exact) < z * (sd + np.sqrt(p_exact * (1 - p_exact) / draws.size))
    assert abs(cover[False] - 0.95) > abs(cover[True] - 0.95)  # long-record dof: measurably too wide
    c = finite_window_factor(f_pred, psd_pred, [T, 10 * T, 100 * T])
    assert c[0] < c[1] < c[2] <= 1.0 and c[2] == pytest.approx(1.0, abs=0.01)


def test_foh_modal_solution_equals_lsim():
    ac = scenario_aircraft(LANDING, AC)
    sysm = system_matrices(ac)
    Minv = np.diag(1 / np.diag(sysm.M))
    A = np.block([[np.zeros((6, 6)), np.eye(6)], [-Minv @ sysm.K, -Minv @ sysm.C]])
    B = np.vstack([Minv @ sysm.Ct, Minv @ (sysm.Kt - sysm.C @ Minv @ sysm.Ct)])
    rng = np.random.default_rng(3)
    t = np.arange(2000) / 500.0
    u = np.cumsum(rng.standard_normal((3, t.size)), axis=1) * 1e-3
    x0 = rng.standard_normal(12) * 1e-3
    got = _foh_modal(A, B, u, t[1], x0)
    _, _, ref = signal.lsim((A, B, np.eye(12), np.zeros((12, 3))), u.T, t, X0=x0, interp=True)
    np.testing.assert_allclose(got, ref.T, rtol=0, atol=1e-9 * np.abs(ref).max())


def test_reference_run_at_constant_speed_matches_the_pem():
    """Linear reference integrator on a Gaussian profile at 100 km/h: band variances inside the 99.9 %
    chi-square interval of the stationary PEM (dof of the 100 s record from the PEM spectrum); four
    responses of one run: family-wise at least 99.6 % (Bonferroni)."""
    run = constant_speed_run(100 / 3.6, 2900.0)
    ac = scenario_aircraft(run, AC)
    h = simulate_reference(ac, run, make_excitation(ac, ROAD, run, seed=7), fs=1000.0)
    evo = evolutionary_psd(ac, ROAD, run, ds=100.0, spatial_band=(0.01, 10.0))
    edges = np.array([[200.0, 2800.0]])
    pred = window_prediction(evo, edges)
    for name in MAIN:
        est = windowed_variance(h.s, band_limit(h.responses[name], h.fs), edges)
        lo, hi = pred.interval(name, 1, confidence=0.999)
        assert lo[0] < est[0] < hi[0], name


def test_default_windows_and_analysis_ranges():
    edges, analysed = default_windows(TAKEOFF)
    assert edges[0].tolist() == [10.0, 60.0] and edges[-1, 1] <= 2500.0
    assert np.all(edges[analysed, 0] >= 200.0)
    edges, analysed = default_windows(LANDING)
    assert edges[0].tolist() == [0.0, 25.0]
    assert edges[analysed][0, 0] == 150.0 and edges[analysed][-1, 1] <= LANDING.stop_distance_m - 100.0


#: family-wise confidence of the ensemble checks: 4 responses x (count outside, dof median) of one ensemble
ENSEMBLE_CHECKS = 8
ENSEMBLE_FAMILY = 0.999


def _outside_limit(windows: int, confidence: float) -> int:
    """Largest count of analysed windows outside their ``confidence`` interval that a correct prediction
    exceeds with probability below 1 - ENSEMBLE_FAMILY^(1/ENSEMBLE_CHECKS) (Sidak): Binomial(W, 1 - confidence).
    Windows are taken as independent: each is at least 25 m at most 75 m/s (0.33 s) and spans several
    of the aircraft's 0.57 s memory times in most of the run (the correlation of adjacent windows is small)."""
    alpha = 1.0 - ENSEMBLE_FAMILY ** (1.0 / ENSEMBLE_CHECKS)
    return int(stats.binom.ppf(1.0 - alpha, windows, 1.0 - confidence))


def _dof_median_bounds(dof, seeds: int, replicates: int = 2000) -> tuple:
    """Two-sided bounds of the median over windows of (empirical dof / predicted dof) under the prediction.

    Each window's variance over the seeds is drawn as ``chi2(nu)/nu`` (the prediction's own model, nu its
    window dof), the empirical dof ``2 mean^2 / var`` (ddof 1) and its median over the windows computed as the
    ensemble does; the median of ``replicates`` such ensembles is near-normal (W >= 25 windows): mean +- z
    sd at the Sidak level of ENSEMBLE_CHECKS. For large nu the ratio is ~7/chi2_7, median 1.10.
    """
    rng = np.random.default_rng(2016)
    x = rng.chisquare(np.broadcast_to(dof, (replicates, seeds, dof.size))) / dof
    ratio = 2 * x.mean(axis=1) ** 2 / x.var(axis=1, ddof=1) / dof
    med = np.median(ratio, axis=1)
    z = stats.norm.ppf(1 - (1.0 - ENSEMBLE_FAMILY ** (1.0 / ENSEMBLE_CHECKS)) / 2)
    return med.mean() - z * med.std(ddof=1), med.mean() + z * med.std(ddof=1)


def _ensemble_checks(ens, name, scale: float = 1.0) -> tuple:
    """(count ok, dof median ok, text) of one response; ``scale`` multiplies the predicted variance (a wrong
    prediction, to show the checks can fail)."""
    sel = ens.analysed
    inside = (scale * ens.accept_lo[name][sel] <= ens.mean[name][sel]) & (
        ens.mean[name][sel] <= scale * ens.accept_hi[name][sel])
    outside, limit = int(np.sum(~inside)), _outside_limit(int(sel.sum()), ens.confidence)
    dof = ens.prediction.dof[name][sel]
    lo, hi = _dof_median_bounds(dof, len(ens.seeds))
    med = float(np.nanmedian(ens.dof_empirical[name][sel] / dof))
    return (outside <= limit, lo < med < hi,
            f"{name}: {outside} of {sel.sum()} windows outside (limit {limit}), dof median {med:.2f} in "
            f"({lo:.2f}, {hi:.2f})")


@pytest.mark.parametrize("run", [TAKEOFF, LANDING], ids=["takeoff", "landing"])
def test_reference_ensemble_inside_frozen_interval(run):
    """CI-sized linear ensemble (exact integrator, 8 seeds) against the frozen prediction, at a family-wise
    99.9 % over its 8 checks: per response, the windows outside the 95 % interval of the 8-seed mean do not
    exceed the binomial limit (:func:`_outside_limit`), and the median of the empirical over the predicted
    dof lies in its derived bounds (:func:`_dof_median_bounds`). A prediction 1.5x too large fails the count
    check of the responses with many dof (PSA, NGDLC: intervals of +-15 %)."""
    ens = run_ensemble(scenario_aircraft(run, AC), ROAD, run, range(1, 9), engine="reference")
    summary = ens.summary()
    assert summary["windows_analysed"] == int(ens.analysed.sum()) > 25
    for name in MAIN:
        count_ok, dof_ok, text = _ensemble_checks(ens, name)
        print(f"{run.name} {text}")
        assert count_ok and dof_ok, text
        assert summary["fraction_inside"][name] == pytest.approx(1 - np.mean(~ens.inside[name][ens.analysed]))
    for name in ("PSA", "NGDLC"):
        assert not _ensemble_checks(ens, name, scale=1.5)[0]


def test_run_ensemble_errors():
    ac = scenario_aircraft(LANDING, AC)
    with pytest.raises(ValueError, match="unknown engine 'abaqus'"):
        run_ensemble(ac, ROAD, LANDING, [1], engine="abaqus")
    with pytest.raises(ValueError, match="linear only"):
        run_ensemble(ac, ROAD, LANDING, [1], engine="reference", mode="nonlinear")
    with pytest.raises(ValueError, match="at least one seed"):
        run_ensemble(ac, ROAD, LANDING, [], engine="reference")
    with pytest.raises(ValueError, match=r"window of 5000 m is longer than the run's 98\d(\.\d+)? m"):
        run_ensemble(ac, ROAD, LANDING, [1], engine="reference", window_m=5000.0)


def test_library_and_cli_default_engine_agree():
    import inspect

    from mbs.cli import build_parser
    default = inspect.signature(run_ensemble).parameters["engine"].default
    assert default == build_parser().parse_args(["nonstationary"]).engine == "fast"  # issue 12: ensembles on fast


def test_exudyn_linear_landing_equals_the_reference_integrator():
    """One linear landing run: the Exudyn model and the exact integrator give the same band-limited
    responses (0.3 % rms difference measured), so the reference ensembles stand for Exudyn's."""
    ac = scenario_aircraft(LANDING, AC)
    exc = make_excitation(ac, ROAD, LANDING, seed=2)
    ex = simulate_time_domain(ac, LANDING, exc, "linear")
    ref = simulate_reference(ac, LANDING, exc, ex.fs)
    n = min(ex.t.size, ref.t.size)
    np.testing.assert_allclose(ex.s[:n], ref.s[:n], atol=1e-9)
    sel = (ex.s[:n] > 150) & (ex.s[:n] < 900)
    for name in MAIN:
        a = band_limit(ex.responses[name][:n], ex.fs)[sel]
        b = band_limit(ref.responses[name][:n], ex.fs)[sel]
        assert np.sqrt(np.mean((a - b) ** 2) / np.mean(b**2)) < 0.01, name


@pytest.mark.slow
@pytest.mark.parametrize("run", [TAKEOFF, LANDING], ids=["takeoff", "landing"])
def test_exudyn_linear_ensemble_inside_frozen_interval(run):
    """Issue 6: Exudyn linear-mode ensemble (12 seeds) against the frozen prediction over the windows beyond
    200 m of takeoff / before the last 100 m of landing, by the derived checks of the reference ensemble
    (binomial count of windows outside the 95 % interval, dof median; family-wise 99.9 %)."""
    ens = run_ensemble(scenario_aircraft(run, AC), ROAD, run, range(1, 13), engine="exudyn", mode="linear")
    for name in MAIN:
        count_ok, dof_ok, text = _ensemble_checks(ens, name)  # the same derived checks as the reference's
        assert count_ok and dof_ok, text


@pytest.mark.slow
def test_exudyn_nonlinear_landing_ensemble_runs():
    """Nonlinear mode: the ensemble runs and its statistics are finite (agreement is reported, not
    asserted: the frozen method is linear)."""
    ens = run_ensemble(scenario_aircraft(LANDING, AC), ROAD, LANDING, range(1, 4), engine="exudyn",
                       mode="nonlinear")
    for name in MAIN:
        assert np.all(np.isfinite(ens.mean[name])) and np.all(ens.mean[name] > 0)
