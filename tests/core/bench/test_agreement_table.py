"""The agreement table (uvs_core/bench/agreement.py) on made-up rows of both worlds, every number
worked out by hand: successes, the paired median time over the seeds both converged on, the
median J_hat error's relative difference, trials per core-hour, and each tolerance at its edge.
The suite trials of both worlds (world_trials) from a projected-world-capable suite, without
rendering anything."""

from __future__ import annotations

import pytest

from uvs_core.bench import agreement
from uvs_core.bench.agreement import TOLERANCE, agrees, compare


def row(variant, seed, success, time=None, j=None, cpu=None, scenario="wide"):
    found = {"variant": variant, "scenario": scenario, "seed": seed, "success": success, "time_to_converge_s": time,
             "J_hat_error_median": j}
    if cpu is not None:
        found["cpu_s"] = cpu
    return found


ROWS = {
    "rendered": [row("fast", 0, True, 10.0, 0.10, cpu=30.0), row("fast", 1, True, 20.0, 0.20, cpu=34.0),
                 row("fast", 2, False, None, 0.40, cpu=38.0), row("fast", 3, True, 40.0, None, cpu=30.0),
                 row("fast", 9, True, 1.0, 0.01, cpu=30.0),  # no projected twin: left out
                 row("oracle", 0, True, 8.0, None, cpu=20.0)],
    "projected": [row("fast", 0, True, 11.0, 0.12, cpu=0.3), row("fast", 1, False, None, 0.30, cpu=0.4),
                  row("fast", 2, True, 30.0, 0.50, cpu=0.5), row("fast", 3, True, 36.0, 0.05, cpu=0.4),
                  row("oracle", 0, True, 8.4, None, cpu=0.2)],
}


@pytest.fixture(scope="module")
def table():
    return compare(ROWS)


def test_each_worlds_numbers_over_the_seeds_both_ran(table):
    fast = table["fast"]
    assert fast["trials"] == 4  # seed 9 ran on one world only
    rendered, projected = fast["rendered"], fast["projected"]
    assert (rendered["successes"], projected["successes"]) == (3, 3)
    assert rendered["failed"] == [2] and projected["failed"] == [1]
    assert rendered["median_time_s"] == 20.0  # of 10, 20, 40 (the failed seed has no time)
    assert projected["median_time_s"] == 30.0  # of 11, 30, 36
    assert rendered["median_J_hat_error"] == pytest.approx(0.20)  # of 0.1, 0.2, 0.4 (seed 3 has none)
    assert projected["median_J_hat_error"] == pytest.approx(0.21)  # of 0.12, 0.3, 0.5, 0.05
    assert rendered["cpu_s_per_trial"] == pytest.approx(33.0) and projected["cpu_s_per_trial"] == pytest.approx(0.4)
    assert rendered["trials_per_core_hour"] == pytest.approx(3600 / 33.0)
    assert projected["trials_per_core_hour"] == pytest.approx(9000.0)


def test_differences_are_paired_over_the_seeds_both_converged_on(table):
    fast = table["fast"]
    assert fast["success_difference"] == 0
    # seeds 0 and 3 converged on both: 11/10 - 1 = +0.10, 36/40 - 1 = -0.10; median 0
    assert fast["paired_median_time_relative"] == pytest.approx(0.0, abs=1e-12)
    assert fast["J_hat_error_relative"] == pytest.approx(0.21 / 0.20 - 1)
    assert fast["speedup"] == pytest.approx(33.0 / 0.4)
    assert fast["agrees"] == {"success": True, "time": True, "J_hat_error": True}
    oracle = table["oracle"]
    assert oracle["paired_median_time_relative"] == pytest.approx(8.4 / 8.0 - 1)
    assert oracle["J_hat_error_relative"] is None and oracle["rendered"]["median_J_hat_error"] is None
    assert oracle["agrees"] == {"success": True, "time": False, "J_hat_error": True}  # 5 % > 3 %
    assert list(table) == ["fast", "oracle"]  # in the rendered rows' order


