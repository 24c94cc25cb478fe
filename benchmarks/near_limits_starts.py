"""Writes benchmarks/suites/near_limits.yaml: seeded starts with the last wrist joint near its limit.

The start distribution (seed k of 0..N-1, numpy default_rng(k)):
  - q6 = -2 pi + U(0.05, 0.5) rad: within 0.5 rad of sapien_arm's lower limit -2 pi. The goal's
    q6* = -0.273 is the same view as q6* - 2 pi = -6.556, past the limit and 0.32-0.77 rad away the
    short way (a roll of 18-44 deg about the optical axis), so the law turns the wrist into its limit;
  - joints 1-5 the goal's + U(-0.05, 0.05) rad each (the camera a few cm and degrees off the goal's view).
Run `python benchmarks/near_limits_starts.py [N]` to write the suite again (default N = 20).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

GOAL = np.array([-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880])  # examples/four_dots_fast.yaml
SUITE = Path(__file__).resolve().parent / "suites" / "near_limits.yaml"

HEADER = """\
# yaml-language-server: $schema=../../schemas/suite.schema.json
#
# Starts with the last wrist joint near its limit, the goal past it the short way (written by
# benchmarks/near_limits_starts.py, which documents the distribution): q6 = -2 pi + U(0.05, 0.5)
# rad, joints 1-5 the goal's + U(-0.05, 0.05) rad. The goal's q6* - 2 pi is past the limit, 18-44
# deg of roll away the short way: the law turns the wrist into its limit. `fast` is
# examples/four_dots_fast.yaml as it is (a blocked run ends with exit 3); `unwind` turns the
# wrist by 2 pi away from its limit and goes on (task.limits.unwind, docs/limits.md).
#
#   uvs bench benchmarks/suites/near_limits.yaml --jobs 2
name: near_limits
pipeline: ../../examples/four_dots_fast.yaml
world: projected
set: [task.max_steps=3000]
trials: 1
baseline: fast
variants:
  - name: fast
    set: [task.limits.unwind=false]
  - name: unwind
    set: [task.limits.unwind=true]
scenarios:
"""


def start(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = GOAL + rng.uniform(-0.05, 0.05, 6)
    q[5] = -2 * math.pi + rng.uniform(0.05, 0.5)
    return q


def main(n: int) -> None:
    lines = [f"  - {{name: s{seed:02d}, set: [\"task.start.joints={np.round(start(seed), 6).tolist()}\"]}}"
             for seed in range(n)]
    SUITE.write_text(HEADER + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
