"""A compiled ``scipy.signal.sosfilt`` for one record (numba, cached on disk): the ride indices' Wk filter.

Second-order sections in transposed direct form II from a zero state, the recursion of scipy's own
``sosfilt`` kernel with the same operations in the same order, so the output is scipy's bit for bit; it
spares a run the import of scipy.signal (which imports scipy.stats: about a second of CPU time). Imported
only when a record is weighted (the CLI starts without numba).

References
----------
Oppenheim A.V., Schafer R.W., "Discrete-Time Signal Processing", 3rd ed. (2010), section 6.5 (transposed
direct form II); ISO 2631-1:1997 Annex A (Wk).
"""
import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def sosfilt(sos, x):  # pragma: no cover - compiled
    """``scipy.signal.sosfilt(sos, x)`` of a 1-D float64 record ``x`` from a zero state.

    sos : (n_sections, 6) rows [b0, b1, b2, a0, a1, a2] with a0 = 1.
    """
    n_sections = sos.shape[0]
    zi = np.zeros((n_sections, 2))
    y = np.empty_like(x)
    for n in range(x.size):
        x_cur = x[n]
        for s in range(n_sections):
            x_new = sos[s, 0] * x_cur + zi[s, 0]
            zi[s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + zi[s, 1]
            zi[s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
            x_cur = x_new
        y[n] = x_cur
    return y
