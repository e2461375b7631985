"""Validation harness: the time-domain model against the PEM reference (SPEC sections 7, 8, 11, 12).

Two statistical checks:

- linear: the model in linear mode on a synthesised profile against the PEM of the same condition, with the
  input restricted to the synthesis band. Per response, the fraction of Welch bins in 0.2-20 Hz whose
  chi-square band holds the PEM (smoothed by the Welch window's kernel, so narrow peaks are compared
  fairly), and the simulated band variance (0.1-30 Hz) against the PEM's with its interval.
- nonlinear: the model in nonlinear mode against the statistically linearised PEM at several roughness scale
  factors (Gd multiplied) and speeds: rms ratios, predicted against simulated mean strut stroke shift,
  kurtosis, lift-off counts.

Engines (SPEC section 12, ``Plan.engine``): the statistical records run on the fast engine and every
condition's first-seed record is also run on Exudyn, the model of record, over its first
``agreement_duration_s`` on the same input and compared series by series (:func:`engine_agreement`:
0.1 % relative rms, identical lift-off and zero-force counts) (``fast+exudyn``, the default); or every record
on Exudyn (``exudyn``); or the fast engine alone (``fast``, Exudyn not checked).

Every condition is a task of its own (:func:`mbs.studies.runner.run_tasks`; one Exudyn model per worker,
EXUDYN_NOTES: Python user functions hold the GIL), so a study scales over cores; results do not depend on
the number of workers.

References
----------
SPEC.md sections 7, 8, 11; Bendat & Piersol (2010), Random Data, 4th ed., sections 8.2 and 8.5.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import scipy  # submodules load on first use (scipy's lazy loading): the CLI starts without them

from profiles.errors import InputError
from profiles.estimation import chi2_band
from profiles.psd_models import DEFAULT_PRESET, PAPER_PRESETS, ScaledPSD, get_preset
from profiles.synthesis import DEFAULT_BAND
from psd_reference.aircraft import KMH, study_aircraft
from psd_reference.laws import LINEAR, NONLINEAR
from psd_reference.linear_model import MAIN_RESPONSES, response_key
from psd_reference.pem import DEFAULT_BAND_HZ, REFERENCE_SPEED_KMH, band_variance, pem_response
from psd_reference.statlin import statistical_linearisation

from ..spectra import (
    DEFAULT_SEGMENT_S,
    WelchEstimate,
    fraction_in_band,
    smooth_reference,
    variance_check,
    welch_band_variance,
    welch_bands,
)
from .runner import run_tasks

COMPARE_BAND_HZ = (0.2, 20.0)  # Welch bins compared with the PEM (issue 5)
CONFIDENCE = 0.95
#: Plan.engine: statistical records on the fast engine, each condition's seed-1 record checked on Exudyn
CHECKED = "fast+exudyn"
#: Plan.engine choices: CHECKED; "exudyn" (every record on Exudyn); "fast" (the fast engine alone)
PLAN_ENGINES = (CHECKED, "exudyn", "fast")
#: SPEC section 12: the engines give the same responses to 0.1 % relative rms on the same input
AGREEMENT_RTOL = 1e-3
#: a series whose rms is below this [SI unit of the series] is zero by symmetry (the roll angle under full
#: coherence: ~2e-19 rad of rounding); the engines must then agree to AGREEMENT_RTOL times this, absolutely
AGREEMENT_FLOOR = 1e-9
STROKES = ("stroke_n", "stroke_r", "stroke_l")

PAVEMENTS = PAPER_PRESETS
SPEEDS_KMH = (50.0, 100.0, 200.0)
COHERENCES = ("isotropic", "full", "independent")
SCALES = (0.25, 0.5, 1.0, 2.0, 4.0)


@dataclass(frozen=True)
class Plan:
    """What a validation run covers: linear conditions, nonlinear conditions, record lengths, seeds."""

    linear: tuple  # (pavement, speed_kmh, coherence)
    nonlinear: tuple  # (roughness_scale, speed_kmh)
    linear_duration_s: float
    nonlinear_duration_s: float
    seeds: tuple
    nonlinear_pavement: str = DEFAULT_PRESET
    #: one of PLAN_ENGINES (SPEC section 12): CHECKED, "exudyn" or "fast"
    engine: str = CHECKED
    #: scenario duration [s] (the 10 s lead-in included) of the Exudyn agreement runs (engine CHECKED)
    agreement_duration_s: float = 20.0

    def __post_init__(self):
        if self.engine not in PLAN_ENGINES:
            raise InputError(f"unknown validation engine {self.engine!r}; valid: {', '.join(PLAN_ENGINES)}")

    @property
    def record_engine(self) -> str:
        """The engine of the statistical records."""
        return "exudyn" if self.engine == "exudyn" else "fast"

    @property
    def checks_agreement(self) -> bool:
        """Whether every condition's seed-1 record is also run on Exudyn and compared (engine CHECKED)."""
        return self.engine == CHECKED


