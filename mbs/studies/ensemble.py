"""Takeoff and landing in the time domain: ensembles over profile seeds against the frozen-speed PSD.

Each ensemble member is one run over a profile synthesised with its own seed (SPEC section 11 band
0.01-10 cycles/m). Every response is first limited to the PEM band (default 0.1-30 Hz) by the zero-phase
band-pass of every run's statistics, :func:`mbs.statistics.band_limit` (a brick wall on the record's even
extension), so that the filtered variance corresponds exactly to the band integral of the PEM (SPEC
section 11, band-limited statistics). Its windowed variance along the
runway, ``(1/T) integral y^2 dt`` over the samples whose CG position lies in the window, is compared with
the frozen-speed prediction of :mod:`psd_reference.nonstationary` (the time average of sigma^2(s) over the
window, same spatial band as the profile).

Confidence intervals: chi-square with the equivalent degrees of freedom of the window,
``nu = 2 (integral sigma^2 dt)^2 / integral dt integral S_y^2 df`` (for a stationary window ``2 B_e T``),
from the frozen PSD itself; the mean of N independent seeds has ``N nu``. A window agrees when the
ensemble mean lies in the 95 % acceptance interval of the prediction (equivalently: the prediction lies in
the ensemble's 95 % confidence interval). As a check of that derivation the spread across seeds gives an
empirical ``nu_emp = 2 mean^2 / var`` per window, reported beside the theoretical one. The theory assumes a
Gaussian response, so profiles are synthesised with Gaussian (Rayleigh) amplitudes by default; with
random-phase amplitudes the window estimates scatter less and the interval is conservative.

Engines: ``exudyn`` (the multibody model of :mod:`mbs.model` driven by :mod:`mbs.simulate`, linear or
nonlinear mode) and ``reference`` (linear mode only: the 6-DOF equations of SPEC section 2 integrated
exactly for a piecewise-linear input in modal coordinates, used to separate integration errors from the
frozen approximation's limits, and fast enough for CI).

References
----------
SPEC.md sections 2, 9, 11; J. S. Bendat and A. G. Piersol (2010), Random Data, 4th ed., section 8.2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from profiles.errors import InputError
from profiles.synthesis import DEFAULT_BAND
from psd_reference.aircraft import Aircraft, static_loads
from psd_reference.laws import LINEAR
from psd_reference.linear_model import system_matrices
from psd_reference.nonstationary import (
    RunwayRun,
    WindowPrediction,
    evolutionary_psd,
    variance_confidence_interval,
    window_edges,
    window_prediction,
)
from psd_reference.pem import DEFAULT_BAND_HZ

from ..statistics import band_limit
from .runner import run_tasks

ENGINES = ("fast", "exudyn", "reference")
#: engine of an ensemble when none is named (the library and ``taxisim nonstationary`` agree)
DEFAULT_ENGINE = "fast"
ENSEMBLE_RESPONSES = ("CGA", "PSA", "NGDLC", "MGDLC")
#: synthesis band of the profiles (SPEC section 11) [cycles/m]
DEFAULT_WINDOW_M = {"takeoff": 50.0, "landing": 25.0}


def analysis_range(run: RunwayRun) -> tuple:
    """Runway range [m] of the agreement statistics.

    Takeoff: beyond the first 200 m (a slow start, where |a| tau / v is largest and the lead-in taper and
    start transient live). Landing: from 150 m (50 m taper plus more than 2.5 memory times at 61 m/s, so the
    start transient has decayed below 1 % in variance) to 100 m before rest (the frozen approximation's
    index |a| tau / v grows as 1/v towards rest).
    """
    if run.accel_mps2 < 0:
        return 150.0, min(run.length_m, run.stop_distance_m - 100.0)
    return min(200.0, 0.5 * run.length_m), run.length_m


# --------------------------------------------------------------------------- signal statistics

def windowed_variance(s, y, edges_m) -> np.ndarray:
    """Mean of y^2 over the samples whose position s lies in each window [s0, s1) (time-uniform samples).

    Parameters
    ----------
    s : (nt,) monotonic CG positions [m]; y : (..., nt) zero-mean signals; edges_m : (nwin, 2) [m]
    """
    s = np.asarray(s, dtype=float)
    y = np.asarray(y, dtype=float)
    edges = np.atleast_2d(np.asarray(edges_m, dtype=float))
    if s.ndim != 1 or y.shape[-1] != s.size:
        raise InputError("s must be 1-D with one position per sample of y")
    ds = np.diff(s)
    if np.any(ds < 0) and np.any(ds > 0):
        raise InputError("positions s must be monotonic")
    order = np.argsort(s, kind="stable") if s[-1] < s[0] else np.arange(s.size)
    ss, yy = s[order], y[..., order]
    csum = np.concatenate([np.zeros(yy.shape[:-1] + (1,)), np.cumsum(yy * yy, axis=-1)], axis=-1)
    i0 = np.searchsorted(ss, edges[:, 0], side="left")
    i1 = np.searchsorted(ss, edges[:, 1], side="left")
    count = i1 - i0
    if np.any(count < 2):
        raise InputError("a window holds fewer than 2 samples; use longer windows or a higher rate")
    return (csum[..., i1] - csum[..., i0]) / count


# --------------------------------------------------------------------------- time histories

@dataclass(frozen=True)
class TimeHistory:
    """One run: time t [s], CG position s [m], speed v [m/s] and the raw responses (name -> (nt,))."""

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    responses: dict
    fs: float
    meta: dict = field(default_factory=dict)


def _foh_modal(A, B, u, dt, xi0):
    """Exact response of ``xi' = A xi + B u`` to an input linear between samples (first-order hold).

    Diagonalised: each mode ``eta' = lam eta + b u`` obeys
    ``eta[k] = phi eta[k-1] + b (g1 u[k-1] + g2 u[k])``, ``phi = exp(lam h)``,
    ``g2 = (phi - 1 - lam h)/(lam^2 h)``, ``g1 = (phi - 1)/lam - g2``; one first-order recursion per mode
    (scipy.signal.lfilter) plus the free response of the initial state.
    """
    from scipy.signal import lfilter

    lam, V = np.linalg.eig(A)
    Vinv = np.linalg.inv(V)
    Bm = Vinv @ B  # (nmodes, ninputs)
    z = lam * dt
    phi = np.exp(z)
    g2 = (phi - 1.0 - z) / (lam * z)
    g1 = (phi - 1.0) / lam - g2
    drive = Bm @ u  # (nmodes, nt) complex
    eta = np.empty_like(drive)
    eta0 = Vinv @ xi0
    k = np.arange(u.shape[1])
    for m in range(lam.size):
        forced = lfilter([g2[m], g1[m]], [1.0, -phi[m]], drive[m])
        # lfilter starts as if eta[-1] = 0 and u[-1] = 0: add the free decay of the difference at k = 0
        eta[m] = forced + (eta0[m] - forced[0]) * phi[m] ** k
    return (V @ eta).real


def simulate_reference(ac: Aircraft, run: RunwayRun, excitation, fs: float = 1000.0,
                       duration: float | None = None) -> TimeHistory:
    """Linear-mode run by the exact first-order-hold solution of SPEC section 2 (no Exudyn).

    With ``Y = X' - M^-1 Ct q`` the equations ``M X'' + C X' + K X = Kt q + Ct q'`` become first order in
    (X, Y) with the input q alone: ``X' = Y + M^-1 Ct q``, ``Y' = -M^-1 K X - M^-1 C Y + M^-1 (Kt - C M^-1 Ct) q``.
    The run starts at static equilibrium on the road under the wheels at t = 0. Responses: CGA, PSA,
    NGDLC, MGDLC (right main), MGDLC_L, with DLCs normalised by the static loads at rest (SPEC section 3).

    Parameters
    ----------
    ac : Aircraft; run : RunwayRun
    excitation : object with ``time_inputs(s, v) -> (q, q')`` arrays (nt, 3) (:class:`mbs.excitation.WheelExcitation`)
    fs : sampling rate [Hz]; the input content up to 10 cycles/m x v must stay below fs - 30 Hz so that
        nothing aliases into the 0.1-30 Hz band (1 kHz covers 97 m/s)
    duration : run time [s] (default: the whole run, stopping 0.5 s before rest for a landing)
    """
    if duration is None:
        duration = run.duration_s - (0.5 if run.accel_mps2 < 0 else 0.0)
    nt = int(math.floor(duration * fs)) + 1
    t = np.arange(nt) / fs
    s = run.position(t)
    v = run.speed_at_time(t)
    q, dq = excitation.time_inputs(s, v)
    q, dq = q.T, dq.T  # (3, nt)
    sysm = system_matrices(ac)
    Minv = np.diag(1.0 / np.diag(sysm.M))
    K, C, Kt, Ct = sysm.K, sysm.C, sysm.Kt, sysm.Ct
    A = np.block([[np.zeros((6, 6)), np.eye(6)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([Minv @ Ct, Minv @ (Kt - C @ Minv @ Ct)])
    X0 = np.linalg.solve(K, Kt @ q[:, 0])  # static on the initial road elevations
    xi0 = np.concatenate([X0, -Minv @ Ct @ q[:, 0]])
    xi = _foh_modal(A, B, q, 1.0 / fs, xi0)
    X = xi[:6]
    Xd = xi[6:] + Minv @ Ct @ q
    body_acc = (Minv @ (-K @ X - C @ Xd + Kt @ q + Ct @ dq))[:2]
    W = static_loads(ac)
    resp = {"CGA": body_acc[0], "PSA": body_acc[0] + ac.xp * body_acc[1]}
    for i, name in enumerate(("NGDLC", "MGDLC", "MGDLC_L")):
        ft = ac.tyre_stiffness[i] * (q[i] - X[3 + i]) + ac.tyre_damping[i] * (dq[i] - Xd[3 + i])
        resp[name] = ft / W[i]
    return TimeHistory(t=t, s=s, v=v, responses=resp, fs=fs, meta={"engine": "reference", "mode": LINEAR})


def exudyn_scenario(run: RunwayRun):
    """The :mod:`mbs.scenarios` speed history of a RunwayRun (same v0, a, mass case and lift coefficient).

    A landing ends 0.5 s before rest (v = 0.93 m/s), a takeoff at the run length.
    """
    from ..scenarios import from_roll

    return from_roll(run, run.duration_s - (0.5 if run.accel_mps2 < 0 else 0.0))


def simulate_time_domain(ac: Aircraft, run: RunwayRun, excitation, mode: str = LINEAR, engine: str = "exudyn",
                         **options) -> TimeHistory:
    """One takeoff or landing run of the time-domain model (:func:`mbs.simulate.run`), SPEC response names.

    ``engine``: "exudyn" (the multibody model of record) or "fast" (the compiled engine, same equations).

    ``options`` go to :func:`mbs.simulate.run` (``step``, ``output_dt``, ``laws``); the default step is
    the simulator's (0.5 ms at 100 km/h, shorter in proportion above), the default output interval 1 ms.
    DLCs are the tyre force minus the static load under the current lift, divided by the load at rest.
    """
    from .. import simulate as sim

    res = sim.run(ac, exudyn_scenario(run), excitation, mode=mode, engine=engine, **options)
    resp = {"CGA": res.series["CGA"], "PSA": res.series["PSA"], "NGDLC": res.series["NGDLC"],
            "MGDLC": res.series["MGDLC_R"], "MGDLC_L": res.series["MGDLC_L"]}
    fs = 1.0 / float(res.settings.get("output_dt_s", res.t[1] - res.t[0]))
    meta = {"engine": engine, "mode": mode, "step_s": res.settings.get("step_s"), "timing": res.timing,
            "liftoff_events": dict(res.liftoff_events)}
    return TimeHistory(t=res.t, s=res.s, v=res.v, responses=resp, fs=fs, meta=meta)


# --------------------------------------------------------------------------- ensembles

@dataclass(frozen=True)
class EnsembleResult:
    """Windowed variances of an ensemble of runs against the frozen-speed prediction.

    Attributes
    ----------
    scenario, engine, mode : str
    seeds : tuple of int
    edges_m : (nwin, 2) windows [m]; centre_m : (nwin,)
    window_variance : dict name -> (nseeds, nwin) band-limited window variance of every run
    mean : dict name -> (nwin,) ensemble mean
    prediction : WindowPrediction of the frozen method (mean and dof of one run's estimate)
    accept_lo, accept_hi : dict name -> (nwin,) 95 % acceptance interval of the ensemble mean under the
        prediction (chi-square, nu = nseeds x dof)
    ci_lo, ci_hi : dict name -> (nwin,) 95 % confidence interval of the ensemble mean's variance
    inside : dict name -> (nwin,) bool, ensemble mean inside the acceptance interval
    analysed : (nwin,) bool, window within :func:`analysis_range`
    dof_empirical : dict name -> (nwin,) ``2 mean^2 / var`` across seeds (check of the dof; nan for 1 seed)
    confidence : float
    meta : dict (band, spatial band, amplitudes, sampling rate, run descriptions)
    """

    scenario: str
    engine: str
    mode: str
    seeds: tuple
    edges_m: np.ndarray
    centre_m: np.ndarray
    window_variance: dict
    mean: dict
    prediction: WindowPrediction
    accept_lo: dict
    accept_hi: dict
    ci_lo: dict
    ci_hi: dict
    inside: dict
    analysed: np.ndarray
    dof_empirical: dict
    confidence: float = 0.95
    meta: dict = field(default_factory=dict)

    def fraction_inside(self, name: str | None = None) -> float:
        """Fraction of the analysed windows inside the interval (one response, or all pooled)."""
        names = [name] if name else list(self.inside)
        hits = np.concatenate([self.inside[k][self.analysed] for k in names])
        return float(hits.mean()) if hits.size else float("nan")

    def summary(self) -> dict:
        return {"scenario": self.scenario, "engine": self.engine, "mode": self.mode, "seeds": list(self.seeds),
                "confidence": self.confidence,
                "fraction_inside": {k: self.fraction_inside(k) for k in self.inside},
                "fraction_inside_all": self.fraction_inside(),
                "windows_analysed": int(self.analysed.sum()),
                "outside_windows_m": {k: self.centre_m[self.analysed & ~self.inside[k]].tolist()
                                      for k in self.inside},
                "dof_ratio_empirical_over_theory_median": {
                    k: float(np.nanmedian(self.dof_empirical[k][self.analysed] / (self.prediction.dof[k][
                        self.analysed]))) if len(self.seeds) > 1 else None for k in self.inside},
                "meta": self.meta}


def ensemble_statistics(histories, evo_fine, edges_m, analysed, band=DEFAULT_BAND_HZ, confidence: float = 0.95,
                        responses=ENSEMBLE_RESPONSES, scenario="", engine="", mode="", seeds=(),
                        meta=None) -> EnsembleResult:
    """Band-limit every run, take window variances and compare them with the frozen prediction."""
    edges = np.atleast_2d(np.asarray(edges_m, dtype=float))
    pred = window_prediction(evo_fine, edges)
    wv = {k: [] for k in responses}
    for h in histories:
        for k in responses:
            wv[k].append(windowed_variance(h.s, band_limit(h.responses[k], h.fs, band), edges))
    nseeds = len(histories)
    out = {key: {} for key in ("wv", "mean", "alo", "ahi", "clo", "chi", "inside", "dofe")}
    for k in responses:
        arr = np.array(wv[k])
        mean = arr.mean(axis=0)
        nu = nseeds * pred.dof[k]
        alo, ahi = pred.interval(k, nseeds, confidence)
        clo, chi = variance_confidence_interval(mean, nu, confidence)
        if nseeds > 1:
            var = arr.var(axis=0, ddof=1)
            dofe = np.where(var > 0, 2 * mean**2 / np.where(var > 0, var, 1), np.inf)
        else:
            dofe = np.full(mean.shape, np.nan)
        for key, val in zip(out, (arr, mean, alo, ahi, clo, chi, (alo <= mean) & (mean <= ahi), dofe)):
            out[key][k] = val
    return EnsembleResult(scenario=scenario, engine=engine, mode=mode, seeds=tuple(seeds), edges_m=edges,
                          centre_m=edges.mean(axis=1), window_variance=out["wv"], mean=out["mean"],
                          prediction=pred, accept_lo=out["alo"], accept_hi=out["ahi"], ci_lo=out["clo"],
                          ci_hi=out["chi"], inside=out["inside"], analysed=np.asarray(analysed, bool),
                          dof_empirical=out["dofe"], confidence=confidence, meta=dict(meta or {}))


def default_windows(run: RunwayRun, window_m: float | None = None) -> tuple:
    """Contiguous windows over the run and which of them are analysed.

    They start at 0 m (10 m for a run from rest, where v(0) = 0) and end 20 m before rest for a landing.
    """
    L = window_m or DEFAULT_WINDOW_M.get(run.name, 50.0)
    start = 0.0 if run.v0_mps > 0 else 10.0
    end = run.length_m if run.accel_mps2 >= 0 else run.stop_distance_m - 20.0
    edges = window_edges(start, end, L)
    lo, hi = analysis_range(run)
    analysed = (edges[:, 0] >= lo - 1e-9) & (edges[:, 1] <= hi + 1e-9)
    return edges, analysed


def make_excitation(ac: Aircraft, roughness, run: RunwayRun, seed: int, amplitudes: str = "gaussian",
                    coherence: str = "isotropic", band=DEFAULT_BAND, dx: float = 0.05):
    """The three wheel tracks of one ensemble member (:func:`mbs.excitation.synthesised`)."""
    from ..excitation import synthesised

    return synthesised(ac, roughness, run.length_m, seed=seed, dx=dx, band=band, coherence=coherence,
                       amplitudes=amplitudes)


def ensemble_member(task: dict) -> TimeHistory:
    """One run of an ensemble: the profile of ``task["seed"]`` through the task's engine (a runner task)."""
    ac, run = task["ac"], task["run"]
    exc = make_excitation(ac, task["roughness"], run, task["seed"], task["amplitudes"], task["coherence"])
    if task["engine"] == "reference":
        return simulate_reference(ac, run, exc, task["fs"] or 1000.0)
    opts = dict(task["engine_options"] or {})
    if task["fs"]:
        opts.setdefault("output_dt", 1.0 / task["fs"])
    return simulate_time_domain(ac, run, exc, task["mode"], engine=task["engine"], **opts)


def _iterable_progress(progress, items):
    """A per-finished-task callable(n) from an iterable-wrapping progress (``progress(items)``, e.g. tqdm):
    the wrapper is advanced once per finished run, and exhausted (a tqdm closes) after the last."""
    it = iter(progress(items))
    next(it, None)  # as a for loop over it would before the first run

    def advance(n: int) -> None:
        for _ in range(n):
            next(it, None)

    return advance


def run_ensemble(ac: Aircraft, roughness, run: RunwayRun, seeds, engine: str = DEFAULT_ENGINE,
                 mode: str = LINEAR, window_m: float | None = None, band=DEFAULT_BAND_HZ,
                 coherence: str = "isotropic", amplitudes: str = "gaussian", fs: float | None = None,
                 confidence: float = 0.95, progress=None, pred_ds: float = 2.0,
                 engine_options: dict | None = None, workers: int = 1, executor=None) -> EnsembleResult:
    """Runs over profile seeds, band-limited windowed variances, and the frozen-method comparison.

    Parameters
    ----------
    ac : Aircraft at the run's mass case; roughness : PSD model; run : RunwayRun
    seeds : iterable of int, one profile per run
    engine : {"fast", "exudyn", "reference"}
        DEFAULT_ENGINE ("fast", as ``taxisim nonstationary``: the compiled engine, the same equations as
        the Exudyn model of record, SPEC section 12); "exudyn" the multibody model itself; "reference" the
        exact linear integrator (linear mode only).
    mode : {"linear", "nonlinear"} (nonlinear needs fast or exudyn)
    window_m : window length [m] (default 50 m takeoff, 25 m landing); a window longer than the
        analysed run is a ValueError
    band : PEM band [Hz]; coherence, amplitudes : profile synthesis
    fs : sampling rate [Hz] (engine default when None)
    progress : callable(iterable) -> iterable (e.g. tqdm), optional
    pred_ds : position step of the fine evolutionary PSD used for window predictions [m]
    engine_options : options of :func:`simulate_time_domain` (``step``, ``laws``, ...)
    workers, executor : how the runs (independent seeds) are dispatched, by
        :func:`mbs.studies.runner.run_tasks`: default one after the other in this process; the result does
        not depend on them
    """
    if engine not in ENGINES:
        raise InputError(f"unknown engine {engine!r}; valid: {', '.join(ENGINES)}")
    if engine == "reference" and mode != LINEAR:
        raise InputError("the reference engine is linear only; use engine='fast' or 'exudyn' for the nonlinear mode")
    seeds = [int(x) for x in seeds]
    if not seeds:
        raise InputError("an ensemble needs at least one seed")
    edges, analysed = default_windows(run, window_m)
    positions = np.unique(np.concatenate([np.arange(edges[0, 0], edges[-1, 1], pred_ds), edges.ravel()]))
    evo_fine = evolutionary_psd(ac, roughness, run, positions=positions, coherence_kind=coherence, band=band,
                                spatial_band=DEFAULT_BAND, responses=ENSEMBLE_RESPONSES)
    tasks = [{"ac": ac, "roughness": roughness, "run": run, "seed": seed, "engine": engine, "mode": mode,
              "amplitudes": amplitudes, "coherence": coherence, "fs": fs, "engine_options": engine_options}
             for seed in seeds]
    histories = run_tasks(ensemble_member, tasks, executor=executor, workers=workers,
                          progress=_iterable_progress(progress, seeds) if progress else None)
    meta = {"band_hz": list(band), "profile_band_cpm": list(DEFAULT_BAND), "amplitudes": amplitudes,
            "coherence": coherence, "fs_hz": histories[0].fs, "window_m": float(edges[0, 1] - edges[0, 0]),
            "analysis_range_m": list(analysis_range(run)), "run": run.as_dict(),
            "interval": "chi-square, nu = nseeds x 2 (int sigma^2 dt)^2 / int dt int S^2 df (frozen PSD)",
            "band_limit": "zero-phase brick wall on the record's even extension (mbs.statistics.band_limit)"}
    return ensemble_statistics(histories, evo_fine, edges, analysed, band, confidence, ENSEMBLE_RESPONSES,
                               run.name, engine, mode, seeds, meta)
