"""Exudyn against the PEM reference (issue 5): CI-sized records, fixed seeds.

Statistical checks (issue 16) at a family-wise confidence of 99.9 % over all of this module's checks that
share seed 1 (Bonferroni over N_CHECKS): per linear condition and response, the variance ratio and five
octave-band variances; per nonlinear response, the rms ratio.
"""
import dataclasses
import json
import math

import numpy as np
import pytest
from scipy import optimize, stats

from mbs.cli import main
from mbs.spectra import DEFAULT_SEGMENT_S, welch_band_variance, welch_bands
from mbs.studies import validation
from profiles.coherence import wheel_input_csd
from profiles.psd_models import get_preset
from profiles.synthesis import harmonics
from psd_reference.aircraft import DEFAULT_AIRCRAFT, load_aircraft
from psd_reference.linear_model import MAIN_RESPONSES, GearParams, frf_condensed, output_rows, response_key
from psd_reference.pem import DEFAULT_BAND_HZ

RECORD_S = 130.0  # 120 s of statistics after the 10 s lead-in: six 20 s Welch segments x 2 - 1
FAMILY = 0.999
OCTAVES_HZ = tuple((c / math.sqrt(2), c * math.sqrt(2)) for c in (1.0, 2.0, 4.0, 8.0, 16.0))
N_CHECKS = 2 * len(MAIN_RESPONSES) * (1 + len(OCTAVES_HZ)) + len(MAIN_RESPONSES)
Z_CHECK = stats.norm.ppf(1 - (1 - FAMILY) / N_CHECKS / 2)  # two-sided, Bonferroni: 4.3
DRAWS = 300
#: allowance for what separates linear-mode Exudyn from the steady-state FRF response in 0.1-30 Hz, as a
#: fraction of the variance: RK4's transfer-function error ~(w h)^4/120 < 1e-6 at 30 Hz and h = 5e-4 s, the
#: C1 spline of the 0.05 m stations ~(2 pi dx n)^4/384 < 1e-4 below 1.1 cycles/m, exact against small-angle
#: geometry ~theta^2 < 1e-5, the transient of the slowest (0.07 Hz, 2.3 s) mode below 1e-4 after 10 s
NUMERIC = 0.005


@pytest.fixture(scope="module")
def made_runs():
    """The runs of this module's studies, by their arguments: a run another test of the module has made
    already is taken from here (the linear asphalt run is checked against the right PEM and a wrong one)."""
    return {}


@pytest.fixture
def shared_runs(monkeypatch, made_runs):
    """validation._simulate, each run made once per module (a RunResult is only read by the studies)."""
    real = validation._simulate

    def once(ac, model, speed, duration, seed, mode, coherence, engine="exudyn"):
        key = (ac.name, ac.mass_case, repr(model), speed, duration, seed, mode, coherence, engine)
        if key not in made_runs:
            made_runs[key] = real(ac, model, speed, duration, seed, mode, coherence, engine)
        return made_runs[key]

    monkeypatch.setattr(validation, "_simulate", once)
    return made_runs


def _capture(monkeypatch):
    """The RunResults of the runs a study makes (validation._simulate wrapped, nothing else changed)."""
    runs = []
    real = validation._simulate

    def keep(*args, **kw):
        runs.append(real(*args, **kw))
        return runs[-1]

    monkeypatch.setattr(validation, "_simulate", keep)
    return runs