FULL_PLAN = Plan(linear=tuple((p, v, c) for p in PAVEMENTS for v in SPEEDS_KMH for c in COHERENCES),
                 nonlinear=tuple((s, v) for v in SPEEDS_KMH for s in SCALES),
                 linear_duration_s=310.0, nonlinear_duration_s=310.0, seeds=(1, 2), agreement_duration_s=70.0)
QUICK_PLAN = Plan(linear=tuple((p, REFERENCE_SPEED_KMH, "isotropic") for p in PAPER_PRESETS),
                  nonlinear=tuple((s, REFERENCE_SPEED_KMH) for s in SCALES),
                  linear_duration_s=130.0, nonlinear_duration_s=130.0, seeds=(1,), agreement_duration_s=20.0)


def condition_key(pavement: str, speed_kmh: float, coherence: str) -> str:
    return f"{pavement}/{speed_kmh:g}kmh/{coherence}"


def _excitation(ac, model, speed: float, duration: float, seed: int, coherence: str):
    """The synthesised wheel inputs of a constant-speed record of ``duration`` [s]: (scenario, excitation)."""
    from .. import excitation, scenarios

    sc = scenarios.taxi(speed, duration=duration, mass_case=ac.mass_case, ac=ac)
    return sc, excitation.synthesised(ac, model, sc.distance, seed=seed, band=DEFAULT_BAND, coherence=coherence)


def _simulate(ac, model, speed: float, duration: float, seed: int, mode: str, coherence: str,
              engine: str = "exudyn"):
    """One constant-speed run on a synthesised profile; returns the RunResult."""
    from .. import simulate

    sc, exc = _excitation(ac, model, speed, duration, seed, coherence)
    return simulate.run(ac, sc, exc, mode=mode, engine=engine)


def _record_and_agreement(ac, model, speed, duration, seed, mode, coherence, engine, agreement_s, key):
    """One record (:func:`_simulate`) and, with ``agreement_s``, its :func:`engine_agreement` on the same
    input (synthesised again: the synthesis is deterministic); returns (run, dict or None)."""
    res = _simulate(ac, model, speed, duration, seed, mode, coherence, engine)
    if not agreement_s:
        return res, None
    inputs = _excitation(ac, model, speed, duration, seed, coherence)
    return res, {**engine_agreement(ac, *inputs, res, mode, agreement_s, key), "seed": int(seed)}


def _records(result, names):
    """Responses after the lead-in, as an array (len(names), nt), and the sampling rate."""
    sel = result.t >= result.stats_start - 1e-12
    fs = 1.0 / result.settings["output_dt_s"]
    return np.stack([result.series[k][sel] for k in names]), fs


def ensemble_welch(records: list, fs: float) -> WelchEstimate:
    """Welch PSD averaged over independent records (seeds), with the chi-square band of the average."""
    parts = [welch_bands(r, fs, DEFAULT_SEGMENT_S, CONFIDENCE) for r in records]
    psd = np.mean([p.psd for p in parts], axis=0)
    dof = np.sum([p.dof for p in parts], axis=0)
    lower, upper = chi2_band(psd, dof, CONFIDENCE)
    first = parts[0]
    return dataclasses.replace(first, psd=psd, lower=lower, upper=upper, dof=dof,
                               n_segments=sum(p.n_segments for p in parts))


def linear_condition(pavement: str, speed_kmh: float, coherence: str, duration: float, seeds,
                     aircraft=None, engine: str = "exudyn", agreement_s: float | None = None) -> dict:
    """Linear-mode records (``engine``) vs PEM at one condition: per response fraction in band and variance check.

    Returns a JSON-ready dict with, per response of MAIN_RESPONSES, ``fraction_in_band``,
    ``variance_ratio``, ``variance_interval`` and ``variance_inside``, plus the spectra for plotting; with
    ``agreement_s`` [s] also ``agreement``, the first seed's record checked on Exudyn
    (:func:`engine_agreement`).
    """
    ac = study_aircraft(aircraft).at_mass_case("taxi")
    model = get_preset(pavement)
    speed = speed_kmh * KMH
    names = [response_key(k) for k in MAIN_RESPONSES]
    recs = []
    fs = agreement = None
    for seed in seeds:
        res, agree = _record_and_agreement(ac, model, speed, duration, seed, LINEAR, coherence, engine,
                                           agreement_s if seed == seeds[0] else None,
                                           condition_key(pavement, speed_kmh, coherence))
        agreement = agreement or agree
        rec, fs = _records(res, names)
        recs.append(rec)
    est = ensemble_welch(recs, fs)
    record_s = sum(r.shape[1] for r in recs) / fs
    # a reference grid wide enough for the window kernel on both sides of the compared bins
    ref = pem_response(ac, model, speed, coherence, band=(0.005, 45.0), df=0.005, spatial_band=DEFAULT_BAND)
    sel = (est.freq >= COMPARE_BAND_HZ[0]) & (est.freq <= COMPARE_BAND_HZ[1])
    out = {"pavement": pavement, "speed_kmh": speed_kmh, "coherence": coherence, "record_s": record_s,
           "seeds": list(seeds), "engine": engine, "confidence": CONFIDENCE,
           "welch_dof": float(np.min(est.dof[sel])), "welch_segments": int(est.n_segments), "responses": {}}
    spectra = {"freq": est.freq}
    smoothed = smooth_reference(ref.freq, np.stack([ref.psd[key] for key in names]), est)
    for i, (k, key) in enumerate(zip(MAIN_RESPONSES, names)):
        one = dataclasses.replace(est, psd=est.psd[i], lower=est.lower[i], upper=est.upper[i])
        smooth = smoothed[i]
        frac = fraction_in_band(one, smooth, COMPARE_BAND_HZ)
        sim_var = float(welch_band_variance(one, DEFAULT_BAND_HZ))
        chk = variance_check(sim_var, ref.freq, ref.psd[key], record_s, DEFAULT_BAND_HZ, CONFIDENCE)
        out["responses"][k] = {"fraction_in_band": frac, "variance_ratio": chk.ratio,
                               "variance_interval": [chk.lower, chk.upper], "variance_inside": chk.inside,
                               "variance_dof": chk.dof, "sim_variance": sim_var,
                               "pem_variance": float(band_variance(ref.freq, ref.psd[key], DEFAULT_BAND_HZ))}
        spectra[k] = {"psd": est.psd[i], "lower": est.lower[i], "upper": est.upper[i], "pem": smooth}
    out["_spectra"] = spectra
    if agreement is not None:
        out["agreement"] = agreement
    return out


