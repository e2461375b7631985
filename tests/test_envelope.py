"""The design load envelope (mbs/studies/envelope.py, SPEC section 18) against single runs made here.

Expected values come from outside the code under test: every case of a 2 x 2 x 2 matrix is run again
here through the normal single-run path (:func:`mbs.simulate.run` with the fast engine, its scenario and
excitation built here as ``taxisim run`` builds them), and the maxima, minima, their times, the loads over
the static wheel loads (:func:`psd_reference.aircraft.static_loads`) and the bottoming onsets are taken here
from its series with numpy. The batch kernel is the single-run loop over runs, so the numbers must be equal
exactly, not to a tolerance.
"""
from __future__ import annotations

import numpy as np
import pytest

from mbs.studies import envelope as ev
from profiles.errors import InputError

KMH = 1 / 3.6
DURATION = 10.0
#: 60 and 120 km/h run on different step grids (0.5 ms; 1/3 ms above 100 km/h): two batch groups
MATRIX = {"speeds_kmh": [60, 120], "mass_cases": ["taxi", "landing"], "pavements": ["asphalt-china", "iso-c"],
          "duration_s": DURATION}


def single_run(speed_kmh, mass_case, pavement, seed=1):
    from mbs import excitation, scenarios, simulate
    from profiles.psd_models import get_preset
    from psd_reference.aircraft import load_aircraft

    ac = load_aircraft("b737-800", mass_case)
    sc = scenarios.taxi(speed_kmh * KMH, DURATION, mass_case=mass_case, ac=ac).with_lead_in()
    exc = excitation.synthesised(ac, get_preset(pavement), sc.distance + sc.run_out_distance, seed=seed,
                                 coherence="isotropic", lead_in_m=sc.lead_in_distance)
    return ac, simulate.run(ac, sc, exc, engine="fast")


def onsets(flag) -> int:
    flag = np.asarray(flag, bool)
    return int(flag[0]) + int(np.count_nonzero(flag[1:] & ~flag[:-1]))


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    m = ev.Matrix.from_dict(MATRIX, "test")
    return ev.run_envelope(m, tmp_path_factory.mktemp("env") / "cases.jsonl", batch_size=8)


@pytest.fixture(scope="module")
def singles():
    return {(v, mc, p): single_run(v, mc, p) for v in MATRIX["speeds_kmh"] for mc in MATRIX["mass_cases"]
            for p in MATRIX["pavements"]}


def test_a_2x2x2_matrix_gives_per_case_the_extremes_of_the_single_runs(result, singles):
    from psd_reference.aircraft import static_loads

    assert len(result.cases) == 8
    seen_bottoming = 0
    for case, rec in zip(result.cases, result.records):
        ac, run = singles[(case["speed_kmh"], case["mass_case"], case["surface"]["pavement"])]
        sel = (run.t >= 0.0) & (run.t <= DURATION + 1e-9)  # the scenario: no lead-in, no run-out
        assert np.isclose(run.t[sel][-1], DURATION) and run.t[sel][0] == 0.0
        t = run.t[sel]
        wheel = static_loads(ac)
        expect = {"CGA": run.series["CGA"][sel], "PSA": run.series["PSA"][sel]}
        for i, g in enumerate("nrl"):
            expect[f"load_{g}"] = run.series[f"tyre_force_{g}"][sel]
            expect[f"load_{g}_static"] = run.series[f"tyre_force_{g}"][sel] / wheel[i]
            expect[f"stroke_{g}"] = run.series[f"stroke_{g}"][sel]
        assert set(expect) == set(ev.RESPONSE_NAMES)
        for name, x in expect.items():
            got = rec["extremes"][name]
            assert got["max"] == x.max() and got["min"] == x.min(), (case["label"], name)
            assert x[np.searchsorted(t, got["t_max"])] == x.max() and t[np.argmax(x)] == got["t_max"]
            assert t[np.argmin(x)] == got["t_min"]
        for i, g in enumerate("nrl"):
            n = onsets(run.series[f"stroke_{g}"][sel] > ac.stroke_limits[i][0])
            assert rec["bottoming"][g]["count"] == n
            seen_bottoming += n
    assert seen_bottoming > 0  # the rough pavement bottoms the nose strut: the count is exercised


