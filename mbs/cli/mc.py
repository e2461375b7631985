"""``taxisim mc``: Monte Carlo over structural parameters (SPEC section 10), PEM or nonlinear Exudyn runs."""
from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path

from profiles.errors import InputError
from profiles.psd_models import PRESET_RANGES
from psd_reference.aircraft import KMH, load_aircraft
from psd_reference.montecarlo import (
    DEFAULT_COV,
    DEFAULT_LINEARISATION,
    DEFAULT_SAMPLES,
    DEFAULT_TRUNCATION,
    GROUPS,
    INTERVAL_LEVEL,
    LINEARISATIONS,
    MIN_INTERVAL_SAMPLES,
    RESPONSES,
    ROUGHNESS,
    check_cov,
    interval_warning,
    monte_carlo_study,
)
from psd_reference.statlin import StatLinError

from . import command_help
from .common import RunFailure, UsageError, choice, resumable_study_errors
from .options import add_aircraft, add_engine, add_mass, add_out, add_pavement, add_seed, add_speed, add_workers
from .output import claim_folder, safe_output, write_json

#: default samples per case of the nonlinear study (each sample is one Exudyn run)
NONLINEAR_SAMPLES = 20
#: default run length of a nonlinear sample [s]
NONLINEAR_DURATION_S = 70.0
#: the nonlinear study's finished samples, appended as they finish (what a rerun resumes from)
SAMPLES_FILE = "samples.jsonl"


