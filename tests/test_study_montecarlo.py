"""Tests of the nonlinear Monte Carlo machinery: tasks, executors, append-as-finished and resume.

The machinery is exercised with cheap per-sample functions defined here (module level, so worker
processes can import them); the Exudyn run itself is tested in the slow test at the end.
"""
import json
import multiprocessing

import numpy as np
import pytest

from mbs.studies import montecarlo as nl
from psd_reference.montecarlo import DEFAULT_COV, RESPONSES

Z999 = 3.2905  # two-sided 99.9 % normal quantile


def cheap_run(task):
    """A deterministic stand-in for a time-domain run: a function of the task's inputs only."""
    f = task["factors"]
    noise = np.random.default_rng(task["profile_seed"]).normal(size=4)
    base = f.get("Ms", 1.0) ** -2 * f.get("kn", 1.0) * f.get("Cmain", 1.0) ** 0.5
    return {"variance": {k: float(base * (1 + 0.01 * noise[i])) for i, k in enumerate(RESPONSES)}}


def power_run(task):
    """variance = factor^2 of the case's own group: a closed form."""
    (f,) = task["factors"].values()
    return {"variance": {k: f**2 for k in RESPONSES}}


def failing_run(task):
    if task["index"] == 5 and task["case"] == "kn":
        raise RuntimeError("solver blew up on purpose")
    return cheap_run(task)


def study(**kw):
    return nl.NonlinearStudy(**{"samples": 8, "seed": 3, "cases": ("Ms", "kn", "all", "profile"), **kw})


def test_tasks_depend_only_on_seed_case_and_index():
    s = study()
    t = s.task("kn", 4)
    assert set(t["factors"]) == {"kn"}
    assert t == nl.NonlinearStudy(samples=50, seed=3, cases=("kn",)).task("kn", 4)
    assert s.task("kn", 4) != s.task("kn", 5)
    assert set(s.task("all", 0)["factors"]) == set(nl.STRUCTURAL_GROUPS)
    assert s.task("profile", 0)["factors"] == {}
    # fixed profile: one seed for the structural cases; the profile case varies it
    assert s.task("Ms", 0)["profile_seed"] == s.task("kn", 7)["profile_seed"] == s.fixed_profile_seed()
    assert s.task("profile", 0)["profile_seed"] != s.task("profile", 1)["profile_seed"]
    per = study(profile="per-sample")
    assert per.task("Ms", 0)["profile_seed"] != per.task("Ms", 1)["profile_seed"]


def test_results_do_not_depend_on_workers_and_lines_are_appended(tmp_path):
    s = study()
    one = nl.run_nonlinear_study(s, cheap_run, tmp_path / "a.jsonl", workers=1)
    two = nl.run_nonlinear_study(s, cheap_run, tmp_path / "b.jsonl", workers=2)
    np.testing.assert_array_equal(one.variance, two.variance)
    assert one.cov_table() == two.cov_table()
    lines = (tmp_path / "b.jsonl").read_text().splitlines()
    assert json.loads(lines[0])["header"] == s.header()
    assert len(lines) == 1 + len(s.cases) * s.samples
    keys = [(json.loads(x)["case"], json.loads(x)["index"]) for x in lines[1:]]
    assert len(set(keys)) == len(keys)


def test_interrupted_and_resumed_study_equals_an_uninterrupted_one(tmp_path):
    s = study()
    full = nl.run_nonlinear_study(s, cheap_run, tmp_path / "full.jsonl")
    path = tmp_path / "resumed.jsonl"
    with pytest.raises(RuntimeError, match="on purpose"):
        nl.run_nonlinear_study(s, failing_run, path, workers=2)
    partial = nl.read_results(path, s)
    assert 0 < len(partial) < len(s.cases) * s.samples
    assert ("kn", 5) not in partial
    calls = []
    resumed = nl.run_nonlinear_study(s, cheap_run, path, workers=2, progress=calls.append)
    np.testing.assert_array_equal(resumed.variance, full.variance)
    assert [r["factors"] for r in resumed.records] == [r["factors"] for r in full.records]
    assert sum(calls) == len(s.cases) * s.samples  # the finished ones once, then one per new sample
    assert len(path.read_text().splitlines()) == 1 + len(s.cases) * s.samples