def nonlinear_condition(scale: float, speed_kmh: float, duration: float, seeds, pavement: str = DEFAULT_PRESET,
                        aircraft=None, engine: str = "exudyn", agreement_s: float | None = None) -> dict:
    """Nonlinear records (``engine``) vs the statistically linearised PEM at one roughness scale and speed
    (``agreement_s``: as :func:`linear_condition`)."""
    ac = study_aircraft(aircraft).at_mass_case("taxi")
    model = ScaledPSD(get_preset(pavement), scale)
    speed = speed_kmh * KMH
    names = [response_key(k) for k in MAIN_RESPONSES]
    recs, strokes, liftoffs = [], [], 0
    fs = agreement = None
    for seed in seeds:
        res, agree = _record_and_agreement(ac, model, speed, duration, seed, NONLINEAR, "isotropic", engine,
                                           agreement_s if seed == seeds[0] else None,
                                           nonlinear_key(scale, speed_kmh, pavement))
        agreement = agreement or agree
        rec, fs = _records(res, names)
        recs.append(rec)
        strokes.append(_records(res, STROKES)[0])
        liftoffs += int(res.liftoff_total)
    est = ensemble_welch(recs, fs)
    sim_rms = dict(zip(MAIN_RESPONSES, map(float, np.sqrt(welch_band_variance(est, DEFAULT_BAND_HZ)))))
    lin = statistical_linearisation(ac, model, speed, "isotropic", band=DEFAULT_BAND_HZ, spatial_band=DEFAULT_BAND)
    pem_rms = {k: float(lin.pem.rms[response_key(k)]) for k in MAIN_RESPONSES}
    allrec = np.concatenate(recs, axis=1)
    stroke_all = np.concatenate(strokes, axis=1)
    record_s = allrec.shape[1] / fs
    # sampling interval of the rms ratio under a Gaussian response (chi-square of the mean square)
    intervals = {}
    for i, k in enumerate(MAIN_RESPONSES):
        key = names[i]
        chk = variance_check(sim_rms[k] ** 2, lin.pem.freq, lin.pem.psd[key], record_s, DEFAULT_BAND_HZ)
        intervals[k] = [math.sqrt(chk.lower), math.sqrt(chk.upper)]
    out = {
        "roughness_scale": scale, "speed_kmh": speed_kmh, "pavement": pavement, "seeds": list(seeds),
        "record_s": record_s, "engine": engine, "confidence": CONFIDENCE,
        "rms_sim": sim_rms, "rms_pem": pem_rms,
        "rms_ratio": {k: sim_rms[k] / pem_rms[k] for k in MAIN_RESPONSES},
        "rms_ratio_interval_if_linear": intervals,
        "mean_stroke_m": {"predicted": dict(zip("nrl", map(float, lin.mu))),
                          "simulated": dict(zip("nrl", map(float, stroke_all.mean(axis=1))))},
        "kurtosis_excess": {k: float(scipy.stats.kurtosis(allrec[i])) for i, k in enumerate(MAIN_RESPONSES)},
        "liftoff_events": liftoffs,
        "statlin": {"iterations": lin.iterations, "K_eq": dict(zip("nrl", map(float, lin.K_eq))),
                    "C_eq": dict(zip("nrl", map(float, lin.C_eq)))},
    }
    if agreement is not None:
        out["agreement"] = agreement
    return out