def test_the_envelope_is_the_extreme_over_the_single_runs_with_its_case(result, singles):
    for name in ("load_n", "load_r_static", "PSA", "CGA", "stroke_n"):
        maxima = {k: None for k in singles}
        for case, rec in zip(result.cases, result.records):
            maxima[(case["speed_kmh"], case["mass_case"], case["surface"]["pavement"])] = rec["extremes"][name]
        worst = max(maxima, key=lambda k: maxima[k]["max"])
        e = result.envelope[name]["max"]
        assert e["value"] == maxima[worst]["max"] and e["t"] == maxima[worst]["t_max"]
        assert e["case"] == f"taxi {worst[0]:g} km/h, {worst[1]} mass, {worst[2]} seed 1"
        least = min(maxima, key=lambda k: maxima[k]["min"])
        assert result.envelope[name]["min"]["value"] == maxima[least]["min"]


def test_cases_multiply_only_where_an_axis_applies():
    m = ev.Matrix.from_dict({"scenarios": ["taxi", "takeoff", "landing"], "speeds_kmh": [40, 80],
                             "mass_cases": ["taxi", "landing"], "pavements": ["asphalt-china"],
                             "seeds": [1, 2]}, "test")
    labels = [t["case"] for t in m.tasks()]
    # taxi: 2 speeds x 2 masses x 2 seeds; takeoff and landing: their own speed history and mass, 2 seeds
    assert len(labels) == 8 + 2 + 2 == len(set(labels))
    assert "takeoff, takeoff mass, asphalt-china seed 2" in labels
    assert "landing, landing mass, asphalt-china seed 1" in labels


def test_an_interrupted_envelope_resumes_to_the_same_records(tmp_path):
    """An interrupt after the first batch (here raised from the progress callback, as a Ctrl-C arrives in
    this process) keeps the finished cases; the rerun computes only the rest and gives the table of an
    uninterrupted run."""
    m = ev.Matrix.from_dict({"speeds_kmh": [50, 70, 90], "pavements": ["asphalt-china"], "seeds": [1, 2],
                             "duration_s": DURATION}, "test")
    ref = ev.run_envelope(m, tmp_path / "ref.jsonl", batch_size=2)
    path = tmp_path / "cases.jsonl"
    calls = []

    def interrupt(n):
        calls.append(n)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ev.run_envelope(m, path, progress=interrupt, batch_size=2)
    assert len(ev.read_cases(path, m)) == 2
    done = []
    again = ev.run_envelope(m, path, progress=done.append, batch_size=2)
    assert done[0] == 2 and sum(done) == 6  # the 2 kept, then only the 4 others computed
    strip = [{k: v for k, v in r.items() if k != "solve_s"} for r in again.records]
    assert strip == [{k: v for k, v in r.items() if k != "solve_s"} for r in ref.records]
    assert again.envelope == ref.envelope
    other = ev.Matrix.from_dict({"speeds_kmh": [50], "duration_s": DURATION}, "test")
    with pytest.raises(ev.StudyMismatch, match="another study"):
        ev.run_envelope(other, path)


def test_a_failed_case_is_named(monkeypatch):
    from mbs import simulate

    def failing(specs, **kw):
        raise simulate.BatchRunError("the fast engine's state stopped being finite at t = 1 s", 1.0, (1,))

    monkeypatch.setattr(simulate, "run_batch", failing)
    m = ev.Matrix.from_dict({"speeds_kmh": [50, 70], "duration_s": DURATION}, "test")
    with pytest.raises(ev.CaseFailure, match=r"case 'taxi 70 km/h, taxi mass, asphalt-china seed 1': the fast"):
        ev.run_case_batch(m.tasks())


