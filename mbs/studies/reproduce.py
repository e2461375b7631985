"""Reproduction of Hou et al. (2023): the paper's figures recomputed, and each stated finding checked.

Every figure of the paper's results (Figs. 5-9) is recomputed by the paper's own method (the linear(ised)
6-DOF aircraft: PEM, frozen-speed evolutionary PSD, PEM Monte Carlo), and beside it the same quantity from
the nonlinear model (the fast engine of SPEC section 12: nonlinear gear laws of section 5, time-domain runs
on synthesised profiles). Each statement of the paper's sections 5.1-5.3 and conclusions (2)-(4) is then
checked against a quantitative criterion that was written down before any number was computed
(:data:`STATEMENTS`); the verdict is taken on the paper's method, the nonlinear model's figure is reported
beside it. Nothing here is tuned: every setting is the SPEC default (B737-800 Table 2, typical Chinese
asphalt and cement presets, isotropic coherence, 0.1-30 Hz, 0.01 Hz, 100 km/h, N = 1000, CoV 0.05).

Where a statement is not reproduced, the SPEC assumption that could move it is changed in a *what-if*
(fully coherent tracks, the nose tyre damping, the pilot-station position, the DLC normalisation) and the
same criterion is evaluated again; the what-if explains, it never changes the verdict.

The paper's measured profiles (Atlantic City, Taizhou) are not available: the Fig. 5 analogue fits the
shipped measured road profile (profiles/data/measured_road_profile_1.txt), which is not a runway.

References
----------
SPEC.md sections 3-12; Hou, Liu, Ling, Tian, Li & Zhang (2023), "Vibration Response Law of Aircraft Taxiing
under Random Roughness Excitation", Appl. Sci. 13(13) 7386, doi 10.3390/app13137386.
"""
from __future__ import annotations

import functools
import math
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from profiles.errors import InputError
from profiles.profile_io import MEASURED_PROFILE
from profiles.psd_models import PAPER_PRESETS, CementPSD, get_preset
from profiles.synthesis import DEFAULT_BAND
from psd_reference.aircraft import DEFAULT_AIRCRAFT, KMH, load_aircraft
from psd_reference.laws import NONLINEAR
from psd_reference.linear_model import MAIN_RESPONSES, response_key
from psd_reference.montecarlo import (
    GROUPS,
    MIN_INTERVAL_SAMPLES,
    STRUCTURAL_GROUPS,
    interval_warning,
    monte_carlo_study,
)
from psd_reference.nonstationary import ROLLS, evolutionary_psd, roll, scenario_aircraft
from psd_reference.pem import REFERENCE_SPEED_MPS, pem_response

PAPER = "Hou et al. (2023), Appl. Sci. 13, 7386"
#: the measured profile of the Fig. 5 analogue (a road, not the paper's runways; see profiles/data/README.md)
SHIPPED_PROFILE = MEASURED_PROFILE
PAVEMENTS = PAPER_PRESETS
FIT_MODELS = ("asphalt", "cement")
RESPONSES = MAIN_RESPONSES
SINGLE_GROUPS = tuple(STRUCTURAL_GROUPS)
ENGINE = "fast"


@functools.lru_cache(maxsize=None)
def paper_roll(name: str):
    """The paper's takeoff or landing roll (SPEC section 9), from the B737-800 file's [rolls] and [aero]."""
    return roll(name, load_aircraft(DEFAULT_AIRCRAFT))


def roll_aircraft(name: str):
    """The paper's aircraft at the mass case of its ``name`` roll."""
    return scenario_aircraft(paper_roll(name), load_aircraft(DEFAULT_AIRCRAFT))

# --------------------------------------------------------------------------- the criteria's numbers
#: S1: a peak is a local maximum of log10 PSD with at least this prominence [decades] (a rise and fall of
#: 26 %: a maximum, not the grid's ripple; the exact PEM has none, and the verdict is the same for any
#: prominence from 0.01 to 0.16 decade). Issue 25: the former 0.3 decade (a factor 2) demanded "prominent",
#: a word the statement does not have, and dropped maxima found on one pavement only
PEAK_PROMINENCE_DECADES = 0.1
#: S1: two maxima are "the same frequency" when each lies inside the other's half-power band (where the PSD
#: is above half the peak's value: the resonance's bandwidth). Issue 25: the former 5 % cut read heavily
#: damped peaks (damping ratios 0.34-0.69) finer than any figure of them can be read
PEAK_BAND_REL_HEIGHT = 0.5
#: S1: maxima within this many grid steps of the cement input's step at n0 v are not resonance peaks
STEP_EXCLUSION_STEPS = 2
#: S2: the paper's frequency, the tolerance of "near", the size of a "sharp" drop, asphalt's smoothness
PAPER_STEP_HZ = 2.6
STEP_REL_TOL = 0.10
STEP_MIN_FACTOR = 2.0
SMOOTH_MAX_FACTOR = 1.10
#: S2, nonlinear: bands [Hz] below and above the step where the cement/asphalt Welch ratio is averaged
STEP_BANDS_HZ = ((2.2, 2.6), (2.9, 3.3))
#: S3: runway range of the paper's dip, the range searched, the relative half-width of the resonance band
DIP_RANGE_M = (1000.0, 1500.0)
DIP_SEARCH_M = (200.0, 2500.0)
RESONANCE_HALF_WIDTH = 0.10
DIP_MIN_FACTOR = 2.0
#: S5b, S6: the paper's numbers
PAPER_NGDLC_MS_COV = 0.113
PAPER_IP_PSA_COV = 0.05
#: S5b: tolerance in combined standard errors (both taken as studies of the same size)
COV_TOL_SIGMAS = 3.0
#: S9: "much smaller" = at most this fraction
MUCH_SMALLER = 0.5
#: S10: the fuselage response (the airframe's vertical acceleration at its CG); PSA is a point response at
#: an ASSUMED position (SPEC section 4), reported beside the verdict, not part of it
FUSELAGE_RESPONSES = ("CGA",)

#: the three verdicts (plus "not testable"): every part of a criterion holds / some do / none does
REPRODUCED, PARTLY, NOT_REPRODUCED, NOT_TESTABLE = "reproduced", "partly", "not reproduced", "not testable"
VERDICTS = (REPRODUCED, PARTLY, NOT_REPRODUCED, NOT_TESTABLE)


def verdict_of(parts) -> str:
    """The verdict of a criterion from its parts ``{response or condition: holds}``: reproduced when every
    part holds, partly when some do, not reproduced when none does, not testable without parts."""
    if not parts:
        return NOT_TESTABLE
    ok = [bool(v) for v in parts.values()]
    return REPRODUCED if all(ok) else PARTLY if any(ok) else NOT_REPRODUCED


def verdict_text(parts) -> str:
    """The verdict with, for "partly", the parts that hold and those that do not."""
    v = verdict_of(parts)
    if v != PARTLY:
        return v
    yes = [k for k, x in parts.items() if x]
    no = [k for k, x in parts.items() if not x]
    return f"partly (holds for {', '.join(yes)}; not for {', '.join(no)})"


@dataclass(frozen=True)
class Statement:
    """One statement of the paper and the criterion fixed for it before any number was computed.

    ``criterion`` tests every word of ``text`` (direction, sign, "all", "mainly") and only those; its parts
    (one per response or condition) give the verdict (:func:`verdict_of`). ``could_explain`` names what in
    taxisim's model (a stated assumption, a published value) could make the paper and taxisim differ.
    """

    key: str
    section: str
    text: str
    criterion: str
    paper: str
    could_explain: str = ""


STATEMENTS = (
    Statement("S1", "5.1, concl. (2)", "The response PSDs peak at the same frequencies for both pavements",
              "Per response (PEM, 100 km/h, taxi mass): the peaks (local maxima of log10 PSD with prominence "
              ">= 0.1 decade; maxima within 2 grid steps of the cement input's step at n0 v excluded) of "
              "asphalt-china and cement-china pair one-to-one, and each pair lies inside each other's "
              "half-power band (where the PSD exceeds half the peak)", "same frequencies (Fig. 6)",
              "the cement-china input below n0 (C1, alpha, w1 of SPEC section 6: lower and flatter than "
              "asphalt's), which moves the maxima of the heavily damped modes; the isotropic coherence"),
    Statement("S2", "5.1, concl. (2)", "The cement response drops sharply near 2.6 Hz at 100 km/h",
              "Per response: going up in frequency, the cement PSD falls by >= x2 (ratio <= 0.5) between "
              "adjacent grid frequencies (0.01 Hz) somewhere within 10 % of 2.6 Hz (2.34-2.86 Hz); asphalt "
              "changes by < 10 % per grid step there", "2.6 Hz",
              "the cement PSD model of SPEC section 6, discontinuous at n0 = 0.1 cycles/m by design, with the "
              "published typical C1, alpha, w1, C2, w2: the criterion tests the input model's step (its "
              "direction and size), which every response copies, not the aircraft"),
    Statement("S3", "5.2, concl. (3)",
              "The takeoff CGA PSD is locally reduced near the airframe resonance between 1000 and 1500 m",
              "f_r = frequency of the maximum of the takeoff CGA PSD averaged over s; S_r(s) = mean PSD over "
              "[0.9 f_r, 1.1 f_r]: S_r has a local minimum at s* in 1000-1500 m at least x2 below the "
              "maximum of S_r over [200 m, s*] and below the maximum over [s*, 2500 m]", "1000-1500 m",
              "Table 2's soft nose strut (Kn), which gives CGA little nose-wheel input; the takeoff roll of "
              "SPEC section 9 (a = 1.04 m/s^2); the frozen-speed method"),
    Statement("S4", "5.2, concl. (3)", "The landing response exceeds the takeoff response",
              "Per response: max over s of sigma(s) of the landing > that of the takeoff (frozen-speed PEM, "
              "default position grids)", "landing > takeoff",
              "the rolls of SPEC section 9 (takeoff to 260 km/h, landing from 220 km/h, their masses and "
              "lift); the ASSUMED pilot station for PSA"),
    Statement("S5a", "5.3, concl. (4)", "The sprung mass has the largest effect",
              "PEM Monte Carlo (N = 1000, seed 0, CoV 0.05), per response: Ms has the largest CoV of the "
              "variance of the 11 single-parameter groups", "-",
              "the ASSUMED pilot station 16.6 m ahead of the CG (SPEC section 4), which makes PSA "
              "pitch-dominated; the published nose tyre damping"),
    Statement("S5b", "5.3, concl. (4)", "The sprung mass gives an NGDLC CoV of 0.113",
              "abs(CoV(Ms, NGDLC) - 0.113) <= 3 sqrt(2) x its standard error (the paper's study taken as one of "
              "the same size)", "0.113",
              "the DLC normalisation by each sample's own static load (SPEC section 3); the published nose "
              "tyre damping cn = 131 500 N s/m (SPEC section 4)"),
    Statement("S6", "5.3, concl. (4)", "The rotational inertia mainly affects PSA (CoV > 0.05)",
              "Ip group: PSA has the largest CoV of the four responses, and it exceeds 0.05", "> 0.05",
              "the ASSUMED pilot station (SPEC section 4)"),
    Statement("S7", "5.3, concl. (4)", "Strut damping matters more than strut stiffness",
              "Per response: max(CoV Cn, CoV Cmain) > max(CoV Kn, CoV Kmain)", "-",
              "Table 2's equivalent K, C scaled directly (the paper's method); the nonlinear struts' "
              "equivalent damping follows a damper draw by 0.67 only (SPEC section 7)"),
    Statement("S8", "5.3, concl. (4)",
              "Nose strut damping affects PSA and NGDLC, main strut damping CGA and MGDLC",
              "Per group: the two largest CoVs of the Cn group are PSA and NGDLC; those of the Cmain group CGA "
              "and MGDLC", "-",
              "the ASSUMED pilot station (PSA); Table 2's strut damping"),
    Statement("S9", "5.3, concl. (4)", "Tyre damping has a much smaller effect than tyre stiffness",
              "Per response: max(CoV cn, CoV cmain) <= 0.5 max(CoV kn, CoV kmain)", "-",
              "the published nose tyre damping cn = 131 500 N s/m (SPEC section 4: the nose strut's value, 32 "
              "times the main tyre's), kept as published"),
    Statement("S10", "5.3, concl. (4)", "The main tyre stiffness affects the fuselage more than the nose tyre's",
              "CoV(kmain) > CoV(kn) for CGA, the fuselage's (CG) vertical acceleration; PSA, a point at an "
              "assumed position, is reported beside, not judged", "-",
              "the ASSUMED pilot station (SPEC section 4), which decides PSA's share of the nose tyre"),
)
STATEMENT_KEYS = tuple(s.key for s in STATEMENTS)


