"""The linear 6-DOF aircraft: M, C, K, Kt, Ct, the frequency response H(f) and output rows.

DOFs ``X = [zs, theta, phi, zn, zr, zl]`` about static equilibrium; inputs ``q = [qn, qr, ql]``.

References
----------
SPEC.md sections 1-3.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .aircraft import Aircraft, static_loads

DOF_NAMES = ("zs", "theta", "phi", "zn", "zr", "zl")
#: responses every PSD result carries; MGDLC is the right main gear (SPEC section 3)
RESPONSES = ("CGA", "PSA", "NGDLC", "MGDLC_R", "MGDLC_L",
             "stroke_n", "stroke_r", "stroke_l", "stroke_vel_n", "stroke_vel_r", "stroke_vel_l")
MAIN_RESPONSES = ("CGA", "PSA", "NGDLC", "MGDLC")
RESPONSE_UNITS = {"CGA": "m/s^2", "PSA": "m/s^2", "NGDLC": "-", "MGDLC": "-", "MGDLC_R": "-",
                  "MGDLC_L": "-", "stroke_n": "m", "stroke_r": "m", "stroke_l": "m",
                  "stroke_vel_n": "m/s", "stroke_vel_r": "m/s", "stroke_vel_l": "m/s"}


def response_key(name: str) -> str:
    """Map the summary name MGDLC to the right-main column MGDLC_R."""
    return "MGDLC_R" if name == "MGDLC" else name


@dataclass(frozen=True)
class LinearSystem:
    """Matrices of ``M X'' + C X' + K X = Kt q + Ct q'`` (SI units)."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    Kt: np.ndarray
    Ct: np.ndarray


def attachment_vectors(ac: Aircraft) -> np.ndarray:
    """Rows g_n, g_r, g_l of SPEC section 2 (strut compression ``xi = -g_i . X``), shape (3, 6)."""
    return np.array([
        [1.0, ac.d, 0.0, -1.0, 0.0, 0.0],
        [1.0, -ac.e, ac.b, 0.0, -1.0, 0.0],
        [1.0, -ac.e, -ac.a, 0.0, 0.0, -1.0],
    ])


def system_matrices(ac: Aircraft, strut_stiffness=None, strut_damping=None) -> LinearSystem:
    """Assemble M, C, K, Kt, Ct of SPEC section 2.

    Parameters
    ----------
    ac : Aircraft
    strut_stiffness, strut_damping : sequence of 3 floats, optional
        Equivalent strut values (n, r, l) replacing the file's (statistical linearisation).
    """
    Ks = ac.strut_stiffness if strut_stiffness is None else strut_stiffness
    Cs = ac.strut_damping if strut_damping is None else strut_damping
    g = attachment_vectors(ac)
    M = np.diag([ac.Ms, ac.Ip, ac.Ir, *ac.unsprung_masses])
    K = sum(k * np.outer(gi, gi) for k, gi in zip(Ks, g)) + np.diag([0, 0, 0, *ac.tyre_stiffness])
    C = sum(c * np.outer(gi, gi) for c, gi in zip(Cs, g)) + np.diag([0, 0, 0, *ac.tyre_damping])
    Kt = np.zeros((6, 3))
    Ct = np.zeros((6, 3))
    for j in range(3):
        Kt[3 + j, j] = ac.tyre_stiffness[j]
        Ct[3 + j, j] = ac.tyre_damping[j]
    return LinearSystem(M=M, C=C, K=K, Kt=Kt, Ct=Ct)


def frf_direct(system: LinearSystem, freq) -> np.ndarray:
    """``H(f) = (K - w^2 M + i w C)^-1 (Kt + i w Ct)`` by a batched dense solve, shape (nfreq, 6, 3)."""
    w = 2.0 * np.pi * np.asarray(freq, dtype=float)[:, None, None]
    A = system.K - w**2 * system.M + 1j * w * system.C
    B = system.Kt + 1j * w * system.Ct
    return np.linalg.solve(A, B)


@dataclass(frozen=True)
class GearParams:
    """Parameters as arrays that broadcast against frequency (for batches of parameter sets).

    Every field is an array of shape ``batch + (1,)`` or a scalar; gear tuples are ordered n, r, l.
    """

    Ms: np.ndarray
    Ip: np.ndarray
    Ir: np.ndarray
    m: tuple
    Ks: tuple
    Cs: tuple
    kt: tuple
    ct: tuple
    a: float
    b: float
    d: float
    e: float
    xp: float
    W: tuple

    @classmethod
    def from_aircraft(cls, ac: Aircraft, strut_stiffness=None, strut_damping=None) -> "GearParams":
        return cls(Ms=ac.Ms, Ip=ac.Ip, Ir=ac.Ir, m=ac.unsprung_masses,
                   Ks=tuple(ac.strut_stiffness if strut_stiffness is None else strut_stiffness),
                   Cs=tuple(ac.strut_damping if strut_damping is None else strut_damping),
                   kt=ac.tyre_stiffness, ct=ac.tyre_damping, a=ac.a, b=ac.b, d=ac.d, e=ac.e, xp=ac.xp,
                   W=static_loads(ac))