@pytest.mark.parametrize("raw, message", [
    ({"speeds_kmh": [60, "fast"]},
     r"test: key 'speeds_kmh': expected a list of positive numbers \[km/h\] <= 500, got 'fast'"),
    ({"speeds_kmh": [0]}, r"key 'speeds_kmh': expected a list of positive numbers"),
    ({"speeds_kmh": 60}, r"key 'speeds_kmh': expected a list"),
    ({"speeds_kmh": [60, 60]}, r"key 'speeds_kmh': a speed is listed twice"),
    ({"mass_cases": ["heavy"]}, r"key 'mass_cases': unknown mass case 'heavy'; expected one of taxi, takeoff, landing"),
    ({"pavements": ["gravel"]}, r"key 'pavements': unknown pavement preset 'gravel'; expected one of asphalt-china"),
    ({"scenarios": ["cruise"]}, r"key 'scenarios': unknown scenario 'cruise'; expected one of taxi, takeoff, landing"),
    ({"seeds": [-1]}, r"key 'seeds': expected a list of integers >= 0"),
    ({"duration_s": 5}, r"key 'duration_s': expected the analysed time of a taxi case in s, a number >= 10"),
    ({"speed": [60]}, r"test: unknown key 'speed'; expected one of scenarios, speeds_kmh"),
    ({"scenarios": ["takeoff"], "speeds_kmh": [60]}, r"key 'speeds_kmh': applies to taxi cases only"),
    ({"tyre_envelope_m": 50}, r"key 'tyre_envelope_m': expected a tyre contact length in m, > 0 and <= 5, got 50"),
    ({"mode": "cubic"}, r"key 'mode': expected 'nonlinear' or 'linear', got 'cubic'"),
    ({"profiles": ["nowhere.csv"]}, r"key 'profiles': nowhere.csv: no such file"),
    ({"profile_reading": {"units": "m"}}, r"key 'profile_reading': says how profiles are read; no profile"),
])
def test_a_bad_matrix_is_refused_naming_the_key_and_what_was_expected(raw, message):
    with pytest.raises(ev.MatrixError, match=message):
        ev.Matrix.from_dict(raw, "test")


@pytest.mark.slow  # a local dask cluster of 2 processes: ~20 s of start-up and kernel cache loads
def test_a_dask_cluster_gives_the_same_records(tmp_path, result):
    import distributed  # the test extra installs it: a missing one must fail, not skip

    m = result.matrix
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        out = ev.run_envelope(m, tmp_path / "dask.jsonl", executor=client.get_executor(), batch_size=3)
    strip = [{k: v for k, v in r.items() if k != "solve_s"} for r in out.records]
    assert strip == [{k: v for k, v in r.items() if k != "solve_s"} for r in result.records]


def test_tyre_enveloping_reaches_the_runs(tmp_path):
    """tyre_envelope_m is the run's contact length (as taxisim run --tyre-envelope): equal to a single run
    built here with it, and different from the point tyre's."""
    from mbs import excitation, scenarios, simulate
    from profiles.psd_models import get_preset
    from psd_reference.aircraft import load_aircraft

    m = ev.Matrix.from_dict({"speeds_kmh": [80], "pavements": ["iso-c"], "duration_s": DURATION,
                             "tyre_envelope_m": 0.3}, "test")
    rec = ev.run_envelope(m, tmp_path / "c.jsonl").records[0]["extremes"]["load_n"]
    ac = load_aircraft("b737-800", "taxi")
    sc = scenarios.taxi(80 * KMH, DURATION, ac=ac).with_lead_in()
    exc = excitation.synthesised(ac, get_preset("iso-c"), sc.distance + sc.run_out_distance, seed=1,
                                 contact_length=0.3, lead_in_m=sc.lead_in_distance)
    run = simulate.run(ac, sc, exc, engine="fast")
    x = run.series["tyre_force_n"][(run.t >= 0) & (run.t <= DURATION + 1e-9)]
    assert rec["max"] == x.max() and rec["min"] == x.min()
    point = ev.run_envelope(ev.Matrix.from_dict({"speeds_kmh": [80], "pavements": ["iso-c"],
                                                 "duration_s": DURATION}, "test"), tmp_path / "p.jsonl")
    assert point.records[0]["extremes"]["load_n"]["max"] > rec["max"]  # the point tyre sees the short wavelengths