# --------------------------------------------------------------------------- plan
@dataclass(frozen=True)
class Plan:
    """What a reproduction runs: seeds, record lengths and sample counts of the nonlinear parts.

    The linear parts (PEM, frozen maps, PEM Monte Carlo with N = ``mc_samples``) are the same in every plan.
    """

    name: str
    taxi_seeds: tuple
    taxi_duration_s: float
    ensemble_seeds: tuple
    mc_samples: int
    nl_samples: int
    nl_duration_s: float
    seed: int = 0


FULL_PLAN = Plan("full", taxi_seeds=(1, 2, 3, 4), taxi_duration_s=130.0, ensemble_seeds=tuple(range(1, 13)),
                 mc_samples=1000, nl_samples=50, nl_duration_s=70.0)
QUICK_PLAN = Plan("quick", taxi_seeds=(1,), taxi_duration_s=70.0, ensemble_seeds=(1,), mc_samples=1000,
                  nl_samples=2, nl_duration_s=25.0)

STEPS = ("Fig. 5: measured profile and fits", "Fig. 6: PEM", "Fig. 6: nonlinear taxi runs",
         "Figs. 7-8: frozen-speed maps", "Figs. 7-8: takeoff ensemble", "Figs. 7-8: landing ensemble",
         "Fig. 9: PEM Monte Carlo", "Fig. 9: nonlinear Monte Carlo", "Fig. 9: PEM on the nonlinear draws",
         "what-ifs", "findings")


# --------------------------------------------------------------------------- result objects
@dataclass(frozen=True)
class ProfileFits:
    """Fig. 5 analogue: the Welch PSD of a measured profile with asphalt and cement model fits.

    psd : profiles.estimation.SpatialPSD; fits : dict model -> profiles.fitting.FitResult (R^2 in log10
    space over third-octave band means); band_cpm : fit band [cycles/m]; source : file name.
    """

    source: str
    psd: object = field(repr=False)
    fits: dict = field(repr=False)
    band_cpm: tuple
    length_m: float
    dx_m: float

    def columns(self) -> dict:
        """The Welch estimate and both fitted models at its bins [cycles/m, m^3]."""
        n = self.psd.n
        cols = {"n_cpm": n, "gd_m3": self.psd.gd[0], "lower_m3": self.psd.lower[0], "upper_m3": self.psd.upper[0]}
        for m, fit in self.fits.items():
            cols[f"{m}_fit_m3"] = fit.psd_model.gd(n)
        return cols

    def band_columns(self) -> dict:
        """Third-octave band means the fits were made on, and the fitted models averaged the same way."""
        first = next(iter(self.fits.values()))
        cols = {"n_center_cpm": first.n_center, "gd_m3": 10 ** first.log10_data}
        for m, fit in self.fits.items():
            cols[f"{m}_fit_m3"] = 10 ** fit.log10_model
        return cols


@dataclass(frozen=True)
class TaxiSpectra:
    """Fig. 6: response PSDs at 100 km/h on typical asphalt and cement, PEM and nonlinear runs.

    pem : dict pavement -> PEMResult (0.1-30 Hz, 0.01 Hz, isotropic, taxi mass, roughness unrestricted);
    welch_freq [Hz] and welch_psd : dict pavement -> dict response -> (nseeds, nfreq) one-sided Welch PSD of
    the nonlinear fast-engine runs after the lead-in [(m/s^2)^2/Hz, 1/Hz]; welch_dof : dof of one run's
    estimate; welch_rms : dict pavement -> dict response -> (nseeds,) band-limited rms; step_hz : the
    cement input's step n0 v [Hz].
    """

    speed_mps: float
    pem: dict = field(repr=False)
    welch_freq: np.ndarray = field(repr=False)
    welch_psd: dict = field(repr=False)
    welch_dof: float
    welch_rms: dict = field(repr=False)
    seeds: tuple
    duration_s: float
    step_hz: float

    def welch_mean(self, pavement: str, name: str) -> np.ndarray:
        """Mean Welch PSD over the seeds."""
        return self.welch_psd[pavement][name].mean(axis=0)

    def pem_columns(self) -> dict:
        cols = {"freq_hz": self.pem[PAVEMENTS[0]].freq}
        for p in PAVEMENTS:
            cols.update({f"{k}_{p}": self.pem[p].psd[response_key(k)] for k in RESPONSES})
        return cols

    def welch_columns(self) -> dict:
        """The seed-mean Welch PSDs over the PEM band 0.1-30 Hz (what Fig. 6 draws)."""
        sel = (self.welch_freq >= 0.1) & (self.welch_freq <= 30.0)
        cols = {"freq_hz": self.welch_freq[sel]}
        for p in PAVEMENTS:
            cols.update({f"{k}_{p}": self.welch_mean(p, k)[sel] for k in RESPONSES})
        return cols


@dataclass(frozen=True)
class RollResponses:
    """Figs. 7-8: frozen-speed evolutionary PSDs of takeoff and landing, and nonlinear ensembles.

    evo : dict scenario -> EvolutionaryPSD (asphalt-china, isotropic, default grids); ensembles : dict
    scenario -> mbs.studies.ensemble.EnsembleResult (fast engine, nonlinear gear, band-limited windowed
    variances against the frozen prediction).
    """

    evo: dict = field(repr=False)
    ensembles: dict = field(repr=False)

    def map_subset(self, scenario: str, ds_m: float = 20.0, nfreq: int = 240):
        """The map on a coarser grid (every ``ds_m`` m, ``nfreq`` log-spaced frequencies): what is drawn
        and written (the full grid, 250 x 2991 values per response, is far finer than a figure's pixels)."""
        e = self.evo[scenario]
        every = max(1, round(ds_m / float(e.s_m[1] - e.s_m[0])))
        si = np.unique(np.append(np.arange(0, e.s_m.size, every), e.s_m.size - 1))
        fi = np.unique(np.searchsorted(e.freq, np.geomspace(e.freq[0], e.freq[-1], nfreq)).clip(0, e.freq.size - 1))
        return replace(e, s_m=e.s_m[si], speed_mps=e.speed_mps[si], time_s=e.time_s[si], freq=e.freq[fi],
                       psd={k: v[np.ix_(si, fi)] for k, v in e.psd.items()},
                       variance={k: v[si] for k, v in e.variance.items()},
                       sigma={k: v[si] for k, v in e.sigma.items()},
                       stat_bandwidth_hz={k: v[si] for k, v in e.stat_bandwidth_hz.items()},
                       epsilon=e.epsilon[si], lift_N=e.lift_N[si], static_loads_N=e.static_loads_N[si])

    def map_columns(self, scenario: str) -> dict:
        sub = self.map_subset(scenario)
        ss, ff = np.meshgrid(sub.s_m, sub.freq, indexing="ij")
        return {"s_m": ss.ravel(), "freq_hz": ff.ravel(), **{k: sub.psd[k].ravel() for k in RESPONSES}}

    def sigma_columns(self, scenario: str) -> dict:
        e = self.evo[scenario]
        return {"s_m": e.s_m, "speed_mps": e.speed_mps, **{k: e.sigma[k] for k in RESPONSES}}

    def window_columns(self, scenario: str) -> dict:
        ens = self.ensembles[scenario]
        cols = {"s0_m": ens.edges_m[:, 0], "s1_m": ens.edges_m[:, 1], "analysed": ens.analysed.astype(float)}
        for k in RESPONSES:
            cols.update({f"{k}_frozen": np.sqrt(ens.prediction.variance[k]), f"{k}_nonlinear": np.sqrt(ens.mean[k]),
                         f"{k}_nonlinear_lo": np.sqrt(ens.ci_lo[k]), f"{k}_nonlinear_hi": np.sqrt(ens.ci_hi[k])})
        return cols


