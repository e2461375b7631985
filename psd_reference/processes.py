"""Worker processes that end with their command, and SIGTERM as an exception (SPEC section 14).

SIGINT (Ctrl-C at a terminal, ``kill -INT``) and SIGTERM (``timeout``, batch schedulers, service managers,
container stops) sent to a command's main process, or to its whole process group, end every process of
the command within 2 s, leave nothing partial and keep what is resumable. The pieces:

- :func:`handle_signals` (main process): SIGTERM raises :class:`Terminated`, a ``KeyboardInterrupt``, so
  that every clean-up written for Ctrl-C (staging folders, the kept-samples message) runs for both;
  :func:`exit_status` gives 130 or 143 (128 + the signal number, the shells' convention).
- :func:`new_pool` / :func:`worker_pool`: the one process pool of taxisim (the study runner
  :func:`mbs.studies.runner.run_tasks`, the PEM Monte Carlo, the batched PEM variances and the validation
  plan all make theirs here; :func:`pool_map` is the ordered map over one), a ``ProcessPoolExecutor`` whose workers are killed, not waited for, when anything
  (a signal included) interrupts the block; waiting in the main thread is in short slices
  (:func:`ordered_results`), because a signal the kernel hands to another thread of the process does not
  wake a wait without a timeout.
- Worker processes are created with SIGINT and SIGTERM blocked (:func:`submit`; the mask survives fork
  and exec), then :func:`_worker_init` ignores SIGINT (the main process decides: a Ctrl-C reaching the
  group prints no traceback from the workers), restores the default SIGTERM (a forked worker would
  inherit the main process's handler), asks Linux to kill it if its parent dies (``prctl``
  PR_SET_PDEATHSIG: no orphan, even after a SIGKILL of the main process) and unblocks them.

The standard library only, so that every layer can use it (``profiles`` <- ``psd_reference``
<- ``mbs``).
"""
from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time

#: longest wait of the main thread between two looks at a pending signal [s]
POLL_S = 0.2
#: how long :func:`stop_pool` waits for killed workers to be gone [s]
STOP_WAIT_S = 1.0
_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """SIGTERM was received: handled like Ctrl-C (every clean-up runs), exit status 143."""

    def __init__(self, signum: int = signal.SIGTERM):
        super().__init__(f"signal {int(signum)}")
        self.signum = int(signum)


def interrupt_for(signum: int) -> KeyboardInterrupt:
    """The exception a signal stands for: KeyboardInterrupt for SIGINT, :class:`Terminated` otherwise."""
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


def exit_status(exc: BaseException) -> int:
    """Exit status of a command ended by ``exc``: 128 + its signal number (130 SIGINT, 143 SIGTERM)."""
    return 128 + int(getattr(exc, "signum", signal.SIGINT))


def interrupt_text(exc: BaseException) -> str:
    """How a command says it was stopped: "interrupted" (SIGINT), "terminated (SIGTERM)"."""
    signum = int(getattr(exc, "signum", signal.SIGINT))
    return "interrupted" if signum == signal.SIGINT else f"terminated ({signal.Signals(signum).name})"


#: the signals :func:`handle_signals` has received, in order
_received: list = []


def _on_signal(signum, frame):
    _received.append(int(signum))
    raise interrupt_for(signum)


@contextlib.contextmanager
def handle_signals():
    """While the block runs, SIGINT raises KeyboardInterrupt and SIGTERM :class:`Terminated` in the main
    thread, and each is recorded (:func:`interrupt_wins`); the previous handlers come back afterwards.

    A signal that is ignored (set so by whoever started the process: a background job of a shell without
    job control ignores SIGINT) stays ignored, as Python does for SIGINT. Outside the main thread (where
    no handler can be set) this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _received.clear()
    previous = {s: signal.getsignal(s) for s in _SIGNALS}
    previous_hook = sys.unraisablehook
    for s, h in previous.items():
        if h not in (signal.SIG_IGN, None):  # None: a handler not set from Python
            signal.signal(s, _on_signal)
    sys.unraisablehook = lambda unraisable: _redeliver_swallowed(unraisable, previous_hook)
    try:
        yield
    finally:
        sys.unraisablehook = previous_hook
        for s, h in previous.items():
            if h not in (signal.SIG_IGN, None):
                signal.signal(s, h)


#: how long after a swallowed interrupt the signal is sent again [s]
REDELIVER_S = 0.05


def _redeliver_swallowed(unraisable, otherwise) -> None:
    """``sys.unraisablehook`` within :func:`handle_signals`: an interrupt raised where Python can only
    ignore it (a weakref callback of the import machinery, a ``__del__``) would be lost, and the command
    would run on; the same signal is sent again a moment later, from a helper thread, to be raised where the
    command can act on it. Anything else goes to ``otherwise``, the hook that was there before."""
    exc = unraisable.exc_value
    if isinstance(exc, KeyboardInterrupt) and _received:
        timer = threading.Timer(REDELIVER_S, os.kill, (os.getpid(), _received[-1]))
        timer.daemon = True
        timer.start()
        return
    otherwise(unraisable)


@contextlib.contextmanager
def interrupt_wins():
    """Within :func:`handle_signals`: an exception raised after a signal was received becomes that
    interrupt. A library that catches KeyboardInterrupt and raises its own error (Exudyn's import turns
    it into an ImportError) then still ends the command as interrupted, not as an internal error."""
    try:
        yield
    except Exception:
        if _received:
            raise interrupt_for(_received[-1]) from None
        raise


@contextlib.contextmanager
def signals_blocked():
    """Hold SIGINT and SIGTERM in this thread for the block; one that arrived is delivered at its end.

    Processes (and threads) started in the block inherit the mask: a worker starts with both blocked
    until :func:`_worker_init` has set its own handling.
    """
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - Windows
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _die_with_parent(parent_pid: int) -> None:
    """Linux: the kernel sends SIGKILL to this process when its parent ends (no-op elsewhere)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - no libc prctl
        return
    if os.getppid() != parent_pid:  # the parent ended before the request: nobody would wait for us
        os._exit(1)