class Stop(Exception):
    pass


def test_interrupt_in_this_process_and_a_torn_last_line(tmp_path):
    s = study()
    full = nl.run_nonlinear_study(s, cheap_run, tmp_path / "full.jsonl")
    path = tmp_path / "r.jsonl"
    count = []

    def stop_after_ten(k):
        count.append(k)
        if sum(count) == 10:
            raise Stop  # like Ctrl-C between two samples

    with pytest.raises(Stop):
        nl.run_nonlinear_study(s, cheap_run, path, progress=stop_after_ten)
    with open(path, "a") as fh:  # a crash in the middle of writing the 11th line
        fh.write('{"case": "kn", "index": 2, "varia')
    assert len(nl.read_results(path, s)) == 10
    resumed = nl.run_nonlinear_study(s, cheap_run, path)
    np.testing.assert_array_equal(resumed.variance, full.variance)
    assert path.read_text().count('"index": 2,') == len(s.cases)


def test_a_file_of_another_study_or_damaged_in_the_middle_is_refused(tmp_path):
    path = tmp_path / "x.jsonl"
    nl.run_nonlinear_study(study(), cheap_run, path)
    with pytest.raises(nl.StudyMismatch, match="another study"):
        nl.run_nonlinear_study(study(seed=4), cheap_run, path)
    lines = path.read_text().splitlines()
    lines[3] = lines[3][:-5]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(nl.ResultsFileError, match=r"x\.jsonl: line 4 is damaged"):
        nl.read_results(path, study())
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], lines[1], lines[1]]) + "\n")
    with pytest.raises(nl.ResultsFileError, match=r"x\.jsonl: line 3: sample \('Ms', 0\) is written twice "
                                                  r"\(first on line 2\)"):
        nl.read_results(path, study())
    path.write_text("\n".join([lines[0], '{"variance": 1}', lines[1]]) + "\n")
    with pytest.raises(nl.ResultsFileError, match=r"x\.jsonl: line 2 is not a sample record"):
        nl.read_results(path, study())
    (tmp_path / "y.jsonl").write_text('{"case": "Ms"}\n')
    with pytest.raises(nl.StudyMismatch, match="header"):
        nl.read_results(tmp_path / "y.jsonl")


def test_closed_form_through_the_machinery(tmp_path):
    """variance = f^2 with f = 1 + 0.05 z, z ~ N(0, 1) truncated at 4: CoV within 3.29 standard errors.

    CoV of f^2: E f^2 = 1 + c^2 s2, E f^4 = 1 + 6 c^2 s2 + c^4 s4 with s2, s4 the truncated normal's
    second and fourth moments (the odd moments vanish); standard error by the delta method.
    """
    n = 400
    s = nl.NonlinearStudy(samples=n, seed=1, cases=("Ip",))
    r = nl.run_nonlinear_study(s, power_run, tmp_path / "p.jsonl")
    from scipy.special import ndtr
    phi4 = np.exp(-8.0) / np.sqrt(2 * np.pi)
    mass = 2 * ndtr(4.0) - 1
    s2 = 1 - 2 * 4 * phi4 / mass
    s4 = 3 - (6 * 4 + 2 * 4**3) * phi4 / mass
    s6 = 5 * s4 - 2 * 4**5 * phi4 / mass
    s8 = 7 * s6 - 2 * 4**7 * phi4 / mass
    c = DEFAULT_COV
    raw = [1 + c**2 * s2, 1 + 6 * c**2 * s2 + c**4 * s4,
           1 + 15 * c**2 * s2 + 15 * c**4 * s4 + c**6 * s6,
           1 + 28 * c**2 * s2 + 70 * c**4 * s4 + 28 * c**6 * s6 + c**8 * s8]
    m1, m2, m3, m4 = raw
    var = m2 - m1**2
    mu3 = m3 - 3 * m1 * m2 + 2 * m1**3
    mu4 = m4 - 4 * m1 * m3 + 6 * m1**2 * m2 - 3 * m1**4
    se = np.sqrt(((mu4 - var**2) / (4 * var * m1**2) - mu3 / m1**3 + var**2 / m1**4) / n)
    assert np.all(np.abs(r.cov[0] - np.sqrt(var) / m1) < Z999 * se)


