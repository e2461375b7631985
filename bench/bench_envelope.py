"""Benchmark of the design load envelope (issue 23): ``taxisim loads`` over 1000 cases of 60 s on 2 cores.

The matrix: 5 taxi speeds x 2 mass cases x 4 pavements x 25 seeds = 1000 cases (``--cases 100``: 5 x 2 x
2 pavements x 5 seeds), each 60 s analysed after the 10 s lead-in (+ a 2 s run-out),
nonlinear gear, fast engine, ``--workers 2``. The command runs as a user runs it (a subprocess, cold: worker
start-up and kernel cache loads included) and its wall time is printed.

Baselines measured in the same run, on a sample of the cases (every k-th, ``--sample`` of them) and
scaled to the whole matrix: the single-run kernel time (``mbs.fast_engine.solve`` of each case's inputs,
the compiled RK4 loop alone, one case per call) and the whole single run (``mbs.simulate.run`` with the fast
engine: the profile's synthesis, set-up, kernel, outputs). The ratios say what the envelope costs over the bare kernels and what it
saves over running the cases one by one in one process.

Run: python bench/bench_envelope.py [--cases 1000|100] [--sample 40] [--workers 2] [--keep DIR]
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEEDS = (40, 60, 80, 100, 120)
MASSES = ("taxi", "landing")
PAVEMENTS = ("asphalt-china", "asphalt-abroad", "cement-china", "cement-abroad")


def matrix_text(cases: int) -> str:
    if cases == 1000:
        pav, seeds = PAVEMENTS, 25
    elif cases == 100:
        pav, seeds = PAVEMENTS[:2], 5
    else:
        raise SystemExit("--cases: 1000 or 100")
    return (f"speeds_kmh = {list(SPEEDS)}\nmass_cases = {list(MASSES)}\n"
            f"pavements = {list(pav)}\nseeds = {list(range(1, seeds + 1))}\nduration_s = 60\n")


def single_run_times(matrix, sample: int):
    """(kernel seconds, whole single-run seconds, cases timed) on every k-th case of the matrix."""
    from mbs import fast_engine, simulate
    from mbs.gear import gear_laws
    from mbs.studies import envelope as ev

    tasks = matrix.tasks()
    step = max(1, len(tasks) // sample)
    chosen = tasks[::step][:sample]
    kernel = whole = kernel_cpu = whole_cpu = 0.0
    cache = {}
    for t in chosen:
        t0, c0 = time.perf_counter(), time.process_time()
        ac, sc, exc = ev._case_inputs(t["spec"], t["settings"], cache, t["aircraft"])  # the profile, as taxisim run makes it
        whole += time.perf_counter() - t0
        whole_cpu += time.process_time() - c0
        laws = gear_laws(ac)
        fast_engine.warm_up(batch=False, lawset=fast_engine.lawset_of(ac, "nonlinear", laws))
        inp = simulate.run_inputs(ac, sc, exc, "nonlinear", laws)
        t0, c0 = time.perf_counter(), time.process_time()
        fast_engine.solve(ac, "nonlinear", laws, *inp.solve_args())
        kernel += time.perf_counter() - t0
        kernel_cpu += time.process_time() - c0
        t0, c0 = time.perf_counter(), time.process_time()
        simulate.run(ac, sc, exc, engine="fast")
        whole += time.perf_counter() - t0
        whole_cpu += time.process_time() - c0
    return kernel, whole, kernel_cpu, whole_cpu, len(chosen)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--sample", type=int, default=40, help="cases timed one by one for the baselines")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--keep", default=None, help="copy the command's output folder here")
    args = ap.parse_args()
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": f"{root}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    with tempfile.TemporaryDirectory(prefix="taxisim-bench-envelope-") as tmp:
        mfile = Path(tmp) / "matrix.toml"
        mfile.write_text(matrix_text(args.cases))
        out = Path(tmp) / "out"
        t0 = time.perf_counter()
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.run([sys.executable, "-m", "mbs.cli", "loads", "--matrix", str(mfile), "--workers",
                               str(args.workers), "--out", str(out)], check=False, env=env, capture_output=True,
                              text=True)
        wall = time.perf_counter() - t0
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)  # the command and its workers
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return 1
        if args.keep:
            shutil.copytree(out, args.keep, dirs_exist_ok=True)
            shutil.copy(mfile, Path(args.keep) / "matrix.toml")
        sys.path.insert(0, str(root))
        from mbs.studies import envelope as ev
        matrix = ev.Matrix.from_toml(mfile)
        n = len(matrix.cases())
        load0 = os.getloadavg()[0]
        kernel, whole, kernel_cpu, whole_cpu, timed = single_run_times(matrix, args.sample)
    scale = n / timed
    k_total, w_total, kc_total, wc_total = (x * scale for x in (kernel, whole, kernel_cpu, whole_cpu))
    print(f"taxisim loads: {n} cases of 60 s (+10 s lead-in, 2 s run-out), {args.workers} workers, "
          f"{os.cpu_count()} cores: {wall:.1f} s wall ({wall / n * 1e3:.0f} ms a case), {cpu:.1f} s CPU "
          f"(command and workers), cold start included; load average {load0:.1f} at the end")
    print(f"  sum of single-run kernel times (fast_engine.solve, {timed} cases timed one by one, x {scale:g}): "
          f"{k_total:.1f} s wall, {kc_total:.1f} s CPU -> envelope / kernels = {wall / k_total:.2f} wall, "
          f"{cpu / kc_total:.2f} CPU")
    print(f"  sum of whole single runs (profile synthesis + simulate.run fast, same cases): {w_total:.1f} s wall, "
          f"{wc_total:.1f} s CPU "
          f"-> envelope / single runs = {wall / w_total:.2f} wall, {cpu / wc_total:.2f} CPU")
    print("  (on a loaded machine wall times measure the share of the cores each process got: compare CPU)")
    print("  " + proc.stdout.strip().splitlines()[0])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
