"""PNGs drawn in a forked child process while the command computes and writes the rest.

A run's four figures take more time to draw than its solve, and matplotlib takes a second to import. A
:class:`PngRenderer` forks a child as soon as the command knows it will plot (before its solve): the child
imports matplotlib and the plot modules and warms the font and mathtext caches while the main process
solves; the main process then sends it the figure jobs (a plot function, its arguments, a PNG path in the
command's staging folder, :mod:`mbs.cli.output`) and goes on writing its CSV and JSON files while the child
draws; :meth:`PngRenderer.wait` waits for every PNG before the staging folder is moved in, so nothing is
half-written: a failed figure fails the command, and an interrupted command leaves nothing.

The child blocks SIGINT and SIGTERM until it has set itself up as a worker of :mod:`psd_reference.processes`
(SIGINT ignored, SIGTERM's default, killed by Linux when its parent dies: no orphan even after a SIGKILL
of the main process) and ends with ``os._exit`` (it never runs the parent's exit functions or flushes its
buffers). Where ``fork`` is missing the jobs are drawn in the main process when they are submitted.
"""
from __future__ import annotations

import os
import pickle
import signal
import sys
import weakref

#: modules the child imports before the jobs arrive
PRELOAD = ("matplotlib.figure", "matplotlib.backends.backend_agg", "mbs.plots.run", "mbs.plots.loadspectra")
#: PNG options of every figure: zlib level 3 draws a run's figures ~0.2 s faster than the default 6 for
#: ~6 % larger files (the pixels are the same)
SAVEFIG = {"dpi": 100, "pil_kwargs": {"compress_level": 3}}


class RenderError(RuntimeError):
    """A figure could not be drawn (the child's exception, one line), or the child ended without a word."""


def save_png(fig, path) -> None:
    """``fig.savefig(path)`` with the PNG options of every figure of a command (:data:`SAVEFIG`)."""
    fig.savefig(path, **SAVEFIG)


def _draw(jobs) -> list:
    """Draw every job ``(function, args, kwargs, path)``: ``function(*args, **kwargs)`` is a Figure."""
    done = []
    for fn, args, kwargs, path in jobs:
        save_png(fn(*args, **kwargs), path)
        done.append(str(path))
    return done


#: decades whose log-axis tick labels (mathtext ``10^k``, parsed once per process) are laid out while the
#: main process is still solving: a run's PSDs and crossing rates span about these
WARM_DECADES = range(-16, 7)


def _warm() -> None:
    """Import the plot modules, then lay out a log axis's tick labels of :data:`WARM_DECADES` and draw a
    tiny figure (fonts, mathtext parser and its cache of parsed labels) into memory."""
    import importlib
    import io

    for name in PRELOAD:
        importlib.import_module(name)
    from matplotlib.figure import Figure
    from matplotlib.ticker import LogFormatterSciNotation

    fig = Figure(figsize=(1, 1))
    ax = fig.subplots()
    ax.loglog([1.0, 100.0], [1.0, 100.0])
    ax.set_title("warm")
    fig.savefig(io.BytesIO(), format="png", dpi=10)
    fmt = LogFormatterSciNotation()
    fmt.set_axis(ax.yaxis)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    for k in WARM_DECADES:
        for size in ("medium", "small"):
            text = ax.text(0.5, 0.5, fmt(10.0 ** k), fontsize=size)
            text.get_window_extent(renderer)
            text.remove()


def _draw_split(jobs) -> list:  # pragma: no cover - runs in the fork
    """Draw ``jobs`` in this process and a fork of it (it shares the imports and the warm caches), every
    other job each, so that two cores draw; the fork's failure is this one's, and it dies with this one."""
    from psd_reference.processes import _die_with_parent

    jobs = list(jobs)
    if len(jobs) < 2:
        return _draw(jobs)
    r, w = os.pipe()
    me = os.getpid()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        code = 1
        try:
            _die_with_parent(me)
            _write_all(w, pickle.dumps(("ok", _draw(jobs[1::2]))))
            code = 0
        except BaseException as exc:  # noqa: BLE001 - back to the first figure process as one line
            text = str(exc).strip().splitlines()
            _write_all(w, pickle.dumps(("error", f"{type(exc).__name__}: {text[0] if text else ''}")))
        finally:
            os._exit(code)
    os.close(w)
    try:
        mine = _draw(jobs[0::2])
        data = _read_all(r)
    except BaseException:
        _kill(pid)
        raise
    finally:
        os.close(r)
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        pass
    if not data:
        raise RenderError("the second figure process ended without drawing its figures")
    kind, value = pickle.loads(data)
    if kind != "ok":
        raise RenderError(value)
    order = {str(p): i for i, (*_, p) in enumerate(jobs)}
    return sorted(mine + value, key=order.get)


