"""Runway roughness PSD models: asphalt, cement, ISO 8608 and tabulated.

Every model is a frozen dataclass with ``gd(n)`` giving the one-sided spatial displacement PSD in m^3
(m^2 per cycle/m) at spatial frequency ``n`` [cycles/m], and ``local_slope(n)`` giving
``w_loc = -d ln Gd / d ln n`` used by the isotropic coherence model.

References
----------
SPEC.md section 6; Hou et al. (2023), Appl. Sci. 13, 7386.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError

#: the published coefficients C, C1, C2 are in units of 1e-6 m^3 (cm^3)
COEFF_UNIT_M3 = 1e-6

ISO_CLASSES = "ABCDEFGH"
#: geometric class means of ISO 8608, Gd0 at n0 = 0.1 cycles/m [m^3]
ISO_GD0_M3 = {c: 16e-6 * 4.0**i for i, c in enumerate(ISO_CLASSES)}
ISO_N0 = 0.1


def _check_positive(name: str, value: float, owner: str) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise InputError(f"{owner}: parameter {name} must be a finite positive number, got {value!r}")
    return value


@dataclass(frozen=True)
class AsphaltPSD:
    """Sussman-type asphalt PSD ``Gd(n) = 1e-6*C / (alpha^w + n^w)`` (SPEC section 6).

    Parameters
    ----------
    C : float
        Level coefficient [1e-6 m^3 (cycles/m)^-w ... as published, cm^3].
    alpha : float
        Corner spatial frequency [cycles/m].
    w : float
        High-frequency exponent [-].
    """

    C: float
    alpha: float
    w: float
    name: str = "asphalt"

    def __post_init__(self):
        for k in ("C", "alpha", "w"):
            object.__setattr__(self, k, _check_positive(k, getattr(self, k), "asphalt PSD"))

    def gd(self, n):
        n = np.asarray(n, dtype=float)
        return COEFF_UNIT_M3 * self.C / (self.alpha**self.w + n**self.w)

    def local_slope(self, n):
        n = np.asarray(n, dtype=float)
        nw = n**self.w
        return self.w * nw / (self.alpha**self.w + nw)

    @property
    def params(self) -> dict:
        return {"C": self.C, "alpha": self.alpha, "w": self.w}


@dataclass(frozen=True)
class CementPSD:
    """Segmented cement PSD of SPEC section 6 (discontinuous at ``n0`` by design).

    ``Gd = 1e-6*C1/(alpha^w1 + n^w1)`` for n < n0, ``1e-6*C2*n^-w2`` for n >= n0.
    """

    C1: float
    alpha: float
    w1: float
    C2: float
    w2: float
    n0: float = 0.1
    name: str = "cement"

    def __post_init__(self):
        for k in ("C1", "alpha", "w1", "C2", "w2", "n0"):
            object.__setattr__(self, k, _check_positive(k, getattr(self, k), "cement PSD"))

    def gd(self, n):
        n = np.asarray(n, dtype=float)
        low = COEFF_UNIT_M3 * self.C1 / (self.alpha**self.w1 + n**self.w1)
        with np.errstate(divide="ignore"):
            high = COEFF_UNIT_M3 * self.C2 * n ** (-self.w2)
        return np.where(n < self.n0, low, high)

    def local_slope(self, n):
        n = np.asarray(n, dtype=float)
        nw = n**self.w1
        low = self.w1 * nw / (self.alpha**self.w1 + nw)
        return np.where(n < self.n0, low, self.w2)

    @property
    def params(self) -> dict:
        return {"C1": self.C1, "alpha": self.alpha, "w1": self.w1, "C2": self.C2, "w2": self.w2,
                "n0": self.n0}


@dataclass(frozen=True)
class ISO8608PSD:
    """ISO 8608 road class PSD ``Gd(n) = Gd0*(n/0.1)^-w`` with w = 2 (SPEC section 6).

    Parameters
    ----------
    gd0 : float
        Level at n0 = 0.1 cycles/m [m^3].
    w : float
        Exponent, 2 in ISO 8608.
    """

    gd0: float
    w: float = 2.0
    name: str = "iso"

    def __post_init__(self):
        for k in ("gd0", "w"):
            object.__setattr__(self, k, _check_positive(k, getattr(self, k), "ISO 8608 PSD"))

    def gd(self, n):
        n = np.asarray(n, dtype=float)
        with np.errstate(divide="ignore"):
            return self.gd0 * (n / ISO_N0) ** (-self.w)

    def local_slope(self, n):
        return np.full(np.shape(n), self.w)

    @property
    def iso_class(self) -> str:
        """Nearest ISO class letter by geometric distance of Gd0."""
        logs = {c: abs(math.log(self.gd0 / g)) for c, g in ISO_GD0_M3.items()}
        return min(logs, key=logs.get)

    @property
    def params(self) -> dict:
        return {"gd0": self.gd0, "w": self.w, "class": self.iso_class}


@dataclass(frozen=True)
class TabulatedPSD:
    """Tabulated PSD (n [cycles/m], Gd [m^3]) with log-log interpolation; constant slope outside."""

    n: np.ndarray = field(repr=False)
    values: np.ndarray = field(repr=False)
    name: str = "tabulated"

    def __post_init__(self):
        n = np.asarray(self.n, dtype=float)
        g = np.asarray(self.values, dtype=float)
        if n.ndim != 1 or n.shape != g.shape or n.size < 2:
            raise InputError("tabulated PSD: n and Gd must be 1-D arrays of equal length >= 2")
        if not (np.all(np.isfinite(n)) and np.all(np.isfinite(g)) and np.all(n > 0) and np.all(g > 0)):
            raise InputError("tabulated PSD: n and Gd must be finite and positive")
        if np.any(np.diff(n) <= 0):
            raise InputError("tabulated PSD: n must be strictly increasing")
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "values", g)

    def _loglog(self, n):
        n = np.asarray(n, dtype=float)
        ln = np.log(np.where(n > 0, n, self.n[0] * 1e-12))
        x, y = np.log(self.n), np.log(self.values)
        s0 = (y[1] - y[0]) / (x[1] - x[0])
        s1 = (y[-1] - y[-2]) / (x[-1] - x[-2])
        out = np.interp(ln, x, y)
        out = np.where(ln < x[0], y[0] + s0 * (ln - x[0]), out)
        out = np.where(ln > x[-1], y[-1] + s1 * (ln - x[-1]), out)
        return out

    def gd(self, n):
        return np.exp(self._loglog(n))

    def local_slope(self, n):
        n = np.asarray(n, dtype=float)
        x, y = np.log(self.n), np.log(self.values)
        seg = -np.diff(y) / np.diff(x)
        idx = np.clip(np.searchsorted(x, np.log(np.maximum(n, 1e-300))) - 1, 0, seg.size - 1)
        return seg[idx]

    @property
    def params(self) -> dict:
        return {"n": self.n.tolist(), "Gd": self.values.tolist()}


@dataclass(frozen=True)
class ScaledPSD:
    """A PSD multiplied by a constant roughness scale factor (Gd multiplied, slope unchanged)."""

    base: object
    factor: float

    def __post_init__(self):
        object.__setattr__(self, "factor", _check_positive("factor", self.factor, "scaled PSD"))

    @property
    def name(self) -> str:
        return self.base.name

    def gd(self, n):
        return self.factor * self.base.gd(n)

    def local_slope(self, n):
        return self.base.local_slope(n)

    @property
    def params(self) -> dict:
        return {**self.base.params, "scale": self.factor}


PRESETS = {
    "asphalt-china": AsphaltPSD(C=0.1, alpha=0.0009, w=2.24),
    "asphalt-abroad": AsphaltPSD(C=0.1, alpha=0.0005, w=2.3),
    "cement-china": CementPSD(C1=0.025, alpha=0.04, w1=2.4, C2=0.08, w2=2.5),
    "cement-abroad": CementPSD(C1=0.025, alpha=0.005, w1=2.5, C2=0.08, w2=2.2),
    **{f"iso-{c.lower()}": ISO8608PSD(gd0=g) for c, g in ISO_GD0_M3.items()},
}

#: Monte Carlo ranges (min, max) of the fitted parameters, SPEC section 6
PRESET_RANGES = {
    "asphalt-china": {"C": (0.0907, 0.119), "alpha": (0.00054, 0.0014), "w": (2.199, 2.285)},
    "asphalt-abroad": {"C": (0.0227, 1.206), "alpha": (0.00019, 0.00178), "w": (2.042, 3.162)},
    "cement-china": {"C1": (0.0089, 0.235), "alpha": (0.00009, 0.1503), "w1": (1.369, 3.527),
                     "C2": (0.049, 0.597), "w2": (1.813, 3.13)},
    "cement-abroad": {"C1": (0.007, 0.147), "alpha": (0.0000152, 0.0103), "w1": (1.21, 3.22),
                      "C2": (0.029, 0.308), "w2": (1.59, 2.86)},
}

DEFAULT_PRESET = "asphalt-china"
#: the two pavements of the 2023 paper (Figs. 5-9: typical Chinese asphalt and cement)
PAPER_PRESETS = ("asphalt-china", "cement-china")


def preset_names() -> list[str]:
    """Names of the built-in pavement presets."""
    return list(PRESETS)


def get_preset(name: str):
    """Return the PSD model of a named pavement preset.

    Raises
    ------
    KeyError
        With a message listing the valid names.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown pavement preset {name!r}; valid: {', '.join(PRESETS)}") from None


def temporal_psd(model, freq, speed: float):
    """Wheel-input PSD in time ``Gq(f) = Gd(f/v)/v`` [m^2/Hz] (SPEC section 6).

    Parameters
    ----------
    model : PSD model with ``gd(n)``
    freq : array_like
        Temporal frequency [Hz].
    speed : float
        Ground speed [m/s], > 0.
    """
    speed = _check_positive("speed", speed, "temporal_psd")
    return model.gd(np.asarray(freq, dtype=float) / speed) / speed


def envelope_factor(n, contact_length: float):
    """Tyre-enveloping factor ``sinc(n*Lc)^2`` on Gd for a moving average over Lc [m] (SPEC section 11)."""
    return np.sinc(np.asarray(n, dtype=float) * float(contact_length)) ** 2
