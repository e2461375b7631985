"""Fast PEM band variances of CGA, PSA, NGDLC, MGDLC for many parameter sets at once.

The same mathematics as :func:`psd_reference.linear_model.frf_condensed` and
:func:`psd_reference.pem.pem_psd` (tested against them), written for throughput: every matrix entry is
its own (samples, nfreq) array ("structure of arrays"), samples are processed in cache-sized chunks, and
the chunks run on a thread pool (numpy releases the GIL in elementwise work).

References
----------
SPEC.md sections 2, 3, 8 and 10.
"""
from __future__ import annotations

import numpy as np

from profiles.errors import InputError

from .aircraft import tripod_loads
from .linear_model import symmetric3_inverse
from .pem import DEFAULT_BAND_HZ, DEFAULT_DF_HZ, frequency_grid, input_csd, pseudo_excitations

BATCH_RESPONSES = ("CGA", "PSA", "NGDLC", "MGDLC")
#: parameters that may vary per sample (arrays of shape (N,)); the rest are scalars
SAMPLE_FIELDS = ("Ms", "Ip", "Ir", "mn", "mr", "ml", "Kn", "Kr", "Kl", "Cn", "Cr", "Cl",
                 "kn", "kr", "kl", "cn", "cr", "cl")


def trapezoid_weights(freq) -> np.ndarray:
    """Weights w with ``sum(w * y) == numpy.trapezoid(y, freq)``."""
    freq = np.asarray(freq, dtype=float)
    d = np.diff(freq)
    w = np.zeros_like(freq)
    w[:-1] += d / 2
    w[1:] += d / 2
    return w


def sample_table(ac, n: int = 1, **arrays) -> dict:
    """Per-sample parameter arrays (length n) from an Aircraft, with some fields replaced by arrays."""
    out = {k: np.full(n, float(getattr(ac, k))) for k in SAMPLE_FIELDS}
    for k, v in arrays.items():
        if k not in SAMPLE_FIELDS:
            raise KeyError(f"{k!r} cannot vary per sample; valid: {', '.join(SAMPLE_FIELDS)}")
        out[k] = np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
    return out


def _chunk_variances(par: dict, geo: tuple, w: np.ndarray, P: np.ndarray, wts: np.ndarray,
                     strut: bool = False) -> np.ndarray:
    """Variances (chunk, 4) for one chunk of samples; ``par`` values have shape (chunk, 1).

    With ``strut``, (chunk, 10): then the band variances of the strut strokes ``x_i = z_i - u_i`` [m^2] and of
    their rates [m^2/s^2] (n, r, l; SPEC section 1): what the statistical linearisation needs (section 7).
    The stroke of gear i under its attachment displacement u_i and ground input q_i is
    ``x_i = (R_i - 1) u_i + T_i q_i / (S_i + T_i - w^2 m_i)`` (the wheel's equation of section 2).

    Works pseudo-excitation first: for each column p_k of P the wheel forces are combined before the body
    solve, so every response is computed once per pseudo-excitation rather than once per input. Real
    factors of a response (w^4 of an acceleration, |T_i|^2/W_i^2 of a DLC) multiply its PSD afterwards.
    P is lower triangular (Cholesky), so p_k has no entries above k.
    """
    a, b, d, e, xp = geo
    w2 = w * w
    iw = 1j * w
    R, Q, E, Z, T, G = [], [], [], [], [], []
    for g, m in zip("nrl", (par["mn"], par["mr"], par["ml"])):
        S = par[f"K{g}"] + iw * par[f"C{g}"]
        Tg = par[f"k{g}"] + iw * par[f"c{g}"]
        wm = w2 * m
        invD = 1.0 / (S + Tg - wm)
        Rg = S * invD  # wheel displacement per unit strut-attachment displacement
        R.append(Rg)
        Q.append((S - wm) * invD)  # tyre compression per unit ground input (attachment fixed)
        E.append(Tg * Rg)  # strut force per unit ground input
        Z.append(Rg * (Tg - wm))  # body-side impedance of the gear
        T.append(Tg)
        G.append(Tg * invD)  # stroke per unit ground input (attachment fixed)
    zrl = Z[1] + Z[2]
    A00 = Z[0] + zrl - w2 * par["Ms"]
    A01 = d * Z[0] - e * zrl
    A02 = b * Z[1] - a * Z[2]
    A11 = d * d * Z[0] + e * e * zrl - w2 * par["Ip"]
    A12 = -e * A02
    A22 = b * b * Z[1] + a * a * Z[2] - w2 * par["Ir"]
    c00, c01, c02, c11, c12, c22 = symmetric3_inverse(A00, A01, A02, A11, A12, A22)  # A^-1
    psd = [np.zeros(c00.shape, dtype=float) for _ in range(7 if strut else 4)]
    for k in range(3):
        g = [None if j < k else E[j] * P[:, j, k] for j in range(3)]
        gn = g[0] if k == 0 else 0.0
        gr, gl = g[1] if k <= 1 else 0.0, g[2]
        F0 = gn + gr + gl
        F1 = d * gn - e * (gr + gl)
        F2 = b * gr - a * gl
        zs = c00 * F0 + c01 * F1 + c02 * F2
        th = c01 * F0 + c11 * F1 + c12 * F2
        ph = c02 * F0 + c12 * F1 + c22 * F2
        u_n = zs + d * th
        u_r = zs - e * th + b * ph
        rel_n = -R[0] * u_n if k > 0 else P[:, 0, 0] * Q[0] - R[0] * u_n
        rel_r = -R[1] * u_r if k > 1 else P[:, 1, k] * Q[1] - R[1] * u_r
        for i, y in enumerate((zs, zs + xp * th, rel_n, rel_r)):
            psd[i] += y.real**2
            psd[i] += y.imag**2
        if strut:
            u_l = zs - e * th - a * ph
            for i, (u_g, j) in enumerate(((u_n, 0), (u_r, 1), (u_l, 2))):
                x = (R[j] - 1.0) * u_g
                if j >= k:
                    x = x + G[j] * P[:, j, k]
                psd[4 + i] += x.real**2
                psd[4 + i] += x.imag**2
    W_n, W_r, _ = tripod_loads(par["Ms"], par["mn"], par["mr"], par["ml"], a, b, d, e)
    w4 = w2 * w2
    out = np.empty((c00.shape[0], 10 if strut else 4))
    # row sums (not BLAS matrix products) so a sample's result does not depend on the chunking
    out[:, 0] = (psd[0] * (w4 * wts)).sum(axis=1)
    out[:, 1] = (psd[1] * (w4 * wts)).sum(axis=1)
    out[:, 2] = (psd[2] * (T[0].real**2 + T[0].imag**2) * wts).sum(axis=1) / W_n[:, 0] ** 2
    out[:, 3] = (psd[3] * (T[1].real**2 + T[1].imag**2) * wts).sum(axis=1) / W_r[:, 0] ** 2
    if strut:
        for i in range(3):
            out[:, 4 + i] = (psd[4 + i] * wts).sum(axis=1)
            out[:, 7 + i] = (psd[4 + i] * (w2 * wts)).sum(axis=1)
    return out