@dataclass(frozen=True)
class ParameterScatter:
    """Fig. 9: coefficient of variation of the variance per parameter group, PEM and nonlinear.

    pem : psd_reference.montecarlo.MonteCarloResult (cases GROUPS; the fixed linearisation, the paper's
    method: Table 2's K, C scaled); nonlinear : mbs.studies.montecarlo.NonlinearResult (fast engine, one
    fixed profile, the same cases); same_draws : ``{linearisation: SameDrawsResult}``, the PEM on the
    nonlinear study's own draws with the fixed and the per-sample linearisation
    (:func:`mbs.studies.montecarlo.pem_beside`; empty when not computed).
    """

    pem: object = field(repr=False)
    nonlinear: object = field(repr=False)
    same_draws: dict = field(default_factory=dict, repr=False)

    def models(self) -> tuple:
        """``(tag, result)`` of every study, in column order."""
        extra = tuple((f"pem_{lin.replace('-', '_')}_same_draws", r) for lin, r in self.same_draws.items())
        return (("pem", self.pem), *extra, ("nonlinear", self.nonlinear))

    def columns(self) -> dict:
        """Per response and model: the CoV and the bounds of its 95 % interval (inf: unbounded); the PEM on the
        nonlinear draws has a row per group except 'profile' (nan in the other rows)."""
        cols = {}
        for tag, res in self.models():
            if tuple(res.cases) != tuple(self.pem.cases):
                idx = [list(res.cases).index(c) if c in res.cases else None for c in self.pem.cases]

                def pick(a, idx=idx):
                    return np.array([a[i] if i is not None else np.full(a.shape[1:], np.nan) for i in idx])
                res = SimpleNamespace(responses=res.responses, cov=pick(res.cov), cov_lo=pick(res.cov_lo),
                                      cov_hi=pick(res.cov_hi))
            for j, r in enumerate(res.responses):
                cols[f"{r}_{tag}"] = res.cov[:, j]
                cols[f"{r}_{tag}_lo95"] = res.cov_lo[:, j]
                cols[f"{r}_{tag}_hi95"] = res.cov_hi[:, j]
        return cols

    @property
    def nonlinear_informative(self) -> bool:
        """Whether the nonlinear study has the MIN_INTERVAL_SAMPLES a group that a CoV needs to mean something
        (:data:`psd_reference.montecarlo.MIN_INTERVAL_SAMPLES`); QUICK_PLAN's 2 do not."""
        return self.nonlinear.study.samples >= MIN_INTERVAL_SAMPLES

    def no_information(self) -> str:
        """The nonlinear column of a Monte Carlo finding whose study is too small to carry information."""
        return (f"N = {self.nonlinear.study.samples}: no information (fewer than the {MIN_INTERVAL_SAMPLES} "
                f"samples a group a CoV needs; the full run has {FULL_PLAN.nl_samples})")


@dataclass(frozen=True)
class WhatIfs:
    """The SPEC assumptions changed one at a time to see whether they move a statement (never the verdict).

    pem_full : dict pavement -> PEMResult with fully coherent tracks; takeoff_full : EvolutionaryPSD of the
    takeoff with fully coherent tracks; psa_pilot_at_nose : dict scenario -> EvolutionaryPSD of PSA with
    the pilot station above the nose gear (xp = d); mc_cn_main : PEM Monte Carlo (single groups) with the
    nose tyre damping equal to the main tyre's (cn = cr); mc_pilot_at_nose : the same with xp = d.
    """

    pem_full: dict = field(repr=False)
    takeoff_full: object = field(repr=False)
    psa_pilot_at_nose: dict = field(repr=False)
    mc_cn_main: object = field(repr=False)
    mc_pilot_at_nose: object = field(repr=False)
    xp_alt_m: float = 0.0
    cn_alt: float = 0.0


@dataclass(frozen=True)
class Finding:
    """One statement checked: its criterion, what taxisim measures, the verdict and why it differs.

    parts : ``{response or condition: holds}`` of the paper's method (empty: not testable); the verdict is
    :func:`verdict_of` them. nonlinear : the same quantity from the nonlinear model (text, "-" where none
    exists), ``nonlinear_parts`` its parts (None: no information). what_if : the checked alternative
    assumption (only for statements not fully reproduced); reason : why taxisim differs, for every part
    that does not hold; values : the numbers behind ``measured`` (for summary.json).
    """

    statement: Statement
    measured: str
    parts: dict
    nonlinear: str = "-"
    nonlinear_parts: dict | None = None
    what_if: str = ""
    reason: str = ""
    values: dict = field(default_factory=dict)

    @property
    def verdict(self) -> str:
        return verdict_of(self.parts)

    @property
    def verdict_text(self) -> str:
        """The verdict, naming for "partly" the parts that hold and those that do not."""
        return verdict_text(self.parts)

    @property
    def holds(self) -> bool | None:
        """True when reproduced, None when not testable, else False."""
        return None if not self.parts else self.verdict == REPRODUCED

    @property
    def nonlinear_verdict(self) -> str:
        return "no information" if self.nonlinear_parts is None else verdict_text(self.nonlinear_parts)

    @property
    def nonlinear_holds(self) -> bool | None:
        return None if not self.nonlinear_parts else verdict_of(self.nonlinear_parts) == REPRODUCED

    def as_dict(self) -> dict:
        s = self.statement
        return {"key": s.key, "section": s.section, "statement": s.text, "criterion": s.criterion,
                "paper": s.paper, "measured": self.measured, "verdict": self.verdict,
                "verdict_text": self.verdict_text, "parts": dict(self.parts),
                "nonlinear": self.nonlinear, "nonlinear_verdict": self.nonlinear_verdict,
                "nonlinear_parts": None if self.nonlinear_parts is None else dict(self.nonlinear_parts),
                "nonlinear_holds": self.nonlinear_holds, "what_if": self.what_if, "reason": self.reason,
                "could_explain": s.could_explain, "values": self.values}


@dataclass(frozen=True)
class Reproduction:
    """Everything a reproduction computed: the figures' data, the what-ifs, the findings and the timing."""

    plan: Plan
    fig5: ProfileFits
    fig6: TaxiSpectra
    rolls: RollResponses
    scatter: ParameterScatter
    what_ifs: WhatIfs
    findings: tuple
    timing_s: dict

    def finding(self, key: str) -> Finding:
        return next(f for f in self.findings if f.statement.key == key)

    def findings_markdown(self) -> str:
        """The findings table (Markdown): one row per statement."""
        rows = [("| # | section | statement | criterion (fixed before computing) | paper | taxisim (PEM) | "
                "nonlinear model | verdict | why it differs | what in taxisim could explain a miss |"),
                "|---|---|---|---|---|---|---|---|---|---|"]
        for f in self.findings:
            s = f.statement
            why = f.reason + (f" What-if: {f.what_if}" if f.what_if else "")
            nl = f.nonlinear if f.nonlinear_parts is None else f"{f.nonlinear} [{f.nonlinear_verdict}]"
            cells = [s.key, s.section, s.text, s.criterion, s.paper, f.measured, nl, f"**{f.verdict_text}**",
                     why or "-", s.could_explain or "-"]
            rows.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
        return "\n".join(rows) + "\n"

    def summary(self) -> dict:
        """The machine-readable summary (summary.json)."""
        fits = {m: {"params": dict(f.params), "r2": f.r2, "fixed": list(f.fixed)} for m, f in self.fig5.fits.items()}
        return {
            "paper": PAPER, "plan": vars(self.plan), "engine": ENGINE, "aircraft": DEFAULT_AIRCRAFT,
            "statistics": {
                "pem_rms": "sqrt of the PEM response PSD integrated (trapezoid) over 0.1-30 Hz (SPEC section 8)",
                "nonlinear_rms": "sqrt of the mean over seeds of the Welch band variance: the Welch PSD (Hann, 50 % "
                                 "overlap) of the record after the lead-in integrated over 0.1-30 Hz (SPEC 11)",
                "cov": "std (ddof = 1) / mean over a group's samples of the band variance (PEM: the PSD "
                       "integral; nonlinear: the Welch band variance)",
                "sigma": "frozen-speed PEM: sqrt of the evolutionary PSD integrated over 0.1-30 Hz (SPEC 9)"},
            "timing_s": self.timing_s,
            "verdicts": {f.statement.key: f.verdict for f in self.findings},
            "findings": [f.as_dict() for f in self.findings],
            "fig5": {"source": self.fig5.source, "band_cpm": list(self.fig5.band_cpm), "fits": fits},
            "fig6": {"speed_kmh": self.fig6.speed_mps / KMH,
                     "pem_rms": {p: {k: self.fig6.pem[p].rms[response_key(k)] for k in RESPONSES} for p in PAVEMENTS},
                     "nonlinear_rms": {p: {k: float(np.sqrt(np.mean(self.fig6.welch_rms[p][k] ** 2)))
                                           for k in RESPONSES} for p in PAVEMENTS},
                     "seeds": list(self.fig6.seeds), "duration_s": self.fig6.duration_s},
            "fig7_8": {name: {"max_sigma": {k: float(np.max(e.sigma[k])) for k in RESPONSES},
                              "ensemble": self.rolls.ensembles[name].summary()}
                       for name, e in self.rolls.evo.items()},
            "fig9": {"pem": self.scatter.pem.cov_table(), "nonlinear": self.scatter.nonlinear.cov_table(),
                     "pem_same_draws": {lin: {"cov": r.cov_table(), "elapsed_s": r.elapsed_s}
                                        for lin, r in self.scatter.same_draws.items()},
                     "pem_linearisation": "fixed (Table 2's K, C scaled: the paper's method)",
                     "pem_samples": self.plan.mc_samples, "nonlinear_samples": self.plan.nl_samples,
                     "nonlinear_warning": interval_warning(self.plan.nl_samples)},
        }


# --------------------------------------------------------------------------- quantities of the criteria
def prominent_peaks(freq, psd, exclude_hz=None, exclude_width_hz: float = 0.0,
                    prominence: float = PEAK_PROMINENCE_DECADES) -> np.ndarray:
    """Frequencies [Hz] of the local maxima of log10 ``psd`` with at least ``prominence`` decades.

    Maxima within ``exclude_width_hz`` of ``exclude_hz`` (an input step, not a resonance) are dropped.
    """
    from scipy.signal import find_peaks

    freq = np.asarray(freq, dtype=float)
    y = np.log10(np.maximum(np.asarray(psd, dtype=float), 1e-300))
    idx, _ = find_peaks(y, prominence=prominence)
    f = freq[idx]
    if exclude_hz is not None:
        f = f[np.abs(f - exclude_hz) > exclude_width_hz + 1e-9]
    return f


