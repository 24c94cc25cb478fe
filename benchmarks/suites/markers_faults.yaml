# yaml-language-server: $schema=../../schemas/suite.schema.json
#
# The camera fault suite (benchmarks/suites/camera_faults.yaml: each fault class alone, 20 seeds,
# the paper's start) on the marker pipeline (examples/marker.yaml: an AprilTag's 4 corners, the
# markers extractor), so that its table can be read beside the dots' (docs/results-markers.md).
# The classes with targets come first: the short occlusion, the border distractor and 10 % frame
# drops must each converge in >= 95 % of the seeds, and no class may exceed a limit or lose a
# record line. The occluder hides one of the tag's bright regions, chosen at random: a white cell or
# the white margin around the tag (140 px across at t = 5 s in one seed's view), hence a 200 px
# disc, where the dots' 60 px could not hide the margin; the whole tag, not one corner, is lost
# while it passes. Rendered at supersample 4: ~4-6 h of one core.
#
#   nice -n 10 uvs bench benchmarks/suites/markers_faults.yaml --jobs 1
#
# The servo loop starts 2.9 s after the goal image (t = 0), so faults that last start later.
name: markers_faults
pipeline: ../../examples/marker.yaml
set: [task.max_steps=2500, record.plots=false]
trials: 20
baseline: marker
variants:
  - name: marker
scenarios:
  - name: no_faults
  - name: occlusion_1s_one_dot        # a 200 px disc crosses the tag from t = 5 s for 1 s
    set: [faults.camera.occluder.start_s=5, faults.camera.occluder.duration_s=1, faults.camera.occluder.size_px=200]
  - name: distractor_border           # a static 8 px blob on the border, from when the servo loop runs
    set: [faults.camera.distractor.radius_px=8, faults.camera.distractor.start_s=3.5]
  - name: drop_10pct                  # 10 % of reads deliver nothing new
    set: [faults.camera.drop.rate=0.1]
  - name: freeze                      # 1 % of frames start a 5-frame freeze
    set: [faults.camera.freeze.rate=0.01, faults.camera.freeze.frames=5]
  - name: latency_spikes              # 0.5 % of frames start 0.5 s of 0.1 s extra latency
    set: [faults.camera.latency.rate=0.005, faults.camera.latency.delay_s=0.1, faults.camera.latency.duration_s=0.5]
  - name: noise_2                     # Gaussian pixel noise, sigma 2 grey levels
    set: [faults.camera.noise.sigma=2]
  - name: brightness_steps            # 0.5 % of frames start 1 s at 0.6 x brightness
    set: [faults.camera.brightness.rate=0.005, faults.camera.brightness.gain=0.6]
  - name: blur                        # 1 % of frames start 5 frames of sigma 2 px blur
    set: [faults.camera.blur.rate=0.01, faults.camera.blur.sigma_px=2]
  - name: distractor_inside_moving    # a 5 px blob inside from t = 4 s, moving at 40 px/s
    set: [faults.camera.distractor.radius_px=5, faults.camera.distractor.place=inside,
          faults.camera.distractor.speed_px_s=40, faults.camera.distractor.start_s=4]
  - name: occlusion_3s_one_dot        # longer than schedule.feature_loss_timeout_s (2 s): must end cleanly, arm stopped
    set: [faults.camera.occluder.start_s=5, faults.camera.occluder.duration_s=3, faults.camera.occluder.size_px=200]
  - name: feature_outliers            # 2 % of frames: one point displaced 5-20 px (after the extractor)
    set: [faults.feature_outliers.rate=0.02]
  - name: distractor_border_at_start  # the border blob from the first frame (the dots refuse it as a possible
                                      # clipped dot; a tag carries its identity, so nothing is ambiguous)
    set: [faults.camera.distractor.radius_px=8]
