"""The law protocol (SPEC section 15): what every strut law and tyre law provides.

A law is a frozen dataclass whose fields are its named parameters (units in :attr:`Law.UNITS`); its
class carries the force, written once as a plain function of scalars or arrays with arithmetic and three
primitives only (``maximum(a, b)``, ``absolute(a)``, ``if_then_else(condition, a, b)``; names left free
and bound per engine by :func:`mbs.gear.bind`: numpy, Exudyn symbolic, numba). Everything else a study
needs is a method with a generic default that a law may override with its closed form:

=========================  ====================================================================================
``force_args()``           the floats the force takes after its state arguments (the engines' parameter layout)
``expectations(...)``      Gaussian expectations for statistical linearisation (SPEC section 7): E[dF/dx],
                           E[dF/du] and the mean force; default: Gauss-Hermite quadrature of Stein's lemma
``scaled(fk, fc)``         Monte Carlo scaling (SPEC section 10): stiffness terms by fk, damping terms by fc
``from_toml`` / ``toml``   the aircraft-file form (fields and units)
``calibrate(...)``         parameters whose linearisation at the reference condition is Table 2's K, C
=========================  ====================================================================================

This module imports neither Exudyn nor numba (STYLE.md layering): the numpy binding here is the one
:func:`mbs.gear.bind` makes, kept local so that ``psd_reference`` stays importable alone.

References
----------
SPEC.md sections 5, 7, 10, 15; Roberts & Spanos (2003), "Random Vibration and Statistical Linearization",
Dover, ch. 5 (equivalent coefficients ``E[dF/dx] = E[(x - mu) F]/sx^2`` of a Gaussian response).
"""
from __future__ import annotations

import dataclasses
import math
import types
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

#: the two model modes (SPEC section 11): the nonlinear laws of the aircraft file, or Table 2's linear
#: gear about static (validation). Defined once; every engine and command uses these.
MODES = ("nonlinear", "linear")
NONLINEAR, LINEAR = MODES

#: Gauss-Hermite nodes per Gaussian variable of the generic expectations (exact for polynomials of degree
#: up to 2*GH_POINTS - 1; a clip or a branch converges as the number of nodes grows)
GH_POINTS = 48


class LawError(ValueError):
    """A law's parameters or file table are invalid (the message names the field)."""


def _numpy_namespace(fn) -> dict:
    return {**fn.__globals__, "maximum": np.maximum, "absolute": np.abs, "if_then_else": np.where}


_NUMPY_BOUND: dict = {}


def numpy_force(fn):
    """``fn`` (a law's force) with numpy's primitives (the same binding as ``mbs.gear.bind(fn, "numpy")``)."""
    if fn not in _NUMPY_BOUND:
        _NUMPY_BOUND[fn] = types.FunctionType(fn.__code__, _numpy_namespace(fn), fn.__name__, fn.__defaults__)
    return _NUMPY_BOUND[fn]


def _hermite(n: int = GH_POINTS):
    """Nodes and weights of E[g(Z)], Z standard normal (probabilists' Gauss-Hermite)."""
    z, w = np.polynomial.hermite_e.hermegauss(n)
    return z, w / math.sqrt(2.0 * math.pi)


