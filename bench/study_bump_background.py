"""Issue 20 part 3, the engineer's question: at what background roughness does a 4 cm x 10 m bump govern?

A 4 cm x 10 m 1-cosine bump (SPEC section 18's formula, 620-630 m) is added to a base profile on the shipped
measured profile's stations (478-1022 m every 0.25 m; the bump's section is 578-678 m), and the whole
``taxisim assess`` in-service assessment (``mbs.studies.assess.assess``: BBI <= 1 against the shipped
Boeing curve, band-limited PSA and CGA within 0.4 g) ranks the sections, at the default speeds (40, 80,
120 km/h) and with ``--takeoff --landing`` added. Two families of base, each scaled by a factor s:

- **road**: the shipped road profile (tests/data, a road, not a runway) split into its least-squares
  line, its long-wave vertical alignment (the wavelengths the replay's 100 m high-pass removes: the
  detrended profile minus its 100 m zero-phase Butterworth high-pass, ``profiles.preprocess.highpass``)
  and its roughness (that high-pass); the base is line + alignment + s x roughness, so s = 1 is the
  shipped profile itself (the issue's literal case) and s = 0 its alignment alone;
- **synthesised runway**: ``profiles.synthesis.synthesize`` of each SPEC section 6 pavement model
  (typical parameters; band 0.01-2 cycles/m, the Nyquist limit at 0.25 m; no taper; seeds 1, 2, 3) times s
  (s = 1: the model as fitted; it has no alignment: wavelengths up to 100 m only).

For each base the rank of the bump's section is found on a grid of s, then the largest s at which it is
first by bisection (to ``--tol``) between the last grid s where it is first and the next. The base's IRI
(ASTM E1926, overall, without the bump) is given at each s. Every number is deterministic (fixed seeds).
docs/INDICES.md section 6 and the README (``taxisim assess``) carry the tables this prints.

Run: ``python bench/study_bump_background.py [--workers 2] [--tol 0.01] [--json FILE]``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from mbs.studies import assess as A
from mbs.studies.runner import run_tasks
from profiles import indices
from profiles.preprocess import detrend, highpass
from profiles.profile_io import MEASURED_PROFILE, read_profile
from profiles.psd_models import get_preset
from profiles.synthesis import synthesize

BUMP_START_M, BUMP_LENGTH_M, BUMP_HEIGHT_M = 620.0, 10.0, 0.04
ALIGNMENT_WAVELENGTH_M = A.DEFAULT_HIGHPASS_M  # 100 m, the replay's own high-pass
PAVEMENTS = ("asphalt-china", "asphalt-abroad", "cement-china", "cement-abroad")
SEEDS = (1, 2, 3)
ROAD_GRID = tuple(round(0.1 * k, 1) for k in range(11))
SYNTH_GRID = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)
RUN_SETS = {"default speeds": {}, "--takeoff --landing": {"takeoff": True, "landing": True}}


def one_cosine(x, start_m=BUMP_START_M, length_m=BUMP_LENGTH_M, height_m=BUMP_HEIGHT_M):
    """SPEC section 18's 1-cosine bump z = (H/2)(1 - cos(2 pi (x - x0)/L)) on x0 <= x <= x0 + L [m]."""
    u = (np.asarray(x, dtype=float) - start_m) / length_m
    return np.where((u >= 0) & (u <= 1), 0.5 * height_m * (1 - np.cos(2 * np.pi * u)), 0.0)


def road_parts():
    """The shipped measured profile as (profile, line + alignment, roughness) [m]: z = (line + alignment) +
    roughness to rounding, the roughness being the 100 m high-pass of the detrended profile."""
    prof = read_profile(MEASURED_PROFILE, distance_unit="m", elevation_unit="m")
    z = np.asarray(prof.tracks[0], dtype=float)
    rough = np.asarray(highpass(detrend(prof), ALIGNMENT_WAVELENGTH_M).tracks[0])
    return prof, z - rough, rough