def _rel_rms(ref: np.ndarray, other: np.ndarray) -> float:
    """rms(other - ref) / max(rms(ref), AGREEMENT_FLOOR): SPEC section 12's measure of engine agreement."""
    scale = max(float(np.sqrt(np.mean(ref**2))), AGREEMENT_FLOOR)
    return float(np.sqrt(np.mean((other - ref) ** 2))) / scale


def engine_agreement(ac, scenario, excitation, record, mode: str, duration: float, key: str) -> dict:
    """Exudyn (the model of record) against the fast engine on the input of one fast statistical record.

    Both engines run the record's scenario and excitation over its first ``duration`` [s] (the lead-in
    included). The fast engine's run must be the start of ``record`` bit for bit (the same input and steps:
    the compared run is the record's own); every output series over the whole run is compared (SPEC
    section 12: ``rms(fast - exudyn) <= AGREEMENT_RTOL rms(exudyn)``; a series below AGREEMENT_FLOOR in
    its SI unit, zero by symmetry, against AGREEMENT_RTOL x AGREEMENT_FLOOR absolutely), and the lift-off
    and zero-force counts of each gear must be identical.

    Returns
    -------
    dict: ``condition`` (``key``), ``mode``, ``record_s`` (compared time [s]), ``tolerance``,
    ``rel_rms`` {series: value}, ``worst_series``, ``worst_rel_rms``, ``liftoff_events`` and
    ``zero_force_events`` {"exudyn", "fast": totals}, ``record_prefix_identical``, ``passed``,
    ``exudyn_wall_s``.

    References
    ----------
    SPEC.md sections 11 and 12.
    """
    import time

    from .. import simulate
    from ..outputs import SERIES

    sc = dataclasses.replace(scenario, duration=min(float(duration), float(scenario.duration)))
    t0 = time.perf_counter()
    ref = simulate.run(ac, sc, excitation, mode=mode, engine="exudyn")
    wall = time.perf_counter() - t0
    fast = simulate.run(ac, sc, excitation, mode=mode, engine="fast")
    if not np.array_equal(ref.t, fast.t):
        raise RuntimeError(f"engine agreement {key}: the engines' output times differ")
    n = fast.t.size
    prefix = bool(np.array_equal(fast.t, record.t[:n])
                  and all(np.array_equal(fast.series[k], record.series[k][:n]) for k in SERIES))
    rel = {name: _rel_rms(ref.series[name], fast.series[name]) for name in SERIES}
    worst = max(rel, key=rel.get)
    same_events = ref.liftoff_events == fast.liftoff_events and ref.zero_force_events == fast.zero_force_events
    return {"condition": key, "mode": mode, "record_s": float(ref.t[-1] - ref.t[0]), "tolerance": AGREEMENT_RTOL, "rel_rms": rel,
            "worst_series": worst, "worst_rel_rms": rel[worst],
            "liftoff_events": {"exudyn": ref.liftoff_total, "fast": fast.liftoff_total},
            "zero_force_events": {"exudyn": int(sum(ref.zero_force_events.values())),
                                  "fast": int(sum(fast.zero_force_events.values()))},
            "record_prefix_identical": prefix,
            "passed": bool(rel[worst] <= AGREEMENT_RTOL and same_events and prefix), "exudyn_wall_s": wall}


def nonlinear_key(scale: float, speed_kmh: float, pavement: str = DEFAULT_PRESET) -> str:
    return f"{pavement}/{speed_kmh:g}kmh/x{scale:g}"


def _job(job: tuple):
    """One condition of a plan, ``(kind, args)``; returns ``(kind, args, result)``. A nonlinear condition
    carries its mean-stroke check (:func:`mean_stroke_check`, PEM evaluations in the worker)."""
    kind, args = job
    if kind == "linear":
        return kind, args, linear_condition(*args)
    res = nonlinear_condition(*args)
    res["mean_stroke_check"] = mean_stroke_check(res, aircraft=args[5])
    return kind, args, res


def plan_jobs(plan: Plan, ac=None) -> list:
    """The tasks of a plan, one per condition, the longest first (so that two workers finish together): by
    descending speed (the step halves at 200 km/h), linear before nonlinear. ``ac``: the Aircraft each job
    carries (default the built-in one at its taxi mass)."""
    ac = study_aircraft(ac).at_mass_case("taxi")
    eng = plan.record_engine
    agree = plan.agreement_duration_s if plan.checks_agreement else None
    lin = [("linear", (p, v, c, plan.linear_duration_s, plan.seeds, ac, eng, agree))
           for p, v, c in plan.linear]
    nonlin = [("nonlinear", (s, v, plan.nonlinear_duration_s, plan.seeds, plan.nonlinear_pavement, ac, eng, agree))
              for s, v in plan.nonlinear]
    return sorted(lin + nonlin, key=lambda job: -job[1][1])


def _preload(plan: Plan) -> None:
    """Import what every task needs before the worker processes fork, so that each does not repeat it."""
    import scipy.signal
    import scipy.stats  # noqa: F401

    from .. import simulate  # noqa: F401
    if plan.engine != "exudyn":
        from .. import fast_engine  # noqa: F401
    if plan.engine != "fast":
        import exudyn  # noqa: F401


