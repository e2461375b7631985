"""The fast engine: the 12-state aircraft ODE integrated by a numba-compiled fixed-step RK4.

The same equations as the Exudyn model of record (SPEC section 12), in SPEC's small-angle geometry
(section 1) and SPEC's DOFs ``X = [zs, theta, phi, zn, zr, zl]``, state ``y = [X, X']``:

- attachment points ``u_n = zs + d theta``, ``u_r = zs - e theta + b phi``, ``u_l = zs - e theta - a phi``;
  strut compression ``x_i = z_i - u_i``, tyre deflection ``y_i = Wt_i/k_i + q_i - z_i`` (Wt_i the static
  wheel load at rest, as :mod:`mbs.model` builds the tyres);
- forces from the run's laws (:func:`mbs.gear.run_laws`, the registry of :mod:`psd_reference.laws`; each
  law's force written once and bound by ``gear.bind(law.force, "numba")``): ``strut.force(x, x', W_i,
  *params)`` and ``tyre.force(y, y', *params)``; W_i is the static strut load at rest (the strut preload
  of :mod:`mbs.model`); linear mode runs the linear laws with Table 2's values;
- Newton with gravity and lift F_L at the CG (SPEC sections 2 and 9, preloads included, so that the state
  is measured from the static equilibrium at rest exactly as in the Exudyn model):
  ``Ms zs'' = -Ms g + F_L + sum Fs_i``, ``Ip theta'' = d Fs_n - e Fs_r - e Fs_l + x_L F_L`` (x_L the lift's
  point ahead of the CG: 0 except for a touchdown),
  ``Ir phi'' = b Fs_r - a Fs_l``, ``m_i z_i'' = -m_i g + Ft_i - Fs_i``.

Inputs are those of :func:`mbs.simulate.run`: one cubic Hermite piece of the road per step
(:func:`mbs.simulate.hermite_pieces`), evaluated at every RK4 stage's own time, as the Exudyn tyres do,
and the lift held over step k at ``F_L(t_k + h/2)``. Parameters travel as one float64 vector
(:func:`pack_parameters`) whose layout comes from the laws in use (:class:`LawSet`: the airframe, then per
gear its head and its strut and tyre laws' force arguments; :data:`PARAM_NAMES` is the default law set's),
so that the compiled loop takes only arrays and floats, and a batch of parameter sets is one (nruns,
nparams) array. The kernels are made per law set: the gear-force function is generated for its laws'
argument counts and offsets, so no parameter name is written in this module.

Two compiled entry points: a single run (:func:`solve`), and a batch over runs (:func:`solve_batch`) that
integrates :data:`LANES` runs side by side, every quantity of the four runs one row of a work array, so
that the compiler puts them into one SIMD register (structure of arrays; ~1.8-2.3x the single-run loop's
throughput per core, bench/bench_mc_overhead.py). Its right-hand side is generated from the law set like
the gear function and performs the single run's operations in the same order, so a batch reproduces single
runs bit for bit (tested). Blocks of runs go through ``prange`` with dynamic scheduling (the default from
two runs up) or a serial loop; bench/bench_engines.py measures both. Python is re-entered between
chunks of steps only (:data:`CHUNK_STEPS`), for progress reporting and so that Ctrl-C stops a run
within a chunk's time (about 20 ms).

Numba's on-disk cache keys a function on its own file and bytecode only, not on the functions it calls:
after an edit of a law a cached kernel would keep running the old law, and another law set would load
the first one's kernels. The kernels are therefore closures over a fingerprint of the law set's code and
layout (:func:`law_fingerprint`), which numba puts into the cache key (see ``_make_kernels``).

References
----------
SPEC.md sections 1, 2, 5, 9, 11, 12; docs/EXUDYN_NOTES.md (last section: the numba RK4 prototype).
"""
from __future__ import annotations

import hashlib
import math
import re
import time
import types

import numpy as np

from profiles.errors import InputError
from psd_reference import laws as registry
from psd_reference.aircraft import GEAR_NAMES, G, static_loads, static_strut_loads
from psd_reference.laws import LINEAR, MODES, NONLINEAR, check_mode  # noqa: F401 (MODES re-exported)

from . import gear
from .simulate import SimulationError

#: steps per compiled call of a single run: ~20 ms of work, the longest Ctrl-C or progress waits
CHUNK_STEPS = 100_000
#: run-steps (runs x steps) per compiled call of a batch (~0.1 s on 2 cores)
CHUNK_RUN_STEPS = 400_000

#: the airframe block of a packed parameter vector (:func:`pack_parameters`); per gear i in (n, r, l) a
#: block follows whose layout comes from the run's laws (:class:`LawSet`)
_AIRFRAME = ("Ms", "Ip", "Ir", "d", "e", "a", "b", "g", "lift_arm")
GEAR_BASE = len(_AIRFRAME)
#: the entries of every gear block before its laws' parameters: unsprung mass [kg], strut preload (static
#: strut load at rest) [N], tyre rest deflection (under the static wheel load at rest) [m]
_GEAR_HEAD = ("m", "strut_preload", "tyre_rest_deflection")
# offsets the kernels read (numba freezes module-level ints as constants)
_MS, _IP, _IR, _D, _E, _A, _B, _G, _XL = range(len(_AIRFRAME))
_M, _WS, _Y0 = range(len(_GEAR_HEAD))


class LawSet(tuple):
    """The law classes of a run: ``(strut n, strut r, strut l, tyre n, tyre r, tyre l)``.

    It fixes the layout of the parameter vector (:meth:`names`: per gear the head, then the strut law's
    force arguments, then the tyre law's prefixed ``tyre_``) and the compiled kernels (one set per law set,
    keyed on its fingerprint in numba's cache).
    """

    def __new__(cls, struts, tyres):
        return super().__new__(cls, tuple(struts) + tuple(tyres))

    @property
    def struts(self) -> tuple:
        return self[:3]

    @property
    def tyres(self) -> tuple:
        return self[3:]

    def gear_offsets(self) -> tuple:
        """``(block start, strut arguments start, tyre arguments start, block length)`` of each gear."""
        out, b = [], GEAR_BASE
        for s_cls, t_cls in zip(self.struts, self.tyres):
            ns, nt = len(s_cls.force_arg_names()), len(t_cls.force_arg_names())
            out.append((b, b + len(_GEAR_HEAD), b + len(_GEAR_HEAD) + ns, len(_GEAR_HEAD) + ns + nt))
            b += out[-1][3]
        return tuple(out)

    def names(self) -> tuple:
        """Name of every entry of a packed parameter vector (e.g. ``k1_n``, ``tyre_k_r``)."""
        out = list(_AIRFRAME)
        for g, s_cls, t_cls in zip(GEAR_NAMES, self.struts, self.tyres):
            out += [f"{n}_{g}" for n in _GEAR_HEAD]
            out += [f"{n}_{g}" for n in s_cls.force_arg_names()]
            out += [f"tyre_{n}_{g}" for n in t_cls.force_arg_names()]
        return tuple(out)

    def size(self) -> int:
        return len(self.names())

    def describe(self) -> str:
        return ", ".join(f"{g}: {s.name}/{t.name}" for g, s, t in zip(GEAR_NAMES, self.struts, self.tyres))