def synth_roughness(pavement: str, seed: int, x) -> np.ndarray:
    """One synthesised line of a pavement model on the stations x (uniform), zero at no particular station."""
    x = np.asarray(x, dtype=float)
    dx = float(x[1] - x[0])
    p = synthesize(get_preset(pavement), [0.0], length=float(x[-1] - x[0]), dx=dx, band=(0.01, 0.5 / dx),
                   seed=seed, taper_length=0.0)
    return np.asarray(p.tracks[0], dtype=float)[: x.size]


def base_profile(template, fixed, rough, s: float, bump: bool = True):
    """template's stations with elevation fixed + s * rough (+ the bump)."""
    z = fixed + s * rough + (one_cosine(template.x) if bump else 0.0)
    return template.replace(tracks=np.asarray(z)[None, :])


def bump_section(res) -> int:
    """Index of the section holding the bump's centre."""
    c = BUMP_START_M + BUMP_LENGTH_M / 2
    st, en = np.asarray(res.sections["start_m"]), np.asarray(res.sections["end_m"])
    return int(np.flatnonzero((st <= c) & (c < en))[0])


def rank_case(prof, run_kw: dict) -> dict:
    """The in-service assessment of prof: the bump's section's rank, its governing criterion, and the section
    ranked first (or second, when the bump's is first)."""
    res = A.assess(prof, **run_kw)
    k = bump_section(res)
    row = next(r for r in res.ranking if r["section"] == k)
    other = next(r for r in res.ranking if r["section"] != k)
    g, go = row["governing"], other["governing"]
    return {"rank": row["rank"], "n": len(res.ranking),
            "bump": {"ratio": row["governing_ratio"], "criterion": g["criterion"], "value": g["value"],
                     "run": g["run"]},
            "other": {"section": res.section_label(other["section"]), "ratio": other["governing_ratio"],
                      "criterion": go["criterion"], "value": go["value"], "run": go["run"]},
            "psa_g": float(res.sections["psa_peak_g"][k]), "bbi": float(res.sections["bbi_max"][k])}


def base_iri(x, z) -> float:
    """Overall ASTM IRI of the base [m/km]."""
    return float(indices.iri(x, z).overall_m_per_km)


def study_task(task: dict) -> dict:
    """One base and one run set: the grid, then the bisection of the largest s at which the bump is first."""
    t0 = time.perf_counter()
    prof, _, _ = road_parts()
    if task["base"] == "road":
        _, fixed, rough = road_parts()
    else:
        fixed, rough = np.full(prof.x.size, 583.0), synth_roughness(task["base"], task["seed"], prof.x)
    run_kw = RUN_SETS[task["runs"]]
    grid = []
    for s in task["grid"]:
        r = rank_case(base_profile(prof, fixed, rough, s), run_kw)
        grid.append({"s": s, "iri": base_iri(prof.x, fixed + s * rough), **r})
    first = [g["s"] for g in grid if g["rank"] == 1]
    lo = max(first) if first else None
    above = [g["s"] for g in grid if lo is not None and g["s"] > lo]
    hi = min(above) if above else None
    s_star = lo
    if lo is not None and hi is not None:
        while hi - lo > task["tol"]:
            mid = 0.5 * (lo + hi)
            if rank_case(base_profile(prof, fixed, rough, mid), run_kw)["rank"] == 1:
                lo = mid
            else:
                hi = mid
        s_star = lo
    at = rank_case(base_profile(prof, fixed, rough, s_star), run_kw) if s_star is not None else None
    past = rank_case(base_profile(prof, fixed, rough, hi), run_kw) if hi is not None else None
    return {**{k: task[k] for k in ("base", "seed", "runs")}, "grid": grid, "s_star": s_star, "s_past": hi,
            "iri_star": base_iri(prof.x, fixed + s_star * rough) if s_star is not None else None,
            "iri_past": base_iri(prof.x, fixed + hi * rough) if hi is not None else None,
            "at_star": at, "past": past, "monotone": all(g["rank"] == 1 for g in grid if lo is not None and
                                                          g["s"] <= (s_star or 0)),
            "seconds": time.perf_counter() - t0}


