"""``mc --nonlinear`` wall time against its kernel time (issue 24 target: wall <= 1.5 x (samples x single-run
kernel time / workers), i.e. synthesis, statistics, Welch, chi-square, I/O and process start together
below half the kernel time).

Runs ``taxisim mc --nonlinear --groups Cn --samples N --duration D --workers W`` as a whole process for
this checkout and a baseline checkout (default /work/main, its own PYTHONPATH), alternating, each into a
fresh folder after an untimed warm-up of numba's caches. The kernel time is measured here, in this
process: the single-run kernel (``mbs.fast_engine.solve``) on the study's default 60 s taxi, best of
``--repeat``, printed per RK4 step and per right-hand-side evaluation (4 a step), beside the batch kernel's
cost per run-step (its SIMD lanes: runs side by side, ``mbs.fast_engine.LANES``). Prints wall, the bound
1.5 x N x kernel / W, the ratio wall / (N x kernel / W) (target <= 1.5) for this checkout and the baseline,
and the same ratio in CPU time (the study's processes' user + system time against N x the kernel's thread
time: on a machine shared with other work the wall ratio carries the load, the CPU ratio does not), with
the load average beside each figure. Then where the time goes: a cProfile (thread time, serial kernel) of
the in-process study of ``--profile-samples`` samples, per sample and per part, and the study's fixed costs.

    python bench/bench_mc_overhead.py [--samples 500] [--duration 60] [--workers 2] [--profile-samples 128]
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE))


def load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def kernel_time(duration: float, repeat: int) -> tuple:
    """(best single-run kernel time [s], its steps, best batch kernel time per run [s] of 32 study draws) of
    the default nonlinear taxi (the study's run) of ``duration``, thread time (the work, not the load)."""
    from mbs import excitation, fast_engine, scenarios, simulate
    from mbs.gear import gear_laws
    from profiles.psd_models import get_preset
    from psd_reference.aircraft import load_aircraft

    ac = load_aircraft("b737-800", "taxi")
    laws = gear_laws(ac)
    sc = scenarios.taxi(100 / 3.6, duration=duration, ac=ac)
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=1)
    inp = simulate.run_inputs(ac, sc, exc, "nonlinear", laws)
    lawset = fast_engine.lawset_of(ac, "nonlinear", laws)
    fast_engine.warm_up(batch=True, lawset=lawset)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.thread_time()
        fast_engine.solve(ac, "nonlinear", laws, *inp.solve_args())
        best = min(best, time.thread_time() - t0)
    # the batch kernel on 32 draws of the study (Cn), serial, its memory reused as a study reuses it
    from mbs.studies import montecarlo as nl
    study = nl.NonlinearStudy(samples=32, cases=("Cn",), run={**nl.DEFAULT_RUN, "duration_s": duration})
    draws = [nl._sample_inputs(t, {}) for t in study.tasks()]
    P = np.stack([fast_engine.pack_parameters(d[1], "nonlinear", d[2]) for d in draws])
    x0 = np.tile(inp.x0, (len(draws), 1))
    scratch, batch = {}, float("inf")
    for _ in range(max(2, repeat // 2)):
        t0 = time.thread_time()
        fast_engine.solve_batch(P, "nonlinear", inp.pieces, inp.step, inp.ratio, None, x0, inp.v0,
                                parallel=False, lawset=lawset, **({"scratch": scratch} if _has_scratch() else {}))
        batch = min(batch, (time.thread_time() - t0) / len(draws))
    return best, inp.pieces.shape[0], batch


def _has_scratch() -> bool:
    import inspect

    from mbs import fast_engine
    return "scratch" in inspect.signature(fast_engine.solve_batch).parameters


def study_wall(tree: Path, argv: list, out: Path) -> tuple:
    """(wall [s], CPU [s]: user + system of the study's processes) of one study run as a command."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import sys; from mbs.cli import main; sys.exit(main(sys.argv[1:]))",
                    *argv, "--out", str(out)], env=env, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, cwd=tree)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


PARTS = {  # cProfile (file, function) -> the parts (cumulative thread time of the outermost match)
    "kernel (solve_batch)": ("fast_engine.py", "solve_batch"),
    "outputs from the state (fast_result)": ("simulate.py", "fast_result"),
    "statistics (Welch, band limit, chi-square)": ("statistics.py", "response_statistics"),
    "  of which band limit (DCT)": ("statistics.py", "band_limit"),
    "  of which Welch + chi-square": ("estimation.py", "welch_core"),
    "inputs (aircraft, laws, synthesis)": ("montecarlo.py", "_sample_inputs"),
    "road inputs on the step grid": ("simulate.py", "run_inputs"),
    "samples.jsonl I/O": ("runner.py", "_append"),
}
FIXED = {  # once per study
    "PEM on the same draws (pem_beside)": ("montecarlo.py", "pem_beside"),
    "products (tables, plots)": ("mc.py", "_write_products"),
}


def profile(argv: list, samples: int) -> None:
    """Where the time goes: the in-process study (workers 1, serial kernel) under cProfile's thread time."""
    import cProfile
    import io
    import pstats
    from contextlib import redirect_stderr, redirect_stdout

    from mbs import fast_engine
    from mbs.cli import main as cli
    fast_engine.PARALLEL_MIN_RUNS = 1 << 30  # serial kernel: thread time is the work
    with redirect_stdout(io.StringIO()), redirect_stderr(io.StringIO()):
        cli([*argv[:-2], "--out", argv[-1] + "-warm"])  # imports, numba caches
    prof = cProfile.Profile(time.thread_time)
    t0, c0 = time.perf_counter(), time.thread_time()
    with redirect_stdout(io.StringIO()), redirect_stderr(io.StringIO()):
        prof.runcall(cli, argv)
    wall, total = time.perf_counter() - t0, time.thread_time() - c0
    st = pstats.Stats(prof)

    def cum(file, fn):
        return sum(v[3] for k, v in st.stats.items() if k[0].endswith(file) and k[2] == fn)

    print(f"where the time goes: the in-process study of {samples} samples (workers 1, serial kernel), "
          f"{total:.1f} s thread time under cProfile ({wall:.1f} s wall), load {load()}:")
    print(f"  {'per sample':<44} {'ms':>7}  {'share':>6}")
    for label, (file, fn) in PARTS.items():
        c = cum(file, fn)
        print(f"  {label:<44} {1e3 * c / samples:7.1f}  {100 * c / total:5.1f} %")
    per = sum(cum(f, fn) for lb, (f, fn) in PARTS.items() if not lb.startswith("  "))
    rest = total - per - sum(cum(f, fn) for f, fn in FIXED.values())
    print(f"  {'once per study':<44} {'s':>7}")
    for label, (file, fn) in FIXED.items():
        c = cum(file, fn)
        print(f"  {label:<44} {c:7.2f}  {100 * c / total:5.1f} %")
    print(f"  {'the rest (start, results file, collect)':<44} {rest:7.2f}  {100 * rest / total:5.1f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=500)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1, help="timed studies of each checkout")
    ap.add_argument("--baseline", type=Path, default=Path("/work/main"))
    ap.add_argument("--profile-samples", type=int, default=128, help="samples of the profile (0: none)")
    args = ap.parse_args()
    argv = ["mc", "--nonlinear", "--groups", "Cn", "--samples", str(args.samples), "--duration",
            f"{args.duration:g}", "--workers", str(args.workers)]
    k, nsteps, kb = kernel_time(args.duration, 5)
    ideal = args.samples * k / args.workers
    print(f"single-run kernel, {args.duration:g} s taxi: {k * 1e3:.1f} ms thread time, {nsteps} RK4 steps: "
          f"{1e9 * k / nsteps:.0f} ns a step, 4 right-hand-side evaluations a step: {1e9 * k / nsteps / 4:.0f} ns "
          f"each (load {load()})")
    print(f"batch kernel (this checkout, 32 draws, serial): {kb * 1e3:.1f} ms a run, {1e9 * kb / nsteps:.0f} ns a "
          f"run-step: {k / kb:.2f}x the single-run kernel per core")
    print(f"target: {args.samples} samples / {args.workers} workers: kernel bound {ideal:.1f} s, "
          f"target wall <= 1.5 x that = {1.5 * ideal:.1f} s")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        small = [*argv[:5], "4", *argv[6:]]
        for tree in (HERE, args.baseline):
            study_wall(tree, small, tmp / f"warm-{tree.name}")
        best = {}
        for r in range(args.repeat):
            for tree in (args.baseline, HERE):
                w, c = study_wall(tree, argv, tmp / f"{tree.name}-{r}")
                prev = best.get(tree, (w, c))
                best[tree] = (min(prev[0], w), min(prev[1], c))
                print(f"  {'this' if tree == HERE else 'baseline':<9} wall {w:7.1f} s   ratio {w / ideal:5.2f}   "
                      f"CPU {c:7.1f} s   CPU ratio {c / (args.samples * k):5.2f}   load {load()}")
    (now, now_c), (base, base_c) = best[HERE], best[args.baseline]
    bound_c = args.samples * k
    print(f"{'':<10}{'target':>10}{'bound':>10}{'before':>10}{'after':>10}{'ratio':>18}")
    print(f"{'wall [s]':<10}{1.5 * ideal:10.1f}{ideal:10.1f}{base:10.1f}{now:10.1f}"
          f"{f'  {now / ideal:.2f} (was {base / ideal:.2f})':>18}")
    print(f"{'CPU [s]':<10}{1.5 * bound_c:10.1f}{bound_c:10.1f}{base_c:10.1f}{now_c:10.1f}"
          f"{f'  {now_c / bound_c:.2f} (was {base_c / bound_c:.2f})':>18}")
    print(f"mc --nonlinear: speed-up {base / now:.2f}x wall, {base_c / now_c:.2f}x CPU; target ratio <= 1.5: wall "
          f"{'met' if now / ideal <= 1.5 else 'NOT met'}, CPU {'met' if now_c / bound_c <= 1.5 else 'NOT met'}")
    if args.profile_samples:
        with tempfile.TemporaryDirectory() as d:
            pargv = [*argv[:5], str(args.profile_samples), *argv[6:-1], "1", "--out", str(Path(d) / "p")]
            profile(pargv, args.profile_samples)


if __name__ == "__main__":
    main()
