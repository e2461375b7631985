"""The outputs of a run (SPEC section 3) from any engine's state: gear kinematics, forces, responses.

An engine hands over its state in SPEC's DOFs at the output instants and the strut kinematics of its
geometry (exact for the Exudyn multibody model, small-angle for the fast engine); everything a user reads
is then formed here, with the laws of :mod:`mbs.gear`, so it means the same for every engine:
``CGA = (sum Fz_i + F_L)/Ms - g`` (the airframe's heave by Newton), ``theta'' = (d Fn - e Fr - e Fl)/Ip``
(small-angle pitch), ``PSA = CGA + xp theta''``, DLCs = (tyre force - static wheel load under the current
lift) / static load at rest, and the tyre events.

References
----------
SPEC.md sections 1-3, 5, 9, 12.
"""
from __future__ import annotations

import numpy as np

from psd_reference.aircraft import GEAR_NAMES, G, static_loads, static_strut_loads
from psd_reference.laws import tyre_laws

from .gear import bind, run_laws

SERIES = ("CGA", "PSA", "NGDLC", "MGDLC_R", "MGDLC_L",
          "stroke_n", "stroke_r", "stroke_l", "stroke_vel_n", "stroke_vel_r", "stroke_vel_l",
          "strut_force_n", "strut_force_r", "strut_force_l", "tyre_force_n", "tyre_force_r", "tyre_force_l",
          "tyre_deflection_n", "tyre_deflection_r", "tyre_deflection_l", "zs", "theta", "phi")
SERIES_UNITS = {"CGA": "m/s^2", "PSA": "m/s^2", "NGDLC": "-", "MGDLC_R": "-", "MGDLC_L": "-",
                **{f"stroke_{g}": "m" for g in GEAR_NAMES}, **{f"stroke_vel_{g}": "m/s" for g in GEAR_NAMES},
                **{f"strut_force_{g}": "N" for g in GEAR_NAMES}, **{f"tyre_force_{g}": "N" for g in GEAR_NAMES},
                **{f"tyre_deflection_{g}": "m" for g in GEAR_NAMES},
                "zs": "m", "theta": "rad", "phi": "rad"}


class SimulationError(RuntimeError):
    """The solver failed or diverged; the message gives the simulated time reached and a hint."""

    def __init__(self, message: str, t_reached: float):
        super().__init__(message)
        self.t_reached = t_reached


#: names of the dynamic load coefficients of the gears (n, r, l)
DLC_NAMES = ("NGDLC", "MGDLC_R", "MGDLC_L")


def count_onsets(flag) -> int:
    """Number of False -> True transitions in a boolean record (an onset at the first sample counts)."""
    flag = np.asarray(flag, dtype=bool)
    if flag.size == 0:
        return 0
    return int(flag[0]) + int(np.count_nonzero(flag[1:] & ~flag[:-1]))


def tyre_events(series) -> tuple:
    """Lift-offs and zero-force events per gear (SPEC section 5).

    A lift-off is the onset of a zero tyre deflection (the wheel leaves the ground); a zero-force event is
    the onset of a zero tyre force while the tyre is still deflected (the damper term ``c y'`` cancels the
    spring term: the clip of the tyre law), which is not a lift-off.
    """
    liftoff = {g: count_onsets(series[f"tyre_deflection_{g}"] <= 0.0) for g in GEAR_NAMES}
    zero_force = {g: count_onsets((series[f"tyre_force_{g}"] <= 0.0) & (series[f"tyre_deflection_{g}"] > 0.0))
                  for g in GEAR_NAMES}
    return liftoff, zero_force


def output_rows(sol, step, ratio, n_out) -> np.ndarray:
    """The rows at the output instants (every ``ratio``-th step) of a solution written every step."""
    k = np.rint(sol[:, 0] / step).astype(np.int64)
    keep = (k % ratio == 0) & (np.abs(sol[:, 0] - k * step) < 0.25 * step)
    rows = sol[keep]
    kk = k[keep] // ratio
    _, first = np.unique(kk, return_index=True)  # Exudyn may repeat the final step
    rows = rows[first]
    if rows.shape[0] != n_out + 1:
        last = float(sol[-1, 0]) if sol.size else 0.0
        raise SimulationError(f"the solver stopped writing at t = {last:.4f} s", last)
    return rows


