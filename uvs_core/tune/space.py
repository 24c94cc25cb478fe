"""The search space against the pipeline it tunes: each key is checked by validating the
pipeline with the key at its bounds (a typo or a value the stage refuses is reported at the
key's line in the tune file), values become --set overrides, and the pipeline's own values
are read so the study's first trial is the untuned pipeline."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ..config.load import ValidatedPipeline, load_pipeline
from ..errors import ConfigError, Problem
from ..host import PluginHost
from .spec import Choice, IntRange, LoadedTune, LogRange, Range


def yaml_value(value: Any) -> str:
    """A value as --set parses it: YAML 1.1 reads `1e-05` as text, `1.0e-05` as a number."""
    if isinstance(value, float) and math.isfinite(value):
        text = repr(value)
        mantissa, _, exponent = text.partition("e")
        return f"{mantissa if '.' in mantissa else mantissa + '.0'}{'e' + exponent if exponent else ''}"
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def overrides(params: dict[str, Any]) -> list[str]:
    return [f"{key}={yaml_value(value)}" for key, value in params.items()]


def probe_values(value_range: Range) -> list[Any]:
    if isinstance(value_range, LogRange):
        return list(value_range.log)
    if isinstance(value_range, IntRange):
        return list(value_range.int)
    if isinstance(value_range, Choice):
        return list(value_range.choice)
    return list(value_range)


def check_space(tune: LoadedTune, pipeline_path: Path, base_overrides: list[str], host: PluginHost) -> None:
    """ConfigError at the key's line in the tune file for a key the pipeline refuses at a bound."""
    problems = []
    for key, value_range in tune.spec.space.items():
        for value in probe_values(value_range):
            try:
                load_pipeline(pipeline_path, host, [*base_overrides, *overrides({key: value})])
            except ConfigError as exc:
                said = "; ".join(problem.message for problem in exc.problems)
                problems.append(Problem(f"space.{key}", f"the pipeline refuses {key}={yaml_value(value)}: {said}",
                                        tune.where("space", key)))
                break
    if problems:
        raise ConfigError(problems)


def current_value(pipeline: ValidatedPipeline, key: str) -> Any:
    """The pipeline's value of a dotted key (a stage option's default too), None when unset."""
    first, *rest = key.split(".")
    value: Any = pipeline.stage_configs.get(first) or getattr(pipeline.config, first, None)
    for part in rest:
        value = value[int(part)] if part.isdigit() and isinstance(value, list) else getattr(value, part, None)
    return value


def within(value: Any, value_range: Range) -> bool:
    if value is None:
        return False
    if isinstance(value_range, Choice):
        return value in value_range.choice
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    low, high = probe_values(value_range)
    return low <= value <= high
