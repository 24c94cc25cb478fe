"""`uvs bench`'s numbers on synthetic rows whose answers are worked out by hand: success over
every row (crashed ones included), paired ratios over the seeds both variants won, medians (not
means), p90; and the report's rounding, provenance and code-version note."""

from __future__ import annotations

import json

import pytest

from uvs_core.bench.provenance import describe, git_commit, seed_ranges
from uvs_core.bench.report import (
    J_ERROR_LABEL,
    cdf_points,
    markdown,
    plot_summary,
    significant,
    summarize,
    write_report,
)


def row(variant: str, seed: int, time_s: float | None = None, status: str = "ok", **extra) -> dict:
    """A result row of scenario `s`: time_s None is a finished trial that did not succeed."""
    base = {"key": f"{variant}/s/{seed}", "variant": variant, "scenario": "s", "seed": seed, "status": status,
            "baseline": "base", "code": "c0"}
    if status != "ok":
        return {**base, "error": "RuntimeError: boom"}
    return {**base, "success": time_s is not None, "converged": time_s is not None, "ended_clean": True,
            "time_to_converge_s": time_s, "final_true_error_px": 0.1 * seed + 0.05, "reprobes": seed,
            "J_hat_error_median": 0.01 * (seed + 1), "J_hat_error_max": 0.1 * (seed + 1),
            "compute_ms": 0.5 + seed, "record_lines_lost": 0, "velocity_excess": 0.0,
            "acceleration_excess": 0.0, "position_excess": 0.0, **extra}


def synthetic_rows() -> list[dict]:
    return [
        # base: seeds 0, 1, 2 won in 2, 4, 10 s; seed 3 crashed
        row("base", 0, 2.0), row("base", 1, 4.0), row("base", 2, 10.0), row("base", 3, status="failed"),
        row("v", 0, status="failed"),  # superseded by the rerun of v/s/0 below
        # v: seed 1 finished without success, seed 4 has no baseline row, seed 5 crashed
        row("v", 0, 1.0), row("v", 1, None), row("v", 2, 6.0), row("v", 3, 3.0), row("v", 4, 100.0),
        row("v", 5, status="failed"),
    ]


def test_summarize_counts_every_row_and_takes_medians_and_paired_ratios():
    table = {r["variant"]: r for r in summarize(synthetic_rows())["s"]}
    v, base = table["v"], table["base"]
    assert list(table) == ["base", "v"]
    # v: 6 trials (the rerun of seed 0 replaces its crash), 1 crashed, won 0, 2, 3, 4: 4 of 6, not 4 of 5
    assert (v["trials"], v["failed"]) == (6, 1)
    assert v["success_pct"] == pytest.approx(100 * 4 / 6)
    # won times 1, 3, 6, 100: the median is (3 + 6) / 2 = 4.5 (the mean would be 27.5)
    assert v["time_median_s"] == pytest.approx(4.5)
    # p90, linear between order statistics: position 0.9 * 3 = 2.7, 6 + 0.7 * (100 - 6) = 71.8
    assert v["time_p90_s"] == pytest.approx(71.8)
    # paired over the seeds both won (0 and 2; 1 v lost, 3 base crashed, 4 base lacks):
    # median(1, 6) / median(2, 10) = 3.5 / 6
    assert v["ratio_to_baseline"] == pytest.approx(3.5 / 6)
    # over the won rows 0, 2, 3, 4: true errors 0.05, 0.25, 0.35, 0.45 -> (0.25 + 0.35) / 2
    assert v["true_error_median_px"] == pytest.approx(0.30)
    # over the finished rows 0..4 (seed 1 lost but finished): re-probes 0..4 -> 2; compute 0.5..4.5 -> 2.5
    assert v["reprobes_median"] == 2 and v["compute_ms_median"] == pytest.approx(2.5)
    assert v["J_hat_error_median"] == pytest.approx(0.03) and v["J_hat_error_max"] == pytest.approx(0.5)
    assert (v["converged"], v["ended_clean"]) == (4, 5)

    assert (base["trials"], base["failed"], base["success_pct"]) == (4, 1, 75.0)
    assert base["time_median_s"] == pytest.approx(4.0)  # of 2, 4, 10 (the mean would be 5.33)
    assert base["time_p90_s"] == pytest.approx(8.8)  # position 1.8: 4 + 0.8 * 6
    assert base["ratio_to_baseline"] == pytest.approx(1.0)


def test_a_variant_that_never_won_has_no_times_and_no_ratio():
    rows = [row("base", 0, 2.0), row("v", 0, None), row("v", 1, status="failed")]
    v = summarize(rows)["s"][1]
    assert (v["trials"], v["failed"], v["success_pct"]) == (2, 1, 0.0)
    assert v["time_median_s"] is None and v["time_p90_s"] is None and v["ratio_to_baseline"] is None


def test_the_baseline_argument_overrides_the_rows():
    table = {r["variant"]: r for r in summarize(synthetic_rows(), baseline="v")["s"]}
    # base against v over seeds 0 and 2: median(2, 10) / median(1, 6) = 6 / 3.5
    assert table["base"]["ratio_to_baseline"] == pytest.approx(6 / 3.5)


def test_the_markdown_rounds_to_three_significant_digits():
    text = markdown(summarize(synthetic_rows()))
    assert "| v | 6 (1 crashed) | 66.7 % | 4.5 | 71.8 | 0.583 | 0.3 | 2 | 0.03 | 0.5 | 2.5 |" in text
    assert "| base | 4 (1 crashed) | 75 % | 4 | 8.8 | 1 | 0.15 | 1 | 0.02 | 0.3 | 1.5 |" in text


