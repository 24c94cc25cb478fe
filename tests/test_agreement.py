"""The projection backend keeps agreeing with the renderer: two wide seeds of the fast pipeline
and of the oracle on both worlds, compared as benchmarks/agreement.py compares 50
(uvs_core/bench/agreement.py: successes, paired median time, median J_hat error).

Two seeds cannot hold the 50-seed tolerances (3 % on the paired median time, 10 % on the median
J_hat error): one seed's pair scatters. On the committed 50-seed table
(benchmarks/results/agreement.json) the per-seed paired time difference of fast has a standard
deviation of 1.4 % and is at most 5.1 % (seed 25, whose path passes near the image border; 3.6 %
on seed 1); its per-seed J_hat error difference is within 16 % on 47 of the 50 seeds. The bounds
here are set beyond that scatter for seeds 0 and 1, so that the test fails when the two worlds
drift apart rather than when a seed is unlucky."""

import pytest
from checkout import ROOT

from uvs_core.bench.agreement import compare, run_worlds

SUITE = ROOT / "benchmarks" / "suites" / "agreement.yaml"
PAIRED_TIME_BOUND = 0.05
J_HAT_ERROR_BOUND = 0.30  # relative, of the two seeds' medians; not for the oracle, whose error is ~0 on both


@pytest.mark.sim
@pytest.mark.slow
def test_projected_trials_agree_with_rendered_ones(uvs_host, tmp_path):
    table = compare(run_worlds(SUITE, uvs_host, 2, ["fast", "oracle"], tmp_path))
    assert set(table) == {"fast", "oracle"}
    for variant, entry in table.items():
        assert entry["trials"] == 2
        assert entry["projected"]["successes"] == entry["rendered"]["successes"] == 2, (variant, entry)
        assert abs(entry["paired_median_time_relative"]) < PAIRED_TIME_BOUND, (variant, entry)
        assert entry["speedup"] > 5, (variant, entry)  # the reason the backend exists
    assert abs(table["fast"]["J_hat_error_relative"]) < J_HAT_ERROR_BOUND, table["fast"]
