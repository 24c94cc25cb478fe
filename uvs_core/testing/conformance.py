"""Conformance checks: the contract of uvs_core.stages made executable. Each check raises
AssertionError saying which plugin broke which rule."""

from __future__ import annotations

import copy
from typing import NoReturn

import numpy as np
from pydantic import BaseModel

from ..context import RunContext, seeded_rng
from ..estimation import Estimator
from ..host import PluginHost
from ..records import ControlInput, Features, Frame, GroundTruth, Increment, JacobianEstimate, JointState
from ..stages import ArmDriver, CameraDriver, Controller, Driver, FeatureExtractor, JacobianEstimator, Stage

M, N = 8, 6


def _fail(cls, rule: str) -> NoReturn:
    raise AssertionError(f"{cls.__module__}.{cls.__qualname__} ({getattr(cls, 'name', '?')}): {rule}")


def check_stage_class(cls: type[Stage]) -> None:
    """Static contract for every stage; behaviour for stages that need no device."""
    if not (isinstance(getattr(cls, "name", None), str) and cls.name.isidentifier()):
        _fail(cls, "needs a class attribute `name` that is an identifier")
    if not (cls.__doc__ or "").strip():
        _fail(cls, "needs a docstring (shown by `uvs plugins` and the schema)")
    config = getattr(cls, "Config", None)
    if not (isinstance(config, type) and issubclass(config, BaseModel)):
        _fail(cls, "needs a pydantic `Config` model (the generic parameter: class X(Base[XConfig]))")
    if config.model_config.get("extra") != "forbid":
        _fail(cls, "Config must forbid extra keys (subclass uvs_core.stages.StageConfig)")
    for field_name, field in config.model_fields.items():
        if not field.description:
            _fail(cls, f"Config field {field_name!r} needs a description (Field(..., description=...))")
    if issubclass(cls, Driver):
        return  # drivers need a device: see check_arm_driver / check_camera_driver
    instance = cls(cls.Config())
    {JacobianEstimator: _check_estimator, Controller: _check_controller,
     FeatureExtractor: _check_features}[_base_of(cls)](cls, instance)


def _base_of(cls):
    return next(base for base in (JacobianEstimator, Controller, FeatureExtractor) if issubclass(cls, base))


class LinearWorld:
    """A ground truth for the checks: f = J_true q, so the true Jacobian is J_true everywhere
    (lets simulation-only stages such as a calibrated baseline be checked too)."""

    def __init__(self, J_true: np.ndarray):
        self.J_true = J_true

    def ground_truth(self) -> GroundTruth:
        return GroundTruth(np.eye(4), np.zeros(self.J_true.shape[0]), self.J_true.copy())

    def true_jacobian(self, q: np.ndarray) -> np.ndarray:
        return self.J_true.copy()


def _started(cls, instance: Stage, truth=None) -> Stage:
    try:
        instance.start_run(RunContext(0, seeded_rng(0, cls.kind), truth))
    except Exception as exc:  # noqa: BLE001 - reported as a broken rule
        _fail(cls, f"start_run must accept a run context, raised {type(exc).__name__}: {exc}")
    return instance


def _check_estimator(cls, estimator: JacobianEstimator) -> None:
    rng = np.random.default_rng(0)
    J_true = rng.normal(scale=100.0, size=(M, N))
    _started(cls, estimator, LinearWorld(J_true))
    q = rng.normal(size=N)
    probes = [Increment.between(q, J_true @ q, 0.0, q + dq, J_true @ (q + dq), 0.5) for dq in estimator.probe_moves(N)]
    fresh = copy.deepcopy(estimator)  # started, never initialised
    J0 = estimator.initialize(M, N, probes)
    if not isinstance(J0, JacobianEstimate) or np.shape(J0.J) != (M, N) or not np.all(np.isfinite(J0.J)):
        _fail(cls, f"initialize must give a JacobianEstimate with a finite J of shape ({M}, {N})")
    moves = []
    for step in range(20):
        q1 = q + rng.normal(scale=0.01, size=N)
        moves.append(Increment.between(q, J_true @ q, 0.04 * step, q1, J_true @ q1, 0.04 * (step + 1)))
        q = q1
    if isinstance(estimator, Estimator):
        changed = copy.deepcopy(estimator).correct(moves[0])
        if not isinstance(changed, bool):
            _fail(cls, f"correct must return True (the estimate changed) or False (kept), got {changed!r}")
    for increment in moves:
        estimate = estimator.update(increment)
        if (not isinstance(estimate, JacobianEstimate) or np.shape(estimate.J) != (M, N)
                or not np.all(np.isfinite(estimate.J))):
            _fail(cls, "update must give a JacobianEstimate with a finite J of shape (m, n)")
        if estimate.covariance is not None and np.shape(estimate.covariance) != (M, N, N):
            _fail(cls, f"a covariance must have shape (m, n, n) = ({M}, {N}, {N}), got {np.shape(estimate.covariance)}")
        if not isinstance(estimate.info, dict):
            _fail(cls, "JacobianEstimate.info must be a dict")
    for bad in (Increment.between(q, np.zeros(M + 1), 0.0, q + 0.01, np.ones(M + 1), 0.04),
                Increment.between(np.zeros(N + 1), J_true @ q, 0.0, np.full(N + 1, 0.01), J_true @ q, 0.04)):
        try:
            estimator.update(bad)
        except ValueError:
            continue
        _fail(cls, f"update must raise ValueError for an increment of the wrong shape (dq {bad.dq.shape}, "
                   f"df {bad.df.shape})")
    if isinstance(estimator, Estimator):
        _check_kit_reset(cls, estimator, fresh, probes, moves)


