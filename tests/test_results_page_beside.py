"""benchmarks/results_page.py --beside: two one-variant suites of the same scenarios side by side
(a fault suite on the marker pipeline beside the dots'), values from the results files."""

from __future__ import annotations

import pytest
from checkout import ROOT, load_script

PAGE = load_script(ROOT / "benchmarks" / "results_page.py")


def suite(name, variant, rows):
    tables = {scenario: [{"variant": variant, **row}] for scenario, row in rows.items()}
    return {"suite": name, "command": f"uvs bench {name}.yaml", "trials": 40, "date": "2026-12-24 10:00:00 UTC",
            "machine": {"cpus": 2}, "tables": tables}


def test_each_scenario_is_one_row_with_both_suites_and_the_ratio_of_their_medians():
    mine = suite("markers_faults", "marker", {
        "no_faults": {"trials": 20, "success_pct": 100.0, "time_median_s": 21.0, "reprobes_median": 0.0,
                      "ended_clean": 20, "record_lines_lost": 0, "velocity_excess": 0.0,
                      "acceleration_excess": 1.1e-16, "position_excess": 0.0},
        "noise_2": {"trials": 20, "success_pct": 75.0, "time_median_s": None, "reprobes_median": 0.0,
                    "ended_clean": 20, "record_lines_lost": 0, "velocity_excess": 0.0,
                    "acceleration_excess": 0.0, "position_excess": 0.0}})
    dots = suite("camera_faults", "fast", {"no_faults": {"trials": 20, "success_pct": 95.0, "time_median_s": 20.0},
                                           "noise_2": {"trials": 20, "success_pct": 100.0, "time_median_s": 19.5}})
    text = PAGE.beside_page(mine, dots, "# Intro\n")
    assert text.startswith("# Intro\n")
    assert "Suite `markers_faults`" in text and "Suite `camera_faults`" in text
    header = next(line for line in text.splitlines() if line.startswith("| scenario"))
    assert "marker success %" in header and "fast success %" in header and "ratio of the medians" in header
    rows = {line.split(" | ")[0][2:]: line.split(" | ") for line in text.splitlines() if line.startswith("| no_faults")
            or line.startswith("| noise_2")}
    assert rows["no_faults"][1:7] == ["20", "100", "95", "21.00", "20.00", "1.05"]
    assert rows["noise_2"][1:7] == ["20", "75", "100", "–", "19.50", "–"]  # no successes: no median time
    assert rows["no_faults"][-2] == "1.1e-16"


def test_a_suite_of_two_variants_is_refused():
    two = suite("x", "a", {"s": {"trials": 1}})
    two["tables"]["s"].append({"variant": "b", "trials": 1})
    with pytest.raises(SystemExit, match="one variant each"):
        PAGE.beside_page(two, suite("y", "c", {"s": {"trials": 1}}), "")