def test_study_errors():
    with pytest.raises(ValueError, match="at least 2 samples"):
        nl.NonlinearStudy(samples=1)
    with pytest.raises(ValueError, match="unknown Monte Carlo case"):
        nl.NonlinearStudy(samples=3, cases=("Mass",))
    with pytest.raises(ValueError, match="unknown profile mode"):
        nl.NonlinearStudy(samples=3, profile="random")
    with pytest.raises(ValueError, match=r"0.5 is too large .* 4 sigma: factors 1 \+ cov z reach -1 <= 0"):
        nl.NonlinearStudy(samples=3, cov=0.5)
    with pytest.raises(ValueError, match="must be < 0.1"):
        nl.NonlinearStudy(samples=3, cov=0.2, truncation=10.0)
    with pytest.raises(ValueError, match="seed must be an integer >= 0, got -1"):
        nl.NonlinearStudy(samples=3, seed=-1)
    with pytest.raises(ValueError, match="not finished"):
        nl.collect(study(), {})


def test_a_solver_failure_names_the_sample_and_survives_pickling(monkeypatch):
    import pickle

    from mbs import simulate

    def diverge(*args, **kwargs):
        raise simulate.SimulationError("the state stopped being finite at t = 1.2 s", 1.2)

    monkeypatch.setattr(simulate, "run", diverge)
    task = nl.NonlinearStudy(samples=2, cases=("Cn",), run={"duration_s": 12.5}).task("Cn", 1)
    with pytest.raises(nl.SampleFailure, match=r"sample 1 of case 'Cn': the state stopped being finite") as info:
        nl.run_sample(task)
    back = pickle.loads(pickle.dumps(info.value))  # as it comes back from a worker process
    assert (back.case, back.index, str(back)) == ("Cn", 1, str(info.value))


def test_dask_executor_gives_the_same_table(tmp_path):
    import distributed  # the test extra installs it: a missing one must fail, not skip
    s = study(samples=4)
    ref = nl.run_nonlinear_study(s, cheap_run, tmp_path / "ref.jsonl")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        out = nl.run_nonlinear_study(s, cheap_run, tmp_path / "dask.jsonl", executor=client.get_executor())
    np.testing.assert_array_equal(out.variance, ref.variance)


def test_fork_context_is_accepted(tmp_path):
    s = study(samples=3, cases=("Ms",))
    r = nl.run_nonlinear_study(s, cheap_run, tmp_path / "f.jsonl", workers=2,
                               mp_context=multiprocessing.get_context("fork"))
    assert r.variance.shape == (1, 3, 4)


# ------------------------------------------------------------------------------------- the Exudyn run
SHORT_RUN = {**nl.DEFAULT_RUN, "duration_s": 12.0}  # 2 s of statistics after the 10 s lead-in: a smoke run


def test_factors_scale_parameters_and_the_nonlinear_laws():
    from mbs.gear import gear_laws
    from psd_reference.aircraft import load_aircraft
    ac = load_aircraft()
    f = {"Kmain": 1.1, "Cn": 0.9, "Ms": 1.02}
    ac2 = nl.apply_factors(ac, f)
    assert (ac2.Kr, ac2.Kl, ac2.Cn, ac2.Ms, ac2.Kn) == (ac.Kr * 1.1, ac.Kl * 1.1, ac.Cn * 0.9, ac.Ms * 1.02, ac.Kn)
    base, laws = gear_laws(ac), nl.scaled_gear_laws(ac, f)
    assert laws[1].k1 == base[1].k1 * 1.1 and laws[2].k3 == base[2].k3 * 1.1 and laws[1].Cc == base[1].Cc
    assert laws[0].Cc == base[0].Cc * 0.9 and laws[0].Ce == base[0].Ce * 0.9 and laws[0].k1 == base[0].k1