class Law:
    """Common part of strut and tyre laws (a frozen dataclass's base: fields are the parameters)."""

    #: registry name, written in the aircraft file
    name: ClassVar[str] = ""
    #: field -> unit of every parameter
    UNITS: ClassVar[dict] = {}
    #: fields multiplied by the stiffness / damping factor of a Monte Carlo draw (SPEC section 10)
    STIFFNESS_FIELDS: ClassVar[tuple] = ()
    DAMPING_FIELDS: ClassVar[tuple] = ()
    #: fields that may be zero / negative in a file
    ZERO_ALLOWED: ClassVar[tuple] = ()
    NEGATIVE_ALLOWED: ClassVar[tuple] = ()
    #: number of state arguments the force takes before its parameters
    N_STATE: ClassVar[int] = 2

    @staticmethod
    def force(*args):  # pragma: no cover - each law defines it
        raise NotImplementedError

    # --- the engines' view ---
    def force_args(self) -> tuple:
        """The floats the force takes after its state arguments, in its argument order."""
        return tuple(float(getattr(self, n)) for n in self.force_arg_names())

    @classmethod
    def force_arg_names(cls) -> tuple:
        """Names of the force's parameter arguments (its signature after the state arguments)."""
        code = cls.force.__code__
        return code.co_varnames[cls.N_STATE:code.co_argcount]

    @classmethod
    def parameter_names(cls) -> tuple:
        """The law's named parameters (dataclass fields, in order)."""
        return tuple(f.name for f in dataclasses.fields(cls))

    def values(self) -> dict:
        """``{parameter: value}`` (floats)."""
        return {n: float(getattr(self, n)) for n in self.parameter_names()}

    # --- Monte Carlo ---
    def scaled(self, stiffness: float = 1.0, damping: float = 1.0):
        """The law with its stiffness terms times ``stiffness`` and its damping terms times ``damping``.

        SPEC section 10: a draw of the group's K (C) moves the law's equivalent stiffness (damping) by the
        same factor at a fixed operating point.
        """
        changes = {n: getattr(self, n) * stiffness for n in self.STIFFNESS_FIELDS}
        changes.update({n: getattr(self, n) * damping for n in self.DAMPING_FIELDS})
        return dataclasses.replace(self, **changes)

    # --- the aircraft file ---
    @classmethod
    def from_toml(cls, tab: dict, where: str, prefix: str, extra: tuple = ("law",)):
        """The law from a TOML table (its fields, ``law = name`` allowed); errors name ``prefix.field``."""
        from ..aircraft import _number, _table
        values = {}
        for key in cls.parameter_names():
            if key not in tab:
                raise _param_error(f"{where}: missing field '{prefix}.{key}'")
            values[key] = _number(tab[key], where, f"{prefix}.{key}", allow_zero=key in cls.ZERO_ALLOWED,
                                  allow_negative=key in cls.NEGATIVE_ALLOWED)
        _table(tab, where, prefix, cls.parameter_names() + tuple(extra))
        return cls(**values)

    def toml_lines(self) -> list:
        """``field = value   # unit`` lines of the law's parameters (values ``repr``: round-trip exact)."""
        return [f"{n} = {float(getattr(self, n))!r}   # {self.UNITS.get(n, '-')}" for n in self.parameter_names()]


def _param_error(msg: str):
    from ..aircraft import ParameterError
    return ParameterError(msg)


