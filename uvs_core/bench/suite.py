"""The suite file: a base pipeline, variants (overrides of it), scenarios (start poses, faults)
and how many seeded trials each. Validated like pipelines: every problem as
`key.path at file:line:col`.

    name: wide_starts                      # results go to bench-out/<name>.jsonl
    pipeline: ../examples/four_dots_fast.yaml
    trials: 50                             # seeds first_seed .. first_seed + trials - 1
    baseline: oracle                       # ratios are taken against this variant
    variants:
      - {name: fast}
      - {name: oracle, set: ["estimator={type: oracle}"]}
      - {name: paper, pipeline: ../examples/four_dots.yaml, set: [schedule.reprobe_on_stall=false]}
    scenarios:
      - {name: paper, start: pipeline, trials: 1}
      - name: wide
        start: {random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.1, distance_m: [0.35, 1.0]}}
      - {name: outliers, start: {random: {}}, set: [faults.feature_outliers.rate=0.02]}
"""

from __future__ import annotations

import json
import typing
from pathlib import Path
from typing import Literal

from pydantic import Field, ValidationError, model_validator

from ..config.load import ValidatedPipeline, describe, load_pipeline, read_text_file
from ..config.model import Strict
from ..config.yaml_positions import PositionedYaml, parse_yaml
from ..errors import ConfigError, Problem
from ..host import PluginHost

# A random start is drawn this many times at most, from the suite's first seed, when the suite
# loads: enough to accept a start from any distribution the trials can draw from in practice
# (a rate of 10 % fails 40 draws 1.5 % of the time), few enough to take seconds when the arm
# cannot reach the poses (one unreachable pose: ~0.1 s of IK).
LOAD_CHECK_DRAWS = 40


class Variant(Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="the variant's name in tables and paths")
    pipeline: str | None = Field(default=None,
                                 description="pipeline file, relative to the suite file (default: the suite's)")
    set: list[str] = Field(default_factory=list, description="--set style overrides, KEY.PATH=VALUE")


class RandomStart(Strict):
    random: dict = Field(default_factory=dict, description="options of the arm's start distribution, drawn from "
                         "each seed (sapien_arm: roll_deg [low, high] deg about the optical axis; tilt_deg, the "
                         "largest tilt of the optical axis, deg; lateral_m, the largest sideways shift, m; "
                         "distance_m [low, high], the camera's absolute distance to the board, m; margin_px, every "
                         "dot this far inside the image, px); checked by sampling when the suite loads")


class Scenario(Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="the scenario's name in tables and paths")
    start: Literal["pipeline"] | RandomStart = Field(default="pipeline", description="'pipeline': the pipeline's own "
                                                     "task.start; or {random: {...}}: a start drawn from each seed")
    trials: int | None = Field(default=None, ge=1, description="trials of this scenario (default: the suite's)")
    set: list[str] = Field(default_factory=list, description="overrides for every trial of this scenario "
                                                             "(e.g. faults), applied after the variant's")
    variants: list[str] | None = Field(default=None,
                                       description="run only these variants in this scenario (default: all)")


METRICS = ("success", "time_to_converge_s", "final_true_error_px", "reprobes", "J_hat_error", "compute_ms")


# `world: projected`: the projection backend's stages in place of sapien_arm, sapien_camera and
# white_blobs, everything else as the pipeline has it (docs/projected.md).
PROJECTED_WORLD = ("arm.type=projected_arm", "camera.type=projected_camera", "features.type=projected_points")


class Suite(Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="the suite's name: its results file")
    pipeline: str = Field(description="base pipeline file, relative to the suite file")
    set: list[str] = Field(default_factory=list, description="overrides for every trial")
    world: Literal["rendered", "projected"] = Field(default="rendered", description="'projected': every trial on "
                                                    "the projection backend (docs/projected.md)")
    trials: int = Field(default=10, ge=1, description="trials per scenario (seeds first_seed, first_seed + 1, ...)")
    first_seed: int = Field(default=0, ge=0, description="seed of the first trial")
    baseline: str | None = Field(default=None, description="variant the time ratios are taken against")
    variants: list[Variant] = Field(min_length=1)
    scenarios: list[Scenario] = Field(min_length=1)
    metrics: list[Literal[METRICS]] = Field(default=list(METRICS), description="columns of the report")  # type: ignore[valid-type]
    keep_runs: Literal["none", "failed", "all"] = Field(default="failed",
                                                        description="which trials' run directories to "
                                                                    "keep next to the results (all: ~5 MB a trial)")

    @model_validator(mode="after")
    def _names(self):
        for what, items in (("variant", self.variants), ("scenario", self.scenarios)):
            names = [item.name for item in items]
            duplicate = next((name for name in names if names.count(name) > 1), None)
            if duplicate:
                raise ValueError(f"{what} name {duplicate!r} is used twice")
        known = {v.name for v in self.variants}
        for scenario in self.scenarios:
            unknown = sorted(set(scenario.variants or ()) - known)
            if unknown:
                raise ValueError(f"scenario {scenario.name!r} names unknown variants {unknown}; "
                                 f"variants: {sorted(known)}")
        if self.baseline is not None and self.baseline not in known:
            raise ValueError(f"baseline {self.baseline!r} is not a variant; variants: "
                             + ", ".join(v.name for v in self.variants))
        return self


