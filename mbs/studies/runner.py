"""One task runner under every parameter study: validation plans, Monte Carlo studies, ensembles.

A study is a list of independent tasks and a module-level function of one task (so that worker processes
and cluster workers can import it). :func:`run_tasks` dispatches them, in this process, over a
``ProcessPoolExecutor`` made here, or through any ``concurrent.futures``-style executor passed in (such as
``dask.distributed.Client(...).get_executor()``), and returns the results in task order: what a study
computes never depends on the number of workers or the order the tasks finish in. What a study keeps of
each result as it finishes (the Monte Carlo results file, the resume mechanism) is its own business,
through ``on_result``, always called in this process.

Like Exudyn's ``exudyn/processing.py`` (``ProcessParameterList`` under ``ParameterVariation``): one
dispatcher, thin studies on top.
"""
from __future__ import annotations

import json
import os
from concurrent.futures import FIRST_COMPLETED, wait
from pathlib import Path

from profiles.errors import InputError
from psd_reference.processes import POLL_S, new_pool, stop_pool, submit


def run_tasks(fn, tasks, executor=None, workers: int = 1, progress=None, on_result=None,
              mp_context=None) -> list:
    """Run ``fn(task)`` for every task; returns the results in task order.

    Parameters
    ----------
    fn : callable(task) -> result
        A module-level function (picklable), so that processes and cluster workers can import it.
    tasks : iterable
        Picklable task descriptions; each must carry everything its run needs.
    executor : concurrent.futures-style executor, optional
        Any object whose ``submit(fn, task)`` returns futures that :func:`concurrent.futures.wait`
        accepts (a ``ThreadPoolExecutor``, ``client.get_executor()`` of ``dask.distributed``); every task
        is submitted at once and the executor schedules them; it is not shut down here. Without one a
        ``ProcessPoolExecutor(workers)`` is made (and shut down) here, holding at most ``workers`` tasks
        at a time; ``workers = 1`` runs the tasks in this process, one after the other, in order.
    workers : int >= 1
        Worker processes of the pool made here (ignored with an ``executor``).
    progress : callable(int), optional
        Called with 1 in this process for every task finished (after ``on_result``).
    on_result : callable(task, result), optional
        Called in this process as each task finishes, in finishing order (e.g. to append the result to a
        file); an exception from it stops the run like an interrupt.
    mp_context : multiprocessing context or start method name of the pool made here (default: the
        platform's; :func:`psd_reference.processes.start_context`)

    Returns
    -------
    list
        ``[fn(task) for task in tasks]``, whatever the workers and the finishing order.

    Raises
    ------
    ValueError
        ``workers < 1``.
    Exception
        The first task failure, re-raised once the tasks already running have finished (their results
        still go to ``on_result``); no new task is started after it.
    KeyboardInterrupt
        (SIGINT, or :class:`psd_reference.processes.Terminated` for SIGTERM.) Pending tasks are cancelled
        and the interrupt re-raised within :data:`POLL_S`; the worker processes of a pool made here are
        killed rather than waited for (the running tasks' results are dropped). The workers ignore SIGINT
        and die with this process (:mod:`psd_reference.processes`), so a signal to the whole process group
        ends them too, silently. Any other exception raised here (from ``on_result`` or ``progress``) is
        handled the same way.
    """
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    tasks = list(tasks)
    results = [None] * len(tasks)

    def finished(i, result):
        results[i] = result
        if on_result is not None:
            on_result(tasks[i], result)
        if progress is not None:
            progress(1)

    if not tasks:
        return results
    if executor is None and workers == 1:
        for i, task in enumerate(tasks):
            finished(i, fn(task))
        return results

    own = executor is None
    pool = new_pool(min(workers, len(tasks)), mp_context) if own else executor
    put = (lambda task: submit(pool, fn, task)) if own else (lambda task: pool.submit(fn, task))
    # a pool made here gets a task only when a worker is free, so nothing starts after a failure; an
    # executor passed in (a cluster) gets them all and schedules them itself
    window = workers if own else len(tasks)
    queue = iter(range(len(tasks)))
    pending = {}  # future -> task index
    failure = None
    try:
        while True:
            while failure is None and len(pending) < window:
                i = next(queue, None)
                if i is None:
                    break
                pending[put(tasks[i])] = i
            if not pending:
                break
            # a timeout, so that a Ctrl-C is seen at once even where waiting on a lock is uninterruptible
            done, _ = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=pending.__getitem__):  # same-time finishes in task order
                i = pending.pop(fut)
                if fut.cancelled():
                    continue
                exc = fut.exception()
                if exc is None:
                    finished(i, fut.result())
                elif failure is None:  # stop starting new tasks; those already running finish
                    failure = exc
                    for other in pending:
                        other.cancel()
        if own:
            pool.shutdown(wait=True)
    except BaseException:
        for fut in pending:
            fut.cancel()
        if own:
            stop_pool(pool)
        raise
    if failure is not None:
        raise failure
    return results


# ------------------------------------------------------------------------- resumable studies (results file)
class StudyMismatch(InputError):
    """The results file belongs to another study (different settings): refusing to mix them."""


class ResultsFileError(InputError):
    """The results file is damaged (not only a torn last line): the message names the file and the line."""