def batch_variances(samples: dict, geometry, freq, P, chunk: int = 2, workers: int = 1,
                    strut: bool = False) -> np.ndarray:
    """Band variances of CGA, PSA, NGDLC, MGDLC for N parameter sets under one input (pseudo-excitations P).

    Parameters
    ----------
    samples : dict field -> array (N,)
        Every name of SAMPLE_FIELDS (see :func:`sample_table`); DLCs use each sample's own static loads.
    geometry : (a, b, d, e, xp) [m]
    freq : ndarray (nfreq,) [Hz]
    P : ndarray (nfreq, 3, 3)
        Lower-triangular pseudo-excitations of the wheel-input matrix
        (:func:`psd_reference.pem.pseudo_excitations` with method "cholesky").
    chunk : samples per chunk (small chunks stay in cache: fastest measured)
    workers : processes (fork) over contiguous blocks of samples; the result is bit-identical for any
        number (threads were measured slower: numpy holds the GIL on arrays this small)
    strut : also return the strut stroke and stroke-rate variances (columns 4-6 [m^2] and 7-9 [m^2/s^2],
        gears n, r, l)

    Returns
    -------
    ndarray (N, 4), or (N, 10) with ``strut``: variances in BATCH_RESPONSES order [(m/s^2)^2, (m/s^2)^2, -, -]
    """
    freq = np.asarray(freq, dtype=float)
    if np.any(np.triu(np.abs(P), 1) > 0):
        raise InputError("batch_variances needs lower-triangular pseudo-excitations (method 'cholesky')")
    n = len(next(iter(samples.values())))
    args = (tuple(float(x) for x in geometry), 2.0 * np.pi * freq, P, trapezoid_weights(freq), int(chunk),
            bool(strut))
    if workers <= 1 or n < 4 * chunk * workers:
        return _block_variances(samples, 0, n, args)
    from .processes import pool_map, start_context

    if start_context("fork").get_start_method() != "fork":  # pragma: no cover - spawn-only platforms
        return _block_variances(samples, 0, n, args)
    edges = np.linspace(0, n, workers + 1).astype(int)
    global _FORK_STATE
    _FORK_STATE = (samples, args)  # inherited by the forked workers, nothing pickled
    try:  # the workers end with this process: an interrupt kills them instead of waiting (SPEC 14)
        parts = list(pool_map(_forked_block, edges[:-1], edges[1:], workers=workers, mp_context="fork"))
    finally:
        _FORK_STATE = None
    return np.concatenate(parts, axis=0)


_FORK_STATE = None


def _forked_block(start: int, stop: int) -> np.ndarray:
    samples, args = _FORK_STATE
    return _block_variances(samples, start, stop, args)


def _block_variances(samples: dict, start: int, stop: int, args) -> np.ndarray:
    """Variances of samples start..stop-1, chunk by chunk (a sample's result does not depend on blocks)."""
    geo, w, P, wts, chunk, strut = args
    parts = []
    for s in range(start, stop, chunk):
        e = min(s + chunk, stop)
        par = {k: np.asarray(v[s:e], dtype=float)[:, None] for k, v in samples.items()}
        parts.append(_chunk_variances(par, geo, w, P, wts, strut))
    return np.concatenate(parts, axis=0) if parts else np.empty((0, 10 if strut else 4))


def condition_variances(ac, roughness, speed: float, coherence: str = "isotropic", band=DEFAULT_BAND_HZ,
                        df: float = DEFAULT_DF_HZ, spatial_band=None) -> dict:
    """Band variances of CGA, PSA, NGDLC, MGDLC of one aircraft at one condition (fast path of the PEM)."""
    freq = frequency_grid(band, df)
    P = pseudo_excitations(input_csd(ac, roughness, freq, speed, coherence, spatial_band), "cholesky")
    var = batch_variances(sample_table(ac, 1), (ac.a, ac.b, ac.d, ac.e, ac.xp), freq, P, workers=1)[0]
    return dict(zip(BATCH_RESPONSES, map(float, var)))
