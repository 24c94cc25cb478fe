"""Load and validate a pipeline file, collecting every problem with its YAML position."""

from __future__ import annotations

import difflib
import re
import typing
from dataclasses import dataclass
from pathlib import Path

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import ConfigError
from ..host import PluginHost
from ..stages import Stage, StageConfig
from .model import STAGE_BLOCKS, PipelineConfig
from .yaml_positions import PositionedYaml, Position, parse_yaml


@dataclass(frozen=True)
class ValidatedPipeline:
    """A pipeline whose every block passed validation, with the stage class chosen for each."""

    config: PipelineConfig
    stage_classes: dict[str, type[Stage]]
    stage_configs: dict[str, StageConfig]
    source: str

    def build_stages(self) -> dict[str, Stage]:
        return {block: self.stage_classes[block](self.stage_configs[block]) for block in STAGE_BLOCKS}


def load_pipeline(path: str | Path, host: PluginHost, overrides: list[str] = ()) -> ValidatedPipeline:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError([f"cannot read pipeline file {path}: {exc.strerror}"]) from None
    return validate_pipeline(parse_yaml(text, str(path)), host, overrides)


def validate_pipeline(doc: PositionedYaml, host: PluginHost, overrides: list[str] = ()) -> ValidatedPipeline:
    if not isinstance(doc.data, dict):
        raise ConfigError([f"{doc.filename}:1:1: a pipeline file must be a mapping of sections"])
    apply_overrides(doc, overrides)
    problems: list[str] = []
    try:
        config = PipelineConfig.model_validate(doc.data)
    except ValidationError as exc:
        problems += [describe(doc, tuple(err["loc"]), err, PipelineConfig) for err in exc.errors()]
        config = None

    classes: dict[str, type[Stage]] = {}
    configs: dict[str, StageConfig] = {}
    for block in STAGE_BLOCKS:
        raw = doc.data.get(block)
        if not isinstance(raw, dict) or not isinstance(raw.get("type"), str):
            continue  # the skeleton phase already reported it
        name = raw["type"]
        try:
            cls = host.registry.get(block, name)
        except KeyError as exc:
            hint = host.failure_for(block, name)
            problems.append(f"{block}.type at {doc.where((block, 'type'))}: {exc.args[0]}"
                            + (f" ({hint})" if hint else ""))
            continue
        options = {k: v for k, v in raw.items() if k != "type"}
        try:
            configs[block] = cls.Config.model_validate(options)
            classes[block] = cls
        except ValidationError as exc:
            problems += [describe(doc, (block, *err["loc"]), err, cls.Config, skip=1, plugin=name)
                         for err in exc.errors()]
    problems += _ground_truth_problems(doc, classes)
    if problems:
        raise ConfigError(sorted(problems, key=_line_of))
    return ValidatedPipeline(config, classes, configs, doc.filename)


def _ground_truth_problems(doc: PositionedYaml, classes: dict[str, type[Stage]]) -> list[str]:
    """Calibrated baselines (stages that read the simulator's ground truth) need an arm that has it."""
    from ..capabilities import GroundTruthSource
    arm = classes.get("arm")
    if arm is None or issubclass(arm, GroundTruthSource):
        return []
    return [f"{block}.type at {doc.where((block, 'type'))}: {cls.name!r} is a calibrated baseline that reads the "
            f"simulator's ground truth, and arm type {arm.name!r} has none: use it with a simulated arm (sapien_arm)"
            for block, cls in classes.items() if cls.calibrated]


def _line_of(problem: str) -> int:
    found = re.search(r":(\d+):\d+: ", problem)
    return int(found.group(1)) if found else 0


def describe(doc: PositionedYaml, loc: tuple, err: dict, model: type[BaseModel],
             skip: int = 0, plugin: str | None = None) -> str:
    """One line: `key.path at FILE:LINE:COL: message`. `model` validated loc[skip:]."""
    key = ".".join(str(part) for part in loc) or "(top level)"
    message = err["msg"]
    if err["type"] == "extra_forbidden":
        message = "unknown key" + (f" for plugin {plugin!r}" if plugin else "")
        allowed = _fields_at(model, loc[skip:-1])
        if allowed:
            close = difflib.get_close_matches(str(loc[-1]), allowed, n=1)
            message += f"; did you mean {close[0]!r}?" if close else f"; allowed keys: {', '.join(allowed)}"
    elif err["type"] == "missing":
        message = "required key is missing"
    elif "input" in err and err["type"] not in ("value_error",):
        message += f" (got {err['input']!r})"
    return f"{key} at {doc.where(loc)}: {message}"


def _fields_at(model: type[BaseModel], loc: tuple) -> list[str]:
    """Field names of the (nested) model found by following loc from `model`."""
    for part in loc:
        field = model.model_fields.get(part) if isinstance(part, str) else None
        annotation = field.annotation if field else None
        candidates = [annotation, *typing.get_args(annotation)]
        nested = [c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)]
        if not nested:
            return []
        model = nested[0]
    return [name for name in model.model_fields if model.model_config.get("extra") == "forbid"]


def apply_overrides(doc: PositionedYaml, overrides: list[str]) -> None:
    """Apply `a.b.c=value` overrides (value parsed as YAML) in place; their position is the option."""
    for override in overrides:
        key, sep, raw_value = override.partition("=")
        if not sep or not key:
            raise ConfigError([f"--set {override!r}: expected KEY.PATH=VALUE, e.g. controller.gain=0.3"])
        try:
            value = yaml.safe_load(raw_value)
        except yaml.YAMLError:
            value = raw_value
        parts = key.split(".")
        node = doc.data
        for depth, part in enumerate(parts[:-1]):
            child = node.get(part) if isinstance(node, dict) else None
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                raise ConfigError([f"--set {override!r}: {'.'.join(parts[:depth + 1])} is not a section"])
            node = child
        node[parts[-1]] = value
        path = tuple(parts)
        for stale in [p for p in doc.positions if p[:len(path)] == path]:  # the file's keys it replaced
            del doc.positions[stale]
        doc.positions[path] = Position(0, 0)
        doc.origins[path] = f"--set {override}"
