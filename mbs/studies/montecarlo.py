"""Nonlinear Monte Carlo study: time-domain runs over sampled parameters and/or profile seeds, in parallel.

The study is a list of tasks (case, index). A task carries everything its run needs: the multipliers of
its parameter groups (``1 + cov z``, z a normal truncated at +/- 4 sigma, as in
:mod:`psd_reference.montecarlo`) and the seed of its profile. Both come from
``numpy.random.SeedSequence(seed, spawn_key=(case number, index))``, so a sample's inputs, and with them its
result, depend only on (seed, case, index): never on the number of workers, the order the runs finish in or
an interruption.

Tasks run through :func:`mbs.studies.runner.run_tasks`: in this process, over a ``ProcessPoolExecutor``
made from ``workers``, or through any ``concurrent.futures``-style executor passed in, such as a
``dask.distributed`` client's ``client.get_executor()`` for cluster runs. Only this process writes the
results file: one JSON line per finished sample, appended and flushed as it finishes, after a header line
describing the study. Re-running the same study on the same file resumes it: finished
samples are read back and skipped, a torn last line (a crash in mid-write) is cut off, nothing is
recomputed twice or lost; a file written by a different study is refused.

Profiles: ``profile="fixed"`` drives every sample with one profile (seed from the study seed), so a
structural group's scatter is structural only; ``"per-sample"`` gives each sample its own profile. The
case ``profile`` keeps the structure nominal and varies only the profile seed: the scatter of the
variance estimate of one finite record.

References
----------
SPEC.md sections 10 and 11.
"""
from __future__ import annotations

import contextlib
import json
import os
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from profiles.errors import InputError
from profiles.psd_models import DEFAULT_PRESET
from psd_reference.laws import NONLINEAR
from psd_reference.linear_model import response_key
from psd_reference.montecarlo import (
    DEFAULT_COV,
    DEFAULT_TRUNCATION,
    GROUPS,
    RESPONSES,
    STRUCTURAL_GROUPS,
    check_cov,
    cov_interval,
    cov_standard_error,
    interval_summary,
    sample_statistics,
    truncated_normal,
)
from psd_reference.pem import REFERENCE_SPEED_MPS

# StudyMismatch, ResultsFileError: part of this module's API
from .runner import ResultsFileError, StudyMismatch, read_records, run_resumable  # noqa: F401

#: the series of the four responses (MGDLC: the right main gear, SPEC section 3)
RESPONSE_SERIES = tuple(response_key(k) for k in RESPONSES)

PROFILE = "profile"
NL_CASES = (*GROUPS, PROFILE)
PROFILE_MODES = ("fixed", "per-sample")
#: samples of one compiled batch call of the fast engine (a chunk is one task of the runner)
BATCH_SAMPLES = 32
FORMAT_VERSION = 1


class SampleFailure(RuntimeError):
    """A sample's run failed (e.g. the solver diverged): names the case and index of the sample."""

    def __init__(self, case: str, index: int, message: str):
        super().__init__(case, index, message)  # all in args, so that it pickles back from a worker
        self.case, self.index, self.message = case, int(index), message

    def __str__(self) -> str:
        return f"sample {self.index} of case {self.case!r}: {self.message}"


