# yaml-language-server: $schema=../../schemas/suite.schema.json
#
# The worst fault classes of camera_faults.yaml again on the realtime schedule (threads on the
# wall clock, the render in a child process), 5 seeds each, side by side with the same seeds
# without faults. On the wall clock a run is not deterministic and its timing depends on the
# machine's load: run it with --jobs 1 on an otherwise quiet machine.
#
#   uvs bench benchmarks/suites/camera_faults_realtime.yaml --jobs 1
#
name: camera_faults_realtime
pipeline: ../../examples/four_dots_fast.yaml
set: [task.max_steps=2500, record.plots=false, schedule.mode=realtime]
trials: 5
baseline: fast_realtime
variants:
  - name: fast_realtime
scenarios:
  - name: no_faults
  - name: drop_10pct
    set: [faults.camera.drop.rate=0.1]
  - name: occlusion_1s_one_dot
    set: [faults.camera.occluder.start_s=5, faults.camera.occluder.duration_s=1]
  - name: freeze
    set: [faults.camera.freeze.rate=0.01, faults.camera.freeze.frames=5]
  - name: latency_spikes
    set: [faults.camera.latency.rate=0.005, faults.camera.latency.delay_s=0.1, faults.camera.latency.duration_s=0.5]
  - name: occlusion_3s_one_dot
    set: [faults.camera.occluder.start_s=5, faults.camera.occluder.duration_s=3]
