"""Load spectra (SPEC section 18): rainflow against ASTM E1049-85's published example, counts against length,
up-crossings against closed forms and against Rice's formula (a Gaussian process of known PSD; a long linear
run against the PEM reference), and the edge cases of the result objects."""
from __future__ import annotations

import math
from collections import defaultdict
from itertools import pairwise
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats as sps

from mbs.loadspectra import (
    check_sn_slope,
    level_crossings,
    rainflow_cycles,
    rainflow_matrix,
    rainflow_spectra,
    rice_parameters,
    turning_points,
    up_crossings,
)
from profiles.errors import InputError

# ASTM E1049-85 (reapproved 2011/2017), section 5.4.4, Fig. 6 "Rainflow Counting Example": the load history
# A..I in load units and the published table "Cycles Counted" (range -> cycle counts, with the events that
# make each count). The same table is the reference of the rainflow package's own test suite.
ASTM_HISTORY = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]  # A B C D E F G H I
ASTM_TABLE = {10: 0.0, 9: 0.5, 8: 1.0, 7: 0.0, 6: 0.5, 5: 0.0, 4: 1.5, 3: 0.5, 2: 0.0, 1: 0.0}
# its events: A-B 1/2 (3), B-C 1/2 and E-F 1 (4), H-I 1/2 (6), C-D and G-H 1/2 each (8), D-G 1/2 (9);
# (range, mean, count), the means from the history's values
ASTM_EVENTS = sorted([(3.0, -0.5, 0.5), (4.0, -1.0, 0.5), (4.0, 1.0, 1.0), (6.0, 1.0, 0.5), (8.0, 1.0, 0.5),
                      (8.0, 0.0, 0.5), (9.0, 0.5, 0.5)])


def _by_range(cycles) -> dict:
    out = defaultdict(float)
    for r, n in zip(cycles.range, cycles.count):
        out[float(r)] += float(n)
    return dict(out)


def test_rainflow_of_the_astm_example_is_its_published_table():
    cyc = rainflow_cycles(ASTM_HISTORY)
    got = _by_range(cyc)
    for rng, count in ASTM_TABLE.items():
        assert got.get(float(rng), 0.0) == count, rng
    assert set(got) <= {float(r) for r in ASTM_TABLE}
    assert sorted(zip(cyc.range.tolist(), cyc.mean.tolist(), cyc.count.tolist())) == ASTM_EVENTS
    # the same history sampled densely (straight lines between the reversals, plateaus at two of them)
    dense = np.concatenate([np.linspace(a, b, 7)[:-1] for a, b in pairwise(ASTM_HISTORY)]
                           + [[ASTM_HISTORY[-1]]])
    dense = np.insert(dense, [6, 6, 30], [dense[6], dense[6], dense[30]])
    assert turning_points(dense).tolist() == ASTM_HISTORY
    assert _by_range(rainflow_cycles(dense)) == got


def test_turning_points_are_the_rainflow_package_reversals():
    import rainflow

    rng = np.random.default_rng(3)
    x = np.round(np.cumsum(rng.normal(size=5000)), 0)  # rounded: many plateaus
    assert turning_points(x).tolist() == [v for _, v in rainflow.reversals(x.tolist())]


def test_rainflow_matrix_per_km_and_the_miner_sum_of_the_astm_example():
    cyc = rainflow_cycles(ASTM_HISTORY)
    mat = rainflow_matrix("load", cyc, distance_km=0.5, sn_slope=3.0, bins=9)
    # 9 range bins of 1 unit: a range on an inner edge goes to the bin above it, the largest into the last
    by_bin = mat.per_km.sum(axis=1) * 0.5
    expected = np.zeros(9)
    for rng, count in ASTM_TABLE.items():
        if count:
            expected[min(rng, 8)] += count
    assert np.allclose(mat.range_edges, np.arange(10.0))
    np.testing.assert_allclose(by_bin, expected)
    assert mat.total_per_km == pytest.approx(4.0 / 0.5)
    # Miner with C = 1: sum n S^m over the published table, per km
    d = sum(c * r ** 3 for r, c in ASTM_TABLE.items()) / 0.5
    assert d == pytest.approx(2 * 1094.0) and mat.damage_per_km == pytest.approx(d, rel=1e-12)