@dataclass(frozen=True)
class NonlinearStudy:
    """Definition of a nonlinear Monte Carlo study; everything that fixes its results.

    Attributes
    ----------
    samples : int
        Samples per case.
    seed : int
    cases : tuple of str
        Names from NL_CASES.
    cov, truncation : coefficient of variation [-] and truncation [sigma] of the parameter draws.
    profile : {"fixed", "per-sample"}
    run : dict
        Settings passed to every run (speed_mps, mass_case, pavement, duration_s, mode, engine): JSON values.
    aircraft : psd_reference.aircraft.Aircraft, optional
        The study's aircraft, loaded (any mass case of its file; the runs use ``run["mass_case"]``); default
        the built-in B737-800. Every task carries the object (a worker never loads a file); the results
        file's identity names it (``run["aircraft"]`` of :meth:`header`: the built-in name or the file).
    """

    samples: int
    seed: int = 0
    cases: tuple = GROUPS
    cov: float = DEFAULT_COV
    truncation: float = DEFAULT_TRUNCATION
    profile: str = "fixed"
    run: dict = field(default_factory=lambda: {"speed_mps": REFERENCE_SPEED_MPS})
    aircraft: object = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        from psd_reference.aircraft import study_aircraft

        object.__setattr__(self, "cases", tuple(self.cases))
        object.__setattr__(self, "aircraft", study_aircraft(self.aircraft))
        if "aircraft" in self.run:
            raise InputError("run['aircraft']: give the study's aircraft, loaded, as NonlinearStudy(aircraft=...)")
        if self.samples < 2:
            raise InputError(f"a Monte Carlo study needs at least 2 samples, got {self.samples}")
        if not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise InputError(f"seed must be an integer >= 0, got {self.seed!r}")
        for c in self.cases:
            if c not in NL_CASES:
                raise InputError(f"unknown Monte Carlo case {c!r}; valid: {', '.join(NL_CASES)}")
        if self.profile not in PROFILE_MODES:
            raise InputError(f"unknown profile mode {self.profile!r}; valid: {', '.join(PROFILE_MODES)}")
        check_cov(self.cov, self.truncation)

    def header(self) -> dict:
        """The study's identity, written as the first line of the results file."""
        return {"format": "taxisim-mc-nonlinear", "version": FORMAT_VERSION, "samples": int(self.samples),
                "seed": int(self.seed), "cases": list(self.cases), "cov_input": float(self.cov),
                "truncation_sigma": float(self.truncation), "profile": self.profile,
                "run": json.loads(json.dumps({**self.run, "aircraft": aircraft_label(self.aircraft)}))}

    def fixed_profile_seed(self) -> int:
        ss = np.random.SeedSequence(self.seed, spawn_key=(len(NL_CASES),))
        return int(ss.generate_state(1, np.uint32)[0])

    def task(self, case: str, index: int) -> dict:
        """The inputs of sample ``index`` of ``case``: a function of (seed, case, index) only."""
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(NL_CASES.index(case), index)))
        groups = (case,) if case in STRUCTURAL_GROUPS else tuple(STRUCTURAL_GROUPS) if case == "all" else ()
        z = truncated_normal(rng, len(STRUCTURAL_GROUPS), self.truncation)  # always drawn: fixed stream
        factors = {g: float(1.0 + self.cov * z[list(STRUCTURAL_GROUPS).index(g)]) for g in groups}
        own_seed = int(rng.integers(0, 2**32))
        seed = own_seed if (case == PROFILE or self.profile == "per-sample") else self.fixed_profile_seed()
        return {"case": case, "index": int(index), "factors": factors, "profile_seed": seed,
                "run": dict(self.run), "aircraft": self.aircraft}

    def tasks(self) -> list:
        return [self.task(c, i) for c in self.cases for i in range(self.samples)]


@dataclass(frozen=True)
class NonlinearResult:
    """Results of a nonlinear study, ordered by case then index (independent of the finishing order).

    Attributes
    ----------
    study : NonlinearStudy
    cases, responses : tuple of str
    variance : ndarray (ncases, N, 4)
        Band variance of CGA, PSA, NGDLC, MGDLC of every sample [(m/s^2)^2, (m/s^2)^2, -, -].
    cov, cov_stderr, mean_variance : ndarray (ncases, 4)
        (cov_stderr: large-sample, not valid at small N)
    cov_lo, cov_hi : ndarray (ncases, 4)
        INTERVAL_LEVEL confidence interval of cov (:func:`psd_reference.montecarlo.cov_interval`)
    records : tuple of dict
        Every sample's line of the results file (inputs and outputs).
    """

    study: NonlinearStudy
    cases: tuple
    responses: tuple
    variance: np.ndarray
    mean_variance: np.ndarray
    cov: np.ndarray
    cov_stderr: np.ndarray
    cov_lo: np.ndarray
    cov_hi: np.ndarray
    records: tuple = field(repr=False)

    def cov_table(self) -> dict:
        return {c: {r: float(self.cov[i, j]) for j, r in enumerate(self.responses)}
                for i, c in enumerate(self.cases)}

    def summary(self) -> dict:
        h = self.study.header()
        return {"samples": h["samples"], "seed": h["seed"], "cov_input": h["cov_input"],
                "truncation_sigma": h["truncation_sigma"], "profile": h["profile"], **h["run"],
                "nonlinear": True, "cov": self.cov_table(),
                "cov_interval": interval_summary(self.cases, self.responses, self.cov_lo, self.cov_hi,
                                                 self.study.samples)}


