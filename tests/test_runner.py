"""Tests of the one task runner under the studies (issue 10): order, workers, failures, interrupts.

The task functions are module level, so that worker processes can import them; side effects that must be
counted across processes are files in tmp_path.
"""
import os
import signal
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from mbs.studies import validation
from mbs.studies.runner import run_tasks

DELAYS_S = (0.2, 0.0, 0.1, 0.05, 0.0, 0.15)  # task i sleeps DELAYS_S[i % 6]: finishes out of order


def square_later(task):
    time.sleep(DELAYS_S[task % len(DELAYS_S)])
    return {"task": task, "square": task * task, "pid": os.getpid()}


def draws(seed):
    return np.random.default_rng(seed).normal(size=3).tolist()


def touch_then_maybe_fail(task):
    """Marks its start and its end with files; task 0 fails as soon as task 1 runs (at most 30 s on), task 1
    outlives the failure (waiting for task 1's start makes the test independent of how fast the pool starts
    its second worker on a loaded machine)."""
    folder, i = Path(task[0]), task[1]
    (folder / f"started-{i}").touch()
    if i == 0:
        t_end = time.monotonic() + 30.0
        while not (folder / "started-1").exists() and time.monotonic() < t_end:
            time.sleep(0.01)
        (folder / "failed-0").touch()
        raise RuntimeError("task 0 failed on purpose")
    if i == 1:  # still running when the failure is seen: it must be let finish
        while not (folder / "failed-0").exists():
            time.sleep(0.01)
        time.sleep(0.2)
    (folder / f"done-{i}").touch()
    return i


def fail_at_two(task):
    folder, i = Path(task[0]), task[1]
    (folder / f"started-{i}").touch()
    if i == 2:
        raise RuntimeError("task 2 failed on purpose")
    return i


def sleep_for(task):
    folder, i, seconds = Path(task[0]), task[1], task[2]
    (folder / f"started-{i}").touch()
    time.sleep(seconds)
    return i


def started(folder):
    return sorted(int(p.name.split("-")[1]) for p in Path(folder).glob("started-*"))


def test_results_in_task_order_whatever_the_finishing_order():
    finish_order = []
    out = run_tasks(square_later, range(6), workers=2, on_result=lambda t, r: finish_order.append(t))
    assert [r["square"] for r in out] == [i * i for i in range(6)]
    assert sorted(finish_order) == list(range(6)) and finish_order != list(range(6))


def test_one_and_two_workers_give_equal_results():
    seeds = list(range(10, 20))
    one = run_tasks(draws, seeds, workers=1)
    assert one == run_tasks(draws, seeds, workers=2) == [draws(s) for s in seeds]
    assert run_tasks(draws, [], workers=2) == []


def test_on_result_and_progress_once_per_task_in_this_process():
    seen, ticks = [], []
    out = run_tasks(square_later, range(6), workers=2, progress=ticks.append,
                    on_result=lambda task, res: seen.append((os.getpid(), task, res)))
    assert sorted(t for _, t, _ in seen) == list(range(6)) and ticks == [1] * 6
    assert {pid for pid, _, _ in seen} == {os.getpid()}
    assert all(res == out[task] for _, task, res in seen)
    assert os.getpid() not in {r["pid"] for r in out}  # the tasks themselves ran in the worker processes


def test_first_failure_is_reraised_and_nothing_new_starts(tmp_path):
    serial, pooled = tmp_path / "serial", tmp_path / "pooled"
    serial.mkdir()
    pooled.mkdir()
    with pytest.raises(RuntimeError, match="task 2 failed on purpose"):
        run_tasks(fail_at_two, [(str(serial), i) for i in range(8)])
    assert started(serial) == [0, 1, 2]
    got = []
    with pytest.raises(RuntimeError, match="task 0 failed on purpose"):
        run_tasks(touch_then_maybe_fail, [(str(pooled), i) for i in range(8)], workers=2,
                  on_result=lambda task, res: got.append(res))
    assert started(pooled) == [0, 1]  # 2 workers: tasks 0 and 1 ran, none was started after the failure
    assert (pooled / "done-1").exists() and got == [1]  # the running one finished and was reported