def register(sub):
    p = sub.add_parser("mc", help=command_help("mc"),
                       description="Coefficient of variation of the variance of CGA, PSA, NGDLC, MGDLC when "
                                   "each parameter group (and all at once) is normal with CoV 0.05 about "
                                   "its Table 2 value (SPEC section 10).")
    p.add_argument("--samples", type=int, default=None,
                   help=f"samples per group (default {DEFAULT_SAMPLES}; {NONLINEAR_SAMPLES} with --nonlinear)")
    add_seed(p, 0, "seed of every draw (default 0)")
    p.add_argument("--cov", type=float, default=DEFAULT_COV,
                   help="coefficient of variation (default 0.05; below 0.25, so that every factor "
                        "1 + cov z, |z| <= 4, is positive)")
    p.add_argument("--nonlinear", action="store_true",
                   help="run the nonlinear Exudyn model per sample instead of the PEM (resumable)")
    add_workers(p, 1)
    add_engine(p, "fast")
    p.add_argument("--groups", nargs="+", metavar="GROUP", default=None,
                   help="subset of the groups: " + ", ".join(GROUPS) + " (and 'roughness', 'profile')")
    add_aircraft(p)
    add_mass(p)
    add_pavement(p)
    add_speed(p)
    p.add_argument("--random-roughness", action="store_true",
                   help="PEM: add a 'roughness' case (parameters uniform within the preset's ranges) and "
                        "draw the roughness in 'all' too")
    p.add_argument("--linearisation", default=None, choices=LINEARISATIONS,
                   help="PEM: 'fixed' scales Table 2's equivalent K, C (the paper's method, default); "
                        "'per-sample' scales the nonlinear strut laws as --nonlinear does and re-linearises "
                        "every sample at its own response (SPEC section 7; 4-6x the time). --nonlinear "
                        "shows both beside its own table")
    p.add_argument("--duration", type=float, default=None,
                   help=f"nonlinear: run length [s], the first 10 s are lead-in (default {NONLINEAR_DURATION_S:g})")
    p.add_argument("--profile", default=None, choices=("fixed", "per-sample"),
                   help="nonlinear: one profile for every sample, or one per sample (default fixed)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="nonlinear: run on a dask.distributed scheduler (e.g. tcp://host:8786) "
                        "instead of local processes")
    add_out(p, "taxisim-out/mc", keep=(SAMPLES_FILE,))
    p.set_defaults(func=run_mc)


def _check(args):
    if args.samples is None:
        args.samples = NONLINEAR_SAMPLES if args.nonlinear else DEFAULT_SAMPLES
    if args.samples < 2:
        raise UsageError(f"--samples must be at least 2, got {args.samples}")
    try:
        check_cov(args.cov, DEFAULT_TRUNCATION)
    except InputError as exc:
        raise UsageError(f"--cov: {exc}") from None
    if args.nonlinear and args.linearisation is not None:
        raise UsageError("--linearisation is a PEM option; --nonlinear shows the PEM study with both "
                         "linearisations beside its own table")
    args.linearisation = args.linearisation or DEFAULT_LINEARISATION
    if args.random_roughness and args.linearisation == "per-sample":
        raise UsageError("--random-roughness works with --linearisation fixed only (a per-sample "
                         "linearisation would need every sample's own input factorisation)")
    if not args.nonlinear:
        given = [f for f, v in (("--duration", args.duration), ("--profile", args.profile),
                                ("--scheduler", args.scheduler), ("--engine", args.engine != "fast" or None))
                 if v is not None]
        if given:
            raise UsageError(f"{', '.join(given)}: nonlinear-study option(s); add --nonlinear or drop them")
    args.duration = NONLINEAR_DURATION_S if args.duration is None else args.duration
    args.profile = args.profile or "fixed"
    if args.random_roughness and args.nonlinear:
        raise UsageError("--random-roughness is a PEM option; the nonlinear study varies profiles with "
                         "--profile per-sample or the 'profile' group")
    if args.random_roughness and args.pavement not in PRESET_RANGES:
        raise UsageError(f"--random-roughness needs a pavement with ranges: {', '.join(PRESET_RANGES)}")
    valid = (*GROUPS, "profile") if args.nonlinear else (*GROUPS, ROUGHNESS)
    for g in args.groups or ():
        choice(g, valid, "group")
    if args.nonlinear and (not math.isfinite(args.duration) or args.duration <= 12.0):
        raise UsageError(f"--duration must exceed the 10 s lead-in by a few seconds, got {args.duration:g}")
    ac = load_aircraft(args.aircraft, args.mass)
    if args.nonlinear or args.linearisation == "per-sample":
        from ..gear import gear_laws
        gear_laws(ac)  # the nonlinear runs and the per-sample linearisation need the file's strut laws
    return ac


def write_table(path: Path, result) -> None:
    """mc.csv: one row per group, the CoV of each response and the bounds of its 95 % interval (inf:
    unbounded; psd_reference.montecarlo.cov_interval, valid at every N)."""
    level = f"{100 * INTERVAL_LEVEL:g}"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["group", *RESPONSES, *(f"lo{level}_{r}" for r in RESPONSES),
                    *(f"hi{level}_{r}" for r in RESPONSES)])
        for i, c in enumerate(result.cases):
            w.writerow([c, *(f"{float(x):.10g}" for a in (result.cov, result.cov_lo, result.cov_hi) for x in a[i])])


def _write_products(out: Path, summary: dict, result, title: str) -> None:
    from ..plots.mc import plot_cov_bars
    write_table(out / "mc.csv", result)
    fig = plot_cov_bars(result.cases, RESPONSES, result.cov, (result.cov_lo, result.cov_hi), title,
                        samples=result.variance.shape[1])
    fig.savefig(out / "mc_cov.png", dpi=120)
    write_json(out / "mc.json", summary)


def _print_table(result):
    """The CoV table, with each 95 % interval from MIN_INTERVAL_SAMPLES samples on, else a warning line."""
    n = result.variance.shape[1]
    if n < MIN_INTERVAL_SAMPLES:
        print(f"  {'group':<10}" + "".join(f"{r:>10}" for r in RESPONSES) + "   (CoV of the 0.1-30 Hz band variance, %)")
        for i, c in enumerate(result.cases):
            print(f"  {c:<10}" + "".join(f"{100 * x:10.3f}" for x in result.cov[i]))
        print(f"warning: {interval_warning(n)}")
        return

    def cell(i, j):
        lo, hi = 100 * result.cov_lo[i, j], 100 * result.cov_hi[i, j]
        return " " + f"{100 * result.cov[i, j]:#.3g} [{lo:#.3g}-{hi:#.3g}]".rjust(21)
    print(f"  {'group':<10}" + "".join(f"{r:>22}" for r in RESPONSES)
          + f"   (CoV of the 0.1-30 Hz band variance, % [{100 * INTERVAL_LEVEL:g} % interval])")
    for i, c in enumerate(result.cases):
        print(f"  {c:<10}" + "".join(cell(i, j) for j in range(len(RESPONSES))))


