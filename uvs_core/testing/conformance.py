"""Conformance checks: the contract of uvs_core.stages made executable. Each check raises
AssertionError saying which plugin broke which rule."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel

from ..host import PluginHost
from ..records import Frame, Features, JointState
from ..stages import (ArmDriver, CameraDriver, Controller, Driver, FeatureExtractor, JacobianEstimator, Stage)

M, N = 8, 6


def _fail(cls, rule: str):
    raise AssertionError(f"{cls.__module__}.{cls.__qualname__} ({getattr(cls, 'name', '?')}): {rule}")


def check_stage_class(cls: type[Stage]) -> None:
    """Static contract for every stage; behaviour for stages that need no device."""
    if not (isinstance(getattr(cls, "name", None), str) and cls.name.isidentifier()):
        _fail(cls, "needs a class attribute `name` that is an identifier")
    if not (cls.__doc__ or "").strip():
        _fail(cls, "needs a docstring (shown by `uvs plugins` and the schema)")
    config = getattr(cls, "Config", None)
    if not (isinstance(config, type) and issubclass(config, BaseModel)):
        _fail(cls, "needs a nested pydantic `Config` model")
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


def _check_estimator(cls, estimator: JacobianEstimator) -> None:
    rng = np.random.default_rng(0)
    J_true = rng.normal(scale=100.0, size=(M, N))
    probes = [(dq, J_true @ dq) for dq in estimator.probe_moves(N)]
    J0 = estimator.initialize(M, N, probes).J
    if np.shape(J0) != (M, N) or not np.all(np.isfinite(J0)):
        _fail(cls, f"initialize must give a finite J of shape ({M}, {N}), got {np.shape(J0)}")
    for step in range(20):
        dq = rng.normal(scale=0.01, size=N)
        J = estimator.update(dq, J_true @ dq, 0.04 * (step + 1)).J
        if np.shape(J) != (M, N) or not np.all(np.isfinite(J)):
            _fail(cls, "update must give a finite J of shape (m, n)")
    for bad in (np.full(M, np.nan), np.zeros(M + 1)):
        try:
            estimator.update(np.full(N, 0.01), bad, 1.0)
        except ValueError:
            continue
        _fail(cls, f"update must raise ValueError for df={bad.tolist()}")


def _check_controller(cls, controller: Controller) -> None:
    rng = np.random.default_rng(1)
    J = rng.normal(scale=100.0, size=(M, N))
    joints = JointState(np.zeros(N), np.zeros(N), 0.0, 0)
    limits = np.full(N, 0.5)
    f_star = rng.uniform(100, 400, size=M)
    u = controller.command(f_star + rng.normal(scale=50, size=M), f_star, J, joints, limits)
    if np.shape(u) != (N,) or not np.all(np.isfinite(u)):
        _fail(cls, f"command must give a finite vector of shape ({N},)")
    if np.any(np.abs(u) > limits + 1e-12):
        _fail(cls, f"command must respect the velocity limits, got {u.tolist()}")
    if np.any(np.abs(controller.command(f_star, f_star, J, joints, limits)) > 1e-12):
        _fail(cls, "command must be zero when the error is zero")


def _check_features(cls, extractor: FeatureExtractor) -> None:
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
