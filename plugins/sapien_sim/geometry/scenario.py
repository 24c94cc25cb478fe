"""The paper's scenario in the default world, and random starts for benchmarks.

Desired: the optical axis on the board normal through the board centre, looking straight down
at it from 0.5 m, image x along board -y (dot 1 top-left, 2 bottom-left, 3 bottom-right,
4 top-right; a 120 px square centred in the 640x480 image). Start: the same optical axis, rolled
+90 deg about it and 0.3 m farther back (0.8 m). Both lie on the elbow-up, wrist-down branch of
DESIRED_SEED (elbow ~2.3 rad from straight, wrist 2 at -pi/2: far from singularities and limits).

The constants below are `derive_paper_joints()` with the default WorldConfig, rounded to 6
decimals: IK (ik.solve_pose, float64 chain) of the two optical-frame poses from
WorldGeometry.view_pose, the start seeded from the desired solution with joint 6 turned by the
roll. Rerun it after changing the URDF or the world layout.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .camera_spec import DEFAULT_INTRINSICS, Intrinsics
from .ik import solve_pose
from .projection import TruthModel
from .world_config import WorldConfig, WorldGeometry

DESIRED_DISTANCE_M, START_DISTANCE_M, START_ROLL_DEG = 0.5, 0.8, 90.0
DESIRED_SEED = np.array([-0.3, -1.5, 2.3, -2.4, -1.57, -0.3])  # elbow up, wrist pointing down

PAPER_DESIRED_JOINTS = np.array([-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880])
PAPER_START_JOINTS = np.array([-0.144090, -1.683683, 1.656028, -1.543142, -1.570796, 1.426706])

def _solve(geometry: WorldGeometry, target: np.ndarray, seed: np.ndarray) -> np.ndarray:
    q, converged = solve_pose(geometry.chain, geometry.robot_base, target, seed)
    if not converged:
        raise RuntimeError(f"IK did not converge for the optical-frame pose\n{target}")
    return q


def derive_paper_joints(geometry: WorldGeometry | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(desired, start) joint positions (6,), rad, for the paper's scenario in `geometry`
    (default: the default WorldConfig). Full float64 precision."""
    geometry = geometry if geometry is not None else WorldGeometry(WorldConfig())
    desired = _solve(geometry, geometry.view_pose(DESIRED_DISTANCE_M), DESIRED_SEED)
    seed = desired.copy()
    seed[-1] += math.radians(START_ROLL_DEG)
    start = _solve(geometry, geometry.view_pose(START_DISTANCE_M, START_ROLL_DEG), seed)
    return desired, start


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


class StartDistribution(BaseModel):
    """Where random starts are drawn, relative to the desired optical frame (all uniform):
    a roll about the optical axis, a tilt of the optical axis about a random axis in the image
    plane, a lateral shift along optical x and y, and the camera's distance to the board along
    the desired optical axis. Every dot's rim must then be at least margin_px inside the image;
    a draw that fails this, or that the arm cannot reach on the desired's elbow/wrist branch, is
    drawn again."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)  # NaN or inf in a file is a mistake
    roll_deg: tuple[float, float] = Field(default=(-100.0, 100.0),
                                          description="[low, high]: roll of the camera about its optical axis "
                                          "from the desired view's, deg (0: the goal image's orientation)")
    tilt_deg: float = Field(default=10.0, ge=0, lt=90,
                            description="largest tilt of the optical axis away from the desired one, deg (drawn "
                            "in [0, tilt_deg], about a random axis in the image plane)")
    lateral_m: float = Field(default=0.05, ge=0,
                             description="largest shift of the camera across the desired optical axis, m (drawn "
                             "in [-lateral_m, lateral_m] along optical x and y, each)")
    distance_m: tuple[float, float] = Field(default=(0.6, 0.85),
                                            description="[low, high]: the camera's absolute distance to the board "
                                            "along the desired optical axis, m; not an offset (the desired view is "
                                            "from 0.5 m in the default world, so 0.6 is 0.1 m farther back)")
    margin_px: float = Field(default=30.0, ge=0,
                             description="every dot's rim at least this far inside the image at the start, px")
    facing_deg: float = Field(default=90.0, gt=0, le=90,
                              description="the board's (eye-to-hand: the tool plate's) normal at most this far "
                              "from the line of sight to the camera at the start, deg (90: any pose that shows it)")

    @model_validator(mode="after")
    def _ordered(self):
        for name in ("roll_deg", "distance_m"):
            low, high = getattr(self, name)
            if low > high:
                raise ValueError(f"{name}: the lower bound {low} exceeds the upper bound {high}")
        if self.distance_m[0] <= 0:
            raise ValueError(f"distance_m must be positive, got {self.distance_m}")
        return self


# The defaults: benchmarks/suites/random_starts.yaml; the wider distribution of the estimator
# comparison is spelled out in benchmarks/suites/estimators.yaml.
DEFAULT_STARTS = StartDistribution()


def sample_start_pose(rng: np.random.Generator, desired_pose: np.ndarray, desired_distance_m: float,
                      distribution: StartDistribution = DEFAULT_STARTS) -> tuple[np.ndarray, float]:
    """One draw of the start optical-frame pose (4, 4) and its roll (rad); desired_distance_m is
    the desired camera's distance to the board along its optical axis."""
    d = distribution
    roll = math.radians(rng.uniform(*d.roll_deg))
    back = rng.uniform(*d.distance_m) - desired_distance_m
    dx, dy = rng.uniform(-d.lateral_m, d.lateral_m, size=2)
    heading = rng.uniform(0, 2 * math.pi)
    tilt = math.radians(rng.uniform(0, d.tilt_deg))
    offset = np.eye(4)
    offset[:3, 3] = [dx, dy, -back]
    offset[:3, :3] = _rotation(np.array([0, 0, 1.0]), roll) @ _rotation(
        np.array([math.cos(heading), math.sin(heading), 0.0]), tilt)
    return desired_pose @ offset, roll


