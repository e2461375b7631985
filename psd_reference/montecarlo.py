"""Monte Carlo over structural parameters by the PEM (SPEC section 10).

Each parameter group (Ms, Ip, Ir, Kn, Kmain, Cn, Cmain, kn, kmain, cn, cmain; the left and right mains
share one draw) is varied alone, then all at once. A draw is ``value = nominal * (1 + cov * z)`` with z a
standard normal truncated at +/- ``truncation`` sigma. Reported: the coefficient of variation
(std/mean, ddof = 1) of the band variance of CGA, PSA, NGDLC and MGDLC (right main) per group. DLCs use each
sample's own static loads (SPEC section 3).

Option ``random_roughness``: the roughness parameters of the pavement preset are drawn **uniformly and
independently within PRESET_RANGES** (SPEC section 6). They form one more case, ``roughness`` (structure at
its nominal values), and are **combined with the structural draws in the ``all`` case**; the one-at-a-time
structural groups keep the typical pavement, so their bars stay comparable with the plain study.

How it is fast. A one-at-a-time group changes the 6x6 dynamic stiffness ``D = K - w^2 M + i w C`` by a
rank-r update (r = 1, or 2 for the mains): ``D(t) = D0 + t c(w) U V^T`` and the input matrix by
``t c(w) U H^T``, with t = z * cov the relative deviation of the sample and c(w) = 1, i w or -w^2. By the
Woodbury identity the response is ``X(t) = Y0 - t c F M(t) (V^T Y0 - H^T)``, ``F = D0^-1 U``,
``M(t) = (I + t c V^T F)^-1`` (r x r). Every output row times the pseudo-excitations is then an affine
function of one or two complex scalars per sample and frequency (``lambda1 = tc/det``, ``lambda2 = tc
lambda1``), so its PSD is a short quadratic form whose per-frequency coefficients are computed once. The
``all`` case uses :func:`psd_reference.batch.batch_variances` (the full solve per sample). Both are tested
against :func:`psd_reference.pem.pem_response`.

References
----------
SPEC.md sections 2, 3, 6, 8, 10. Woodbury M.A. (1950), "Inverting modified matrices", Memorandum Report
42, Princeton University.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import scipy  # submodules load on first use (scipy's lazy loading): the CLI starts without them

from profiles.errors import InputError
from profiles.psd_models import DEFAULT_PRESET, PRESET_RANGES, get_preset

from .aircraft import Aircraft, G, tripod_loads
from .batch import BATCH_RESPONSES, batch_variances, sample_table, trapezoid_weights
from .linear_model import attachment_vectors, system_matrices
from .pem import DEFAULT_BAND_HZ, DEFAULT_DF_HZ, REFERENCE_SPEED_MPS, frequency_grid, input_csd, pseudo_excitations
from .processes import pool_map

#: parameter groups of SPEC section 10 -> the Aircraft fields they scale (one draw per group)
STRUCTURAL_GROUPS = {
    "Ms": ("Ms",), "Ip": ("Ip",), "Ir": ("Ir",),
    "Kn": ("Kn",), "Kmain": ("Kr", "Kl"), "Cn": ("Cn",), "Cmain": ("Cr", "Cl"),
    "kn": ("kn",), "kmain": ("kr", "kl"), "cn": ("cn",), "cmain": ("cr", "cl"),
}
ALL = "all"
ROUGHNESS = "roughness"
#: the cases of the study, in table order
GROUPS = (*STRUCTURAL_GROUPS, ALL)
RESPONSES = BATCH_RESPONSES
DEFAULT_SAMPLES = 1000
DEFAULT_COV = 0.05
DEFAULT_TRUNCATION = 4.0
#: samples per job of the full-solve cases: fixed, so results never depend on the number of workers
BLOCK = 125
#: how a sample's struts are linearised (SPEC section 10): "fixed" scales Table 2's equivalent K and C (the
#: paper's method, the default: SPEC section 10 varies "the Table 2 value", and it is what the paper's
#: Fig. 9 numbers are); "per-sample" scales the nonlinear strut laws (k1, k2, k3 with K, Cc, Ce with C, as
#: the nonlinear study does) and re-linearises every sample at its own response (SPEC section 7), so that
#: the PEM study follows the nonlinear gear
LINEARISATIONS = ("fixed", "per-sample")
DEFAULT_LINEARISATION = "fixed"
#: confidence level of the CoV intervals (:func:`cov_interval`)
INTERVAL_LEVEL = 0.95
#: fewest samples per group for which a CoV interval is drawn or printed. The interval itself is valid at
#: any N >= 2, but for a small CoV its 95 % bounds are about ``K sqrt((N-1)/chi2)``: they span a factor
#: sqrt(chi2_0.975/chi2_0.025) = 2.65 at N = 10, more than 2.8 below it (4.8 at N = 5, 72 at N = 2: a CoV
#: of 0.136 from 2 samples has the interval 0.06-4.3). A bar that long cannot rank the groups (the point of
#: the study), and the normality the interval rests on cannot be checked on fewer values.
MIN_INTERVAL_SAMPLES = 10


# --------------------------------------------------------------------------------------------- sampling
def truncated_normal(rng: np.random.Generator, n: int, truncation: float = DEFAULT_TRUNCATION) -> np.ndarray:
    """n standard normal draws truncated to [-truncation, truncation], by the inverse CDF.

    One uniform per draw (no rejection), so the stream used does not depend on the values drawn.
    """
    if not np.isfinite(truncation) or truncation <= 0:
        raise InputError(f"truncation must be a positive number of sigmas, got {truncation!r}")
    lo = scipy.special.ndtr(-truncation)
    return scipy.special.ndtri(rng.uniform(lo, 1.0 - lo, n))


def check_cov(cov: float, truncation: float = DEFAULT_TRUNCATION) -> None:
    """Raise ValueError unless every factor ``1 + cov z``, ``|z| <= truncation``, is positive.

    That needs ``0 <= cov`` and ``cov * truncation < 1`` (cov < 0.25 at the default 4 sigma: cov = 0.5
    would give factors down to -1).
    """
    if not np.isfinite(truncation) or truncation <= 0:
        raise InputError(f"truncation must be a positive number of sigmas, got {truncation!r}")
    if not np.isfinite(cov) or cov < 0:
        raise InputError(f"coefficient of variation must be >= 0, got {cov!r}")
    if cov * truncation >= 1.0:
        raise InputError(f"coefficient of variation {cov:g} is too large for draws truncated at "
                         f"{truncation:g} sigma: factors 1 + cov z reach {1.0 - cov * truncation:g} <= 0; "
                         f"it must be < {1.0 / truncation:g}")


def case_rng(seed: int, case_index: int) -> np.random.Generator:
    """Generator of one case: its stream depends only on (seed, case index), not on the other cases."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(case_index,)))