def test_a_thread_pool_passed_as_executor(tmp_path):
    with ThreadPoolExecutor(3) as pool:
        out = run_tasks(square_later, range(6), executor=pool)
        assert [r["square"] for r in out] == [i * i for i in range(6)]
        assert {r["pid"] for r in out} == {os.getpid()}
        assert pool.submit(draws, 1).result() == draws(1)  # not shut down by the runner
        with pytest.raises(RuntimeError, match="task 2 failed on purpose"):
            run_tasks(fail_at_two, [(str(tmp_path), i) for i in range(5)], executor=pool)


def test_ctrl_c_cancels_pending_tasks_and_returns_at_once(tmp_path):
    """SIGINT while the runner waits on 2 workers busy for 2 s: re-raised well before they finish."""
    tasks = [(str(tmp_path), i, 2.0) for i in range(6)]
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    t0 = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            run_tasks(sleep_for, tasks, workers=2)
    finally:
        timer.cancel()
    assert time.perf_counter() - t0 < 1.5
    time.sleep(0.1)
    assert started(tmp_path) == [0, 1]  # the pending ones were never started


def test_workers_must_be_positive():
    with pytest.raises(ValueError, match="workers must be at least 1, got 0"):
        run_tasks(draws, [1], workers=0)


# ------------------------------------------------------------------------- the studies on the runner
def cheap_linear(pavement, speed_kmh, coherence, duration, seeds, aircraft, engine, agreement_s=None):
    return {"pavement": pavement, "speed_kmh": speed_kmh, "value": draws(int(speed_kmh) + sum(seeds)),
            "responses": {}}


def cheap_nonlinear(scale, speed_kmh, duration, seeds, pavement, aircraft, engine, agreement_s=None):
    time.sleep(0.05 if scale == 0.25 else 0.0)  # the first condition finishes last
    return {"roughness_scale": scale, "speed_kmh": speed_kmh, "rms_ratio": {"CGA": 1.0 + 0.01 * scale}}


def cheap_mean_stroke_check(res, aircraft=None):
    return {"roughness_scale": res["roughness_scale"], "passed": True}


def test_validation_plan_is_independent_of_workers(monkeypatch):
    """run_plan's forked workers inherit the stand-ins for the Exudyn conditions."""
    monkeypatch.setattr(validation, "linear_condition", cheap_linear)
    monkeypatch.setattr(validation, "nonlinear_condition", cheap_nonlinear)
    monkeypatch.setattr(validation, "mean_stroke_check", cheap_mean_stroke_check)
    ticks = []
    one = validation.run_plan(validation.QUICK_PLAN, workers=1)
    two = validation.run_plan(validation.QUICK_PLAN, workers=2, progress=ticks.append)
    assert one == two and len(ticks) == len(validation.QUICK_PLAN.linear) + len(validation.QUICK_PLAN.nonlinear)
    assert [r["roughness_scale"] for r in two["nonlinear"]] == list(validation.SCALES)


def test_ensemble_on_two_workers_equals_serial_and_advances_the_progress_iterable():
    from mbs.studies.ensemble import run_ensemble
    from profiles.psd_models import get_preset
    from psd_reference.aircraft import load_aircraft
    from psd_reference.nonstationary import roll, scenario_aircraft
    LANDING = roll("landing", load_aircraft())

    ac, road = scenario_aircraft(LANDING, load_aircraft()), get_preset("asphalt-china")
    seen = []

    def progress(seeds):
        for s in seeds:
            seen.append(s)
            yield s

    serial = run_ensemble(ac, road, LANDING, [1, 2], engine="reference", pred_ds=10.0, progress=progress)
    pooled = run_ensemble(ac, road, LANDING, [1, 2], engine="reference", pred_ds=10.0, workers=2)
    assert seen == [1, 2]
    for k in serial.window_variance:
        np.testing.assert_array_equal(serial.window_variance[k], pooled.window_variance[k])