class StrutLaw(Law):
    """A strut law: ``force(x, u, preload, *params)`` [N], compression positive.

    ``x`` stroke from the static equilibrium at rest [m] (compression positive), ``u = x'`` [m/s],
    ``preload`` the static strut load at rest W [N] (SPEC section 5).
    """

    N_STATE: ClassVar[int] = 3
    #: calibration-shape parameters with their defaults (recorded in [nonlinear]; SPEC section 5)
    SHAPE: ClassVar[dict] = {}
    #: console label and unit suffix of each shape parameter (default: the key, no unit)
    SHAPE_LABELS: ClassVar[dict] = {}
    #: whether the law is defined from full extension (SPEC section 17: needed for touchdown)
    FROM_FULL_EXTENSION: ClassVar[bool] = False

    def end_stops(self, preload: float) -> tuple:
        """``(x at full extension, x at full compression)`` [m] from the static point of ``preload``: the
        strokes of the law's end stops (SPEC section 17). Only a law defined from full extension
        (:attr:`FROM_FULL_EXTENSION`) has them."""
        raise LawError(f"strut law {self.name!r} is not defined from full extension: it has no end stops "
                       "(SPEC section 17)")

    def spring(self, x, preload: float):
        """Force at zero stroke rate [N] (numpy)."""
        x = np.asarray(x, dtype=float)
        return numpy_force(type(self).force)(x, 0.0 * x, preload, *self.force_args())

    def damper(self, u):
        """Force change from the spring force at stroke 0 due to the rate u [N] (numpy), no preload."""
        u = np.asarray(u, dtype=float)
        f = numpy_force(type(self).force)
        return f(0.0 * u, u, 0.0, *self.force_args()) - f(0.0 * u, 0.0 * u, 0.0, *self.force_args())

    def stiffness_scale(self, preload: float) -> float:
        """A positive stiffness [N/m] setting the scale of root brackets (default: secant over 1 mm)."""
        return max(abs(float(self.spring(1e-3, preload) - self.spring(-1e-3, preload))) / 2e-3, 1e-300)

    def static_stroke(self, delta_load: float, preload: float = 0.0) -> float:
        """Stroke x [m] at which the spring force is ``preload + delta_load`` (default: bracketed root)."""
        import scipy.optimize

        def res(x):
            return float(self.spring(x, preload)) - preload - delta_load

        k = self.stiffness_scale(preload)
        lo, hi = _bracket(res, max(abs(delta_load) / k, 1e-6))
        return scipy.optimize.brentq(res, lo, hi, xtol=1e-15, rtol=1e-14)

    def expectations(self, mu: float, sx: float, su: float, preload: float = 0.0) -> tuple:
        """``(E[dF/dx] [N/m], E[dF/du] [N s/m], E[F] - preload [N])`` for x ~ N(mu, sx^2), u ~ N(0, su^2)
        independent (SPEC section 7).

        Default: Gauss-Hermite quadrature over (x, u) with Stein's lemma, ``E[dF/dx] = E[(x - mu) F]/sx^2``
        and ``E[dF/du] = E[u F]/su^2`` (valid for a law with clips and branches: no derivative is taken).
        """
        z, w = _hermite()
        X = mu + sx * z[:, None]
        U = su * z[None, :]
        W2 = w[:, None] * w[None, :]
        F = numpy_force(type(self).force)(X + 0.0 * U, U + 0.0 * X, preload, *self.force_args())
        mean = float(np.sum(W2 * F))
        kx = float(np.sum(W2 * (X - mu) * F)) / (sx * sx) if sx > 0 else _derivative(
            lambda d: float(np.sum(W2 * numpy_force(type(self).force)(X + d + 0.0 * U, U + 0.0 * X, preload,
                                                                       *self.force_args()))))
        cu = float(np.sum(W2 * U * F)) / (su * su) if su > 0 else _derivative(
            lambda d: float(np.sum(W2 * numpy_force(type(self).force)(X + 0.0 * U, U + d + 0.0 * X, preload,
                                                                       *self.force_args()))))
        return kx, cu, mean - preload

    def mean_force_change(self, mu: float, sx: float, su: float, preload: float = 0.0) -> float:
        """``E[F] - preload`` [N] at mean stroke mu (the third of :meth:`expectations`)."""
        return self.expectations(mu, sx, su, preload)[2]

    def mean_stroke(self, sx: float, su: float, load_change: float = 0.0, preload: float = 0.0) -> float:
        """Mean stroke mu [m] at which ``E[F] - preload = load_change`` (SPEC section 7)."""
        import scipy.optimize

        def residual(mu):
            return self.mean_force_change(mu, sx, su, preload) - load_change

        scale = max(abs(residual(0.0)) / self.stiffness_scale(preload), 1e-6)
        lo, hi = _bracket(residual, scale)
        return scipy.optimize.brentq(residual, lo, hi, xtol=1e-15, rtol=1e-14)

    def linearised(self, sx: float, su: float, load_change: float = 0.0, preload: float = 0.0) -> tuple:
        """``(K_eq, C_eq, mu)``: the equivalent linear strut at the Gaussian operating point."""
        mu = self.mean_stroke(sx, su, load_change, preload)
        k, c, _ = self.expectations(mu, sx, su, preload)
        return k, c, mu

    @classmethod
    def linearised_many(cls, laws, sx, su, load_change, preload) -> tuple:
        """:meth:`linearised` of many laws of this class at once (the per-sample linearisation of a Monte
        Carlo study): arrays ``(K_eq [N/m], C_eq [N s/m], mu [m])`` of the shape of ``sx``.

        ``laws`` is a sequence of laws of this class, ``sx, su, load_change, preload`` arrays of its length.
        Default: a loop over :meth:`linearised`; a law with a closed form may override it vectorised.
        """
        out = np.array([law.linearised(float(a), float(b), float(c), float(d))
                        for law, a, b, c, d in zip(laws, np.ravel(sx), np.ravel(su), np.ravel(load_change),
                                                   np.ravel(preload))], dtype=float).reshape(-1, 3)
        return out[:, 0], out[:, 1], out[:, 2]

    # --- calibration (SPEC section 5) ---
    @classmethod
    def calibration_inputs(cls, ac, key: str) -> dict:
        """Values of the aircraft file that the calibration of gear ``key`` ("nose", "main") needs beyond
        K, C and the static load, added to the shape passed to :meth:`calibrate` (default: none; the oleo
        law: its stroke from [strut_limits])."""
        return {}

    def calibration_input_values(self, preload: float) -> dict:
        """What this law itself implies of :meth:`calibration_inputs` at the static strut load ``preload``
        [N] (the same keys): the file-law check compares them with the aircraft file's values, so that an edit
        of those values after a calibration is seen (default: none; the oleo law: its static stroke and the
        stroke left to full compression)."""
        return {}

    @classmethod
    def initial(cls, K: float, C: float, shape: dict):
        """A law of the given shape with roughly stiffness K [N/m] and damping C [N s/m] (calibration start)."""
        raise NotImplementedError(f"strut law {cls.name!r} defines no calibration start (initial)")

    @classmethod
    def calibrate(cls, K: float, C: float, sx: float, su: float, shape: dict | None = None,
                  preload: float = 0.0, tol: float = 1e-13, max_iter: int = 200):
        """The law of ``shape`` whose linearisation at (sx, su) is (K, C) (SPEC section 5).

        Default: from :meth:`initial`, fixed-point iteration on the Monte Carlo factors
        (:meth:`scaled`) until ``expectations`` return K and C at the mean stroke to ``tol``.
        """
        shape = {**cls.SHAPE, **(shape or {})}
        law = cls.initial(K, C, shape)
        for _ in range(max_iter):
            k, c, _ = law.linearised(sx, su, 0.0, preload)
            if abs(k - K) <= tol * K and abs(c - C) <= tol * C:
                return law
            law = law.scaled(K / k, C / c)
        from ..statlin import StatLinError
        raise StatLinError(f"calibration of strut law {cls.name!r} did not converge (K_eq {k:g} vs {K:g}, "
                           f"C_eq {c:g} vs {C:g})")

    def shape(self) -> dict:
        """The shape parameters (:attr:`SHAPE`) this law has (default: the declared ones, not checked)."""
        return {}