def read_binary_solution(path) -> np.ndarray:
    """Rows [t, ODE2 coordinates, ODE2 velocities] of an Exudyn binary solution file (fixed row size).

    Equivalent to ``exudyn.utilities.LoadSolutionFile`` for this layout (tested), but vectorised: the
    header gives the Index and Real sizes; every row after it is an Index count n followed by n Reals;
    the data end with n = -1.
    """
    raw = np.fromfile(path, dtype=np.uint8)
    tag = b"EndOfHeader"
    pos = raw.tobytes().find(tag)
    if raw[:6].tobytes() != b"EXUBIN" or pos < 0:
        raise SimulationError(f"{path}: not an Exudyn binary solution file", 0.0)
    isize, rsize = int(raw[7]), int(raw[8])
    itype = {4: "<i4", 8: "<i8"}[isize]
    rtype = {4: "<f4", 8: "<f8"}[rsize]
    body = raw[pos + len(tag):]
    n = int(np.frombuffer(body[:isize].tobytes(), dtype=itype)[0])
    rowbytes = isize + rsize * n
    nrows = body.size // rowbytes
    rec = np.frombuffer(body[:nrows * rowbytes].tobytes(), dtype=np.dtype([("n", itype), ("v", rtype, (n,))]))
    ok = rec["n"] == n
    last = int(np.argmin(ok)) if not ok.all() else nrows
    return np.array(rec["v"][:last], dtype=float)


def exact_kinematics(ac, X, V):
    """Strut stroke and rate, and the strut's vertical direction factor, from the Exudyn state (exact).

    X, V : (nt, 9) airframe coordinates (x, y, z, rot_X, rot_Y, rot_Z) and the three wheel coordinates,
    and their rates. The airframe point p = (px, py, 0) is at ``r + Rx(alpha) Ry(beta) p`` (rot_Z = 0 is
    held) and moves with ``omega = (alpha', beta' cos alpha, beta' sin alpha)``; the wheel is at
    ``(px, py, -L0) + (0, 0, z)`` relative to the reference CG point.

    Returns
    -------
    stroke, stroke_rate, cos_z : (nt, 3) each [m], [m/s], [-]
        Compression L0 - L, its rate, and -dz/L (the share of the strut force that is vertical).
    """
    from .model import STRUT_LENGTH, exudyn_y
    al, be = X[:, 3], X[:, 4]
    dal, dbe = V[:, 3], V[:, 4]
    ca, sa, cb, sb = np.cos(al), np.sin(al), np.cos(be), np.sin(be)
    stroke, rate, cosz = (np.empty((X.shape[0], 3)) for _ in range(3))
    for i in range(3):
        px, py = ac.wheel_x[i], exudyn_y(ac.wheel_y[i])
        # A p with A = Rx(al) Ry(be), p = (px, py, 0)
        ap = np.column_stack([px * cb, py * ca + px * sa * sb, py * sa - px * ca * sb])
        omega = np.column_stack([dal, dbe * ca, dbe * sa])
        att = ap + X[:, 0:3]
        att_v = np.cross(omega, ap) + V[:, 0:3]
        dp = np.column_stack([px - att[:, 0], py - att[:, 1], -STRUT_LENGTH + X[:, 6 + i] - att[:, 2]])
        dv = np.column_stack([-att_v[:, 0], -att_v[:, 1], V[:, 6 + i] - att_v[:, 2]])
        length = np.sqrt(np.sum(dp * dp, axis=1))
        stroke[:, i] = STRUT_LENGTH - length
        rate[:, i] = -np.sum(dp * dv, axis=1) / length
        cosz[:, i] = -dp[:, 2] / length
    return stroke, rate, cosz


def small_angle_kinematics(ac, X, V):
    """Strut stroke and rate from the state in SPEC's DOFs with SPEC section 1's small-angle geometry.

    ``x_i = z_i - u_i`` with ``u = g_i . [zs, theta, phi]`` (attachment heights); the strut force is taken
    as vertical (``cos_z = 1``). Returns stroke, stroke_rate, cos_z, each (nt, 3).
    """
    from psd_reference.linear_model import attachment_vectors
    g = attachment_vectors(ac)  # x_i = -g_i . X
    return -_rows_dot(X, g), -_rows_dot(V, g), np.ones((X.shape[0], 3))


