"""What the figures show: the table's numbers, titles that fit the run, the transient visible, labels on both
signs of a symmetric log axis, captions and legends clear of the curves, a noisy voltage readable."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.collections import PolyCollection

import omniadapt as oa
from omniadapt.plots import ENVELOPE_BINS, comparison, default_title, voltages

R, F, X0 = oa.paper_robot(), oa.paper_reference(), oa.PAPER_INITIAL_STATE


@pytest.fixture(scope="module")
def pure():
    """Fig. 5's run: the pure law diverges at 0.0126 s; the |u| that tripped the limit lies between rows."""
    return oa.simulate(R, oa.PureAdaptiveLinearizing(R.geometry, oa.paper_gains()), F, X0, 0.05)


def _renderer(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def test_the_comparison_chart_shows_the_tables_peak(pure):
    """The bar was the largest recorded row (1.3e4 V) while summary.json says 6.24e6 V: now they are one metric."""
    ok = oa.simulate(R, oa.paper_controller(), F, X0, 0.05)
    fig = comparison({"proposed": ok, "pure_adaptive": pure})
    heights = [bar.get_height() for bar in fig.axes[1].patches]
    assert heights == [ok.metrics().max_abs_voltage, pure.metrics().max_abs_voltage]
    assert heights[1] > 1e6 > np.max(np.abs(pure.u))  # the trip, not the largest recorded row


def test_titles_fit_the_run_and_only_the_reproduction_cites_the_paper(pure):
    res = oa.simulate(R, oa.paper_controller(), F, X0, 0.05)
    titles = [res.plot("errors").get_suptitle(), res.plot("voltages").axes[0].get_title(),
              res.plot("path").axes[0].get_title(), pure.plot("voltages").axes[0].get_title()]
    assert titles == ["Tracking errors, proposed", "Driving voltages, proposed", "Path, proposed",
                      "Driving voltages, pure_adaptive"]
    assert not any("Fig." in t for t in titles)
    assert default_title("errors", res, "paper.toml") == "Tracking errors, proposed (paper.toml)"


def test_a_long_run_gets_a_panel_of_its_transient_and_a_legend_clear_of_it():
    """Fig. 4: the 3-s transient was 5 % of a 60-s axis, under the legend."""
    res = oa.simulate(R, oa.paper_controller(), F, X0, 21.0, mode="sampled")
    fig = voltages(res)
    full, first = fig.axes
    assert first.get_xlim()[1] < 6.0 < 20.0 < full.get_xlim()[1]
    r = _renderer(fig)
    legend = full.get_legend().get_window_extent(r)
    for ax in (full, first):  # the legend is outside every panel
        assert legend.x0 >= ax.get_window_extent(r).x1
    # The peak is drawn at full height in the transient panel (every row there, no binning).
    assert max(np.max(np.abs(line.get_ydata())) for line in first.get_lines()[:3]) == np.max(np.abs(res.u))


def test_a_symlog_axis_labels_both_signs_and_the_caption_runs_into_no_curve(pure):
    """Fig. 5: u3 is negative but inside the linear band, so the axis had no negative tick label; the divergence
    annotation sat over the curves."""
    fig = voltages(pure)
    ax = fig.axes[0]
    assert ax.get_yscale() == "symlog"
    r = _renderer(fig)
    labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert any("-10^" in text or "\N{MINUS SIGN}10" in text for text in labels), labels
    caption = fig._supxlabel
    assert caption is not None and "diverged at t = 0.0126 s" in caption.get_text()
    assert caption.get_window_extent(r).y1 <= ax.get_window_extent(r).y0  # below the axes
    assert not ax.texts  # nothing written inside the axes


def test_a_noisy_voltage_is_a_band_with_its_supply_limit():
    """The saturated noisy figure-eight at 1 kHz was a solid block of colour: more than ENVELOPE_ROWS noisy rows
    are drawn as a min-max band and a thin mean line, and the supply limit u_max is drawn."""
    res = oa.simulate(R, oa.paper_controller(), oa.FigureEight(amplitude=0.8, omega=0.3), np.zeros(6), 5.0,
                      mode="sampled", u_max=12.0, noise_std=(1e-3, 1e-2), rng=np.random.default_rng(7),
                      output_dt=1e-3)
    ax = voltages(res).axes[0]
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(bands) == 3
    lows = [float(np.min(b.get_paths()[0].vertices[:, 1])) for b in bands]
    assert min(lows) == pytest.approx(np.min(res.u), abs=1e-9)  # the band reaches the extremes
    limits = sorted(line.get_ydata()[0] for line in ax.get_lines() if line.get_linestyle() == ":")
    assert limits == [-12.0, 12.0]
    assert all(len(line.get_xdata()) == ENVELOPE_BINS for line in ax.get_lines()[:3])  # through the bins