def _worker_init(parent_pid: int, initializer=None, initargs=()) -> None:
    """Initializer of every worker of :func:`worker_pool` (then the pool's own ``initializer``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(parent_pid)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)
    if initializer is not None:
        initializer(*initargs)


#: the start methods a pool may ask for by name (:func:`start_context`)
START_METHODS = ("fork", "spawn", "forkserver")


def start_context(method=None):
    """The multiprocessing context of a pool: ``method`` ("fork": the workers inherit this process's
    memory, nothing pickled; "spawn": fresh interpreters, e.g. numba's threads are not forked) where the
    platform has it, else the platform's default; a context object is returned as it is; None: the default.
    """
    import multiprocessing

    if method is None or not isinstance(method, str):
        return method
    if method not in START_METHODS:
        raise ValueError(f"unknown start method {method!r}; valid: {', '.join(START_METHODS)}")
    return multiprocessing.get_context(method if method in multiprocessing.get_all_start_methods() else None)


def in_worker() -> bool:
    """Whether this process is a worker of a pool (it has a multiprocessing parent)."""
    import multiprocessing

    return multiprocessing.parent_process() is not None


def new_pool(workers: int, mp_context=None, initializer=None, initargs=()):
    """A ``ProcessPoolExecutor`` of ``workers`` processes set up by :func:`_worker_init`.

    ``mp_context``: a start method name or a context (:func:`start_context`). Submit with :func:`submit`,
    stop with :func:`stop_pool` on an exception (or use :func:`worker_pool`).
    """
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(workers, mp_context=start_context(mp_context), initializer=_worker_init,
                               initargs=(os.getpid(), initializer, tuple(initargs)))


def submit(pool, fn, *args):
    """``pool.submit(fn, *args)`` with SIGINT and SIGTERM blocked (the pool starts its workers here)."""
    with signals_blocked():
        return pool.submit(fn, *args)


def stop_pool(pool) -> None:
    """End a pool of :func:`new_pool` now: cancel what has not started, kill the workers, reap them.

    Running tasks are not waited for (their results would be dropped). Killing is safe: a worker holds
    nothing that must be cleaned up; only the main process writes results.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        with contextlib.suppress(Exception):
            p.kill()
    deadline = time.monotonic() + STOP_WAIT_S
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(max(0.0, deadline - time.monotonic()))


@contextlib.contextmanager
def worker_pool(workers: int, mp_context=None, initializer=None, initargs=()):
    """:func:`new_pool` for the block; shut down normally at its end, stopped (:func:`stop_pool`) if
    anything, a KeyboardInterrupt or :class:`Terminated` included, leaves the block early."""
    pool = new_pool(workers, mp_context, initializer, initargs)
    try:
        yield pool
        pool.shutdown(wait=True)
    except BaseException:
        stop_pool(pool)
        raise


def ordered_results(futures):
    """The futures' results in order, waiting in slices of :data:`POLL_S` (a signal is seen between)."""
    from concurrent.futures import TimeoutError as NotYet  # the builtin TimeoutError from Python 3.11

    for fut in futures:
        while True:
            try:
                result = fut.result(timeout=POLL_S)
            except NotYet:
                continue
            yield result
            break


def map_in_pool(pool, fn, *iterables):
    """``pool.map(fn, *iterables)`` for a pool of :func:`new_pool`: submitted with signals blocked, the
    results in order as they come."""
    futures = [submit(pool, fn, *args) for args in zip(*iterables)]
    return ordered_results(futures)


def pool_map(fn, *iterables, workers: int, mp_context=None, initializer=None, initargs=()):
    """``map(fn, *iterables)`` over a :func:`worker_pool` of ``workers`` processes, the results in order as
    they come (a generator; the pool ends with it, killed if the caller stops early or is interrupted).

    ``workers = 1`` maps in this process (after ``initializer(*initargs)``), no pool.
    """
    if workers <= 1:
        if initializer is not None:
            initializer(*initargs)
        yield from map(fn, *iterables)
        return
    with worker_pool(workers, mp_context=mp_context, initializer=initializer, initargs=initargs) as pool:
        yield from map_in_pool(pool, fn, *iterables)
