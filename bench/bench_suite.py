"""The default test run (the README's ``python -m pytest``): wall and CPU time, this checkout against a baseline.

Issue 24's target: the default run <= 180 s wall on an idle 2-core machine. The machine is shared, so wall
time here is not the idle figure: the script measures, per run, the wall time, the CPU time of the whole
process tree (user + system of pytest and every process it waited for: its xdist workers, their
subprocess commands and pool workers) and, through the plugin bench/suite_cpu.py, the CPU time of every
test and which worker ran it. From these it estimates the idle 2-core wall time: the largest per-worker sum
of its tests' CPU times plus its start (imports, collection); for a serial run the sum of all. (A test
whose own pool keeps both cores busy counts its CPU once, so the estimate errs high for those; sleeps are
few and short beside the work they wait for.)

    python bench/bench_suite.py                       # this checkout, fresh numba cache (as CI installs)
    python bench/bench_suite.py --baseline DIR        # and a baseline checkout, alternating, same session
    python bench/bench_suite.py --warm --runs 2       # numba's cache kept between runs

Each tree runs with its own ``PYTHONPATH`` (bench/ of this checkout added for the plugin) and the
arguments ``-q -p no:cacheprovider -p suite_cpu`` beside its own pyproject's addopts. ``--fresh`` (the
default) deletes numba's cache files (``*.nbi``/``*.nbc`` below the tree) before each run, as a fresh
install has none. Do not point ``--baseline`` at a checkout someone works in: the run writes caches there.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


#: the baseline measured at the start of issue 24's test-suite work (main at 2287fd9, serial, fresh numba
#: cache, /usr/bin/time -v of `python -m pytest --durations=60`, 2026-12-18 18:18-18:45 UTC, load 0.2 at the
#: start and 8.7 at the end): printed when no --baseline runs beside this checkout
RECORDED_BEFORE = {"tree": "main 2287fd9 (recorded)", "result": "1131 passed, 13 deselected", "wall_s": 1565.6,
                   "cpu_s": 534.37 + 21.92, "load": (0.2, 8.7), "workers": 1,
                   "idle_estimate_s": 534.37 + 21.92}


def clear_numba_cache(tree: Path) -> int:
    n = 0
    for pattern in ("*.nbi", "*.nbc"):
        for p in tree.rglob(pattern):
            if "__pycache__" in p.parts:
                p.unlink()
                n += 1
    return n


def cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_suite(tree: Path, fresh: bool, extra) -> dict:
    """One default run of ``tree``'s suite; its figures."""
    if fresh:
        clear_numba_cache(tree)
    with tempfile.TemporaryDirectory(prefix="suite-cpu-") as folder:
        env = dict(os.environ, PYTHONPATH=f"{tree}{os.pathsep}{HERE}", TAXISIM_SUITE_CPU_DIR=folder)
        load0 = os.getloadavg()[0]
        c0, t0 = cpu_children(), time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "suite_cpu",
                               *extra], cwd=tree, env=env, capture_output=True, text=True)
        wall, cpu = time.perf_counter() - t0, cpu_children() - c0
        load1 = os.getloadavg()[0]
        tests, starts = [], {}
        for f in Path(folder).glob("*.jsonl"):
            for line in f.read_text().splitlines():
                rec = json.loads(line)
                if "start_cpu_s" in rec:
                    starts[rec["worker"]] = rec["start_cpu_s"]
                else:
                    tests.append(rec)
    tail = [ln for ln in proc.stdout.strip().splitlines() if ln.strip()][-1:] or [""]
    per_worker = defaultdict(float)
    for t in tests:
        per_worker[t["worker"]] += t["cpu_s"]
    for w, s in starts.items():
        per_worker[w] += s
    return {"tree": str(tree), "returncode": proc.returncode, "result": tail[0], "wall_s": wall, "cpu_s": cpu,
            "load": (load0, load1), "tests": tests, "workers": len(per_worker),
            "idle_estimate_s": max(per_worker.values()) if per_worker else float("nan"),
            "per_worker_cpu_s": dict(per_worker), "stdout_tail": proc.stdout[-3000:] + proc.stderr[-2000:]}


def slowest(res: dict, n: int) -> list:
    return sorted(res["tests"], key=lambda t: -t["cpu_s"])[:n]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", type=Path, help="a baseline checkout (e.g. `git archive main` unpacked)")
    ap.add_argument("--runs", type=int, default=1, help="runs of each tree, alternating (default 1)")
    ap.add_argument("--warm", action="store_true", help="keep numba's on-disk cache between runs")
    ap.add_argument("--top", type=int, default=20, help="the N slowest tests by CPU time (default 20)")
    ap.add_argument("--json", type=Path, help="write every figure here")
    ap.add_argument("pytest_args", nargs="*", help="extra pytest arguments (after --)")
    args = ap.parse_args(argv)
    trees = [("this", ROOT)] + ([("baseline", args.baseline.resolve())] if args.baseline else [])
    results = defaultdict(list)
    for i in range(args.runs):
        for name, tree in trees:
            res = run_suite(tree, not args.warm, args.pytest_args)
            results[name].append(res)
            print(f"run {i + 1} {name:8s} {res['result']!r}: wall {res['wall_s']:.1f} s, CPU {res['cpu_s']:.1f} s, "
                  f"load {res['load'][0]:.1f} -> {res['load'][1]:.1f}, {res['workers']} worker(s), idle 2-core "
                  f"estimate {res['idle_estimate_s']:.1f} s", flush=True)
            if res["returncode"] != 0:
                print(res["stdout_tail"])
    print()
    print(f"{'tree':10s} {'runs':>4s} {'wall s':>8s} {'CPU s':>8s} {'load':>10s} {'idle 2-core est. s':>19s}")
    for name, runs in results.items():
        wall = min(r["wall_s"] for r in runs)
        cpu = min(r["cpu_s"] for r in runs)
        est = min(r["idle_estimate_s"] for r in runs)
        load = f"{min(r['load'][0] for r in runs):.1f}-{max(r['load'][1] for r in runs):.1f}"
        print(f"{name:10s} {len(runs):4d} {wall:8.1f} {cpu:8.1f} {load:>10s} {est:19.1f}")
    before = (min(r["idle_estimate_s"] for r in results["baseline"]) if "baseline" in results
              else RECORDED_BEFORE["idle_estimate_s"])
    if "baseline" not in results:
        r = RECORDED_BEFORE
        print(f"{'before':10s} {1:4d} {r['wall_s']:8.1f} {r['cpu_s']:8.1f} {r['load'][0]:.1f}-{r['load'][1]:.1f}"
              f" {r['idle_estimate_s']:19.1f}   ({r['tree']}, serial: CPU = its idle estimate)")
    ratio = min(r["idle_estimate_s"] for r in results["this"]) / before
    print(f"idle 2-core estimate, this / {'baseline' if 'baseline' in results else 'before'}: {ratio:.2f} "
          "(target: this <= 180 s)")
    for name, runs in results.items():
        best = min(runs, key=lambda r: r["cpu_s"])
        print(f"\n{args.top} slowest tests of {name} by CPU time (run with CPU {best['cpu_s']:.1f} s):")
        for t in slowest(best, args.top):
            print(f"  {t['cpu_s']:7.2f} s CPU  {t['wall_s']:7.2f} s wall  {t['nodeid']}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0 if all(r["returncode"] == 0 for runs in results.values() for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
