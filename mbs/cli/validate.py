"""``taxisim validate``: the time-domain model against the PEM reference, with a Markdown report."""
from __future__ import annotations

import dataclasses
import os
import time

from psd_reference.linear_model import MAIN_RESPONSES

from . import command_help
from .options import add_engine, add_out, add_workers
from .output import safe_output, write_csv, write_json


def register(sub):
    p = sub.add_parser("validate", help=command_help("validate"),
                       description="Linear Exudyn vs PEM (Welch bands, variances) and nonlinear Exudyn vs the "
                                   "statistically linearised PEM over roughness scales and speeds.")
    p.add_argument("--quick", action="store_true",
                   help="reduced set: 100 km/h, asphalt and cement, isotropic, one seed, 130 s records, Exudyn "
                        "agreement over 20 s (the report lists what only the full validation checks)")
    add_workers(p, min(2, os.cpu_count() or 1))
    # the literal is mbs.studies.validation.CHECKED (tested): the parser is built without the study
    add_engine(p, "fast+exudyn", extra=("fast+exudyn",),
               help_text="fast+exudyn (default): statistical records on the fast engine, each condition's first "
                         "seconds also on Exudyn (the model of record) and compared series by series (SPEC "
                         "section 12); exudyn: every record on Exudyn (about 10x slower); fast: the fast engine "
                         "alone, Exudyn not checked")
    add_out(p, "taxisim-out/validate")
    p.set_defaults(func=run_validate)