def test_run_sample_is_a_real_deterministic_run():
    s = nl.NonlinearStudy(samples=2, seed=0, cases=("Cn",), run=SHORT_RUN)
    a = nl.run_sample(s.task("Cn", 0))
    assert a == {**nl.run_sample(s.task("Cn", 0)), "solve_s": a["solve_s"]}
    assert set(a["variance"]) == set(RESPONSES)
    assert all(np.isfinite(v) and v > 0 for v in a["variance"].values())
    b = nl.run_sample(s.task("Cn", 1))  # another damping draw, the same profile: a different response
    assert b["variance"]["NGDLC"] != a["variance"]["NGDLC"]
    # the second statistic (issue 25): the band-passed record's rms (on this 2 s record far from the Welch
    # estimate, which cannot resolve 0.1 Hz); not the full record's standard deviation, which NGDLC's
    # content above 30 Hz makes larger (SPEC section 11: about 3 times)
    assert set(a["rms_bandpassed"]) == set(RESPONSES) and set(nl.SAMPLE_STATISTICS) >= {"variance", "rms_bandpassed"}
    assert all(np.isfinite(v) and v > 0 for v in a["rms_bandpassed"].values())
    assert a["rms_full"]["NGDLC"] > 1.3 * a["rms_bandpassed"]["NGDLC"]


@pytest.mark.slow
def test_exudyn_study_resumed_on_two_workers_equals_one_worker(tmp_path):
    s = nl.NonlinearStudy(samples=3, seed=2, cases=("Ms", "profile"), run=SHORT_RUN)
    one = nl.run_nonlinear_study(s, nl.run_sample, tmp_path / "one.jsonl", workers=1)
    path = tmp_path / "two.jsonl"
    seen = []

    def stop_after_two(k):
        seen.append(k)
        if sum(seen) == 2:
            raise Stop

    with pytest.raises(Stop):
        nl.run_nonlinear_study(s, nl.run_sample, path, workers=2, progress=stop_after_two)
    two = nl.run_nonlinear_study(s, nl.run_sample, path, workers=2)
    np.testing.assert_array_equal(one.variance, two.variance)
    assert len(path.read_text().splitlines()) == 1 + 6


def test_fast_batch_equals_single_fast_runs_and_agrees_with_exudyn():
    """run_sample_batch (one compiled call) gives run_sample's fast-engine results; both agree with Exudyn."""
    base = {**nl.DEFAULT_RUN, "duration_s": 12.5}
    s = nl.NonlinearStudy(samples=3, seed=5, cases=("Cn",), run={**base, "engine": "fast"})
    tasks = s.tasks()
    batch = nl.run_sample_batch(tasks)
    for task, out in zip(tasks, batch):
        one = nl.run_sample(task)
        for k in ("variance", "rms", "rms_full", "peak"):
            for r in one[k]:
                assert out[k][r] == pytest.approx(one[k][r], rel=1e-12), (k, r)
        exu = nl.run_sample({**task, "run": {**task["run"], "engine": "exudyn"}})
        for r in exu["rms"]:  # SPEC section 12: 0.1 % on the time histories, so on their rms too
            assert out["rms"][r] == pytest.approx(exu["rms"][r], rel=1e-3), r
    assert batch[0]["variance"] != batch[1]["variance"]  # the damping draws differ


def test_batched_study_equals_the_unbatched_one(tmp_path):
    s = nl.NonlinearStudy(samples=3, seed=2, cases=("Kn",), run={**nl.DEFAULT_RUN, "duration_s": 12.5})
    one = nl.run_nonlinear_study(s, nl.run_sample, tmp_path / "one.jsonl")
    two = nl.run_nonlinear_study(s, nl.run_sample, tmp_path / "two.jsonl", batch_fn=nl.run_sample_batch,
                                 batch_size=2)
    np.testing.assert_allclose(two.variance, one.variance, rtol=1e-12)


