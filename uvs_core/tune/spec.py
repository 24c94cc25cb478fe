"""The tune file: which bench suite scores a parameter set, the search space, the objective,
and the held-out confirmation. Validated like pipelines and suites: every problem as
`key.path at file:line:col`, exit status 2.

    name: robust_kalman                     # the study's name in its storage
    suite: ../benchmarks/suites/tune.yaml   # the trials that score one parameter set
    variant: fast                           # the suite's variant tuned (default: its first)
    trials: 40                              # Optuna trials (a rerun continues the stored study)
    space:
      estimator.state_noise_per_rad: {log: [10, 1.0e4]}
      controller.gain: [0.2, 2.0]           # uniform
      excitation.fade_below_px: {int: [1, 10]}
      controller.jacobian: {choice: [blend, estimate]}
    objective: {minimize: time_to_converge_s, success_at_least: 0.98}
    confirm: {world: rendered, first_seed: 1000, trials: 5}
"""

from __future__ import annotations

import builtins
import math
from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import AfterValidator, Field, ValidationError, field_validator, model_validator

from ..config.load import describe, read_text_file
from ..config.model import Strict
from ..config.yaml_positions import PositionedYaml, parse_yaml
from ..errors import ConfigError, Problem


def _bounds(values: list[float], what: str) -> list[float]:
    if len(values) != 2:
        raise ValueError(f"{what}: give [low, high], got {len(values)} values")
    low, high = values
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ValueError(f"{what}: the bounds must be finite numbers, got [{low}, {high}]")
    if not low < high:
        raise ValueError(f"{what}: the range [{low}, {high}] is empty (low must be below high)")
    return values


class LogRange(Strict):
    log: list[float] = Field(description="[low, high], both > 0: sampled uniformly in log")

    @field_validator("log")
    @classmethod
    def _positive(cls, values):
        _bounds(values, "log range")
        if values[0] <= 0:
            raise ValueError(f"log range: both bounds must be > 0 (a log of {values[0]} is undefined)")
        return values


class IntRange(Strict):
    int: list[builtins.int] = Field(description="[low, high]: an integer, both included")

    @field_validator("int")
    @classmethod
    def _ordered(cls, values):
        return _bounds(values, "int range")


class Choice(Strict):
    choice: list[Union[bool, builtins.int, float, str]] = Field(min_length=1, description="one of these values")


UniformRange = Annotated[list[float], AfterValidator(lambda values: _bounds(values, "range"))]
Range = Union[UniformRange, LogRange, IntRange, Choice]


class Objective(Strict):
    minimize: Literal["time_to_converge_s"] = Field(default="time_to_converge_s", description="the median over "
                                                    "the suite's trials of this metric, a failed trial counting as "
                                                    "the task's longest time")
    success_at_least: float = Field(default=0.98, ge=0, le=1, description="a parameter set that succeeds in fewer "
                                    "of its trials scores worse than any that does not")


class Confirm(Strict):
    world: Literal["rendered", "projected"] = Field(default="rendered", description="the world of the check")
    first_seed: int = Field(default=1000, ge=0, description="the first held-out seed (the study's suite must not "
                            "reach it)")
    trials: int = Field(default=5, ge=1, description="held-out trials per scenario")


class TuneSpec(Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="the study's name (its storage and output files)")
    suite: str = Field(description="bench suite file, relative to this file: its trials score one parameter set")
    variant: str | None = Field(default=None, description="the suite's variant to tune (default: the first)")
    trials: int = Field(default=20, ge=1, description="Optuna trials in all; a rerun continues the stored study")
    seed: int = Field(default=0, ge=0, description="the sampler's seed")
    space: dict[str, Range] = Field(min_length=1, description="pipeline key (as --set takes it) -> its range: "
                                    "[low, high] uniform, {log: [low, high]}, {int: [low, high]} or {choice: [...]}")
    objective: Objective = Objective()
    confirm: Confirm | None = Field(default=None, description="after the study: the default and the best "
                                    "parameters on held-out seeds of this world")

    @model_validator(mode="after")
    def _keys(self):
        for key in self.space:
            if not all(part.isidentifier() or part.isdigit() for part in key.split(".")):
                raise ValueError(f"space key {key!r} is not a dotted pipeline key such as controller.gain")
        return self


class LoadedTune:
    def __init__(self, spec: TuneSpec, path: Path, doc: PositionedYaml):
        self.spec, self.path, self.doc = spec, path, doc

    @property
    def suite_path(self) -> Path:
        return (self.path.parent / self.spec.suite).resolve()

    def where(self, *key) -> str:
        return self.doc.where(key)


def load_tune(path: str | Path) -> LoadedTune:
    path = Path(path)
    doc = parse_yaml(read_text_file(path, "tune file"), str(path))
    if not isinstance(doc.data, dict):
        raise ConfigError.at("", "a tune file must be a mapping", f"{path}:1:1")
    try:
        spec = TuneSpec.model_validate(doc.data)
    except ValidationError as exc:
        raise ConfigError(sorted(_problems(doc, exc.errors()), key=lambda problem: problem.line)) from None
    return LoadedTune(spec, path, doc)


def _problems(doc: PositionedYaml, errors) -> list[Problem]:
    """Each problem once, in words, at its line. pydantic tries each form of a range in turn and
    reports a failure per form: a range's own complaint (an empty range, a log of a negative)
    is the one to show; failing every form only means the shape is wrong."""
    problems, ranges = [], {}
    for err in errors:
        loc = tuple(err["loc"])
        if len(loc) >= 2 and loc[0] == "space":
            ranges.setdefault(loc[1], []).append(err)
        else:
            problems.append(describe(doc, loc, err, TuneSpec))
    for name, found in ranges.items():
        key = ("space", name)
        said = [err["msg"].removeprefix("Value error, ") for err in found if err["type"] == "value_error"]
        for message in dict.fromkeys(said or ["a range is [low, high], {log: [low, high]}, {int: [low, high]} "
                                              "or {choice: [values]}"]):
            problems.append(Problem(f"space.{name}", message, doc.where(key)))
    return list(dict.fromkeys(problems))
