# yaml-language-server: $schema=../../schemas/suite.schema.json
#
# Tracking a moving target (docs/tracking.md): examples/track_moving.yaml (the projection
# backend, lockstep) with the board at about 10, 30, 60 and 100 px/s in the image (1200 px/s per
# m/s at the goal view), added camera latency 0 / 33 / 66 ms (the fault camera's latency, on from
# the first frame), each with feed-forward (tracking_kalman + proportional feed_forward), without
# it (today's pipeline: kalman and the plain law) and with the tracking oracle (true J and true
# target velocity, fed forward); and a realtime run of the 30 px/s case. Each run's summary.json
# carries the tracking score. The target starts at 4 s of sim time: 0.56 s after the first
# control step of the uncalibrated cells at 0 ms latency (their exploratory moves end at 3.44 s),
# and the oracle's start is moved to match; with latency their moves end later (3.88 s at 33 ms,
# 4.32 s at 66 ms), so their target starts earlier into their track than the oracle's.
# benchmarks/tracking_bench.py runs the same grid in one process with every cell's start matched
# to its own first step, and writes the table (benchmarks/results/tracking.json).
#
#   uvs bench benchmarks/suites/tracking.yaml --jobs 2
#
name: tracking
pipeline: ../../examples/track_moving.yaml
set: [record.plots=false]
trials: 1
baseline: feed_forward
variants:
  - name: feed_forward
  - name: no_feed_forward
    set: ["estimator={type: kalman, measurement_noise_px: 0.05}", controller.feed_forward=false]
  - name: oracle                   # no exploratory moves (3.44 s of them for the others): its target
    set: ["estimator={type: tracking_oracle}", arm.world.target_motion.start_s=0.56]  # starts as long into the track
scenarios:
  - {name: px10_lat0, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.008333]"]}
  - {name: px30_lat0, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.025]"]}
  - {name: px60_lat0, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.05]"]}
  - {name: px100_lat0, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.083333]"]}
  - {name: px10_lat33, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.008333]", faults.camera.latency.rate=1.0,
                             faults.camera.latency.delay_s=0.033, faults.camera.latency.duration_s=1000]}
  - {name: px30_lat33, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.025]", faults.camera.latency.rate=1.0,
                             faults.camera.latency.delay_s=0.033, faults.camera.latency.duration_s=1000]}
  - {name: px60_lat33, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.05]", faults.camera.latency.rate=1.0,
                             faults.camera.latency.delay_s=0.033, faults.camera.latency.duration_s=1000]}
  - {name: px100_lat33, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.083333]", faults.camera.latency.rate=1.0,
                              faults.camera.latency.delay_s=0.033, faults.camera.latency.duration_s=1000]}
  - {name: px10_lat66, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.008333]", faults.camera.latency.rate=1.0,
                             faults.camera.latency.delay_s=0.066, faults.camera.latency.duration_s=1000]}
  - {name: px30_lat66, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.025]", faults.camera.latency.rate=1.0,
                             faults.camera.latency.delay_s=0.066, faults.camera.latency.duration_s=1000]}
  - {name: px60_lat66, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.05]", faults.camera.latency.rate=1.0,
                             faults.camera.latency.delay_s=0.066, faults.camera.latency.duration_s=1000]}
  - {name: px100_lat66, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.083333]", faults.camera.latency.rate=1.0,
                              faults.camera.latency.delay_s=0.066, faults.camera.latency.duration_s=1000]}
  - {name: px30_realtime, set: ["arm.world.target_motion.velocity_m_s=[0.0, 0.025]", schedule.mode=realtime]}
