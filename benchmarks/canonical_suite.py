"""Write benchmarks/suites/canonical.yaml from the canonical tasks
(plugins/sapien_sim/geometry/canonical.py): each task's goal and start joints, for the camera on
the hand and on its stand. Rerun after changing a task, the URDF or the world layout.

    python benchmarks/canonical_suite.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uvs_plugins.sapien_sim.geometry.canonical import canonical_tasks, task_joints
from uvs_plugins.sapien_sim.geometry.eye_to_hand import DESIRED_SEED as EYE_TO_HAND_SEED
from uvs_plugins.sapien_sim.geometry.scenario import DESIRED_SEED
from uvs_plugins.sapien_sim.geometry.world_config import WorldGeometry

SUITE = Path(__file__).resolve().parent / "suites" / "canonical.yaml"
MOUNTS = {"hand": ([], DESIRED_SEED),
          "fixed": (["arm.world.camera_mount=fixed", "controller.blend_mismatch=0.2"], EYE_TO_HAND_SEED)}
HEAD = """# yaml-language-server: $schema=../../schemas/suite.schema.json
# The field's canonical tasks (docs/results-canonical.md; the tasks: plugins/sapien_sim/geometry/
# canonical.py), written by benchmarks/canonical_suite.py: do not edit the joints by hand. Each
# task for the camera on the hand (_hand) and on its stand (_fixed: eye-to-hand, the blend trusting
# J* where J_hat agrees, as examples/eye_to_hand.yaml), every built-in estimator in the fast
# pipeline and the oracle, on the projection backend. One trial each: the starts are fixed, the
# seed only moves the measurement noise.
#
#   uvs bench benchmarks/suites/canonical.yaml --jobs 2
#   python benchmarks/publish_results.py bench-out/canonical.jsonl --command "uvs bench ..."
#   python benchmarks/results_page.py benchmarks/results/canonical.json docs/results-canonical.md
#       --intro benchmarks/results/canonical.intro.md
name: canonical
pipeline: ../../examples/four_dots_fast.yaml
world: projected
set: [task.max_steps=2500, schedule.reprobe_on_stall=false]
trials: 1
baseline: oracle
variants:
  - name: fast                      # robust_kalman
  - {name: kalman, set: ["estimator={type: kalman}"]}
  - {name: adaptive_kalman, set: ["estimator={type: adaptive_kalman, method: fading}"]}
  - {name: broyden, set: ["estimator={type: broyden}"]}
  - {name: rls, set: ["estimator={type: rls}"]}
  - {name: windowed_ls, set: ["estimator={type: windowed_ls}"]}
  - {name: tracking_kalman, set: ["estimator={type: tracking_kalman}"]}   # the moving-target estimators,
  - {name: dynamic_broyden, set: ["estimator={type: dynamic_broyden}"]}   # here on a still target
  - {name: oracle, set: ["estimator={type: oracle}", excitation.amplitude=0]}
  - {name: fast_path, set: ["task.path={}"]}   # through intermediate image goals (task.path, docs/limits.md)
  - {name: oracle_path, set: ["estimator={type: oracle}", excitation.amplitude=0, "task.path={}"]}
scenarios:
"""


def joints(q: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.6f}" for v in q) + "]"


def main() -> None:
    lines = [HEAD.rstrip("\n")]
    for task in canonical_tasks():
        for mount, (overrides, seed) in MOUNTS.items():
            geometry = WorldGeometry(task.world_config(mount))
            try:
                desired, start = task_joints(geometry, task, seed)
            except RuntimeError:
                lines.append(f"  # {task.name}_{mount}: the arm cannot reach the start ({task.about})")
                continue
            sets = [*overrides, *task.sets(mount), f"task.desired.from_joints={joints(desired)}",
                    f"task.start.joints={joints(start)}"]
            lines.append(f"  - name: {task.name}_{mount}          # {task.about}")
            lines.append("    set:")
            lines += [f"      - \"{item}\"" for item in sets]
    SUITE.write_text("\n".join(lines) + "\n")
    print(f"wrote {SUITE}")


if __name__ == "__main__":
    main()
