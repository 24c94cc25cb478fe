# yaml-language-server: $schema=../../schemas/suite.schema.json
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
  - name: rot_z_30_hand          # pure rotation of 30 deg about the optical axis
    set:
      - "task.desired.from_joints=[-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]"
      - "task.start.joints=[-0.213680, -1.480597, 2.313161, -2.403360, -1.570796, 0.309919]"
  - name: rot_z_30_fixed          # pure rotation of 30 deg about the optical axis
    set:
      - "arm.world.camera_mount=fixed"
      - "controller.blend_mismatch=0.2"
      - "task.desired.from_joints=[0.573193, -0.703977, 1.707720, 1.610550, -0.641540, 0.436508]"
      - "task.start.joints=[0.595984, -0.737433, 1.768495, 1.598080, -0.661321, 0.941434]"
  - name: rot_z_90_hand          # pure rotation of 90 deg about the optical axis
    set:
      - "task.desired.from_joints=[-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]"
      - "task.start.joints=[-0.144090, -1.393565, 2.207641, -2.384872, -1.570796, 1.426706]"
  - name: rot_z_90_fixed          # pure rotation of 90 deg about the optical axis
    set:
      - "arm.world.camera_mount=fixed"
      - "controller.blend_mismatch=0.2"
      - "task.desired.from_joints=[0.573193, -0.703977, 1.707720, 1.610550, -0.641540, 0.436508]"
      - "task.start.joints=[0.602542, -0.845272, 1.853098, 1.625409, -0.667043, 1.983434]"
  - name: rot_z_150_hand          # pure rotation of 150 deg about the optical axis
    set:
      - "task.desired.from_joints=[-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]"
      - "task.start.joints=[-0.178896, -1.318298, 2.107381, -2.359879, -1.570796, 2.439098]"
  - name: rot_z_150_fixed          # pure rotation of 150 deg about the optical axis
    set:
      - "arm.world.camera_mount=fixed"
      - "controller.blend_mismatch=0.2"
      - "task.desired.from_joints=[0.573193, -0.703977, 1.707720, 1.610550, -0.641540, 0.436508]"
      - "task.start.joints=[0.553248, -0.909030, 1.821682, 1.687798, -0.624374, 3.071669]"
  - name: rot_z_180_hand          # pure rotation of 180 deg about the optical axis
    set:
      - "task.desired.from_joints=[-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]"
      - "task.start.joints=[-0.222332, -1.307422, 2.092247, -2.355622, -1.570796, 2.919260]"
  - name: rot_z_180_fixed          # pure rotation of 180 deg about the optical axis
    set:
      - "arm.world.camera_mount=fixed"
      - "controller.blend_mismatch=0.2"
      - "task.desired.from_joints=[0.573193, -0.703977, 1.707720, 1.610550, -0.641540, 0.436508]"
      - "task.start.joints=[0.524752, -0.896074, 1.767246, 1.708005, -0.600105, 3.621260]"
  - name: trans_z_hand          # pure translation 0.3 m back along the optical axis (0.8 m from the target)
    set:
      - "task.desired.from_joints=[-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]"
      - "task.start.joints=[-0.272880, -1.799646, 1.750623, -1.521773, -1.570796, -0.272880]"
  - name: trans_z_fixed          # pure translation 0.3 m back along the optical axis (0.8 m from the target)
    set:
      - "arm.world.camera_mount=fixed"
      - "controller.blend_mismatch=0.2"
      - "task.desired.from_joints=[0.573193, -0.703977, 1.707720, 1.610550, -0.641540, 0.436508]"
      - "task.start.joints=[-0.114092, -0.878122, 2.035956, 0.066957, -0.325837, 1.934407]"
  - name: rot_y_hand          # rotation of 15 deg about the camera's y axis, through the optical centre
    set:
      - "task.desired.from_joints=[-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]"
      - "task.start.joints=[-0.197276, -1.470795, 2.336412, -2.488883, -1.827402, -0.204046]"
  - name: rot_y_fixed          # rotation of 15 deg about the camera's y axis, through the optical centre
    set:
      - "arm.world.camera_mount=fixed"
      - "controller.blend_mismatch=0.2"
      - "task.desired.from_joints=[0.573193, -0.703977, 1.707720, 1.610550, -0.641540, 0.436508]"
      - "task.start.joints=[0.850820, -0.811381, 2.009769, 1.618170, -1.145325, 0.219756]"
  - name: general_hand          # 60 deg about the optical axis, 10 deg about x, 0.2 m back and 0.04 m across
    set:
      - "task.desired.from_joints=[-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]"
      - "task.start.joints=[-0.187827, -1.654134, 1.940519, -1.971804, -1.702705, 0.851792]"
  - name: general_fixed          # 60 deg about the optical axis, 10 deg about x, 0.2 m back and 0.04 m across
    set:
      - "arm.world.camera_mount=fixed"
      - "controller.blend_mismatch=0.2"
      - "task.desired.from_joints=[0.573193, -0.703977, 1.707720, 1.610550, -0.641540, 0.436508]"
      - "task.start.joints=[0.025787, -1.282742, 1.994209, 1.052080, -0.133839, 2.423547]"
  - name: visp_ibvs_hand          # ViSP's IBVS tutorial start, scaled by 0.5 (goal 0.375 m)
    set:
      - "task.desired.from_joints=[-0.272880, -1.126893, 2.405891, -2.849794, -1.570796, -0.272880]"
      - "task.start.joints=[0.012871, -1.523052, 2.339053, -2.301212, -1.794246, -0.854474]"
  - name: visp_ibvs_fixed          # ViSP's IBVS tutorial start, scaled by 0.5 (goal 0.375 m)
    set:
      - "arm.world.camera_mount=fixed"
      - "controller.blend_mismatch=0.2"
      - "task.desired.from_joints=[0.749743, -0.639875, 1.420309, 1.927211, -0.798345, 0.312792]"
      - "task.start.joints=[0.519377, -0.461128, 1.286233, 1.522666, -0.786768, -0.216025]"
  - name: corke_large_hand          # Corke's large-motion IBVS example, scaled by 0.1 (goal 0.1 m, start 0.6 m away, fx 400 px)
    set:
      - "arm.world.dot_spacing_m=0.05"
      - "arm.world.dot_radius_m=0.005"
      - "camera.focal_px=400.0"
      - "task.desired.from_joints=[-0.272880, -0.256787, 2.127003, -3.441012, -1.570796, -0.272880]"
      - "task.start.joints=[-0.580291, -1.926021, 2.361098, -2.005873, -1.570796, 0.019709]"
  - name: corke_large_fixed          # Corke's large-motion IBVS example, scaled by 0.1 (goal 0.1 m, start 0.6 m away, fx 400 px)
    set:
      - "arm.world.camera_mount=fixed"
      - "controller.blend_mismatch=0.2"
      - "arm.world.dot_spacing_m=0.05"
      - "arm.world.dot_radius_m=0.005"
      - "arm.world.fixed_camera={position_m: [-0.35, -0.8, 0.75], look_at_m: [-0.35, 0.15, 0.45]}"
      - "camera.focal_px=400.0"
      - "task.desired.from_joints=[0.872993, -0.570430, 1.020206, 2.300906, -0.911310, 0.247340]"
      - "task.start.joints=[0.036278, -0.995061, 2.432082, 0.248130, -0.307956, 2.050849]"
