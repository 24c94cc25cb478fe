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
from .yaml_positions import PositionedYaml, parse_yaml


@dataclass(frozen=True)
class ValidatedPipeline:
    """A pipeline whose every block passed validation, with the stage class chosen for each."""

    config: PipelineConfig
    stage_classes: dict[str, type[Stage]]
    stage_configs: dict[str, StageConfig]
    source: str
    document: PositionedYaml  # the parsed file, for the position of a problem found at run time
    notes: tuple[str, ...] = ()  # what the overrides did that the user may not expect (options dropped)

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
    notes = tuple(apply_overrides(doc, overrides))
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
        raise ConfigError(sorted(problems, key=lambda problem: problem.line), notes=notes)
    assert config is not None, "the skeleton's problems were raised above"
    return ValidatedPipeline(config, classes, configs, doc.filename, doc, notes)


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


def apply_overrides(doc: PositionedYaml, overrides: Sequence[str]) -> list[str]:
    """Apply `a.b.c=value` overrides (value parsed as YAML) in place; their position is the option.

    `BLOCK.type=X` on a stage block selects plugin X: it is applied before the other overrides,
    and when X differs from the block's type the block starts from X's defaults, since the old
    plugin's options mean nothing to X. Options the same overrides set are kept, whatever their
    order. Returns one note per block whose options were so dropped."""
    parsed = [_parse_override(override) for override in overrides]
    selections = [item for item in parsed if len(item[1]) == 2 and item[1][0] in STAGE_BLOCKS
                  and item[1][1] == "type"]
    notes = []
    for override, (block, _), value in selections:
        old = doc.data.get(block)
        if not isinstance(old, dict) or old.get("type") == value:
            _set(doc, override, (block, "type"), value)
            continue
        kept = {path[1] for _, path, _ in parsed if len(path) > 1 and path[0] == block}
        dropped = [key for key in old if key != "type" and key not in kept]
        whole_block_set = any(path == (block,) for _, path, _ in parsed)
        if dropped and not whole_block_set:
            notes.append(f"{override}: dropped {', '.join(f'{block}.{key}' for key in dropped)} "
                         f"(options of {old.get('type')})")
        _set(doc, override, (block,), {"type": value})  # problems of the new block point at this option
    for item in parsed:
        if not any(item is selection for selection in selections):
            _set(doc, item[0], item[1], item[2])
    return notes


def _parse_override(override: str) -> tuple[str, tuple[str, ...], Any]:
    """(the option as given, the key path, the value parsed as YAML) of `a.b.c=value`."""
    key, sep, raw_value = override.partition("=")
    if not sep or not key:
        raise ConfigError.at(f"--set {override!r}", "expected KEY.PATH=VALUE, e.g. controller.gain=0.3")
    try:
        value = yaml.safe_load(raw_value)
    except yaml.YAMLError:
        value = raw_value
    return override, tuple(key.split(".")), value


def _set(doc: PositionedYaml, override: str, path: tuple[str, ...], value: Any) -> None:
    """Set `path` to `value` in the document; its position, and that of every key under it,
    becomes the option that set it."""
    node = doc.data
    for depth, part in enumerate(path[:-1]):
        child = node.get(part) if isinstance(node, dict) else None
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ConfigError.at(f"--set {override!r}", f"{'.'.join(path[:depth + 1])} is not a section")
        node = child
    node[path[-1]] = value
    for stale in [p for p in doc.positions if p[:len(path)] == path]:  # the file's keys it replaced
        del doc.positions[stale]
    for stale in [p for p in doc.origins if p[:len(path)] == path]:
        del doc.origins[stale]
    doc.origins[path] = f"--set {override}"  # where() looks here before the file's positions