def run_plan(plan: Plan, workers: int = 1, progress=None, aircraft=None) -> dict:
    """Run every task of a plan (over ``workers`` processes); returns the JSON-ready results.

    ``aircraft``: a loaded Aircraft (default the built-in B737-800), run at its file's taxi mass; each job
    carries the object.

    ``progress`` is called with each finished task (a tqdm ``update``-style callable). Dispatch:
    :func:`mbs.studies.runner.run_tasks` (results in plan order whatever the workers). Returns
    ``{"linear": {key: result}, "nonlinear": [result, ...], "agreement": {key: result}, "statements"}``.
    """
    if workers > 1:
        _preload(plan)  # the workers fork from this process
    ac = study_aircraft(aircraft).at_mass_case("taxi")
    done = run_tasks(_job, plan_jobs(plan, ac), workers=workers, progress=progress, mp_context="fork")
    by_key = {(kind, args[:3] if kind == "linear" else args[:2]): res for kind, args, res in done}
    linear = {condition_key(p, v, c): by_key[("linear", (p, v, c))] for p, v, c in plan.linear}
    nonlinear = [by_key[("nonlinear", (s, v))] for s, v in plan.nonlinear]
    agreement = {}
    for res in [*linear.values(), *nonlinear]:  # in plan order
        if "agreement" in res:
            agree = res.pop("agreement")
            agreement[agree["condition"]] = agree
    return {"linear": linear, "nonlinear": nonlinear, "agreement": agreement,
            "statements": statements(linear, nonlinear, agreement=agreement)}


#: the wider band over which the mean-stroke check evaluates the strut statistics [Hz] (issue 13)
MEAN_STROKE_WIDE_BAND_HZ = (0.01, 100.0)
#: frequency step of the mean-stroke check's PEM evaluations [Hz]
MEAN_STROKE_DF_HZ = 0.01


def percent_text(fraction: float) -> str:
    """A fraction as a percentage with one decimal, rounded down: 0.9997 reads "99.9 %", never "100.0 %"."""
    if not math.isfinite(fraction):
        return "n/a"
    return f"{math.floor(1000.0 * fraction + 1e-9) / 10.0:.1f} %"


def mean_stroke_check(res: dict, aircraft=None, wide_band=MEAN_STROKE_WIDE_BAND_HZ,
                      df: float = MEAN_STROKE_DF_HZ) -> dict:
    """The mean strut stroke of SPEC section 7 with the strut statistics over wider bands (issue 13).

    The statistical linearisation solves the mean-stroke equation with sx, su over the PEM band (0.1-30 Hz);
    the simulated mean stroke responds to the damper's mean force ``(Cc - Ce) E[u^2]/2`` of the whole
    stroke rate. This re-evaluates the PEM at the converged equivalent values (``res["statlin"]``, nothing
    re-iterated or tuned) over ``wide_band`` and over the band the profile drives, ``v`` times the synthesis
    band, and solves the same equation (:func:`psd_reference.statlin.mean_stroke`) with those sx, su.

    Parameters
    ----------
    res : one nonlinear result of :func:`nonlinear_condition`
    wide_band : (fmin, fmax) [Hz]; df : frequency step [Hz]

    Returns
    -------
    dict with ``bands_hz`` {"pem", "wide", "profile"} and per gear (n, r, l) ``simulated_m``,
    ``predicted_m`` {band: mean stroke [m]}, ``error`` {band: predicted/simulated - 1}, ``su_mps`` and
    ``sx_m`` {band: strut rms}, and ``su_share_in_pem_band`` (variance fraction of the stroke rate over the
    wide band that lies in the PEM band).

    References
    ----------
    SPEC.md sections 7 (mean-stroke equation) and 11 (band-limited statistics).
    """
    from psd_reference.statlin import GEAR_NAMES, mean_stroke, strut_statistics

    ac = study_aircraft(aircraft).at_mass_case("taxi")
    model = ScaledPSD(get_preset(res["pavement"]), res["roughness_scale"])
    speed = res["speed_kmh"] * KMH
    K = [res["statlin"]["K_eq"][g] for g in GEAR_NAMES]
    C = [res["statlin"]["C_eq"][g] for g in GEAR_NAMES]
    bands = {"pem": tuple(DEFAULT_BAND_HZ), "wide": tuple(map(float, wide_band)),
             "profile": (DEFAULT_BAND[0] * speed, DEFAULT_BAND[1] * speed)}
    stats_by_band = {}
    for name, band in bands.items():
        pem = pem_response(ac, model, speed, "isotropic", band, df, spatial_band=DEFAULT_BAND,
                           strut_stiffness=K, strut_damping=C)
        stats_by_band[name] = strut_statistics(pem)
    out = {"bands_hz": {k: list(v) for k, v in bands.items()}, "gears": {}}
    for i, g in enumerate(GEAR_NAMES):
        law = ac.gear_law(g)
        sim = res["mean_stroke_m"]["simulated"][g]
        pred = {"pem": res["mean_stroke_m"]["predicted"][g]}
        for name in ("wide", "profile"):
            sx, su = stats_by_band[name]
            pred[name] = float(mean_stroke(law, sx[i], su[i]))
        su_b = {k: float(v[1][i]) for k, v in stats_by_band.items()}
        out["gears"][g] = {"simulated_m": sim, "predicted_m": pred,
                           "error": {k: v / sim - 1.0 for k, v in pred.items()},
                           "sx_m": {k: float(v[0][i]) for k, v in stats_by_band.items()}, "su_mps": su_b,
                           "su_share_in_pem_band": (su_b["pem"] / su_b["wide"]) ** 2}
    return out