def roughness_ranges(pavement: str) -> dict:
    """The (min, max) ranges of a preset's roughness parameters (SPEC section 6)."""
    try:
        return PRESET_RANGES[pavement]
    except KeyError:
        raise InputError(f"random roughness needs a preset with ranges; valid: {', '.join(PRESET_RANGES)}; "
                         f"got {pavement!r}") from None


def draw_roughness(rng: np.random.Generator, n: int, pavement: str, params=None) -> dict:
    """Roughness parameters drawn uniformly and independently within PRESET_RANGES [published units].

    ``params`` restricts the draws to some parameters (the others keep the preset's typical value).
    """
    ranges = roughness_ranges(pavement)
    typical = get_preset(pavement).params
    names = tuple(ranges) if params is None else tuple(params)
    unknown = [k for k in names if k not in ranges]
    if unknown:
        raise InputError(f"unknown roughness parameter {unknown[0]!r} of {pavement}; valid: {', '.join(ranges)}")
    out = {}
    for k in ranges:  # fixed order: the stream does not depend on ``params``
        lo, hi = ranges[k]
        u = rng.uniform(lo, hi, n)
        out[k] = u if k in names else np.full(n, float(typical[k]))
    return out


def roughness_model(pavement: str, values: dict):
    """The preset's PSD model with some parameters replaced."""
    return dataclasses.replace(get_preset(pavement), **values)


def draw_design(seed: int, n: int, cov: float = DEFAULT_COV, truncation: float = DEFAULT_TRUNCATION,
                cases=GROUPS, roughness_pavement: str | None = None, roughness_params=None) -> dict:
    """Multipliers ``1 + cov z`` of every case: ``{case: {group: (n,)}}``, plus roughness draws.

    A structural group alone uses the stream of its index in GROUPS; ``all`` draws its groups one after the
    other in GROUPS order from its own stream; ``roughness`` has its own stream. With a roughness pavement,
    ``design["roughness_values"][case]`` holds the drawn parameters of the ``roughness`` and ``all`` cases.
    """
    check_cov(cov, truncation)
    if n < 2:
        raise InputError(f"a Monte Carlo study needs at least 2 samples, got {n}")
    design = {"factors": {}, "roughness_values": {}}
    for case in cases:
        if case in STRUCTURAL_GROUPS:
            rng = case_rng(seed, GROUPS.index(case))
            design["factors"][case] = {case: 1.0 + cov * truncated_normal(rng, n, truncation)}
        elif case == ALL:
            rng = case_rng(seed, GROUPS.index(ALL))
            design["factors"][case] = {g: 1.0 + cov * truncated_normal(rng, n, truncation)
                                       for g in STRUCTURAL_GROUPS}
            if roughness_pavement is not None:
                design["roughness_values"][case] = draw_roughness(rng, n, roughness_pavement, roughness_params)
        elif case == ROUGHNESS:
            if roughness_pavement is None:
                raise InputError("the 'roughness' case needs a roughness pavement")
            rng = case_rng(seed, len(GROUPS))
            design["factors"][case] = {}
            design["roughness_values"][case] = draw_roughness(rng, n, roughness_pavement, roughness_params)
        else:
            raise InputError(f"unknown Monte Carlo case {case!r}; valid: {', '.join((*GROUPS, ROUGHNESS))}")
    return design


# ------------------------------------------------------------------------------------------- statistics
def sample_statistics(x, axis: int = 0) -> tuple:
    """Mean, standard deviation (ddof = 1) and their ratio (CoV) along ``axis``: ``(mean, std, cov)``.

    The data are shifted by their first value first, so equal values give a zero spread without rounding.
    """
    x = np.moveaxis(np.asarray(x, dtype=float), axis, 0)
    d = x - x[0]
    mean = x[0] + d.mean(axis=0)
    std = d.std(axis=0, ddof=1)
    return mean, std, std / mean


def coefficient_of_variation(x, axis: int = 0) -> np.ndarray:
    """std (ddof = 1) / mean along ``axis``; exactly 0 when all values are equal (:func:`sample_statistics`)."""
    return sample_statistics(x, axis)[2]


