"""The compiled window loop of :func:`profiles.indices.straightedge` (numba, cached on disk).

Imported on first use of the rolling and physical straightedges only (the CLI starts without numba);
module-level functions, so numba's on-disk cache is found again by every process.

Each window is the list of points (start station, the stations strictly inside, the far end interpolated)
that the vectorised form (``profiles.indices._windows`` rows) held, and every quantity is computed with the
same expression, in the same order of operations, and with the same tie rules (numpy's argmax / argmin:
the first point wins) as that form, so the results are the same to the last bit
(``tests/test_indices.py`` checks it against the vectorised form kept there).
"""
import numba
import numpy as np


@numba.njit(cache=True)
def straightedge_kernel(x, z, Ls, ends, ze, e, cap, mode, dev, loc):  # pragma: no cover - compiled
    """Deviation of every window from its straightedge.

    Parameters
    ----------
    x, z : float64 arrays
        Stations and elevations [m].
    Ls : float
        Straightedge length [m].
    ends, ze : float64 arrays (nwin,)
        Far end of each window [m] and the profile's elevation there [m].
    e : int64 array (nwin,)
        One past the last station strictly inside each window (stations i + 1 .. e[i] - 1).
    cap : int64 array (nwin,)
        Largest number of support iterations of each window (the vectorised form's chunk width + 2).
    mode : int
        0 rolling (the chord between the ends), 1 physical (resting on the upper hull edge spanning the
        centre, deviation over the whole length), 2 physical between supports (deviation between the
        supports only).
    dev, loc : float64 arrays (nwin,), written
        Deviation (>= 0) [m] and the point where it is largest (the start station when it is 0) [m].
    """
    for i in range(ends.size):
        xs, zs, xe, zei = x[i], z[i], ends[i], ze[i]
        n = e[i] - i + 1  # points: 0 = start, 1 .. n - 2 = stations i + 1 .. e[i] - 1, n - 1 = the far end
        if mode == 0:
            xl, zl, xr, zr, lo, hi = xs, zs, xe, zei, 0, n - 1
            rolling = True
        else:
            rolling = False
            m = xs + Ls / 2.0
            # first point right of the centre (the start is never right of it, the end always)
            p = 1
            while p < n - 1 and x[i + p] <= m:
                p += 1
            # l: the highest point left of the centre (the first on a tie)
            l, zlb = 0, zs
            for q in range(1, p):
                if z[i + q] > zlb:
                    l, zlb = q, z[i + q]
            r = -1
            for _ in range(cap[i]):
                xlq, zlq = (x[i + l], z[i + l]) if l < n - 1 else (xe, zei)
                # r: the steepest point from l among those right of the centre
                r_new, best = p, -np.inf
                for q in range(p, n):
                    xq, zq = (x[i + q], z[i + q]) if q < n - 1 else (xe, zei)
                    sq = (zq - zlq) / (xq - xlq)
                    if sq > best:
                        r_new, best = q, sq
                xrq, zrq = (x[i + r_new], z[i + r_new]) if r_new < n - 1 else (xe, zei)
                # l: the least steep point to r among those left of the centre
                l_new, best = 0, np.inf
                for q in range(p):
                    xq, zq = x[i + q], z[i + q]
                    sq = (zrq - zq) / (xrq - xq)
                    if sq < best:
                        l_new, best = q, sq
                if l_new == l and r_new == r:
                    break
                l, r = l_new, r_new
            xl, zl = x[i + l], z[i + l]
            xr, zr = (x[i + r], z[i + r]) if r < n - 1 else (xe, zei)
            lo, hi = (0, n - 1) if mode == 1 else (l, r)
        # the largest gap line - z over the points used (the first on a tie)
        g, k = -np.inf, -1
        for q in range(lo, hi + 1):
            xq, zq = (x[i + q], z[i + q]) if q < n - 1 else (xe, zei)
            if rolling:
                line = zs + (zei - zs) * (xq - xs) / Ls
            else:
                line = zl + (zr - zl) * (xq - xl) / (xr - xl)
            d = line - zq
            if d > g or k < 0:
                g, k = d, q
        dev[i] = max(g, 0.0)
        if g > 0:
            loc[i] = x[i + k] if k < n - 1 else xe
        else:
            loc[i] = xs