def _mean_stroke_errors(res: dict) -> dict:
    """predicted/simulated - 1 of the mean stroke of the nose (n) and right main (r) struts."""
    ms = res["mean_stroke_m"]
    return {g: ms["predicted"][g] / ms["simulated"][g] - 1.0 for g in ("n", "r")}


def _mean_stroke_statement(res: dict, limit: float):
    """One sentence on the mean strut stroke of a nonlinear condition, or None within ``limit``."""
    ms = res.get("mean_stroke_m")
    if ms is None:
        return None
    err = _mean_stroke_errors(res)
    if max(abs(e) for e in err.values()) <= limit:
        return None
    txt = (f"mean strut stroke at roughness x{res['roughness_scale']:g}, {res['speed_kmh']:g} km/h: predicted "
           f"{1e3 * ms['predicted']['n']:.1f} mm (nose) and {1e3 * ms['predicted']['r']:.2f} mm (right main), "
           f"simulated {1e3 * ms['simulated']['n']:.1f} and {1e3 * ms['simulated']['r']:.2f} mm "
           f"({100 * err['n']:+.0f} %, {100 * err['r']:+.0f} %)")
    chk = res.get("mean_stroke_check")
    if chk:
        nose = chk["gears"]["n"]
        lo, hi = chk["bands_hz"]["wide"]
        txt += (f"; with the nose stroke rate over {lo:g}-{hi:g} Hz ({1e3 * nose['su_mps']['wide']:.1f} mm/s rms, "
                f"{1e3 * nose['su_mps']['pem']:.1f} in the PEM band) the nose prediction is "
                f"{1e3 * nose['predicted_m']['wide']:.1f} mm ({100 * nose['error']['wide']:+.0f} %)")
    return txt


def _range_text(values, signed: bool = True) -> str:
    """``-31 % to -21 %`` (or one value) for fractions; ``signed=False`` for shares without a sign."""
    fmt = "{:+.0f} %" if signed else "{:.0f} %"
    a, b = fmt.format(100 * min(values)), fmt.format(100 * max(values))
    return a if a == b else f"{a} to {b}"


def _mean_stroke_explanation(nonlinear: list, limit: float):
    """Why the predicted mean stroke differs (SPEC section 7), from the mean-stroke checks; None without."""
    rows = [r for r in nonlinear if r.get("mean_stroke_check") and _mean_stroke_statement(r, limit)]
    if not rows:
        return None
    chk = [r["mean_stroke_check"] for r in rows]
    pem_lo, pem_hi = chk[0]["bands_hz"]["pem"]
    lo, hi = chk[0]["bands_hz"]["wide"]
    nose = [c["gears"]["n"] for c in chk]
    main = [c["gears"]["r"] for c in chk]
    band_err = [g["error"]["pem"] for g in nose]
    wide_err = [g["error"]["wide"] for g in nose]
    txt = (f"why the mean stroke differs: the linearisation's mean-stroke equation (SPEC section 7) balances the "
           f"spring against the quadratic damper's mean force (Cc - Ce) su^2/2 (Gaussian closure) with su over "
           f"the PEM band {pem_lo:g}-{pem_hi:g} Hz only, while the simulated stroke mean responds to the stroke "
           f"rate at every frequency the profile drives (speed x {DEFAULT_BAND[0]:g}-{DEFAULT_BAND[1]:g} cycles/m); "
           f"the PEM band holds "
           f"{_range_text([g['su_share_in_pem_band'] for g in nose], False)} of the nose stroke-rate variance over "
           f"{lo:g}-{hi:g} Hz and {_range_text([g['su_share_in_pem_band'] for g in main], False)} of the right "
           f"main's. With su over {lo:g}-{hi:g} Hz the nose error, {_range_text(band_err)} with the PEM band, "
           f"becomes {_range_text(wide_err)} ({_range_text([g['error']['profile'] for g in nose])} over the whole "
           f"band the profile drives)")
    if all(abs(w) <= limit for w in wide_err):
        return txt + ": the band limit is the cause."
    main_err = [g["error"]["pem"] for g in main]
    txt += (f", so the band limit does not explain the error alone: the right main, whose stroke rate lies "
            f"inside the band, is off by {_range_text(main_err)} too. That part is the Gaussian closure, which "
            f"takes the stroke rate as symmetric")
    if min(main_err) > limit:
        txt += (": with Ce > Cc the rebound is slower than the compression, the stroke rate is skewed and the "
                "damper's mean force is smaller than (Cc - Ce) su^2/2")
    return txt + ". Nothing is tuned to close the gap."