def default_lawset(mode: str = NONLINEAR) -> LawSet:
    """The law set of a run of an aircraft that names no law: the default strut and tyre laws, or the
    linear ones (SPEC sections 5, 11)."""
    check_mode(mode)
    if mode == LINEAR:
        return LawSet((registry.LINEAR_STRUT,) * 3, (registry.LINEAR_TYRE,) * 3)
    return LawSet((registry.strut_law(registry.DEFAULT_STRUT_LAW),) * 3,
                  (registry.tyre_law(registry.DEFAULT_TYRE_LAW),) * 3)


def lawset_of(ac, mode: str = NONLINEAR, laws=None) -> LawSet:
    """The law set of a run of ``ac`` in ``mode`` with strut laws ``laws`` (:func:`mbs.gear.run_laws`)."""
    struts, tyres = gear.run_laws(ac, mode, laws)
    return LawSet(map(type, struts), map(type, tyres))


def _resolve_lawset(mode, lawset) -> LawSet:
    """``lawset``, or the default law set of ``mode`` (which may itself be a LawSet)."""
    if lawset is not None:
        return lawset
    if isinstance(mode, LawSet):
        return mode
    if mode not in MODES:
        raise InputError(f"unknown fast-engine mode {mode!r}; valid: {', '.join(MODES)}")
    return default_lawset(mode)


#: the default nonlinear law set's parameter layout
PARAM_NAMES = default_lawset(NONLINEAR).names()
NPARAMS = len(PARAM_NAMES)


class FastEngineError(SimulationError):
    """The fast engine's state stopped being finite; ``t_reached`` [s] is the last finite instant.

    ``runs`` lists the failed run indices of a batch (``(0,)`` for a single run). A
    :class:`mbs.simulate.SimulationError` (a RuntimeError), so code that handles a failed Exudyn run
    (a Monte Carlo sample, a CLI command) handles a failed fast run the same way.
    """

    def __init__(self, message: str, t_reached: float, runs=(0,)):
        super().__init__(message, t_reached)
        self.runs = tuple(runs)


class FastEngineCompileError(RuntimeError):
    """numba is missing or could not compile a kernel (one line: the kernel and numba's first reason)."""


# --- parameters -----------------------------------------------------------------------------------------
def pack_parameters(ac, mode: str = NONLINEAR, laws=None, lift_arm: float = 0.0) -> np.ndarray:
    """The parameter vector of one aircraft, laid out as ``lawset_of(ac, mode, laws).names()``.

    Parameters
    ----------
    ac : psd_reference.aircraft.Aircraft
        At the run's mass case (SPEC section 4). The preloads follow from it: strut preload = static
        strut load at rest [N], tyre rest deflection under the static wheel load at rest [m] (SPEC
        section 3), so a Monte Carlo sample should be packed from its own ``ac.replace(...)``, never by
        editing ``Ms`` in a packed vector.
    mode : {"nonlinear", "linear"}
    laws : (strut law n, r, l), optional
        Nonlinear strut laws (SPEC section 5); default :func:`mbs.gear.gear_laws` (the file's, or
        recalibrated if stale), as the Exudyn model. Linear mode runs Table 2's linear laws.
    lift_arm : float
        Where the lift acts, ahead of the CG [m] (0: at the CG, SPEC section 9; a touchdown's at the whole
        aircraft's CG, :class:`mbs.scenarios.TouchdownScenario`).

    Returns
    -------
    ndarray
        SI units; each law's parameters in the units of its force arguments.
    """
    if mode not in MODES:
        raise InputError(f"unknown fast-engine mode {mode!r}; valid: {', '.join(MODES)}")
    struts, tyres = gear.run_laws(ac, mode, laws)
    wt = static_loads(ac)
    ws = static_strut_loads(ac)
    p = [ac.Ms, ac.Ip, ac.Ir, ac.d, ac.e, ac.a, ac.b, G, float(lift_arm)]
    for i in range(3):
        p += [ac.unsprung_masses[i], ws[i], tyres[i].rest_deflection(wt[i])]
        p += list(struts[i].force_args()) + list(tyres[i].force_args())
    return np.array(p, dtype=np.float64)


# --- the compiled kernels ---------------------------------------------------------------------------------
def law_fingerprint(lawset: LawSet | None = None) -> int:
    """A 56-bit hash of the code of a law set's forces, its layout, the numba primitives and the generated
    gear function (part of the kernels' cache key; default: the default nonlinear law set)."""
    lawset = default_lawset(NONLINEAR) if lawset is None else lawset
    h = hashlib.sha256()

    def add(code):
        h.update(code.co_code)
        h.update(repr(code.co_names).encode())
        for c in code.co_consts:
            if isinstance(c, types.CodeType):
                add(c)
            else:
                h.update(repr(c).encode())

    for cls in lawset:
        h.update(f"{cls.__module__}.{cls.__qualname__}".encode())
        add(cls.force.__code__)
    for fn in (gear._numba_primitives, gear.bind):
        add(fn.__code__)
    h.update(_gear_pair_source(lawset).encode())
    h.update(_lanes_rhs_source(lawset).encode())
    return int.from_bytes(h.digest()[:7], "little")


def _gear_pair_source(lawset: LawSet) -> str:
    """Source of the gear-force function of a law set: per gear its strut and tyre laws on its offsets."""
    lines = ["def gear_pair(p, i, x, xd, qz, qzd):",
             '    """Strut and tyre force [N] of gear i at stroke x, rate xd, road minus wheel qz = q - z, rate qzd."""']
    for i, (b, s0, t0, _) in enumerate(lawset.gear_offsets()):
        ns = len(lawset.struts[i].force_arg_names())
        nt = len(lawset.tyres[i].force_arg_names())
        sargs = "".join(f", p[{s0 + j}]" for j in range(ns))
        targs = "".join(f", p[{t0 + j}]" for j in range(nt))
        lines += [f"    {'if' if i == 0 else 'elif' if i == 1 else 'else'}{f' i == {i}' if i < 2 else ''}:",
                  f"        fs = _strut_{i}(x, xd, p[{b + _WS}]{sargs})",
                  # the tyre deflection y_rest + q - z, as the Exudyn tyre forms it
                  f"        ft = _tyre_{i}(p[{b + _Y0}] + qz, qzd{targs})"]
    lines.append("    return fs, ft")
    return "\n".join(lines) + "\n"