@pytest.mark.parametrize("copies", [2, 3, 5, 8])
def test_rainflow_counts_scale_with_length_of_a_repeated_history(copies):
    # Repeating the history closes every one of its cycles once per period: one period rearranged to start
    # and end at its largest peak (ASTM E1049-85 5.4.4's practice for a repeated history) is, by the
    # three-point rule by hand, 5 -1 3 -4 4 -2 1 -3 5: (-1,3) 4, (-2,1) 3, (4,-3) 7, (5,-4,5) 9 -> one each.
    period = {3.0: 1.0, 4.0: 1.0, 7.0: 1.0, 9.0: 1.0}
    assert _by_range(rainflow_cycles([5, -1, 3, -4, 4, -2, 1, -3, 5])) == period
    rep = np.tile(ASTM_HISTORY, copies)
    fewer = np.tile(ASTM_HISTORY, copies - 1)
    more, less = _by_range(rainflow_cycles(rep)), _by_range(rainflow_cycles(fewer))
    step = {r: more.get(r, 0.0) - less.get(r, 0.0) for r in set(more) | set(less)}
    assert {r: n for r, n in step.items() if n} == period
    # per km of k copies of 1 km each: 4 cycles/km up to the residue, at most 4 half cycles over k km
    mat = rainflow_matrix("load", rainflow_cycles(rep), distance_km=float(copies))
    assert abs(mat.total_per_km - 4.0) <= 4 * 0.5 / copies + 1e-12


def test_sn_slope_is_checked_with_its_bounds():
    assert check_sn_slope(None) is None and check_sn_slope(4) == 4.0
    for bad in (0.0, -3.0, 25.0, float("nan"), float("inf")):
        with pytest.raises(InputError, match=r"--sn-slope .*between 1 and 20"):
            check_sn_slope(bad)


def test_up_crossings_of_a_sine_and_a_ramp():
    fs, f0, amp, periods = 1000.0, 2.0, 1.5, 40
    t = np.arange(int(periods / f0 * fs)) / fs
    x = amp * np.sin(2 * np.pi * f0 * t + 0.1)
    levels = np.array([-1.4, -0.5, 0.0, 0.7, 1.49, 1.51, 3.0])
    # every level inside (-A, A) is up-crossed once per period (40 whole periods, none cut at the ends)
    assert up_crossings(x, levels).tolist() == [40, 40, 40, 40, 40, 0, 0]
    # the definition x[i] < a <= x[i+1]: a ramp 0, 1, 2 up-crosses 1 and 2 but not 0
    assert up_crossings([0.0, 1.0, 2.0, 1.0], [0.0, 1.0, 2.0, 2.5]).tolist() == [0, 1, 1, 0]


def test_rice_parameters_of_a_flat_band():
    f1, f2, s0 = 0.5, 3.0, 0.2
    freq = np.linspace(0.0, 10.0, 10001)  # 1 mHz: the edges on the grid
    psd = np.where((freq >= f1) & (freq <= f2), s0, 0.3 * s0)  # outside the band: not integrated
    p = rice_parameters(freq, psd, band=(f1, f2))
    # closed form; the trapezoid on f^2 errs by (f2 - f1) df^2 / 6 (its second derivative is 2)
    var_dot = s0 * (2 * np.pi) ** 2 * (f2 ** 3 - f1 ** 3) / 3
    assert p.sigma == pytest.approx(math.sqrt(s0 * (f2 - f1)), rel=1e-12)
    assert p.sigma_dot ** 2 == pytest.approx(var_dot, abs=s0 * (2 * np.pi) ** 2 * (f2 - f1) * 1e-6 / 6 * 1.01)
    assert p.nu0 == pytest.approx(math.sqrt((f2 ** 3 - f1 ** 3) / (3 * (f2 - f1))), rel=1e-6)