def _check_kit_reset(cls, estimator: Estimator, fresh: Estimator, probes: list[Increment],
                     moves: list[Increment]) -> None:
    """What the estimator kit expects of reset: it forgets everything, so that initialising again
    after updates starts exactly as a fresh estimator."""
    again, first = estimator.initialize(M, N, probes), fresh.initialize(M, N, probes)
    for step, increment in enumerate([None, *moves[:4]]):
        if increment is not None:
            again, first = estimator.update(increment), fresh.update(increment)
        if not _same_estimate(again, first):
            _fail(cls, "initialize after updates must start the estimate anew, as on a fresh estimator: "
                       f"{f'after update {step}' if step else 'the initial estimate'} differs (does reset() "
                       "reset every attribute that correct() changes?)")


def _same_estimate(a: JacobianEstimate, b: JacobianEstimate) -> bool:
    covariances = (a.covariance is None and b.covariance is None) or (
        a.covariance is not None and b.covariance is not None and np.array_equal(a.covariance, b.covariance))
    return bool(np.array_equal(a.J, b.J) and covariances and a.info == b.info and a.updates == b.updates)


def _check_controller(cls, controller: Controller) -> None:
    _started(cls, controller)
    rng = np.random.default_rng(1)
    J = rng.normal(scale=100.0, size=(M, N))
    joints = JointState(np.zeros(N), np.zeros(N), 0.0, 0)
    limits, ranges = np.full(N, 0.5), np.tile([-np.pi, np.pi], (N, 1))
    f_star = rng.uniform(100, 400, size=M)
    goal = J * 1.1 if controller.uses_goal_jacobian else None

    def command(f):
        estimate = JacobianEstimate(J)  # seq and timestamp: the core's to stamp
        return controller.command(ControlInput(f, f_star, estimate, joints, limits, ranges, 0.02, goal))

    u = command(f_star + rng.normal(scale=50, size=M))
    if np.shape(u) != (N,) or not np.all(np.isfinite(u)):
        _fail(cls, f"command must give a finite vector of shape ({N},)")
    if np.any(np.abs(u) > limits + 1e-12):
        _fail(cls, f"command must respect the velocity limits, got {u.tolist()}")
    if np.any(np.abs(command(f_star.copy())) > 1e-12):
        _fail(cls, "command must be zero when the error is zero")


def _check_features(cls, extractor: FeatureExtractor) -> None:
    _started(cls, extractor)
    features = extractor.extract(Frame(np.zeros((48, 64), np.uint8), 0.0, 0))
    if not isinstance(features, Features) or features.f.shape != (2 * extractor.n_points,):
        _fail(cls, "extract must return Features with f of shape (2 * n_points,)")
    if features.all_valid or not features.lost_reason:
        _fail(cls, "a black image must give invalid points with a lost_reason")
    try:
        extractor.extract(Frame(np.zeros((4, 4, 7)), 0.0, 1))
    except ValueError:
        return
    _fail(cls, "extract must raise ValueError for an image of shape (4, 4, 7)")


def check_registry(host: PluginHost) -> list[str]:
    """Run check_stage_class over every registered stage; return the names checked."""
    checked = []
    for kind, name, registered in host.registry.all():
        check_stage_class(registered.cls)
        checked.append(f"{kind}:{name}")
    return checked


def check_arm_driver(arm: ArmDriver) -> None:
    """Contract of a connected arm: state shapes, clamped commands, stop."""
    cls = type(arm)
    if not arm.is_connected:
        _fail(cls, "check_arm_driver needs a connected arm")
    n, limits = arm.n_joints, np.asarray(arm.velocity_limits, float)
    ranges = np.asarray(arm.position_limits, float)
    if ranges.shape != (n, 2) or np.any(np.isnan(ranges)) or np.any(ranges[:, 0] >= ranges[:, 1]):
        _fail(cls, f"position_limits must be (n, 2) = ({n}, 2) [lower, upper] with lower < upper, "
              f"got {ranges.tolist()}")
    state = arm.read_state()
    if state.q.shape != (n,) or state.q_dot.shape != (n,):
        _fail(cls, f"read_state must give q and q_dot of shape ({n},)")
    sent = arm.send_velocity(3.0 * limits)
    if np.any(np.abs(sent) > limits + 1e-9):
        _fail(cls, "send_velocity must clamp to velocity_limits and return what it sent")
    for bad in (np.full(n, np.nan), np.zeros(n + 1)):
        try:
            arm.send_velocity(bad)
        except ValueError:
            continue
        _fail(cls, f"send_velocity must raise ValueError for {bad.tolist()}")
    arm.stop()
    if arm.read_state().seq < state.seq:
        _fail(cls, "joint state sequence numbers must not decrease")


def check_camera_driver(camera: CameraDriver) -> None:
    cls = type(camera)
    first, second = camera.read(), camera.read()
    if first.image.ndim not in (2, 3) or first.image.dtype != np.uint8:
        _fail(cls, "read must give a uint8 image of shape (H, W) or (H, W, 3)")
    if not (second.seq > first.seq and second.timestamp >= first.timestamp):
        _fail(cls, "frame sequence numbers must increase and timestamps must not go back")