def start_tip_pose(truth: TruthModel, desired_joints: np.ndarray, camera_start: np.ndarray) -> np.ndarray:
    """The tip pose (4, 4) of a start given as the camera's pose `camera_start` (4, 4) in the goal
    view's world. Hand mount: that pose itself. Fixed mount: the camera stays; the tool moves the
    plate so that the camera sees it from where camera_start would: the same camera-to-target
    pose, so one start description serves both mounts."""
    if truth.fixed_camera is None:
        return camera_start
    camera, tool = truth.fixed_camera, truth.chain.tip_pose(desired_joints, truth.robot_base)
    # target in camera at the start = inv(camera_start) @ target2world; moved into the real camera
    return camera @ np.linalg.solve(camera_start, tool)


def facing_angle_deg(truth: TruthModel, q: np.ndarray) -> float:
    """Angle between the board's (plate's) normal and its centre's line of sight to the camera, deg."""
    camera, target = truth.cam2world(q), truth.target2world(q)
    to_camera = camera[:3, 3] - target[:3, 3]
    cos = float(target[:3, 2] @ to_camera / np.linalg.norm(to_camera))
    return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def random_start(geometry: WorldGeometry, truth: TruthModel, rng: np.random.Generator, desired_joints: np.ndarray,
                 distribution: StartDistribution = DEFAULT_STARTS, stats: dict | None = None,
                 max_draws: int = 1000) -> np.ndarray:
    """A random start q (n,), rad, for a trial that servos to `desired_joints` (n,).

    Draws a start optical-frame pose from `distribution` relative to the desired one, solves IK
    from desired_joints with joint 6 turned by the roll, and redraws unless the solution
    converged, stays on the desired's elbow/wrist branch within the joint limits, and shows
    every dot's rim >= margin_px inside the image, facing the camera within facing_deg. With a
    fixed camera the draw is the camera-to-target pose, made by moving the plate (start_tip_pose).
    `geometry` and `truth` (a TruthModel with the
    camera's intrinsics) need no simulator. `stats`, if given, accumulates 'draws' and
    rejections per reason ('ik', 'branch', 'image', 'facing'). Raises NoAcceptableStart when none of
    max_draws draws is acceptable.
    """
    desired_joints = np.asarray(desired_joints, dtype=float)
    desired_pose = truth.cam2world(desired_joints)
    target = truth.target2world(desired_joints)
    desired_distance = float((desired_pose[:3, 3] - target[:3, 3]) @ target[:3, 2])
    stats = stats if stats is not None else {}
    for _ in range(max_draws):
        stats["draws"] = stats.get("draws", 0) + 1
        pose, roll = sample_start_pose(rng, desired_pose, desired_distance, distribution)
        seed = desired_joints.copy()
        seed[-1] += roll
        q, converged = solve_pose(geometry.chain, geometry.robot_base, start_tip_pose(truth, desired_joints, pose),
                                  seed)
        if not converged:
            reason = "ik"
        elif (np.sign(q[2]) != np.sign(desired_joints[2])
              or np.sign(math.sin(q[4])) != np.sign(math.sin(desired_joints[4]))):
            reason = "branch"
        elif not truth.inside_image(q, distribution.margin_px):
            reason = "image"
        elif facing_angle_deg(truth, q) > distribution.facing_deg:
            reason = "facing"
        else:
            return q
        stats[reason] = stats.get(reason, 0) + 1
    raise NoAcceptableStart(max_draws, stats, desired_distance)


REJECTIONS = {"ik": "the arm cannot reach the camera pose (IK did not converge)",
              "branch": "the arm reaches the pose only on another elbow/wrist branch than the goal's",
              "image": "a dot's rim is less than margin_px inside the image (or out of it)",
              "facing": "the board (plate) turns more than facing_deg away from the camera"}


class NoAcceptableStart(RuntimeError):
    """No draw of a start distribution passed the acceptance test; `stats` counts the rejections."""

    def __init__(self, draws: int, stats: dict, desired_distance_m: float):
        self.stats = dict(stats)
        reason = max(REJECTIONS, key=lambda name: stats.get(name, 0))
        super().__init__(f"random_start: no acceptable start in {draws} draws ({stats}): mostly {REJECTIONS[reason]}; "
                         f"distance_m is the camera's distance to the board (the goal view's: "
                         f"{desired_distance_m:.2f} m)")


def scenario_truth(world: WorldConfig | None = None,
                   intrinsics: Intrinsics | None = None) -> tuple[WorldGeometry, TruthModel]:
    """The SAPIEN-free geometry and ground truth of a world (default: the default WorldConfig)
    seen by a camera with `intrinsics` (default: sapien_camera's defaults), for drawing starts."""
    geometry = WorldGeometry(world if world is not None else WorldConfig())
    intrinsics = intrinsics if intrinsics is not None else DEFAULT_INTRINSICS
    return geometry, geometry.truth_model(intrinsics)