def _read_all(fd) -> bytes:
    chunks = []
    while True:
        b = os.read(fd, 1 << 20)
        if not b:
            return b"".join(chunks)
        chunks.append(b)


def _write_all(fd, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _child(jobs_fd: int, status_fd: int, parent: int) -> None:  # pragma: no cover - runs in the fork
    from psd_reference.processes import _SIGNALS, _die_with_parent

    code = 1
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        _die_with_parent(parent)
        if hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)
        try:
            _warm()
            data = _read_all(jobs_fd)
            if not data:  # the main process gave up (an error before its figures): nothing to draw
                code = 0
                return
            done = _draw_split(pickle.loads(data))
            _write_all(status_fd, pickle.dumps(("ok", done)))
            code = 0
        except BaseException as exc:  # noqa: BLE001 - every failure goes back to the main process as one line
            text = str(exc).strip().splitlines()
            _write_all(status_fd, pickle.dumps(("error", f"{type(exc).__name__}: {text[0] if text else ''}")))
    finally:
        os._exit(code)


def _kill(pid: int) -> None:
    """SIGKILL the child and reap it (a finalizer: the command failed or was interrupted)."""
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        pass


def _close(fds: dict, name: str) -> None:
    fd = fds.pop(name, None)
    if fd is not None:
        os.close(fd)


class PngRenderer:
    """A child process that draws figure jobs into PNG files (module docstring).

    ``PngRenderer()`` forks the child (it starts importing); :meth:`submit` sends the jobs, once;
    :meth:`wait` returns the paths drawn or raises :class:`RenderError`. A renderer that is dropped
    without :meth:`wait` (an exception, an interrupt) kills its child.
    """

    def __init__(self, fork: bool | None = None):
        self._pid = None
        self._fds = {}
        self._inline = []
        self._submitted = False
        if fork is None:
            fork = hasattr(os, "fork")
        if not fork:
            return
        from psd_reference.processes import signals_blocked

        jobs_r, jobs_w = os.pipe()
        status_r, status_w = os.pipe()
        for stream in (sys.stdout, sys.stderr):  # the child must not write the parent's buffered output
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        parent = os.getpid()
        with signals_blocked():
            pid = os.fork()
            if pid == 0:  # pragma: no cover - the child
                os.close(jobs_w)
                os.close(status_r)
                _child(jobs_r, status_w, parent)
        os.close(jobs_r)
        os.close(status_w)
        self._pid = pid
        self._fds = {"jobs": jobs_w, "status": status_r}
        self._finalizer = weakref.finalize(self, PngRenderer._cleanup, pid, self._fds)

    @staticmethod
    def _cleanup(pid: int, fds: dict) -> None:
        for name in list(fds):
            try:
                _close(fds, name)
            except OSError:
                pass
        _kill(pid)

    def kill(self) -> None:
        """End the child now (SIGKILL, reaped; its own fork dies with it): a failed command's figures."""
        if self._pid is not None:
            self._finalizer()
            self._pid = None

    @property
    def forked(self) -> bool:
        """Whether the figures are drawn in a child process."""
        return self._pid is not None

    def submit(self, jobs) -> None:
        """Send the jobs ``[(function, args, kwargs, path), ...]`` (module-level plot functions; the paths
        inside the command's staging folder). Without a child they are drawn here, now."""
        if self._submitted:
            raise RuntimeError("a PngRenderer takes one list of jobs")
        self._submitted = True
        jobs = list(jobs)
        if self._pid is None:
            self._inline = _draw(jobs)
            return
        try:
            _write_all(self._fds["jobs"], pickle.dumps(jobs, protocol=pickle.HIGHEST_PROTOCOL))
        except BrokenPipeError:  # the child ended (it failed while starting): wait() says why
            pass
        finally:
            _close(self._fds, "jobs")

    def wait(self) -> list:
        """The paths of the PNGs drawn (every job's, none if nothing was submitted); :class:`RenderError`
        if a figure failed or the child ended without a word."""
        if self._pid is None:
            return self._inline
        _close(self._fds, "jobs")  # nothing more comes (if nothing was submitted, the child ends)
        try:
            data = _read_all(self._fds["status"])
        finally:
            _close(self._fds, "status")
            self._finalizer.detach()
            _, status = os.waitpid(self._pid, 0)
            self._pid = None
        if not data:
            if not self._submitted:
                return []
            raise RenderError(f"the figure process ended without drawing the figures (wait status {status})")
        kind, value = pickle.loads(data)
        if kind != "ok":
            raise RenderError(f"a figure could not be drawn: {value}")
        self._inline = value
        return value