# ------------------------------------------------------------------------------------------ results file
def read_results(path, study: NonlinearStudy | None = None, repair: bool = False) -> dict:
    """Finished samples of a results file: ``{(case, index): record}``.

    Parameters
    ----------
    path : results file (JSON lines: a header, then one record per sample)
    study : if given, the header must be this study's (else StudyMismatch)
    repair : cut a torn last line off the file (what a resume does); otherwise it is only ignored

    Raises
    ------
    StudyMismatch
    ResultsFileError
        A damaged line that is not the last, a line that is not a sample record, a sample written twice.
    """
    return read_records(path, None if study is None else study.header(), repair, kind="nonlinear-study")


def run_nonlinear_study(study: NonlinearStudy, fn, path, executor=None, workers: int = 1, progress=None,
                        mp_context=None, batch_fn=None, batch_size: int = BATCH_SAMPLES) -> NonlinearResult:
    """Run (or resume) a nonlinear study, appending each sample's result to ``path`` as it finishes.

    Parameters
    ----------
    study : NonlinearStudy
    fn : callable(task dict) -> dict
        The per-sample run; must return ``{"variance": {"CGA", "PSA", "NGDLC", "MGDLC"}, ...}`` (JSON
        values). A module-level function, so that processes and cluster workers can import it.
    path : results file (created with its header if missing)
    executor : concurrent.futures-style executor, optional
        E.g. ``dask.distributed.Client(...).get_executor()``; it is not shut down here. Without one, a
        ``ProcessPoolExecutor(workers)`` is used (``workers = 1``: the runs happen in this process).
        Dispatch, first-failure, interrupt and resume rules: :func:`mbs.studies.runner.run_resumable`; a
        sample that fails is re-raised after the running ones are written, so a rerun resumes after it.
    progress : callable(int), optional
        Called with 1 for every sample finished (and once with the count already on disk).
    mp_context : multiprocessing context of the pool made here (default: the platform's default)
    batch_fn : callable(list of task dicts) -> list of dicts, optional
        Runs many samples in one call (:func:`run_sample_batch`, one compiled loop per process); the
        samples still to do are then dispatched in chunks of ``batch_size``, each chunk one task.

    Returns
    -------
    NonlinearResult
        From every record of the file (ordered by case and index).
    """
    def record(task, out):
        return {"case": task["case"], "index": task["index"], "factors": task["factors"],
                "profile_seed": task["profile_seed"], **out}

    try:
        with _one_blas_thread(executor is None and workers > 1):
            records = run_resumable(study.tasks(), path, study.header(), record, fn=fn, batch_fn=batch_fn,
                                    batch_size=batch_size, executor=executor, workers=workers,
                                    progress=progress, mp_context=mp_context, kind="nonlinear-study")
    finally:
        _batch_scratch().clear()  # the batches run in this process (workers = 1): free their memory
    return collect(study, records)


