"""Load and validate a pipeline file, collecting every problem with its YAML position."""

from __future__ import annotations

import difflib
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import ConfigError, Problem
from ..host import PluginHost
from ..stages import Stage, StageConfig
from .model import STAGE_BLOCKS, PipelineConfig
from .requirements import requirement_problems
from .yaml_positions import Position, PositionedYaml, parse_yaml


@dataclass(frozen=True)
class ValidatedPipeline:
    """A pipeline whose every block passed validation, with the stage class chosen for each."""

    config: PipelineConfig
    stage_classes: dict[str, type[Stage]]
    stage_configs: dict[str, StageConfig]
    source: str
    document: PositionedYaml  # the parsed file, for the position of a problem found at run time

    def where(self, key: str) -> str:
        """`file:line:col` (or the --set option) of a dotted key, for problems found at run time."""
        return self.document.where(tuple(int(part) if part.isdigit() else part for part in key.split(".")))

    def build_stages(self) -> dict[str, Stage]:
        return {block: self.stage_classes[block](self.stage_configs[block]) for block in STAGE_BLOCKS}


def load_pipeline(path: str | Path, host: PluginHost, overrides: Sequence[str] = ()) -> ValidatedPipeline:
    path = Path(path)
    return validate_pipeline(parse_yaml(read_text_file(path, "pipeline file"), str(path)), host, overrides)


def read_text_file(path: Path, what: str) -> str:
    """The UTF-8 text of a pipeline or suite file, or a ConfigError saying why it cannot be read."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError.at("", f"cannot read {what} {path}: {exc.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise ConfigError.at("", f"not a UTF-8 text file (byte {exc.start}: {data[exc.start:exc.start + 1]!r}); "
                             f"a {what} is YAML text", f"{path}:{line}:1") from None


def validate_pipeline(doc: PositionedYaml, host: PluginHost, overrides: Sequence[str] = ()) -> ValidatedPipeline:
    if not isinstance(doc.data, dict):
        raise ConfigError.at("", "a pipeline file must be a mapping of sections", f"{doc.filename}:1:1")
    apply_overrides(doc, overrides)
    problems: list[Problem] = []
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
            problems.append(Problem(f"{block}.type", exc.args[0] + (f" ({hint})" if hint else ""),
                                    doc.where((block, "type"))))
            continue
        options = {k: v for k, v in raw.items() if k != "type"}
        try:
            configs[block] = cls.Config.model_validate(options)
            classes[block] = cls
        except ValidationError as exc:
            problems += [describe(doc, (block, *err["loc"]), err, cls.Config, skip=1, plugin=name)
                         for err in exc.errors()]
    if config is not None and len(classes) == len(STAGE_BLOCKS):
        problems += requirement_problems(doc, config, classes, configs)
    if problems:
        raise ConfigError(sorted(problems, key=lambda problem: problem.line))
    assert config is not None, "the skeleton's problems were raised above"
    return ValidatedPipeline(config, classes, configs, doc.filename, doc)


def describe(doc: PositionedYaml, loc: tuple, err: Mapping[str, Any], model: type[BaseModel],
             skip: int = 0, plugin: str | None = None) -> Problem:
    """The problem pydantic reported as `err` for key path `loc`; `model` validated loc[skip:]."""
    key = ".".join(str(part) for part in loc) or "(top level)"
    message = err["msg"]
    if err["type"] == "extra_forbidden":
        message = "unknown key" + (f" for plugin {plugin!r}" if plugin else "")
        allowed = _fields_at(model, loc[skip:-1])
        home = next((name for name in allowed if loc[-1] in _fields_at(model, (*loc[skip:-1], name))), None)
        if home is not None:  # a key of a nested block given one level up (sapien_arm's world options moved so)
            message += f"; it goes in the {home!r} block: {'.'.join(str(part) for part in (*loc[:-1], home, loc[-1]))}"
        elif allowed:
            close = difflib.get_close_matches(str(loc[-1]), allowed, n=1)
            message += f"; did you mean {close[0]!r}?" if close else f"; allowed keys: {', '.join(allowed)}"
    elif err["type"] == "missing":
        message = "required key is missing"
    elif "input" in err and err["type"] not in ("value_error",):
        message += f" (got {err['input']!r})"
    return Problem(key, message, doc.where(loc))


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


def apply_overrides(doc: PositionedYaml, overrides: Sequence[str]) -> None:
    """Apply `a.b.c=value` overrides (value parsed as YAML) in place; their position is the option."""
    for override in overrides:
        key, sep, raw_value = override.partition("=")
        if not sep or not key:
            raise ConfigError.at(f"--set {override!r}", "expected KEY.PATH=VALUE, e.g. controller.gain=0.3")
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
                raise ConfigError.at(f"--set {override!r}", f"{'.'.join(parts[:depth + 1])} is not a section")
            node = child
        node[parts[-1]] = value
        path = tuple(parts)
        for stale in [p for p in doc.positions if p[:len(path)] == path]:  # the file's keys it replaced
            del doc.positions[stale]
        doc.positions[path] = Position(0, 0)
        doc.origins[path] = f"--set {override}"
