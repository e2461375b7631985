"""Validation harness: the Exudyn time-domain model against the PEM reference (SPEC sections 7, 8, 11).

Two checks:

- linear: Exudyn in linear mode on a synthesised profile against the PEM of the same condition, with the
  input restricted to the synthesis band. Per response, the fraction of Welch bins in 0.2-20 Hz whose
  chi-square band holds the PEM (smoothed by the Welch window's kernel, so narrow peaks are compared
  fairly), and the simulated band variance (0.1-30 Hz) against the PEM's with its interval.
- nonlinear: Exudyn in nonlinear mode against the statistically linearised PEM at several roughness scale
  factors (Gd multiplied) and speeds: rms ratios, predicted against simulated mean strut stroke shift,
  kurtosis, lift-off counts.

Every condition runs in its own process (one Exudyn model per worker; EXUDYN_NOTES: Python user functions
hold the GIL), so a study scales over cores; results do not depend on the number of workers.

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

from profiles.estimation import chi2_band
from profiles.psd_models import DEFAULT_PRESET, PAPER_PRESETS, ScaledPSD, get_preset
from profiles.synthesis import DEFAULT_BAND
from psd_reference.aircraft import DEFAULT_AIRCRAFT, KMH, load_aircraft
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
    engine: str = "exudyn"  # the model of record; "fast" for the compiled engine (SPEC section 12)


FULL_PLAN = Plan(linear=tuple((p, v, c) for p in PAVEMENTS for v in SPEEDS_KMH for c in COHERENCES),
                 nonlinear=tuple((s, v) for v in SPEEDS_KMH for s in SCALES),
                 linear_duration_s=310.0, nonlinear_duration_s=310.0, seeds=(1, 2))
QUICK_PLAN = Plan(linear=tuple((p, REFERENCE_SPEED_KMH, "isotropic") for p in PAPER_PRESETS),
                  nonlinear=tuple((s, REFERENCE_SPEED_KMH) for s in SCALES),
                  linear_duration_s=130.0, nonlinear_duration_s=130.0, seeds=(1,))


def condition_key(pavement: str, speed_kmh: float, coherence: str) -> str:
    return f"{pavement}/{speed_kmh:g}kmh/{coherence}"


def _simulate(ac, model, speed: float, duration: float, seed: int, mode: str, coherence: str,
              engine: str = "exudyn"):
    """One constant-speed run on a synthesised profile; returns the RunResult."""
    from .. import excitation, scenarios, simulate

    sc = scenarios.taxi(speed, duration=duration, mass_case=ac.mass_case, ac=ac)
    exc = excitation.synthesised(ac, model, sc.distance, seed=seed, band=DEFAULT_BAND, coherence=coherence)
    return simulate.run(ac, sc, exc, mode=mode, engine=engine)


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
                     aircraft: str = DEFAULT_AIRCRAFT, engine: str = "exudyn") -> dict:
    """Linear Exudyn vs PEM at one condition: per response fraction in band and variance check.

    Returns a JSON-ready dict with, per response of MAIN_RESPONSES, ``fraction_in_band``,
    ``variance_ratio``, ``variance_interval`` and ``variance_inside``, plus the spectra for plotting.
    """
    ac = load_aircraft(aircraft, "taxi")
    model = get_preset(pavement)
    speed = speed_kmh * KMH
    names = [response_key(k) for k in MAIN_RESPONSES]
    recs = []
    fs = None
    for seed in seeds:
        res = _simulate(ac, model, speed, duration, seed, LINEAR, coherence, engine)
        rec, fs = _records(res, names)
        recs.append(rec)
    est = ensemble_welch(recs, fs)
    record_s = sum(r.shape[1] for r in recs) / fs
    # a reference grid wide enough for the window kernel on both sides of the compared bins
    ref = pem_response(ac, model, speed, coherence, band=(0.005, 45.0), df=0.005, spatial_band=DEFAULT_BAND)
    out = {"pavement": pavement, "speed_kmh": speed_kmh, "coherence": coherence, "record_s": record_s,
           "seeds": list(seeds), "responses": {}}
    spectra = {"freq": est.freq}
    for i, (k, key) in enumerate(zip(MAIN_RESPONSES, names)):
        one = dataclasses.replace(est, psd=est.psd[i], lower=est.lower[i], upper=est.upper[i])
        smooth = smooth_reference(ref.freq, ref.psd[key], one)
        frac = fraction_in_band(one, smooth, COMPARE_BAND_HZ)
        sim_var = float(welch_band_variance(one, DEFAULT_BAND_HZ))
        chk = variance_check(sim_var, ref.freq, ref.psd[key], record_s, DEFAULT_BAND_HZ, CONFIDENCE)
        out["responses"][k] = {"fraction_in_band": frac, "variance_ratio": chk.ratio,
                               "variance_interval": [chk.lower, chk.upper], "variance_inside": chk.inside,
                               "variance_dof": chk.dof, "sim_variance": sim_var,
                               "pem_variance": float(band_variance(ref.freq, ref.psd[key], DEFAULT_BAND_HZ))}
        spectra[k] = {"psd": est.psd[i], "lower": est.lower[i], "upper": est.upper[i], "pem": smooth}
    out["_spectra"] = spectra
    return out


def nonlinear_condition(scale: float, speed_kmh: float, duration: float, seeds, pavement: str = DEFAULT_PRESET,
                        aircraft: str = DEFAULT_AIRCRAFT, engine: str = "exudyn") -> dict:
    """Nonlinear Exudyn vs the statistically linearised PEM at one roughness scale and speed."""
    ac = load_aircraft(aircraft, "taxi")
    model = ScaledPSD(get_preset(pavement), scale)
    speed = speed_kmh * KMH
    names = [response_key(k) for k in MAIN_RESPONSES]
    recs, strokes, liftoffs = [], [], 0
    fs = None
    for seed in seeds:
        res = _simulate(ac, model, speed, duration, seed, NONLINEAR, "isotropic", engine)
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
    return {
        "roughness_scale": scale, "speed_kmh": speed_kmh, "pavement": pavement, "seeds": list(seeds),
        "record_s": record_s,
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


def _job(job: tuple):
    """One condition of a plan, ``(kind, args)``; returns ``(kind, args, result)``."""
    kind, args = job
    return kind, args, (linear_condition(*args) if kind == "linear" else nonlinear_condition(*args))


def run_plan(plan: Plan, workers: int = 1, progress=None) -> dict:
    """Run every condition of a plan (over ``workers`` processes); returns the JSON-ready results.

    ``progress`` is called with each finished condition (a tqdm ``update``-style callable). Dispatch:
    :func:`mbs.studies.runner.run_tasks` (results in plan order whatever the workers).
    """
    jobs = [("linear", (p, v, c, plan.linear_duration_s, plan.seeds, DEFAULT_AIRCRAFT, plan.engine))
            for p, v, c in plan.linear]
    jobs += [("nonlinear", (s, v, plan.nonlinear_duration_s, plan.seeds, plan.nonlinear_pavement, DEFAULT_AIRCRAFT,
                            plan.engine)) for s, v in plan.nonlinear]
    done = run_tasks(_job, jobs, workers=workers, progress=progress, mp_context="fork")
    linear, nonlinear = {}, []
    for kind, args, res in done:
        if kind == "linear":
            linear[condition_key(*args[:3])] = res
        else:
            nonlinear.append(res)
    return {"linear": linear, "nonlinear": nonlinear, "statements": statements(linear, nonlinear)}


#: the wider band over which the mean-stroke check evaluates the strut statistics [Hz] (issue 13)
MEAN_STROKE_WIDE_BAND_HZ = (0.01, 100.0)
#: frequency step of the mean-stroke check's PEM evaluations [Hz]
MEAN_STROKE_DF_HZ = 0.01


def percent_text(fraction: float) -> str:
    """A fraction as a percentage with one decimal, rounded down: 0.9997 reads "99.9 %", never "100.0 %"."""
    if not math.isfinite(fraction):
        return "n/a"
    return f"{math.floor(1000.0 * fraction + 1e-9) / 10.0:.1f} %"


def mean_stroke_check(res: dict, aircraft: str = DEFAULT_AIRCRAFT, wide_band=MEAN_STROKE_WIDE_BAND_HZ,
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

    ac = load_aircraft(aircraft, "taxi")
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


def statements(linear: dict, nonlinear: list, limit: float = 0.10) -> list:
    """Plain sentences: where the linear check fails, where the linearisation error of an rms or of the mean
    strut stroke exceeds ``limit`` (with the mean-stroke check when the result carries one)."""
    out = []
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