def _report(results: dict, plan_name: str, elapsed: float, figures: dict, scope: dict) -> str:
    from ..studies.validation import percent_text

    lines = [f"# taxisim validation report ({plan_name})", "",
             (f"Run time {elapsed:.0f} s. Linear: the linear-mode model vs PEM with the input restricted to the "
             "synthesis band (0.01-10 cycles/m); fraction of Welch bins in 0.2-20 Hz inside their 95 % "
             "chi-square band (PEM smoothed by the window kernel), and the 0.1-30 Hz variance ratio with the "
             "95 % interval of a Gaussian record of the same length. Nonlinear: the nonlinear model vs the "
              "statistically linearised PEM (SPEC section 7)."), "", "## What this validation checks", ""]
    lines += [f"- {s}" for s in scope["checks"]]
    if scope["only_full"]:
        lines += ["", "Only the full validation (`taxisim validate` without `--quick`) checks:", ""]
        lines += [f"- {s}" for s in scope["only_full"]]
    lines += ["", "## Findings", ""]
    lines += [f"- {s}" for s in results["statements"]] or ["- none"]
    lines += ["", "## Linear check", "",
              "| condition | response | in band | variance ratio | interval | inside |",
              "|---|---|---|---|---|---|"]
    for key, res in results["linear"].items():
        for k, r in res["responses"].items():
            lo, hi = r["variance_interval"]
            lines.append(f"| {key} | {k} | {percent_text(r['fraction_in_band'])} | {r['variance_ratio']:.3f} | "
                         f"{lo:.3f}-{hi:.3f} | {'yes' if r['variance_inside'] else 'NO'} |")
    for key, fig in figures.items():
        if key != "ratios":
            lines += ["", f"![{key}]({fig})"]
    lines += ["", "## Nonlinear cross-validation", "", f"![rms ratios]({figures.get('ratios', '')})", "",
              "| scale | km/h | CGA | PSA | NGDLC | MGDLC | mean stroke n pred/sim [mm] | kurtosis PSA | lift-offs |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in results["nonlinear"]:
        ms = r["mean_stroke_m"]
        lines.append(f"| {r['roughness_scale']:g} | {r['speed_kmh']:g} | "
                     + " | ".join(f"{r['rms_ratio'][k]:.3f}" for k in MAIN_RESPONSES)
                     + f" | {1e3 * ms['predicted']['n']:.1f} / {1e3 * ms['simulated']['n']:.1f} | "
                       f"{r['kurtosis_excess']['PSA']:.2f} | {r['liftoff_events']} |")
    lines += _mean_stroke_table(results["nonlinear"])
    lines += _agreement_table(results.get("agreement", {}))
    return "\n".join(lines) + "\n"


def _agreement_table(agreement: dict) -> list:
    """Report lines: the engine agreement runs, one row per condition."""
    if not agreement:
        return []
    r0 = next(iter(agreement.values()))
    lines = ["", "## Engine agreement: Exudyn against the fast engine on the same input", "",
             (f"SPEC section 12: every output series of the run (lead-in included) within {100 * r0['tolerance']:g} % "
              f"relative rms (rms of the difference over the Exudyn series' rms), lift-off and zero-force counts "
              f"identical, and the fast engine's run the start of the statistical record bit for bit. Seed "
              f"{r0['seed']}: the first seconds of each condition's first record."), "",
             ("| condition | compared [s] | CGA | PSA | NGDLC | MGDLC_R | worst series | lift-offs ex/fast | "
              "zero-force ex/fast | record's start | passed |"), "|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, r in agreement.items():
        rel = r["rel_rms"]
        lines.append(f"| {r['mode']} {key} | {r['record_s']:.0f} | "
                     + " | ".join(f"{rel[k]:.1e}" for k in ("CGA", "PSA", "NGDLC", "MGDLC_R"))
                     + f" | {r['worst_series']} {r['worst_rel_rms']:.1e} | {r['liftoff_events']['exudyn']}/"
                       f"{r['liftoff_events']['fast']} | {r['zero_force_events']['exudyn']}/"
                       f"{r['zero_force_events']['fast']} | {'yes' if r['record_prefix_identical'] else 'NO'} | "
                       f"{'yes' if r['passed'] else 'NO'} |")
    return lines


def _mean_stroke_table(nonlinear: list) -> list:
    """Report lines: the mean strut stroke predicted with the strut statistics over each band, against the
    simulated one (``mean_stroke_check`` of every nonlinear result)."""
    rows = [r for r in nonlinear if r.get("mean_stroke_check")]
    if not rows:
        return []
    bands = rows[0]["mean_stroke_check"]["bands_hz"]
    (plo, phi), (wlo, whi) = bands["pem"], bands["wide"]
    lines = ["", "### Mean strut stroke", "",
             (f"Predicted by the mean-stroke equation of SPEC section 7 with the strut statistics (sx, su) over the "
             f"PEM band {plo:g}-{phi:g} Hz (the linearisation's), over {wlo:g}-{whi:g} Hz, and over the whole band "
             f"the profile drives (speed x synthesis band), all at the converged equivalent values; error = "
              f"predicted / simulated - 1. su: rms stroke rate over the PEM band / over {wlo:g}-{whi:g} Hz."), "",
             (f"| scale | km/h | strut | simulated [mm] | predicted, {plo:g}-{phi:g} Hz [mm] | {wlo:g}-{whi:g} Hz [mm] "
              f"| profile band [mm] | su [mm/s] |"), "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        chk = r["mean_stroke_check"]
        for g, label in (("n", "nose"), ("r", "right main")):
            c = chk["gears"][g]
            pred, err = c["predicted_m"], c["error"]
            lines.append(f"| {r['roughness_scale']:g} | {r['speed_kmh']:g} | {label} | {1e3 * c['simulated_m']:.2f} | "
                         + " | ".join(f"{1e3 * pred[b]:.2f} ({100 * err[b]:+.0f} %)" for b in ("pem", "wide", "profile"))
                         + f" | {1e3 * c['su_mps']['pem']:.1f} / {1e3 * c['su_mps']['wide']:.1f} |")
    return lines


def run_validate(args) -> int:
    from tqdm import tqdm

    from ..plots.validation import plot_linear_check, plot_rms_ratios
    from ..studies.validation import (
        FULL_PLAN,
        QUICK_PLAN,
        mean_stroke_check,
        percent_text,
        plan_jobs,
        run_plan,
        scope,
        statements,
    )

    plan = dataclasses.replace(QUICK_PLAN if args.quick else FULL_PLAN, engine=args.engine)
    name = "quick" if args.quick else "full"
    t0 = time.perf_counter()
    with tqdm(total=len(plan_jobs(plan)), desc=f"validate ({name}, {plan.engine})", unit="run") as bar:
        results = run_plan(plan, workers=args.workers, progress=bar.update)
    # the mean-stroke check (the workers make it; a result without one gets it here) and the statements
    for res in results["nonlinear"]:
        if "mean_stroke_check" not in res:
            res["mean_stroke_check"] = mean_stroke_check(res)
    agreement = results.get("agreement", {})
    results["statements"] = statements(results["linear"], results["nonlinear"], agreement=agreement)
    covered = scope(plan, results)
    elapsed = time.perf_counter() - t0
    with safe_output(args.out, "validate", args.force) as tmp:
        figures = {}
        for i, (key, res) in enumerate(results["linear"].items()):
            fname = f"linear_{i:02d}_{key.replace('/', '_')}.png"
            plot_linear_check(res).savefig(tmp / fname, dpi=100)
            figures[key] = fname
            sp = res.pop("_spectra")
            cols = {"freq_hz": sp["freq"]}
            for k in MAIN_RESPONSES:
                cols.update({f"{k}_welch": sp[k]["psd"], f"{k}_lower": sp[k]["lower"],
                             f"{k}_upper": sp[k]["upper"], f"{k}_pem_smoothed": sp[k]["pem"]})
            write_csv(tmp / fname.replace(".png", ".csv"), cols)
        if results["nonlinear"]:
            plot_rms_ratios(results["nonlinear"]).savefig(tmp / "rms_ratio.png", dpi=100)
            figures["ratios"] = "rms_ratio.png"
        summary = {"plan": name, "engine": plan.engine, "elapsed_s": elapsed,
                   "linear": {key: {**{k: {kk: vv for kk, vv in r.items()} for k, r in res["responses"].items()},
                                    **{f: res[f] for f in ("record_s", "seeds", "engine", "confidence", "welch_dof",
                                                           "welch_segments") if f in res}}
                              for key, res in results["linear"].items()},
                   "nonlinear": results["nonlinear"], "agreement": agreement, "scope": covered,
                   "statements": results["statements"]}
        write_json(tmp / "summary.json", summary)
        (tmp / "report.md").write_text(_report(results, name, elapsed, figures, covered))
    print(f"checked ({name}, engine {plan.engine}):")
    for s in covered["checks"]:
        print(f"  - {s}")
    if covered["only_full"]:
        print("only the full validation (without --quick) checks:")
        for s in covered["only_full"]:
            print(f"  - {s}")
    for s in results["statements"]:
        print(s)
    worst = min((r["fraction_in_band"] for res in summary["linear"].values()
                 for k, r in res.items() if isinstance(r, dict)), default=float("nan"))
    failed = sum(not r["passed"] for r in agreement.values())
    agree = (f"engine agreement runs: {len(agreement)}, {failed} failed; " if agreement else "")
    print(f"linear conditions: {len(summary['linear'])}, lowest fraction in band {percent_text(worst)}; "
          f"nonlinear conditions: {len(summary['nonlinear'])}; {agree}{elapsed:.0f} s")
    print(f"wrote {args.out}/report.md, summary.json and plots")
    return 0
