"""Benchmark of ``taxisim assess`` (issues 14 and 20): a 3 km profile, 3 speeds + takeoff + landing.

The profile is synthesised (``profiles.synthesis.synthesize``, asphalt-china, seed 1, one track, dx 0.05 m
by default, ``profile synth``'s default spacing, band 0.01 cycles/m to the Nyquist limit or 10 cycles/m)
and written to a CSV; then the whole command runs in this process, as a user types it:
``taxisim assess FILE --units m --takeoff --landing --out DIR`` (in-service criteria, the default; indices,
five fast-engine replays, sections, stations, plots, report). Printed, measured in this run:

- wall and CPU time of the command, and its own breakdown (indices, replays, total of assess()), against
  issue 20's target (3 km at 0.05 m in <= 15 s on 2 cores);
- baseline 1 (issue 20): the same command with the indices as they were computed before issue 20 part 6
  (the vectorised numpy window scan of the Boeing bump analysis and of the straightedges, a lexsort per
  group maximum, the IRI state transition stepped in a Python loop), kept here as ``baseline_*`` functions and swapped in for one run:
  the ratio is the speed-up of the indices' code on the same input, in the same process and load;
- baseline 2 (issue 14): the five replays on the Exudyn engine, extrapolated from one Exudyn run of
  ``--exudyn-seconds`` simulated seconds of the 80 km/h taxi on the same profile (solve time per RK4 step x
  the number of steps of the five replays, each at its own default step), and the fast engine's time per
  step on that same run, so the ratio is like for like (0 skips it).

The machine is shared: the CPU column shows whether a wall time was stretched by load.

Run: ``python bench/bench_assess.py [--dx 0.05] [--exudyn-seconds 10] [--repeat 1]``.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from mbs import simulate
from mbs.cli import main as taxisim
from mbs.studies import assess as A
from profiles.profile_io import save_profile
from profiles.psd_models import get_preset
from profiles.synthesis import synthesize
from psd_reference.aircraft import KMH, load_aircraft

LENGTH_M = 3000.0
DX_M = 0.05
TARGET_S = 15.0  # issue 20: 3 km at 0.05 m, in-service criteria, 3 speeds + takeoff + landing, 2 cores


def baseline_bump_analysis(profile_or_x, z=None, criteria="boeing", *, lengths_m=None, **kw):
    """The Boeing bump analysis before issue 20 part 6: every window scanned as a numpy matrix, in chunks."""
    from profiles import indices as I

    x, zz = I.profile_xz(profile_or_x, z, kw.get("track", 0))
    criteria = I.resolve_bump_criteria(criteria)
    total, dx = float(x[-1] - x[0]), float(np.median(np.diff(x)))
    if lengths_m is None:
        lmax, lmin = min(I.BUMP_MAX_LENGTH_M, total), 2 * dx
        n = max(1, math.ceil(math.log10(lmax / lmin) * I.BUMP_LENGTHS_PER_DECADE - 1e-9) + 1)
        lengths = np.geomspace(lmin, lmax, n)
    else:
        lengths = np.atleast_1d(np.asarray(lengths_m, dtype=float))
    nst, nl = x.size, lengths.size
    dev, loc, blen = (np.full((nst, nl), np.nan) for _ in range(3))
    for j, Ls in enumerate(lengths):
        nwin = int(np.searchsorted(x, x[-1] - Ls + 1e-9 * max(1.0, abs(x[-1])), side="right"))
        if nwin == 0:
            continue
        width = int(np.max(np.searchsorted(x, x[:nwin] + Ls) - np.arange(nwin))) + 1
        for a, b in I._chunks(nwin, width):
            J, mask, ends = I._windows(x, Ls, a, b)
            xs, zs = x[a:b], zz[a:b]
            ze = np.interp(ends, x, zz)
            Xw = x[J]
            d = np.where(mask, zz[J] - (zs[:, None] + (ze - zs)[:, None] * (Xw - xs[:, None]) / Ls), 0.0)
            k = np.argmax(np.abs(d), axis=1)
            rows = np.arange(b - a)
            has = mask.any(axis=1)
            dev[a:b, j] = d[rows, k]
            xk = Xw[rows, k]
            loc[a:b, j] = np.where(has, xk, np.nan)
            blen[a:b, j] = np.where(has, np.minimum(xk - xs, ends - xk), np.nan)
    bbi = None
    if criteria is not None:
        with np.errstate(invalid="ignore", divide="ignore"):
            bbi = np.abs(dev) / criteria.acceptable_height_m(blen)
        bbi = np.where(np.isfinite(dev) & (dev == 0), 0.0, bbi)
    return I.BumpResult(start_m=x.copy(), straightedge_m=lengths, deviation_m=dev, location_m=loc,
                        bump_length_m=blen, bbi=bbi, criteria=criteria)


def baseline_group_argmax(group, values, n):
    """Per-group argmax before issue 20 part 6: a lexsort of every value."""
    group, values = np.asarray(group), np.asarray(values, dtype=float)
    src = np.flatnonzero((group >= 0) & (group < n) & np.isfinite(values))
    out = np.full(n, -1, dtype=np.int64)
    if src.size == 0:
        return out
    g, v = group[src], values[src]
    order = np.lexsort((v, g))
    gs = g[order]
    last = np.flatnonzero(np.r_[gs[1:] != gs[:-1], True])
    out[gs[last]] = src[order[last]]
    return out


@contextlib.contextmanager
def baseline_indices():
    """The indices' code of before issue 20 part 6 swapped in (the same results: tests/test_indices.py,
    tests/test_iri_astm.py pin the new code against these forms)."""
    from profiles import indices as I

    saved = I.bump_analysis, A._group_argmax, I._start_deviations, I._straightedge_compiled
    loop = I._start_deviations
    I.bump_analysis, A._group_argmax = baseline_bump_analysis, baseline_group_argmax
    I._start_deviations = lambda *a: loop(*a, use_filter=False)
    I._straightedge_compiled = I._straightedge_vectorised  # the window matrices of before part 6
    try:
        yield
    finally:
        I.bump_analysis, A._group_argmax, I._start_deviations, I._straightedge_compiled = saved


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--exudyn-seconds", type=float, default=10.0, help="simulated seconds of the Exudyn baseline run")
    ap.add_argument("--repeat", type=int, default=1, help="runs of the whole command (best of)")
    ap.add_argument("--dx", type=float, default=DX_M, help=f"station spacing [m] (default {DX_M:g})")
    ap.add_argument("--no-baseline", action="store_true", help="skip the run with the indices of before issue 20")
    args = ap.parse_args(argv)

    prof = synthesize(get_preset("asphalt-china"), [0.0], length=LENGTH_M, dx=args.dx,
                      band=(0.01, min(10.0, 0.5 / args.dx)), seed=1)
    with tempfile.TemporaryDirectory(prefix="taxisim-bench-assess-") as tmp:
        path = Path(tmp) / "runway.csv"
        save_profile(prof, path)
        print(f"profile: {prof.length:g} m at {prof.dx:g} m ({prof.x.size} stations), asphalt-china seed 1; "
              f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
        best = None
        for k in range(args.repeat):
            out = Path(tmp) / f"out{k}"
            c0, t0 = time.process_time(), time.perf_counter()
            code = taxisim(["assess", str(path), "--units", "m", "--takeoff", "--landing", "--out", str(out)])
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if code != 0:
                print(f"taxisim assess failed with exit status {code}")
                return 1
            best = min(best or (wall, cpu), (wall, cpu))
            summary = json.loads((out / "summary.json").read_text())
        wall, cpu = best
        runs = summary["runs"]
        steps = {r["name"]: r["duration_s"] / r["step_s"] for r in runs}
        sim_s = sum(r["duration_s"] for r in runs)
        print(f"\ntaxisim assess --takeoff --landing (3 speeds + takeoff + landing, fast engine): wall {wall:.1f} s, "
              f"CPU {cpu:.1f} s (target < {TARGET_S:g} s: {'met' if wall < TARGET_S else 'NOT met'})")
        print(f"  assess(): {summary['timing']}; {sim_s:.0f} s simulated, {sum(steps.values()) / 1e6:.2f} M RK4 steps")
        if not args.no_baseline:
            # --- baseline 1: the indices' code of before issue 20 part 6, same command, same process
            out = Path(tmp) / "out-baseline"
            c0, t0 = time.process_time(), time.perf_counter()
            with baseline_indices():
                code = taxisim(["assess", str(path), "--units", "m", "--takeoff", "--landing", "--out", str(out)])
            wall_b, cpu_b = time.perf_counter() - t0, time.process_time() - c0
            if code != 0:
                print(f"baseline taxisim assess failed with exit status {code}")
                return 1
            base = json.loads((out / "summary.json").read_text())
            same = base["worst_sections"] == summary["worst_sections"]
            print(f"\nbaseline (the indices before issue 20 part 6: numpy window scan, lexsort, IRI loop): wall "
                  f"{wall_b:.1f} s, CPU {cpu_b:.1f} s; indices {base['timing']['indices_s']:.1f} s")
            print(f"  ratio baseline / now: whole command {wall_b / wall:.1f}x (wall), {cpu_b / cpu:.1f}x (CPU); "
                  f"indices {base['timing']['indices_s'] / summary['timing']['indices_s']:.1f}x; ranking identical: "
                  f"{same} (the baseline ran second, its imports and compiled kernels already loaded: a lower bound)")
        for r in runs:
            print(f"    {r['name']:<12} {r['duration_s']:7.1f} s at step {r['step_s'] * 1e3:.3g} ms, "
                  f"{r['speed_range_kmh'][0]:.0f}-{r['speed_range_kmh'][1]:.0f} km/h, PSA peak {r['psa_peak_g']:.3f} g, "
                  f"solve {r['timing']['solve_s']:.2f} s")
        fast_solve = sum(r["timing"]["solve_s"] for r in runs)

        if args.exudyn_seconds <= 0:
            return 0
        # --- baseline 2: the Exudyn engine on the 80 km/h taxi, extrapolated per step
        ac = load_aircraft("b737-800", "taxi")
        spec = A.RunSpec("taxi-80kmh", "taxi", "taxi", speed_kmh=80.0)
        replay = A.replay_profile(prof, A.DEFAULT_HIGHPASS_M, *A.replay_extension(ac))
        sc, exc = A.replay_setup(ac, spec, replay, float(prof.x[-1]))
        from mbs import scenarios
        short = scenarios.taxi(80.0 * KMH, args.exudyn_seconds)
        per_step = {}
        for engine in ("exudyn", "fast"):
            res = simulate.run(ac, short, exc, engine=engine)
            per_step[engine] = res.timing["solve_s"] / (res.t[-1] / res.settings["step_s"])
        base_solve = per_step["exudyn"] * sum(steps.values())
        baseline = wall - fast_solve + base_solve
        print(f"\nbaseline (Exudyn engine): {1e6 * per_step['exudyn']:.1f} us per step measured on {args.exudyn_seconds:g} s "
              f"of the 80 km/h taxi (fast engine there: {1e6 * per_step['fast']:.3f} us per step, "
              f"{per_step['exudyn'] / per_step['fast']:.0f}x)")
        print(f"  the five replays on Exudyn: ~{base_solve:.0f} s of solve (extrapolated), the whole report ~{baseline:.0f} s")
        print(f"  ratio whole report Exudyn/fast: {baseline / wall:.1f}x; replay solves {base_solve / fast_solve:.0f}x")
        del sc
    return 0


if __name__ == "__main__":
    sys.exit(main())
