"""End-to-end ``taxisim run`` (issue 24 target: ``run --engine fast``, default 120 s taxi with plots, <= 3 s
wall after the first compile; the Exudyn run no slower).

Times whole processes of this checkout against a baseline checkout (default /work/main, run with its own
PYTHONPATH) in the same session, alternating them so that both see the same machine load, each into a
fresh output folder; one untimed run of each first compiles (or loads) numba's caches. Prints the best
wall time of each, their ratio, the load average (``uptime``) beside every figure, and where the time goes
in this checkout (--phases: imports, gear laws, excitation and solve, statistics, CSVs, plots, hashing).

    python bench/bench_run.py [--repeat 3] [--baseline /work/main] [--exudyn] [--phases]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
TARGET_S = 3.0
PHASES = r'''
import sys, time, functools, os
T = {}
def wrap(owner, name, label):
    f = getattr(owner, name, None)
    if f is None:
        return
    @functools.wraps(f)
    def g(*a, **k):
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return f(*a, **k)
        finally:
            w, c = T.get(label, (0.0, 0.0))
            T[label] = (w + time.perf_counter() - t0, c + time.process_time() - c0)
    setattr(owner, name, g)
t0, c0 = time.perf_counter(), time.process_time()
from mbs.cli import main
import mbs.cli.run as R, mbs.cli.output as O, mbs.simulate as S, mbs.loadspectra as L
import psd_reference.statlin as SL, psd_reference.pem as PEM, mbs.excitation as E
T["imports before the run"] = (time.perf_counter() - t0, time.process_time() - c0)
wrap(SL, "resolve_gear_laws", "gear laws (statistical linearisation check)")
wrap(E, "synthesised", "excitation (profile synthesis)")
wrap(S, "run", "simulate.run (inputs, compile/cache load, solve, outputs)")
wrap(S.RunResult, "statistics", "statistics (Welch, band limit, ride)")
wrap(PEM, "pem_response", "PEM reference")
wrap(L, "level_crossings", "level crossings")
wrap(L, "rainflow_spectra", "rainflow")
wrap(S.RunResult, "summary", "summary")
wrap(O, "write_csv", "CSV writes in the main thread (inputs, welch, crossings)")
wrap(O.BackgroundCSV, "wait", "waiting for the background timeseries.csv")
wrap(R, "_write_spectra", "crossings.csv + rainflow.csv")
for mod, names in (("mbs.plots.run", ("plot_time_histories", "plot_welch")),
                   ("mbs.plots.loadspectra", ("plot_crossings", "plot_rainflow")),
                   ("mbs.plots.render", ())):
    try:
        m = __import__(mod, fromlist=["_"])
    except ImportError:
        continue
    for n in names:
        wrap(m, n, f"plots: {n}")
import mbs.plots.render as PR
wrap(PR.PngRenderer, "__init__", "plots: fork the figure process")
wrap(PR.PngRenderer, "submit", "plots: send the figure jobs")
wrap(PR.PngRenderer, "wait", "plots: wait for the figure process")
wrap(O, "_sha256", "manifest hashes")
t1, c1 = time.perf_counter(), time.process_time()
main(sys.argv[1:])
T["main (all of the run)"] = (time.perf_counter() - t1, time.process_time() - c1)
ch = os.times()
T["children's CPU (forked renderers)"] = (float("nan"), ch.children_user + ch.children_system)
print("PHASES", repr(T), file=sys.stderr)
'''


def load() -> str:
    return os.getloadavg().__repr__()[1:-1].replace(",", "")


def wall(tree: Path, argv: list, out: Path) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import sys; from mbs.cli import main; sys.exit(main(sys.argv[1:]))",
                    *argv, "--out", str(out)], env=env, check=True, stdout=subprocess.DEVNULL, cwd=tree)
    return time.perf_counter() - t0


def compare(label: str, argv: list, baseline: Path, repeat: int, tmp: Path) -> None:
    for tree in (HERE, baseline):  # the first compile (or cache load) of each checkout, untimed
        wall(tree, argv, tmp / f"warm-{tree.name}")
    best = {HERE: float("inf"), baseline: float("inf")}
    for k in range(repeat):
        for tree in (HERE, baseline):
            w = wall(tree, argv, tmp / f"{tree.name}-{label.split()[0]}-{k}")
            best[tree] = min(best[tree], w)
            print(f"  {label:<28} {('this' if tree == HERE else 'baseline'):<9} {w:7.2f} s   load {load()}", flush=True)
    now, base = best[HERE], best[baseline]
    verdict = f"target <= {TARGET_S:g} s: {'met' if now <= TARGET_S else 'NOT met'}" if "fast" in label else \
        ("no slower: " + ("yes" if now <= 1.1 * base else "NO"))
    print(f"{label:<30} this {now:6.2f} s   baseline {base:6.2f} s   ratio {now / base:5.2f}   {verdict}")


def phases(argv: list, tmp: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(HERE)}
    out = subprocess.run([sys.executable, "-c", PHASES, *argv, "--out", str(tmp / "phases")], env=env,
                         check=True, capture_output=True, text=True, cwd=HERE)
    line = [ln for ln in out.stderr.splitlines() if ln.startswith("PHASES")][-1]
    times = eval(line[len("PHASES "):], {"nan": float("nan")})  # our own child's dict of floats
    print(f"where the time goes in this checkout (load {load()}; wall and CPU of this process, nested phases "
          "overlap):")
    print(f"  {'phase':<62} {'wall [s]':>8} {'CPU [s]':>8}")
    for name, (w, c) in times.items():
        print(f"  {name:<62} {w:8.2f} {c:8.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", type=Path, default=Path("/work/main"))
    ap.add_argument("--exudyn", action="store_true", help="also the default Exudyn run")
    ap.add_argument("--phases", action="store_true", help="a phase breakdown of this checkout's fast run")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        compare("run --engine fast", ["run", "--engine", "fast"], args.baseline, args.repeat, tmp)
        if args.exudyn:
            compare("run (exudyn)", ["run"], args.baseline, args.repeat, tmp)
        if args.phases:
            phases(["run", "--engine", "fast"], tmp)


if __name__ == "__main__":
    main()