def cov_standard_error(x, axis: int = 0) -> np.ndarray:
    """Large-sample standard error of :func:`coefficient_of_variation` (delta method; :func:`cov_interval`
    for an interval valid at small N).

    ``Var(s/m) ~ [(mu4 - s^4)/(4 s^2 m^2) - mu3/m^3 + s^4/m^4] / N`` with the central moments mu3, mu4
    estimated from the data (zero when the data have no spread).
    """
    x = np.moveaxis(np.asarray(x, dtype=float), axis, 0)
    n = x.shape[0]
    d = x - x.mean(axis=0)
    m = x.mean(axis=0)
    s2 = (d**2).mean(axis=0)
    mu3 = (d**3).mean(axis=0)
    mu4 = (d**4).mean(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        var = (mu4 - s2**2) / (4 * s2 * m**2) - mu3 / m**3 + s2**2 / m**4
    return np.sqrt(np.where(s2 > 0, np.maximum(var, 0.0), 0.0) / n)


def cov_interval(x, axis: int = 0, level: float = INTERVAL_LEVEL) -> tuple:
    """Confidence interval ``(lo, hi)`` of :func:`coefficient_of_variation` along ``axis``, valid at small N.

    Vangel's modified McKay interval for the CoV ``K = s/m`` of N normal samples (nu = N - 1):
    ``bound(u) = K / sqrt(((u + 2)/N - 1) K^2 + u/nu)``, lo = bound(chi2_nu quantile (1 + level)/2),
    hi = bound(chi2_nu quantile (1 - level)/2); hi is inf (unbounded) where the root's argument is not
    positive. It rests on ``nu s^2/sigma^2 ~ chi2_nu`` (McKay's approximation of the distribution of K,
    corrected by Vangel), so it holds at every N >= 2, where the delta-method standard error
    (:func:`cov_standard_error`) does not: at N = 2 that one is K^2/(2 sqrt 2) whatever the data (0.0065
    for K = 0.136, whose interval here is 0.06-4.3). Why this form:
    the statistic is the CoV of N band variances, each a smooth function of normal parameter draws of CoV
    0.05 and so close to normal; a bootstrap has too few distinct resamples at N = 2-5 to cover at its
    level. Its coverage at N = 2-50 is measured in tests/test_montecarlo.py (normal and lognormal draws).
    Equal values (no spread) give [0, 0]; a non-positive mean gives nan.

    Parameters
    ----------
    x : array, samples along ``axis`` (N >= 2)
    level : confidence level (0.95)

    Returns
    -------
    (lo, hi) : arrays of the shape of ``coefficient_of_variation(x, axis)`` [-]

    References
    ----------
    McKay A.T. (1932), "Distribution of the coefficient of variation and the extended 't' distribution",
    J. R. Stat. Soc. 95(4), 695-698. Vangel M.G. (1996), "Confidence intervals for a normal coefficient of
    variation", The American Statistician 50(1), 21-26, eq. (3).
    """
    x = np.moveaxis(np.asarray(x, dtype=float), axis, 0)
    n = x.shape[0]
    if n < 2:
        raise InputError(f"a CoV interval needs at least 2 samples, got {n}")
    if not 0.0 < level < 1.0:
        raise InputError(f"confidence level must be in (0, 1), got {level!r}")
    mean, _, k = sample_statistics(x)
    nu = n - 1

    def bound(u):
        root = ((u + 2.0) / n - 1.0) * k * k + u / nu
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(root > 0, k / np.sqrt(np.where(root > 0, root, 1.0)), np.inf)

    lo = bound(scipy.stats.chi2.ppf(0.5 + level / 2, nu))
    hi = bound(scipy.stats.chi2.ppf(0.5 - level / 2, nu))
    bad = ~(mean > 0)
    return np.where(bad, np.nan, lo), np.where(bad, np.nan, hi)


def interval_warning(samples: int, what: str = "group") -> str | None:
    """The one warning line of a study with fewer than MIN_INTERVAL_SAMPLES samples a group, else None."""
    if samples >= MIN_INTERVAL_SAMPLES:
        return None
    return (f"N = {samples} samples a {what} is below the {MIN_INTERVAL_SAMPLES} a CoV interval needs: the "
            f"{100 * INTERVAL_LEVEL:g} % intervals (written beside the CoVs) span a factor of "
            f"{interval_span(samples):.2g} or more (hi/lo), so no error bars are drawn and the CoVs do not "
            "rank the groups")


def interval_span(samples: int, level: float = INTERVAL_LEVEL) -> float:
    """hi/lo of :func:`cov_interval` for a vanishing CoV at N samples: sqrt(chi2 quantiles' ratio)."""
    nu = samples - 1
    return float(np.sqrt(scipy.stats.chi2.ppf(0.5 + level / 2, nu) / scipy.stats.chi2.ppf(0.5 - level / 2, nu)))


def _json_table(cases, responses, a) -> dict:
    """``{case: {response: value}}`` with None for a non-finite value (an unbounded interval)."""
    return {c: {r: (float(a[i, j]) if np.isfinite(a[i, j]) else None) for j, r in enumerate(responses)}
            for i, c in enumerate(cases)}


def interval_summary(cases, responses, lo, hi, samples: int) -> dict:
    """The ``cov_interval`` entry of a study's summary: level, method, bounds (None: unbounded), warning."""
    return {"level": INTERVAL_LEVEL, "method": "Vangel (1996) modified McKay, normal samples",
            "lo": _json_table(cases, responses, lo), "hi": _json_table(cases, responses, hi),
            "min_samples": MIN_INTERVAL_SAMPLES, "warning": interval_warning(samples)}


# ---------------------------------------------------------------------------------------------- result
@dataclass(frozen=True)
class MonteCarloResult:
    """Result of the PEM Monte Carlo study (SPEC section 10).

    Attributes
    ----------
    cases : tuple of str
        Case names in table order (GROUPS, then ``roughness`` when drawn).
    responses : tuple of str
        CGA, PSA, NGDLC, MGDLC (MGDLC = right main gear).
    variance : ndarray (ncases, N, 4)
        Band variance of every sample [(m/s^2)^2 for CGA, PSA; - for the DLCs].
    mean_variance, std_variance : ndarray (ncases, 4)
        Sample mean and standard deviation (ddof = 1) of the variance.
    cov : ndarray (ncases, 4)
        Coefficient of variation std/mean of the variance [-].
    cov_stderr : ndarray (ncases, 4)
        Its large-sample standard error (:func:`cov_standard_error`) [-]; not valid at small N.
    cov_lo, cov_hi : ndarray (ncases, 4)
        Its INTERVAL_LEVEL confidence interval (:func:`cov_interval`, valid at every N) [-].
    nominal_variance : ndarray (4,)
        Variance of the nominal aircraft on the typical pavement.
    factors : dict case -> dict group -> ndarray (N,)
        Multipliers applied to the group's parameters.
    roughness_values : dict case -> dict parameter -> ndarray (N,)
        Drawn roughness parameters (``roughness`` and ``all`` cases with random roughness).
    settings : dict
        samples, seed, cov_input, truncation_sigma, speed_mps, pavement, coherence, band_hz, df_hz,
        random_roughness, linearisation.
    equivalent : dict case -> dict, empty unless ``linearisation == "per-sample"``
        Each sample's converged struts (:class:`psd_reference.statlin.BatchStatLinResult` fields K_eq,
        C_eq, mu, sx, su as (N, 3) arrays, gears n, r, l; iterations (N,)).
    """

    cases: tuple
    responses: tuple
    variance: np.ndarray
    mean_variance: np.ndarray
    std_variance: np.ndarray
    cov: np.ndarray
    cov_stderr: np.ndarray
    cov_lo: np.ndarray
    cov_hi: np.ndarray
    nominal_variance: np.ndarray
    factors: dict = field(repr=False)
    roughness_values: dict = field(repr=False)
    settings: dict = field(default_factory=dict)
    equivalent: dict = field(default_factory=dict, repr=False)

    def cov_table(self) -> dict:
        """``{case: {response: coefficient of variation}}`` as plain floats."""
        return {c: {r: float(self.cov[i, j]) for j, r in enumerate(self.responses)}
                for i, c in enumerate(self.cases)}

    def summary(self) -> dict:
        """The machine-readable summary (what ``taxisim mc`` writes to mc.json)."""
        def table(a):
            return {c: {r: float(a[i, j]) for j, r in enumerate(self.responses)} for i, c in enumerate(self.cases)}
        return {**self.settings, "cov": self.cov_table(),
                "cov_interval": interval_summary(self.cases, self.responses, self.cov_lo, self.cov_hi,
                                                 self.variance.shape[1]),
                "mean_variance": table(self.mean_variance),
                "nominal_variance": {r: float(v) for r, v in zip(self.responses, self.nominal_variance)}}


# ------------------------------------------------------------------------------------ the fast one-at-a-time
def _c_of_w(kind: str, w: np.ndarray) -> np.ndarray:
    """Frequency factor of a parameter in the dynamic stiffness: mass -w^2, stiffness 1, damping i w."""
    if kind == "mass":
        return (-(w * w)).astype(complex)
    if kind == "stiffness":
        return np.ones_like(w, dtype=complex)
    return 1j * w


def group_update(ac: Aircraft, group: str):
    """The rank-r update of one group: (U (6, r), V (6, r), H (3, r), kind).

    ``D(t) = D0 + t c(w) U V^T`` and ``B(t) = B0 + t c(w) U H^T`` for a relative deviation t of every
    parameter of the group (SPEC section 2 matrices).
    """
    fields = STRUCTURAL_GROUPS[group]
    g = attachment_vectors(ac)
    U = np.zeros((6, len(fields)))
    V = np.zeros((6, len(fields)))
    H = np.zeros((3, len(fields)))
    kind = None
    for col, name in enumerate(fields):
        p0 = float(getattr(ac, name))
        if name in ("Ms", "Ip", "Ir"):
            kind, dof = "mass", ("Ms", "Ip", "Ir").index(name)
            U[dof, col], V[dof, col] = p0, 1.0
        elif name[0] in "KC":
            kind = "stiffness" if name[0] == "K" else "damping"
            gi = g["nrl".index(name[1])]
            U[:, col], V[:, col] = p0 * gi, gi
        else:  # tyre: the wheel DOF and the input column of the same gear
            kind = "stiffness" if name[0] == "k" else "damping"
            j = "nrl".index(name[1])
            U[3 + j, col], V[3 + j, col], H[j, col] = p0, 1.0, 1.0
    return U, V, H, kind


def _static_nose_main(Ms, ac):
    Wn = G * (Ms * ac.e / (ac.d + ac.e) + ac.mn)
    Wr = G * (Ms * ac.d / (ac.d + ac.e) * ac.a / (ac.a + ac.b) + ac.mr)
    return Wn, Wr


def _output_rows(ac):
    """Base output rows: response_i = tau_i(f) * (L_i q + O_i X) (SPEC section 3)."""
    O = np.zeros((4, 6))
    L = np.zeros((4, 3))
    O[0, 0] = 1.0                      # CGA (times -w^2)
    O[1, 0], O[1, 1] = 1.0, ac.xp      # PSA (times -w^2)
    L[2, 0], O[2, 3] = 1.0, -1.0       # nose tyre compression (times (kn + i w cn)/Wn)
    L[3, 1], O[3, 4] = 1.0, -1.0       # right tyre compression (times (kr + i w cr)/Wr)
    return O, L


def group_coefficients(ac: Aircraft, group: str, freq, P) -> dict:
    """Per-frequency coefficients of the PSD of one group as a function of the sample's deviation t.

    With ``lambda1 = tc/det`` and ``lambda2 = tc lambda1`` the (unweighted, unfactored) PSD of output i is
    ``A - 2 Re(l1 Bu) - 2 Re(l2 Bv) + |l1|^2 Cuu + |l2|^2 Cvv + 2 Re(conj(l1) l2 Cuv)`` (module docstring).
    Arrays have shape (4, nfreq); ``gamma`` is (nfreq, r, r).
    """
    freq = np.asarray(freq, dtype=float)
    w = 2.0 * np.pi * freq
    s = system_matrices(ac)
    D0 = s.K[None] - (w * w)[:, None, None] * s.M[None] + 1j * w[:, None, None] * s.C[None]
    B0 = s.Kt[None] + 1j * w[:, None, None] * s.Ct[None]
    U, V, H, kind = group_update(ac, group)
    r = U.shape[1]
    Z = np.linalg.solve(D0, np.concatenate([B0, np.broadcast_to(U, (w.size, 6, r))], axis=-1))
    Y0, F = Z[..., :3], Z[..., 3:]
    gam = V.T @ F                                    # (nf, r, r)
    delta = V.T @ Y0 - H.T                           # (nf, r, 3)
    O, L = _output_rows(ac)
    a = L[None] + O @ Y0                             # (nf, 4, 3)
    b = O @ F                                        # (nf, 4, r)
    aP = a @ P                                       # (nf, 4, 3)
    dP = delta @ P                                   # (nf, r, 3)
    u = b @ dP                                       # (nf, 4, 3)
    out = {"kind": kind, "r": r, "c": _c_of_w(kind, w), "gamma": gam,
           "A": (aP.real**2 + aP.imag**2).sum(-1).T,
           "Bu": (aP.conj() * u).sum(-1).T, "Cuu": (u.real**2 + u.imag**2).sum(-1).T}
    if r == 2:
        g11, g12, g21, g22 = gam[:, 0, 0], gam[:, 0, 1], gam[:, 1, 0], gam[:, 1, 1]
        adj0 = np.stack([np.stack([g22, -g12], -1), np.stack([-g21, g11], -1)], -2)
        v = b @ adj0 @ dP
        out.update(Bv=(aP.conj() * v).sum(-1).T, Cvv=(v.real**2 + v.imag**2).sum(-1).T,
                   Cuv=(u.conj() * v).sum(-1).T)
    return out


def _one_at_a_time_variances(ac: Aircraft, group: str, t: np.ndarray, freq, P, chunk: int = 16):
    """Band variances (N, 4) of a one-at-a-time group for relative deviations t (N,)."""
    freq = np.asarray(freq, dtype=float)
    w = 2.0 * np.pi * freq
    co = group_coefficients(ac, group, freq, P)
    wts = trapezoid_weights(freq)
    tn0 = ac.kn + 1j * w * ac.cn
    tr0 = ac.kr + 1j * w * ac.cr
    Wn0, Wr0 = _static_nose_main(ac.Ms, ac)
    # fixed real factor of every output's PSD times the trapezoid weights, (4, nf)
    fac = np.stack([w**4, w**4, np.abs(tn0) ** 2 / Wn0**2, np.abs(tr0) ** 2 / Wr0**2]) * wts
    A = (co["A"] * fac).sum(-1)  # the nominal variances
    c = co["c"]
    gam = co["gamma"]
    # real coefficient rows (sign included), so that each term is a plain contraction over frequency:
    # -2 Re(l B) = -2 l.real B.real + 2 l.imag B.imag, 2 Re(x Cuv) = 2 x.real Cuv.real - 2 x.imag Cuv.imag
    terms = [("Cuu", "real", 1.0), ("Bu", "real", -2.0), ("Bu", "imag", 2.0)]
    if co["r"] == 2:
        terms += [("Cvv", "real", 1.0), ("Bv", "real", -2.0), ("Bv", "imag", 2.0),
                  ("Cuv", "real", 2.0), ("Cuv", "imag", -2.0)]
    coef = [np.ascontiguousarray(getattr(co[k] * fac, part) * sign) for k, part, sign in terms]
    # a tyre group also scales the tyre-force factor of its own DLC: |t0 + t c p0|^2 / |t0|^2
    row = None
    fields = STRUCTURAL_GROUPS[group]
    if fields[0][0] in "kc":
        row = 2 if fields[0][1] == "n" else 3
        t0 = tn0 if row == 2 else tr0
        cp = c * float(getattr(ac, fields[0][0] + ("n" if row == 2 else "r")))
        coef_row = [c_[row] for c_ in coef]
        A_row = co["A"][row] * fac[row]
    t = np.asarray(t, dtype=float)
    out = np.empty((t.size, 4))
    for s0 in range(0, t.size, chunk):
        ts = t[s0:s0 + chunk, None]
        tc = ts * c                                          # (nc, nf)
        if co["r"] == 1:
            det = 1.0 + tc * gam[:, 0, 0]
        else:
            det = (1.0 + tc * gam[:, 0, 0]) * (1.0 + tc * gam[:, 1, 1]) - tc * tc * gam[:, 0, 1] * gam[:, 1, 0]
        l1 = tc / det
        feats = [l1.real**2 + l1.imag**2, np.ascontiguousarray(l1.real), np.ascontiguousarray(l1.imag)]
        if co["r"] == 2:
            l2 = l1 * tc
            x = l1.conj() * l2                                # conj(l1) l2
            feats += [l2.real**2 + l2.imag**2, np.ascontiguousarray(l2.real), np.ascontiguousarray(l2.imag),
                      np.ascontiguousarray(x.real), np.ascontiguousarray(x.imag)]
        # the change from the nominal variance, then the nominal part (so t = 0 gives A exactly)
        dvar = sum(np.einsum("sf,if->si", f_, c_) for f_, c_ in zip(feats, coef))
        out[s0:s0 + chunk] = A + dvar
        if row is not None:
            ratio = np.abs(t0 + ts * cp) ** 2 / np.abs(t0) ** 2       # (nc, nf)
            psd_row = A_row + sum(f_ * c_ for f_, c_ in zip(feats, coef_row))
            out[s0:s0 + chunk, row] = np.einsum("sf,sf->s", psd_row, ratio)
    if group == "Ms":  # the DLCs are normalised by the sample's own static loads
        Wn, Wr = _static_nose_main(ac.Ms * (1.0 + t), ac)
        out[:, 2] *= (Wn0 / Wn) ** 2
        out[:, 3] *= (Wr0 / Wr) ** 2
    return out


# -------------------------------------------------------------------------------------------- the study
def _scaled_table(ac: Aircraft, factors: dict, n: int) -> dict:
    arrays = {}
    for g, f in factors.items():
        for name in STRUCTURAL_GROUPS[g]:
            arrays[name] = float(getattr(ac, name)) * f
    return sample_table(ac, n, **arrays)


_CONTEXT: dict = {}


def _set_context(ctx: dict) -> None:
    """Pool initializer: the study's shared inputs (aircraft, grid, pseudo-excitations, draws)."""
    _CONTEXT.clear()
    _CONTEXT.update(ctx)


def _run_job(job):
    """One job of the study (module level, so a process pool can run it): (key, start, variances)."""
    ctx = _CONTEXT
    case, start, stop = job
    ac, freq = ctx["ac"], ctx["freq"]
    factors = ctx["design"]["factors"][case]
    rvals = ctx["design"]["roughness_values"].get(case)
    geo = (ac.a, ac.b, ac.d, ac.e, ac.xp)
    if ctx.get("linearisation") == "per-sample":
        sub = {g: f[start:stop] for g, f in factors.items()}
        res = _relinearised(ac, ctx["laws"], sub, stop - start, geo, freq, ctx["P"])
        return case, start, (res.variance, {k: getattr(res, k) for k in EQUIVALENT_FIELDS})
    if case in STRUCTURAL_GROUPS:
        return case, start, _one_at_a_time_variances(ac, case, factors[case][start:stop] - 1.0, freq, ctx["P"])
    sub = {g: f[start:stop] for g, f in factors.items()}
    table = _scaled_table(ac, sub, stop - start)
    if rvals is None:
        return case, start, batch_variances(table, geo, freq, ctx["P"], chunk=2)
    out = np.empty((stop - start, 4))
    for i in range(stop - start):
        model = roughness_model(ctx["pavement"], {k: float(v[start + i]) for k, v in rvals.items()})
        S = input_csd(ac, model, freq, ctx["speed"], ctx["coherence"])
        if not factors:  # structure at nominal: T S T^H with the nominal rows
            T = ctx["rows"]
            out[i] = np.einsum("fij,fjk,fik,f->i", T, S, T.conj(), ctx["wts"]).real
        else:
            P = pseudo_excitations(S, "cholesky")
            one = {k: v[i:i + 1] for k, v in table.items()}
            out[i] = batch_variances(one, geo, freq, P, chunk=1)[0]
    return case, start, out


EQUIVALENT_FIELDS = ("K_eq", "C_eq", "mu", "sx", "su", "iterations")


def sample_laws(laws, factors: dict, n: int) -> tuple:
    """Each sample's strut laws (gears n, r, l; N each) scaled like the nonlinear study scales them: a draw
    of Kn (Kmain) multiplies the nose (main) law's stiffness fields, a draw of Cn (Cmain) its damping
    fields (:meth:`~psd_reference.laws.StrutLaw.scaled`; :func:`mbs.studies.montecarlo.scaled_gear_laws`)."""
    ones = np.ones(n)
    out = []
    for gear, law in zip("nrl", laws):
        fk = factors.get("Kn" if gear == "n" else "Kmain", ones)
        fc = factors.get("Cn" if gear == "n" else "Cmain", ones)
        out.append([law.scaled(float(a), float(b)) for a, b in zip(fk, fc)])
    return tuple(out)


def _relinearised(ac: Aircraft, laws, factors: dict, n: int, geo, freq, P):
    """Per-sample linearisation of one block (:func:`psd_reference.statlin.batch_statistical_linearisation`):
    the sample table scales every non-strut group's parameters (the strut K, C only start the iteration),
    the laws are scaled by the strut groups' draws, the strut preloads follow each sample's masses."""
    from .statlin import batch_statistical_linearisation

    table = _scaled_table(ac, factors, n)
    W = np.stack(tripod_loads(table["Ms"], table["mn"], table["mr"], table["ml"], ac.a, ac.b, ac.d, ac.e), 1)
    preload = W - G * np.stack([table["mn"], table["mr"], table["ml"]], 1)
    return batch_statistical_linearisation(table, geo, sample_laws(laws, factors, n), freq, P, preload)


def factor_variances(ac: Aircraft, factors: dict, linearisation: str = DEFAULT_LINEARISATION,
                     speed: float = REFERENCE_SPEED_MPS, pavement: str = DEFAULT_PRESET, coherence: str = "isotropic",
                     band=DEFAULT_BAND_HZ, df: float = DEFAULT_DF_HZ, laws=None) -> np.ndarray:
    """PEM band variances (N, 4) of CGA, PSA, NGDLC, MGDLC for given draws ``{group: multipliers (N,)}``.

    The draws of another study (e.g. a nonlinear study's samples, :mod:`mbs.studies.montecarlo`) evaluated
    by the PEM with either linearisation (:func:`monte_carlo_study`), so that the two are compared sample
    by sample, without the sampling scatter of separate draws. ``laws``: the strut laws (n, r, l) of a
    per-sample linearisation when already resolved (default :func:`check_linearisation`).
    """
    n = len(next(iter(factors.values())))
    laws = check_linearisation(linearisation, ac) if laws is None or linearisation == "fixed" else tuple(laws)
    freq = frequency_grid(band, df)
    P = pseudo_excitations(input_csd(ac, get_preset(pavement), freq, speed, coherence), "cholesky")
    geo = (ac.a, ac.b, ac.d, ac.e, ac.xp)
    factors = {g: np.asarray(f, dtype=float) for g, f in factors.items()}
    if linearisation == "per-sample":
        return _relinearised(ac, laws, factors, n, geo, freq, P).variance
    return batch_variances(_scaled_table(ac, factors, n), geo, freq, P, chunk=2)


def check_linearisation(linearisation: str, ac: Aircraft, random_roughness: bool = False) -> tuple:
    """The strut laws (n, r, l) a ``per-sample`` study linearises (``()`` for ``fixed``), after checking that
    it can: a known mode, tyre laws whose linearisation is the [tyre] k, c, no random roughness. The laws
    are those a nonlinear run uses (:func:`psd_reference.statlin.resolve_gear_laws`: the file's, or
    recalibrated when missing or stale).
    """
    if linearisation not in LINEARISATIONS:
        raise InputError(f"unknown linearisation {linearisation!r}; valid: {', '.join(LINEARISATIONS)}")
    if linearisation == "fixed":
        return ()
    from . import laws as law_registry

    if random_roughness:
        raise InputError("per-sample linearisation is not available with random roughness (each sample would "
                         "need its own input factorisation); use the fixed linearisation")
    from .statlin import resolve_gear_laws

    # the laws a nonlinear run of ``ac`` uses (the file's, or recalibrated if stale or missing; SPEC section 5)
    laws = tuple(resolve_gear_laws(ac).laws)
    for tyre, k, c in zip(law_registry.tyre_laws(ac), ac.tyre_stiffness, ac.tyre_damping):
        if not tyre.STATISTICS_FREE or tuple(tyre.expectations(0.0, 0.0, 0.0)[:2]) != (k, c):
            raise InputError(f"per-sample linearisation supports tyre laws whose linearisation is the [tyre] "
                             f"k, c (the point tyre); tyre law {tyre.name!r} is not one")
    return laws


def _nominal_rows(ac: Aircraft, freq):
    """Output rows T (nf, 4, 3) of the nominal aircraft (with the DLC and acceleration factors)."""
    w = 2.0 * np.pi * np.asarray(freq, dtype=float)
    s = system_matrices(ac)
    D0 = s.K[None] - (w * w)[:, None, None] * s.M[None] + 1j * w[:, None, None] * s.C[None]
    Y0 = np.linalg.solve(D0, s.Kt[None] + 1j * w[:, None, None] * s.Ct[None])
    O, L = _output_rows(ac)
    a = L[None] + O @ Y0
    Wn0, Wr0 = _static_nose_main(ac.Ms, ac)
    tau = np.stack([-w * w, -w * w, (ac.kn + 1j * w * ac.cn) / Wn0, (ac.kr + 1j * w * ac.cr) / Wr0], -1)
    return a * tau[:, :, None]


def monte_carlo_study(ac: Aircraft, samples: int = DEFAULT_SAMPLES, seed: int = 0, cov: float = DEFAULT_COV,
                      truncation: float = DEFAULT_TRUNCATION, speed: float = REFERENCE_SPEED_MPS,
                      pavement: str = DEFAULT_PRESET, coherence: str = "isotropic", band=DEFAULT_BAND_HZ,
                      df: float = DEFAULT_DF_HZ, random_roughness: bool = False, roughness_params=None,
                      cases=None, workers: int = 1, progress=None,
                      linearisation: str = DEFAULT_LINEARISATION) -> MonteCarloResult:
    """The PEM Monte Carlo study of SPEC section 10.

    Parameters
    ----------
    ac : Aircraft
        Nominal parameter set (Table 2 values by default).
    samples : int
        N per case.
    seed : int
        Seed of every draw (streams per case from ``numpy.random.SeedSequence(seed, spawn_key=(case,))``).
    cov : float
        Coefficient of variation of every structural parameter [-] (0.05).
    truncation : float
        Truncation of the normal draws [sigma] (4).
    speed : float
        Ground speed [m/s] (100 km/h).
    pavement : str
        Roughness preset (default asphalt-china, typical values).
    coherence : {"isotropic", "full", "independent"}
    band, df : frequency band [Hz] and step [Hz] of the variances (0.1-30 Hz, 0.01 Hz).
    random_roughness : bool
        Add the ``roughness`` case and draw the roughness in the ``all`` case too: each parameter
        uniform and independent within PRESET_RANGES[pavement].
    roughness_params : sequence of str, optional
        Draw only these roughness parameters (the others stay typical).
    cases : sequence of str, optional
        Subset of the cases (default: GROUPS, plus ``roughness`` with random roughness).
    workers : int
        Processes (fork) over the study's jobs; the jobs and so the results do not depend on it.
    progress : callable(int), optional
        Called with the number of samples each finished job covered.
    linearisation : {"fixed", "per-sample"}
        ``fixed`` (default, the paper's method): the struts are Table 2's K, C scaled by the draws.
        ``per-sample``: the aircraft's nonlinear strut laws are scaled by the draws (as the nonlinear study
        scales them) and every sample is statistically linearised at its own response (SPEC section 7;
        :func:`psd_reference.statlin.batch_statistical_linearisation`), so that e.g. a larger damper
        coefficient gives a smaller stroke rate and an equivalent damping that grows less than the draw
        (d ln C_eq / d ln Cc = 0.67 at the B737 nominal). About 4 PEM passes a sample instead of one.

    Returns
    -------
    MonteCarloResult
    """
    if samples < 2:
        raise InputError(f"a Monte Carlo study needs at least 2 samples, got {samples}")
    if workers < 1:
        raise InputError(f"workers must be >= 1, got {workers}")
    if cases is None:
        cases = (*GROUPS, ROUGHNESS) if random_roughness else GROUPS
    cases = tuple(cases)
    if random_roughness:
        roughness_ranges(pavement)
    laws = check_linearisation(linearisation, ac, random_roughness or ROUGHNESS in cases)
    per_sample = linearisation == "per-sample"
    freq = frequency_grid(band, df)
    road = get_preset(pavement)
    design = draw_design(seed, samples, cov, truncation, cases, pavement if random_roughness else None,
                         roughness_params)
    S = input_csd(ac, road, freq, speed, coherence)
    P = pseudo_excitations(S, "cholesky")
    wts = trapezoid_weights(freq)
    rows = _nominal_rows(ac, freq)
    nominal = np.einsum("fij,fjk,fik,f->i", rows, S, rows.conj(), wts).real
    ctx = {"ac": ac, "freq": freq, "P": P, "design": design, "pavement": pavement, "speed": float(speed),
           "coherence": coherence, "rows": rows, "wts": wts, "linearisation": linearisation, "laws": laws}
    jobs = []
    for case in cases:
        if case in STRUCTURAL_GROUPS and not per_sample:
            jobs.append((case, 0, samples))
        else:
            jobs.extend((case, s, min(s + BLOCK, samples)) for s in range(0, samples, BLOCK))
    jobs.sort(key=lambda j: j[0] in STRUCTURAL_GROUPS)  # the long jobs first
    variance = {c: np.empty((samples, 4)) for c in cases}
    equivalent = {c: {} for c in cases} if per_sample else {}

    def store(case, start, v):
        if per_sample:
            v, eq = v
            for k, a in eq.items():
                equivalent[case].setdefault(k, np.empty((samples, *a.shape[1:]), dtype=a.dtype))
                equivalent[case][k][start:start + len(a)] = a
        variance[case][start:start + len(v)] = v
        if progress:
            progress(len(v))

    _set_context(ctx)
    try:
        # fork shares the context for free; elsewhere the initializer sends it once per worker; workers end
        # with this process: an interrupt kills them instead of waiting (SPEC section 14)
        for case, start, v in pool_map(_run_job, jobs, workers=workers, mp_context="fork",
                                       initializer=None if workers == 1 else _set_context, initargs=(ctx,)):
            store(case, start, v)
    finally:
        _CONTEXT.clear()
    var = np.stack([variance[c] for c in cases])
    mean, std, cov_out = sample_statistics(var, axis=1)
    settings = {"samples": int(samples), "seed": int(seed), "cov_input": float(cov),
                "truncation_sigma": float(truncation), "speed_mps": float(speed), "pavement": pavement,
                "coherence": coherence, "band_hz": [float(band[0]), float(band[1])], "df_hz": float(df),
                "random_roughness": bool(random_roughness), "linearisation": linearisation,
                "roughness_distribution": "uniform within PRESET_RANGES, independent" if random_roughness
                else None}
    return MonteCarloResult(cases=cases, responses=RESPONSES, variance=var, mean_variance=mean,
                            std_variance=std, cov=cov_out,
                            cov_stderr=np.stack([cov_standard_error(v) for v in var]),
                            nominal_variance=nominal, factors=design["factors"],
                            cov_lo=cov_interval(var, axis=1)[0], cov_hi=cov_interval(var, axis=1)[1],
                            roughness_values=design["roughness_values"], settings=settings, equivalent=equivalent)