def agreement_statements(agreement: dict) -> list:
    """Plain sentences on the engine agreement runs: each failure, or one line on the worst agreement."""
    out = []
    for key, r in agreement.items():
        if r["passed"]:
            continue
        txt = (f"engine agreement {key}: {r['worst_series']} of the fast engine differs from Exudyn's by "
               f"{100 * r['worst_rel_rms']:.3g} % relative rms (SPEC section 12: at most {100 * r['tolerance']:g} %)")
        for what in ("liftoff_events", "zero_force_events"):
            ev = r[what]
            if ev["exudyn"] != ev["fast"]:
                txt += f"; {what.replace('_', ' ')} Exudyn {ev['exudyn']}, fast {ev['fast']}"
        if not r["record_prefix_identical"]:
            txt += "; the fast engine's run is not the start of the statistical record"
        out.append(txt + ": the fast engine's records do not stand for the model of record there")
    if agreement and not out:
        worst = max(agreement.values(), key=lambda r: r["worst_rel_rms"])
        out.append(f"Exudyn (the model of record) and the fast engine agree at every condition run on both "
                   f"({len(agreement)}): every output series within {100 * worst['tolerance']:g} % relative rms "
                   f"(worst {worst['worst_rel_rms']:.1e}, {worst['worst_series']} at {worst['condition']}), "
                   f"lift-off and zero-force counts identical")
    return out


def statements(linear: dict, nonlinear: list, limit: float = 0.10, agreement: dict | None = None) -> list:
    """Plain sentences: where the linear check fails, where the linearisation error of an rms or of the mean
    strut stroke exceeds ``limit`` (with the mean-stroke check when the result carries one), and the engine
    agreement runs (:func:`agreement_statements`)."""
    out = agreement_statements(agreement or {})
    for key, res in linear.items():
        for k, r in res["responses"].items():
            if r["fraction_in_band"] < 0.90 or not r["variance_inside"]:
                out.append(f"linear check {key} {k}: {100 * r['fraction_in_band']:.0f} % of bins in the 95 % band, "
                           f"variance ratio {r['variance_ratio']:.3f} (interval {r['variance_interval'][0]:.3f}-"
                           f"{r['variance_interval'][1]:.3f})")
    for res in nonlinear:
        bad = {k: v for k, v in res["rms_ratio"].items() if abs(v - 1.0) > limit}
        if bad:
            txt = ", ".join(f"{k} {100 * (v - 1):+.0f} %" for k, v in bad.items())
            out.append(f"linearisation error above {100 * limit:.0f} % at roughness x{res['roughness_scale']:g}, "
                       f"{res['speed_kmh']:g} km/h: {txt} (nonlinear rms vs statistically linearised PEM)")
    if not any(s.startswith("linearisation") for s in out) and nonlinear:
        out.append(f"the statistically linearised PEM is within {100 * limit:.0f} % of the nonlinear rms of every "
                   f"response at every condition run")
    for res in nonlinear:
        txt = _mean_stroke_statement(res, limit)
        if txt:
            out.append(txt)
    why = _mean_stroke_explanation(nonlinear, limit)
    if why:
        out.append(why)
    return out


def _keys(conditions, key) -> str:
    return ", ".join(key(*c) for c in conditions)


def _chi2_factor(dof: float, confidence: float = CONFIDENCE) -> tuple:
    """(lower, upper) factor of a chi-square band of ``dof`` degrees of freedom on an estimate."""
    a = 1.0 - confidence
    return dof / scipy.stats.chi2.ppf(1 - a / 2, dof), dof / scipy.stats.chi2.ppf(a / 2, dof)