#: runs integrated side by side by the batch kernels: one AVX2 register of float64 (bench/bench_engines.py:
#: 4 lanes gave 2.3x the per-run loop's throughput per core, 8 and 16 lanes 2.0-2.1x)
LANES = 4


def _lanes_layout(lawset: LawSet) -> dict:
    """Rows of the batch kernels' work array (``rows * LANES`` floats, lane r of row i at ``i * LANES + r``).

    P: the packed parameters; Y: the state; T: a stage's trial state; S1..S4: the four stage slopes;
    Q0, QH, Q1: road (q, q') at tau = 0, h/2, h (n, r, l, then the rates); FL: the step's lift; N: the new
    state; SUM: its sum (the finiteness test).
    """
    n = lawset.size()
    rows = {"P": 0, "Y": n, "T": n + 12}
    for m in range(4):
        rows[f"S{m + 1}"] = n + 24 + 12 * m
    rows["Q0"], rows["QH"], rows["Q1"] = n + 72, n + 78, n + 84
    rows["FL"], rows["N"], rows["SUM"] = n + 90, n + 91, n + 103
    rows["size"] = n + 104
    return rows


def _lanes_rhs_source(lawset: LawSet) -> str:
    """Source of the batch kernels' right-hand side: :func:`_make_kernels`' ``derivs`` (the same operations
    in the same order, so a lane is bit for bit a single run) for LANES runs side by side, every operand a
    row of one work array at compile-time offsets (:func:`_lanes_layout`), which lets LLVM put the lanes in
    one SIMD register (numba proves no aliasing between rows it can address by constants)."""
    L, rows = LANES, _lanes_layout(lawset)

    def w(row, extra=""):
        return f"W[({row}{extra}) * {L} + r]"

    P = rows["P"]
    I = "        "
    out = ["def rhs_lanes(W, yrow, srow, qrow):",
           '    """Slopes of LANES runs: state at rows yrow.., road at qrow.., lift at FL, into rows srow.."""',
           f"    for r in range({L}):",
           I + ", ".join(f"y{j}" for j in range(12)) + " = " + ", ".join(w("yrow", f" + {j}") for j in range(12)),
           I + "qn, qr, ql, dqn, dqr, dql = " + ", ".join(w("qrow", f" + {j}") for j in range(6)),
           I + f"fl = {w(rows['FL'])}",
           I + f"d, e, a, b = {w(P + _D)}, {w(P + _E)}, {w(P + _A)}, {w(P + _B)}",
           I + "un, ur, ul = y0 + d * y1, y0 - e * y1 + b * y2, y0 - e * y1 - a * y2",
           I + "dun, dur, dul = y6 + d * y7, y6 - e * y7 + b * y8, y6 - e * y7 - a * y8"]
    for i, (g, z, v, u, du, q, dq) in enumerate((("n", "y3", "y9", "un", "dun", "qn", "dqn"),
                                                  ("r", "y4", "y10", "ur", "dur", "qr", "dqr"),
                                                  ("l", "y5", "y11", "ul", "dul", "ql", "dql"))):
        b0, s0, t0, _ = lawset.gear_offsets()[i]
        sargs = "".join(", " + w(P + s0 + j) for j in range(len(lawset.struts[i].force_arg_names())))
        targs = "".join(", " + w(P + t0 + j) for j in range(len(lawset.tyres[i].force_arg_names())))
        out += [I + f"fs{g} = _strut_lane_{i}({z} - {u}, {v} - {du}, {w(P + b0 + _WS)}{sargs})",
                I + f"ft{g} = _tyre_lane_{i}({w(P + b0 + _Y0)} + ({q} - {z}), {dq} - {v}{targs})"]
    out.append(I + f"grav = {w(P + _G)}")
    out += [I + f"{w('srow', f' + {j}')} = y{6 + j}" for j in range(6)]
    m0, m1, m2 = (P + b + _M for b, *_ in lawset.gear_offsets())
    out += [I + f"{w('srow', ' + 6')} = (fsn + fsr + fsl + fl) / {w(P + _MS)} - grav",
            I + f"{w('srow', ' + 7')} = (d * fsn - e * (fsr + fsl) + {w(P + _XL)} * fl) / {w(P + _IP)}",
            I + f"{w('srow', ' + 8')} = (b * fsr - a * fsl) / {w(P + _IR)}",
            I + f"{w('srow', ' + 9')} = (ftn - fsn) / {w(m0)} - grav",
            I + f"{w('srow', ' + 10')} = (ftr - fsr) / {w(m1)} - grav",
            I + f"{w('srow', ' + 11')} = (ftl - fsl) / {w(m2)} - grav"]
    return "\n".join(out) + "\n"


def _inline_law(fn):
    """A law's force for the lanes kernels: numba primitives, inlined (so that LLVM sees one loop body)."""
    import numba

    ns = {**fn.__globals__, **gear._numba_primitives()}
    out = types.FunctionType(fn.__code__, ns, fn.__name__, fn.__defaults__)
    return numba.njit(inline="always", error_model="numpy")(out)


_KERNELS: dict = {}
#: first call of each kernel in this process: {"name": {"seconds": s, "from_cache": bool}}
_FIRST_CALL: dict = {}