def half_power_band(freq, psd, f_peak: float, rel_height: float = PEAK_BAND_REL_HEIGHT) -> tuple:
    """(lo, hi) [Hz]: the half-power band of the maximum at ``f_peak``: where ``psd`` stays above
    ``rel_height`` times its value there, on each side no further than the peak's base (the lowest point
    before a higher maximum, as scipy.signal.peak_prominences defines it), so that a weak maximum on a slope
    does not claim the whole spectrum."""
    from scipy.signal import peak_prominences, peak_widths

    freq = np.asarray(freq, dtype=float)
    y = np.log10(np.maximum(np.asarray(psd, dtype=float), 1e-300))
    i = np.array([int(np.argmin(np.abs(freq - f_peak)))])
    prom, lb, rb = peak_prominences(y, i)
    if not prom[0] > 0:
        return float(freq[i[0]]), float(freq[i[0]])
    rel = min(1.0, math.log10(1.0 / rel_height) / float(prom[0]))
    _, _, left, right = peak_widths(y, i, rel_height=rel, prominence_data=(prom, lb, rb))
    grid = np.arange(freq.size)
    return float(np.interp(left[0], grid, freq)), float(np.interp(right[0], grid, freq))


def peaks_same(fa, fc, bands_a, bands_c) -> bool:
    """Whether two sets of peak frequencies pair one-to-one (sorted) with each of a pair inside the other's
    band (``bands_*``: (lo, hi) per peak, in the order of ``fa``, ``fc``)."""
    oa, oc = np.argsort(fa), np.argsort(fc)
    if len(fa) != len(fc) or len(fa) == 0:
        return False
    for i, j in zip(oa, oc):
        (alo, ahi), (clo, chi) = bands_a[i], bands_c[j]
        if not (alo - 1e-9 <= fc[j] <= ahi + 1e-9 and clo - 1e-9 <= fa[i] <= chi + 1e-9):
            return False
    return True


def largest_change(freq, psd, band, lag: int = 1) -> tuple:
    """The largest change of ``psd`` between grid points ``lag`` apart whose lower point lies in ``band``.

    Returns (f_low [Hz], f_high [Hz], factor psd(f_high)/psd(f_low)).
    """
    return _pick_ratio(freq, psd, band, lag, lambda ratio: np.argmax(np.abs(np.log(ratio))))


def _pick_ratio(freq, psd, band, lag: int, choose) -> tuple:
    """``(f_low, f_high, psd(f_high)/psd(f_low))`` of the pair ``lag`` grid points apart, lower point in
    ``band``, that ``choose(ratios)`` picks (its index)."""
    freq = np.asarray(freq, dtype=float)
    psd = np.asarray(psd, dtype=float)
    lo, hi = band
    i = np.nonzero((freq[:-lag] >= lo - 1e-9) & (freq[:-lag] <= hi + 1e-9))[0]
    if i.size == 0:
        raise InputError(f"no grid frequency in {lo:g}-{hi:g} Hz")
    ratio = psd[i + lag] / psd[i]
    j = int(choose(ratio))
    return float(freq[i[j]]), float(freq[i[j] + lag]), float(ratio[j])


def resonance_profile(evo, name: str = "CGA", half_width: float = RESONANCE_HALF_WIDTH) -> tuple:
    """(f_r [Hz], S_r(s)): the frequency of the maximum of the s-averaged PSD and the mean PSD over
    [(1 - half_width) f_r, (1 + half_width) f_r] at every position."""
    S = evo.psd[name]
    f_r = float(evo.freq[np.argmax(S.mean(axis=0))])
    band = (evo.freq >= (1 - half_width) * f_r - 1e-9) & (evo.freq <= (1 + half_width) * f_r + 1e-9)
    return f_r, S[:, band].mean(axis=1)


def local_dips(s, values, search=DIP_SEARCH_M) -> list:
    """Local minima of ``values`` along ``s`` inside ``search`` [m], each with its depth on either side.

    Returns a list of dicts ``{s_m, value, depth_before, depth_after}`` where the depths are the maxima of
    ``values`` over [search start, s*] and [s*, search end] divided by the minimum value.
    """
    s = np.asarray(s, dtype=float)
    v = np.asarray(values, dtype=float)
    sel = np.nonzero((s >= search[0] - 1e-9) & (s <= search[1] + 1e-9))[0]
    out = []
    for k in range(1, sel.size - 1):
        i = sel[k]
        if v[i] < v[i - 1] and v[i] <= v[i + 1]:
            before = v[sel[0]:i + 1].max()
            after = v[i:sel[-1] + 1].max()
            out.append({"s_m": float(s[i]), "value": float(v[i]), "depth_before": float(before / v[i]),
                        "depth_after": float(after / v[i])})
    return out


def dip_in_range(dips, window=DIP_RANGE_M, factor: float = DIP_MIN_FACTOR):
    """The deepest dip of :func:`local_dips` inside ``window`` that is ``factor`` deep on both sides, or None."""
    ok = [d for d in dips if window[0] <= d["s_m"] <= window[1] and min(d["depth_before"], d["depth_after"]) >= factor]
    return max(ok, key=lambda d: min(d["depth_before"], d["depth_after"])) if ok else None


def largest_group(table: dict, response: str, groups=SINGLE_GROUPS) -> str:
    """The group with the largest CoV of ``response`` in a ``{group: {response: cov}}`` table."""
    return max(groups, key=lambda g: table[g][response])


def top_responses(table: dict, group: str, count: int = 2) -> tuple:
    """The ``count`` responses with the largest CoV in one group, largest first."""
    row = table[group]
    return tuple(sorted(row, key=row.get, reverse=True)[:count])


def max_of(table: dict, groups, response: str) -> float:
    return max(table[g][response] for g in groups)


# --------------------------------------------------------------------------- formatting
def _f(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}g}"


def _hz(values, most: int = 5) -> str:
    values = list(values)
    more = f" +{len(values) - most} more" if len(values) > most else ""
    return (", ".join(f"{v:.2f}" for v in values[:most]) or "none") + more


def _cov(table: dict, group: str, response: str) -> str:
    return f"{table[group][response]:.3f}"


def _yes(ok: bool | None) -> str:
    return "n/a" if ok is None else "holds" if ok else "does not hold"


# --------------------------------------------------------------------------- the findings
def _peak_sets(freq, psd_of, step_hz, width_hz, prominence=PEAK_PROMINENCE_DECADES) -> dict:
    """S1 per response: ``{response: (asphalt peaks, cement peaks, same, asphalt bands, cement bands)}``."""
    out = {}
    for k in RESPONSES:
        ya, yc = psd_of(PAVEMENTS[0], k), psd_of(PAVEMENTS[1], k)
        pa = prominent_peaks(freq, ya, step_hz, width_hz, prominence)
        pc = prominent_peaks(freq, yc, step_hz, width_hz, prominence)
        ba = [half_power_band(freq, ya, f) for f in pa]
        bc = [half_power_band(freq, yc, f) for f in pc]
        out[k] = (pa, pc, peaks_same(pa, pc, ba, bc), ba, bc)
    return out


def _peaks_text(sets: dict) -> str:
    return "; ".join(f"{k} {_hz(pa)} / {_hz(pc)} Hz{'' if ok else ' (not the same)'}"
                     for k, (pa, pc, ok, *_) in sets.items())


def same_peaks(pem: dict, step_hz: float) -> dict:
    """S1 on PEM results ``{pavement: PEMResult}``: :func:`_peak_sets` of the two pavements."""
    freq = pem[PAVEMENTS[0]].freq
    df = float(freq[1] - freq[0])
    return _peak_sets(freq, lambda p, k: pem[p].psd[response_key(k)], step_hz, STEP_EXCLUSION_STEPS * df)


def oscillatory_modes(ac) -> list:
    """(damped frequency [Hz], damping ratio) of the oscillatory modes of the linear aircraft (SPEC section 2)."""
    from psd_reference.linear_model import system_matrices

    s = system_matrices(ac)
    minv = np.linalg.inv(s.M)
    n = s.M.shape[0]
    lam = np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ s.K, -minv @ s.C]]))
    return sorted((float(x.imag / (2 * np.pi)), float(-x.real / abs(x))) for x in lam if x.imag > 1e-9 * abs(x))


def peak_shifts(sets: dict, reach: float = 0.2) -> list:
    """Relative shifts of the asphalt peaks that have a cement peak within ``reach`` (nearest one)."""
    out = []
    for pa, pc, *_ in sets.values():
        for a in pa:
            if pc.size:
                c = pc[np.argmin(np.abs(pc - a))]
                if abs(c - a) <= reach * a:
                    out.append(float(abs(c - a) / a))
    return out


def finding_same_peaks(sp: TaxiSpectra, wi: WhatIfs | None) -> Finding:
    sets = same_peaks(sp.pem, sp.step_hz)
    parts = {k: bool(v[2]) for k, v in sets.items()}
    # a Welch estimate fluctuates: a peak of the seed mean must stand out by the 95 % chi-square band's width
    # (in decades) beyond the criterion's prominence, so that estimation noise cannot make one
    from profiles.estimation import chi2_band

    wf = sp.welch_freq
    bin_hz = float(wf[1] - wf[0])
    sel = (wf >= 0.1) & (wf <= 30.0)
    lo, hi = chi2_band(1.0, len(sp.seeds) * sp.welch_dof, 0.95)
    prom = PEAK_PROMINENCE_DECADES + float(np.log10(hi / lo))
    nl = _peak_sets(wf[sel], lambda p, k: sp.welch_mean(p, k)[sel], sp.step_hz, STEP_EXCLUSION_STEPS * bin_hz, prom)
    nl_parts = {k: bool(v[2]) for k, v in nl.items()}
    values = {k: {"asphalt_hz": pa.tolist(), "cement_hz": pc.tolist(), "same": ok,
                  "asphalt_bands_hz": [list(b) for b in ba], "cement_bands_hz": [list(b) for b in bc]}
              for k, (pa, pc, ok, ba, bc) in sets.items()}
    shifts = peak_shifts(sets)
    values["shifts"] = shifts
    what_if = ""
    zeta = [z for _, z in oscillatory_modes(load_aircraft(DEFAULT_AIRCRAFT, "taxi"))]
    reason = (f"The peaks are heavily damped modes (damping ratios {min(zeta):.2f}-{max(zeta):.2f}): the cement "
              "input, lower and flatter below n0 = 0.1 cycles/m (C1 = 0.025, alpha = 0.04, w1 = 2.4 against "
              "asphalt's C = 0.1, alpha = 0.0009, w = 2.24; SPEC section 6), moves their maxima by "
              f"{100 * min(shifts, default=0):.1f}-{100 * max(shifts, default=0):.1f} %, inside each peak's "
              "half-power band.")
    if verdict_of(parts) != REPRODUCED:
        failing = [k for k, ok in parts.items() if not ok]
        full = same_peaks(wi.pem_full, sp.step_hz) if wi else None
        if full is not None:
            full_ok = all(v[2] for k, v in full.items() if k in failing)
            what_if = f"fully coherent tracks: {_yes(full_ok)} for {', '.join(failing)} ({_peaks_text(full)})."
        reason = f"Not for {', '.join(failing)}. " + reason
    return Finding(STATEMENTS[0], "asphalt / cement peaks: " + _peaks_text(sets), parts,
                   f"Welch mean of {len(sp.seeds)} seed(s), prominence {prom:.2f} decade (0.1 + the 95 % band): "
                   f"{_peaks_text(nl)}", nl_parts, what_if, reason, values)


