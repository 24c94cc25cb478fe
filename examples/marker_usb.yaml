# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# A real arm and a USB camera looking at a printed AprilTag (36h11, id 0) on the part: the
# serial_arm driver (docs/serial-protocol.md) and a camera read through OpenCV on the flange.
# docs/features.md says how to print the tag. Before the arm moves, check the detection live:
#   uvs camera-check examples/marker_usb.yaml --frames 300 --save tag.png
# (it opens only the camera: features per frame, frame rate, detection time, an overlay frame).
# Check the file with `uvs validate examples/marker_usb.yaml`, run it with `uvs run`.
#
# Before the first run on a real set-up:
#   - try it against the software arm first: `uvs arm-emulator` prints a port to put in arm.port;
#   - keep a hand on the emergency stop. uvs commands zero velocity on every exit path (end,
#     error, Ctrl-C, SIGTERM), and the arm's own watchdog stops it when commands stop arriving,
#     but neither replaces a hardware e-stop or a clear workspace;
#   - start with the low gain and speed limits below and raise them only once it behaves.

arm:
  type: serial_arm
  port: /dev/ttyUSB0          # change: your controller's serial device (Linux: ls /dev/ttyUSB* /dev/ttyACM*;
                              # Windows: COM3; stable names under /dev/serial/by-id/)
  baudrate: 115200            # must match the controller firmware
  timeout_s: 0.1              # per reply; retried `retries` times before the run stops with an error
  retries: 2
  connect_timeout_s: 3.0      # boards that reset when the port opens (Arduino-style) need ~2 s
  n_joints: 6                 # fail fast if the controller reports a different arm
  joint_velocity_limit_rad_s: 0.3   # safety: far below most arms' own limits; commands are scaled
                                    # down (direction kept) to this and to the limits the arm reports

camera:
  type: opencv_camera
  source: 0                   # change: camera index (Linux: /dev/video0 is 0; `v4l2-ctl --list-devices`);
                              # a video file or an rtsp:// URL also works
  width: 640                  # f* below is in pixels of this resolution: change both together
  height: 480                 # (connecting fails if the camera cannot give this size)
  fps: 30
  exposure: null              # null keeps auto exposure; a fixed value (backend units, V4L2: 100 us)
                              # keeps the tag's contrast from changing as the view changes
  backend: v4l2               # Linux; dshow or msmf on Windows, avfoundation on macOS, or omit
  read_timeout_s: 0.5         # a camera silent this long stops the run (the arm is stopped)
  reconnect_attempts: 2       # reopen a camera that reports a failure; a reconnection longer than
  reconnect_delay_s: 0.1      # read_timeout_s still stops the run (the controller never waits)
  grey: true

features:
  type: markers
  dictionary: apriltag_36h11  # the family of the printed tag
  ids: [0]                    # its id; more tags: more ids, 8 features each, in ascending id order

estimator:
  type: kalman
  init: explore               # one small move per joint before servoing measures J0
  explore_step_rad: 0.01      # ~0.6 deg per probe; the probes stop early near the image border
  measurement_noise_px: 0.3   # a real camera's corner noise is larger than the simulator's
  state_noise: 1.0
  initial_std: 1.0

controller:
  type: proportional
  gain: 0.3                   # 1/s: the error decays about as exp(-0.3 t); raise once it is stable
  max_joint_velocity_rad_s: 0.2   # a second, tighter speed cap for first trials

task:
  desired:
    # f* = [u, v] of the tag's corners 0-3 (top-left, top-right, bottom-right, bottom-left as
    # printed) in the 640x480 image. Here: the tag upright, a 120 px square in the image centre. To
    # teach it, jog the arm to the goal pose and read them there: `uvs camera-check
    # examples/marker_usb.yaml --frames 30` prints the last frame's features.
    # (task.desired.from_joints and task.start.joints need a simulated arm, which can be placed.)
    features: [260, 180, 380, 180, 380, 300, 260, 300]
  tolerance_px: 0.1           # over all 8 coordinates; with real noise, 0.3-0.5 may be reachable sooner
  hold_steps: 5
  max_steps: 1500             # 60 s at the control period below

schedule:
  mode: realtime              # hardware runs on the wall clock
  control_period_s: 0.04
  estimator_period_s: 0.04
  feature_period_s: 0.04      # at most the camera's frame period (1/fps), so every step has a fresh frame
  max_feature_age_s: 0.15     # older features (a slow or dropped frame) make the controller command zero
  probe_duration_s: 1.0       # slow exploratory moves: 0.01 rad over 1 s
  probe_margin_px: 20.0

record:
  dir: runs
  video: true                 # camera.avi in the run directory: what the camera saw, for debugging