class TyreLaw(Law):
    """A tyre law: ``force(y, ydot, *params)`` [N] pushing the wheel up.

    ``y = y_rest + q - z`` the deflection [m] (``y_rest`` = :meth:`rest_deflection` of the static wheel
    load at rest), ``ydot`` its rate [m/s] (SPEC section 5).
    """

    N_STATE: ClassVar[int] = 2

    @classmethod
    def from_aircraft(cls, k: float, c: float, tab: dict | None = None, where: str = "", prefix: str = ""):
        """The law of one gear from the aircraft's [tyre] stiffness k [N/m], damping c [N s/m] and the
        gear's optional law table ``tab`` (its extra parameters)."""
        raise NotImplementedError

    def rest_deflection(self, load: float) -> float:
        """Deflection [m] at which the static force equals ``load`` [N] (default: bracketed root)."""
        import scipy.optimize
        f = numpy_force(type(self).force)

        def res(y):
            return float(f(y, 0.0, *self.force_args())) - load

        lo, hi = 0.0, 1e-6
        while res(hi) <= 0.0:
            hi *= 2.0
            if hi > 10.0:
                raise LawError(f"tyre law {self.name!r} does not carry {load:g} N within 10 m")
        return scipy.optimize.brentq(res, lo, hi, xtol=1e-15, rtol=1e-14)

    def deflection_change(self, load_from: float, load_to: float) -> float:
        """Change of the static deflection [m] when the static load goes from ``load_from`` to ``load_to`` [N]."""
        return self.rest_deflection(load_to) - self.rest_deflection(load_from)

    def expectations(self, y0: float, sy: float, sv: float) -> tuple:
        """``(E[dF/dy] [N/m], E[dF/dydot] [N s/m])`` for y ~ N(y0, sy^2), ydot ~ N(0, sv^2) (SPEC section 7).

        Default: Gauss-Hermite quadrature with Stein's lemma (as :meth:`StrutLaw.expectations`).
        """
        z, w = _hermite()
        Y = y0 + sy * z[:, None]
        V = sv * z[None, :]
        W2 = w[:, None] * w[None, :]
        F = numpy_force(type(self).force)(Y + 0.0 * V, V + 0.0 * Y, *self.force_args())
        return float(np.sum(W2 * (Y - y0) * F)) / (sy * sy), float(np.sum(W2 * V * F)) / (sv * sv)

    #: True when :meth:`expectations` do not depend on the deflection statistics (a linear tyre about
    #: static): the PEM reference then needs none
    STATISTICS_FREE: ClassVar[bool] = False