def _make_kernels(law_key: int, lawset: LawSet):
    """Compile-on-first-call kernels (numba.njit, cache=True) of one law set.

    Every cached kernel is a closure over ``law_key`` only: numba hashes a cached function's closure cells
    into its cache key, so an edited law, or another law set, gets new cache entries instead of stale
    ones. Kernels call each other and the laws through globals, not closure cells (a dispatcher in a
    closure cell pickles differently in every process, which would defeat the cache): each law set's
    kernels get their own globals namespace, so law sets do not see each other's functions. The gear
    function is generated for the law set (its laws' argument counts and offsets) and compiled into the
    cached kernels that call it.
    """
    import numba

    ns = dict(globals())
    for i, cls in enumerate(lawset):
        kind, j = ("strut", i) if i < 3 else ("tyre", i - 3)
        ns[f"_{kind}_{j}"] = gear.bind(cls.force, "numba")
    jit = numba.njit(cache=True)

    tag = f"_{law_key:x}"

    def rebind(fn):
        """``fn`` with the law set's namespace as its globals and the law set's tag in its name.

        The name matters: numba names a compiled function's symbol after its qualified name and a
        per-process counter, so two law sets' kernels loaded from the cache (compiled in different
        processes) could carry the same symbols and one would call the other's functions.
        """
        out = types.FunctionType(fn.__code__, ns, fn.__name__ + tag, fn.__defaults__, fn.__closure__)
        out.__qualname__, out.__doc__ = fn.__qualname__ + tag, fn.__doc__
        return out

    exec(compile(_gear_pair_source(lawset), f"<fast_engine gear_pair {law_key:x}>", "exec"), ns)
    gear_pair = ns["gear_pair"]
    gear_pair.__name__ = gear_pair.__qualname__ = "gear_pair" + tag
    ns["_gear_pair_nb"] = numba.njit(gear_pair)

    def derivs(p, y, qn, qr, ql, dqn, dqr, dql, lift, dy):
        """dy = y' of SPEC section 2's equations with preloads and gravity (module docstring)."""
        _key = law_key  # noqa: F841 (in the cache key)
        d, e, a, b = p[_D], p[_E], p[_A], p[_B]
        zs, th, ph, zn, zr, zl = y[0], y[1], y[2], y[3], y[4], y[5]
        vs, vth, vph, vn, vr, vl = y[6], y[7], y[8], y[9], y[10], y[11]
        # SPEC section 1: attachment points, strut compression x_i = z_i - u_i
        un, ur, ul = zs + d * th, zs - e * th + b * ph, zs - e * th - a * ph
        dun, dur, dul = vs + d * vth, vs - e * vth + b * vph, vs - e * vth - a * vph
        fsn, ftn = _gear_pair_nb(p, 0, zn - un, vn - dun, qn - zn, dqn - vn)  # noqa: F821
        fsr, ftr = _gear_pair_nb(p, 1, zr - ur, vr - dur, qr - zr, dqr - vr)  # noqa: F821
        fsl, ftl = _gear_pair_nb(p, 2, zl - ul, vl - dul, ql - zl, dql - vl)  # noqa: F821
        grav = p[_G]
        for j in range(6):
            dy[j] = y[6 + j]
        dy[6] = (fsn + fsr + fsl + lift) / p[_MS] - grav
        dy[7] = (d * fsn - e * (fsr + fsl) + p[_XL] * lift) / p[_IP]
        dy[8] = (b * fsr - a * fsl) / p[_IR]
        dy[9] = (ftn - fsn) / p[_M0] - grav  # noqa: F821
        dy[10] = (ftr - fsr) / p[_M1] - grav  # noqa: F821
        dy[11] = (ftl - fsl) / p[_M2] - grav  # noqa: F821

    for i, (b, *_rest) in enumerate(lawset.gear_offsets()):
        ns[f"_M{i}"] = b + _M
    derivs = jit(rebind(derivs))
    ns["_derivs_nb"] = derivs

    def road(c, tau):
        """Road (q_n, q_r, q_l) [m] and (q_n', q_r', q_l') [m/s] at tau [s] into the step of pieces row c.

        Gear i's cubic is ``c[o] + c[o+1] tau + c[o+2] tau^2 + c[o+3] tau^3``, o = 1 + 4 i (:func:`solve`).
        """
        _key = law_key  # noqa: F841
        qn = c[1] + tau * (c[2] + tau * (c[3] + tau * c[4]))
        qr = c[5] + tau * (c[6] + tau * (c[7] + tau * c[8]))
        ql = c[9] + tau * (c[10] + tau * (c[11] + tau * c[12]))
        dqn = c[2] + tau * (2.0 * c[3] + tau * 3.0 * c[4])
        dqr = c[6] + tau * (2.0 * c[7] + tau * 3.0 * c[8])
        dql = c[10] + tau * (2.0 * c[11] + tau * 3.0 * c[12])
        return qn, qr, ql, dqn, dqr, dql

    ns["_road_nb"] = jit(rebind(road))

    def advance(p, pieces, lift, k0, k1, ratio, h, y, X, V):
        """RK4 steps k0..k1-1 of one run, in place on y; rows of X, V at every ratio-th step.

        Returns -1, or the index of the step after which the state stopped being finite (y then holds
        the last finite state).
        """
        _key = law_key  # noqa: F841
        s1 = np.empty(12)
        s2 = np.empty(12)
        s3 = np.empty(12)
        s4 = np.empty(12)
        yt = np.empty(12)
        half = 0.5 * h
        sixth = h / 6.0
        use_lift = lift.shape[0] > 0
        for k in range(k0, k1):
            c = pieces[k]
            fl = lift[k] if use_lift else 0.0
            # stage 1 at tau = 0: q = c0, q' = c1
            _derivs_nb(p, y, c[1], c[5], c[9], c[2], c[6], c[10], fl, s1)  # noqa: F821
            for j in range(12):
                yt[j] = y[j] + half * s1[j]
            # stages 2 and 3 at tau = h/2, stage 4 at tau = h (the road at that instant, as the Exudyn tyres see it)
            qn, qr, ql, dqn, dqr, dql = _road_nb(c, half)  # noqa: F821
            _derivs_nb(p, yt, qn, qr, ql, dqn, dqr, dql, fl, s2)  # noqa: F821
            for j in range(12):
                yt[j] = y[j] + half * s2[j]
            _derivs_nb(p, yt, qn, qr, ql, dqn, dqr, dql, fl, s3)  # noqa: F821
            for j in range(12):
                yt[j] = y[j] + h * s3[j]
            qn, qr, ql, dqn, dqr, dql = _road_nb(c, h)  # noqa: F821
            _derivs_nb(p, yt, qn, qr, ql, dqn, dqr, dql, fl, s4)  # noqa: F821
            total = 0.0
            for j in range(12):
                yt[j] = y[j] + sixth * (s1[j] + 2.0 * (s2[j] + s3[j]) + s4[j])
                total += yt[j]
            # one test per step: a NaN or an infinity anywhere makes the sum NaN or infinite
            if not abs(total) < np.inf:
                return k
            for j in range(12):
                y[j] = yt[j]
            if (k + 1) % ratio == 0:
                r = (k + 1) // ratio
                for j in range(6):
                    X[r, j] = y[j]
                    V[r, j] = y[6 + j]
        return -1

    advance = jit(rebind(advance))
    ns["_advance_nb"] = advance

    # --- the batch kernels: LANES runs side by side in one work array (_lanes_layout) -----------------------
    rows = _lanes_layout(lawset)
    for i, cls in enumerate(lawset):
        kind, j = ("strut", i) if i < 3 else ("tyre", i - 3)
        ns[f"_{kind}_lane_{j}"] = _inline_law(cls.force)
    for name in ("P", "Y", "T", "S1", "S2", "S3", "S4", "Q0", "QH", "Q1", "FL", "N", "SUM"):
        ns[f"_R{name}"] = rows[name]
    ns["_NROWS"], ns["_L"] = rows["size"], LANES
    exec(compile(_lanes_rhs_source(lawset), f"<fast_engine rhs_lanes {law_key:x}>", "exec"), ns)  # noqa: S102
    rhs_lanes = ns["rhs_lanes"]
    rhs_lanes.__name__ = rhs_lanes.__qualname__ = "rhs_lanes" + tag
    ns["_rhs_lanes_nb"] = numba.njit(inline="always", error_model="numpy")(rhs_lanes)

    def road_lanes(W, pieces, r0, nreal, k, half, h):
        """Road of the block's lanes in step k at tau = 0, h/2, h into rows Q0, QH, Q1 (as ``road``; each
        lane's own pieces, or the shared ones)."""
        _key = law_key  # noqa: F841
        npc = pieces.shape[0]
        if npc == 1:  # one road for every lane (a Monte Carlo study's fixed profile): evaluated once
            c = pieces[0, k]
            _road_row_nb(W, c, half, _RQH, 0)  # noqa: F821
            _road_row_nb(W, c, h, _RQ1, 0)  # noqa: F821
            for m in range(6):
                q0 = c[1 + 4 * (m % 3)] if m < 3 else c[2 + 4 * (m % 3)]
                qh = W[(_RQH + m) * _L]  # noqa: F821
                q1 = W[(_RQ1 + m) * _L]  # noqa: F821
                for r in range(_L):  # noqa: F821
                    W[(_RQ0 + m) * _L + r] = q0  # noqa: F821
                    W[(_RQH + m) * _L + r] = qh  # noqa: F821
                    W[(_RQ1 + m) * _L + r] = q1  # noqa: F821
            return
        for r in range(_L):  # noqa: F821
            c = pieces[min(r0 + min(r, nreal - 1), npc - 1), k]
            # tau = 0: q = c0, q' = c1 (as advance's stage 1)
            W[(_RQ0 + 0) * _L + r] = c[1]  # noqa: F821
            W[(_RQ0 + 1) * _L + r] = c[5]  # noqa: F821
            W[(_RQ0 + 2) * _L + r] = c[9]  # noqa: F821
            W[(_RQ0 + 3) * _L + r] = c[2]  # noqa: F821
            W[(_RQ0 + 4) * _L + r] = c[6]  # noqa: F821
            W[(_RQ0 + 5) * _L + r] = c[10]  # noqa: F821
            _road_row_nb(W, c, half, _RQH, r)  # noqa: F821
            _road_row_nb(W, c, h, _RQ1, r)  # noqa: F821

    def road_row(W, c, tau, qrow, r):
        """``road`` of the pieces row c at tau into lane r of rows qrow.. (q n, r, l, then q')."""
        _key = law_key  # noqa: F841
        W[(qrow + 0) * _L + r] = c[1] + tau * (c[2] + tau * (c[3] + tau * c[4]))  # noqa: F821
        W[(qrow + 1) * _L + r] = c[5] + tau * (c[6] + tau * (c[7] + tau * c[8]))  # noqa: F821
        W[(qrow + 2) * _L + r] = c[9] + tau * (c[10] + tau * (c[11] + tau * c[12]))  # noqa: F821
        W[(qrow + 3) * _L + r] = c[2] + tau * (2.0 * c[3] + tau * 3.0 * c[4])  # noqa: F821
        W[(qrow + 4) * _L + r] = c[6] + tau * (2.0 * c[7] + tau * 3.0 * c[8])  # noqa: F821
        W[(qrow + 5) * _L + r] = c[10] + tau * (2.0 * c[11] + tau * 3.0 * c[12])  # noqa: F821

    ns["_road_row_nb"] = numba.njit(inline="always", error_model="numpy")(rebind(road_row))
    ns["_road_lanes_nb"] = numba.njit(inline="always", error_model="numpy")(rebind(road_lanes))

    def advance_lanes(W, pieces, lift, r0, nreal, k0, k1, ratio, h, X, V, status):
        """RK4 steps k0..k1-1 of the block of runs r0..r0+nreal-1 (lanes past nreal repeat the last run):
        :func:`advance` lane by lane, the same operations in the same order. A lane whose state stops being
        finite keeps its last finite state and records the step in status (its run, like advance's)."""
        _key = law_key  # noqa: F841
        half = 0.5 * h
        sixth = h / 6.0
        use_lift = lift.shape[1] > 0
        nlift = lift.shape[0]
        for r in range(_L):  # noqa: F821
            W[_RFL * _L + r] = 0.0  # noqa: F821
        for k in range(k0, k1):
            if use_lift:
                for r in range(_L):  # noqa: F821
                    W[_RFL * _L + r] = lift[min(r0 + min(r, nreal - 1), nlift - 1), k]  # noqa: F821
            _road_lanes_nb(W, pieces, r0, nreal, k, half, h)  # noqa: F821
            _rhs_lanes_nb(W, _RY, _RS1, _RQ0)  # noqa: F821
            for j in range(12):
                for r in range(_L):  # noqa: F821
                    W[(_RT + j) * _L + r] = W[(_RY + j) * _L + r] + half * W[(_RS1 + j) * _L + r]  # noqa: F821
            _rhs_lanes_nb(W, _RT, _RS2, _RQH)  # noqa: F821
            for j in range(12):
                for r in range(_L):  # noqa: F821
                    W[(_RT + j) * _L + r] = W[(_RY + j) * _L + r] + half * W[(_RS2 + j) * _L + r]  # noqa: F821
            _rhs_lanes_nb(W, _RT, _RS3, _RQH)  # noqa: F821
            for j in range(12):
                for r in range(_L):  # noqa: F821
                    W[(_RT + j) * _L + r] = W[(_RY + j) * _L + r] + h * W[(_RS3 + j) * _L + r]  # noqa: F821
            _rhs_lanes_nb(W, _RT, _RS4, _RQ1)  # noqa: F821
            for j in range(12):
                for r in range(_L):  # noqa: F821
                    W[(_RN + j) * _L + r] = W[(_RY + j) * _L + r] + sixth * (  # noqa: F821
                        W[(_RS1 + j) * _L + r] + 2.0 * (W[(_RS2 + j) * _L + r] + W[(_RS3 + j) * _L + r])  # noqa: F821
                        + W[(_RS4 + j) * _L + r])  # noqa: F821
            # one test per step and lane: a NaN or an infinity anywhere makes the lane's sum NaN or infinite
            for r in range(_L):  # noqa: F821
                W[_RSUM * _L + r] = 0.0  # noqa: F821
            for j in range(12):
                for r in range(_L):  # noqa: F821
                    W[_RSUM * _L + r] += W[(_RN + j) * _L + r]  # noqa: F821
            finite = True
            for r in range(_L):  # noqa: F821
                finite = finite and abs(W[_RSUM * _L + r]) < np.inf  # noqa: F821
            if finite:
                for j in range(12):
                    for r in range(_L):  # noqa: F821
                        W[(_RY + j) * _L + r] = W[(_RN + j) * _L + r]  # noqa: F821
            else:
                for r in range(_L):  # noqa: F821
                    if abs(W[_RSUM * _L + r]) < np.inf:  # noqa: F821
                        for j in range(12):
                            W[(_RY + j) * _L + r] = W[(_RN + j) * _L + r]  # noqa: F821
                    elif r < nreal and status[r0 + r] < 0:
                        status[r0 + r] = k
            if (k + 1) % ratio == 0:
                row = (k + 1) // ratio
                for r in range(nreal):
                    if status[r0 + r] < 0:
                        for j in range(6):
                            X[r0 + r, row, j] = W[(_RY + j) * _L + r]  # noqa: F821
                            V[r0 + r, row, j] = W[(_RY + 6 + j) * _L + r]  # noqa: F821

    ns["_advance_lanes_nb"] = numba.njit(error_model="numpy")(rebind(advance_lanes))

    def batch_source(loop):
        """The batch kernel over blocks of LANES runs with ``loop`` = prange or range (one body, two
        compilations)."""
        def batch(P, pieces, lift, k0, k1, ratio, h, Y, X, V, status):
            _key = law_key  # noqa: F841
            nruns = Y.shape[0]
            nblocks = (nruns + _L - 1) // _L  # noqa: F821
            for bb in loop(nblocks):
                # a prange index is unsigned: mixed with signed sizes it would type as float64
                r0 = np.int64(bb) * _L  # noqa: F821
                nreal = min(_L, nruns - r0)  # noqa: F821
                live = False
                for r in range(nreal):
                    live = live or status[r0 + r] < 0
                if not live:
                    continue
                W = np.empty(_NROWS * _L)  # noqa: F821
                for r in range(_L):  # noqa: F821
                    src = r0 + min(r, nreal - 1)
                    # each input is shared (leading size 1) or per run (size nruns)
                    ip = min(src, P.shape[0] - 1)
                    for i in range(P.shape[1]):
                        W[(_RP + i) * _L + r] = P[ip, i]  # noqa: F821
                    for j in range(12):
                        W[(_RY + j) * _L + r] = Y[src, j]  # noqa: F821
                _advance_lanes_nb(W, pieces, lift, r0, nreal, k0, k1, ratio, h, X, V, status)  # noqa: F821
                for r in range(nreal):
                    for j in range(12):
                        Y[r0 + r, j] = W[(_RY + j) * _L + r]  # noqa: F821
        return batch

    batch_parallel = numba.njit(cache=True, parallel=True, error_model="numpy")(rebind(batch_source(numba.prange)))
    batch_serial = numba.njit(cache=True, error_model="numpy")(rebind(batch_source(range)))
    return types.SimpleNamespace(derivs=derivs, advance=advance, batch_parallel=batch_parallel,
                                 batch_serial=batch_serial, lawset=lawset)