class LoadedSuite:
    """A validated suite with its file's location (pipelines are relative to it) and, per
    (variant, scenario), the pipeline every trial of that pair runs (validated with all its
    overrides)."""

    def __init__(self, suite: Suite, path: Path):
        self.suite, self.path = suite, path
        self.pipelines: dict[tuple[str, str], ValidatedPipeline] = {}

    def pipeline_path(self, variant: Variant) -> Path:
        return (self.path.parent / (variant.pipeline or self.suite.pipeline)).resolve()

    def overrides(self, variant: Variant, scenario: Scenario) -> tuple[str, ...]:
        world = PROJECTED_WORLD if self.suite.world == "projected" else ()
        return (*world, *self.suite.set, *variant.set, *scenario.set)

    def runs(self, variant: Variant, scenario: Scenario) -> bool:
        return scenario.variants is None or variant.name in scenario.variants


def load_suite(path: str | Path, host: PluginHost) -> LoadedSuite:
    path = Path(path)
    doc = parse_yaml(read_text_file(path, "suite file"), str(path))
    if not isinstance(doc.data, dict):
        raise ConfigError.at("", "a suite file must be a mapping", f"{path}:1:1")
    try:
        suite = Suite.model_validate(doc.data)
    except ValidationError as exc:
        raise ConfigError(sorted((describe(doc, tuple(err["loc"]), err, Suite) for err in exc.errors()),
                                 key=lambda problem: problem.line)) from None
    loaded = LoadedSuite(suite, path)
    _check_pipelines_and_starts(loaded, doc, host)
    return loaded


def _check_pipelines_and_starts(loaded: LoadedSuite, doc: PositionedYaml, host: PluginHost) -> None:
    """Second phase: every (variant, scenario) pipeline validates with all its overrides, and
    every random start validates against that pipeline's arm's start distribution."""
    suite, problems, checked = loaded.suite, [], {}
    for v_index, variant in enumerate(suite.variants):
        for s_index, scenario in enumerate(suite.scenarios):
            if not loaded.runs(variant, scenario):
                continue
            where = (f"variants.{v_index} ({variant.name}) at {doc.where(('variants', v_index))} in scenario "
                     f"{scenario.name!r} at {doc.where(('scenarios', s_index))}")
            try:
                pipeline = load_pipeline(loaded.pipeline_path(variant), host, list(loaded.overrides(variant, scenario)))
            except ConfigError as exc:
                problems += [Problem(problem.key, f"{problem.message} (in {where})", problem.where)
                             for problem in exc.problems]
                continue
            loaded.pipelines[(variant.name, scenario.name)] = pipeline
            if isinstance(scenario.start, RandomStart):
                problems += _start_problems(doc, s_index, scenario.start, variant, pipeline, suite.first_seed,
                                            checked)
    if problems:
        raise ConfigError(list(dict.fromkeys(problems)))


def _start_problems(doc, s_index: int, start: RandomStart, variant: Variant, pipeline: ValidatedPipeline,
                    seed: int, checked: dict[str, str | None]) -> list[Problem]:
    from ..capabilities import RandomStarts
    key = ("scenarios", s_index, "start", "random")
    name, where = ".".join(map(str, key)), doc.where(key)
    arm = pipeline.stage_classes["arm"]
    if not isinstance(arm, RandomStarts):
        return [Problem(name, f"arm type {arm.name!r} of variant {variant.name!r} cannot draw random starts "
                        "(a simulated arm such as sapien_arm can)", where)]
    distribution = typing.cast(RandomStarts, arm).StartDistribution  # the class itself provides the protocol
    problems = []
    if pipeline.config.task.desired.from_joints is None:
        problems.append(Problem(name, f"random starts need the goal pose: variant {variant.name!r} gives "
                                "task.desired.features, not from_joints", where))
    try:
        drawn = distribution.model_validate(start.random)
    except ValidationError as exc:
        return problems + [describe(doc, (*key, *err["loc"]), err, distribution, skip=len(key))
                           for err in exc.errors()]
    if not problems:
        failure = _draw_failure(typing.cast(RandomStarts, arm), pipeline, drawn, seed, checked)
        if failure is not None:
            problems.append(Problem(name, f"{failure} (sampled from seed {seed} when the suite loads)", where))
    return problems


def _draw_failure(arm, pipeline: ValidatedPipeline, distribution, seed: int,
                  checked: dict[str, str | None]) -> str | None:
    """Why `arm` draws no start from `distribution` in LOAD_CHECK_DRAWS seeded draws, or None
    when it does. Pipelines with the same world, camera and goal share one check."""
    import numpy as np
    desired = pipeline.config.task.desired.from_joints
    configs = pipeline.stage_configs
    key = json.dumps([configs["arm"].model_dump(mode="json"), configs["camera"].model_dump(mode="json"),
                      desired, distribution.model_dump(mode="json"), seed], sort_keys=True)
    if key not in checked:
        try:
            arm.random_start(configs, np.asarray(desired, dtype=float), np.random.default_rng(seed), distribution,
                             max_draws=LOAD_CHECK_DRAWS)
            checked[key] = None
        except (RuntimeError, ValueError) as exc:
            checked[key] = str(exc)
    return checked[key]