def scope(plan: Plan, results: dict, full: Plan = FULL_PLAN) -> dict:
    """What a validation run checked, with every statistical check's confidence level and its tolerance as
    derived for the records actually run, and what only the full plan checks (empty for the full plan).

    Returns ``{"checks": [sentence, ...], "only_full": [sentence, ...]}``.
    """
    lead = 10.0  # SPEC section 11: the first 10 s of a taxi record are dropped from the statistics
    eng = {"exudyn": "Exudyn (the model of record)", "fast": "the fast engine"}[plan.record_engine]
    seeds = f"seed{'s' if len(plan.seeds) > 1 else ''} {', '.join(map(str, plan.seeds))}"
    scales = ", x".join(f"{s:g}" for s in sorted({s for s, _ in plan.nonlinear}))
    speeds = ", ".join(f"{v:g}" for v in sorted({v for _, v in plan.nonlinear}))
    checks = [(f"records: {eng}, {seeds}, linear {plan.linear_duration_s:g} s and nonlinear "
               f"{plan.nonlinear_duration_s:g} s each ({plan.linear_duration_s - lead:g} and "
               f"{plan.nonlinear_duration_s - lead:g} s after the {lead:g} s lead-in); {len(plan.linear)} linear "
               f"conditions ({_keys(plan.linear, condition_key)}) and {len(plan.nonlinear)} nonlinear conditions "
               f"(roughness x{scales} at {speeds} km/h, {plan.nonlinear_pavement}, isotropic)")]
    lin = list(results.get("linear", {}).values())
    if lin:
        dofs = sorted({round(r["welch_dof"], 2) for r in lin})
        segs = sorted({r["welch_segments"] for r in lin})
        lo, hi = _chi2_factor(dofs[0])
        var_dof = [rr["variance_dof"] for r in lin for rr in r["responses"].values()]
        checks.append(
            f"linear, per response: the fraction of Welch bins in {COMPARE_BAND_HZ[0]:g}-{COMPARE_BAND_HZ[1]:g} Hz "
            f"whose {100 * CONFIDENCE:g} % chi-square band holds the window-smoothed PEM (per bin "
            f"{', '.join(f'{d:g}' for d in dofs)} equivalent degrees of freedom from {', '.join(map(str, segs))} "
            f"Hann segments of {DEFAULT_SEGMENT_S:g} s, 50 % overlap, over the seeds: the band is {lo:.2f}-{hi:.2f} x "
            f"the estimate), flagged below 90 %; and the {DEFAULT_BAND_HZ[0]:g}-{DEFAULT_BAND_HZ[1]:g} Hz variance "
            f"ratio inside its {100 * CONFIDENCE:g} % interval for the record length (chi-square of "
            f"dof = 2 T (int G)^2 / int G^2: {min(var_dof):.0f}-{max(var_dof):.0f} here; the table gives each)")
    nl = results.get("nonlinear", [])
    if nl:
        checks.append(
            f"nonlinear, per response: the {DEFAULT_BAND_HZ[0]:g}-{DEFAULT_BAND_HZ[1]:g} Hz rms ratio against the "
            f"statistically linearised PEM, flagged beyond 10 %, with the {100 * CONFIDENCE:g} % interval a Gaussian "
            f"record of that length would fall in (summary.json rms_ratio_interval_if_linear); the mean strut "
            f"stroke predicted against simulated (flagged beyond 10 %), excess kurtosis, lift-offs")
    agree = results.get("agreement", {})
    if plan.checks_agreement:
        checks.append(
            f"engine agreement (SPEC section 12, deterministic, no confidence level): the seed-{plan.seeds[0]} "
            f"record of each of the {len(agree)} conditions also run on Exudyn, the model of record, over its first "
            f"{plan.agreement_duration_s:g} s (the {lead:g} s lead-in included) on the same input, against the fast "
            f"engine's (the record's own first {plan.agreement_duration_s:g} s, bit for bit): every output series "
            f"within {100 * AGREEMENT_RTOL:g} % relative rms, lift-off and zero-force counts identical; so the "
            f"statistics of the fast records hold for the model of record")
    elif plan.engine == "fast":
        checks.append("Exudyn, the model of record, is not run: this validates the fast engine only")
    only = []
    if plan == dataclasses.replace(full, engine=plan.engine):
        return {"checks": checks, "only_full": only}
    more_lin = [c for c in full.linear if c not in plan.linear]
    if more_lin:
        only.append(f"{len(more_lin)} more linear conditions: {_keys(more_lin, condition_key)}")
    more_nl = [c for c in full.nonlinear if c not in plan.nonlinear]
    if more_nl:
        only.append(f"{len(more_nl)} more nonlinear conditions: "
                    f"{_keys(more_nl, lambda s, v: nonlinear_key(s, v, full.nonlinear_pavement))}")
    if (full.seeds, full.linear_duration_s, full.nonlinear_duration_s) != (
            plan.seeds, plan.linear_duration_s, plan.nonlinear_duration_s):
        nseg = int((full.linear_duration_s - lead) / (DEFAULT_SEGMENT_S / 2)) - 1
        from profiles.estimation import welch_dof

        from ..simulate import OUTPUT_DT

        nper = round(DEFAULT_SEGMENT_S / OUTPUT_DT)
        dof = len(full.seeds) * welch_dof(nper, nseg, nper // 2)
        lo, hi = _chi2_factor(dof)
        only.append(f"longer records: seeds {', '.join(map(str, full.seeds))} of {full.linear_duration_s:g} s each "
                    f"(per-bin chi-square band {lo:.2f}-{hi:.2f} x the estimate, {dof:.1f} degrees of freedom; "
                    f"narrower variance intervals)")
    if plan.checks_agreement and full.agreement_duration_s != plan.agreement_duration_s:
        only.append(f"engine agreement over {full.agreement_duration_s:g} s records at every one of its conditions")
    return {"checks": checks, "only_full": only}
