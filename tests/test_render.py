"""mbs/plots/render.py: PNGs drawn in a forked child (issue 24) are the figures asked for, a failing figure
fails the command with its message, and a dropped renderer leaves no process behind."""
from __future__ import annotations

import gc
import os

import pytest

from mbs.plots.render import PngRenderer, RenderError

from .conftest import assert_png


def line_figure(n: int):
    """A figure with n points on a line (module level: the jobs are pickled to the child)."""
    from profiles.plots import figure

    fig = figure(figsize=(5, 4))
    ax = fig.subplots()
    ax.loglog(range(1, n + 1), [k * k for k in range(1, n + 1)])
    ax.grid(True, which="both")
    ax.set_title(f"{n} points")
    return fig


def failing_figure(message: str):
    raise ValueError(message)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("fork", [True, False])
def test_every_job_is_drawn_into_its_file(tmp_path, fork):
    r = PngRenderer(fork=fork)
    assert r.forked is fork
    paths = [tmp_path / f"f{k}.png" for k in range(3)]  # three: the child draws in two processes
    r.submit([(line_figure, (10 * (k + 1),), {}, p) for k, p in enumerate(paths)])
    assert r.wait() == [str(p) for p in paths]
    for p in paths:
        assert_png(p)


def test_a_failing_figure_raises_its_message_and_the_others_are_not_claimed(tmp_path):
    r = PngRenderer()
    r.submit([(line_figure, (5,), {}, tmp_path / "a.png"), (failing_figure, ("no data in panel 2",), {},
                                                             tmp_path / "b.png")])
    with pytest.raises(RenderError, match="ValueError: no data in panel 2"):
        r.wait()
    assert not (tmp_path / "b.png").exists()


def test_a_dropped_renderer_kills_its_child():
    r = PngRenderer()
    pid = r._pid
    assert _alive(pid)
    del r
    gc.collect()
    assert not _alive(pid)  # killed and reaped (a zombie would still answer kill 0)


def test_a_renderer_given_nothing_ends_its_child():
    r = PngRenderer()
    pid = r._pid
    assert r.wait() == []
    assert not _alive(pid)


def test_a_run_that_fails_after_sending_its_figures_stops_them_and_leaves_nothing(cli, tmp_path, monkeypatch):
    """A failure while the tables are written (a full disk at summary.json) ends the figure process before
    the staging folder is removed (mbs.cli.output.on_abort): exit 1, no process, nothing in --out."""
    import mbs.cli.run as run_cmd

    killed = []
    real_kill, real_json = PngRenderer.kill, run_cmd.write_json
    monkeypatch.setattr(PngRenderer, "kill", lambda self: killed.append(self._pid) or real_kill(self))

    def full_disk(path, *args, **kwargs):
        if path.name == "summary.json":
            raise OSError(28, "No space left on device", str(path))
        return real_json(path, *args, **kwargs)

    monkeypatch.setattr(run_cmd, "write_json", full_disk)
    out = tmp_path / "out"
    code, _, err = cli("run", "--engine", "fast", "--duration", 10, "--out", out)
    assert code == 1 and "No space left on device" in err
    assert killed and killed[0] is not None and not _alive(killed[0])
    assert not out.exists() or list(out.iterdir()) == []