@contextlib.contextmanager
def _one_blas_thread(apply: bool):
    """Worker processes started meanwhile use one BLAS thread each (unless the environment says otherwise).

    A pool holds one worker per core already; OpenBLAS's own threads on top oversubscribe the cores, and
    the tall, thin matrix products of a sample's outputs ((nt, 6) @ (6, 3)) then took ~100 ms instead of
    5 ms on a loaded 2-core machine.
    """
    names = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {k: os.environ.get(k) for k in names}
    if apply:
        for k in names:
            os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def collect(study: NonlinearStudy, records: dict) -> NonlinearResult:
    """The result table from finished records (every sample of every case must be there)."""
    missing = [(c, i) for c in study.cases for i in range(study.samples) if (c, i) not in records]
    if missing:
        raise InputError(f"{len(missing)} samples are not finished, e.g. {missing[0]}")
    ordered = tuple(records[(c, i)] for c in study.cases for i in range(study.samples))
    var = np.array([[r["variance"][k] for k in RESPONSES] for r in ordered], dtype=float)
    var = var.reshape(len(study.cases), study.samples, len(RESPONSES))
    mean, _, cov = sample_statistics(var, axis=1)
    return NonlinearResult(study=study, cases=study.cases, responses=RESPONSES, variance=var,
                           mean_variance=mean, cov=cov,
                           cov_stderr=np.stack([cov_standard_error(v) for v in var]),
                           cov_lo=cov_interval(var, axis=1)[0], cov_hi=cov_interval(var, axis=1)[1], records=ordered)


# ------------------------------------------------------------------------------------- the Exudyn run
#: defaults of a sample's run (SPEC section 10: 100 km/h on the default pavement; section 11: lead-in)
DEFAULT_RUN = {"mass_case": "taxi", "speed_mps": REFERENCE_SPEED_MPS,
               "pavement": DEFAULT_PRESET, "duration_s": 70.0, "mode": NONLINEAR, "engine": "fast"}


def aircraft_label(ac) -> str:
    """The aircraft as a study's identity names it: a built-in file by its name, any other by its path."""
    from pathlib import Path

    from psd_reference.aircraft import DATA_DIR

    p = Path(ac.source)
    return p.stem if p.parent.resolve() == DATA_DIR.resolve() and p.suffix == ".toml" else ac.source


def apply_factors(ac, factors: dict):
    """The aircraft with every parameter of each group multiplied by the group's factor."""
    changes = {}
    for g, f in factors.items():
        for name in STRUCTURAL_GROUPS[g]:
            changes[name] = float(getattr(ac, name)) * float(f)
    return ac.replace(**changes) if changes else ac


def scaled_gear_laws(ac, factors: dict):
    """Nonlinear strut laws (n, r, l) of the aircraft file, scaled like the equivalent values.

    In nonlinear mode the struts follow the file's laws (SPEC section 5), not Table 2's K and C: a draw of
    Kn (Kmain) multiplies the nose (main) law's stiffness terms, a draw of Cn (Cmain) its damping terms
    (each law's :meth:`~psd_reference.laws.StrutLaw.scaled`), so the equivalent linear values of section 7
    move by the same factor at a fixed operating point. The tyre laws follow the [tyre] values of the
    sample's aircraft (:func:`apply_factors`).
    """
    from ..gear import gear_laws
    out = []
    for gear, law in zip("nrl", gear_laws(ac)):
        fk = factors.get("Kn" if gear == "n" else "Kmain", 1.0)
        fc = factors.get("Cn" if gear == "n" else "Cmain", 1.0)
        out.append(law.scaled(fk, fc))
    return tuple(out)