def _crit(c: str) -> str:
    return {"PSA 0.4 g": "PSA", "CGA 0.4 g": "CGA", "Boeing bump (BBI)": "BBI"}.get(c, c)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--tol", type=float, default=0.01, help="bisection tolerance on s (default 0.01)")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS), help="synthesis seeds (default 1 2 3)")
    ap.add_argument("--json", help="write every result to this JSON file")
    args = ap.parse_args(argv)
    tasks = [{"base": "road", "seed": None, "runs": rs, "grid": ROAD_GRID, "tol": args.tol} for rs in RUN_SETS]
    tasks += [{"base": pv, "seed": sd, "runs": rs, "grid": SYNTH_GRID, "tol": args.tol}
              for pv in PAVEMENTS for sd in args.seeds for rs in RUN_SETS]
    t0 = time.perf_counter()
    print(f"{len(tasks)} searches on {args.workers} worker(s); load average {os.getloadavg()[0]:.2f}", flush=True)
    out = run_tasks(study_task, tasks, workers=args.workers,
                    on_result=lambda t, r: print(f"  {t['base']} {t['seed'] or ''} {t['runs']}: s* = {r['s_star']} "
                                                 f"({r['seconds']:.0f} s)", flush=True))
    by = {(r["base"], r["seed"], r["runs"]): r for r in out}

    print("\nroad base (the shipped profile's line + alignment + s x its roughness) + the bump at 620-630 m; "
          "rank of the bump's section 578-678 m of 6")
    print("| s | base IRI [m/km] | rank, default speeds | rank, --takeoff --landing | bump's section (t/l) | "
          "first other section (t/l) |")
    print("|---|---|---|---|---|---|")
    d, t = by[("road", None, "default speeds")], by[("road", None, "--takeoff --landing")]
    for gd, gt in zip(d["grid"], t["grid"]):
        b, o = gt["bump"], gt["other"]
        print(f"| {gd['s']:g} | {gd['iri']:.2f} | {gd['rank']} | {gt['rank']} | {_crit(b['criterion'])} "
              f"{b['ratio']:.2f}x (PSA {gt['psa_g']:.2f} g, BBI {gt['bbi']:.2f}) | {o['section']}: "
              f"{_crit(o['criterion'])} {o['ratio']:.2f}x |")
    for r in (d, t):
        print(f"largest s with the bump first ({r['runs']}): {r['s_star']:.3f} (base IRI {r['iri_star']:.2f} m/km); "
              f"at s = {r['s_past']:.3f} ({r['iri_past']:.2f} m/km) {r['past']['other']['section']} "
              f"({_crit(r['past']['other']['criterion'])} {r['past']['other']['ratio']:.3f}x) passes the bump's "
              f"{r['past']['bump']['ratio']:.3f}x; grid ranks first at every s up to it: {r['monotone']}")

    print("\nsynthesised runway bases (SPEC section 6 typical models, 0.01-2 cycles/m) x s + the bump")
    print("| pavement | seed | IRI at s = 1 [m/km] | rank at s = 1, default / t+l | bump's section at s = 1 (t/l) | "
          "first other at s = 1 (t/l) | largest s first, default (IRI) | largest s first, t+l (IRI) |")
    print("|---|---|---|---|---|---|---|---|")
    for pv in PAVEMENTS:
        for sd in args.seeds:
            d, t = by[(pv, sd, "default speeds")], by[(pv, sd, "--takeoff --landing")]
            gd = next(g for g in d["grid"] if g["s"] == 1.0)
            gt = next(g for g in t["grid"] if g["s"] == 1.0)

            def star(r):
                if r["s_star"] is None:
                    return f"< {min(SYNTH_GRID):g}"
                if r["s_past"] is None:
                    return f">= {r['s_star']:g} ({r['iri_star']:.2f})"
                return f"{r['s_star']:.2f} ({r['iri_star']:.2f})"
            print(f"| {pv} | {sd} | {gd['iri']:.2f} | {gd['rank']} / {gt['rank']} | {_crit(gt['bump']['criterion'])} "
                  f"{gt['bump']['ratio']:.2f}x (PSA {gt['psa_g']:.2f} g, BBI {gt['bbi']:.2f}) | "
                  f"{gt['other']['section']}: {_crit(gt['other']['criterion'])} {gt['other']['ratio']:.2f}x | "
                  f"{star(d)} | {star(t)} |")
    print(f"\n{time.perf_counter() - t0:.0f} s wall")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