def test_rows_without_cpu_time_leave_the_speed_out():
    rows = {world: [{k: v for k, v in r.items() if k != "cpu_s"} for r in ROWS[world]] for world in ROWS}
    fast = compare(rows)["fast"]
    assert fast["rendered"]["cpu_s_per_trial"] is None and fast["rendered"]["trials_per_core_hour"] is None
    assert fast["speedup"] is None


def test_nothing_converged_on_both_gives_no_paired_time():
    rows = {"rendered": [row("a", 0, True, 5.0, 0.1)], "projected": [row("a", 0, False, None, 0.1)]}
    entry = compare(rows)["a"]
    assert entry["paired_median_time_relative"] is None and entry["projected"]["median_time_s"] is None
    assert entry["success_difference"] == -1 and entry["agrees"]["time"]


def entry(success_difference=0, time_relative=0.0, j_relative=0.0):
    return {"success_difference": success_difference, "paired_median_time_relative": time_relative,
            "J_hat_error_relative": j_relative}


@pytest.mark.parametrize("changed, key, inside, outside", [
    ("success_difference", "success", 2, 3), ("success_difference", "success", -2, -3),
    ("time_relative", "time", 0.03, 0.0301), ("time_relative", "time", -0.03, -0.0301),
    ("j_relative", "J_hat_error", 0.10, 0.1001), ("j_relative", "J_hat_error", -0.10, -0.1001)])
def test_each_tolerance_holds_at_its_edge_and_fails_past_it(changed, key, inside, outside):
    assert agrees(entry(**{changed: inside}))[key]
    assert not agrees(entry(**{changed: outside}))[key]
    assert TOLERANCE == {"success_difference": 2, "time_relative": 0.03, "J_hat_error_relative": 0.10}


def test_a_relative_difference_needs_both_numbers_and_a_nonzero_base():
    assert agreement._relative(None, 1.0) is None and agreement._relative(1.0, None) is None
    assert agreement._relative(1.0, 0.0) is None
    assert agreement._relative(3.0, 2.0) == 0.5 and type(agreement._relative(3, 2)) is float


SUITE = agreement.Path(__file__).resolve().parents[3] / "benchmarks" / "suites" / "agreement.yaml"


@pytest.mark.parametrize("world", ["rendered", "projected"])
def test_the_trials_of_a_world_are_the_suites_on_that_world_kept_in_memory(uvs_host, tmp_path, world):
    trials = agreement.world_trials(SUITE, uvs_host, world, 2, ["fast", "oracle"], tmp_path)
    assert [t.key for t in trials] == ["fast/wide/0", "oracle/wide/0", "fast/wide/1", "oracle/wide/1"]  # seed by seed
    assert all(t.keep_run == "none" and t.runs_dir == str(tmp_path / world) for t in trials)
    on_projection = all("arm.type=projected_arm" in t.overrides for t in trials)
    assert on_projection == (world == "projected")
    every = agreement.world_trials(SUITE, uvs_host, world, 1, None, tmp_path)
    assert [t.variant for t in every] == ["fast", "kalman_levers", "broyden", "rls", "oracle", "paper"]


def test_both_worlds_run_every_trial_with_its_cpu_time(uvs_host, tmp_path, monkeypatch):
    ran = []

    def fake_run(trial):
        ran.append((trial.runs_dir, trial.key))
        return {**trial.head(), "status": "ok"}
    monkeypatch.setattr(agreement, "run_trial", fake_run)
    rows = agreement.run_worlds(SUITE, uvs_host, 1, ["rls"], tmp_path)
    assert ran == [(str(tmp_path / "rendered"), "rls/wide/0"), (str(tmp_path / "projected"), "rls/wide/0")]
    assert list(rows) == ["rendered", "projected"]
    assert all(len(rows[w]) == 1 and rows[w][0]["cpu_s"] >= 0 and rows[w][0]["variant"] == "rls" for w in rows)
