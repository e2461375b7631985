"""The oleo-pneumatic strut (SPEC section 17): ``law = "oleo"``, defined from full extension.

Stroke ``s`` [m] from full extension, ``0 <= s <= S``. With the protocol's stroke ``x`` from the static
equilibrium at rest under the preload W (SPEC section 5), ``s = s_W + x`` where ``s_W`` is the closed-form
polytropic static stroke of W (below): so the law holds any static load (another mass case, a Monte Carlo
draw of Ms) at its own physical static point, and its end stops stay where the strut's are.

- gas spring (polytropic, NACA TR-1154 notation): ``F_a = A_a (p0 (V0 / (V0 - A_a s))^n - p_atm)``,
  evaluated for s clipped to [0, S] (beyond them the end stops carry the load);
- static stroke of a load W: ``s_W = (V0 / A_a) (1 - (p0 / (W / A_a + p_atm))^(1/n))``;
- orifice (quadratic): ``F_h = Cc s'|s'|`` in compression (s' >= 0), ``Ce s'|s'|`` in recoil;
- seal friction (optional, default off: ``friction = 0``): ``mu_f F_a s' / (|s'| + v_f)``, a Coulomb
  friction proportional to the gas force (seal friction grows with the pressure), regularised over v_f;
- end stops at s = 0 (topping) and s = S (bottoming): a stiff contact spring ``k_stop`` with damping
  ``c_stop`` acting only while the stroke is beyond the stop, and never pulling
  (``max(0, k_stop d + c_stop d')`` with d the penetration).

Default parameters (no public oleo data of the B737-800; ASSUMED, SPEC section 17): static gas pressure
p_st, polytropic index n and Ce/Cc from :data:`DEFAULT_SHAPE`; ``A_a = W / (p_st - p_atm)`` with W the
static strut load of the taxi mass; the static stroke s_st = the ``[strut_limits]`` extension, S =
extension + compression; ``V0 = V_st + A_a s_st``, ``p0 = p_st (V_st / V0)^n``. V_st starts from the
closed form ``n A_a^2 p_st / V_st = K`` (tangent stiffness at static = Table 2's K) and Cc from the
orifice's closed-form linearisation; both are then moved until the statistical linearisation at the
reference condition returns Table 2's K and C exactly, as for every law (SPEC sections 5, 7; see
:meth:`OleoStrut.calibrate` for why this differs from the tangent).

References
----------
SPEC.md sections 5, 7, 10, 15, 17; Milwitzky & Cook (1953), "Analysis of landing-gear behavior", NACA
TR-1154 (the polytropic gas spring and the orifice law); Roberts & Spanos (2003), ch. 5.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

from .base import LawError, StrutLaw

SQRT_2_OVER_PI = math.sqrt(2.0 / math.pi)
#: atmospheric pressure [Pa] (ISA sea level): the outside of the gas chamber
P_ATM_PA = 101325.0
#: regularisation speed of the seal friction [m/s]: the friction reaches half its value at 1 cm/s
FRICTION_V_MPS = 0.01
#: the ASSUMED calibration shape (SPEC section 17; each recorded in the aircraft file's [nonlinear]):
#:
#: - ``p_static_pa``: gas pressure at the static position of the taxi mass, 10 MPa (about 1450 psi), a
#:   round value of the order the landing-gear design literature gives for airliner struts (Currey 1988,
#:   "Aircraft Landing Gear Design: Principles and Practices", AIAA, ch. 5; not a B737-800 figure). It
#:   sets the pneumatic area A_a = W / (p_st - p_atm) and, with it, how fast the gas spring stiffens;
#: - ``polytropic_n``: 1.1, between isothermal (1.0) and adiabatic (1.4) compression, the value commonly
#:   taken for the fast compressions of taxi and landing (NACA TR-1154 discusses the range);
#: - ``rebound_ratio``: Ce/Cc = 2, the cubic law's default (SPEC section 5), so that the two laws differ
#:   in their spring only;
#: - ``friction_ratio``: 0 (friction off, SPEC section 17);
#: - ``stop_stiffness_npm``, ``stop_damping_nspm``: end-stop contact 1e8 N/m and 2e5 N s/m: 35 to 1700
#:   times the tyre and strut stiffnesses (the stop is a stop, not a spring of its own), and soft enough
#:   for explicit integration (the wheel mass on the stop rings at 47-66 Hz, damping ratio 0.3-0.4).
DEFAULT_SHAPE = {"p_static_pa": 10.0e6, "polytropic_n": 1.1, "rebound_ratio": 2.0, "friction_ratio": 0.0,
                 "stop_stiffness_npm": 1.0e8, "stop_damping_nspm": 2.0e5}


def oleo_force(x, u, preload, A_a, V0, p0, n, p_atm, S, c_mean, c_diff, friction, friction_v, k_stop, c_stop):
    """Oleo-pneumatic strut compression force [N] (SPEC section 17), x from the static point of ``preload``.

    ``s = s_W + x`` with the closed-form static stroke ``s_W`` of the preload W (numbers only: the
    engines bind x and u, never W or the parameters); gas spring on s clipped to [0, S]; orifice
    ``u (c_mean |u| + c_diff u)`` = Cc u|u| (u >= 0) or Ce u|u| (u < 0) with ``c_mean = (Cc + Ce)/2``,
    ``c_diff = (Cc - Ce)/2`` (no branch); seal friction; end stops at s = 0 and s = S that never pull.
    """
    s_w = (V0 / A_a) * (1.0 - (p0 / (preload / A_a + p_atm)) ** (1.0 / n))
    s = s_w + x
    zero = 0.0 * s
    s_gas = maximum(-maximum(-s, zero - S), zero)  # noqa: F821 (bound by mbs.gear.bind): clip to [0, S]
    gas = A_a * (p0 * (V0 / (V0 - A_a * s_gas)) ** n - p_atm)
    orifice = u * (c_mean * absolute(u) + c_diff * u)  # noqa: F821
    seal = friction * gas * u / (absolute(u) + friction_v)  # noqa: F821
    bottom = maximum(s - S, zero)  # noqa: F821
    top = maximum(-s, zero)  # noqa: F821
    f_bottom = if_then_else(bottom > 0.0, maximum(k_stop * bottom + c_stop * u, zero), zero)  # noqa: F821
    f_top = if_then_else(top > 0.0, maximum(k_stop * top - c_stop * u, zero), zero)  # noqa: F821
    return gas + orifice + seal + f_bottom - f_top


@dataclass(frozen=True)
class OleoStrut(StrutLaw):
    """Oleo-pneumatic strut of one gear (SPEC section 17).

    A_a [m^2] pneumatic area, V0 [m^3] and p0 [Pa] gas volume and pressure at full extension, n [-]
    polytropic index, p_atm [Pa], S [m] stroke (full extension to full compression), Cc, Ce [N s^2/m^2]
    orifice coefficients in compression / recoil, friction [-] seal friction per gas force (0: off),
    friction_v [m/s] its regularisation speed, k_stop [N/m], c_stop [N s/m] end-stop contact.
    """

    A_a: float
    V0: float
    p0: float
    n: float
    p_atm: float
    S: float
    Cc: float
    Ce: float
    friction: float
    friction_v: float
    k_stop: float
    c_stop: float

    name: ClassVar[str] = "oleo"
    UNITS: ClassVar[dict] = {"A_a": "m^2", "V0": "m^3", "p0": "Pa", "n": "-", "p_atm": "Pa", "S": "m",
                             "Cc": "N s^2/m^2", "Ce": "N s^2/m^2", "friction": "-", "friction_v": "m/s",
                             "k_stop": "N/m", "c_stop": "N s/m"}
    ZERO_ALLOWED: ClassVar[tuple] = ("friction", "c_stop")
    SHAPE: ClassVar[dict] = DEFAULT_SHAPE
    SHAPE_LABELS: ClassVar[dict] = {"p_static_pa": ("p_st", " Pa"), "polytropic_n": ("n", ""),
                                    "friction_ratio": ("friction", ""),
                                    "stop_stiffness_npm": ("stop k", " N/m"),
                                    "stop_damping_nspm": ("stop c", " N s/m")}
    SHAPE_NOTE: ClassVar[str] = ("oleo strut from full extension (SPEC 17): gas pressure p_st at the static "
                                 "stroke of the taxi\n#   mass ([strut_limits] extension), polytropic index n, "
                                 "Ce = r Cc, seal friction ratio, end-stop contact k, c.")
    FROM_FULL_EXTENSION: ClassVar[bool] = True
    force = staticmethod(oleo_force)

    def __post_init__(self):
        for key in self.parameter_names():
            v = float(getattr(self, key))
            if not math.isfinite(v) or v < 0.0 or (v == 0.0 and key not in self.ZERO_ALLOWED + ("Cc", "Ce")):
                raise LawError(f"oleo strut: field '{key}' must be a positive finite number, got {v!r}")
        if self.n < 1.0 or self.n > 2.0:
            raise LawError(f"oleo strut: field 'n' (polytropic index) = {self.n:g} is outside 1-2 "
                           "(1 isothermal, 1.4 adiabatic air)")
        if self.p0 <= self.p_atm:
            raise LawError(f"oleo strut: field 'p0' = {self.p0:g} Pa must exceed p_atm = {self.p_atm:g} Pa "
                           "(the gas must push the strut out at full extension)")
        if self.A_a * self.S >= self.V0:
            raise LawError(f"oleo strut: the stroke S = {self.S:g} m sweeps A_a S = {self.A_a * self.S:g} m^3, "
                           f"not less than the gas volume V0 = {self.V0:g} m^3")

    def force_args(self) -> tuple:
        """The force's parameters; the orifice as ``((Cc + Ce)/2, (Cc - Ce)/2)`` [N s^2/m^2]."""
        return (self.A_a, self.V0, self.p0, self.n, self.p_atm, self.S, 0.5 * (self.Cc + self.Ce),
                0.5 * (self.Cc - self.Ce), self.friction, self.friction_v, self.k_stop, self.c_stop)

    # --- the gas spring in closed form ---
    def gas_force(self, s):
        """Gas force [N] at stroke s [m] from full extension (0 <= s <= S): ``A_a (p0 (V0/(V0 - A_a s))^n - p_atm)``."""
        return self.A_a * (self.p0 * (self.V0 / (self.V0 - self.A_a * s)) ** self.n - self.p_atm)

    def gas_stiffness(self, s):
        """Tangent stiffness of the gas spring [N/m] at stroke s: ``n A_a^2 p(s) / V(s)``."""
        v = self.V0 - self.A_a * s
        return self.n * self.A_a ** 2 * self.p0 * (self.V0 / v) ** self.n / v

    def static_stroke_from_extension(self, load: float) -> float:
        """Stroke s [m] from full extension at which the gas force is ``load`` [N] (closed form; may lie
        outside [0, S], where the end stops would carry part of the load)."""
        p = load / self.A_a + self.p_atm
        if not p > 0.0:
            return -math.inf  # no gas pressure carries it: beyond full extension, on the top stop
        return (self.V0 / self.A_a) * (1.0 - (self.p0 / p) ** (1.0 / self.n))

    def end_stops(self, preload: float) -> tuple:
        """``(x at full extension, x at full compression)`` [m], from the static point of ``preload``."""
        s_w = self.static_stroke_from_extension(preload)
        return -s_w, self.S - s_w

    def stiffness_scale(self, preload: float = 0.0) -> float:
        s = min(max(self.static_stroke_from_extension(preload), 0.0), self.S)
        return float(self.gas_stiffness(s))

    def static_stroke(self, delta_load: float, preload: float = 0.0) -> float:
        """Stroke x [m] at which the spring force is ``preload + delta_load``: closed form within the gas
        range, the generic root where an end stop carries load."""
        s_w = self.static_stroke_from_extension(preload)
        s = self.static_stroke_from_extension(preload + delta_load)
        if 0.0 <= s <= self.S:
            return s - s_w
        return super().static_stroke(delta_load, preload)

    def damper(self, u):
        """Orifice force [N] at stroke rate u: ``Cc u|u|`` (u >= 0) or ``Ce u|u|`` (the seal friction
        scales with the gas force, which needs a load, so it is not in this load-free part)."""
        import numpy as np
        u = np.asarray(u, dtype=float)
        return u * np.abs(u) * np.where(u >= 0.0, self.Cc, self.Ce)

    # --- statistical linearisation (SPEC section 7) ---
    def expectations(self, mu: float, sx: float, su: float, preload: float = 0.0) -> tuple:
        """Gaussian expectations: the orifice in closed form (``C_eq = (Cc + Ce) su sqrt(2/pi)``, mean
        ``(Cc - Ce) su^2/2``, as SPEC section 7 for the quadratic damper), the gas spring, friction and
        end stops by the protocol's Gauss-Hermite quadrature (:meth:`StrutLaw.expectations`)."""
        rest = dataclasses.replace(self, Cc=0.0, Ce=0.0)
        k, c, mean = StrutLaw.expectations(rest, mu, sx, su, preload)
        return (k, c + (self.Cc + self.Ce) * su * SQRT_2_OVER_PI, mean + 0.5 * (self.Cc - self.Ce) * su * su)

    # --- Monte Carlo (SPEC section 10) ---
    def scaled(self, stiffness: float = 1.0, damping: float = 1.0):
        """The gas volume at every pressure divided by ``stiffness`` (V0 / fk at the same p0 and A_a: the
        tangent stiffness ``n A_a^2 p / V`` at any static load times fk, exactly) and Cc, Ce times
        ``damping`` (the orifice's equivalent damping times fc)."""
        return dataclasses.replace(self, V0=self.V0 / stiffness, Cc=self.Cc * damping, Ce=self.Ce * damping)

    # --- calibration (SPEC sections 5, 17) ---
    @classmethod
    def calibration_inputs(cls, ac, key: str) -> dict:
        """The gear's stroke from the aircraft's ``[strut_limits]``: ``extension_m`` (the static stroke
        s_st of the taxi mass from full extension) and ``compression_m`` (S = extension + compression)."""
        from ..aircraft import ParameterError
        if not ac.strut_limits:
            raise ParameterError(f"{ac.source}: missing table 'strut_limits.{key}' (the oleo strut law takes "
                                 "its static stroke and its stroke from it, SPEC section 17)")
        lim = ac.strut_limits[key]
        return {"extension_m": float(lim["extension"]), "compression_m": float(lim["compression"])}

    def calibration_input_values(self, preload: float) -> dict:
        """``extension_m`` (the static stroke from full extension under ``preload``) and ``compression_m``
        (S minus it): what :meth:`calibration_inputs` reads from ``[strut_limits]``, as this law has them."""
        s_w = self.static_stroke_from_extension(preload)
        return {"extension_m": s_w, "compression_m": self.S - s_w}

    @classmethod
    def from_static(cls, W: float, V_st: float, Cc: float, shape: dict):
        """The law whose gas is at pressure ``shape["p_static_pa"]`` and volume V_st [m^3] at the static
        stroke ``shape["extension_m"]`` of the load W [N] (SPEC section 17: A_a = W/(p_st - p_atm),
        V0 = V_st + A_a s_st, p0 = p_st (V_st/V0)^n), with Cc and Ce = r Cc [N s^2/m^2]."""
        p_st, n = float(shape["p_static_pa"]), float(shape["polytropic_n"])
        s_st = float(shape["extension_m"])
        if p_st <= P_ATM_PA:
            raise LawError(f"oleo strut: p_static_pa = {p_st:g} Pa must exceed atmospheric {P_ATM_PA:g} Pa")
        A_a = W / (p_st - P_ATM_PA)
        V0 = V_st + A_a * s_st
        return cls(A_a=A_a, V0=V0, p0=p_st * (V_st / V0) ** n, n=n, p_atm=P_ATM_PA,
                   S=s_st + float(shape["compression_m"]), Cc=Cc, Ce=float(shape["rebound_ratio"]) * Cc,
                   friction=float(shape["friction_ratio"]), friction_v=FRICTION_V_MPS,
                   k_stop=float(shape["stop_stiffness_npm"]), c_stop=float(shape["stop_damping_nspm"]))

    @classmethod
    def closed_form(cls, K: float, C: float, su: float, W: float, shape: dict):
        """SPEC section 17's closed form: V_st from the tangent stiffness at static ``n A_a^2 p_st / V_st
        = K``, Cc from the orifice's linearisation ``C = (1 + r) Cc su sqrt(2/pi)``."""
        shape = {**cls.SHAPE, **shape}
        p_st, n = float(shape["p_static_pa"]), float(shape["polytropic_n"])
        A_a = W / (p_st - P_ATM_PA)
        Cc = C / ((1.0 + float(shape["rebound_ratio"])) * su * SQRT_2_OVER_PI)
        return cls.from_static(W, n * A_a * A_a * p_st / K, Cc, shape)

    @classmethod
    def calibrate(cls, K: float, C: float, sx: float, su: float, shape: dict | None = None,
                  preload: float = 0.0, tol: float = 1e-13, max_iter: int = 200):
        """The law of ``shape`` (with the gear's ``extension_m``, ``compression_m``) whose statistical
        linearisation at (sx, su) under the static load ``preload`` = W is (K, C) (SPEC sections 5, 17).

        From :meth:`closed_form`, V_st and Cc are moved (V_st by K_eq/K, Cc by C/C_eq, a fixed point) at
        fixed p_st, n, r and s_st, so the static stroke of W stays the ``[strut_limits]`` extension. Why
        not the tangent alone: the recoil orifice (Ce > Cc) pumps the strut in by the mean stroke mu of
        SPEC section 7 (17 mm on the B737-800's nose gear), where the stiffening gas spring is stiffer
        than at static; a law whose linearisation is not Table 2's would be recalibrated on every load
        (SPEC section 5). The tangent at static then lies below K by what mu moves it (see the tests).
        """
        from ..statlin import StatLinError
        shape = {**cls.SHAPE, **(shape or {})}
        for key in ("extension_m", "compression_m"):
            if key not in shape:
                raise LawError(f"oleo strut calibration needs the gear's '{key}' ([strut_limits])")
        W = float(preload)
        if not W > 0.0:
            raise LawError(f"oleo strut calibration needs a positive static strut load, got {W!r} N")
        law = cls.closed_form(K, C, su, W, shape)
        V_st = law.V0 - law.A_a * float(shape["extension_m"])
        Cc = law.Cc
        k = c = math.nan
        for _ in range(max_iter):
            k, c, _ = law.linearised(sx, su, 0.0, W)
            if abs(k - K) <= tol * K and abs(c - C) <= tol * C:
                return law
            V_st *= k / K
            Cc *= C / c
            law = cls.from_static(W, V_st, Cc, shape)
        raise StatLinError(f"calibration of the oleo strut law did not converge (K_eq {k:g} vs {K:g}, "
                           f"C_eq {c:g} vs {C:g})")

    def shape(self) -> dict:
        """The shape parameters this law has itself: n, Ce/Cc, friction ratio, end-stop k and c (the
        static pressure depends on the load, so it is not one of them)."""
        return {"polytropic_n": self.n, "rebound_ratio": self.Ce / self.Cc if self.Cc > 0 else math.inf,
                "friction_ratio": self.friction, "stop_stiffness_npm": self.k_stop,
                "stop_damping_nspm": self.c_stop}
