"""What a validation problem says, on small models of the test's own (no plugin host): the key
path, 'required key is missing', the value that failed a constraint (not for a validator's own
message), an unknown key with the close match or the allowed keys, or with the block it belongs
in when it was given a level too high (through an optional block too); a file that is not UTF-8
named at its line; a dotted key with a list index located at that item."""

from __future__ import annotations

import errno
import os

import pytest
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from uvs_core.config.load import ValidatedPipeline, describe, load_pipeline
from uvs_core.config.yaml_positions import parse_yaml
from uvs_core.errors import ConfigError

FORBID = ConfigDict(extra="forbid")


class Deep(BaseModel):
    model_config = FORBID
    needle: int = 0


class Inner(BaseModel):
    model_config = FORBID
    alpha: int = 0
    deep: Deep | None = None


class Outer(BaseModel):
    model_config = FORBID
    inner: Inner = Field(default_factory=Inner)
    rate: float = Field(default=1.0, gt=0)
    name: str = "x"
    items: list[Deep] = []

    @field_validator("name")
    @classmethod
    def _not_bad(cls, value):
        if value == "bad":
            raise ValueError("name must not be 'bad'")
        return value


class Pair(BaseModel):
    low: float
    high: float

    @model_validator(mode="after")
    def _ordered(self):
        if self.low > self.high:
            raise ValueError("low must not exceed high")
        return self


def problems(model: type[BaseModel], data: dict, block: str | None = None, text: str = "{}\n") -> list[str]:
    """Each problem of validating `data` with `model`, as the loader words it (`block`: a plugin's
    options under that block, as a stage block's are)."""
    doc = parse_yaml(text, "p.yaml")
    with pytest.raises(ValidationError) as caught:
        model.model_validate(data)
    if block is None:
        return [str(describe(doc, tuple(err["loc"]), err, model)) for err in caught.value.errors()]
    return [str(describe(doc, (block, *err["loc"]), err, model, skip=1, plugin="plug"))
            for err in caught.value.errors()]


def test_a_model_wide_problem_is_at_the_top_level():
    assert problems(Pair, {"low": 2.0, "high": 1.0}) == [
        "(top level) at p.yaml:1:1: Value error, low must not exceed high"]


def test_a_missing_key_is_named_as_missing():
    assert problems(Pair, {"low": 1.0}) == ["high at p.yaml:1:1: required key is missing"]


def test_a_failed_constraint_shows_the_value_and_a_validators_message_does_not():
    (rate,) = problems(Outer, {"rate": -2})
    assert rate == "rate at p.yaml:1:1: Input should be greater than 0 (got -2)"
    (name,) = problems(Outer, {"name": "bad"})
    assert name == "name at p.yaml:1:1: Value error, name must not be 'bad'"


def test_an_unknown_key_names_the_close_match_or_else_every_allowed_key():
    assert problems(Outer, {"inner": {"alpah": 1}}) == [
        "inner.alpah at p.yaml:1:1: unknown key; did you mean 'alpha'?"]
    assert problems(Outer, {"inner": {"zzz": 1}}) == [
        "inner.zzz at p.yaml:1:1: unknown key; allowed keys: alpha, deep"]


def test_a_key_given_a_level_too_high_is_sent_to_its_block_even_an_optional_one():
    assert problems(Outer, {"inner": {"needle": 3}}, block="blk") == [
        "blk.inner.needle at p.yaml:1:1: unknown key for plugin 'plug'; it goes in the 'deep' block: "
        "blk.inner.deep.needle"]


def test_an_unknown_key_in_a_list_item_is_reported_without_suggestions():
    assert problems(Outer, {"items": [{"needle": 1}, {"bogus": 1}]}) == ["items.1.bogus at p.yaml:1:1: unknown key"]


def test_a_file_that_is_not_utf8_is_refused_at_the_line_of_its_first_bad_byte(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_bytes(b"arm: {}\ncamera: \xff\n")
    with pytest.raises(ConfigError) as caught:
        load_pipeline(path, host=None)  # type: ignore[arg-type]  # refused before any plugin is looked up
    (problem,) = caught.value.problems
    assert (problem.key, problem.where) == ("", f"{path}:2:1")
    assert problem.message == "not a UTF-8 text file (byte 16: b'\\xff'); a pipeline file is YAML text"


def test_a_file_that_cannot_be_read_is_refused_naming_it(tmp_path):
    path = tmp_path / "missing.yaml"
    with pytest.raises(ConfigError) as caught:
        load_pipeline(path, host=None)  # type: ignore[arg-type]
    (problem,) = caught.value.problems
    assert (problem.key, problem.message) == ("", f"cannot read pipeline file {path}: {os.strerror(errno.ENOENT)}")


def test_a_problem_of_a_loaded_file_is_located_in_that_file(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("arm: {type: x\n")
    with pytest.raises(ConfigError) as caught:
        load_pipeline(path, host=None)  # type: ignore[arg-type]  # a syntax error: refused before any plugin
    assert caught.value.problems[0].where == f"{path}:2:1"


def test_a_dotted_key_with_a_list_index_is_located_at_that_item():
    text = "task:\n  start:\n    joints: [0.1,\n             0.2]\n"
    pipeline = ValidatedPipeline(None, {}, {}, "p.yaml", parse_yaml(text, "p.yaml"))  # type: ignore[arg-type]
    assert pipeline.where("task.start.joints.1") == "p.yaml:4:14"
    assert pipeline.where("task.start.joints") == "p.yaml:3:5"
