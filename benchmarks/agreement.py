"""The projection backend against the renderer, trial by trial (uvs_core/bench/agreement.py):
benchmarks/suites/agreement.yaml's variants on the same wide seeds on both worlds, one trial
after the other in this process (CPU seconds per trial measured side by side).

    .venv/bin/python benchmarks/agreement.py [--seeds 50] [--variants fast oracle ...]

Writes benchmarks/results/agreement.json. The issue's size, 50 seeds x 6 variants, needs ~300
rendered trials: ~2.5 h of one core.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from results_file import write_results

from uvs_core.bench.agreement import TOLERANCE, compare, run_worlds
from uvs_core.host import PluginHost

SUITE = Path(__file__).resolve().parent / "suites" / "agreement.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--variants", nargs="*", help="default: every variant of the suite")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as runs:
        rows = run_worlds(SUITE, PluginHost(), args.seeds, args.variants, Path(runs))
    table = compare(rows)
    for variant, entry in table.items():
        r, p = entry["rendered"], entry["projected"]
        print(f"{variant:14s} success {r['successes']}/{p['successes']} of {entry['trials']}  time "
              f"{r['median_time_s']}/{p['median_time_s']} s (paired {entry['paired_median_time_relative']})  "
              f"J err {r['median_J_hat_error']}/{p['median_J_hat_error']}  speedup {entry['speedup']}  "
              f"agrees {entry['agrees']}")
    keep = ("variant", "seed", "success", "time_to_converge_s", "J_hat_error_median", "steps", "cpu_s", "error")
    write_results("agreement", {"seeds": args.seeds, "tolerance": TOLERANCE, "table": table,
                                "trials": {world: [{k: row.get(k) for k in keep} for row in world_rows]
                                           for world, world_rows in rows.items()}},
                  note="rendered / projected per variant on the same wide seeds, one after the other on one core")


if __name__ == "__main__":
    main()