def _sample_inputs(task: dict, cache: dict | None = None):
    """(run settings, aircraft, gear laws, scenario, excitation) of one sample: a function of the task only.

    ``cache``: the aircraft file as read, scenarios and excitations shared by the samples of one batch (the
    structural groups leave the wheel geometry, and so the wheel inputs, unchanged), so that
    :func:`mbs.simulate.run_batch` sets up one road per profile.
    """
    from profiles.psd_models import get_preset

    from .. import excitation, scenarios

    run = {**DEFAULT_RUN, **task["run"]}
    cache = {} if cache is None else cache
    base = task["aircraft"].at_mass_case(run["mass_case"])  # the study's aircraft, carried by the task
    ac = apply_factors(base, task["factors"])
    laws = scaled_gear_laws(base, task["factors"]) if run["mode"] == NONLINEAR else None
    sc_key = ("scenario", float(run["speed_mps"]), float(run["duration_s"]), run["mass_case"],
              aircraft_label(task["aircraft"]))
    scenario = cache.get(sc_key)
    if scenario is None:
        scenario = cache[sc_key] = scenarios.taxi(float(run["speed_mps"]), duration=float(run["duration_s"]),
                                                  mass_case=run["mass_case"], ac=base)
    exc_key = ("profile", task["profile_seed"])
    exc = cache.get(exc_key)
    if exc is None:
        exc = cache[exc_key] = excitation.synthesised(ac, get_preset(run["pavement"]), scenario.distance,
                                                      seed=task["profile_seed"])
    return run, ac, laws, scenario, exc


#: what each statistic of a sample record is (mc.json ``statistics``; SPEC section 11)
SAMPLE_STATISTICS = {
    "variance": "rms squared: the Welch PSD (Hann, 50 % overlap) of the record after the lead-in integrated "
                "(trapezoid) over 0.1-30 Hz, comparable with the PEM's band variance",
    "rms": "sqrt of variance",
    "rms_bandpassed": "rms of the record band-passed to 0.1-30 Hz (zero-phase, mbs.statistics.band_limit) over "
                      "the statistics window: a second statistic, a few per cent from rms on a short record (the Welch "
                      "estimate's leakage and window)",
    "rms_full": "standard deviation of the raw record over the statistics window",
    "peak": "max |x| of the band-passed record over the statistics window",
}


def _sample_output(result) -> dict:
    """What a sample records: band variance (SPEC section 11 rms squared), rms, the band-passed record's rms,
    full rms, peaks, events (:data:`SAMPLE_STATISTICS`)."""
    from .. import statistics

    st = statistics.response_statistics(result, names=RESPONSE_SERIES, thresholds=(), ride=False, events=False)
    rms = statistics.summary_block(st, "rms")
    passed = statistics.summary_block(st, "rms_bandpassed")
    return {"variance": {k: v * v for k, v in rms.items()}, "rms": rms, "rms_bandpassed": passed,
            "rms_full": statistics.summary_block(st, "rms_full"), "peak": statistics.summary_block(st, "peak"),
            "liftoff_events": result.liftoff_total, "solve_s": float(result.timing["solve_s"])}


def run_sample(task: dict) -> dict:
    """One nonlinear sample: a constant-speed taxi run of ``task["run"]["engine"]`` and its statistics.

    ``task["run"]`` holds aircraft, mass_case, speed_mps, pavement, duration_s, mode, engine (DEFAULT_RUN
    for missing keys). The profile is synthesised with ``task["profile_seed"]`` (SPEC section 11 defaults).
    Returns the variance (band rms squared, SPEC section 11) of CGA, PSA, NGDLC, MGDLC, the rms, full rms
    and peaks, lift-off events and the solve time.

    Raises
    ------
    SampleFailure
        If the solver fails (:class:`mbs.simulate.SimulationError`), naming the sample.
    """
    from .. import simulate

    run, ac, laws, scenario, exc = _sample_inputs(task)
    try:
        result = simulate.run(ac, scenario, exc, mode=run["mode"], laws=laws, engine=run["engine"])
    except simulate.SimulationError as err:
        raise SampleFailure(task["case"], task["index"], str(err)) from None
    return _sample_output(result)


_THREAD = threading.local()


def _batch_scratch() -> dict:
    """This thread's memory for the batch states (:func:`mbs.simulate.run_batch` ``scratch``): a worker reuses
    it from chunk to chunk instead of faulting in ~6 MB of new pages per 60 s sample (:func:`_sample_output`
    keeps numbers only). One per thread, so that an executor running chunks in threads stays correct."""
    if not hasattr(_THREAD, "scratch"):
        _THREAD.scratch = {}
    return _THREAD.scratch