def _progress_bar(total, desc):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="sample", file=sys.stderr, dynamic_ncols=True)


def run_mc(args) -> int:
    ac = _check(args)
    if args.nonlinear:
        return _run_nonlinear(args, ac)
    cases = tuple(args.groups) if args.groups else None
    ncases = len(cases) if cases else len(GROUPS) + (1 if args.random_roughness else 0)
    t0 = time.perf_counter()
    with _progress_bar(ncases * args.samples, f"mc (PEM, {args.linearisation} linearisation)") as bar:
        try:
            result = monte_carlo_study(ac, samples=args.samples, seed=args.seed, cov=args.cov,
                                       speed=args.speed * KMH, pavement=args.pavement,
                                       random_roughness=args.random_roughness or ROUGHNESS in (cases or ()),
                                       cases=cases, workers=args.workers, progress=bar.update,
                                       linearisation=args.linearisation)
        except StatLinError as exc:
            raise RunFailure(str(exc)) from None
    elapsed = time.perf_counter() - t0
    summary = {**result.summary(), "nonlinear": False, "statistics": {
                   "variance": "integral over band_hz of the PEM response PSD (trapezoid rule, df_hz grid; "
                               "SPEC section 8)",
                   "cov": "std (ddof = 1) / mean of the variance over a group's samples"},
               "speed_kmh": args.speed, "aircraft": ac.name,
               "mass_case": args.mass, "groups": list(result.cases), "responses": list(RESPONSES),
               "elapsed_s": round(elapsed, 3)}
    with safe_output(args.out, "mc", args.force) as out:
        _write_products(out, summary, result,
                        f"PEM Monte Carlo ({args.linearisation} linearisation), N = {args.samples}, CoV "
                        f"{args.cov:g}, {args.speed:g} km/h, {args.pavement}")
    print(f"taxisim mc ({args.linearisation} linearisation): {args.samples} samples x {len(result.cases)} cases "
          f"in {elapsed:.2f} s -> {args.out}")
    _print_table(result)
    return 0


def _executor_for(args):
    if args.scheduler is None:
        return None, None
    try:
        from distributed import Client
    except ImportError:
        raise UsageError("--scheduler needs dask.distributed (pip install distributed)") from None
    try:
        client = Client(args.scheduler)
    except (OSError, ValueError, TypeError) as exc:  # refused, timed out, or not an address
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise UsageError(f"--scheduler: cannot connect to {args.scheduler!r}: {reason}") from None
    return client, client.get_executor()


def _interrupted(exc, nl, study, samples_path: Path) -> int:
    """Say what an interrupted nonlinear study kept (and that a rerun resumes); its exit status."""
    from psd_reference.processes import exit_status, interrupt_text

    try:
        kept = len(nl.read_results(samples_path, study))
    except InputError:  # not this study's file (refused before anything ran) or damaged: say so
        kept = None
    total = len(study.cases) * study.samples
    what = f"{kept} of {total} samples" if kept is not None else "the finished samples"
    then = ("no table written; rerun the same command to write it (nothing is recomputed)" if kept == total
            else "rerun the same command to resume")
    print(f"taxisim mc: {interrupt_text(exc)}; {what} kept in {samples_path}: {then}", file=sys.stderr)
    return exit_status(exc)


