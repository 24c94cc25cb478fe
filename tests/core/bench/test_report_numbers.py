"""The report's safety and excursion columns, its whole markdown text, the text `uvs bench report`
prints and the CDF's edge cases: each worked out by hand on synthetic rows."""

from __future__ import annotations

import math

import pytest
from test_report import row, synthetic_rows

from uvs_core.bench.report import _mixed_code_note, cdf_points, markdown, summarize, write_report
from uvs_core.bench.results import ResultsFile


def test_the_safety_columns_take_the_largest_excess_and_the_sum_of_lost_lines():
    rows = [row("v", 0, 2.0, velocity_excess=0.25, acceleration_excess=None, position_excess=float("nan"),
                record_lines_lost=2, feature_excursion_px=10.0, camera_translation_excursion_m=0.1),
            row("v", 1, None, velocity_excess=0.5, acceleration_excess=0.125, record_lines_lost=None,
                feature_excursion_px=30.0, camera_translation_excursion_m=0.3),
            row("v", 2, 3.0, velocity_excess=0.125, acceleration_excess=0.0, record_lines_lost=1,
                feature_excursion_px=20.0),
            row("v", 3, status="failed")]  # a crashed trial has no numbers
    v, = summarize(rows)["s"]
    assert (v["velocity_excess"], v["acceleration_excess"], v["position_excess"]) == (0.5, 0.125, 0.0)
    assert v["record_lines_lost"] == 3  # 2 + nothing recorded + 1
    assert v["feature_excursion_px_median"] == 20.0  # of the finished trials, lost ones too
    assert v["camera_translation_excursion_m_median"] == pytest.approx(0.2)  # the rows that have it
    assert v["camera_rotation_excursion_deg_median"] is None and v["joint_limit_margin_rad_median"] is None


def test_a_variant_whose_trials_all_crashed_has_no_numbers():
    v, = summarize([row("v", 0, status="failed"), row("v", 1, status="failed")], baseline="v")["s"]
    assert (v["trials"], v["failed"], v["success_pct"]) == (2, 2, 0.0)
    assert v["J_hat_error_max"] is None and v["velocity_excess"] is None and v["record_lines_lost"] == 0


def test_rows_that_name_no_baseline_have_no_ratio():
    rows = [{**r, "baseline": None} for r in synthetic_rows()]
    assert all(r["ratio_to_baseline"] is None for r in summarize(rows)["s"])


def test_the_whole_markdown_of_a_scenario():
    rows = [row("base", 0, 2.0), row("v", 0, None, velocity_excess=0.5), row("v", 1, status="failed")]
    text = markdown(summarize(rows), [("suite", "x.yaml"), ("commit", "abc")])
    assert text == "\n".join([
        "- suite: x.yaml", "- commit: abc", "",
        "### scenario `s`", "",
        "| variant | trials | success | median time s | p90 time s | ratio to baseline | median true error px "
        "| median re-probes | median ‖Ĵ−J‖/‖J‖ | max ‖Ĵ−J‖/‖J‖ | est+ctrl ms/step |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
        "| base | 1 | 100 % | 2 | 2 | 1 | 0.05 | 0 | 0.01 | 0.1 | 0.5 |",
        "| v | 2 (1 crashed) | 0 % | - | - | - | - | 0 | 0.01 | 0.1 | 0.5 |",
        "",
        "| variant | trials | converged | ended clean, arm stopped | record lines lost | max velocity excess rad/s "
        "| max acceleration excess rad/s per step | max position excess rad |",
        "|---|---|---|---|---|---|---|---|",
        "| base | 1 | 1 | 1 | 0 | 0 | 0 | 0 |",
        "| v | 2 | 0 | 1 | 0 | 0.5 | 0 | 0 |",
        ""])
    assert markdown(summarize(rows)).startswith("### scenario `s`\n\n| variant |")  # no provenance, no blank line


def test_uvs_bench_report_names_its_baseline_results_and_files(tmp_path):
    results = tmp_path / "r.jsonl"
    for r in synthetic_rows():
        ResultsFile(results).append(r)
    text = write_report(results, baseline="v")
    out = tmp_path / "r-report"
    assert text.startswith(f"- results: {results}\n")
    assert "| base | 4 (1 crashed) | 75 % | 4 | 8.8 | 1.71 |" in text  # against v: 6 / 3.5
    assert text.endswith(f"\nreport files: {out / 'report.md'}, {out / 'report.csv'}, {out / 'summary.png'}, "
                         f"{out / 's.png'}")
    assert (out / "report.md").read_text() in text


def test_the_code_version_note_lists_each_mix():
    rows = [{"variant": "v", "scenario": "a", "code": "c1"}, {"variant": "v", "scenario": "a", "code": "c2"},
            {"variant": "w", "scenario": "b", "code": "c3"}, {"variant": "w", "scenario": "b", "code": "c1"}]
    assert _mixed_code_note(rows) == (
        "note: rows of the same variant come from 3 versions of the code (v in a: c1, c2; w in b: c1, c3); "
        "rerun the suite to bring every trial to the current one\n\n")


def test_the_cdf_reaches_its_last_time_past_until_and_a_single_trial_climbs_to_one():
    x, y = cdf_points([3.0], trials=1, until=2.0)
    assert list(x) == [0.0, 3.0, 3.0] and list(y) == [0.0, 1.0, 1.0]
    x, y = cdf_points([], trials=1, until=0.5)  # none converged, a short axis: flat at 0 to `until`
    assert list(x) == [0.0, 0.5] and list(y) == [0.0, 0.0]
    assert math.isclose(cdf_points([1.0, 2.0], trials=4, until=2.0)[1][-1], 0.5)
