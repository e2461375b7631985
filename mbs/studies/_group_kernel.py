"""The compiled per-group argmax of :func:`mbs.studies.assess._group_argmax` (numba, cached on disk).

Imported on first use (``taxisim assess`` only); a module-level function, so numba's on-disk cache is found
again by every process.
"""
import numba
import numpy as np


@numba.njit(cache=True)
def group_argmax_kernel(group, values, n, out):  # pragma: no cover - compiled
    """One pass: for every group 0..n-1 the largest index holding its largest finite value (out, -1 for an
    empty group; entries whose group is outside 0..n-1 or whose value is not finite are skipped)."""
    vmax = np.full(n, -np.inf)
    for i in range(values.size):
        g = group[i]
        v = values[i]
        if g < 0 or g >= n or not np.isfinite(v):
            continue
        if out[g] < 0 or v > vmax[g]:
            vmax[g] = v
            out[g] = i
        elif v == vmax[g]:
            out[g] = i