def test_up_crossing_rates_of_a_gaussian_process_follow_rice():
    """Independent records of a Gaussian process of flat PSD S0 on 0.5-3 Hz (FFT synthesis, Gaussian
    coefficients: exactly Gaussian, stationary, periodic). Rice's rate is exact for it (in continuous time;
    at 200 Hz a crossing pair between two samples of a 3 Hz band is negligible). The sampling error is the
    spread of the independent records' rates: Student t with R - 1 dof, 99 % for the family of 3 levels
    (Bonferroni), seed 11."""
    fs, duration, records, s0, f1, f2 = 200.0, 200.0, 40, 0.2, 0.5, 3.0
    n = int(fs * duration)
    freq = np.fft.rfftfreq(n, 1 / fs)
    df = freq[1]
    sel = (freq >= f1) & (freq <= f2)
    var = s0 * df * sel.sum()  # exact for the discrete spectrum
    var_dot = s0 * df * np.sum((2 * np.pi * freq[sel]) ** 2)
    sigma, nu0 = math.sqrt(var), math.sqrt(var_dot / var) / (2 * np.pi)
    rng = np.random.default_rng(11)
    k = np.array([1.0, 2.0, 3.0])
    rates = np.empty((records, k.size))
    for i in range(records):
        coef = np.zeros(freq.size, dtype=complex)
        a, b = rng.normal(0, math.sqrt(s0 * df), (2, sel.sum()))
        coef[sel] = (a - 1j * b) * n / 2  # x = sum a cos + b sin: variance s0 df per line
        x = np.fft.irfft(coef, n)
        rates[i] = up_crossings(x, k * sigma) / duration
    rice = nu0 * np.exp(-0.5 * k ** 2)
    se = rates.std(axis=0, ddof=1) / math.sqrt(records)
    t_crit = sps.t.ppf(1 - 0.01 / (2 * k.size), records - 1)
    z = (rates.mean(axis=0) - rice) / se
    assert np.all(np.abs(z) < t_crit), (z, t_crit, rates.mean(axis=0), rice)


def _fake_run(t, s, v, series, dt):
    return SimpleNamespace(t=t, s=s, v=v, series=series, settings={"output_dt_s": dt}, stats_start=0.0,
                           stats_end=None)


def test_level_crossings_of_a_varying_speed_are_per_km_travelled_without_rice():
    dt = 1e-3
    t = np.arange(0.0, 30.0 + dt / 2, dt)
    v = 5.0 + 0.5 * t  # accelerating: 5 -> 20 m/s
    s = 5.0 * t + 0.25 * t ** 2
    x = np.sin(2 * np.pi * 2.0 * t)  # 60 periods in 30 s
    run = _fake_run(t, s, v, {"CGA": x}, dt)
    lc = level_crossings(run, names=("CGA",), levels={"CGA": np.array([0.5, 2.0])})
    assert lc.speed_mps is None and lc.rice_pem is None and lc.rice_welch is None
    assert lc.distance_km == pytest.approx(s[-1] / 1e3)
    np.testing.assert_allclose(lc.band_per_km["CGA"], [60 / lc.distance_km, 0.0])  # 2 Hz is in the band
    assert not any(c.startswith("rice") for c in lc.columns()) and "speed varies" in lc.note
    still = _fake_run(t, np.zeros_like(t), np.zeros_like(t), {"CGA": x}, dt)
    with pytest.raises(InputError, match="no distance"):
        level_crossings(still, names=("CGA",))


def test_rainflow_spectra_of_a_run_are_per_km_of_the_window():
    # a 2 Hz sine of range 2 for 30 s after a lead-in (t < 0, outside the window, of range 6) at 10 m/s:
    # reversals 0, +1, -1, ..., +1, -1, 0 in the window: 119 swings of range 2 between its 60 peaks and 60
    # valleys (59.5 cycles) and the two of range 1 at its ends (half cycles), over 0.3 km
    dt = 1e-3
    t = np.arange(-5.0, 30.0 + dt / 2, dt)
    x = np.where(t < 0, 3.0, 1.0) * np.sin(2 * np.pi * 2.0 * t)
    run = _fake_run(t, 10.0 * t, np.full_like(t, 10.0), {"NGDLC": x}, dt)
    rf = rainflow_spectra(run, names=("NGDLC",), sn_slope=3.0)
    mat = rf.matrices["NGDLC"]
    assert rf.distance_km == pytest.approx(0.3)
    assert mat.max_range == pytest.approx(2.0, rel=1e-5)
    assert mat.total_per_km * 0.3 == pytest.approx(59.5 + 1.0, rel=1e-12)
    assert mat.damage_per_km * 0.3 == pytest.approx(59.5 * 2.0 ** 3 + 2 * 0.5 * 1.0 ** 3, rel=1e-9)
    assert rf.as_dict()["NGDLC"]["cycles_per_km"] == mat.total_per_km


