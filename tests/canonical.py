"""Canonical models reused by the tests of every layer: closed-form oscillators and the B737-800."""
from __future__ import annotations

import numpy as np

from psd_reference.linear_model import LinearSystem

SPEED_REF = 100.0 / 3.6  # reference taxi speed [m/s]


def base_excited_sdof(m: float, k: float, c: float) -> LinearSystem:
    """A mass on a spring-damper over a moving base q: ``m x'' + c x' + k x = k q + c q'`` (SPEC form)."""
    return LinearSystem(M=np.array([[m]]), C=np.array([[c]]), K=np.array([[k]]),
                        Kt=np.array([[k]]), Ct=np.array([[c]]))


def sdof_frf(m, k, c, freq):
    """Closed-form ``x/q = (k + i w c)/(k - m w^2 + i w c)``."""
    w = 2 * np.pi * np.asarray(freq)
    return (k + 1j * w * c) / (k - m * w**2 + 1j * w * c)


def quarter_car(ms, mu, K, C, kt, ct) -> LinearSystem:
    """Two-mass quarter car, DOFs [zs, zu], input q under the tyre."""
    M = np.diag([ms, mu])
    Kmat = np.array([[K, -K], [-K, K + kt]])
    Cmat = np.array([[C, -C], [-C, C + ct]])
    return LinearSystem(M=M, C=Cmat, K=Kmat, Kt=np.array([[0.0], [kt]]), Ct=np.array([[0.0], [ct]]))


def quarter_car_frf(ms, mu, K, C, kt, ct, freq):
    """Closed-form body and wheel FRFs (zs/q, zu/q) of the quarter car."""
    w = 2 * np.pi * np.asarray(freq)
    Ks = K + 1j * w * C
    Kt = kt + 1j * w * ct
    D = (Ks - ms * w**2) * (Ks + Kt - mu * w**2) - Ks**2
    return Ks * Kt / D, (Ks - ms * w**2) * Kt / D