def run_sample_batch(tasks: list) -> list:
    """Many samples in compiled batch calls of the fast engine (:func:`mbs.simulate.run_batch`).

    Each sample's inputs are built as :func:`run_sample` builds them (its own aircraft, laws and profile);
    samples that share a profile share one array of road pieces. The outputs equal :func:`run_sample`'s
    with the fast engine (the batch kernel is the single-run kernel in a loop over runs; tested).
    """
    from .. import simulate

    cache = {}
    built = [_sample_inputs(t, cache) for t in tasks]
    specs = [simulate.RunSpec(ac, sc, exc, mode=run["mode"], laws=laws) for run, ac, laws, sc, exc in built]
    try:
        return simulate.run_batch(specs, engine="fast", reduce=_sample_output, max_runs=len(specs),
                                  scratch=_batch_scratch())
    except simulate.BatchRunError as err:
        k = err.runs[0]
        raise SampleFailure(tasks[k]["case"], tasks[k]["index"], str(err)) from None


# ------------------------------------------------------------------------------ the PEM on the same draws
@dataclass(frozen=True)
class SameDrawsResult:
    """The PEM study on a nonlinear study's own draws (:func:`pem_beside`), shaped like its result.

    cases (those with parameter draws), responses, variance (ncases, N, 4), cov, cov_lo, cov_hi (ncases, 4),
    linearisation ("fixed" or "per-sample"), elapsed_s [s], study (the nonlinear study: its samples).
    """

    cases: tuple
    responses: tuple
    variance: np.ndarray
    cov: np.ndarray
    cov_lo: np.ndarray
    cov_hi: np.ndarray
    linearisation: str
    elapsed_s: float
    study: NonlinearStudy = field(repr=False)

    def cov_table(self) -> dict:
        return {c: {r: float(self.cov[i, j]) for j, r in enumerate(self.responses)}
                for i, c in enumerate(self.cases)}


def pem_beside(result: NonlinearResult, ac=None, linearisations=None) -> dict:
    """The PEM study on the nonlinear study's own draws, with each linearisation, beside its table.

    For every case with parameter draws (not ``profile``), each sample's factors are evaluated by
    :func:`psd_reference.montecarlo.factor_variances` (``fixed``: Table 2's K, C scaled, the paper's method;
    ``per-sample``: the scaled nonlinear laws re-linearised per sample, SPEC section 7), so that the CoVs
    differ only by the model, not by the draws. Returns ``{linearisation: SameDrawsResult}``.
    """
    from psd_reference.montecarlo import LINEARISATIONS, check_linearisation, factor_variances

    run = {**DEFAULT_RUN, **result.study.run}
    ac = ac or result.study.aircraft.at_mass_case(run["mass_case"])
    cases = tuple(c for c in result.cases if c != PROFILE)
    out = {}
    for lin in linearisations or LINEARISATIONS:
        t0 = time.perf_counter()
        laws = check_linearisation(lin, ac)
        var = []
        for c in cases:
            recs = [r for r in result.records if r["case"] == c]
            factors = {g: np.array([r["factors"][g] for r in recs]) for g in recs[0]["factors"]}
            var.append(factor_variances(ac, factors, lin, speed=float(run["speed_mps"]), pavement=run["pavement"],
                                        laws=laws or None))
        var = np.array(var).reshape(len(cases), result.study.samples, len(RESPONSES))
        cov = sample_statistics(var, axis=1)[2]
        lo, hi = cov_interval(var, axis=1)
        out[lin] = SameDrawsResult(cases=cases, responses=RESPONSES, variance=var, cov=cov, cov_lo=lo, cov_hi=hi,
                                   linearisation=lin, elapsed_s=round(time.perf_counter() - t0, 3),
                                   study=result.study)
    return out