def largest_drop(freq, psd, band, lag: int = 1) -> tuple:
    """The largest fall of ``psd`` going up in frequency between grid points ``lag`` apart whose lower point
    lies in ``band``: ``(f_low [Hz], f_high [Hz], factor psd(f_high)/psd(f_low))``, factor < 1 for a drop
    (>= 1 when the PSD nowhere falls there)."""
    return _pick_ratio(freq, psd, band, lag, np.argmin)


def cement_step(pem: dict) -> dict:
    """S2 on PEM results: ``{response: (largest cement drop (f_low, f_high, factor), largest cement change
    (f_low, f_high, factor), largest asphalt change factor)}`` within 10 % of 2.6 Hz."""
    band = (PAPER_STEP_HZ * (1 - STEP_REL_TOL), PAPER_STEP_HZ * (1 + STEP_REL_TOL))
    out = {}
    for k in RESPONSES:
        key = response_key(k)
        fc, yc = pem[PAVEMENTS[1]].freq, pem[PAVEMENTS[1]].psd[key]
        *_, fac_a = largest_change(pem[PAVEMENTS[0]].freq, pem[PAVEMENTS[0]].psd[key], band)
        out[k] = (largest_drop(fc, yc, band), largest_change(fc, yc, band), fac_a)
    return out


def _sharp(factor: float, threshold: float) -> bool:
    return abs(math.log(factor)) >= math.log(threshold)


def _drops(factor: float) -> bool:
    """S2's "drops sharply": going up in frequency the PSD falls to at most 1/STEP_MIN_FACTOR."""
    return factor <= 1.0 / STEP_MIN_FACTOR


def cement_drop_parts(steps: dict) -> dict:
    """S2's parts: per response, the cement PSD drops >= x2 in one grid step and asphalt is smooth there."""
    return {k: _drops(drop[2]) and not _sharp(fa, SMOOTH_MAX_FACTOR) for k, (drop, _, fa) in steps.items()}


def finding_cement_step(sp: TaxiSpectra) -> Finding:
    steps = cement_step(sp.pem)
    parts = cement_drop_parts(steps)
    changes = [v[1] for v in steps.values()]
    drops = [v[0][2] for v in steps.values()]
    fas = [v[2] for v in steps.values()]
    lo, hi = min(c[0] for c in changes), max(c[1] for c in changes)
    facs = [c[2] for c in changes]
    direction = ("up going up in frequency: it rises there, it does not drop" if min(facs) > 1 else
                 "down going up in frequency" if max(facs) < 1 else "up in some responses, down in others")
    measured = (f"the largest cement change is x{min(facs):.2f}-{max(facs):.2f} between {lo:.2f} and {hi:.2f} Hz "
                f"({direction}); the largest drop x{min(drops):.3f}-{max(drops):.3f}; asphalt at most "
                f"x{max(max(fas), 1 / min(fas)):.3f} per step; SPEC's step is at n0 v = {sp.step_hz:.2f} Hz "
                f"({100 * (sp.step_hz / PAPER_STEP_HZ - 1):+.0f} % from 2.6 Hz)")
    # nonlinear: the Hann window smears a step over neighbouring bins, so compare band means of the
    # cement/asphalt ratio below and above it
    wf = sp.welch_freq
    ratios = {}
    for k in RESPONSES:
        r = sp.welch_mean(PAVEMENTS[1], k) / np.maximum(sp.welch_mean(PAVEMENTS[0], k), 1e-300)
        below = r[(wf >= STEP_BANDS_HZ[0][0]) & (wf <= STEP_BANDS_HZ[0][1])].mean()
        above = r[(wf >= STEP_BANDS_HZ[1][0]) & (wf <= STEP_BANDS_HZ[1][1])].mean()
        ratios[k] = float(above / below)
    nl_parts = {k: _drops(x) for k, x in ratios.items()}
    (a0, a1), (b0, b1) = STEP_BANDS_HZ
    nl = (f"cement/asphalt Welch ratio, mean over {b0:g}-{b1:g} Hz over mean over {a0:g}-{a1:g} Hz: "
          + ", ".join(f"{k} x{v:.2f}" for k, v in ratios.items()) + " (a drop needs <= x0.5)")
    values = {k: {"drop_f_low_hz": d[0], "drop_f_high_hz": d[1], "drop_factor": d[2], "change_f_low_hz": c[0],
                  "change_f_high_hz": c[1], "change_factor": c[2], "asphalt_factor": fa}
              for k, (d, c, fa) in steps.items()}
    values["step_hz"] = sp.step_hz
    reason = ""
    if verdict_of(parts) != REPRODUCED:
        road = get_preset(PAVEMENTS[1])
        jump = (float(road.gd(np.array([road.n0 * (1 + 1e-9)]))[0] / road.gd(np.array([road.n0 * (1 - 1e-9)]))[0])
                if isinstance(road, CementPSD) else float("nan"))
        values["input_step_factor"] = jump
        failing = [k for k, ok in parts.items() if not ok]
        reason = (f"Not for {', '.join(failing)}: the response copies the input, and the SPEC section 6 cement "
                  f"model with the published typical parameters steps x{jump:.2f} **up** at n0 v = "
                  f"{sp.step_hz:.2f} Hz (C2 n0^-w2 above C1 / (alpha^w1 + n0^w1)); the aircraft's transfer is "
                  "smooth there. The criterion tests the input model, not the aircraft: a drop needs "
                  "cement parameters whose upper segment lies below the lower one at n0.")
    return Finding(STATEMENTS[1], measured, parts, nl, nl_parts, reason=reason, values=values)


def takeoff_dip(evo) -> dict:
    """S3 on a takeoff EvolutionaryPSD: f_r, S_r(s), its local dips, and the qualifying dip (or None)."""
    f_r, sr = resonance_profile(evo, "CGA")
    dips = local_dips(evo.s_m, sr)
    return {"f_r_hz": f_r, "S_r": sr, "dips": dips, "dip": dip_in_range(dips)}


def _dip_text(d: dict, evo) -> str:
    if d["dip"] is not None:
        x = d["dip"]
        return (f"f_r = {d['f_r_hz']:.2f} Hz; dip at {x['s_m']:.0f} m, x{x['depth_before']:.2f} / "
                f"x{x['depth_after']:.2f} below the maxima before / after")
    lo, hi = (float(np.interp(x, evo.s_m, d["S_r"])) for x in DIP_SEARCH_M)
    where = (", ".join(f"{x['s_m']:.0f} m (x{min(x['depth_before'], x['depth_after']):.2f} deep)" for x in d["dips"])
             if d["dips"] else "none")
    return (f"f_r = {d['f_r_hz']:.2f} Hz; S_r(s) goes from {lo:.3g} at {DIP_SEARCH_M[0]:.0f} m to {hi:.3g} "
            f"(m/s^2)^2/Hz at {DIP_SEARCH_M[1]:.0f} m; local minima in {DIP_SEARCH_M[0]:.0f}-{DIP_SEARCH_M[1]:.0f} m: "
            f"{where}")


def nose_to_main_ratio(ac, freq: float, name: str = "CGA") -> float:
    """|T_nose| / |T_right + T_left| of a response at ``freq``: how much of its input comes from the nose
    wheel against the two mains in phase (SPEC section 2 frequency response)."""
    from psd_reference.linear_model import GearParams, frf_condensed, output_rows

    p = GearParams.from_aircraft(ac)
    f = np.array([float(freq)])
    T = output_rows(frf_condensed(p, f), f, p)[response_key(name)][0]
    return float(abs(T[0]) / abs(T[1] + T[2]))


def wheelbase_zero_m(freq: float, name: str = "takeoff") -> float:
    """Runway position [m] where the heave input of coherent nose and main tracks, ``q_n + q_main`` with the
    lag (d + e)/v, vanishes at ``freq`` on the ``name`` roll: ``freq (d + e) / v = 1/2``, so
    ``v = 2 freq (d + e)``."""
    run, ac = paper_roll(name), roll_aircraft(name)
    v = 2.0 * float(freq) * (ac.d + ac.e)
    return float(run.position_at_speed(v))


