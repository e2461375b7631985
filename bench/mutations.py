"""Mutation check (issue 16): does the test suite catch small wrong changes of user-facing definitions?

Each mutation is one textual change of one source file (its pattern must occur exactly once: the script
stops before running anything otherwise, so a stale pattern is never reported as "caught"). The whole
repository is copied to a temporary folder; there every mutation is applied alone, the relevant test
files run with

    python -m pytest -x -q -p no:cacheprovider -rf FILES

(``PYTHONPATH`` and the working directory point at the copy, so the copy is what is imported: checked
before the first run), and the original text restored. A mutation is *caught* when pytest exits 1 (a
test failed) or 2-4 (collection/usage error: the change broke an import). Before the mutations the union
of all test files runs once unmutated (the baseline): a test failing there is reported and deselected from
every mutant run, so only a test that passes unmutated can catch a mutation. A mutation may name the test
written to catch it (``catcher``, issue 26): the verdict then says whether that test is the one that failed.

Not part of the default test run (bench/ is not collected). Takes about ten minutes on 2 cores.

Run: python bench/mutations.py                     (all mutations, then the table)
     python bench/mutations.py --list              (names and files only)
     python bench/mutations.py --only NAME [NAME]  (a subset; NAME as in --list)
Exit status: 0 when every mutation run was caught, 1 otherwise.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RUN_STATS = ("tests/test_statistics.py", "tests/test_simulate.py", "tests/test_cli_run.py", "tests/test_definitions.py")
PINNED = ("tests/test_definitions_pinned.py",)
LOADSPECTRA = ("tests/test_loadspectra.py",)
OLEO = ("tests/test_laws_oleo.py",)
DROP = ("tests/test_drop.py",)


@dataclass(frozen=True)
class Mutation:
    name: str
    path: str  # source file, relative to the repository root
    old: str  # text replaced; must occur exactly once in the file
    new: str
    tests: tuple  # test files run against the mutant
    what: str  # the wrong change in words
    catcher: str = ""  # the test written to catch it (issue 26): reported whether it is the one that fails


MUTATIONS = (
    # --- the five of issue 16 ------------------------------------------------------------------------------
    Mutation("rms-band-pem-default", "psd_reference/pem.py", "DEFAULT_BAND_HZ = (0.1, 30.0)",
             "DEFAULT_BAND_HZ = (0.2, 25.0)", RUN_STATS,
             "time-domain rms band 0.1-30 -> 0.2-25 Hz (DEFAULT_BAND_HZ, used by mbs.statistics), run tests"),
    Mutation("rms-band-statistics", "mbs/statistics.py", "def response_statistics(result, band=DEFAULT_BAND_HZ,",
             "def response_statistics(result, band=(0.2, 25.0),", RUN_STATS,
             "response_statistics' default band 0.1-30 -> 0.2-25 Hz"),
    Mutation("welch-band-lower-edge", "mbs/spectra.py",
             "sel = (welch.freq >= band[0] - 1e-12) & (welch.freq <= band[1] + 1e-12)",
             "sel = (welch.freq <= band[1] + 1e-12)", ("tests/test_spectra.py", "tests/test_statistics.py"),
             "welch_band_variance ignores the band's lower edge"),
    Mutation("lead-in-50m-dropped", "mbs/simulate.py", "return float(min(max(LEAD_IN_S, t50), scenario.duration))",
             "return float(min(LEAD_IN_S, scenario.duration))", RUN_STATS,
             "lead_in_time: the 50 m part of max(10 s, time at 50 m) dropped"),
    Mutation("lead-in-max-to-min", "mbs/simulate.py", "return float(min(max(LEAD_IN_S, t50), scenario.duration))",
             "return float(min(min(LEAD_IN_S, t50), scenario.duration))", RUN_STATS,
             "lead_in_time: max(10 s, time at 50 m) -> min"),
    Mutation("settling-lead-in-50m-dropped", "mbs/scenarios.py", "    return max(LEAD_IN_S, LEAD_IN_M / v0)",
             "    return LEAD_IN_S", RUN_STATS,
             "taxisim run's lead-in before the scenario: the 50 m part of max(10 s, 50 m / v0) dropped"),
    Mutation("nyquist-dof-halving", "profiles/estimation.py", "        dof[-1] *= 0.5  # so is the Nyquist bin",
             "        pass  # mutation: the Nyquist bin keeps the full dof",
             ("tests/test_estimation.py", "tests/test_spectra.py"), "Welch: Nyquist-bin dof not halved"),
    Mutation("coherence-pi-n-B", "profiles/coherence.py", "    x = 2.0 * np.pi * n * separation",
             "    x = np.pi * n * separation",
             ("tests/test_coherence.py", "tests/test_synthesis.py", "tests/test_pem.py"),
             "isotropic coherence argument 2 pi n B -> pi n B"),
    Mutation("coherence-pi-n-B/synthesis-only", "profiles/coherence.py", "    x = 2.0 * np.pi * n * separation",
             "    x = np.pi * n * separation", ("tests/test_synthesis.py",),
             "the same, synthesis tests alone"),
    Mutation("coherence-pi-n-B/pem-only", "profiles/coherence.py", "    x = 2.0 * np.pi * n * separation",
             "    x = np.pi * n * separation", ("tests/test_pem.py",), "the same, PEM tests alone"),
    # --- more, across the layers ---------------------------------------------------------------------------
    Mutation("tyre-damping-sign", "psd_reference/laws/point.py", "    f = k * deflection + c * rate",
             "    f = k * deflection - c * rate",
             ("tests/test_definitions.py", "tests/test_model.py", "tests/test_fast_engine.py"),
             "tyre law: sign of the damping term"),
    Mutation("welch-density-x2", "profiles/estimation.py",
             "    nseg = (x.shape[-1] - noverlap) // (nperseg - noverlap)",
             "    psd = 2.0 * psd  # mutation\n    nseg = (x.shape[-1] - noverlap) // (nperseg - noverlap)",
             ("tests/test_estimation.py", "tests/test_spectra.py"), "Welch density doubled"),
    Mutation("welch-overlap-25", "profiles/estimation.py", "    noverlap = nperseg // 2",
             "    noverlap = nperseg // 4", ("tests/test_estimation.py", "tests/test_spectra.py"),
             "Welch overlap 50 % -> 25 %"),
    Mutation("welch-dof-overlap-term", "profiles/estimation.py", "    return 2.0 * nseg / (1.0 + 2.0 * acc)",
             "    return 2.0 * nseg / (1.0 + acc)", ("tests/test_estimation.py", "tests/test_spectra.py"),
             "Welch dof: overlap correlation counted once"),
    Mutation("chi2-band-quantile", "profiles/estimation.py", "    hi_q = scipy.stats.chi2.ppf(1 - a / 2, values)",
             "    hi_q = scipy.stats.chi2.ppf(1 - a, values)", ("tests/test_estimation.py", "tests/test_spectra.py"),
             "chi-square band: one-sided quantile for the upper limit"),
    Mutation("band-average-dof-correlation", "profiles/estimation.py", "    infl = 1.0 + 2.0 * sum(",
             "    infl = 1.0 + 0.0 * sum(", ("tests/test_estimation.py", "tests/test_synthesis.py"),
             "band-average dof ignores the correlation of adjacent Hann bins"),
    Mutation("variance-check-dof", "mbs/spectra.py",
             "    dof = 2.0 * record_s * pem_var**2 / np.trapezoid(g * g, f)",
             "    dof = 4.0 * record_s * pem_var**2 / np.trapezoid(g * g, f)", ("tests/test_spectra.py",),
             "variance check: mean-square dof doubled"),
    Mutation("coherence-nu", "profiles/coherence.py",
             "    nu = np.asarray(model.local_slope(n), dtype=float) / 2.0",
             "    nu = np.asarray(model.local_slope(n), dtype=float) / 2.5",
             ("tests/test_coherence.py", "tests/test_synthesis.py", "tests/test_pem.py"),
             "isotropic coherence order nu = w_loc/2 -> w_loc/2.5"),
    Mutation("wheelbase-lag-sign", "profiles/coherence.py",
             "    phase = np.exp(2j * np.pi * n[:, None] * lags[None, :])",
             "    phase = np.exp(-2j * np.pi * n[:, None] * lags[None, :])",
             ("tests/test_coherence.py", "tests/test_pem.py"), "wheel-input matrix: sign of the wheelbase lag"),
    Mutation("synthesis-amplitude", "profiles/synthesis.py", "    scale = np.sqrt(2.0 * w * ntr * dn)",
             "    scale = np.sqrt(w * ntr * dn)", ("tests/test_synthesis.py",),
             "synthesis: harmonic amplitude sqrt(G dn) instead of sqrt(2 G dn)"),
    Mutation("kmh-conversion", "psd_reference/aircraft.py", "KMH = 1.0 / 3.6", "KMH = 1.0 / 3.5",
             ("tests/test_definitions.py", "tests/test_nonstationary.py"), "km/h -> m/s conversion"),
    Mutation("wk-high-pass-corner", "psd_reference/comfort.py", 'WK_PARAMS = {"f1": 0.4,',
             'WK_PARAMS = {"f1": 0.5,', ("tests/test_comfort.py",), "ISO 2631 Wk band limit f1 0.4 -> 0.5 Hz"),
    Mutation("iri-k1", "profiles/indices.py", 'GOLDEN_CAR = {"k1": 653.0,', 'GOLDEN_CAR = {"k1": 643.0,',
             ("tests/test_indices.py",), "IRI golden car k1 653 -> 643 s^-2"),
    Mutation("output-foreign-file-check", "mbs/cli/output.py", "    if foreign and not force:",
             "    if foreign and not force and False:", ("tests/test_cli_safety.py",),
             "output folder: a folder holding a user's files is no longer refused"),
    Mutation("static-load-nose-lever", "psd_reference/aircraft.py", "    return (w_s * e / total + mn * G,",
             "    return (w_s * d / total + mn * G,", ("tests/test_aircraft.py", "tests/test_definitions.py"),
             "static loads: nose share uses d instead of e"),
    Mutation("static-load-lateral-levers", "psd_reference/aircraft.py",
             "            w_s * d / total * a / (a + b) + mr * G,",
             "            w_s * d / total * b / (a + b) + mr * G,",
             ("tests/test_aircraft.py", "tests/test_definitions.py"),
             "static loads: right main share uses b instead of a (invisible when a = b)"),
    Mutation("hermite-c3", "mbs/simulate.py", "    out[:, 4::4] = (2.0 * (q0 - q1) + (d0 + d1) * h) / h**3",
             "    out[:, 4::4] = (3.0 * (q0 - q1) + (d0 + d1) * h) / h**3", ("tests/test_excitation.py",),
             "Hermite piece c3 coefficient"),
    Mutation("statlin-damper-gain", "psd_reference/statlin.py", "SQRT_2_OVER_PI = math.sqrt(2.0 / math.pi)",
             "SQRT_2_OVER_PI = math.sqrt(1.0 / math.pi)", ("tests/test_statlin.py",),
             "statistical linearisation: C_eq with sqrt(1/pi)"),
    # --- issue 19, items 4 and 6 ------------------------------------------------------------------------------
    Mutation("gear-law-check-tolerance", "psd_reference/statlin.py", "LAW_CHECK_RTOL = 1e-6", "LAW_CHECK_RTOL = 0.2",
             ("tests/test_gear_provenance.py",), "stale gear laws: a mismatch below 20 % with [strut] passes as current",
             "test_shape_and_mass_edits"),
    Mutation("cov-interval-level", "psd_reference/montecarlo.py",
             "    lo = bound(scipy.stats.chi2.ppf(0.5 + level / 2, nu))", "    lo = bound(scipy.stats.chi2.ppf(level, nu))",
             ("tests/test_montecarlo.py",), "CoV interval: the lower bound of a 90 % interval",
             "test_cov_interval_equals_the_exact_noncentral_t_interval"),
    Mutation("cov-interval-min-n", "psd_reference/montecarlo.py", "MIN_INTERVAL_SAMPLES = 10",
             "MIN_INTERVAL_SAMPLES = 2", ("tests/test_montecarlo.py",), "CoV bars drawn from 2 samples a group",
             "test_interval_edge_cases_and_the_minimum_n"),
    Mutation("lift-half", "psd_reference/aircraft.py", "    return 0.5 * air_density_kgm3 * wing_area_m2 * cl * v * v",
             "    return air_density_kgm3 * wing_area_m2 * cl * v * v", ("tests/test_nonstationary.py",),
             "lift without the 1/2"),
    Mutation("feet-unit", "profiles/profile_io.py", '"ft": 0.3048, "in": 0.0254}', '"ft": 0.3, "in": 0.0254}',
             ("tests/test_profile_io.py",), "profile unit: a foot is 0.3 m"),
    # --- issue 26: definitions pinned in tests/test_definitions_pinned.py, each with the test written for it --
    Mutation("mtvv-window-2s", "psd_reference/comfort.py", "MTVV_TAU_S = 1.0", "MTVV_TAU_S = 2.0", PINNED,
             "ISO 2631 MTVV: running-rms window 1 s -> 2 s", "test_mtvv_running_rms_window_is_one_second"),
    Mutation("running-rms-window-off-by-one", "psd_reference/comfort.py", "    nwin = round(tau * fs)\n",
             "    nwin = round(tau * fs) - 1\n", PINNED, "running rms: window one sample short",
             "test_mtvv_running_rms_window_is_one_second"),
    Mutation("run-ride-mtvv-half-second", "mbs/statistics.py", 'out["mtvv"] = mtvv_of_weighted(aw, fs, MTVV_TAU_S)',
             'out["mtvv"] = mtvv_of_weighted(aw, fs, 0.5 * MTVV_TAU_S)', PINNED,
             "taxisim run's ride indices: MTVV over 0.5 s", "test_run_ride_indices_use_the_one_second_window"),
    Mutation("straightedge-last-placement-dropped", "profiles/indices.py",
             'nwin = int(np.searchsorted(x, x[-1] - Ls + 1e-9 * max(1.0, abs(x[-1])), side="right"))\n'
             "    dev = np.empty(nwin)",
             'nwin = int(np.searchsorted(x, x[-1] - Ls - 1e-9 * max(1.0, abs(x[-1])), side="right"))\n'
             "    dev = np.empty(nwin)", PINNED,
             "straightedge: the placement ending exactly at the profile's end is dropped",
             "test_straightedge_keeps_the_last_placement_and_reports_the_deviations_station"),
    Mutation("exceedance-location-run-start", "profiles/indices.py",
             "location_m=float(loc[i + np.argmax(np.abs(dev[i:j + 1]))])", "location_m=float(x[i])", PINNED,
             "straightedge exceedance located at its run's first placement instead of the deviation",
             "test_straightedge_keeps_the_last_placement_and_reports_the_deviations_station"),
    Mutation("erd-first-station-ignored", "profiles/profile_io.py",
             "x0 = nums[6] if len(nums) > 6 and nums[6] >= 0 else 0.0", "x0 = 0.0", PINNED,
             "ERD: the first station (7th header number) read as 0",
             "test_erd_first_station_increment_and_scale_factor"),
    Mutation("erd-scale-factor-divides", "profiles/profile_io.py",
             "data = data * np.array([float(s) for s in scale[:nchan]])",
             "data = data / np.array([float(s) for s in scale[:nchan]])", PINNED,
             "ERD: SCALFACT divides instead of multiplying", "test_erd_first_station_increment_and_scale_factor"),
    Mutation("output-file-mode-0644", "mbs/cli/output.py", "os.chmod(tmp, 0o666 & ~_umask())",
             "os.chmod(tmp, 0o644)", PINNED, "safe_file: mode 0644 whatever the umask",
             "test_every_writer_follows_the_users_umask"),
    Mutation("output-folder-mode-0755", "mbs/cli/output.py",
             "os.mkdir(parent)  # the user's umask\n                created.append(parent)",
             "os.mkdir(parent, 0o755)\n                created.append(parent)", PINNED,
             "safe_output: new folders mkdir(0755) (= 0777 & ~umask at 022 and 077, 0755 not 0775 at 002)",
             "test_every_writer_follows_the_users_umask"),
    Mutation("output-edit-size-only", "mbs/cli/output.py", "or _sha256(p) != info.get(",
             "or False and _sha256(p) != info.get(", PINNED,
             "output folder: a user's edit recognised by the size alone (SHA-256 ignored)",
             "test_an_edit_in_place_keeping_the_size_is_the_users"),
    Mutation("reproduce-S1-band-height", "mbs/studies/reproduce.py", "PEAK_BAND_REL_HEIGHT = 0.5",
             "PEAK_BAND_REL_HEIGHT = 0.45", PINNED,
             "reproduce S1: 'the same frequency' within the band above 0.45 of the peak instead of half",
             "test_S1_peaks_pair_inside_each_others_half_power_band"),
    Mutation("reproduce-S1-one-band-only", "mbs/studies/reproduce.py",
             "if not (alo - 1e-9 <= fc[j] <= ahi + 1e-9 and clo - 1e-9 <= fa[i] <= chi + 1e-9):",
             "if not (alo - 1e-9 <= fc[j] <= ahi + 1e-9):", ("tests/test_reproduce.py",),
             "reproduce S1: the cement peak inside the asphalt band is enough (not both ways)",
             "test_peaks_same_needs_one_to_one_pairs_inside_each_others_band"),
    Mutation("reproduce-S2-near", "mbs/studies/reproduce.py", "STEP_REL_TOL = 0.10", "STEP_REL_TOL = 0.11", PINNED,
             "reproduce S2: 'near 2.6 Hz' = within 11 % instead of 10 %",
             "test_S2_a_x2_drop_within_10_percent_of_2_6_hz"),
    Mutation("reproduce-S2-smooth", "mbs/studies/reproduce.py", "SMOOTH_MAX_FACTOR = 1.10", "SMOOTH_MAX_FACTOR = 1.15",
             PINNED, "reproduce S2: asphalt 'smooth' up to 15 % per step instead of 10 %",
             "test_S2_a_x2_drop_within_10_percent_of_2_6_hz"),
    Mutation("reproduce-S2-either-direction", "mbs/studies/reproduce.py",
             "    return factor <= 1.0 / STEP_MIN_FACTOR", "    return _sharp(factor, STEP_MIN_FACTOR)", PINNED,
             "reproduce S2: a rise counts as 'drops' (the criterion before issue 25)",
             "test_S2_a_x2_drop_within_10_percent_of_2_6_hz"),
    Mutation("reproduce-S3-depth", "mbs/studies/reproduce.py", "DIP_MIN_FACTOR = 2.0", "DIP_MIN_FACTOR = 1.9",
             PINNED, "reproduce S3: a dip x1.9 deep is enough", "test_S3_a_dip_at_least_x2_deep_between_1000_and_1500_m"),
    Mutation("reproduce-S3-before-only", "mbs/studies/reproduce.py",
             'window[1] and min(d["depth_before"], d["depth_after"]) >= factor]',
             'window[1] and d["depth_before"] >= factor]', PINNED,
             "reproduce S3: the dip's depth after it ignored", "test_S3_a_dip_at_least_x2_deep_between_1000_and_1500_m"),
    Mutation("reproduce-S4-equal-enough", "mbs/studies/reproduce.py",
             "parts = {k: r > 1.0 for k, r in ratio.items()}", "parts = {k: r >= 1.0 for k, r in ratio.items()}",
             PINNED, "reproduce S4: equal counts as exceeding",
             "test_S4_every_response_of_the_landing_exceeds_the_takeoff"),
    Mutation("reproduce-verdict-any-part", "mbs/studies/reproduce.py",
             "return REPRODUCED if all(ok) else PARTLY if any(ok) else NOT_REPRODUCED",
             "return REPRODUCED if any(ok) else NOT_REPRODUCED", ("tests/test_reproduce.py",),
             "reproduce: one part holding makes a statement reproduced (no 'partly')",
             "test_verdict_of_parts_is_three_valued"),
    Mutation("reproduce-S4-nonlinear-any", "mbs/studies/reproduce.py",
             "nl_parts = {k: nl_r > 1.0 for k, (nl_r, _) in pairs.items()}",
             "nl_parts = {k: True for k, (nl_r, _) in pairs.items()}", PINNED,
             "reproduce S4, nonlinear windows: no response judged",
             "test_S4_every_response_of_the_landing_exceeds_the_takeoff"),
    Mutation("reproduce-S5a-ms-or-second", "mbs/studies/reproduce.py",
             'return {r: g == "Ms" for r, g in ms_largest(table).items()}',
             'return {r: True for r, g in ms_largest(table).items()}', PINNED,
             "reproduce S5a: every response passes whatever group is the largest",
             "test_S5a_ms_has_the_largest_cov_per_response"),
    Mutation("reproduce-S5b-tolerance-no-sqrt2", "mbs/studies/reproduce.py",
             "return cov, COV_TOL_SIGMAS * math.sqrt(2.0) * se", "return cov, COV_TOL_SIGMAS * se", PINNED,
             "reproduce S5b: tolerance 3 stderr instead of 3 sqrt(2) stderr",
             "test_S5b_tolerance_is_three_sqrt2_standard_errors"),
    Mutation("reproduce-S6-threshold", "mbs/studies/reproduce.py",
             'return top == "PSA" and psa > PAPER_IP_PSA_COV', 'return top == "PSA" and psa > 0.9 * PAPER_IP_PSA_COV',
             PINNED, "reproduce S6: PSA CoV above 0.045 instead of 0.05",
             "test_a_monte_carlo_criterion_by_a_small_margin"),
    Mutation("reproduce-S7-threshold", "mbs/studies/reproduce.py",
             'return {r: x > 1.0 for r, x in ratio.items()}, "max(Cn, Cmain)',
             'return {r: x > 0.9 for r, x in ratio.items()}, "max(Cn, Cmain)', PINNED,
             "reproduce S7: damping 0.9 of stiffness is enough", "test_a_monte_carlo_criterion_by_a_small_margin"),
    Mutation("reproduce-S8-one-of-two", "mbs/studies/reproduce.py",
             "return {g: set(top[g]) == want[g] for g in want}", "return {g: bool(set(top[g]) & want[g]) for g in want}",
             PINNED, "reproduce S8: one of the two largest CoVs is enough",
             "test_a_monte_carlo_criterion_by_a_small_margin"),
    Mutation("reproduce-S9-much-smaller", "mbs/studies/reproduce.py", "MUCH_SMALLER = 0.5", "MUCH_SMALLER = 0.55",
             PINNED, "reproduce S9: 'much smaller' = 0.55 instead of 0.5",
             "test_a_monte_carlo_criterion_by_a_small_margin"),
    Mutation("reproduce-S10-psa-judged", "mbs/studies/reproduce.py",
             'FUSELAGE_RESPONSES = ("CGA",)', 'FUSELAGE_RESPONSES = ("CGA", "PSA")', PINNED,
             "reproduce S10: PSA (an assumed point) judged as a fuselage response (the criterion before issue 25)",
             "test_S10_main_tyre_over_nose_tyre_for_the_fuselage_cga"),
    Mutation("assess-straightedge-section-by-start", "mbs/studies/assess.py",
             "_group_argmax(section_index(res.location_m, edges_m), dev_mm, nsec)",
             "_group_argmax(section_index(res.start_m, edges_m), dev_mm, nsec)", PINNED,
             "assess: a straightedge deviation counted in the section of its placement's start",
             "test_assess_straightedge_deviation_belongs_to_the_section_where_it_is"),
    Mutation("assess-station-straightedge-by-start", "mbs/studies/assess.py",
             "_group_argmax(station_index(res.location_m, x0, dx, nst), dev_mm, nst)",
             "_group_argmax(station_index(res.start_m, x0, dx, nst), dev_mm, nst)", PINNED,
             "assess stations.csv: a straightedge deviation placed at its placement's start",
             "test_assess_straightedge_deviation_belongs_to_the_section_where_it_is"),
    Mutation("assess-governing-smallest-ratio", "mbs/studies/assess.py", 'ratios.sort(key=lambda r: -r["ratio"])',
             'ratios.sort(key=lambda r: r["ratio"])', PINNED, "assess: the smallest ratio governs a section",
             "test_assess_governing_criterion_is_the_largest_value_over_limit"),
    Mutation("assess-governing-by-value", "mbs/studies/assess.py", 'ratios.sort(key=lambda r: -r["ratio"])',
             'ratios.sort(key=lambda r: -r["value"])', PINNED,
             "assess: the largest value (not value / limit) governs a section",
             "test_assess_governing_criterion_is_the_largest_value_over_limit"),
    Mutation("assess-ranking-best-first", "mbs/studies/assess.py", 'rows.sort(key=lambda r: -(r["governing_ratio"]',
             'rows.sort(key=lambda r: (r["governing_ratio"]', PINNED,
             "assess: sections ranked best first", "test_assess_ranking_is_worst_first"),
    # --- issue 20 parts 1-2: the ASTM IRI, unit and spacing invariance, the shipped Boeing curve ------------
    Mutation("iri-astm-sample-sign", "profiles/indices.py", "np.abs(W_end[:, 0] - W_end[:, 2]) * T",
             "np.abs(W_end[:, 0] + W_end[:, 2]) * T", ("tests/test_iri_astm.py",),
             "ASTM IRI: |zs' + zu'| sampled instead of |zs' - zu'|",
             "test_astm_iri_of_a_sampled_sinusoid_is_the_closed_form"),
    Mutation("iri-astm-sample-at-interval-start", "profiles/indices.py", "np.abs(W_end[:, 0] - W_end[:, 2]) * T",
             "np.abs(D[:, 0] - D[:, 2]) * T", ("tests/test_iri_astm.py",),
             "ASTM IRI: the rectified slope sampled at the start of each interval (the previous station)",
             "test_astm_iri_matches_an_independent_loop_of_the_reference_program"),
    Mutation("iri-astm-moving-average-dropped", "profiles/indices.py",
             "k_ma = 1 if moving_average is False else astm_moving_average_samples(dx, base_m)", "k_ma = 1",
             ("tests/test_iri_astm.py",), "ASTM IRI: no moving average at any spacing",
             "test_astm_iri_of_a_sampled_sinusoid_is_the_closed_form"),
    Mutation("iri-spacing-without-tolerance", "profiles/indices.py", "SPACING_RTOL = 1e-3", "SPACING_RTOL = 0.0",
             ("tests/test_iri_astm.py",), "IRI: spacing compared without tolerance (0.24999 m switches the "
             "exact method's moving average on)", "test_iri_does_not_depend_on_the_unit_of_the_file"),
    Mutation("iri-segment-count-without-tolerance", "profiles/indices.py",
             "    n = math.floor((x1 - x0 + tol) / seg)", "    n = math.floor((x1 - x0) / seg)",
             ("tests/test_iri_astm.py",), "IRI: a 540 m profile read from feet (539.99999 m) loses its last segment",
             "test_iri_does_not_depend_on_the_unit_of_the_file"),
    Mutation("boeing-curve-loglog", "profiles/indices.py",
             'return BumpCriteria(c.length_m, c.height_m, interpolation="linear", source=BOEING_CURVE_SOURCE)',
             'return BumpCriteria(c.length_m, c.height_m, interpolation="loglog", source=BOEING_CURVE_SOURCE)',
             ("tests/test_iri_astm.py",), "shipped Boeing curve interpolated log-log instead of linearly in L",
             "test_bbi_of_a_one_minus_cosine_bump_against_the_curve"),
    Mutation("assess-governing-bump-by-h-over-l", "mbs/studies/assess.py", "        i_gov = _group_argmax(ks, bbi, nsec)",
             "        i_gov = i_hl", ("tests/test_assess.py",),
             "assess: a section's governing bump by H/L (a short spike) instead of BBI",
             "test_the_governing_bump_is_the_one_with_the_largest_bbi_not_h_over_l"),
    # --- load spectra (issue 23) ---------------------------------------------------------------------------
    Mutation("upcrossing-definition", "mbs/loadspectra.py",
             '    return (np.searchsorted(lo, levels, side="left") - np.searchsorted(hi, levels, side="left"))',
             '    return (np.searchsorted(lo, levels, side="right") - np.searchsorted(hi, levels, side="right"))',
             LOADSPECTRA, "up-crossing x[i] < a <= x[i+1] -> x[i] <= a < x[i+1]",
             "test_up_crossings_of_a_sine_and_a_ramp"),
    Mutation("upcrossing-both-ways", "mbs/loadspectra.py", "    up = x[1:] > x[:-1]", "    up = x[1:] != x[:-1]",
             LOADSPECTRA, "level crossings counted both ways (up and down)", "test_up_crossings_of_a_sine_and_a_ramp"),
    Mutation("rice-nu0-factor-2", "mbs/loadspectra.py",
             "        return self.sigma_dot / (2.0 * math.pi * self.sigma) if self.sigma > 0 else 0.0",
             "        return self.sigma_dot / (math.pi * self.sigma) if self.sigma > 0 else 0.0",
             LOADSPECTRA, "Rice's nu0 = sigma_dot / (pi sigma) instead of / (2 pi sigma)",
             "test_rice_parameters_of_a_flat_band"),
    Mutation("rice-exponent-variance", "mbs/loadspectra.py",
             "        return self.nu0 * np.exp(-0.5 * (a / self.sigma) ** 2)",
             "        return self.nu0 * np.exp(-(a / self.sigma) ** 2)", LOADSPECTRA,
             "Rice's exponent -a^2/sigma^2 instead of -a^2/(2 sigma^2)",
             "test_linear_run_up_crossings_at_1_2_3_sigma_agree_with_rice_from_the_pem"),
    Mutation("rice-band-ignored", "mbs/loadspectra.py", "    if band is not None:\n        sel = (freq >= band[0]",
             "    if False:\n        sel = (freq >= band[0]", LOADSPECTRA,
             "Rice's sigma and sigma_dot integrated over the whole PSD grid, not the band",
             "test_rice_parameters_of_a_flat_band"),
    Mutation("rainflow-last-point-dropped", "mbs/loadspectra.py", "    return y[np.r_[0, inner, y.size - 1]]",
             "    return y[np.r_[0, inner]]", LOADSPECTRA, "turning points: the record's last sample dropped",
             "test_rainflow_of_the_astm_example_is_its_published_table"),
    Mutation("miner-amplitude", "mbs/loadspectra.py",
             "        return float(np.sum(self.count * self.range ** float(sn_slope)))",
             "        return float(np.sum(self.count * (0.5 * self.range) ** float(sn_slope)))", LOADSPECTRA,
             "Miner sum over amplitudes S/2 instead of ranges S",
             "test_rainflow_matrix_per_km_and_the_miner_sum_of_the_astm_example"),
    Mutation("rainflow-per-metre", "mbs/loadspectra.py",
             "    distance_km = float(s[-1] - s[0]) / 1e3\n    mats = ",
             "    distance_km = float(s[-1] - s[0])\n    mats = ", LOADSPECTRA,
             "rainflow per km: the window's distance in m instead of km",
             "test_rainflow_spectra_of_a_run_are_per_km_of_the_window"),
    # --- issue 20 part 4 (a survey) and issue 21 (one segment rule) ---------------------------------------
    Mutation("survey-pair-centre", "mbs/studies/survey.py", "yc = 0.5 * ((y[i] + a_m) + (y[j] - b_m))",
             "yc = 0.5 * ((y[i] - a_m) + (y[j] + b_m))", ("tests/test_study_survey.py",),
             "survey pairing: the aircraft's centreline from the mains' tracks with a and b of the wrong sign",
             "test_pairing_matches_the_main_gear_track"),
    Mutation("survey-pass-mains-swapped", "mbs/studies/survey.py", 'tracks": survey.lines[[p.nose, p.right, p.left]]',
             'tracks": survey.lines[[p.nose, p.left, p.right]]', ("tests/test_study_survey.py",),
             "survey pass: the left main rides the right-hand line of its pair", "test_each_main_rides_its_own_side"),
    Mutation("survey-reverse-origin", "profiles/profile_io.py", "    return origin_m - x, np.arange(x.size)[::-1]",
             "    return origin_m + x, np.arange(x.size)", ("tests/test_survey.py",),
             "reverse:S0: station S0 + distance instead of S0 - distance",
             "test_columns_files_and_directions_give_the_same_lines"),
    Mutation("survey-overlap-shift-sign", "profiles/survey.py", "            pz = pz + shift",
             "            pz = pz - shift", ("tests/test_survey.py",),
             "joining pieces of a line: the level shift of the later piece with the wrong sign",
             "test_overlapping_pieces_at_another_datum_are_levelled_and_must_agree"),
    Mutation("survey-governing-line-argmin", "mbs/studies/survey.py", "    j_gov, ok_gov = best_line(score)",
             "    j_gov, ok_gov = best_line(-score)", ("tests/test_study_survey.py",),
             "survey: the governing line is the smoothest instead of the roughest",
             "test_the_bump_line_governs_its_section_and_ranks_first"),
    Mutation("iri-remainder-bin", "profiles/indices.py", "        sums, rest = both[:nseg], float(both[nseg])",
             "        sums, rest = both[:nseg], float(both[nseg - 1])", ("tests/test_indices.py",),
             "IRI (exact): the remainder's IRI from the last complete segment's integral",
             "test_iri_segments_add_up_and_remainder_is_reported"),
    # --- the oleo strut and the drop test (SPEC section 17) --------------------------------------------------
    Mutation("oleo-orifice-swapped", "psd_reference/laws/oleo.py",
             "orifice = u * (c_mean * absolute(u) + c_diff * u)", "orifice = u * (c_mean * absolute(u) - c_diff * u)",
             OLEO, "oleo orifice: Ce in compression and Cc in recoil", "test_force_is_spec17_in_every_binding"),
    Mutation("oleo-stop-damping-dropped", "psd_reference/laws/oleo.py",
             "maximum(k_stop * bottom + c_stop * u, zero)", "maximum(k_stop * bottom, zero)", OLEO,
             "oleo bottom stop without its damping", "test_force_is_spec17_in_every_binding"),
    Mutation("oleo-area-without-p-atm", "psd_reference/laws/oleo.py",
             "        A_a = W / (p_st - P_ATM_PA)\n        V0 = V_st + A_a * s_st",
             "        A_a = W / p_st\n        V0 = V_st + A_a * s_st", OLEO,
             "oleo calibration: A_a = W / p_st (gauge pressure forgotten)", "test_tangent_stiffness_at_static"),
    Mutation("oleo-damping-expectation", "psd_reference/laws/oleo.py",
             "return (k, c + (self.Cc + self.Ce) * su * SQRT_2_OVER_PI,",
             "return (k, c + 2.0 * self.Cc * su * SQRT_2_OVER_PI,", OLEO,
             "oleo E[dF/du] = 2 Cc su sqrt(2/pi) (recoil coefficient ignored)", "test_tangent_stiffness_at_static"),
    Mutation("oleo-mc-scaling-inverted", "psd_reference/laws/oleo.py", "V0=self.V0 / stiffness",
             "V0=self.V0 * stiffness", OLEO, "oleo Monte Carlo: the gas volume times fk instead of over it",
             "test_monte_carlo_scaling_is_exact_at_any_static_load"),
    Mutation("drop-tyre-work-sign", "mbs/studies/drop.py", "out[5] = -ft * s[3]", "out[5] = ft * s[3]", DROP,
             "drop test: the tyre's work with the wrong sign", "test_energy_balance_from_the_written_series"),
    Mutation("drop-lift-without-unsprung", "mbs/studies/drop.py",
             "return (self.mass_kg + self.unsprung_kg) * G if self.lift else 0.0",
             "return self.mass_kg * G if self.lift else 0.0", DROP,
             "drop test: lift = M g instead of (M + m) g", "test_oleo_drop_against_an_independent_integration"),
    Mutation("drop-tyre-rate-sign", "mbs/studies/drop.py", "return fs, _tyre(-z2, -v2, *tp)",
             "return fs, _tyre(-z2, v2, *tp)", DROP, "drop test: the tyre deflection rate with the wrong sign",
             "test_oleo_drop_against_an_independent_integration"),
    Mutation("drop-compression-end-threshold", "mbs/studies/drop.py",
             "        back = np.nonzero(u[moving[0]:] < 0.0)[0]", "        back = np.nonzero(u[moving[0]:] < -0.05)[0]",
             DROP, "drop test: the first compression ends at a stroke rate of -0.05 m/s, not 0",
             "test_oleo_drop_against_an_independent_integration"),
    # --- issue 20 parts 3 and 6: the background-roughness cases, the compiled straightedge, scan and maxima --
    Mutation("assess-cockpit-limit-07", "mbs/statistics.py", "COCKPIT_LIMIT_G = 0.4", "COCKPIT_LIMIT_G = 0.7",
             ("tests/test_assess.py",), "assess: the PSA / CGA criterion at 0.7 g instead of 0.4 g",
             "test_on_a_runway_grade_base_the_bump_section_ranks_first_in_service"),
    Mutation("assess-fail-threshold-2", "mbs/studies/assess.py", "            if ratio > 1.0:",
             "            if ratio > 2.0:", ("tests/test_assess.py",),
             "assess: a criterion fails only at twice its limit",
             "test_on_a_runway_grade_base_the_bump_section_ranks_first_in_service"),
    Mutation("straightedge-kernel-tie-last", "profiles/_straightedge_kernel.py", "            if d > g or k < 0:",
             "            if d >= g or k < 0:", ("tests/test_indices.py",),
             "compiled straightedge: the last point of equal largest gaps wins",
             "test_compiled_straightedge_is_the_window_matrix_form_to_the_last_bit"),
    Mutation("group-argmax-first-on-tie", "mbs/studies/_group_kernel.py",
             "        elif v == vmax[g]:\n            out[g] = i", "        elif v == vmax[g]:\n            pass",
             ("tests/test_indices.py",), "per-group argmax: the first index of a tied maximum, not the last",
             "test_group_argmax_is_the_last_index_of_each_group_maximum"),
    Mutation("bump-kernel-head-piece-skipped", "profiles/_bump_kernel.py",
             "if K0 * B2 > lo and _bound(x, z, xs, zs, s, (K0 - 1) * B2",
             "if K0 * B2 > lo and 0 * _bound(x, z, xs, zs, s, (K0 - 1) * B2", ("tests/test_indices.py",),
             "bump scan: the piece of superblock at a window's start never scanned",
             "test_bump_analysis_is_the_plain_window_scan_to_the_last_bit"),
    # --- validation (issue 24) ------------------------------------------------------------------------------
    Mutation("engine-agreement-rtol", "mbs/studies/validation.py", "AGREEMENT_RTOL = 1e-3", "AGREEMENT_RTOL = 1e-2",
             ("tests/test_study_validation.py",), "validate: engine agreement to 1 % instead of SPEC 12's 0.1 %",
             "test_engine_agreement_on_a_record_and_its_failures"),
    Mutation("smoothing-skips-edge-bins", "mbs/spectra.py",
             "rows = np.flatnonzero(welch.freq - offsets[-1] <= freq_ref[-1])",
             "rows = np.flatnonzero(welch.freq + offsets[-1] <= freq_ref[-1])", ("tests/test_spectra.py",),
             "smooth_reference: Welch bins whose kernel reaches past the reference grid's end left at 0",
             "test_smoothing_is_the_direct_convolution_for_every_reference_at_once"),
)


def check_patterns(mutations) -> None:
    """Every pattern occurs exactly once in its file of the repository (else exit with the list)."""
    bad = []
    for m in mutations:
        text = (REPO / m.path).read_text()
        count = text.count(m.old)
        if count != 1:
            bad.append(f"{m.name}: pattern found {count} times in {m.path}: {m.old!r}")
    if bad:
        sys.exit("mutation patterns do not match exactly once (update bench/mutations.py):\n  " + "\n  ".join(bad))


def _ignore(_dir, names):
    return [n for n in names if n in (".git", "__pycache__", ".pytest_cache", ".ruff_cache") or n.endswith(".pyc")]


def _env(copy: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(copy) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.pop("PYTEST_ADDOPTS", None)
    return env


def check_imports(copy: Path) -> None:
    code = "import mbs, profiles, psd_reference; print(mbs.__file__, profiles.__file__, psd_reference.__file__)"
    out = subprocess.run([sys.executable, "-c", code], cwd=copy, env=_env(copy), capture_output=True, text=True,
                         check=False)
    files = out.stdout.split()
    if out.returncode != 0 or len(files) != 3 or not all(Path(f).resolve().is_relative_to(copy) for f in files):
        sys.exit(f"the copy is not what python imports (got {out.stdout.strip() or out.stderr.strip()})")


def run_pytest(copy: Path, files, stop_first: bool, timeout: float, deselect=()):
    """(exit status or None on timeout, seconds, failing test ids, the end of pytest's output)."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rfE"] + (["-x"] if stop_first else [])
    cmd += [f"--deselect={t}" for t in deselect]
    t0 = time.perf_counter()
    try:
        out = subprocess.run(cmd + list(files), cwd=copy, env=_env(copy), capture_output=True, text=True,
                             timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return None, time.perf_counter() - t0, [], ""
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", out.stdout, flags=re.MULTILINE)
    return out.returncode, time.perf_counter() - t0, failed, out.stdout[-3000:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these mutations")
    ap.add_argument("--timeout", type=float, default=1200.0, help="per pytest run [s] (default 1200)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated baseline run")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copy")
    args = ap.parse_args(argv)

    mutations = list(MUTATIONS)
    if args.only:
        unknown = sorted(set(args.only) - {m.name for m in mutations})
        if unknown:
            sys.exit(f"unknown mutation(s): {', '.join(unknown)}; see --list")
        mutations = [m for m in mutations if m.name in args.only]
    if args.list:
        for m in mutations:
            print(f"{m.name:34s} {m.path:28s} {m.what}")
        return 0
    check_patterns(mutations)

    copy = Path(tempfile.mkdtemp(prefix="taxisim-mutations-")).resolve() / "repo"
    shutil.copytree(REPO, copy, ignore=_ignore)
    rows = []
    try:
        check_imports(copy)
        missing = sorted({f for m in mutations for f in m.tests if not (copy / f).is_file()})
        for f in missing:
            print(f"warning: {f} does not exist (yet): left out of the runs that list it", file=sys.stderr)
        baseline_failed = []
        if not args.no_baseline:
            union = sorted({f for m in mutations for f in m.tests if f not in missing})
            print(f"baseline: {len(union)} test files unmutated ...", file=sys.stderr, flush=True)
            rc, secs, baseline_failed, tail = run_pytest(copy, union, False, args.timeout)
            print(f"baseline: exit {rc} in {secs:.0f} s" + (
                f"; failing (deselected from every mutant run): {', '.join(baseline_failed)}" if baseline_failed
                else ""), file=sys.stderr, flush=True)
            if rc not in (0, 1):
                sys.exit(f"the unmutated baseline does not run (exit {rc}):\n{tail}")
        for m in mutations:
            target = copy / m.path
            original = target.read_text()
            files = [f for f in m.tests if f not in missing]
            if not files:
                rows.append((m, files, "no tests", 0.0, ""))
                continue
            target.write_text(original.replace(m.old, m.new, 1))
            try:
                skip = [t for t in baseline_failed if t.split("::")[0] in files]
                rc, secs, failed, _ = run_pytest(copy, files, True, args.timeout, skip)
            finally:
                target.write_text(original)
            if rc is None:
                verdict = "timeout"
            elif rc == 0:
                verdict = "no"
            elif rc in (1, 2, 3, 4):
                verdict = "yes" if rc == 1 else f"yes (exit {rc})"
            else:
                verdict = f"error (exit {rc})"
            if m.catcher and verdict.startswith("yes"):
                by = failed[0].split("::")[-1] if failed else ""
                verdict += (", by the test written for it" if by.split("[")[0] == m.catcher
                            else f", by another test than {m.catcher}")
            rows.append((m, files, verdict, secs, failed[0] if failed else ""))
            print(f"{m.name}: caught {verdict} ({secs:.0f} s) {failed[0] if failed else ''}", file=sys.stderr,
                  flush=True)
    finally:
        if args.keep:
            print(f"copy kept at {copy}", file=sys.stderr)
        else:
            shutil.rmtree(copy.parent, ignore_errors=True)

    if baseline_failed:
        print(f"baseline failures (deselected): {', '.join(baseline_failed)}\n")
    print("| mutation | file | tests run | caught | time [s] | first failing test |")
    print("|---|---|---|---|---|---|")
    for m, files, verdict, secs, first in rows:
        tests = ", ".join(Path(f).name for f in files) or "-"
        print(f"| {m.name} ({m.what}) | {m.path} | {tests} | {verdict} | {secs:.0f} | {first} |")
    survived = [m.name for m, _, verdict, _, _ in rows if not verdict.startswith("yes")]
    elsewhere = [m.name for m, _, verdict, _, _ in rows if "by another test" in verdict]
    print(f"\n{len(rows) - len(survived)} of {len(rows)} mutations caught"
          + (f"; not caught: {', '.join(survived)}" if survived else "")
          + (f"; caught, but not by the test written for it: {', '.join(elsewhere)}" if elsewhere else ""))
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
