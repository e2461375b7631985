"""``taxisim validate`` wall and CPU time (issue 24 target: ``validate --quick`` <= 60 s on 2 cores; the full
validation printed with its time).

Times whole processes of this checkout and of a baseline checkout (default /work/main, its own
PYTHONPATH) in the same session, alternating (``--repeat`` rounds), each into a fresh folder, with the
load average beside every figure; prints wall and CPU time (user + system of the command and its worker
processes: on a machine shared with other jobs the wall time grows with the load, the CPU time much less)
and the ratios this / baseline of both, and how far the two checkouts' results differ (summary.json:
variance ratios, fractions of bins in band, rms ratios, mean strokes; a baseline that ran its records on
Exudyn and this checkout on the fast engine should differ by the engines' 1e-5). ``--baseline none`` times
this checkout alone (the full validation of a baseline checkout takes tens of minutes).

    python bench/bench_validate.py [--full] [--engine fast+exudyn|exudyn|fast] [--workers W]
                                   [--baseline /work/main|none] [--repeat N]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
TARGET_QUICK_S = 60.0


def load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(tree: Path, argv: list, out: Path) -> tuple:
    """(wall [s], CPU [s]) of one ``taxisim`` process of ``tree`` (its workers included)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    c0 = children_cpu()
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import sys; from mbs.cli import main; sys.exit(main(sys.argv[1:]))",
                    *argv, "--out", str(out)], env=env, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, cwd=tree)
    return time.perf_counter() - t0, children_cpu() - c0


def largest_differences(a: Path, b: Path) -> dict:
    """Largest |this - baseline| of the figures both summary.json files hold, per kind of figure."""
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    out = {"variance_ratio": 0.0, "fraction_in_band": 0.0, "rms_ratio": 0.0, "mean_stroke_m": 0.0}
    for key, cond in sa["linear"].items():
        for k, r in cond.items():
            if isinstance(r, dict) and key in sb["linear"]:
                for f in ("variance_ratio", "fraction_in_band"):
                    out[f] = max(out[f], abs(r[f] - sb["linear"][key][k][f]))
    for ra, rb in zip(sa["nonlinear"], sb["nonlinear"]):
        out["rms_ratio"] = max(out["rms_ratio"], *(abs(ra["rms_ratio"][k] - rb["rms_ratio"][k]) for k in ra["rms_ratio"]))
        ma, mb = ra["mean_stroke_m"]["simulated"], rb["mean_stroke_m"]["simulated"]
        out["mean_stroke_m"] = max(out["mean_stroke_m"], *(abs(ma[g] - mb[g]) for g in ma))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the full validation instead of --quick")
    ap.add_argument("--engine", default=None, help="this checkout's --engine (default: its default)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--baseline", default="/work/main", help="baseline checkout, or none")
    ap.add_argument("--repeat", type=int, default=1, help="alternating rounds (default 1)")
    args = ap.parse_args()
    common = ["validate"] + ([] if args.full else ["--quick"])
    common += ["--workers", str(args.workers)] if args.workers else []
    trees = {"this": (HERE, common + (["--engine", args.engine] if args.engine else []))}
    if args.baseline != "none":
        trees["baseline"] = (Path(args.baseline).resolve(), common)  # its own default engine
    for name, (tree, _) in trees.items():
        rev = subprocess.run(["git", "-C", str(tree), "log", "-1", "--format=%h %s"], check=False,
                             capture_output=True, text=True)
        print(f"{name}: {tree} at {rev.stdout.strip()[:72] or '(not a git checkout)'}")
    print(f"{os.cpu_count()} cores; load at start {load()}")
    times = {k: [] for k in trees}
    with tempfile.TemporaryDirectory() as d:
        for i in range(args.repeat):
            for name, (tree, argv) in trees.items():
                wall, cpu = timed(tree, argv, Path(d) / f"{name}{i}")
                times[name].append((wall, cpu))
                print(f"  {' '.join(argv):<34} {name:<9} wall {wall:7.1f} s  CPU {cpu:7.1f} s   load {load()}",
                      flush=True)
        if "baseline" in trees:
            diff = largest_differences(Path(d) / "this0", Path(d) / "baseline0")
            print("largest |this - baseline| of the results: "
                  + ", ".join(f"{k} {v:.2g}" for k, v in diff.items()))
    best = {k: (min(w for w, _ in v), min(c for _, c in v)) for k, v in times.items()}
    label = " ".join(common)
    now = best["this"]
    line = f"{label}: this wall {now[0]:.1f} s, CPU {now[1]:.1f} s"
    if "baseline" in best:
        base = best["baseline"]
        line += (f"; baseline wall {base[0]:.1f} s, CPU {base[1]:.1f} s; ratio wall {now[0] / base[0]:.2f}, "
                 f"CPU {now[1] / base[1]:.2f}")
    if not args.full:
        line += f"   target <= {TARGET_QUICK_S:g} s wall: {'met' if now[0] <= TARGET_QUICK_S else 'NOT met'}"
        line += f" (CPU / 2 cores {now[1] / 2:.1f} s)"
    print(line + f"   (best of {args.repeat}; load at end {load()})")


if __name__ == "__main__":
    main()
