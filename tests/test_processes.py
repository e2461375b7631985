"""Worker processes that end with their command, and SIGTERM as an exception (psd_reference/processes.py).

The command-level behaviour (real signals to a real taxisim, every process gone) is tested in
tests/test_cli_signals.py; here the pieces, each against what the process table and the signal state say.
"""
from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from psd_reference import processes as P
from tests.signalled import process, running

#: a bound for "at once" on a loaded machine (ten times the 2 s target of SPEC section 14)
BOUND_S = 20.0
FORK = multiprocessing.get_context("fork")

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists() or sys.platform != "linux",
                                reason="reads the process table from /proc; PR_SET_PDEATHSIG is Linux's")


def signal_state(_):
    """In a worker: its SIGINT and SIGTERM dispositions and whether either is blocked."""
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    return (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM),
            bool({signal.SIGINT, signal.SIGTERM} & set(blocked)))


def sleep_then_report(args):
    folder, seconds = args
    Path(folder, f"started-{os.getpid()}").write_text("")
    time.sleep(seconds)
    return os.getpid()


def test_workers_ignore_sigint_and_take_sigterm_at_its_default():
    """Even forked from a process whose SIGTERM raises (handle_signals): the main process decides."""
    with P.handle_signals(), P.worker_pool(2, mp_context=FORK) as pool:
        assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
        states = list(P.map_in_pool(pool, signal_state, range(2)))
    assert states == [(signal.SIG_IGN, signal.SIG_DFL, False)] * 2


def test_leaving_the_block_early_kills_the_workers_instead_of_waiting(tmp_path):
    with pytest.raises(KeyboardInterrupt), P.worker_pool(2, mp_context=FORK) as pool:
        futures = [P.submit(pool, sleep_then_report, (str(tmp_path), 60.0)) for _ in range(2)]
        while len(list(tmp_path.glob("started-*"))) < 2:
            time.sleep(0.02)
        workers = {process(int(p.name.split("-")[1])) for p in tmp_path.glob("started-*")}
        assert len(running(workers)) == 2
        t0 = time.perf_counter()
        raise KeyboardInterrupt
    assert time.perf_counter() - t0 < BOUND_S  # the tasks would have slept 60 s
    assert not running(workers)
    assert all(f.done() for f in futures)


def _square_pid(x):
    return x * x, os.getpid()


def test_pool_map_is_the_ordered_map_over_one_pool():
    """Issue 21: the one pool's ordered map (the PEM Monte Carlo and batch variances use it): the results
    of map(fn, ...) in order, computed in two other processes; one worker maps in this process."""
    out = list(P.pool_map(_square_pid, range(20), workers=2, mp_context="fork"))
    assert [r for r, _ in out] == [x * x for x in range(20)]
    assert os.getpid() not in {pid for _, pid in out} and len({pid for _, pid in out}) <= 2
    assert {pid for _, pid in P.pool_map(_square_pid, range(3), workers=1)} == {os.getpid()}
    assert P.start_context("spawn").get_start_method() == "spawn"
    assert P.start_context("fork").get_start_method() == "fork"
    assert P.start_context(FORK) is FORK and P.start_context(None) is None
    with pytest.raises(ValueError, match="unknown start method 'threads'"):
        P.start_context("threads")
    assert not P.in_worker()
    assert list(P.pool_map(_in_worker, range(2), workers=2, mp_context="fork")) == [True, True]


def _in_worker(_):
    return P.in_worker()


def test_a_worker_dies_with_its_parent(tmp_path):
    """SIGKILL of the main process (no clean-up can run): the kernel ends its workers (PR_SET_PDEATHSIG)."""
    script = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(Path(__file__).resolve().parents[1])!r})
        from psd_reference import processes as P
        from tests.test_processes import sleep_then_report
        pool = P.new_pool(1)
        P.submit(pool, sleep_then_report, ({str(tmp_path)!r}, 60.0))
        time.sleep(120)
    """)
    parent = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob("started-*")) and time.monotonic() < deadline:
            time.sleep(0.02)
        (started,) = tmp_path.glob("started-*")
        worker = {process(int(started.name.split("-")[1]))}
        assert running(worker)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=BOUND_S)
        deadline = time.monotonic() + BOUND_S
        while running(worker) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert not running(worker)
    finally:  # nothing left on the shared machine if the test fails (an orphan keeps its group)
        with contextlib.suppress(OSError):
            os.killpg(parent.pid, signal.SIGKILL)


def test_sigterm_raises_terminated_and_the_handler_is_restored():
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(P.Terminated) as info, P.handle_signals():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler raises here, at once
    assert P.exit_status(info.value) == 143 and P.interrupt_text(info.value) == "terminated (SIGTERM)"
    assert isinstance(info.value, KeyboardInterrupt)  # every Ctrl-C clean-up runs for it too
    assert P.exit_status(KeyboardInterrupt()) == 130 and P.interrupt_text(KeyboardInterrupt()) == "interrupted"
    assert signal.getsignal(signal.SIGTERM) == before


def test_an_ignored_sigterm_stays_ignored():
    before = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with P.handle_signals():
            assert signal.getsignal(signal.SIGTERM) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, before)


def test_an_error_raised_after_a_signal_is_the_interrupt():
    """As Exudyn's import does: it catches the KeyboardInterrupt and raises ImportError."""
    def library_import():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            raise ImportError("could not import its compiled module") from None

    with pytest.raises(KeyboardInterrupt), P.handle_signals(), P.interrupt_wins():
        library_import()
    # without a signal, the error stands
    with pytest.raises(ImportError, match="compiled module"), P.handle_signals(), P.interrupt_wins():
        raise ImportError("could not import its compiled module")


class _SignalledWhileCollected:
    """An object whose finaliser receives SIGTERM: the interrupt is raised inside ``__del__``, where Python
    can only report it as unraisable ("Exception ignored in ...") and go on (as in a weakref callback of
    the import machinery, seen in CI: the command then ran to its end)."""

    def __del__(self):
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(1000):  # the handler runs at one of these bytecode boundaries, inside __del__
            pass


def test_an_interrupt_python_swallows_is_delivered_again(capsys):
    before = sys.unraisablehook
    with pytest.raises(P.Terminated), P.handle_signals():
        obj = _SignalledWhileCollected()
        del obj  # the signal arrives inside __del__ and is swallowed there
        t0 = time.monotonic()
        while time.monotonic() - t0 < 5:  # the command goes on: the signal must come back within it
            time.sleep(0.01)
    assert time.monotonic() - t0 < 1.0
    assert "Exception ignored" not in capsys.readouterr().err  # nothing printed for the swallowed one
    assert sys.unraisablehook is before  # outside the block, unraisable exceptions go where they went