def symmetric3_inverse(a00, a01, a02, a11, a12, a22):
    """Entries (00, 01, 02, 11, 12, 22) of the inverse of a symmetric 3x3 matrix given entrywise.

    Adjugate over determinant, elementwise over arrays of any shape (complex symmetric, not Hermitian).
    """
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    inv_det = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02)
    for c in (c00, c01, c02, c11, c12, c22):
        c *= inv_det
    return c00, c01, c02, c11, c12, c22


def frf_condensed(p: GearParams, freq):
    """H(f) by condensing each wheel onto its strut, then a closed-form 3x3 body solve.

    Mathematically identical to :func:`frf_direct` (tested to 1e-10) but elementwise over any batch of
    parameter sets, which makes Monte Carlo studies cheap. Each wheel obeys
    ``z_i = (S_i u_i + T_i q_i)/D_i`` with strut impedance ``S_i = K_i + i w C_i``, tyre impedance
    ``T_i = k_i + i w c_i`` and ``D_i = S_i + T_i - w^2 m_i``.

    Returns
    -------
    H : ndarray, shape batch + (nfreq, 6, 3)
    """
    w = 2.0 * np.pi * np.asarray(freq, dtype=float)
    w2 = w * w
    h = np.array([[1.0, p.d, 0.0], [1.0, -p.e, p.b], [1.0, -p.e, -p.a]])  # u_i = h_i . [zs, th, ph]
    S = [K + 1j * w * C for K, C in zip(p.Ks, p.Cs)]
    T = [k + 1j * w * c for k, c in zip(p.kt, p.ct)]
    D = [s + t - w2 * m for s, t, m in zip(S, T, p.m)]
    Z = [s * (t - w2 * m) / dd for s, t, m, dd in zip(S, T, p.m, D)]  # body-side impedance of gear i
    E = [s * t / dd for s, t, dd in zip(S, T, D)]  # transfer from q_i to strut force
    shape = np.broadcast_shapes(*(np.shape(z) for z in Z), np.shape(p.Ms), np.shape(p.Ip), np.shape(p.Ir))
    A = np.zeros(shape + (3, 3), dtype=complex)
    A[..., 0, 0] = -w2 * p.Ms
    A[..., 1, 1] = -w2 * p.Ip
    A[..., 2, 2] = -w2 * p.Ir
    for i in range(3):
        for r in range(3):
            for c in range(3):
                if h[i, r] != 0.0 and h[i, c] != 0.0:
                    A[..., r, c] += Z[i] * (h[i, r] * h[i, c])
    c00, c01, c02, c11, c12, c22 = symmetric3_inverse(A[..., 0, 0], A[..., 0, 1], A[..., 0, 2],
                                                      A[..., 1, 1], A[..., 1, 2], A[..., 2, 2])
    inv = np.stack([np.stack([c00, c01, c02], -1), np.stack([c01, c11, c12], -1),
                    np.stack([c02, c12, c22], -1)], -2)
    H = np.zeros(shape + (6, 3), dtype=complex)
    # body response to q_i: inv @ (h_i E_i)
    for i in range(3):
        col = inv @ h[i]  # shape + (3,)
        H[..., 0:3, i] = col * E[i][..., None]
    for i in range(3):
        u = np.einsum("r,...rj->...j", h[i], H[..., 0:3, :])  # attachment displacement per unit q_j
        zi = S[i][..., None] * u
        zi[..., i] += T[i]
        H[..., 3 + i, :] = zi / D[i][..., None]
    return H


def output_rows(H, freq, p: GearParams) -> dict:
    """Transfer rows (q -> response) of every response in RESPONSES, each of shape batch + (nfreq, 3).

    SPEC section 3: CGA = zs'', PSA = zs'' + xp theta'', DLC_i = T_i (q_i - z_i)/W_i,
    stroke_i = z_i - u_i (compression positive) and its velocity.
    """
    w = 2.0 * np.pi * np.asarray(freq, dtype=float)
    iw = (1j * w)[..., :, None]
    w2 = (w * w)[..., :, None]
    zs, th, ph = H[..., :, 0, :], H[..., :, 1, :], H[..., :, 2, :]
    u = (zs + p.d * th, zs - p.e * th + p.b * ph, zs - p.e * th - p.a * ph)
    rows = {"CGA": -w2 * zs, "PSA": -w2 * (zs + p.xp * th)}
    eye = np.eye(3)
    for i, name in enumerate(("NGDLC", "MGDLC_R", "MGDLC_L")):
        Ti = p.kt[i] + 1j * w * p.ct[i]
        Ti = np.asarray(Ti)[..., :, None]
        Wi = np.asarray(p.W[i])[..., None] if np.ndim(p.W[i]) else p.W[i]
        rows[name] = Ti * (eye[i] - H[..., :, 3 + i, :]) / Wi
    for i, g in enumerate("nrl"):
        stroke = H[..., :, 3 + i, :] - u[i]
        rows[f"stroke_{g}"] = stroke
        rows[f"stroke_vel_{g}"] = iw * stroke
    return rows
