# yaml-language-server: $schema=../../schemas/suite.schema.json
#
# 150 and 180 deg rotations about the optical axis (Chaumette's conundrum: the plain image-based
# law on 4 points backs the camera away along its axis instead of turning it), with small
# perturbations: roll within 2 deg of the task's, tilt up to 2 deg, 1 cm sideways, 0.50-0.52 m
# from the board (the goal's view is from 0.5 m). `plain` is examples/four_dots_fast.yaml as it
# is; `path` servos through intermediate image goals at most 30 deg of rotation apart
# (task.path, docs/limits.md). benchmarks/large_rotation_retreat.py reads the kept runs and
# writes each trial's largest camera retreat along the goal's optical axis.
#
#   uvs bench benchmarks/suites/large_rotation.yaml --jobs 2
#   python benchmarks/large_rotation_retreat.py bench-out/large_rotation.jsonl
name: large_rotation
pipeline: ../../examples/four_dots_fast.yaml
world: projected
set: [task.max_steps=3000]
trials: 10
baseline: plain
keep_runs: all
variants:
  - name: plain
  - name: path
    set: ["task.path={max_rotation_deg: 30}"]
scenarios:
  - name: roll150
    start: {random: {roll_deg: [148, 152], tilt_deg: 2, lateral_m: 0.01, distance_m: [0.50, 0.52], margin_px: 20}}
  - name: roll180
    start: {random: {roll_deg: [178, 182], tilt_deg: 2, lateral_m: 0.01, distance_m: [0.50, 0.52], margin_px: 20}}