def _linear_run(duration, seed):
    from mbs import excitation, scenarios, simulate
    from profiles.psd_models import get_preset
    from psd_reference.aircraft import load_aircraft
    from psd_reference.pem import pem_response

    ac = load_aircraft("b737-800", "taxi")
    v = 100 / 3.6
    sc = scenarios.taxi(v, duration, ac=ac).with_lead_in()
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance + sc.run_out_distance, seed=seed,
                                 lead_in_m=sc.lead_in_distance)
    res = simulate.run(ac, sc, exc, mode="linear", engine="fast")
    pem = pem_response(ac, get_preset("asphalt-china"), v, band=(0.1, 30.0),
                       spatial_band=tuple(exc.provenance["band_cpm"]))
    return res, pem, v


@pytest.mark.parametrize("duration, block", [(600.0, 20.0), pytest.param(3000.0, 30.0, marks=pytest.mark.slow)])
def test_linear_run_up_crossings_at_1_2_3_sigma_agree_with_rice_from_the_pem(duration, block):
    """A long linear run (the validation mode: Table 2's gear, the PEM's model) on the fast engine, seed 5:
    the band-limited records' up-crossings of mean + 1, 2, 3 sigma (sigma of the PEM) against Rice's formula
    from the PEM's PSD, computed here. The sampling error is derived from the record itself by batch means:
    blocks of 20 s (much longer than the responses' correlation times, ~1 s: their modes are above 1 Hz
    with damping ratios of 0.1-0.5) are nearly independent, the standard error of the rate is the spread of
    the block rates over sqrt(blocks), Student t with blocks - 1 dof, 99 % for the family of 4 responses x
    3 levels (Bonferroni)."""
    from mbs.statistics import _window, band_limit

    res, pem, v = _linear_run(duration, seed=5)
    names = ("CGA", "PSA", "NGDLC", "MGDLC_R")
    sel = _window(res)
    fs = 1.0 / res.settings["output_dt_s"]
    k = np.array([1.0, 2.0, 3.0])
    sig = {}
    for name in names:
        f, p = pem.freq, pem.psd[name]
        var, var_dot = np.trapezoid(p, f), np.trapezoid((2 * np.pi * f) ** 2 * p, f)
        sig[name] = (math.sqrt(var), math.sqrt(var_dot / var) / (2 * np.pi))
    lc = level_crossings(res, pem=pem, names=names, levels={n: k * sig[n][0] for n in names})
    nblocks = round(duration / block)
    t_crit = sps.t.ppf(1 - 0.01 / (2 * len(names) * k.size), nblocks - 1)
    for name in names:
        sigma, nu0 = sig[name]
        mean = float(np.asarray(res.series[name])[sel].mean())
        assert abs(mean) < 0.01 * sigma  # a linear response about static: no mean to add
        rec = band_limit(res.series[name], fs, (0.1, 30.0))[sel]
        levels = k * sigma
        whole = np.array([np.count_nonzero((rec[:-1] < a) & (rec[1:] >= a)) for a in levels])
        np.testing.assert_array_equal(np.rint(lc.band_per_km[name] * lc.distance_km), whole)
        blocks = np.array_split(rec, nblocks)
        rates = np.array([[np.count_nonzero((b[:-1] < a) & (b[1:] >= a)) for a in levels] for b in blocks])
        rates = rates / (block)
        rice = nu0 * np.exp(-0.5 * (levels - lc.mean[name]) ** 2 / sigma ** 2)
        np.testing.assert_allclose(lc.rice_per_km(name, "pem"), rice * 1e3 / v, rtol=1e-9)
        counted = whole / duration
        se = rates.std(axis=0, ddof=1) / math.sqrt(nblocks)
        z = (counted - rice) / se
        assert np.all(np.abs(z) < t_crit), (name, z, t_crit, counted, rice)


def test_compiled_rainflow_gives_the_rainflow_packages_cycles_in_its_order():
    """mbs._rainflow_kernel against the ``rainflow`` package (the reference implementation of ASTM E1049-85
    5.4.4) on records with plateaus, both ends and the short cases: every cycle, bit for bit, in order."""
    import rainflow

    rng = np.random.default_rng(11)
    for n in (2, 3, 4, 7, 60, 5000):
        x = np.round(np.cumsum(rng.standard_normal(n)) * 3) / 3  # repeated values: plateaus
        cyc = rainflow_cycles(x)
        ref = np.array([c[:3] for c in rainflow.extract_cycles(x.tolist())], dtype=float).reshape(-1, 3)
        assert np.array_equal(np.c_[cyc.range, cyc.mean, cyc.count], ref), n
