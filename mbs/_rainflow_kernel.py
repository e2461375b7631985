"""The compiled rainflow counter of :func:`mbs.loadspectra.rainflow_cycles` (numba, cached on disk).

ASTM E1049-85 section 5.4.4, step for step as the ``rainflow`` package's ``extract_cycles`` (version 3.x)
does it, on its ``reversals`` of the record, with the same floating-point operations in the same order
(``range = |x1 - x2|``, ``mean = 0.5 (x1 + x2)``), so the cycles and their order are the package's exactly;
its Python loop over a run's ~20 000 reversals per response took ~0.07 s a record, this ~1 ms.
Imported only when cycles are counted (the CLI starts without numba).

References
----------
ASTM E1049-85 (reapproved 2017), section 5.4.4; SPEC.md section 18.
"""
import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def reversals(x):  # pragma: no cover - compiled
    """The reversal values of ``x`` as ``rainflow.reversals`` yields them (first, slope changes, last)."""
    n = x.size
    out = np.empty(max(n, 1))
    if n < 2:
        return out[:0]
    m = 0
    out[m] = x[0]
    m += 1
    x_mid = x[1]
    d_last = x_mid - x[0]
    for i in range(2, n):
        x_next = x[i]
        if x_next == x_mid:
            continue
        d_next = x_next - x_mid
        if d_last * d_next < 0:
            out[m] = x_mid
            m += 1
        x_mid = x_next
        d_last = d_next
    out[m] = x[n - 1]
    m += 1
    return out[:m]


@numba.njit(cache=True, nogil=True)
def extract_cycles(x):  # pragma: no cover - compiled
    """(range, mean, count) arrays of the cycles of ``x`` in ``rainflow.extract_cycles``'s order."""
    rev = reversals(x)
    m = rev.size
    buf = np.empty(max(m, 1))
    rng = np.empty(max(m, 1))
    mean = np.empty(max(m, 1))
    cnt = np.empty(max(m, 1))
    head = 0
    tail = 0
    k = 0
    for j in range(m):
        buf[tail] = rev[j]
        tail += 1
        while tail - head >= 3:
            x1 = buf[tail - 3]
            x2 = buf[tail - 2]
            x3 = buf[tail - 1]
            if abs(x3 - x2) < abs(x2 - x1):
                break
            if tail - head == 3:  # Y holds the starting point: a half cycle, the first point goes
                rng[k] = abs(buf[head] - buf[head + 1])
                mean[k] = 0.5 * (buf[head] + buf[head + 1])
                cnt[k] = 0.5
                k += 1
                head += 1
            else:  # a full cycle: its peak and valley go
                rng[k] = abs(x1 - x2)
                mean[k] = 0.5 * (x1 + x2)
                cnt[k] = 1.0
                k += 1
                last = buf[tail - 1]
                tail -= 3
                buf[tail] = last
                tail += 1
    while tail - head > 1:  # the residue: half cycles
        rng[k] = abs(buf[head] - buf[head + 1])
        mean[k] = 0.5 * (buf[head] + buf[head + 1])
        cnt[k] = 0.5
        k += 1
        head += 1
    return rng[:k], mean[:k], cnt[:k]