def finding_takeoff_dip(rolls: RollResponses, wi: WhatIfs | None) -> Finding:
    evo = rolls.evo["takeoff"]
    d = takeoff_dip(evo)
    holds = d["dip"] is not None
    values = {"f_r_hz": d["f_r_hz"], "dips": d["dips"], "dip": d["dip"]}
    what_if = reason = ""
    if not holds:
        ac, takeoff = roll_aircraft("takeoff"), paper_roll("takeoff")
        L = ac.d + ac.e
        s0 = wheelbase_zero_m(d["f_r_hz"])
        v0 = float(takeoff.speed(s0))
        v_lo, v_hi = (float(takeoff.speed(x)) for x in DIP_RANGE_M)
        values.update({"wheelbase_zero_s_m": s0, "wheelbase_zero_speed_mps": v0})
        # the same criterion on the other responses: does the effect exist in taxisim at all, and where
        others = {}
        for name in RESPONSES:
            if name != "CGA" and name in evo.psd:
                f_o, sr_o = resonance_profile(evo, name)
                deep = [x for x in local_dips(evo.s_m, sr_o)
                        if min(x["depth_before"], x["depth_after"]) >= DIP_MIN_FACTOR]
                others[name] = (f_o, deep)
        values["other_responses"] = {k: {"f_r_hz": f, "dips": dd} for k, (f, dd) in others.items()}
        found = {k: v for k, v in others.items() if v[1]}
        other_txt = "; ".join(
            f"{k} (f_r = {f:.2f} Hz): " + (", ".join(f"x{min(x['depth_before'], x['depth_after']):.2f} at "
                                                    f"{x['s_m']:.0f} m" for x in dd) or "no dip x2 deep")
            for k, (f, dd) in others.items())
        full_txt = ""
        if wi is not None:
            dd = takeoff_dip(wi.takeoff_full)
            full_txt = f"fully coherent tracks: {_yes(dd['dip'] is not None)} ({_dip_text(dd, wi.takeoff_full)}). "
        what_if = full_txt + f"The same criterion on the other responses: {other_txt}."
        where = ", ".join(f"{k} at {v[1][0]['s_m']:.0f} m" for k, v in found.items())
        exists = (f"The moving notch of the wheelbase filter exists in taxisim: it makes a dip x2 deep in {where} "
                  "(what-if), at a lower speed than the paper's. " if found else "")
        r = nose_to_main_ratio(ac, d["f_r_hz"], "CGA")
        bound = ((1 + r) / (1 - r)) ** 2 if r < 1 else math.inf
        values.update({"nose_to_main_ratio_at_f_r": r, "largest_interference_factor": bound})
        reason = (exists + f"CGA at its resonance f_r = {d['f_r_hz']:.2f} Hz takes little of its input from the nose "
                  f"wheel (|T_nose| / |T_right + T_left| = {r:.2f}: the nose strut, Kn = {ac.Kn:.0f} N/m, is far "
                  "softer than the mains, Table 2), so the interference of nose and main tracks seen (d + e)/v apart "
                  f"can change it by at most x{bound:.2f}, even with fully coherent tracks: a dip x2 deep cannot "
                  f"occur (the heave zero f (d + e) / v = 1/2 would be at {s0:.0f} m, v = {v0:.1f} m/s; inside "
                  f"{DIP_RANGE_M[0]:.0f}-{DIP_RANGE_M[1]:.0f} m it needs {v_lo / (2 * L):.2f}-"
                  f"{v_hi / (2 * L):.2f} Hz). Gear values or an airframe resonance other than Table 2's "
                  "(SPEC section 4) could show it.")
    return Finding(STATEMENTS[2], _dip_text(d, evo), {"CGA": holds},
                   "- (an ensemble gives window variances, not (s, f) maps)", None, what_if, reason, values)


def landing_over_takeoff(evo: dict) -> dict:
    """S4: ``{response: max sigma landing / max sigma takeoff}`` of ``{scenario: EvolutionaryPSD}``."""
    return {k: float(np.max(evo["landing"].sigma[k]) / np.max(evo["takeoff"].sigma[k])) for k in evo["landing"].sigma}


def window_ratio(ensembles: dict, name: str) -> tuple:
    """S4 on ensembles: largest analysed-window sigma of the landing over the takeoff's, for the nonlinear
    runs and for the frozen prediction of the same windows: ``(nonlinear, frozen)``."""
    def top(values, e):
        return float(np.max(np.sqrt(values[e.analysed])))
    lnd, tko = ensembles["landing"], ensembles["takeoff"]
    return (top(lnd.mean[name], lnd) / top(tko.mean[name], tko),
            top(lnd.prediction.variance[name], lnd) / top(tko.prediction.variance[name], tko))


def finding_landing_over_takeoff(rolls: RollResponses, wi: WhatIfs | None) -> Finding:
    evo = rolls.evo
    ratio = landing_over_takeoff(evo)
    ratio = {k: ratio[k] for k in RESPONSES}
    parts = {k: r > 1.0 for k, r in ratio.items()}
    holds = all(parts.values())
    t, lnd = evo["takeoff"], evo["landing"]
    measured = ("max sigma landing / takeoff: " + ", ".join(f"{k} {r:.3f}" for k, r in ratio.items())
                + f" (takeoff max at {t.s_m[np.argmax(t.sigma['PSA'])]:.0f} m, {np.max(t.speed_mps) / KMH:.0f} km/h)")
    ens = rolls.ensembles
    pairs = {k: window_ratio(ens, k) for k in RESPONSES}
    nl_parts = {k: nl_r > 1.0 for k, (nl_r, _) in pairs.items()}
    rng = {n: e.meta.get("analysis_range_m", [float("nan")] * 2) for n, e in ens.items()}
    nl = (f"largest window sigma landing / takeoff over the analysed windows (takeoff {rng['takeoff'][0]:.0f}-"
          f"{rng['takeoff'][1]:.0f} m, landing {rng['landing'][0]:.0f}-{rng['landing'][1]:.0f} m; "
          f"{len(ens['takeoff'].seeds)} run(s) each), nonlinear (frozen prediction of the same windows): "
          + ", ".join(f"{k} {a:.3f} ({b:.3f})" for k, (a, b) in pairs.items()))
    values = {"ratio": ratio, "nonlinear_window_ratio": {k: a for k, (a, _) in pairs.items()},
              "frozen_window_ratio": {k: b for k, (_, b) in pairs.items()}}
    what_if = reason = ""
    if not holds:
        v_eq = float(lnd.speed_mps[0])
        s_eq = v_eq * v_eq / (2.0 * paper_roll("takeoff").accel_mps2)
        eq = {k: float(lnd.sigma[k][0] / np.interp(s_eq, t.s_m, t.sigma[k])) for k in RESPONSES}
        values["ratio_at_equal_speed"] = eq
        failing = [k for k, r in ratio.items() if r <= 1.0]
        if wi is not None:
            p = wi.psa_pilot_at_nose
            r_alt = float(np.max(p["landing"].sigma["PSA"]) / np.max(p["takeoff"].sigma["PSA"]))
            values["psa_ratio_pilot_at_nose"] = r_alt
            what_if = (f"pilot station above the nose gear (xp = {wi.xp_alt_m:g} m): PSA {r_alt:.3f} "
                       f"({_yes(r_alt > 1)}).")
        dm = (roll_aircraft("takeoff").Ms - roll_aircraft("landing").Ms) / 1e3
        at_eq = ("exceeds the takeoff in every response" if all(r > 1 for r in eq.values())
                 else "does not exceed the takeoff in every response")
        reason = (f"Not for {', '.join(failing)}: the takeoff ends at {np.max(t.speed_mps) / KMH:.0f} km/h, the "
                  f"landing starts at {v_eq / KMH:.0f} km/h, and {', '.join(failing)} grows with speed enough for "
                  f"the takeoff's end to exceed the landing's start. At equal speed ({v_eq / KMH:.0f} km/h, takeoff "
                  f"at {s_eq:.0f} m) the landing, {dm:.1f} t lighter (SPEC section 9), {at_eq} ("
                  + ", ".join(f"{k} {r:.3f}" for k, r in eq.items()) + ").")
    return Finding(STATEMENTS[3], measured, parts, nl, nl_parts, what_if, reason, values)


def ms_largest(table: dict) -> dict:
    """S5a: ``{response: group with the largest CoV}``."""
    return {r: largest_group(table, r) for r in RESPONSES}


def ms_largest_parts(table: dict) -> dict:
    """S5a's parts: per response, whether Ms has the largest CoV of the single groups."""
    return {r: g == "Ms" for r, g in ms_largest(table).items()}


def _ms_text(table: dict) -> str:
    win = ms_largest(table)
    parts = []
    for r, g in win.items():
        parts.append(f"{r} Ms {_cov(table, 'Ms', r)}" if g == "Ms" else f"{r} {g} {_cov(table, g, r)} > Ms "
                                                                         f"{_cov(table, 'Ms', r)}")
    return "; ".join(parts)


def finding_ms_largest(sc: ParameterScatter, wi: WhatIfs | None) -> Finding:
    tab, nl = sc.pem.cov_table(), sc.nonlinear.cov_table()
    parts = ms_largest_parts(tab)
    nl_parts = ms_largest_parts(nl)
    holds = all(parts.values())
    what_if = reason = ""
    if not holds:
        failing = [r for r, g in ms_largest(tab).items() if g != "Ms"]
        moved = None
        if wi is not None:
            alt = wi.mc_pilot_at_nose.cov_table()
            moved = all(g == "Ms" for g in ms_largest(alt).values())
            what_if = f"pilot station above the nose gear (xp = {wi.xp_alt_m:g} m): {_yes(moved)} ({_ms_text(alt)})."
        reason = (f"Not for {', '.join(failing)}: at the pilot station 16.6 m ahead of the CG (ASSUMED, SPEC section "
                  "4) PSA is pitch-dominated, so the pitch inertia and the nose gear scatter it more than Ms; Ms is "
                  "the largest for the other responses."
                  + ("" if moved is None else " Moving the pilot station to the nose gear moves it (what-if)."
                     if moved else " Moving the pilot station to the nose gear does not change that (what-if)."))
    return Finding(STATEMENTS[4], _ms_text(tab), parts, f"N = {sc.nonlinear.study.samples}: {_ms_text(nl)}",
                   nl_parts, what_if, reason, {"largest": ms_largest(tab)})


def _cov_and_se(res, group: str, response: str) -> tuple:
    i, j = res.cases.index(group), res.responses.index(response)
    return float(res.cov[i, j]), float(res.cov_stderr[i, j])


def ngdlc_ms_cov(res) -> tuple:
    """S5b: (CoV(Ms, NGDLC), its tolerance 3 sqrt(2) stderr) of a Monte Carlo result."""
    cov, se = _cov_and_se(res, "Ms", "NGDLC")
    return cov, COV_TOL_SIGMAS * math.sqrt(2.0) * se


def nominal_load_ngdlc_cov(res, ac) -> float:
    """CoV(Ms, NGDLC) had each sample's DLC been normalised by the nominal static load instead of its own."""
    from psd_reference.aircraft import G

    i = res.cases.index("Ms")
    f = res.factors["Ms"]["Ms"]

    def wn(ms):
        return G * (ms * ac.e / (ac.d + ac.e) + ac.mn)
    var = res.variance[i, :, res.responses.index("NGDLC")] * (wn(ac.Ms * f) / wn(ac.Ms)) ** 2
    return float(var.std(ddof=1) / var.mean())