def _kernels(lawset: LawSet | None = None):
    """The kernels of a law set (default: the default nonlinear one), made on first use."""
    lawset = default_lawset(NONLINEAR) if lawset is None else lawset
    if lawset not in _KERNELS:
        try:
            _KERNELS[lawset] = _make_kernels(law_fingerprint(lawset), lawset)
        except ImportError as exc:
            raise FastEngineCompileError(f"the fast engine needs numba: {exc}") from None
    return _KERNELS[lawset]


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _compile_message(name: str, exc: Exception) -> str:
    """One line: the kernel and the first informative line of numba's report."""
    lines = [ln.strip() for ln in _ANSI.sub("", str(exc)).splitlines() if ln.strip()]
    informative = [i for i, ln in enumerate(lines) if not ln.startswith("Failed in")]
    j = informative[0] if informative else 0
    reason = " ".join(lines[j:j + 2]) if lines and lines[j].endswith(":") else (lines[j] if lines else "")
    return f"numba could not compile the fast engine's {name} kernel: {type(exc).__name__}: {reason[:300]}"


def _compiled_call(name: str, fn, *args):
    """Call a kernel; its first call (compile or cache load) is timed, a numba failure becomes one line."""
    from numba.core.errors import NumbaError

    first = name not in _FIRST_CALL
    t0 = time.perf_counter()
    try:
        out = fn(*args)
    except NumbaError as exc:
        raise FastEngineCompileError(_compile_message(name, exc)) from None
    if first:
        stats = getattr(fn, "stats", None)
        hits = sum(stats.cache_hits.values()) if stats is not None else 0
        _FIRST_CALL[name] = {"seconds": time.perf_counter() - t0, "from_cache": bool(hits)}
    return out