def _random_phase_reference(run, pavement: str) -> dict:
    """What linear mode must show on this run's random-phase profile, per response: the distribution of the
    Welch band variances (0.1-30 Hz and OCTAVES_HZ) of the steady-state FRF response over the random phases,
    and the PEM variance as the midpoint sum over the synthesis cells.

    The profile is rebuilt from the run's provenance (profiles.synthesis.harmonics, same seed and grid). A
    response is ``y(t) = sum_k |Y_k| cos(2 pi f_k t + psi_k)`` with ``Y_k = sum_j T_j(f_k) Z_jk e^{2 pi i n_k x_j}``
    (T: the PEM's transfer rows, x_j the wheels' longitudinal positions) and one independent uniform phase per
    harmonic: ``DRAWS`` phase sets, each evaluated by one inverse FFT on the period's grid (about 100 Hz) and
    put through the same Welch estimate and band integral as the simulation. Random phases scatter far less
    than a Gaussian process (about 0.4x the chi-square sd here): this is the band the check needs.
    """
    prov = run.settings["excitation"]
    ac = load_aircraft(DEFAULT_AIRCRAFT, "taxi")
    model = get_preset(pavement)
    speed = float(run.v[0])
    assert np.allclose(run.v, speed) and prov["amplitudes"] == "random-phase"
    h = harmonics(model, ac.wheel_y, prov["length_m"], prov["dx_m"], prov["band_cpm"], prov["seed"],
                  prov["amplitudes"], prov["coherence"])
    assert h.n.size == prov["n_harmonics"] and h.dn == pytest.approx(prov["dn_cpm"], rel=1e-12)
    freq = h.n * speed
    keep = freq < 32.0  # content further than 12 Welch bins above 30 Hz does not leak into any band
    freq, n, Z, k_bin = freq[keep], h.n[keep], h.coefficients[:, keep], h.k[keep]
    p = GearParams.from_aircraft(ac)
    rows = output_rows(frf_condensed(p, freq), freq, p)
    phase = np.exp(2j * np.pi * n[None, :] * np.asarray(ac.wheel_x)[:, None])
    period = 1.0 / (h.dn * speed)
    m = round(100.0 * period)
    fs = m / period
    nrec = round(np.sum(run.t >= run.stats_start - 1e-12) * run.settings["output_dt_s"] * fs)
    # the PEM at the cell centres (bins 3l+1..3l+3 form cell l, profiles.synthesis.band_grid)
    cell = (h.k - 1) // 3
    first = cell.min()
    count = np.bincount(cell - first)
    n_cell = np.bincount(cell - first, weights=h.n) / count
    w_cell = np.bincount(cell - first, weights=h.weights) / count
    f_cell = n_cell * speed
    in_band = (f_cell >= DEFAULT_BAND_HZ[0]) & (f_cell <= DEFAULT_BAND_HZ[1])
    S = wheel_input_csd(model, f_cell[in_band], speed, ac.wheel_y, ac.wheel_x, "isotropic")
    rows_cell = output_rows(frf_condensed(p, f_cell[in_band]), f_cell[in_band], p)
    rng = np.random.default_rng(20160)
    out = {}
    for name in MAIN_RESPONSES:
        key = response_key(name)
        amp = np.abs(np.einsum("kj,jk->k", rows[key], Z * phase))
        spec = np.zeros((DRAWS, m // 2 + 1), dtype=complex)
        spec[:, k_bin] = amp * np.exp(2j * np.pi * rng.random((DRAWS, amp.size))) * (m / 2)
        est = welch_bands(np.fft.irfft(spec, m, axis=1)[:, :nrec], fs, DEFAULT_SEGMENT_S)
        T = rows_cell[key]
        pem_mid = float(np.sum(np.einsum("fi,fij,fj->f", T, S, np.conj(T)).real
                               * (w_cell[in_band] * 3 * h.dn * speed)))
        out[name] = {"full": welch_band_variance(est, DEFAULT_BAND_HZ), "pem_mid": pem_mid,
                     "octaves": [welch_band_variance(est, b) for b in OCTAVES_HZ]}
    return out


def _interval(draws, numeric=NUMERIC):
    """(centre, half-width) of a statistic from its random-phase draws at the per-check level: mean +-
    (Z_CHECK sd_up + numeric mean), sd_up the 99.95 % upper confidence bound of the sd from DRAWS draws."""
    draws = np.asarray(draws)
    sd_up = draws.std(ddof=1) * math.sqrt((draws.size - 1) / stats.chi2.ppf(0.0005, draws.size - 1))
    return draws.mean(), Z_CHECK * sd_up + numeric * draws.mean()


def _linear_checks(res, ref, pem_scale: float = 1.0) -> list:
    """Failures (as text) of the derived checks on one linear_condition result; ``pem_scale`` multiplies its
    PEM reference (a wrong reference, to show the checks fail)."""
    bad = []
    freq = res["_spectra"]["freq"]
    for name in MAIN_RESPONSES:
        r, rp = res["responses"][name], ref[name]
        centre, half = _interval(rp["full"])
        ratio = r["variance_ratio"] / pem_scale
        if abs(ratio - centre / rp["pem_mid"]) > half / rp["pem_mid"]:
            bad.append(f"{name} variance ratio {ratio:.4f} outside {centre / rp['pem_mid']:.4f} "
                       f"+- {half / rp['pem_mid']:.4f}")
        # the PEM's trapezoid at 0.005 Hz against the midpoint sum over the 0.023 Hz synthesis cells of the same
        # smooth PSD: the quadrature errors are ~(df/f)^2 w(w+1)/24 < 1e-3 (5e-8 measured for asphalt-china)
        if abs(r["pem_variance"] * pem_scale / rp["pem_mid"] - 1) > 2e-3:
            bad.append(f"{name} PEM variance {r['pem_variance'] * pem_scale:.4g} != midpoint sum {rp['pem_mid']:.4g}")
        psd = res["_spectra"][name]["psd"]
        for band, draws in zip(OCTAVES_HZ, rp["octaves"]):
            sel = (freq >= band[0]) & (freq <= band[1])
            sim = np.trapezoid(psd[sel], freq[sel])
            centre, half = _interval(draws)
            if abs(sim - centre) > half:
                bad.append(f"{name} {band[0]:.2f}-{band[1]:.2f} Hz variance {sim:.4g} outside {centre:.4g} "
                           f"+- {half:.3g}")
    return bad


@pytest.mark.parametrize("pavement", ["asphalt-china", "cement-china"])
def test_linear_mode_agrees_with_pem(pavement, monkeypatch, shared_runs):
    """Linear Exudyn against the PEM on a random-phase profile, with bands derived for random phases
    (:func:`_random_phase_reference`): the variance ratio sim/PEM inside its interval (centre: the
    expected Welch band variance over the PEM's midpoint sum on the synthesis cells, which is the PEM's
    integral to 2e-3), and the five octave-band variances 1-16 Hz inside theirs (the spectral shape; the
    fraction of Welch bins inside their chi-square band, which a random-phase record fills far too easily, is
    printed only). Family-wise 99.9 % over the module (Z_CHECK). The same checks reject the PEM scaled by 1.2
    or 1.5 (shown on the same run)."""
    runs = _capture(monkeypatch)
    res = validation.linear_condition(pavement, 100.0, "isotropic", RECORD_S, seeds=(1,))
    ref = _random_phase_reference(runs[0], pavement)
    for k in MAIN_RESPONSES:
        r = res["responses"][k]
        centre, half = _interval(ref[k]["full"])
        print(f"{pavement} {k}: {100 * r['fraction_in_band']:.1f} % in band, variance ratio "
              f"{r['variance_ratio']:.4f}, random-phase interval {centre / ref[k]['pem_mid']:.4f} +- "
              f"{half / ref[k]['pem_mid']:.4f} (chi-square [{r['variance_interval'][0]:.4f}, "
              f"{r['variance_interval'][1]:.4f}] at 95 %)")
    assert _linear_checks(res, ref) == []
    for scale in (1.2, 1.5):
        wrong = _linear_checks(res, ref, pem_scale=scale)
        assert all(any(w.startswith(f"{k} variance ratio") for w in wrong) for k in MAIN_RESPONSES), (scale, wrong)


def test_linear_check_detects_a_wrong_reference(monkeypatch, shared_runs):
    """The same comparison fails when the PEM is computed for another speed (the check can fail): on the
    same run as test_linear_mode_agrees_with_pem[asphalt-china] (made once, shared_runs), where the right
    PEM passes."""
    real = validation.pem_response

    def wrong_speed(ac, model, speed, *a, **kw):
        return real(ac, model, 1.3 * speed, *a, **kw)

    monkeypatch.setattr(validation, "pem_response", wrong_speed)
    res = validation.linear_condition("asphalt-china", 100.0, "isotropic", RECORD_S, seeds=(1,))
    assert any(res["responses"][k]["fraction_in_band"] < 0.9 or not res["responses"][k]["variance_inside"]
               for k in MAIN_RESPONSES)


def damper_linearisation_error(law) -> float:
    """The strut force fluctuation the Gaussian closure misses, as a fraction of the equivalent linear
    damper's (SPEC section 7), for a Gaussian stroke rate u of any sd: ``F = Cc u^2 (u >= 0), -Ce u^2 (u < 0)``
    has ``Var F = (3/2)(Cc^2 + Ce^2) s^4 - (Cc - Ce)^2 s^4 / 4`` (E u^4 = 3 s^4, E F = (Cc - Ce) s^2/2), its
    linearisation ``C_eq u`` with ``C_eq = (Cc + Ce) s sqrt(2/pi)`` has ``(Cc + Ce)^2 (2/pi) s^4``; the
    residual is uncorrelated with u (the closure is the least-squares fit), so ``sqrt(Var F/Var(C_eq u)) - 1``
    is the rms the equivalent damper leaves out: 12.5 % for Ce = 2 Cc, 4.3 % for a symmetric damper."""
    cc, ce = law.Cc, law.Ce
    exact = 1.5 * (cc**2 + ce**2) - (cc - ce) ** 2 / 4
    return math.sqrt(exact / ((cc + ce) ** 2 * 2 / math.pi)) - 1


def _nonlinear_check(res, pem_variance_scale: float = 1.0) -> list:
    """Failures of the nonlinear rms ratios against the run's own interval (rms_ratio_interval_if_linear,
    taken to the per-check level of Z_CHECK through its dof) widened by the linearisation's damper error."""
    ac = load_aircraft(DEFAULT_AIRCRAFT, "taxi")
    bias = max(damper_linearisation_error(ac.gear_law(g)) for g in "nr")
    alpha = 2 * stats.norm.sf(Z_CHECK)
    bad = []
    for k in MAIN_RESPONSES:
        lo, hi = res["rms_ratio_interval_if_linear"][k]
        # the interval is sqrt(chi2_nu(0.025, 0.975)/nu): recover nu from its upper end, check the lower one
        nu = optimize.brentq(lambda v, top=hi: math.sqrt(stats.chi2.ppf(0.975, v) / v) - top, 1.0, 1e8)
        assert lo == pytest.approx(math.sqrt(stats.chi2.ppf(0.025, nu) / nu), rel=1e-6)
        lo_f, hi_f = (math.sqrt(stats.chi2.ppf(q, nu) / nu) for q in (alpha / 2, 1 - alpha / 2))
        ratio = res["rms_ratio"][k] / math.sqrt(pem_variance_scale)
        if not lo_f - bias <= ratio <= hi_f + bias:
            bad.append(f"{k}: rms ratio {ratio:.4f} outside [{lo_f:.4f}, {hi_f:.4f}] -+ {bias:.3f}")
    return bad


def test_nonlinear_reference_condition_within_its_interval_and_the_linearisation_error():
    """Nonlinear Exudyn against the statistically linearised PEM: every rms ratio inside the run's own
    sampling interval (at the module's family-wise level) widened by the bias the linearisation is known to
    have, :func:`damper_linearisation_error` of the shipped laws (12.5 %: the cubic springs add only
    3 eps^2 with eps = (sx/xc)^2/3 < 0.01, negligible). The allowance is that large, so the check rejects a
    PEM variance 2x off, not 1.5x (the 10 % band used before sat 2 % from the observed PSA ratio)."""
    res = validation.nonlinear_condition(1.0, 100.0, RECORD_S, seeds=(1,))
    print({k: round(v, 4) for k, v in res["rms_ratio"].items()})
    assert _nonlinear_check(res) == []
    assert _nonlinear_check(res, pem_variance_scale=2.0) != []
    assert res["liftoff_events"] == 0
    # the asymmetric damper makes every strut sink on average, as the linearisation predicts
    for g in "nrl":
        assert res["mean_stroke_m"]["simulated"][g] > 0 and res["mean_stroke_m"]["predicted"][g] > 0


def test_statements():
    lin = {"a": {"responses": {"CGA": {"fraction_in_band": 0.5, "variance_inside": True, "variance_ratio": 1.0,
                                       "variance_interval": [0.9, 1.1]}}}}
    nl = [{"roughness_scale": 4.0, "speed_kmh": 200.0, "rms_ratio": {"CGA": 1.2, "PSA": 1.05}}]
    out = validation.statements(lin, nl)
    assert any("linear check a CGA: 50 %" in s for s in out)
    assert any("x4, 200 km/h: CGA +20 %" in s for s in out) and not any("PSA" in s for s in out)
    assert "within 10 %" in validation.statements({}, [{"roughness_scale": 1, "speed_kmh": 1,
                                                        "rms_ratio": {"CGA": 1.01}}])[0]


def test_cli_validate_writes_report(tmp_path, monkeypatch, capsys):
    tiny = validation.Plan(linear=(("asphalt-china", 100.0, "isotropic"),), nonlinear=((1.0, 100.0),),
                           linear_duration_s=40.0, nonlinear_duration_s=40.0, seeds=(3,), agreement_duration_s=20.0)
    monkeypatch.setattr(validation, "QUICK_PLAN", tiny)  # the CLI imports its plan when it runs
    out = tmp_path / "val"
    assert main(["validate", "--quick", "--workers", "1", "--out", str(out)]) == 0
    console = capsys.readouterr().out
    s = json.loads((out / "summary.json").read_text())
    assert s["engine"] == validation.CHECKED
    cond = s["linear"]["asphalt-china/100kmh/isotropic"]
    assert set(MAIN_RESPONSES) <= set(cond) and "fraction_in_band" in cond["CGA"] and "variance_ratio" in cond["CGA"]
    assert cond["engine"] == "fast" and cond["confidence"] == 0.95
    assert s["nonlinear"][0]["roughness_scale"] == 1.0 and set(s["nonlinear"][0]["rms_ratio"]) == set(MAIN_RESPONSES)
    # each condition's seed-3 record's first 20 s on Exudyn too
    assert list(s["agreement"]) == ["asphalt-china/100kmh/isotropic", "asphalt-china/100kmh/x1"]
    assert all(a["passed"] and a["seed"] == 3 and a["record_s"] == pytest.approx(20.0) for a in s["agreement"].values())
    report = (out / "report.md").read_text()
    assert "## Linear check" in report and "rms_ratio.png" in report
    # what was checked and what only the full validation checks: in the report, the summary and on the console
    assert "## What this validation checks" in report and "## Engine agreement" in report
    assert s["scope"]["only_full"] and all(line in report and line in console for line in s["scope"]["only_full"])
    assert all(line in report and line in console for line in s["scope"]["checks"])
    # the figure decodes to the size the CLI saves (the figure's inches at dpi 100) and is not blank: its
    # pixels vary (a white or single-colour image has variance 0; the bars and text give > 1e-3)
    import matplotlib.image as mpimg

    from mbs.plots.validation import plot_rms_ratios
    img = mpimg.imread(out / "rms_ratio.png")
    width, height = plot_rms_ratios(s["nonlinear"]).get_size_inches() * 100
    assert img.shape[:2] == (round(height), round(width))
    assert float(img[..., :3].var()) > 1e-3
    assert main(["validate", "--workers", "0", "--out", str(tmp_path / "x")]) == 2
    assert "--workers must be at least 1" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_percent_text_rounds_down_so_that_nothing_short_of_all_reads_100():
    assert validation.percent_text(0.9997) == "99.9 %"
    assert validation.percent_text(0.997) == "99.7 %"
    assert validation.percent_text(1.0) == "100.0 %"
    assert validation.percent_text(float("nan")) == "n/a"


def _fake_nonlinear(scale=1.0, speed_kmh=100.0, sim_factor=None):
    """A nonlinear result as nonlinear_condition returns it, with the linearisation's own values (no run):
    the simulated mean stroke is the prediction times ``sim_factor`` per gear."""
    from profiles.psd_models import ScaledPSD, get_preset
    from profiles.synthesis import DEFAULT_BAND
    from psd_reference.aircraft import DEFAULT_AIRCRAFT, KMH, load_aircraft
    from psd_reference.statlin import statistical_linearisation
    ac = load_aircraft(DEFAULT_AIRCRAFT, "taxi")
    lin = statistical_linearisation(ac, ScaledPSD(get_preset("asphalt-china"), scale), speed_kmh * KMH,
                                    spatial_band=DEFAULT_BAND)
    sim_factor = sim_factor or {"n": 1.4, "r": 0.8, "l": 0.8}
    pred = dict(zip("nrl", map(float, lin.mu)))
    return {"roughness_scale": scale, "speed_kmh": speed_kmh, "pavement": "asphalt-china", "seeds": [1],
            "record_s": 120.0, "rms_ratio": {k: 1.0 for k in MAIN_RESPONSES},
            "rms_sim": {k: 1.0 for k in MAIN_RESPONSES}, "rms_pem": {k: 1.0 for k in MAIN_RESPONSES},
            "mean_stroke_m": {"predicted": pred, "simulated": {g: pred[g] * sim_factor[g] for g in "nrl"}},
            "kurtosis_excess": {k: 0.0 for k in MAIN_RESPONSES}, "liftoff_events": 0,
            "statlin": {"iterations": lin.iterations, "K_eq": dict(zip("nrl", map(float, lin.K_eq))),
                        "C_eq": dict(zip("nrl", map(float, lin.C_eq)))}}, lin


def test_mean_stroke_check_reproduces_the_linearisation_in_its_band_and_widens_it():
    from psd_reference.aircraft import DEFAULT_AIRCRAFT, load_aircraft
    from psd_reference.statlin import mean_stroke
    res, lin = _fake_nonlinear()
    chk = validation.mean_stroke_check(res)
    assert chk["bands_hz"]["pem"] == list(validation.DEFAULT_BAND_HZ)
    assert chk["bands_hz"]["wide"] == list(validation.MEAN_STROKE_WIDE_BAND_HZ)
    for i, g in enumerate("nrl"):
        c = chk["gears"][g]
        # over the PEM band at the converged values: the linearisation's own strut statistics (to its 1e-6
        # convergence tolerance) and so its own mean stroke
        assert c["su_mps"]["pem"] == pytest.approx(lin.su[i], rel=1e-5)
        assert c["sx_m"]["pem"] == pytest.approx(lin.sx[i], rel=1e-5)
        law = load_aircraft(DEFAULT_AIRCRAFT, "taxi").gear_law(g)
        assert mean_stroke(law, c["sx_m"]["pem"], c["su_mps"]["pem"]) == pytest.approx(lin.mu[i], rel=1e-4)
        # a wider band holds more stroke-rate variance, and the asymmetric damper then sinks the strut more
        assert c["su_mps"]["wide"] >= c["su_mps"]["pem"] and c["predicted_m"]["wide"] >= c["predicted_m"]["pem"]
        assert c["su_share_in_pem_band"] == pytest.approx((c["su_mps"]["pem"] / c["su_mps"]["wide"]) ** 2)
        assert c["error"]["pem"] == pytest.approx(1 / {"n": 1.4, "r": 0.8, "l": 0.8}[g] - 1)
    # the nose strut's stroke rate reaches far above 30 Hz (point-contact tyre), the mains' does not
    assert chk["gears"]["n"]["su_share_in_pem_band"] < 0.8 < chk["gears"]["r"]["su_share_in_pem_band"]


def test_cli_report_states_the_mean_stroke_error_with_the_summary_numbers(tmp_path, monkeypatch):
    res, _ = _fake_nonlinear()
    monkeypatch.setattr(validation, "run_plan", lambda plan, workers=1, progress=None: {
        "linear": {}, "nonlinear": [json.loads(json.dumps(res))], "statements": []})
    out = tmp_path / "val"
    assert main(["validate", "--quick", "--workers", "1", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    report = (out / "report.md").read_text()
    findings = report.split("## Findings", 1)[1].split("\n## ", 1)[0]
    nl = s["nonlinear"][0]
    ms, chk = nl["mean_stroke_m"], nl["mean_stroke_check"]
    nose = chk["gears"]["n"]
    err = ms["predicted"]["n"] / ms["simulated"]["n"] - 1
    assert (f"predicted {1e3 * ms['predicted']['n']:.1f} mm (nose)" in findings
            and f"simulated {1e3 * ms['simulated']['n']:.1f}" in findings and f"({100 * err:+.0f} %" in findings)
    assert (f"the nose prediction is {1e3 * nose['predicted_m']['wide']:.1f} mm "
            f"({100 * nose['error']['wide']:+.0f} %)") in findings
    assert "why the mean stroke differs" in findings and "(Cc - Ce) su^2/2" in findings
    assert f"{100 * nose['su_share_in_pem_band']:.0f} %" in findings
    assert s["statements"] == [line[2:] for line in findings.strip().splitlines()]
    # the table: one row per strut with every band's prediction
    row = next(line for line in report.splitlines() if line.startswith("| 1 | 100 | nose |"))
    for band in ("pem", "wide", "profile"):
        assert f"{1e3 * nose['predicted_m'][band]:.2f} ({100 * nose['error'][band]:+.0f} %)" in row


def test_mean_stroke_statements_only_beyond_the_limit():
    res, _ = _fake_nonlinear(sim_factor={"n": 1.05, "r": 0.95, "l": 0.95})
    assert not any("mean strut stroke" in s for s in validation.statements({}, [res]))
    res, _ = _fake_nonlinear(sim_factor={"n": 1.0, "r": 1.2, "l": 1.2})
    out = validation.statements({}, [res])
    assert any(s.startswith("mean strut stroke at roughness x1, 100 km/h") for s in out)


def test_the_cli_default_engine_is_the_checked_plan():
    from mbs.cli import build_parser
    args = build_parser().parse_args(["validate"])
    assert args.engine == validation.CHECKED and validation.QUICK_PLAN.engine == validation.CHECKED
    with pytest.raises(validation.InputError, match="unknown validation engine 'exudin'"):
        validation.Plan(linear=(), nonlinear=(), linear_duration_s=40.0, nonlinear_duration_s=40.0, seeds=(1,),
                        engine="exudin")


def test_plan_jobs_check_every_condition_on_exudyn_longest_first():
    plan = validation.FULL_PLAN
    jobs = validation.plan_jobs(plan)
    # one task per condition, fast records, each checked on Exudyn over 70 s; 200 km/h (half the step) first
    assert sorted(args[:3] for kind, args in jobs if kind == "linear") == sorted(plan.linear)
    assert sorted(args[:2] for kind, args in jobs if kind == "nonlinear") == sorted(plan.nonlinear)
    assert len(jobs) == len(plan.linear) + len(plan.nonlinear)
    assert all(args[-2:] == ("fast", 70.0) for _, args in jobs)
    speeds = [args[1] for _, args in jobs]
    assert speeds == sorted(speeds, reverse=True)
    ex = validation.plan_jobs(dataclasses.replace(plan, engine="exudyn"))
    assert all(args[-2:] == ("exudyn", None) for _, args in ex)
    fast = validation.plan_jobs(dataclasses.replace(plan, engine="fast"))
    assert all(args[-2:] == ("fast", None) for _, args in fast)


def test_relative_rms_of_the_engine_agreement():
    t = np.linspace(0.0, 1.0, 1001)
    a = np.sin(2 * np.pi * 3 * t)
    # rms of the difference over the reference's rms: 1e-3 * sin has rms 1e-3 of sin's
    assert validation._rel_rms(a, a * (1 + 1e-3)) == pytest.approx(1e-3, rel=1e-9)
    # a series that is zero by symmetry: rounding noise agrees, a real signal does not
    noise = 1e-19 * np.cos(7 * t)
    assert validation._rel_rms(noise, -noise) < 1e-9
    assert validation._rel_rms(np.zeros_like(t), 1e-9 * a) > validation.AGREEMENT_RTOL


def _x4_record():
    """The 130 s fast record at roughness x4, 100 km/h, seed 1 (the roughest quick condition: the nose tyre
    reaches zero force there) with its inputs."""
    from mbs import simulate
    ac = load_aircraft(DEFAULT_AIRCRAFT, "taxi")
    model = validation.ScaledPSD(validation.get_preset("asphalt-china"), 4.0)
    sc, exc = validation._excitation(ac, model, 100.0 * validation.KMH, 130.0, 1, "isotropic")
    return ac, sc, exc, simulate.run(ac, sc, exc, mode="nonlinear", engine="fast")


def test_engine_agreement_on_a_record_and_its_failures(monkeypatch):
    """Exudyn against the fast engine over the first 20 s of a fast record's input: within SPEC section 12's
    0.1 % with identical event counts, the fast run the record's start bit for bit; a fast engine whose PSA
    is 0.2 % off (twice the tolerance) is reported as a failure with its statement, and so is a record that
    is not the fast engine's run on that input (the record of seed 2 passed with seed 1's input)."""
    from mbs import simulate
    ac, sc, exc, record = _x4_record()
    res = validation.engine_agreement(ac, sc, exc, record, "nonlinear", 20.0, "x4")
    print(res["worst_series"], res["worst_rel_rms"], res["zero_force_events"])
    assert res["passed"] and res["record_prefix_identical"] and res["worst_rel_rms"] < validation.AGREEMENT_RTOL
    assert res["record_s"] == pytest.approx(20.0) and res["zero_force_events"]["exudyn"] == \
        res["zero_force_events"]["fast"] > 0
    assert validation.agreement_statements({"x4": res})[0].startswith("Exudyn (the model of record) and the fast")

    real = simulate.run

    def off_fast(ac, sc, exc, mode, engine):
        res = real(ac, sc, exc, mode=mode, engine=engine)
        if engine == "fast":  # a fast engine whose pilot-station acceleration is 0.2 % too large
            res = dataclasses.replace(res, series={**res.series, "PSA": 1.002 * res.series["PSA"]})
        return res

    monkeypatch.setattr(simulate, "run", off_fast)
    light = simulate.run(ac, sc, exc, mode="nonlinear", engine="fast")
    bad = validation.engine_agreement(ac, sc, exc, light, "nonlinear", 12.0, "x4")  # shorter: it only has to fail
    assert bad["record_prefix_identical"] and not bad["passed"] and bad["worst_series"] == "PSA"
    assert bad["worst_rel_rms"] == pytest.approx(2e-3, rel=0.02)  # 0.2 % of the series, give or take the 3e-5 agreement
    assert validation.agreement_statements({"x4": bad})[0].startswith("engine agreement x4: ")
    monkeypatch.setattr(simulate, "run", real)
    other = simulate.run(ac, sc, validation._excitation(ac, validation.ScaledPSD(
        validation.get_preset("asphalt-china"), 4.0), 100.0 * validation.KMH, 130.0, 2, "isotropic")[1],
        mode="nonlinear", engine="fast")
    wrong = validation.engine_agreement(ac, sc, exc, other, "nonlinear", 12.0, "x4")
    assert not wrong["record_prefix_identical"] and not wrong["passed"]
    assert "not the start of the statistical record" in validation.agreement_statements({"x4": wrong})[0]


def test_conditions_carry_the_agreement_of_their_first_record(monkeypatch):
    """nonlinear_condition with agreement_s checks its first seed's record (the run the statistics use) and
    only that one."""
    runs = _capture(monkeypatch)
    seen = []

    def spy(ac, sc, exc, record, mode, duration, key):
        seen.append((record, duration, key))
        return {"condition": key, "stub": True}

    monkeypatch.setattr(validation, "engine_agreement", spy)
    res = validation.nonlinear_condition(1.0, 100.0, 40.0, (5, 6), engine="fast", agreement_s=20.0)
    assert len(runs) == 2 and len(seen) == 1 and seen[0][0] is runs[0] and seen[0][1:] == (20.0, "asphalt-china/100kmh/x1")
    assert res["agreement"] == {"condition": "asphalt-china/100kmh/x1", "stub": True, "seed": 5}
    assert "agreement" not in validation.nonlinear_condition(1.0, 100.0, 40.0, (5,), engine="fast")


def _fake_linear(record_s=120.0, dof=22.5, segments=11):
    return {"welch_dof": dof, "welch_segments": segments, "record_s": record_s,
            "responses": {k: {"variance_dof": 40.0 + i} for i, k in enumerate(MAIN_RESPONSES)}}


def test_scope_states_levels_tolerances_and_what_only_the_full_plan_checks():
    quick, full = validation.QUICK_PLAN, validation.FULL_PLAN
    res = {"linear": {"a": _fake_linear()}, "nonlinear": [{}], "agreement": {"a": {}, "b": {}}}
    sc = validation.scope(quick, res)
    text = " ".join(sc["checks"])
    # the per-bin chi-square band of 22.5 degrees of freedom at 95 %, from scipy's quantiles
    lo, hi = 22.5 / stats.chi2.ppf(0.975, 22.5), 22.5 / stats.chi2.ppf(0.025, 22.5)
    assert f"{lo:.2f}-{hi:.2f} x the estimate" in text and "95 % chi-square band" in text
    assert "95 % interval for the record length" in text and "40-43 here" in text
    assert "over its first 20 s (the 10 s lead-in included)" in text and "no confidence level" in text
    only = " ".join(sc["only_full"])
    more_lin = [c for c in full.linear if c not in quick.linear]
    more_nl = [c for c in full.nonlinear if c not in quick.nonlinear]
    assert len(more_lin) == 16 and len(more_nl) == 10
    assert f"{len(more_lin)} more linear conditions" in only and f"{len(more_nl)} more nonlinear" in only
    assert all(validation.condition_key(*c) in only for c in more_lin)
    assert all(validation.nonlinear_key(s, v) in only for s, v in more_nl)
    assert "seeds 1, 2 of 310 s" in only and "engine agreement over 70 s" in only
    # two seeds of 300 s analysed: 29 segments each (welch_dof), the band from scipy's quantiles
    from profiles.estimation import welch_dof
    dof2 = 2 * welch_dof(20000, 29, 10000)
    assert f"{dof2 / stats.chi2.ppf(0.975, dof2):.2f}-{dof2 / stats.chi2.ppf(0.025, dof2):.2f} x" in only
    assert validation.scope(full, res)["only_full"] == []
    assert "not run" in " ".join(validation.scope(dataclasses.replace(quick, engine="fast"), res)["checks"])
