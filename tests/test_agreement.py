"""The projection backend keeps agreeing with the renderer: the same two wide seeds of the fast
pipeline and the calibrated baseline on both worlds, compared as benchmarks/agreement.py
compares 50 (uvs_core/bench/agreement.py: successes, paired median time, median J_hat error)."""

import pytest
from checkout import ROOT

from uvs_core.bench.agreement import compare, run_worlds

SUITE = ROOT / "benchmarks" / "suites" / "agreement.yaml"


@pytest.mark.sim
@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="not yet: on these seeds the projected world converges 6 and 11 % later "
                   "than the rendered one (the tolerance is 3 %), and the oracle's J_hat error is ~0 on both, so its "
                   "relative difference is not meaningful; when they agree this test passes and the mark must go")
def test_projected_trials_agree_with_rendered_ones(uvs_host, tmp_path):
    table = compare(run_worlds(SUITE, uvs_host, 2, ["fast", "oracle"], tmp_path))
    for variant, entry in table.items():
        assert entry["trials"] == 2
        assert entry["agrees"] == {"success": True, "time": True, "J_hat_error": True}, (variant, entry)
        assert entry["projected"]["successes"] == entry["rendered"]["successes"] == 2, (variant, entry)
        assert entry["speedup"] > 5, (variant, entry)  # the reason the backend exists