def _bracket(fn, scale: float) -> tuple:
    """``(lo, hi)`` with fn(lo) < 0 < fn(hi), doubling ``[-scale, scale]`` (fn increasing)."""
    lo, hi = -scale, scale
    for _ in range(200):
        if fn(lo) < 0.0 < fn(hi):
            return lo, hi
        lo, hi = 2.0 * lo, 2.0 * hi
    from ..statlin import StatLinError
    raise StatLinError("no root bracketed (the law is not increasing in the stroke)")


def _derivative(fn, h: float = 1e-7) -> float:
    return (fn(h) - fn(-h)) / (2.0 * h)


@dataclass(frozen=True)
class SpringDamper:
    """The parameters of a law with one stiffness k [N/m] and one damping c [N s/m]: a Monte Carlo draw
    scales k as a stiffness and c as a damping (SPEC section 10). A base of the laws that have them."""

    k: float
    c: float

    UNITS: ClassVar[dict] = {"k": "N/m", "c": "N s/m"}
    STIFFNESS_FIELDS: ClassVar[tuple] = ("k",)
    DAMPING_FIELDS: ClassVar[tuple] = ("c",)


@dataclass(frozen=True)
class GroundedTyre(SpringDamper, TyreLaw):
    """A tyre law ``(k, c)`` from the aircraft's [tyre] whose linearisation is ``(k, c)``: in the Gaussian
    closure the wheel stays on the ground (SPEC section 7), and its static deflection is ``load / k``."""

    STATISTICS_FREE: ClassVar[bool] = True

    @classmethod
    def from_aircraft(cls, k, c, tab=None, where="", prefix=""):
        return cls(k=float(k), c=float(c))

    def rest_deflection(self, load: float) -> float:
        return load / self.k

    def deflection_change(self, load_from: float, load_to: float) -> float:
        return (load_to - load_from) / self.k

    def expectations(self, y0: float, sy: float, sv: float) -> tuple:
        """``(k, c)``: the wheel stays on the ground in the Gaussian closure (SPEC section 7)."""
        return self.k, self.c