def finding_ngdlc_cov(sc: ParameterScatter, wi: WhatIfs | None) -> Finding:
    cov, tol = ngdlc_ms_cov(sc.pem)
    holds = abs(cov - PAPER_NGDLC_MS_COV) <= tol
    ncov, ntol = ngdlc_ms_cov(sc.nonlinear)
    nl_holds = abs(ncov - PAPER_NGDLC_MS_COV) <= ntol
    measured = f"{cov:.4f} (tolerance +/-{tol:.4f}; {100 * (cov / PAPER_NGDLC_MS_COV - 1):+.0f} % from 0.113)"
    nl = f"N = {sc.nonlinear.study.samples}: {ncov:.4f} (+/-{ntol:.4f})"
    values = {"cov": cov, "tolerance": tol, "nonlinear_cov": ncov, "nonlinear_tolerance": ntol}
    what_if = reason = ""
    if not holds:
        ac = load_aircraft(DEFAULT_AIRCRAFT, "taxi")
        nom = nominal_load_ngdlc_cov(sc.pem, ac)
        values["nominal_load_cov"] = nom
        if wi is not None:
            alt, alt_tol = ngdlc_ms_cov(wi.mc_cn_main)
            values["cn_main_cov"] = alt
            what_if = (f"nose tyre damping = main tyre's (cn = {wi.cn_alt:g} N s/m): {alt:.4f} "
                       f"({_yes(abs(alt - PAPER_NGDLC_MS_COV) <= alt_tol)}); DLC over the nominal static load "
                       f"instead of each sample's own (SPEC section 3): {nom:.4f}.")
        reason = (f"The Ms scatter of NGDLC comes almost entirely from the normalisation by each sample's own static "
                  f"load (SPEC section 3; over the nominal load it would be {nom:.4f}).")
        if wi is not None:
            alt_ok = abs(values["cn_main_cov"] - PAPER_NGDLC_MS_COV) <= alt_tol
            reason += (" The published nose tyre damping cn = 131 500 N s/m (SPEC section 4, kept as published) "
                       "makes part of the nose tyre force follow the ground velocity rather than the mass, which "
                       + ("lowers the CoV: with the main tyre's value it is within the tolerance of 0.113 (what-if)."
                          if alt_ok else "lowers the CoV, though with the main tyre's value it is still outside "
                                         "the tolerance (what-if)."))
    return Finding(STATEMENTS[5], measured, {"NGDLC": holds}, nl, {"NGDLC": nl_holds}, what_if, reason, values)


def ip_mainly_psa(table: dict) -> tuple:
    """S6: (response with the largest CoV in the Ip group, CoV of PSA)."""
    return top_responses(table, "Ip", 1)[0], table["Ip"]["PSA"]


def finding_ip_psa(sc: ParameterScatter) -> Finding:
    def check(tab):
        top, psa = ip_mainly_psa(tab)
        return top == "PSA" and psa > PAPER_IP_PSA_COV, f"largest {top}; PSA {psa:.4f}, " + ", ".join(
            f"{r} {tab['Ip'][r]:.4f}" for r in RESPONSES if r != "PSA")
    holds, text = check(sc.pem.cov_table())
    nl_holds, nl_text = check(sc.nonlinear.cov_table())
    return Finding(STATEMENTS[6], text, {"Ip": holds}, f"N = {sc.nonlinear.study.samples}: {nl_text}",
                   {"Ip": nl_holds}, values={"Ip": sc.pem.cov_table()["Ip"]})


def damping_over_stiffness(table: dict, damping=("Cn", "Cmain"), stiffness=("Kn", "Kmain")) -> dict:
    """S7 (and S9 with the tyre groups): ``{response: max CoV of damping groups / max CoV of stiffness}``."""
    return {r: max_of(table, damping, r) / max(max_of(table, stiffness, r), 1e-300) for r in RESPONSES}


def finding_strut_damping(sc: ParameterScatter) -> Finding:
    def check(tab):
        ratio = damping_over_stiffness(tab)
        return {r: x > 1.0 for r, x in ratio.items()}, "max(Cn, Cmain) / max(Kn, Kmain): " + ", ".join(
            f"{r} {x:.1f}" for r, x in ratio.items())
    parts, text = check(sc.pem.cov_table())
    nl_parts, nl_text = check(sc.nonlinear.cov_table())
    return Finding(STATEMENTS[7], text, parts, f"N = {sc.nonlinear.study.samples}: {nl_text}",
                   nl_parts, values={"ratio": damping_over_stiffness(sc.pem.cov_table())})


def strut_damping_targets(table: dict) -> dict:
    """S8: ``{"Cn": two responses with the largest CoV, "Cmain": ...}``."""
    return {g: top_responses(table, g, 2) for g in ("Cn", "Cmain")}


def finding_strut_targets(sc: ParameterScatter) -> Finding:
    want = {"Cn": {"PSA", "NGDLC"}, "Cmain": {"CGA", "MGDLC"}}

    def check(tab):
        top = strut_damping_targets(tab)
        return {g: set(top[g]) == want[g] for g in want}, "; ".join(
            f"{g}: " + ", ".join(f"{r} {tab[g][r]:.4f}" for r in sorted(RESPONSES, key=tab[g].get, reverse=True))
            for g in want)
    parts, text = check(sc.pem.cov_table())
    nl_parts, nl_text = check(sc.nonlinear.cov_table())
    return Finding(STATEMENTS[8], text, parts, f"N = {sc.nonlinear.study.samples}: {nl_text}",
                   nl_parts, values={g: list(v) for g, v in strut_damping_targets(sc.pem.cov_table()).items()})


TYRE_DAMPING, TYRE_STIFFNESS = ("cn", "cmain"), ("kn", "kmain")


def _tyre_check(tab):
    ratio = damping_over_stiffness(tab, TYRE_DAMPING, TYRE_STIFFNESS)
    return {r: x <= MUCH_SMALLER for r, x in ratio.items()}, "max(cn, cmain) / max(kn, kmain): " + ", ".join(
        f"{r} {x:.2f}" for r, x in ratio.items())


def finding_tyre_damping(sc: ParameterScatter, wi: WhatIfs | None) -> Finding:
    tab = sc.pem.cov_table()
    parts, text = _tyre_check(tab)
    nl_parts, nl_text = _tyre_check(sc.nonlinear.cov_table())
    holds = all(parts.values())
    what_if = reason = ""
    ratio = damping_over_stiffness(tab, TYRE_DAMPING, TYRE_STIFFNESS)
    if not holds:
        failing = [r for r, x in ratio.items() if x > MUCH_SMALLER]
        if wi is not None:
            ok, alt = _tyre_check(wi.mc_cn_main.cov_table())
            ok = all(ok.values())
            what_if = f"nose tyre damping = main tyre's (cn = {wi.cn_alt:g} N s/m): {_yes(ok)} ({alt})."
        reason = (f"Not for {', '.join(failing)}: SPEC section 4 keeps the nose tyre damping as published, cn = "
                  "131 500 N s/m (the value of the nose strut damping, 32 times the main tyre's 4 066), so the "
                  f"nose tyre damping scatters {', '.join(failing)} (cn: "
                  + ", ".join(f"{r} {tab['cn'][r]:.4f}" for r in failing) + ") more than the nose tyre stiffness.")
    return Finding(STATEMENTS[9], text, parts, f"N = {sc.nonlinear.study.samples}: {nl_text}",
                   nl_parts, what_if, reason, {"ratio": ratio})


def main_over_nose_tyre(table: dict, responses=("CGA", "PSA")) -> dict:
    """S10: ``{response: CoV(kmain) / CoV(kn)}`` (CGA, the fuselage response, and PSA, reported beside)."""
    return {r: table["kmain"][r] / max(table["kn"][r], 1e-300) for r in responses}


def main_tyre_parts(table: dict) -> dict:
    """S10's parts: per fuselage response (FUSELAGE_RESPONSES), CoV(kmain) > CoV(kn)."""
    return {r: x > 1.0 for r, x in main_over_nose_tyre(table, FUSELAGE_RESPONSES).items()}


def _tyre_text(tab) -> str:
    judged = "; ".join(f"{r} kmain {tab['kmain'][r]:.4f} vs kn {tab['kn'][r]:.4f} "
                       f"(x{main_over_nose_tyre(tab, (r,))[r]:.3g})" for r in FUSELAGE_RESPONSES)
    return (judged + f"; beside, not judged: PSA kmain {tab['kmain']['PSA']:.4f} vs kn {tab['kn']['PSA']:.4f} "
            "(at the ASSUMED pilot station)")


def finding_main_tyre(sc: ParameterScatter, wi: WhatIfs | None) -> Finding:
    tab = sc.pem.cov_table()
    ratio = main_over_nose_tyre(tab)
    parts = main_tyre_parts(tab)
    nl_tab = sc.nonlinear.cov_table()
    nl_parts = main_tyre_parts(nl_tab)
    what_if = ""
    psa_note = ("PSA (not judged: a point 16.6 m ahead of the CG, ASSUMED in SPEC section 4, not the fuselage's "
                f"motion) follows the nose tyre, kmain/kn x{ratio['PSA']:.2f}")
    if wi is not None:
        alt = wi.mc_pilot_at_nose.cov_table()
        psa_note += f"; with the pilot station above the nose gear (xp = {wi.xp_alt_m:g} m) x" + \
            f"{main_over_nose_tyre(alt)['PSA']:.2f}"
    reason = psa_note + "."
    if not all(parts.values()):
        failing = [r for r, ok in parts.items() if not ok]
        reason = (f"Not for {', '.join(failing)}: Table 2's nose tyre (kn, and the published cn = 131 500 N s/m) "
                  "gives the CG more of the nose wheel's input than the statement expects. " + reason)
    return Finding(STATEMENTS[10], _tyre_text(tab), parts, f"N = {sc.nonlinear.study.samples}: {_tyre_text(nl_tab)}",
                   nl_parts, what_if, reason, {"ratio": ratio})


def evaluate_findings(fig6: TaxiSpectra, rolls: RollResponses, scatter: ParameterScatter,
                      what_ifs: WhatIfs | None = None) -> tuple:
    """Every statement of :data:`STATEMENTS` checked, in order.

    The nonlinear figure of a Monte Carlo statement (S5a-S10) says "no information" when the nonlinear
    study has fewer than MIN_INTERVAL_SAMPLES samples a group (``nonlinear_parts`` None).
    """
    mc_findings = (finding_ms_largest(scatter, what_ifs), finding_ngdlc_cov(scatter, what_ifs),
                   finding_ip_psa(scatter), finding_strut_damping(scatter), finding_strut_targets(scatter),
                   finding_tyre_damping(scatter, what_ifs), finding_main_tyre(scatter, what_ifs))
    if not scatter.nonlinear_informative:
        mc_findings = tuple(replace(f, nonlinear=scatter.no_information(), nonlinear_parts=None)
                            for f in mc_findings)
    return (finding_same_peaks(fig6, what_ifs), finding_cement_step(fig6), finding_takeoff_dip(rolls, what_ifs),
            finding_landing_over_takeoff(rolls, what_ifs), *mc_findings)


