"""pytest plugin of bench/bench_suite.py: the CPU time of every test, in whichever process runs it.

Loaded with ``-p suite_cpu`` (bench/ on the path; xdist passes it to its workers). For each test it records
the user + system CPU time [s] of its setup, call and teardown: this process's own (threads included:
numba's parallel loops) plus that of the child processes it waited for (subprocess commands and their pool
workers). CPU time, unlike wall time, does not grow with the load other jobs put on the shared machine.
Each process appends JSON lines {"nodeid", "worker", "cpu_s", "wall_s"} to a file in the folder named by
the environment variable TAXISIM_SUITE_CPU_DIR, and one {"worker", "start_cpu_s"} line with the CPU spent
before its first test (imports, collection).
"""
from __future__ import annotations

import json
import os
import resource
import time
from pathlib import Path

import pytest


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _out():
    folder = os.environ.get("TAXISIM_SUITE_CPU_DIR")
    if not folder:
        return None
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    return worker, Path(folder) / f"{worker}-{os.getpid()}.jsonl"


_started = {"first": True}


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    target = _out()
    if target is None:
        yield
        return
    worker, path = target
    c0, t0 = _cpu(), time.perf_counter()
    if _started["first"]:
        _started["first"] = False
        with open(path, "a") as fh:
            fh.write(json.dumps({"worker": worker, "start_cpu_s": c0}) + "\n")
    yield
    with open(path, "a") as fh:
        fh.write(json.dumps({"nodeid": item.nodeid.split("@")[0], "worker": worker, "cpu_s": _cpu() - c0,
                             "wall_s": time.perf_counter() - t0}) + "\n")
