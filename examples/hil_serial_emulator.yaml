# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# Hardware in the loop: the paper's task (examples/four_dots.yaml) with the real serial_arm driver
# (pyserial, protocol v1 with CRC and watchdog, docs/serial-protocol.md) commanding the software
# arm over a pseudo-terminal. The emulator's joints follow the commands with first-order dynamics;
# the camera is a kinematic SAPIEN copy of the arm, put where the driver reports the joints before
# each picture, so the loop closes through the serial I/O: command -> serial -> emulated joints ->
# serial -> image -> features -> command.
#
# Terminal 1, the arm, powered on at the paper's start pose (scenario.PAPER_START_JOINTS):
#   uvs arm-emulator --watchdog-s 0.5 \
#       --initial-joints -0.144090 -1.683683 1.656028 -1.543142 -1.570796 1.426706
#   # prints: arm emulator listening on /dev/pts/N   (add --link /tmp/uvs-arm for a stable name)
# (--watchdog-s 0.5: a SAPIEN render keeps Python's GIL, so `uvs run` sends nothing while one
# runs; on a loaded 2-core machine a pause once exceeded the default 0.25 s and tripped it.)
# Terminal 2:
#   uvs run examples/hil_serial_emulator.yaml --set arm.port=/dev/pts/N
#
# Restart the emulator before each run: the arm starts wherever the previous run left it.

arm:
  type: serial_arm
  # port: given on the command line, --set arm.port=/dev/pts/N (the path the emulator printed)
  baudrate: 115200            # the emulator holds each frame back for its 115200-baud byte time
  timeout_s: 0.1
  retries: 2
  n_joints: 6                 # as the camera's URDF (camera.world.urdf)
  joint_velocity_limit_rad_s: 0.3   # below the emulator's 1 rad/s: at 1 rad/s, while J_hat is still
                                    # poor, a dot moved > 20 px from where white_blobs expected it
                                    # between two frames (measured before white_blobs predicted motion)

camera:
  type: sapien_mirror_camera  # renders the simulated UR5-like arm at the joints serial_arm reports
  width: 640
  height: 480
  focal_px: 600.0
  supersample: 1              # ~4x faster than 2 on a CPU (loaded 2-core machine: ~30 ms a render
                              # instead of ~140 ms); a render keeps the GIL, stalling the other threads
  world: {}                   # the default world of sapien_arm: same URDF, board and dots

features:
  type: white_blobs
  count: 4

estimator:
  type: kalman                # the paper's Algorithm 1, J0 from one 0.01 rad move per joint
  measurement_noise_px: 0.1
  state_noise: 1.0
  init: explore
  explore_step_rad: 0.01

controller:
  type: proportional
  gain: 0.5                   # 1/s; as in examples/four_dots.yaml: frames come every ~40-80 ms

task:
  desired:
    # f* taught offline: the features white_blobs finds in this camera's image (640x480, f = 600 px,
    # supersample 1, the default world) with the arm at the paper's desired pose,
    # scenario.PAPER_DESIRED_JOINTS (camera 0.5 m straight above the board centre): a 120 px square
    # in the image centre. The serial arm cannot be placed, so it cannot be taught at run time.
    # tests/test_hil.py renders them again and checks these numbers.
    features: [260.0, 180.0, 260.0, 300.0, 380.0, 300.0, 380.0, 180.0]
  # no start.joints: the arm starts where it is (the emulator's --initial-joints)
  tolerance_px: 0.1           # the paper's stop test. On a loaded 2-core machine, two runs as above
                              # converged after ~27 s of servoing from ~210 px (< 10% after ~11 s,
                              # < 1 px after ~22 s); with the emulator in the same process (the test)
                              # the slow tail below 0.3 px took from 70 s to over 80 s
  hold_steps: 10
  max_steps: 3000             # 120 s at the control period below

schedule:
  mode: realtime              # hardware runs on the wall clock (time.monotonic)
  control_period_s: 0.04
  estimator_period_s: 0.04
  feature_period_s: 0.04
  max_feature_age_s: 0.5      # a frame is rendered after its joint state is read, so render time adds to
                              # its age; renders of up to ~0.5 s were seen on a loaded 2-core machine
  probe_duration_s: 0.2       # each exploratory move: 0.01 rad in 0.2 s and back
  reprobe_on_stall: true      # this loop can stall (seen once in ~8 runs, at 4.6 px: J_hat wrong along
                              # the error, u ~ 0): re-probing at the current pose recovers

record:
  dir: runs
  plots: true