def compile_time() -> dict:
    """First-call wall time [s] of each kernel used in this process (compile, or load from numba's cache).

    Returns ``{"single" | "batch_parallel" | "batch_serial": {"seconds": s, "from_cache": bool}}``; a
    kernel appears once it has been called (:func:`warm_up` calls them on a tiny problem, so its figures are
    compile times).
    """
    return {k: dict(v) for k, v in _FIRST_CALL.items()}


def warm_up(batch: bool = True, lawset: LawSet | None = None) -> dict:
    """Compile (or load from cache) the kernels of a law set (default: the default nonlinear one) on a
    4-step problem; returns :func:`compile_time`.

    ``batch``: also the batch kernels (parallel and serial), which a sweep needs.
    """
    lawset = default_lawset(NONLINEAR) if lawset is None else lawset
    pieces = np.zeros((4, 13))
    pieces[:, 0] = 1e-4 * np.arange(4)
    # unit parameters (masses, inertias, the laws' own): any finite problem compiles the same code, and
    # no law divides by zero
    p = np.ones(lawset.size())
    x0 = np.zeros(6)
    _solve_packed(p, lawset, pieces, 1e-4, 2, None, x0, x0, None)
    if batch:
        for parallel in (True, False):
            solve_batch(p[None, :], lawset, pieces, 1e-4, 2, None, x0, x0, parallel=parallel)
    return compile_time()