BUMP = "1-cosine:height=0.03,length=10,at=100"
DIP = "step:height=-0.02,ramp=0.5,at=120,track=left"


def test_the_events_axis_gives_the_single_runs_with_those_events(tmp_path):
    """Events on a level runway and on a synthesised one: each case equals a single run made here with the
    same events added (excitation.with_events, as taxisim run --event), and a case without events has no
    bump in it."""
    from mbs import excitation, scenarios, simulate
    from profiles.events import parse_event
    from profiles.psd_models import get_preset
    from psd_reference.aircraft import load_aircraft

    m = ev.Matrix.from_dict({"speeds_kmh": [60], "pavements": ["flat", "asphalt-china"], "duration_s": DURATION,
                             "events": ["none", BUMP, [BUMP, DIP]]}, "test")
    labels = [t["case"] for t in m.tasks()]
    # the level runway without an event is not a case: 2 event sets on flat, 3 on asphalt
    asphalt = "taxi 60 km/h, taxi mass, asphalt-china seed 1"
    assert labels == [asphalt, f"{asphalt}, {BUMP}", f"{asphalt}, {BUMP} + {DIP}",
                      f"taxi 60 km/h, taxi mass, flat, {BUMP}", f"taxi 60 km/h, taxi mass, flat, {BUMP} + {DIP}"]
    res = ev.run_envelope(m, tmp_path / "c.jsonl")
    ac = load_aircraft("b737-800", "taxi")
    sc = scenarios.taxi(60 * KMH, DURATION, ac=ac).with_lead_in()
    flat = excitation.flat(ac, sc.distance + sc.run_out_distance, lead_in_m=sc.lead_in_distance)
    rough = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance + sc.run_out_distance, seed=1,
                                   lead_in_m=sc.lead_in_distance)
    for rec, (base, specs) in zip(res.records, [(rough, []), (rough, [BUMP]), (rough, [BUMP, DIP]), (flat, [BUMP]),
                                                (flat, [BUMP, DIP])]):
        run = simulate.run(ac, sc, excitation.with_events(base, [parse_event(s) for s in specs]), engine="fast")
        sel = (run.t >= 0) & (run.t <= DURATION + 1e-9)
        for name, series in (("load_n", "tyre_force_n"), ("load_l", "tyre_force_l"), ("PSA", "PSA")):
            x = run.series[series][sel]
            assert rec["extremes"][name]["max"] == x.max() and rec["extremes"][name]["min"] == x.min()
    # the nose meets the bump at station 100 m, 6 s after t = 0 at 60 km/h: its largest load is after that
    assert res.records[3]["extremes"]["load_n"]["t_max"] > 100 / (60 * KMH)
    # the left-track step down (reached by the left main at the end) changes the left main's load alone
    with_dip, without = res.records[4]["extremes"], res.records[3]["extremes"]
    assert with_dip["load_l"] != without["load_l"] and with_dip["load_r"] == without["load_r"]


@pytest.mark.parametrize("raw, message", [
    ({"events": ["1-cosine:height=0.03,length=10"]}, r"test: key 'events'.*at"),
    ({"events": [3]}, r"key 'events': expected a list whose entries are \"none\", an event spec"),
    ({"pavements": ["flat"]}, r"key 'pavements': flat is a level runway: without an event nothing excites"),
])
def test_a_bad_event_set_is_refused(raw, message):
    with pytest.raises(InputError, match=message):
        ev.Matrix.from_dict(raw, "test")


