"""mbs/plots/run.py: the decimation for drawing keeps every pixel column's extremes; the figures are laid
out without a measuring pass and still hold every panel."""
import types

import numpy as np
import pytest

from mbs.plots.run import envelope, fixed_layout, minmax_columns


def _columns(i, n, columns):
    """Pixel column of point i of n equally spaced ones (in x or log x), in integer arithmetic: n - 1
    coprime with ``columns`` puts no point within rounding of a column edge."""
    return np.minimum(i * columns // (n - 1), columns - 1)


@pytest.mark.parametrize("log", [False, True])
def test_minmax_columns_keeps_every_columns_min_and_max(log):
    rng = np.random.default_rng(7)
    n = 10002 if log else 132002  # n - 1 = 10001 = 73 x 137, 132001: coprime with 500
    i = np.arange(n)
    x = 0.05 * np.exp(i * (np.log(1e4) / (n - 1))) if log else -10.0 + i * (132.0 / (n - 1))
    y = rng.standard_normal(x.size) * np.exp(-x / x[-1])
    y[1234] = 40.0  # a lone spike and a lone notch must survive
    y[9876] = -40.0
    columns = 500
    keep = minmax_columns(x, y, columns, log=log)
    assert np.all(np.diff(keep) > 0)  # in drawing order
    assert keep.size <= 2 * columns
    col_all, col_kept = _columns(i, n, columns), _columns(keep, n, columns)
    for c in np.unique(col_all):
        inside = y[col_all == c]
        kept = y[keep][col_kept == c]
        assert kept.max() == inside.max() and kept.min() == inside.min()
    assert {1234, 9876} <= set(keep.tolist())


def test_minmax_columns_keeps_a_short_record_whole():
    x = np.linspace(0.0, 1.0, 900)
    np.testing.assert_array_equal(minmax_columns(x, np.sin(x), 500), np.arange(900))


def test_envelope_holds_every_extreme():
    rng = np.random.default_rng(8)
    t = np.arange(132001) * 1e-3
    x = rng.standard_normal(t.size)
    tm, lo, hi = envelope(t, x, columns=1000)
    assert lo.size == hi.size == tm.size == 1000
    assert lo.min() == x.min() and hi.max() == x.max()
    # each column spans 132 or 133 samples of the record: its extremes are those of the samples around it
    i = np.searchsorted(t, tm)
    for k in (0, 1, 500, 999):
        near = x[max(i[k] - 133, 0):i[k] + 134]
        assert near.min() <= lo[k] <= hi[k] <= near.max()


def test_fixed_layout_margins_in_inches():
    from profiles.plots import figure

    fig = figure(figsize=(10, 5))
    fig.subplots(2, 1)
    fixed_layout(fig, left=1.0, right=0.5, bottom=0.5, top=1.0, hspace=0.1)
    ax = fig.axes[0].get_position()
    assert fig.axes[1].get_position().x0 * 10 == pytest.approx(1.0)
    assert (1.0 - ax.x1) * 10 == pytest.approx(0.5) and (1.0 - ax.y1) * 5 == pytest.approx(1.0)


def _loglog_figure(freeze: bool):
    from mbs.plots.fastdraw import fixed_layout as layout
    from mbs.plots.fastdraw import freeze_minor_ticks
    from profiles.plots import figure

    fig = figure(figsize=(6, 4))
    axes = fig.subplots(1, 2, sharex=True)
    f = np.geomspace(0.05, 500.0, 400)
    for ax in axes:
        ax.loglog(f, 1e-3 / (1.0 + f**2), color="C0")
        ax.grid(True, which="both", alpha=0.3)
    layout(fig, left=0.8, right=0.2, bottom=0.5, top=0.3, hspace=0.2, wspace=0.4)
    if freeze:
        freeze_minor_ticks(fig)
    return fig


def _pixels(fig):
    import io

    from matplotlib import image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    buf.seek(0)
    return image.imread(buf)


def test_frozen_minor_ticks_are_the_decades_multiples_and_draw_the_same_pixels():
    """freeze_minor_ticks: the minor ticks of a log axis from 0.05 to 500 are k 10^d (k = 2..9) inside the
    view (closed form), drawn as one line per axis with no Tick objects, and the figure's pixels are
    matplotlib's own drawing of its minor ticks and grid (antialiasing rounding at most)."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import NullLocator

    fig = _loglog_figure(True)
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    expected = sorted(k * 10.0**d for d in range(-3, 4) for k in range(2, 10) if lo <= k * 10.0**d <= hi)
    marks = [a for a in ax.get_children() if isinstance(a, Line2D) and a.get_marker() in (2, 3)]
    xs = [m for m in marks if m.get_marker() == 3]  # TICKDOWN: the x axis
    assert len(xs) == 1 and np.allclose(np.sort(xs[0].get_xdata()), expected, rtol=1e-12)
    assert isinstance(ax.xaxis.get_minor_locator(), NullLocator)
    assert isinstance(fig.axes[1].xaxis.get_minor_locator(), NullLocator)  # the shared axis too
    frozen, plain = _pixels(fig), _pixels(_loglog_figure(False))
    assert frozen.shape == plain.shape
    diff = np.abs(frozen[..., :3] - plain[..., :3]).max(axis=-1)
    # no mark missing or moved: a minor grid line (alpha 0.3) differs from white by ~24 levels, a mark by ~200
    assert np.count_nonzero(diff > 8 / 255) == 0


def test_time_histories_legend_sits_between_title_and_axes(tmp_path):
    """The legend's bottom is just above the top panel (no empty band under the title) and below the title."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from mbs.plots.run import plot_time_histories

    t = np.linspace(-10.0, 30.0, 4001)
    names = ("CGA", "PSA", "NGDLC", "MGDLC_R", "MGDLC_L")
    result = types.SimpleNamespace(  # the fields plot_time_histories reads
        t=t, v=np.full(t.size, 27.0), station=None, stats_start=0.0, stats_end=30.0, q=np.zeros((t.size, 3)),
        settings={"output_dt_s": 0.01, "excitation": {"source": "synthesised"}},
        series={k: np.sin(t * (i + 1)) for i, k in enumerate(names)})

    fig = plot_time_histories(result, "a one-line title (the band line follows)", band=(0.1, 30.0))
    canvas = FigureCanvasAgg(fig)
    fig.savefig(io.BytesIO(), format="png", dpi=100)
    r = canvas.get_renderer()
    legend = fig.legends[0].get_window_extent(r)
    top_axes = fig.axes[0].get_window_extent(r)
    title = fig._suptitle.get_window_extent(r)
    gap_in = (legend.y0 - top_axes.y1) / fig.dpi
    assert 0.0 <= gap_in < 0.2, gap_in  # it was 0.45 in with the old fixed margins
    assert legend.y1 <= title.y0 + 1.0