# --- input checks -------------------------------------------------------------------------------------------
def _check_grid(pieces: np.ndarray, step: float, ratio) -> tuple:
    """(nsteps, n_out, ratio) after checking the step grid the pieces were built on."""
    if not (isinstance(step, (int, float, np.floating)) and math.isfinite(step) and step > 0):
        raise InputError(f"step must be a positive number of seconds, got {step!r}")
    if int(ratio) != ratio or ratio < 1:
        raise InputError(f"ratio (steps per output row) must be a positive integer, got {ratio!r}")
    ratio = int(ratio)
    nsteps = pieces.shape[-2]
    if nsteps < ratio or nsteps % ratio:
        raise InputError(f"{nsteps} steps is not a positive multiple of ratio {ratio}")
    t0 = pieces[..., 0]
    dt = np.diff(t0, axis=-1)
    if dt.size and not np.all(np.abs(dt - step) <= 1e-6 * step):
        raise InputError(f"the pieces' start times are not spaced by the step {step:g} s "
                         "(build them with mbs.simulate.hermite_pieces on the step grid)")
    return nsteps, nsteps // ratio, ratio


def _as_array(a, name: str, shapes: tuple) -> np.ndarray:
    """C-contiguous float64 array of one of the allowed shapes (a shape entry None matches any size)."""
    arr = np.ascontiguousarray(a, dtype=np.float64)
    for shape in shapes:
        if arr.ndim == len(shape) and all(s is None or s == n for s, n in zip(shape, arr.shape)):
            return arr
    raise InputError(f"{name} has shape {arr.shape}; expected one of {', '.join(map(str, shapes))}")


def _failure(t: float, k: int, nsteps: int, step: float, runs=(0,)) -> FastEngineError:
    which = "" if tuple(runs) == (0,) else f" in run(s) {', '.join(map(str, runs[:10]))}"
    return FastEngineError(
        f"the fast engine's state stopped being finite{which} at t = {t:.4f} s (step {k} of {nsteps}); "
        f"try a smaller step (now {step:g} s) or a smoother/lower roughness profile", t, runs)


# --- the solvers -------------------------------------------------------------------------------------------
def solve(ac, mode, laws, pieces, step, ratio, lift_per_step, x0, v0, progress=None, lift_arm: float = 0.0):
    """Integrate one run with fixed-step RK4 (the Exudyn engine's equations, SPEC section 12).

    Parameters
    ----------
    ac : psd_reference.aircraft.Aircraft
        At the run's mass case.
    mode : {"nonlinear", "linear"}
        The aircraft's laws (SPEC section 5), or Table 2 linear struts and tyres about static (the tyre
        may pull).
    laws : (strut law n, r, l) or None
        Nonlinear strut laws; None: :func:`mbs.gear.gear_laws` of ``ac`` (as :func:`mbs.simulate.run`).
    pieces : ndarray (nsteps, 13)
        :func:`mbs.simulate.hermite_pieces` on the step grid: row k = [t_k, c0..c3 (n), c0..c3 (r),
        c0..c3 (l)], road ``q_i = c0 + c1 tau + c2 tau^2 + c3 tau^3`` [m] with ``tau = t - t_k`` [s].
    step : float
        RK4 step h [s]; the pieces' start times must be spaced by it.
    ratio : int
        Steps per output row; nsteps must be a multiple of it.
    lift_per_step : ndarray (nsteps,) or None
        Lift at the CG held over step k [N] (``scenario.lift(t_k + h/2)``, SPEC section 9); None: no lift.
    x0, v0 : array (6,)
        Initial state in SPEC DOFs [zs, theta, phi, zn, zr, zl] [m, rad] and rates [m/s, rad/s], measured
        from the static equilibrium at rest (e.g. ``mbs.model.static_state(...).X`` and zeros).
    progress : callable(done_steps, total_steps), optional
        Called after every chunk of :data:`CHUNK_STEPS` steps.
    lift_arm : float
        The lift acts this far ahead of the CG [m] (:func:`pack_parameters`).

    Returns
    -------
    X, V : ndarray (nsteps/ratio + 1, 6)
        State and rates at t_0 + j ratio h; row 0 is (x0, v0).

    Raises
    ------
    FastEngineError
        If the state stops being finite (message and ``t_reached`` give the time).
    FastEngineCompileError
        If numba is missing or cannot compile the kernel.
    """
    if mode not in MODES:
        raise InputError(f"unknown fast-engine mode {mode!r}; valid: {', '.join(MODES)}")
    if mode == NONLINEAR and laws is None:
        laws = gear.gear_laws(ac)
    return _solve_packed(pack_parameters(ac, mode, laws, lift_arm), lawset_of(ac, mode, laws), pieces, step, ratio,
                         lift_per_step, x0, v0, progress)


def _solve_packed(p, mode, pieces, step, ratio, lift_per_step, x0, v0, progress, lawset=None):
    lawset = _resolve_lawset(mode, lawset)
    p = _as_array(p, "parameters", ((lawset.size(),),))
    pieces = _as_array(pieces, "pieces", ((None, 13),))
    nsteps, n_out, ratio = _check_grid(pieces, step, ratio)
    lift = np.empty(0) if lift_per_step is None else _as_array(lift_per_step, "lift_per_step", ((nsteps,),))
    y = np.concatenate([_as_array(x0, "x0", ((6,),)), _as_array(v0, "v0", ((6,),))])
    X = np.empty((n_out + 1, 6))
    V = np.empty((n_out + 1, 6))
    X[0], V[0] = y[:6], y[6:]
    kern = _kernels(lawset).advance
    h = float(step)
    for k0 in range(0, nsteps, CHUNK_STEPS):
        k1 = min(nsteps, k0 + CHUNK_STEPS)
        bad = _compiled_call("single", kern, p, pieces, lift, k0, k1, ratio, h, y, X, V)
        if bad >= 0:
            raise _failure(_step_time(pieces, bad, h), bad, nsteps, h)
        if progress is not None:
            progress(k1, nsteps)
    return X, V


def _step_time(pieces, k, h) -> float:
    """Start time of step k [s] of a (nsteps, 13) pieces array (from the grid if the row is not finite)."""
    t = float(pieces[k, 0])
    return t if math.isfinite(t) else float(pieces[0, 0]) + k * h


#: measured on this 2-core machine (bench/bench_engines.py): prange over runs gives 1.6-2x the serial
#: loop's throughput for 8-64 runs, nothing for one run (thread start-up), so the default is prange
#: from two runs up
PARALLEL_MIN_RUNS = 2


