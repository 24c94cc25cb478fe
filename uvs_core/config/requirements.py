"""Load-time checks across blocks: what a stage, the schedule and the task need from the other
blocks, and the sizes of the task's vectors. Everything that can be known before a device is
touched is checked here, so that `uvs validate` refuses a pipeline that would fail at start."""

from __future__ import annotations

from ..capabilities import GroundTruthSource, Placeable, RealtimeSimulation, Steppable, has_capability
from ..errors import ConfigError, Problem
from ..stages import Controller, FeatureExtractor, S, Stage, StageConfig, as_kind
from .model import PipelineConfig
from .yaml_positions import PositionedYaml


def requirement_problems(doc: PositionedYaml, config: PipelineConfig, classes: dict[str, type[Stage]],
                         configs: dict[str, StageConfig]) -> list[Problem]:
    problems = _stage_needs(doc, classes) + _ground_truth(doc, classes)
    arm = classes.get("arm")
    if arm is not None:
        problems += _schedule_needs(doc, config, arm) + _task_needs(doc, config, arm)
        if config.safety.workspace is not None and not has_capability(arm, GroundTruthSource):
            problems.append(Problem("safety.workspace", f"the camera's position is known only in simulation; arm type "
                                    f"{arm.name!r} cannot report it: remove safety.workspace",
                                    doc.where(("safety", "workspace"))))
        problems += _joint_vector_sizes(doc, config, arm, configs["arm"])
    problems += _feature_vector_size(doc, config, classes, configs)
    return problems


def _stage_needs(doc: PositionedYaml, classes: dict[str, type[Stage]]) -> list[Problem]:
    problems = []
    for block, cls in classes.items():
        for need in cls.needs:
            other = classes.get(need.block)
            if other is None:
                continue
            wrong_type = bool(need.types) and other.name not in need.types
            lacking = need.capability is not None and not has_capability(other, need.capability)
            if wrong_type or lacking:
                if wrong_type:
                    wanted = " or ".join(repr(t) for t in need.types)
                else:
                    assert need.capability is not None  # not the wrong type, so lacking the capability
                    wanted = f"one that is {need.capability.__name__}"
                problems.append(Problem(f"{block}.type", f"{cls.name!r} needs {need.block} type {wanted}"
                                        + (f" ({need.why})" if need.why else "") + f"; the pipeline has {other.name!r}",
                                        doc.where((block, "type"))))
    return problems


def _ground_truth(doc: PositionedYaml, classes: dict[str, type[Stage]]) -> list[Problem]:
    """Calibrated baselines (stages that read the simulator's ground truth) need an arm that has it."""
    arm = classes.get("arm")
    if arm is None or has_capability(arm, GroundTruthSource):
        return []
    return [Problem(f"{block}.type", f"{cls.name!r} is a calibrated baseline that reads the simulator's ground "
                    f"truth, and arm type {arm.name!r} has none: use it with a simulated arm (sapien_arm)",
                    doc.where((block, "type")))
            for block, cls in classes.items() if cls.calibrated]


def _schedule_needs(doc: PositionedYaml, config: PipelineConfig, arm: type[Stage]) -> list[Problem]:
    schedule = config.schedule
    if schedule.mode == "lockstep" and not has_capability(arm, Steppable):
        given = ("schedule", "mode") in doc.positions or ("schedule", "mode") in doc.origins
        return [Problem("schedule.mode", f"lockstep{'' if given else ' (the default)'} needs a simulated arm whose "
                        f"clock it steps; arm type {arm.name!r} runs on the wall clock: set schedule.mode: realtime",
                        doc.where(("schedule", "mode") if given else ("arm", "type")))]
    if schedule.mode == "realtime" and schedule.rate_factor != 1.0 and not has_capability(arm, RealtimeSimulation):
        return [Problem("schedule.rate_factor", f"arm type {arm.name!r} moves on the wall clock; only a simulated "
                        "arm can run at rate_factor != 1", doc.where(("schedule", "rate_factor")))]
    return []


def _task_needs(doc: PositionedYaml, config: PipelineConfig, arm: type[Stage]) -> list[Problem]:
    if has_capability(arm, Placeable):
        return []
    task = config.task
    given = [("task.desired.from_joints", task.desired.from_joints), ("task.start.joints", task.start.joints)]
    return [Problem(key, f"arm type {arm.name!r} cannot be placed at joint positions (only a simulated arm can): "
                    "give task.desired.features and omit task.start.joints", doc.where(tuple(key.split("."))))
            for key, value in given if value is not None]


def _joint_vector_sizes(doc: PositionedYaml, config: PipelineConfig, arm, arm_config: StageConfig) -> list[Problem]:
    try:
        n = arm.joint_count(arm_config)
    except ConfigError as exc:
        return exc.located(lambda key: doc.where(tuple(key.split(".")))).problems
    if n is None:
        return []
    task = config.task
    given = [("task.desired.from_joints", task.desired.from_joints), ("task.start.joints", task.start.joints)]
    return [Problem(key, f"expected {n} joint angles (rad; arm type {arm.name!r} has {n} joints), got {len(value)}",
                    doc.where(tuple(key.split("."))))
            for key, value in given if value is not None and len(value) != n]


def _feature_vector_size(doc: PositionedYaml, config: PipelineConfig, classes: dict[str, type[Stage]],
                         configs: dict[str, StageConfig]) -> list[Problem]:
    features = _built(classes, configs, "features", FeatureExtractor)
    controller = _built(classes, configs, "controller", Controller)
    desired = config.task.desired.features
    if desired is None:
        return []
    problems = []
    if features is not None and len(desired) != 2 * features.n_points:
        problems.append(Problem("task.desired.features", f"expected {2 * features.n_points} numbers (u, v of each "
                                f"of the {features.n_points} points features type {features.name!r} reports), "
                                f"got {len(desired)}", doc.where(("task", "desired", "features"))))
    if controller is not None and controller.uses_goal_jacobian:
        problems.append(Problem("task.desired.features", f"controller {controller.name!r} uses the goal Jacobian, "
                                "which is probed at the goal pose: give task.desired.from_joints instead",
                                doc.where(("task", "desired", "features"))))
    return problems


def _built(classes: dict[str, type[Stage]], configs: dict[str, StageConfig], block: str, kind: type[S]) -> S | None:
    """The stage of `block` built from its options (no device is touched), or None if it has none."""
    cls = classes.get(block)
    return as_kind(cls(configs[block]), kind) if cls is not None else None

