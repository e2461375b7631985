"""Benchmark of the Monte Carlo studies (issue 7).

PEM study: the full SPEC section 10 study (12 cases x 1000 samples x 2991 frequencies) with 1 and 2 worker
processes; target <= 10 s on 2 cores. Baseline, measured in the same run on a slice of samples and scaled
to the 12 000: the full 6x6 complex system solved at every frequency and sample with batched
``numpy.linalg.solve``, then the PEM (T P) and the trapezoid rule; target ratio >= 10x. The slice is also
checked against the study's own numbers.

Nonlinear study: samples per minute of Exudyn runs (default run: 70 s at 100 km/h) with 1 and 2 workers.
Run: python bench/bench_mc.py [--nl-samples N] [--nl-duration S] [--skip-nonlinear]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from timing import best_of  # bench/timing.py, next to this script

from profiles.psd_models import get_preset
from psd_reference import montecarlo as mc
from psd_reference.aircraft import load_aircraft, static_loads
from psd_reference.linear_model import system_matrices
from psd_reference.pem import frequency_grid, input_csd, pseudo_excitations


def baseline_variances(acs, road, freq, speed):
    """Full solve: D(w) X = B(w) for every (sample, frequency) with one batched numpy.linalg.solve."""
    ac0 = acs[0]
    P = pseudo_excitations(input_csd(ac0, road, freq, speed), "cholesky")
    w = 2 * np.pi * freq
    mats = [system_matrices(a) for a in acs]
    M = np.stack([m.M for m in mats])[:, None]
    K = np.stack([m.K for m in mats])[:, None]
    C = np.stack([m.C for m in mats])[:, None]
    Kt = np.stack([m.Kt for m in mats])[:, None]
    Ct = np.stack([m.Ct for m in mats])[:, None]
    wc = w[None, :, None, None]
    D = K - wc**2 * M + 1j * wc * C                       # (n, nf, 6, 6)
    B = Kt + 1j * wc * Ct                                 # (n, nf, 6, 3)
    H = np.linalg.solve(D, B)
    loads = np.array([static_loads(a)[:2] for a in acs])  # (n, 2)
    kn = np.array([a.kn for a in acs])[:, None]
    cn = np.array([a.cn for a in acs])[:, None]
    kr = np.array([a.kr for a in acs])[:, None]
    cr = np.array([a.cr for a in acs])[:, None]
    eye = np.eye(3)
    T = np.stack([-w**2 * H[..., 0, :].transpose(2, 0, 1),
                  -w**2 * (H[..., 0, :] + ac0.xp * H[..., 1, :]).transpose(2, 0, 1),
                  ((kn + 1j * w * cn) / loads[:, :1])[None] * (eye[0][:, None, None] - H[..., 3, :].transpose(2, 0, 1)),
                  ((kr + 1j * w * cr) / loads[:, 1:])[None] * (eye[1][:, None, None] - H[..., 4, :].transpose(2, 0, 1))],
                 axis=-1)                                 # (3 inputs, n, nf, 4 outputs)
    T = T.transpose(1, 2, 3, 0)                           # (n, nf, 4, 3)
    Y = T @ P[None]
    psd = (Y.real**2 + Y.imag**2).sum(-1)                 # (n, nf, 4)
    return np.trapezoid(psd, freq, axis=1)


def bench_pem():
    ac = load_aircraft()
    road = get_preset("asphalt-china")
    freq = frequency_grid()
    n = mc.DEFAULT_SAMPLES
    total = len(mc.GROUPS) * n
    print(f"PEM study: {len(mc.GROUPS)} cases x {n} samples x {freq.size} frequencies")
    res = {}
    for workers in (1, 2):
        t, r = best_of(lambda: mc.monte_carlo_study(ac, samples=n, seed=0, workers=workers), 3)
        res[workers] = (t, r)
        print(f"  study, {workers} worker(s): {t:6.2f} s   (target <= 10 s on 2 cores)")
    np.testing.assert_array_equal(res[1][1].variance, res[2][1].variance)

    # baseline on a slice of the 'all' case and of one one-at-a-time group, scaled to every sample
    r = res[1][1]
    n_slice = 8
    acs, ref = [], []
    for case in ("all", "Cmain"):
        i_case = r.cases.index(case)
        for i in range(n_slice // 2):
            ch = {}
            for g, f in r.factors[case].items():
                for name in mc.STRUCTURAL_GROUPS[g]:
                    ch[name] = float(getattr(ac, name)) * float(f[i])
            acs.append(ac.replace(**ch))
            ref.append(r.variance[i_case, i])
    t_base, var_base = best_of(lambda: baseline_variances(acs, road, freq, mc.REFERENCE_SPEED_MPS), 2)
    err = np.max(np.abs(var_base / np.array(ref) - 1))
    t_scaled = t_base / n_slice * total
    t_study = min(res[1][0], res[2][0])
    print(f"  baseline (batched numpy.linalg.solve, {n_slice} samples scaled to {total}): {t_scaled:7.1f} s   "
          f"max rel. diff {err:.1e}")
    print(f"  ratio baseline / study: {t_scaled / res[1][0]:6.1f}x (1 worker), "
          f"{t_scaled / res[2][0]:6.1f}x (2 workers)   (target >= 10x)")
    return t_study


def bench_nonlinear(n_samples, duration):
    from mbs.studies import montecarlo as nl
    run = {**nl.DEFAULT_RUN, "duration_s": duration}
    print(f"nonlinear study: {n_samples} Exudyn samples of {duration:g} s at 100 km/h")
    rates = {}
    for workers in (1, 2):
        study = nl.NonlinearStudy(samples=n_samples, seed=0, cases=("all",), run=run)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            out = nl.run_nonlinear_study(study, nl.run_sample, Path(tmp) / "s.jsonl", workers=workers)
            dt = time.perf_counter() - t0
        rates[workers] = (n_samples / dt * 60, out)
        print(f"  {workers} worker(s): {dt:6.1f} s, {rates[workers][0]:6.2f} samples/min")
    same = np.array_equal(rates[1][1].variance, rates[2][1].variance)
    print(f"  same variances with 1 and 2 workers: {same};  speed-up {rates[2][0] / rates[1][0]:.2f}x")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--nl-samples", type=int, default=4)
    p.add_argument("--nl-duration", type=float, default=70.0)
    p.add_argument("--skip-nonlinear", action="store_true")
    a = p.parse_args()
    bench_pem()
    if not a.skip_nonlinear:
        bench_nonlinear(a.nl_samples, a.nl_duration)


if __name__ == "__main__":
    main()
