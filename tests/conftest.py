"""Shared test fixtures."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

from mbs.cli import main


@pytest.fixture
def cli(capsys):
    """Run ``taxisim ARGV...``; returns (exit status, stdout, stderr). Arguments are turned into strings."""
    def run(*argv):
        code = main([str(a) for a in argv])
        out = capsys.readouterr()
        return code, out.out, out.err
    return run


def folder_digest(folder) -> dict:
    """{relative path: (mode, sha256)} of every file and folder below ``folder`` (what a command may not touch)."""
    folder = Path(folder)
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(root) / name
            rel = str(p.relative_to(folder))
            digest = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
            out[rel] = (p.stat().st_mode, digest)
    return out


def assert_png(path, min_size=(400, 300)) -> None:
    """A PNG that decodes, at least ``min_size`` (width, height) pixels, and is not blank (pixel variance)."""
    from matplotlib import image

    img = image.imread(str(path))
    height, width = img.shape[:2]
    assert width >= min_size[0] and height >= min_size[1], (path, img.shape)
    assert float(img[..., :3].var()) > 1e-3, f"{path} looks blank"


# --- the parallel default run (pytest-xdist: pyproject's addopts "-n 2 --dist loadfile") ---------------------
#: tests that send real signals or bound how soon something ends: one xdist work unit, so they run one at a
#: time on one worker (never two of them together; the other worker runs an ordinary test beside them, a load
#: their bounds, ten times their targets, were set for: they passed at load 9 on the shared 2-core machine)
SIGNAL_GROUP = "signals"
SIGNAL_TESTS = (
    "tests/test_cli_signals.py::",
    "tests/test_processes.py::",
    "tests/test_cli_safety.py::test_ctrl_c_on_run_stops_the_run_and_writes_nothing",
    "tests/test_cli_safety.py::test_ctrl_c_on_studies_stops_them",
    "tests/test_runner.py::test_ctrl_c_cancels_pending_tasks_and_returns_at_once",
    "tests/test_fast_engine.py::test_progress_and_interrupt_stop_the_run",
)
#: test modules by their measured share of the suite's CPU time, largest first (bench/bench_suite.py prints
#: the per-test CPU times): the two workers take work in this order, the long pieces first and the short ones
#: filling in at the end (longest-processing-time-first). A module not listed comes after these, as collected;
#: the order changes only how fast the run is, never what runs.
COST_ORDER = (
    "test_cli_signals", "test_study_validation", "test_cli_safety", "test_reproduce", "test_cli_nonstationary",
    "test_fast_engine", "test_simulate", "test_touchdown", "test_ensemble", "test_aircraft_data",
    "test_cli_profile", "test_cli_run", "test_cli_assess", "test_assess", "test_gear_provenance",
    "test_bump_sweep", "test_cli_pem", "test_cli_run_events", "test_study_montecarlo", "test_cli_mc",
    "test_cli_startup", "test_fitting", "test_indices", "test_law_protocol", "test_cli_drop", "test_laws_oleo",
    "test_iri_astm", "test_drop", "test_cli_loads", "test_nonstationary", "test_runner", "test_spectra",
    "test_synthesis", "test_loadspectra", "test_study_survey", "test_montecarlo", "test_event_train",
)


def work_unit(nodeid: str) -> str:
    """The xdist work unit of a test: the signal group, or its module (a module's module-scoped fixtures
    are then computed once, on one worker)."""
    return SIGNAL_GROUP if nodeid.startswith(SIGNAL_TESTS) else nodeid.split("::", 1)[0]


def pytest_xdist_make_scheduler(config, log):
    """``--dist loadfile`` with the signal tests as one more unit (xdist's own ``loadgroup`` cannot be used:
    it renames items through ``item._nodeid``, which pytest 9 no longer reads). Units go out in collection
    order (``--no-loadscope-reorder``; see pytest_collection_modifyitems)."""
    if config.getvalue("dist") != "loadfile":
        return None
    from xdist.scheduler import LoadScopeScheduling

    class ModuleScheduling(LoadScopeScheduling):
        def _split_scope(self, nodeid):
            return work_unit(nodeid)

    return ModuleScheduling(config, log)


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Order the modules by COST_ORDER (a module's tests stay together and in their order)."""
    rank = {name: i for i, name in enumerate(COST_ORDER)}
    position = {}
    for i, item in enumerate(items):
        position.setdefault(item.module.__name__ if item.module else "", i)

    def key(pair):
        i, item = pair
        name = item.module.__name__ if item.module else ""
        return rank.get(name.rsplit(".", 1)[-1], len(rank)), position[name], i

    items[:] = [item for _, item in sorted(enumerate(items), key=key)]


def pytest_configure(config):
    """SIGINT at Python's default (KeyboardInterrupt) in every test process, also when the run was started
    with it ignored (a background job of a non-interactive shell ignores SIGINT, and every process it starts
    inherits that): the tests of Ctrl-C send SIGINT to themselves or to the commands they start, and a test
    of an ignored signal ignores it itself."""
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_sessionstart(session):
    """Under xdist, in the controller before the workers start: compile (or load from numba's cache) the
    fast engine's default kernels once, so that the two workers do not both compile them on a fresh install
    (twice the compile time, and two processes writing one cache index at once)."""
    config = session.config
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    from mbs import fast_engine

    for mode in (fast_engine.NONLINEAR, fast_engine.LINEAR):
        fast_engine.warm_up(lawset=fast_engine.default_lawset(mode))


@pytest.fixture(autouse=True, scope="session")
def _private_cache_dir(tmp_path_factory):
    """Disk caches (the gear-law check, psd_reference.statlin.law_check_cache_dir) in a folder of this test
    session, not the user's ~/.cache: a test never sees a result another session left (subprocesses inherit
    the variable)."""
    old = os.environ.get("TAXISIM_CACHE_DIR")
    os.environ["TAXISIM_CACHE_DIR"] = str(tmp_path_factory.mktemp("taxisim-cache"))
    yield
    if old is None:
        os.environ.pop("TAXISIM_CACHE_DIR", None)
    else:
        os.environ["TAXISIM_CACHE_DIR"] = old