@pytest.mark.parametrize("value, digits, expected", [
    (0.123456, 3, 0.123), (123456.0, 3, 123000.0), (1.0e-16, 3, 1.0e-16), (71.849, 3, 71.8), (0.0, 3, 0.0),
    (7, 3, 7), (None, 3, None), (float("inf"), 3, float("inf")), (-0.0123456, 4, -0.01235)])
def test_significant_digits(value, digits, expected):
    assert significant(value, digits) == expected


def test_the_time_cdf_rises_from_zero():
    # 4 trials, 2 converged at 3 s and 1 s: 0 until 1 s, 1/4, 1/2 from 3 s on, flat to 5 s
    x, y = cdf_points([3.0, None, 1.0], trials=4, until=5.0)
    assert x.tolist() == [0.0, 1.0, 3.0, 5.0] and y.tolist() == [0.0, 0.25, 0.5, 0.5]
    x, y = cdf_points([], trials=2, until=1.0)  # none converged: a flat line at 0
    assert x.tolist() == [0.0, 1.0] and y.tolist() == [0.0, 0.0]


def test_the_j_error_label_is_mathtext_that_renders():
    from matplotlib.mathtext import MathTextParser
    assert J_ERROR_LABEL.startswith("$") and J_ERROR_LABEL.endswith("$")
    MathTextParser("agg").parse(J_ERROR_LABEL, dpi=72)  # raises ValueError on bad mathtext


def test_the_report_files_carry_provenance_and_no_moment_of_their_own(tmp_path):
    rows = synthetic_rows()
    for r in rows:
        r["provenance"] = {"suite_file": "suites/x.yaml", "suite_digest": "abc", "started": "2030-01-02T03:04:05+00:00",
                           "commit": "0123456789ab", "machine": "Linux, 2 CPUs"}
    rows[0]["provenance"] = {**rows[0]["provenance"], "commit": "ba9876543210"}  # a row of another run
    results = tmp_path / "r.jsonl"
    results.write_text("".join(json.dumps(r) + "\n" for r in rows))
    first = write_report(results)
    assert write_report(results) == first  # the same rows, the same report
    report = tmp_path / "r-report"
    md = (report / "report.md").read_text()
    for line in ("- suite: suites/x.yaml (sha256 abc)", "- trials run: 2030-01-02T03:04:05+00:00",
                 "- commit: ba9876543210; 0123456789ab", "- machine: Linux, 2 CPUs", "- seeds: s: 0-5"):
        assert line in md and f"# {line[2:]}" in (report / "report.csv").read_text()
    from PIL import Image
    description = Image.open(report / "s.png").info["Description"]
    assert "suites/x.yaml (sha256 abc)" in description and "seeds: s: 0-5" in description


def test_rows_without_provenance_say_unknown():
    lines = dict(describe([{"scenario": "s", "seed": 2}, {"scenario": "s", "seed": 0}]))
    assert lines == {"suite": "unknown", "trials run": "unknown", "commit": "unknown", "machine": "unknown",
                     "seeds": "s: 0, 2"}


def test_seed_ranges():
    assert seed_ranges([7, 0, 1, 2, 3, 3, 9, 10]) == "0-3, 7, 9-10" and seed_ranges([]) == ""


def test_the_commit_is_unknown_outside_a_checkout(tmp_path):
    assert git_commit(tmp_path) == "unknown"


def test_the_acceleration_excess_comes_from_every_command_the_arm_received():
    """commands.jsonl: a jump from a stop back to speed counts (the steps' rows alone hide a
    watchdog's zero); a stop itself is sent at once and does not."""
    from uvs_core.bench.trials import safety_metrics
    summary = {"exit_code": 0, "steps": 2, "reprobes": [],
               "safety_limits": {"velocity_rad_s": [1.0], "position_rad": [[-3.0, 3.0]],
                                 "max_acceleration_rad_s2": 4.0, "control_period_s": 0.02}}
    rows = [{"step": 1, "u": [0.2], "q": [0.0], "zero_reason": None},
            {"step": 2, "u": [0.2], "q": [0.0], "zero_reason": None}]
    commands = [{"u": [0.2], "cause": "control"}, {"u": [0.0], "cause": "watchdog"},
                {"u": [0.2], "cause": "control"}, {"u": [0.0], "cause": "halt"}]
    assert safety_metrics(summary, rows)["acceleration_excess"] == 0.0  # the rows show 0.2 then 0.2
    assert safety_metrics(summary, rows, commands)["acceleration_excess"] == pytest.approx(0.2 - 0.08)
    ramped = [{"u": [0.0], "cause": "stop"}, {"u": [0.08], "cause": "control"}, {"u": [1.5], "cause": "probe"}]
    excess = safety_metrics(summary, rows, ramped)
    assert excess["acceleration_excess"] == pytest.approx(1.42 - 0.08)  # 0.08 -> 1.5 in one period
    assert excess["velocity_excess"] == pytest.approx(0.5)


def test_the_summary_figure_is_drawn_from_the_tables_alone_and_the_same_each_time(tmp_path):
    """The figure a results page shows comes from a published results file's tables: the same
    tables give the same bytes (no creation time in the file), and `uvs bench report` writes it."""
    from PIL import Image
    tables = summarize(synthetic_rows())
    first = plot_summary(tables, tmp_path / "a.png", [("suite", "x.yaml")])
    second = plot_summary(json.loads(json.dumps(tables)), tmp_path / "b.png", [("suite", "x.yaml")])
    assert first.read_bytes() == second.read_bytes()
    assert Image.open(first).info["Description"] == "suite: x.yaml"
    results = tmp_path / "r.jsonl"
    results.write_text("".join(json.dumps(r) + "\n" for r in synthetic_rows()))
    assert str(tmp_path / "r-report" / "summary.png") in write_report(results)