def _run_nonlinear(args, ac) -> int:
    from ..studies import montecarlo as nl

    run = {**nl.DEFAULT_RUN, "mass_case": args.mass, "speed_mps": args.speed * KMH,
           "pavement": args.pavement, "duration_s": args.duration, "engine": args.engine}
    study = nl.NonlinearStudy(samples=args.samples, seed=args.seed, cases=tuple(args.groups or GROUPS),
                              cov=args.cov, profile=args.profile, run=run, aircraft=ac)
    client, executor = _executor_for(args)
    out = Path(args.out)
    samples_path = out / SAMPLES_FILE
    t0 = time.perf_counter()
    claim_folder(out, "mc --nonlinear", args.force, keep=(samples_path.name,))
    try:
        errors = resumable_study_errors("options", nl.SampleFailure, "samples", samples_path)
        with errors, _progress_bar(len(study.cases) * study.samples, "mc (nonlinear)") as bar:
            result = nl.run_nonlinear_study(study, nl.run_sample, samples_path, executor=executor,
                                            batch_fn=nl.run_sample_batch if args.engine == "fast" else None,
                                            workers=args.workers, progress=bar.update)
    except KeyboardInterrupt as exc:  # SIGINT, or SIGTERM (Terminated)
        return _interrupted(exc, nl, study, samples_path)
    finally:
        if client is not None:
            client.close()
    elapsed = time.perf_counter() - t0
    beside = nl.pem_beside(result, ac) if any(c != nl.PROFILE for c in result.cases) else {}
    summary = {**result.summary(), "speed_kmh": args.speed, "aircraft": ac.name, "mass_case": args.mass,
               "groups": list(result.cases), "responses": list(RESPONSES), "samples_file": samples_path.name,
               "elapsed_s": round(elapsed, 3),
               "statistics": {**nl.SAMPLE_STATISTICS, "cov": "std (ddof = 1) / mean of the variance over a "
                                                            "group's samples (samples.jsonl has every statistic)"},
               "pem_same_draws": {lin: {"cov": b.cov_table(), "elapsed_s": b.elapsed_s} for lin, b in beside.items()},
               "pem_same_draws_note": ("the PEM study on this study's own draws: 'fixed' scales Table 2's K, C "
                                       "(the paper's method), 'per-sample' scales the strut laws as this study "
                                       "does and re-linearises every sample (SPEC section 7)")}
    title = (f"nonlinear Monte Carlo, N = {args.samples}, CoV {args.cov:g}, {args.speed:g} km/h, "
             f"{args.pavement}, {args.duration:g} s runs")
    try:
        with safe_output(out, "mc --nonlinear", force=True, keep=(samples_path.name,)) as tmp:
            _write_products(tmp, summary, result, title)
    except KeyboardInterrupt as exc:  # while writing the tables: none is written, every sample is kept
        return _interrupted(exc, nl, study, samples_path)
    print(f"taxisim mc --nonlinear ({args.engine} engine): {args.samples} samples x {len(result.cases)} cases in "
          f"{elapsed:.1f} s "
          f"-> {args.out}")
    _print_table(result)
    _print_beside(result, beside)
    return 0


def _print_beside(result, beside: dict) -> None:
    """The CoVs of the PEM study on the same draws, fixed and per-sample linearisation, beside the nonlinear."""
    if not beside:
        return
    times = ", ".join(f"{lin} {b.elapsed_s:.2f} s" for lin, b in beside.items())
    print(f"  the PEM on the same draws (CoV of the variance, %: nonlinear / fixed / per-sample linearisation; "
          f"{times}):")
    print(f"  {'group':<10}" + "".join(f"{r:>24}" for r in RESPONSES))
    nt = result.cov_table()
    tabs = {lin: b.cov_table() for lin, b in beside.items()}
    for c in beside["fixed"].cases:
        cells = [f"{100 * nt[c][r]:.3g} / " + " / ".join(f"{100 * tabs[lin][c][r]:.3g}" for lin in beside)
                 for r in RESPONSES]
        print(f"  {c:<10}" + "".join(f"{x:>24}" for x in cells))
