"""The compiled inner loop of :func:`profiles.indices.bump_analysis` (numba, cached on disk).

Imported on first use of the bump analysis only (the CLI starts without numba); module-level functions, so
numba's on-disk cache is found again by every process.
"""
import numba


@numba.njit(cache=True, inline="always")
def _upd(x, z, xs, zs, ze, Ls, j, best, kbest, dbest):  # pragma: no cover - compiled
    """Station j against the best so far: larger |deviation| wins, and on a tie the earlier station."""
    d = z[j] - (zs + (ze - zs) * (x[j] - xs) / Ls)
    a = abs(d)
    if a > best or (a == best and j < kbest):
        return a, j, d
    return best, kbest, dbest


@numba.njit(cache=True, inline="always")
def _bound(x, z, xs, zs, s, ja, jb, rmax, rmin):  # pragma: no cover - compiled
    """Upper bound of |deviation from the chord| over stations ja..jb, from their end-to-end line's
    residuals rmax >= 0 >= rmin."""
    fa = z[ja] - zs - s * (x[ja] - xs)
    fb = z[jb] - zs - s * (x[jb] - xs)
    return max(max(fa, fb) + rmax, -(min(fa, fb) + rmin)) + 1e-11 * (1.0 + abs(zs) + abs(z[ja]) + abs(z[jb]))


@numba.njit(cache=True)
def _range(x, z, xs, zs, zei, Ls, s, lo, hi, B, rmax, rmin, best, kbest, dbest):  # pragma: no cover - compiled
    """Stations lo..hi-1, block by block of B: the part of a block inside lo..hi-1 (the whole block or a
    piece of it) is scanned only if the whole block's bound reaches best (a bound of the block bounds any
    piece of it); a block past the last whole one (no bound) is scanned."""
    nb = rmax.size
    for k in range(lo // B, (hi - 1) // B + 1):
        if k < nb and _bound(x, z, xs, zs, s, k * B, k * B + B - 1, rmax[k], rmin[k]) < best:
            continue
        for j in range(max(lo, k * B), min(hi, k * B + B)):
            best, kbest, dbest = _upd(x, z, xs, zs, zei, Ls, j, best, kbest, dbest)
    return best, kbest, dbest


@numba.njit(cache=True)
def bump_kernel(x, z, Ls, ends, ze, e, dev, loc, blen, lev1, lev2, B):  # pragma: no cover - compiled
    """One straightedge length Ls: for every start i, the station of largest |z_j - chord(x_j)| over the
    stations strictly inside the window (i < j < e_i; the far end at ``ends[i]``, elevation ``ze[i]``).

    The first station wins a tie (as numpy's argmax), and the deviation is computed with the same
    expression and order of operations as the vectorised form this replaced, so the results are the same
    to the last bit. Writes dev, loc, blen in place (one length's columns); a window with no interior
    station gets deviation 0 and no location.

    Long windows are pruned without changing the answer: the stations are grouped in fixed blocks of B and
    superblocks of B * B stations (``lev1``, ``lev2``: each a tuple (rmax, rmin, jmax, jmin) from
    ``profiles.indices._bump_blocks``). The deviations at the stations of each whole (super)block's largest
    and smallest residual from its own end-to-end line give a lower bound of the window's largest
    |deviation|, and a superblock, then a block inside it, is scanned only if its upper bound reaches it (so is
    a piece of one at a window's end: the whole (super)block's bound bounds any piece of it). The bound is
    exact arithmetic on the block: the deviation from the chord is the block's
    line minus the chord (linear, so extreme at the block's ends) plus the residual, so it lies between
    the end values plus the smallest and plus the largest residual; a rounding margin (1e-11 of the
    elevations, far above the rounding of a deviation) is added. A skipped block holds no station that
    could be the largest or tie with it. The previous start's station is tried first (when it is inside
    the window): the chord moves little from one start to the next, so it is usually the answer or close
    to it, and its deviation lets the bounds skip nearly every block. The order in which stations are
    tried does not change the answer: the largest |deviation| wins and, on a tie, the earlier station.
    """
    r1max, r1min, j1max, j1min = lev1
    r2max, r2min, j2max, j2min = lev2
    B2 = B * B
    khint = -1
    for i in range(ends.size):
        xs, zs, zei = x[i], z[i], ze[i]
        lo, hi = i + 1, e[i]
        best, kbest, dbest = -1.0, -1, 0.0
        s = (zei - zs) / Ls
        if lo <= khint < hi:  # the previous start's station: usually this window's too, a tight lower bound
            best, kbest, dbest = _upd(x, z, xs, zs, zei, Ls, khint, best, kbest, dbest)
        K0, K1 = (lo + B2 - 1) // B2, hi // B2
        k0, k1 = (lo + B - 1) // B, hi // B
        if K1 - K0 >= 1:
            for K in range(K0, K1 if kbest < 0 else K0):  # no hint: the superblocks' extremes as lower bound
                best, kbest, dbest = _upd(x, z, xs, zs, zei, Ls, j2max[K], best, kbest, dbest)
                best, kbest, dbest = _upd(x, z, xs, zs, zei, Ls, j2min[K], best, kbest, dbest)
            # the pieces of superblocks K0 - 1 and K1 at the window's ends, if their superblock's bound reaches
            if K0 * B2 > lo and _bound(x, z, xs, zs, s, (K0 - 1) * B2, K0 * B2 - 1, r2max[K0 - 1],
                                       r2min[K0 - 1]) >= best:
                best, kbest, dbest = _range(x, z, xs, zs, zei, Ls, s, lo, K0 * B2, B, r1max, r1min, best, kbest,
                                            dbest)
            if hi > K1 * B2 and (K1 >= r2max.size or _bound(x, z, xs, zs, s, K1 * B2, K1 * B2 + B2 - 1, r2max[K1],
                                                            r2min[K1]) >= best):
                best, kbest, dbest = _range(x, z, xs, zs, zei, Ls, s, K1 * B2, hi, B, r1max, r1min, best, kbest,
                                            dbest)
            for K in range(K0, K1):
                if _bound(x, z, xs, zs, s, K * B2, K * B2 + B2 - 1, r2max[K], r2min[K]) >= best:
                    best, kbest, dbest = _range(x, z, xs, zs, zei, Ls, s, K * B2, K * B2 + B2, B, r1max, r1min,
                                                best, kbest, dbest)
        elif k1 - k0 >= 4:
            for k in range(k0, k1 if kbest < 0 else k0):
                best, kbest, dbest = _upd(x, z, xs, zs, zei, Ls, j1max[k], best, kbest, dbest)
                best, kbest, dbest = _upd(x, z, xs, zs, zei, Ls, j1min[k], best, kbest, dbest)
            best, kbest, dbest = _range(x, z, xs, zs, zei, Ls, s, lo, hi, B, r1max, r1min, best, kbest, dbest)
        elif hi - lo >= 2 * B:
            best, kbest, dbest = _range(x, z, xs, zs, zei, Ls, s, lo, hi, B, r1max, r1min, best, kbest, dbest)
        else:
            for j in range(lo, hi):
                best, kbest, dbest = _upd(x, z, xs, zs, zei, Ls, j, best, kbest, dbest)
        khint = kbest
        if kbest < 0:
            dev[i] = 0.0
        else:
            dev[i] = dbest
            loc[i] = x[kbest]
            blen[i] = min(x[kbest] - xs, ends[i] - x[kbest])