def read_records(path, header: dict | None = None, repair: bool = False, kind: str = "study") -> dict:
    """Finished records of a results file: ``{(case, index): record}``.

    The file is JSON lines: ``{"header": {...}}`` (the study's identity), then one record per finished
    task, each with ``case`` and ``index``. A torn last line (a crash in mid-write: no newline after it)
    is ignored, or cut off with ``repair`` (what a resume does).

    Parameters
    ----------
    path : results file (missing or empty: no records)
    header : if given, the file's header must equal it (else StudyMismatch)
    repair : cut a torn last line off the file
    kind : the study's name in messages ("nonlinear-study", "load-envelope")

    Raises
    ------
    StudyMismatch
    ResultsFileError
        A damaged line that is not the last, a line that is not a record, a record written twice.
    """
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return {}
    lines = path.read_bytes().split(b"\n")
    good_end = 0
    records, line_of = {}, {}
    found = None
    for k, raw in enumerate(lines):
        last = k == len(lines) - 1
        if last and raw == b"":
            break
        try:
            obj = json.loads(raw)
            if last:  # no newline after it: written, but the write may not have ended
                raise ValueError("torn")
        except ValueError:
            if last:
                if repair:
                    with open(path, "r+b") as fh:
                        fh.truncate(good_end)
                break
            raise ResultsFileError(f"{path}: line {k + 1} is damaged; it is not the last line, so it is not "
                                   "a torn write: refusing to guess") from None
        good_end += len(raw) + 1
        if found is None:
            found = obj.get("header") if isinstance(obj, dict) else None
            if found is None:
                raise StudyMismatch(f"{path}: first line is not a taxisim {kind} header")
            if header is not None and found != header:
                raise StudyMismatch(f"{path} belongs to another study (different settings); "
                                    "use another output folder or delete the file")
            continue
        try:
            key = (str(obj["case"]), int(obj["index"]))
        except (TypeError, KeyError, ValueError):
            raise ResultsFileError(f"{path}: line {k + 1} is not a sample record (case, index, ...)") from None
        if key in records:
            raise ResultsFileError(f"{path}: line {k + 1}: sample {key} is written twice (first on line "
                                   f"{line_of[key]})")
        records[key] = obj
        line_of[key] = k + 1
    if found is None and repair:
        path.write_bytes(b"")
    return records


def append_record(fh, record: dict, sync: bool = True) -> None:
    """One JSON line, flushed (a finished task survives a crash of the process right after it) and synced
    (and a crash of the machine; ~7 ms on a virtual disk: a chunk's records are synced once, ``sync=False``
    for all but its last)."""
    fh.write(json.dumps(record, sort_keys=True) + "\n")
    fh.flush()
    if sync:
        os.fsync(fh.fileno())


def run_resumable(tasks, path, header: dict, record_of, fn=None, batch_fn=None, batch_size: int = 32,
                  executor=None, workers: int = 1, progress=None, mp_context=None, kind: str = "study") -> dict:
    """Run (or resume) the tasks of a study, appending each finished task's record to ``path``.

    The resume mechanism of every study with a results file (``mc --nonlinear``, ``loads``): records
    already in the file are skipped (a torn last line is cut off), the others run through
    :func:`run_tasks` (its dispatch, first-failure and interrupt rules), and each result is appended as it
    finishes, in this process only. Rerunning the same study on the same file resumes it; a file of
    another study (another ``header``) is refused.

    Parameters
    ----------
    tasks : list of dict, each with ``case`` and ``index`` (its key in the file)
    path : results file (created with ``{"header": header}`` if missing)
    header : dict of JSON values: the study's identity
    record_of : callable(task, result) -> dict, the line written for a finished task (must carry
        ``case`` and ``index``)
    fn : callable(task) -> result, optional
        One task per call (a module-level function).
    batch_fn : callable(list of tasks) -> list of results, optional
        Many tasks per call (a compiled batch of runs); the tasks still to do are then dispatched in
        chunks of at most ``batch_size``, small enough that every worker gets several (load balance) and
        an interrupt loses little. Worker processes made here then start fresh (``spawn``): numba's
        parallel threading layer is not fork-safe once used.
    executor, workers, mp_context : as :func:`run_tasks`
    progress : callable(int), optional
        Called with the count already on disk, then with every count finished.

    Returns
    -------
    dict
        Every record of the file, ``{(case, index): record}``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    done = read_records(path, header, repair=True, kind=kind)
    todo = [t for t in tasks if (str(t["case"]), int(t["index"])) not in done]
    if progress and done:
        progress(len(done))
    with open(path, "a", encoding="utf-8") as fh:
        if path.stat().st_size == 0:
            append_record(fh, {"header": header})

        def record(task, out, sync=True):
            append_record(fh, record_of(task, out), sync)

        if batch_fn is None:
            run_tasks(fn, todo, executor=executor, workers=workers, progress=progress, on_result=record,
                      mp_context=mp_context)
        else:
            def record_chunk(chunk, outs):
                for j, (task, out) in enumerate(zip(chunk, outs)):
                    record(task, out, sync=j == len(chunk) - 1)
                if progress:
                    progress(len(chunk))

            size = max(1, min(int(batch_size), -(-len(todo) // (4 * max(1, workers)))))
            chunks = [todo[i:i + size] for i in range(0, len(todo), size)]
            if mp_context is None and executor is None and workers > 1:
                mp_context = "spawn"
            run_tasks(batch_fn, chunks, executor=executor, workers=workers, on_result=record_chunk,
                      mp_context=mp_context)
    return read_records(path, header, kind=kind)
