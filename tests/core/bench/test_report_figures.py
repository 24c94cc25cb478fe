"""What the report's figures show, read back from the figure objects (not from pixels): per
scenario the success bars, one time-to-converge CDF per variant, the J_hat error band along the
path; the summary's bars and whiskers; the titles, labels, scales, limits, legends and the
provenance footer a reader relies on; the image sizes."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from matplotlib.colors import to_rgb

from uvs_core.bench import report
from uvs_core.bench.report import J_ERROR_LABEL, plot_report, plot_summary
from uvs_core.bench.trials import PATH_FRACTIONS

PROVENANCE = [("results", "r.jsonl"), ("suite", "s.yaml"), ("commit", "abc")]


def row(variant, seed, success, time=None, scenario="wide", path=None):
    return {"variant": variant, "scenario": scenario, "seed": seed, "success": success, "time_to_converge_s": time,
            "J_hat_error_path": path}


@pytest.fixture
def drawn(monkeypatch):
    import matplotlib.pyplot as plt
    figures = []
    monkeypatch.setattr(plt, "close", figures.append)  # keep each figure to look at
    return figures


def footer(figure):
    texts = [t for t in figure.texts]
    assert len(texts) == 1
    return texts[0]


def test_each_scenarios_figure(tmp_path, drawn):
    low, high = np.full(21, 0.1), np.full(21, 0.3)
    rows = [row("a", 0, True, 10.0, path=low), row("a", 1, True, 20.0, path=high), row("a", 2, False),
            row("a", 3, False, 99.0),  # a time without success does not count
            row("b", 0, True, 5.0), row("b", 1, False),
            row("a", 0, True, 1.0, scenario="near")]
    written = plot_report(rows, tmp_path, PROVENANCE)
    assert written == [tmp_path / "wide.png", tmp_path / "near.png"] and len(drawn) == 2
    figure = drawn[0]
    success, cdf, path = figure.axes
    assert [round(b.get_height(), 6) for b in success.patches] == [50.0, 50.0]
    assert [t.get_text() for t in success.get_xticklabels()] == ["a", "b"]
    assert all(t.get_rotation() == 30 and t.get_ha() == "right" for t in success.get_xticklabels())
    assert success.get_ylim() == (0, 105) and success.get_ylabel() == "success %"
    assert success.get_title() == "wide: success (converged, true error < tol)"
    assert all(np.allclose(b.get_facecolor(), (0.12156862745098039, 0.4666666666666667, 0.7058823529411765, 1))
               for b in success.patches)  # tab:blue
    a_line, b_line = cdf.get_lines()
    assert a_line.get_label() == "a" and b_line.get_label() == "b" and a_line.get_drawstyle() == "steps-post"
    np.testing.assert_allclose(a_line.get_xdata(), [0, 10, 20, 20])  # to the longest success, 20 s
    np.testing.assert_allclose(a_line.get_ydata(), [0, 0.25, 0.5, 0.5])  # of 4 trials
    np.testing.assert_allclose(b_line.get_ydata(), [0, 0.5, 0.5])
    assert cdf.get_xlabel() == "simulated time to converge, s" and cdf.get_ylabel() == "fraction of trials converged"
    assert cdf.get_title() == "CDF of the time to converge" and cdf.get_ylim() == (0, 1.02)
    assert cdf.get_xlim()[0] == 0 and cdf.get_legend() is not None
    median, = path.get_lines()  # b has no path recorded: no curve
    np.testing.assert_allclose(median.get_xdata(), PATH_FRACTIONS)
    np.testing.assert_allclose(median.get_ydata(), 0.2)
    band, = path.collections
    assert band.get_alpha() == 0.15  # in the median's colour
    np.testing.assert_allclose(band.get_facecolor()[0][:3], to_rgb(median.get_color()))
    vertices = band.get_paths()[0].vertices[:, 1]
    assert vertices.min() == pytest.approx(0.12) and vertices.max() == pytest.approx(0.28)  # the 10-90 % band
    assert path.get_yscale() == "log" and path.get_ylabel() == J_ERROR_LABEL
    assert path.get_xlabel() == "fraction of the run's control steps"
    assert path.get_title() == "J_hat error along the path (median, 10-90 %)" and path.get_legend() is not None
    assert path.get_legend().get_texts()[0].get_fontsize() == 8
    text = footer(figure)
    assert text.get_text() == "suite: s.yaml   commit: abc"  # the results file's path left out
    assert text.get_fontsize() == 7 and text.get_position() == (0.005, 0.005) and text.get_color() == "0.35"
    height, width = cv2.imread(str(written[0])).shape[:2]
    assert (width, height) == (1870, 572)  # 17 x 5.2 in at 110 dpi
    near_cdf = drawn[1].axes[1]
    assert not drawn[1].axes[2].get_lines() and drawn[1].axes[2].get_legend() is None  # no path: no legend
    assert near_cdf.get_lines()[0].get_xdata()[-1] == 1.0


def test_a_figure_without_provenance_has_no_footer(tmp_path, drawn):
    plot_report([row("a", 0, False)], tmp_path)
    figure, = drawn
    assert figure.texts == []
    assert figure.axes[1].get_lines()[0].get_xdata()[-1] == 1.0  # no success: the axis runs to 1 s


def table(variant, pct, median, p90):
    return {"variant": variant, "success_pct": pct, "time_median_s": median, "time_p90_s": p90}


def test_the_summary_figure(tmp_path, drawn):
    tables = {"paper": [table("a", 100.0, 10.0, 12.0), table("b", 50.0, 20.0, 30.0)],
              "wide": [table("a", 90.0, None, None)]}  # b did not run on wide; a never converged there
    target = plot_summary(tables, tmp_path / "deep" / "summary.png", PROVENANCE)
    assert target == tmp_path / "deep" / "summary.png" and target.exists()
    figure, = drawn
    success, time = figure.axes
    heights = [b.get_height() for b in success.patches]
    assert heights[:2] == [100.0, 90.0] and heights[2] == 50.0 and np.isnan(heights[3])
    xs = [b.get_x() + b.get_width() / 2 for b in success.patches]
    np.testing.assert_allclose(xs, [-0.2, 0.8, 0.2, 1.2])  # two variants: 0.4 wide each, either side
    assert all(b.get_width() == pytest.approx(0.4) for b in success.patches)
    medians = [b.get_height() for b in time.patches]
    assert medians[0] == 10.0 and np.isnan(medians[1]) and medians[2] == 20.0
    whiskers = [c.errorbar.lines[2][0] for c in time.containers if getattr(c, "errorbar", None) is not None]
    spans = sorted((float(seg[0][1]), float(seg[1][1])) for lines in whiskers for seg in lines.get_segments()
                   if len(seg) and np.all(np.isfinite(seg)))
    assert spans == [(10.0, 12.0), (20.0, 30.0)]  # from the median up to the p90
    assert success.get_ylim() == (0, 105) and success.get_title() == "success (converged, true error < tol)"
    assert time.get_ylabel() == "time to converge, s"
    assert time.get_title() == "median time to converge (whisker: p90), over the successes"
    assert [t.get_text() for t in time.get_xticklabels()] == ["paper", "wide"]
    assert all(t.get_rotation() == 30 and t.get_ha() == "right" for t in time.get_xticklabels())
    legend = success.get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["a", "b"] and legend.get_texts()[0].get_fontsize() == 8
    assert footer(figure).get_text() == "suite: s.yaml   commit: abc"
    assert figure.get_size_inches()[1] == 7 and figure.get_size_inches()[0] == 8.0  # 4 bars: the narrowest


def test_a_summary_of_many_bars_is_wider_up_to_sixteen_inches(tmp_path, drawn):
    many = {f"s{i}": [table(f"v{k}", 100.0, 1.0, 2.0) for k in range(10)] for i in range(14)}
    plot_summary({k: many[k] for k in list(many)[:6]}, tmp_path / "a.png")
    plot_summary(many, tmp_path / "b.png")
    assert drawn[0].get_size_inches()[0] == pytest.approx(0.1 * 60 + 3)
    assert drawn[1].get_size_inches()[0] == 16.0
    assert report.report_dir(tmp_path / "x.jsonl") == tmp_path / "x-report"