@pytest.mark.slow
def test_per_sample_linearisation_follows_the_nonlinear_study_of_the_nose_damper(tmp_path, capsys):
    """Issue 25: the nonlinear Monte Carlo of Cn (50 fast-engine runs of 70 s on one fixed profile, the
    study's own draws) against the PEM on the same draws. Re-linearising each sample (SPEC section 7)
    predicts the CoVs of the responses the nose damper moves (PSA, NGDLC, S8) within 10 % (the issue's
    target); the fixed linearisation (Table 2's C scaled) overestimates them by more than 25 % (measured
    +62 % / +56 %), so the test can fail. Deterministic: fixed seeds, fixed profile, paired draws. Measured
    (this study): nonlinear PSA 0.0320, NGDLC 0.0273; per-sample 0.0348, 0.0285; fixed 0.0520, 0.0427."""
    import time

    study = nl.NonlinearStudy(samples=50, seed=0, cases=("Cn",), run={**nl.DEFAULT_RUN})
    t0 = time.perf_counter()
    res = nl.run_nonlinear_study(study, nl.run_sample, tmp_path / "s.jsonl", batch_fn=nl.run_sample_batch)
    t_nl = time.perf_counter() - t0
    beside = nl.pem_beside(res)
    with capsys.disabled():
        print(f"\nnonlinear Cn study {t_nl:.1f} s; PEM on the same draws: "
              + ", ".join(f"{lin} {b.elapsed_s:.2f} s" for lin, b in beside.items()))
    nt = res.cov_table()["Cn"]
    for r in ("PSA", "NGDLC"):
        per = beside["per-sample"].cov_table()["Cn"][r]
        fixed = beside["fixed"].cov_table()["Cn"][r]
        with capsys.disabled():
            print(f"  {r}: nonlinear {nt[r]:.4f}, per-sample {per:.4f} ({per / nt[r] - 1:+.1%}), "
                  f"fixed {fixed:.4f} ({fixed / nt[r] - 1:+.1%})")
        assert abs(per / nt[r] - 1) <= 0.10, (r, per, nt[r])
        assert fixed / nt[r] - 1 > 0.25, (r, fixed, nt[r])


def test_the_study_aircraft_travels_in_the_tasks_and_no_worker_reads_a_file(monkeypatch):
    """One convention (docs/ARCHITECTURE.md): the study takes a loaded Aircraft; each task carries it; a
    sample's inputs come from that object at the run's mass case, with no file read (the loader is made to
    fail here); the results file names it as before (the built-in's name)."""
    from pathlib import Path

    import psd_reference.aircraft as A

    toy = A.load_aircraft(Path(__file__).parent / "data" / "toy-aircraft.toml", "taxi")
    s = nl.NonlinearStudy(samples=2, seed=1, cases=("Ms",), run={**nl.DEFAULT_RUN, "mass_case": "landing",
                                                                 "duration_s": 12.0}, aircraft=toy)
    task = s.task("Ms", 0)
    assert task["aircraft"] is toy
    monkeypatch.setattr(A, "load_aircraft", lambda *a, **k: pytest.fail("a sample read the aircraft file"))
    _, ac, _, _, _ = nl._sample_inputs(task)
    assert ac.Ms == pytest.approx(toy.mass_cases["landing"] * task["factors"]["Ms"], rel=1e-15)
    assert ac.a == toy.a and ac.source == toy.source
    assert s.header()["run"]["aircraft"] == toy.source
    monkeypatch.undo()
    assert nl.NonlinearStudy(samples=2).header()["run"]["aircraft"] == "b737-800"
    with pytest.raises(TypeError, match="a study takes a loaded Aircraft"):
        nl.NonlinearStudy(samples=2, aircraft="b737-800")
    with pytest.raises(nl.InputError, match=r"run\['aircraft'\]"):
        nl.NonlinearStudy(samples=2, run={"aircraft": "b737-800"})