def solve_batch(params, mode, pieces, step, ratio, lift_per_step, x0, v0, progress=None, parallel=None,
                lawset=None, scratch: dict | None = None):
    """Integrate many runs in one compiled call per chunk (Monte Carlo, ensembles, sweeps).

    Each of ``params``, ``pieces``, ``lift_per_step``, ``x0``, ``v0`` is either shared by all runs or
    given per run (leading axis nruns); every run follows exactly the single-run loop of :func:`solve`, so
    run r equals ``solve`` on run r's inputs bit for bit.

    Parameters
    ----------
    params : ndarray (nparams,) or (nruns, nparams)
        :func:`pack_parameters` of each run's aircraft (stack them for a Monte Carlo sample).
    mode : {"nonlinear", "linear"} or LawSet
        One mode for the whole batch: its default law set, unless ``lawset`` is given (it must match how
        ``params`` were packed: :func:`lawset_of` the runs' aircraft).
    pieces : ndarray (nsteps, 13) or (nruns, nsteps, 13)
        Road pieces (see :func:`solve`), shared or per run; all on the same step grid.
    step : float
        RK4 step [s].
    ratio : int
        Steps per output row.
    lift_per_step : None, ndarray (nsteps,) or (nruns, nsteps)
        Lift at the CG per step [N].
    x0, v0 : ndarray (6,) or (nruns, 6)
        Initial states (SPEC DOFs) [m, rad], [m/s, rad/s].
    progress : callable(done_steps, total_steps), optional
        Called after every chunk (about :data:`CHUNK_RUN_STEPS` run-steps).
    parallel : bool, optional
        numba ``prange`` over runs (True) or a serial loop; default: prange from
        :data:`PARALLEL_MIN_RUNS` runs up.
    lawset : LawSet, optional
        The runs' law set (:func:`lawset_of`); default: the default law set of ``mode``.
    scratch : dict, optional
        Holds the memory of X and V between calls: a call with the same dict writes into the previous
        call's memory (grown when too small), so the returned arrays of a call are valid only until the
        next. New memory costs page faults (~1.5 ms per MB on a virtual machine whose host takes freed
        pages back, 6 MB a 60 s run); a study reduces every run before its next call and reuses it.

    Returns
    -------
    X, V : ndarray (nruns, nsteps/ratio + 1, 6)
        Views of arrays laid out (nruns, 6, nsteps/ratio + 1): ``X[r][:, j]`` is contiguous.

    Raises
    ------
    FastEngineError
        If any run's state stops being finite (``runs`` lists them; the others are discarded with it).
    """
    lawset = _resolve_lawset(mode, lawset)
    n = lawset.size()
    P = _as_array(params, "params", ((n,), (None, n)))
    pieces = _as_array(pieces, "pieces", ((None, 13), (None, None, 13)))
    nsteps, n_out, ratio = _check_grid(pieces, step, ratio)
    if pieces.ndim == 2:
        pieces = pieces[None]
    P = P[None] if P.ndim == 1 else P
    if lift_per_step is None:
        lift = np.empty((1, 0))
    else:
        lift = _as_array(lift_per_step, "lift_per_step", ((nsteps,), (None, nsteps)))
        lift = lift[None] if lift.ndim == 1 else lift
    x0 = _as_array(x0, "x0", ((6,), (None, 6)))
    v0 = _as_array(v0, "v0", ((6,), (None, 6)))
    sizes = {"params": P.shape[0], "pieces": pieces.shape[0], "lift_per_step": lift.shape[0],
             "x0": 1 if x0.ndim == 1 else x0.shape[0], "v0": 1 if v0.ndim == 1 else v0.shape[0]}
    nruns = max(sizes.values())
    odd = {k: n for k, n in sizes.items() if n not in (1, nruns)}
    if odd:
        raise InputError(f"batch sizes disagree: {sizes} (each must be 1 or the number of runs, {nruns})")
    Y = np.empty((nruns, 12))
    Y[:, :6] = x0
    Y[:, 6:] = v0
    # each run's X, V held coordinate by coordinate ((6, rows) in memory, returned as (rows, 6) views): the
    # outputs of a run (mbs.outputs.gear_series) read whole coordinates, contiguous in this layout
    X, V = (_state_buffer(scratch, key, (nruns, 6, n_out + 1)).transpose(0, 2, 1) for key in ("X", "V"))
    X[:, 0], V[:, 0] = Y[:, :6], Y[:, 6:]
    status = np.full(nruns, -1, dtype=np.int64)
    parallel = nruns >= PARALLEL_MIN_RUNS if parallel is None else bool(parallel)
    name = "batch_parallel" if parallel else "batch_serial"
    kern = getattr(_kernels(lawset), name)
    h = float(step)
    chunk = max(1000, CHUNK_RUN_STEPS // nruns)
    if parallel:
        import numba
        # dynamic scheduling, one run at a time: on a shared machine a thread that loses its core then
        # simply takes fewer runs, instead of holding every chunk's barrier (static halves)
        old_chunksize = numba.set_parallel_chunksize(1)
    try:
        for k0 in range(0, nsteps, chunk):
            k1 = min(nsteps, k0 + chunk)
            _compiled_call(name, kern, P, pieces, lift, k0, k1, ratio, h, Y, X, V, status)
            failed = np.flatnonzero(status >= 0)
            if failed.size:
                k = int(status[failed].min())
                first = int(failed[np.argmin(status[failed])])
                t = _step_time(pieces[first if pieces.shape[0] > 1 else 0], k, h)
                raise _failure(t, k, nsteps, h, failed.tolist())
            if progress is not None:
                progress(k1, nsteps)
    finally:
        if parallel:
            numba.set_parallel_chunksize(old_chunksize)
    return X, V


def _state_buffer(scratch: dict | None, key: str, shape: tuple) -> np.ndarray:
    """An uninitialised float64 array of ``shape``: new, or in ``scratch[key]``'s memory (grown if too small)."""
    need = math.prod(shape)
    if scratch is None:
        return np.empty(shape)
    buf = scratch.get(key)
    if buf is None or buf.size < need:
        buf = scratch[key] = np.empty(need)
    return buf[:need].reshape(shape)


def derivatives(ac, mode, laws, X, V, q, dq, lift: float = 0.0) -> np.ndarray:
    """The compiled right-hand side at one state: ``[X', X'']`` (12,) [m/s, rad/s, m/s^2, rad/s^2].

    For checks (an equilibrium has zero accelerations); q, dq (n, r, l) [m], [m/s]; lift [N].
    """
    y = np.concatenate([np.asarray(X, float), np.asarray(V, float)])
    dy = np.empty(12)
    q, dq = np.asarray(q, float), np.asarray(dq, float)
    if mode == NONLINEAR and laws is None:
        laws = gear.gear_laws(ac)
    _compiled_call("derivs", _kernels(lawset_of(ac, mode, laws)).derivs, pack_parameters(ac, mode, laws), y,
                   q[0], q[1], q[2], dq[0], dq[1], dq[2], float(lift), dy)
    return dy