def _rows_dot(X, g) -> np.ndarray:
    """``X @ g.T`` for a tall, thin X (nt, 6) as sums of columns: a BLAS product of this shape runs on
    every core's thread and took ~100 ms instead of ~5 ms on a loaded machine (Monte Carlo workers).
    Zero coefficients are skipped (for a finite X, adding ``X[:, j] * 0`` changes no sum but the sign of
    a zero): the attachment vectors have 3-4 non-zero entries of 6."""
    out = np.empty((X.shape[0], g.shape[0]))
    for i in range(g.shape[0]):
        acc = X[:, 0] * g[i, 0]
        for j in range(1, g.shape[1]):
            if g[i, j] != 0.0:
                acc += X[:, j] * g[i, j]
        out[:, i] = acc
    return out


def strut_forces(ac, mode, laws, stroke, rate) -> np.ndarray:
    """Compression force of each strut [N]: the run's strut laws (:func:`mbs.gear.run_laws`) bound to numpy."""
    ws = static_strut_loads(ac)
    out = np.empty_like(stroke)
    for i, law in enumerate(run_laws(ac, mode, laws)[0]):
        out[:, i] = bind(type(law).force, "numpy")(stroke[:, i], rate[:, i], ws[i], *law.force_args())
    return out


def tyre_rest_deflections(ac, mode) -> np.ndarray:
    """Deflection of each tyre under its static wheel load at rest [m] (the tyre law's; point tyre Wt/k)."""
    return np.array([t.rest_deflection(w) for t, w in zip(tyre_laws(ac, mode), static_loads(ac))])


def tyre_forces(ac, mode, deflection, rate) -> np.ndarray:
    """Tyre force pushing each wheel up [N]: the run's tyre laws bound to numpy."""
    out = np.empty(np.broadcast(deflection, rate).shape)
    for i, tyre in enumerate(tyre_laws(ac, mode)):
        out[..., i] = bind(type(tyre).force, "numpy")(deflection[..., i], rate[..., i], *tyre.force_args())
    return out


def gear_series(ac, mode, laws, q, dq, X, V, stroke, rate, cosz, lift, lift_arm: float = 0.0) -> dict:
    """Every output series (SERIES) from the state X, V (SPEC DOFs), the wheel inputs and the gear kinematics.

    Parameters
    ----------
    ac : Aircraft; mode : "nonlinear" | "linear"; laws : gear laws (n, r, l) (nonlinear mode)
    q, dq : (nt, 3) ground elevation under each wheel [m] and its rate [m/s]
    X, V : (nt, 6) state [zs, theta, phi, zn, zr, zl] and rates
    stroke, rate, cosz : (nt, 3) strut compression [m], its rate [m/s], vertical share of the strut force
    lift : (nt,) lift at the CG [N]
    lift_arm : float
        The lift acts this far ahead of the CG [m] (0: at the CG; a touchdown's lift acts at the whole
        aircraft's CG): its moment enters the pitch acceleration of PSA.
    """
    fs = strut_forces(ac, mode, laws, stroke, rate)
    wt_rest = np.array(static_loads(ac))
    deflection = tyre_rest_deflections(ac, mode) + q - X[:, 3:6]
    ft = tyre_forces(ac, mode, deflection, dq - V[:, 3:6])
    out = {}
    for i, g in enumerate(GEAR_NAMES):
        out[f"strut_force_{g}"] = fs[:, i]
        out[f"stroke_{g}"] = stroke[:, i]
        out[f"stroke_vel_{g}"] = rate[:, i]
        out[f"tyre_force_{g}"] = ft[:, i]
        out[f"tyre_deflection_{g}"] = deflection[:, i]
    fz = fs * cosz  # vertical push of each strut on the airframe
    lift = np.asarray(lift, dtype=float)
    cga = (fz[:, 0] + fz[:, 1] + fz[:, 2] + lift) / ac.Ms - G
    theta_dd = (ac.d * fz[:, 0] - ac.e * fz[:, 1] - ac.e * fz[:, 2] + lift_arm * lift) / ac.Ip
    out["CGA"] = cga
    out["PSA"] = cga + ac.xp * theta_dd
    w_now = np.column_stack(static_loads(ac, lift)) if np.any(lift) else None  # None: wt_rest in every row
    for i, name in enumerate(DLC_NAMES):
        out[name] = (ft[:, i] - (wt_rest[i] if w_now is None else w_now[:, i])) / wt_rest[i]
    out["zs"], out["theta"], out["phi"] = X[:, 0], X[:, 1], X[:, 2]
    return {k: np.asarray(out[k], dtype=float) for k in SERIES}