# --------------------------------------------------------------------------- the computations
def measured_profile_fits(path=SHIPPED_PROFILE, units: str = "m") -> ProfileFits:
    """Fig. 5 analogue: Welch PSD of a measured profile (linear detrend) and asphalt and cement fits.

    ``path`` is a profile file read in ``units``, or a :class:`~profiles.profile_io.Profile` already read
    (``taxisim reproduce`` reads it with the reading options of every command). The band and segment are
    those of ``taxisim profile fit``'s defaults: segments of an eighth of the profile, fit band from three
    bin spacings to 0.8 x Nyquist within 0.01-10 cycles/m.
    """
    from profiles.estimation import check_band, welch_psd
    from profiles.fitting import fit_psd
    from profiles.preprocess import detrend
    from profiles.profile_io import Profile, read_profile

    if isinstance(path, Profile):
        prof, path = path, path.provenance.get("source", "profile")
    else:
        prof = read_profile(path, distance_unit=units, elevation_unit=units)
    prof = detrend(prof)
    seg = prof.length / 8.0
    band = (max(DEFAULT_BAND[0], 3.0 / seg), min(DEFAULT_BAND[1], 0.8 * 0.5 / prof.dx))
    seg = check_band(prof, band, None)
    psd = welch_psd(prof, seg)
    fits = {m: fit_psd(psd, m, band=band) for m in FIT_MODELS}
    return ProfileFits(source=Path(path).name, psd=psd, fits=fits, band_cpm=band, length_m=prof.length, dx_m=prof.dx)


def cement_step_hz(speed: float) -> float:
    """Frequency of the cement-china input's step, n0 v [Hz]."""
    road = get_preset(PAVEMENTS[1])
    return float(road.n0 * speed) if isinstance(road, CementPSD) else float("nan")


def taxi_pem(coherence: str = "isotropic", ac=None) -> dict:
    """Fig. 6 by the PEM: ``{pavement: PEMResult}`` at 100 km/h, taxi mass, 0.1-30 Hz, 0.01 Hz."""
    ac = ac or load_aircraft(DEFAULT_AIRCRAFT, "taxi")
    return {p: pem_response(ac, get_preset(p), REFERENCE_SPEED_MPS, coherence=coherence, pavement_name=p) for p in PAVEMENTS}


def taxi_spectra(plan: Plan, pem: dict) -> TaxiSpectra:
    """Fig. 6 with the nonlinear fast-engine runs (one per pavement and seed, Welch after the lead-in)."""
    from .. import excitation, scenarios, simulate
    from ..statistics import response_statistics

    ac = load_aircraft(DEFAULT_AIRCRAFT, "taxi")
    sc = scenarios.taxi(REFERENCE_SPEED_MPS, duration=plan.taxi_duration_s)
    psd = {p: {k: [] for k in RESPONSES} for p in PAVEMENTS}
    rms = {p: {k: [] for k in RESPONSES} for p in PAVEMENTS}
    freq = dof = None
    for p in PAVEMENTS:
        for seed in plan.taxi_seeds:
            exc = excitation.synthesised(ac, get_preset(p), sc.distance, seed=seed)
            st = response_statistics(simulate.run(ac, sc, exc, mode=NONLINEAR, engine=ENGINE),
                                     names=tuple(response_key(k) for k in RESPONSES))
            freq, dof = st.freq, st.dof
            for k in RESPONSES:
                psd[p][k].append(st.psd[response_key(k)])
                rms[p][k].append(st.rms[response_key(k)])
    return TaxiSpectra(speed_mps=REFERENCE_SPEED_MPS, pem=pem, welch_freq=freq,
                       welch_psd={p: {k: np.array(v) for k, v in d.items()} for p, d in psd.items()}, welch_dof=dof,
                       welch_rms={p: {k: np.array(v) for k, v in d.items()} for p, d in rms.items()},
                       seeds=tuple(plan.taxi_seeds), duration_s=plan.taxi_duration_s,
                       step_hz=cement_step_hz(REFERENCE_SPEED_MPS))


def frozen_rolls(coherence: str = "isotropic", xp=None, responses=RESPONSES) -> dict:
    """Figs. 7-8 by the frozen-speed method: ``{scenario: EvolutionaryPSD}`` on asphalt-china."""
    out = {}
    for name in ROLLS:
        run, ac = paper_roll(name), roll_aircraft(name)
        if xp is not None:
            ac = ac.replace(xp=xp)
        out[name] = evolutionary_psd(ac, get_preset(PAVEMENTS[0]), run, coherence_kind=coherence,
                                     responses=responses, pavement_name=PAVEMENTS[0])
    return out


def roll_ensemble(name: str, seeds, workers: int = 1, progress=None):
    """Nonlinear fast-engine ensemble of one roll (:func:`mbs.studies.ensemble.run_ensemble`; ``progress``
    wraps the iterable of seeds, as tqdm does)."""
    from .ensemble import run_ensemble

    return run_ensemble(roll_aircraft(name), get_preset(PAVEMENTS[0]), paper_roll(name), seeds, engine=ENGINE,
                        mode=NONLINEAR, workers=workers, progress=progress)


def nonlinear_scatter(plan: Plan, path, workers: int = 1, progress=None):
    """Fig. 9 by the nonlinear model: ``mc --nonlinear``-style study on the fast engine (fixed profile)."""
    from . import montecarlo as nl

    study = nl.NonlinearStudy(samples=plan.nl_samples, seed=plan.seed, cases=GROUPS,
                              run={**nl.DEFAULT_RUN, "duration_s": float(plan.nl_duration_s), "engine": ENGINE})
    return nl.run_nonlinear_study(study, nl.run_sample, path, workers=workers, batch_fn=nl.run_sample_batch,
                                  progress=progress)


def _runs_progress(progress, i: int):
    """An iterable wrapper (run_ensemble's progress) reporting ``step name (k/n runs)`` to ``progress``."""
    if progress is None:
        return None

    def wrap(seeds):
        seeds = list(seeds)
        for k, seed in enumerate(seeds):
            progress(i, f"{STEPS[i]} ({k}/{len(seeds)} runs)")
            yield seed
        progress(i, f"{STEPS[i]} ({len(seeds)}/{len(seeds)} runs)")
    return wrap


def _samples_progress(progress, i: int, total: int):
    """A callable(n finished) (run_nonlinear_study's progress) reporting ``step name (k/total samples)``."""
    if progress is None:
        return None
    done = [0]

    def advance(n: int) -> None:
        done[0] += int(n)
        progress(i, f"{STEPS[i]} ({done[0]}/{total} samples)")
    return advance


def compute_what_ifs(plan: Plan) -> WhatIfs:
    """The what-ifs of the statements that can fail (see :class:`WhatIfs`)."""
    ac = load_aircraft(DEFAULT_AIRCRAFT, "taxi")
    takeoff_full = frozen_rolls("full", responses=("CGA",))["takeoff"]
    return WhatIfs(pem_full=taxi_pem("full"), takeoff_full=takeoff_full,
                   psa_pilot_at_nose=frozen_rolls(xp=ac.d, responses=("PSA",)),
                   mc_cn_main=monte_carlo_study(ac.replace(cn=ac.cr), samples=plan.mc_samples, seed=plan.seed,
                                                cases=SINGLE_GROUPS),
                   mc_pilot_at_nose=monte_carlo_study(ac.replace(xp=ac.d), samples=plan.mc_samples, seed=plan.seed,
                                                      cases=SINGLE_GROUPS),
                   xp_alt_m=float(ac.d), cn_alt=float(ac.cr))


def run_reproduction(plan: Plan = FULL_PLAN, profile=SHIPPED_PROFILE, units: str = "m", workers: int = 1,
                     progress=None, work_dir=None) -> Reproduction:
    """Recompute Figs. 5-9 of the paper, the nonlinear model beside each, the what-ifs and the findings.

    Parameters
    ----------
    plan : Plan
        FULL_PLAN (a few minutes on 2 cores) or QUICK_PLAN (the same linear parts, token nonlinear ones).
    profile, units : the measured profile of the Fig. 5 analogue (a file, or a Profile already read) and the
        unit of its columns (for a file).
    workers : processes of the nonlinear ensembles and Monte Carlo (the results do not depend on it).
    progress : callable(step index, step name or None), optional
        Called before each of :data:`STEPS` and once at the end with ``(len(STEPS), None)``.
    work_dir : folder for the nonlinear Monte Carlo's samples file ``fig9_nonlinear_samples.jsonl``
        (default: a temporary folder, removed afterwards).

    Raises
    ------
    mbs.outputs.SimulationError, mbs.studies.montecarlo.SampleFailure
        If a nonlinear run fails.
    """
    timing = {}
    clock = [time.perf_counter(), None]

    def step(i):
        now = time.perf_counter()
        if clock[1] is not None:
            timing[STEPS[clock[1]]] = round(now - clock[0], 3)
        clock[:] = [now, i]
        if progress is not None:
            progress(i, STEPS[i] if i < len(STEPS) else None)

    t_all = time.perf_counter()
    step(0)
    fig5 = measured_profile_fits(profile, units)
    step(1)
    pem = taxi_pem()
    step(2)
    fig6 = taxi_spectra(plan, pem)
    step(3)
    evo = frozen_rolls()
    step(4)
    ens = {"takeoff": roll_ensemble("takeoff", plan.ensemble_seeds, workers, _runs_progress(progress, 4))}
    step(5)
    ens["landing"] = roll_ensemble("landing", plan.ensemble_seeds, workers, _runs_progress(progress, 5))
    rolls = RollResponses(evo=evo, ensembles=ens)
    step(6)
    ac = load_aircraft(DEFAULT_AIRCRAFT, "taxi")
    mc = monte_carlo_study(ac, samples=plan.mc_samples, seed=plan.seed)
    step(7)
    with tempfile.TemporaryDirectory(prefix="taxisim-reproduce-") as tmp:
        folder = Path(work_dir) if work_dir is not None else Path(tmp)
        nlres = nonlinear_scatter(plan, folder / "fig9_nonlinear_samples.jsonl", workers,
                                  _samples_progress(progress, 7, len(GROUPS) * plan.nl_samples))
    step(8)
    from .montecarlo import pem_beside
    scatter = ParameterScatter(pem=mc, nonlinear=nlres, same_draws=pem_beside(nlres, ac))
    step(9)
    wi = compute_what_ifs(plan)
    step(10)
    findings = evaluate_findings(fig6, rolls, scatter, wi)
    step(len(STEPS))
    timing["total"] = round(time.perf_counter() - t_all, 3)
    return Reproduction(plan=plan, fig5=fig5, fig6=fig6, rolls=rolls, scatter=scatter, what_ifs=wi,
                        findings=findings, timing_s=timing)
