"""The report's figures beyond their bars and curves (tests/core/bench/test_report_figures.py):
each variant's own success bar, CDF extent and path band; the layout around the provenance
footer; the summary's whiskers, legend, grid, shared axis and the PNG's metadata."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image
from test_report_figures import PROVENANCE, drawn, row, table  # noqa: F401 (drawn: a fixture)

from uvs_core.bench.report import plot_report, plot_summary


def union_in_figure(figure):
    """The box around every axis with its labels and ticks, in figure fractions."""
    renderer = figure.canvas.get_renderer()
    boxes = [axis.get_tightbbox(renderer).transformed(figure.transFigure.inverted()) for axis in figure.axes]
    return (min(b.x0 for b in boxes), min(b.y0 for b in boxes), max(b.x1 for b in boxes), max(b.y1 for b in boxes))


def test_each_variant_has_its_own_bar_curve_and_band(tmp_path, drawn):  # noqa: F811
    low, high = np.full(21, 0.1), np.full(21, 0.4)
    rows = [row("a", 0, True, 10.0, path=low), row("a", 1, True, 30.0, path=low),
            row("b", 0, True, 5.0, path=high), row("b", 1, False, path=high), row("b", 2, False, path=high)]
    target, = plot_report(rows, tmp_path, PROVENANCE)
    success, cdf, path = drawn[0].axes
    assert [round(b.get_height(), 6) for b in success.patches] == [100.0, round(100 / 3, 6)]
    a_line, b_line = cdf.get_lines()
    assert a_line.get_xdata()[-1] == b_line.get_xdata()[-1] == 30.0  # every curve runs to the longest success
    a_path, b_path = path.get_lines()
    np.testing.assert_allclose(a_path.get_ydata(), 0.1)
    np.testing.assert_allclose(b_path.get_ydata(), 0.4)
    for band, line in zip(path.collections, path.get_lines(), strict=True):
        np.testing.assert_allclose(band.get_facecolor()[0][:3], to_rgb(line.get_color()))  # in its line's colour
    assert all(axis.xaxis.get_gridlines()[0].get_alpha() == 0.3 for axis in (cdf, path))
    assert Image.open(target).text["Description"] == "results: r.jsonl; suite: s.yaml; commit: abc"


def test_the_three_plots_stand_side_by_side_above_the_footer(tmp_path, drawn):  # noqa: F811
    plot_report([row("a", 0, True, 1.0)], tmp_path, PROVENANCE)
    plot_report([row("a", 0, True, 1.0)], tmp_path)
    with_footer, without = drawn
    boxes = [axis.get_position() for axis in with_footer.axes]
    assert boxes[0].y0 == boxes[1].y0 == boxes[2].y0 and boxes[0].x1 < boxes[1].x0 < boxes[1].x1 < boxes[2].x0
    x0, y0, x1, y1 = union_in_figure(with_footer)
    assert 0.04 <= y0 < 0.1 and 0 <= x0 < 0.05 and 0.95 < x1 <= 1 and 0.95 < y1 <= 1  # the footer's strip kept free
    assert union_in_figure(without)[1] < 0.04  # no footer: the plots use the whole height
    text, = with_footer.texts
    assert text.get_wrap() is True and text.get_ha() == "left" and text.get_va() == "bottom"


def test_the_summarys_whiskers_legend_grid_and_file(tmp_path, drawn):  # noqa: F811
    tables = {"paper": [table("a", 50.0, 10.0, 12.0), table("b", 40.0, 20.0, 30.0)]}
    target = plot_summary(tables, tmp_path / "two" / "deep" / "summary.png", PROVENANCE)
    figure, = drawn
    success, time = figure.axes
    assert [b.get_width() for b in time.patches] == pytest.approx([0.4, 0.4])
    bars = [c for c in time.containers if getattr(c, "errorbar", None) is not None]
    assert [c.get_label() for c in bars] == ["a", "b"]
    caps = [line for c in bars for line in c.errorbar.lines[1]]
    assert caps and all(line.get_markersize() == 4 for line in caps)  # capsize 2 pt: caps 4 pt wide
    assert success.get_ylabel() == "success %" and success.get_ylim() == (0, 105)  # not autoscaled to 52.5
    for axis in (success, time):
        assert axis.yaxis.get_gridlines()[0].get_visible() and axis.yaxis.get_gridlines()[0].get_alpha() == 0.3
        assert not axis.xaxis.get_gridlines()[0].get_visible()  # horizontal lines only
    assert success.get_shared_x_axes().joined(success, time)
    legend = success.get_legend()
    assert legend._loc == 2  # "upper left", of the box outside the axes on the right
    assert tuple(legend.get_bbox_to_anchor().transformed(success.transAxes.inverted()).bounds[:2]) == \
        pytest.approx((1.01, 1.0))
    image = Image.open(target)
    assert image.info["dpi"] == pytest.approx((100, 100), abs=0.01)
    assert image.width > 800  # tight: the legend outside the 8 in x 100 dpi canvas is in the image
    assert "Software" not in image.text  # no version stamp: the same tables give the same bytes
    assert image.text["Description"] == "results: r.jsonl; suite: s.yaml; commit: abc"


def test_one_variant_fills_the_bar_width_and_a_row_without_success_is_an_empty_bar(tmp_path, drawn):  # noqa: F811
    plot_summary({"paper": [{"variant": "a", "time_median_s": 3.0, "time_p90_s": 4.0}]}, tmp_path / "s.png")
    success, _ = drawn[0].axes
    bar, = success.patches
    assert bar.get_width() == pytest.approx(0.8) and np.isnan(bar.get_height())