def test_an_event_beyond_the_runway_of_a_case_is_refused():
    m = ev.Matrix.from_dict({"speeds_kmh": [60], "duration_s": DURATION, "pavements": ["flat"],
                             "events": ["1-cosine:height=0.03,length=10,at=900"]}, "test")
    with pytest.raises(InputError, match=r"events '1-cosine:height=0.03,length=10,at=900': at=900 puts the event on "
                                         r"stations 900-910 m, beyond the analysed runway"):
        ev.check_matrix(m)


def test_the_profile_reading_options_reach_the_reader(tmp_path):
    """The matrix's [profile_reading] takes every reading option of run --profile: a semicolon file with the
    elevation in its third column and a missing value, read with delimiter, columns and fill, is the clean
    two-column file read plainly (the missing value linearly interpolated, as written here)."""
    x = np.arange(0.0, 50.0, 0.25)
    z = 1e-3 * np.sin(x / 3.0)
    messy = tmp_path / "messy.txt"
    rows = [f"{xi:.2f};9.99;{'' if i == 7 else f'{zi:.6f}'}" for i, (xi, zi) in enumerate(zip(x, z))]
    messy.write_text("distance;junk;elevation\n" + "\n".join(rows) + "\n")
    clean = tmp_path / "clean.csv"
    zc = np.round(z, 6)
    zc[7] = 0.5 * (float(f"{z[6]:.6f}") + float(f"{z[8]:.6f}"))
    clean.write_text("distance_m,elevation_m\n" + "\n".join(f"{xi:.2f},{zi:.9f}" for xi, zi in zip(x, zc)) + "\n")
    m = ev.Matrix.from_dict({"profiles": [str(messy)], "profile_reading": {
        "units": "m", "delimiter": ";", "columns": [0, 2], "fill": "interpolate"}}, "test")
    got = ev._read_profile(m.profiles[0], m.reading)
    want = ev._read_profile(str(clean), {"units": "m"})
    np.testing.assert_allclose(got.x, want.x, atol=1e-12)
    np.testing.assert_allclose(got.tracks, want.tracks, atol=1e-9)
    for bad, message in (({"columns": [0]}, r"'profile_reading.columns': expected the distance and 1 or 3"),
                         ({"fill": "zero"}, r"'profile_reading.fill': expected \"interpolate\""),
                         ({"despike": "yes"}, r"'profile_reading.despike': expected true or false")):
        with pytest.raises(ev.MatrixError, match=message):
            ev.Matrix.from_dict({"profiles": [str(messy)], "profile_reading": bad}, "test")


def test_the_matrix_aircraft_is_loaded_once_and_carried_by_the_tasks(monkeypatch):
    """The aircraft the matrix names is read once, when the tasks are made; a case's inputs come from the
    task's object at the case's mass case (the loader fails if a case reads the file)."""
    import psd_reference.aircraft as A

    m = ev.Matrix.from_dict({"speeds_kmh": [60], "mass_cases": ["taxi", "landing"], "duration_s": DURATION}, "test")
    reads = []
    real = A.load_aircraft
    monkeypatch.setattr(A, "load_aircraft", lambda *a, **k: reads.append(a) or real(*a, **k))
    tasks = m.tasks()
    assert len(reads) == 1 and len(tasks) == 2 and all(t["aircraft"] is tasks[0]["aircraft"] for t in tasks)
    monkeypatch.setattr(A, "load_aircraft", lambda *a, **k: pytest.fail("a case read the aircraft file"))
    cache = {}
    for t in tasks:
        ac, _, _ = ev._case_inputs(t["spec"], t["settings"], cache, t["aircraft"])
        assert ac == real("b737-800", t["spec"]["mass_case"])
