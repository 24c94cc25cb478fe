"""Reading YAML with positions: each way a file can be unreadable refused with its key path, what
is wrong and its file:line:col; every key and item at its position; `where` of a key at its
deepest known prefix, or at the --set option that set it."""

from __future__ import annotations

import pytest

from uvs_core.config.yaml_positions import MAX_DEPTH, Position, parse_yaml
from uvs_core.errors import ConfigError


def refusal(text: str) -> tuple[str, str, str]:
    with pytest.raises(ConfigError) as caught:
        parse_yaml(text, "p.yaml")
    (problem,) = caught.value.problems
    return problem.key, problem.message, problem.where


@pytest.mark.parametrize("text, key, message, where", [
    ("a: 1\nb: x\x07y\n", "", "character '\\x07' is not allowed in YAML text", "p.yaml:2:5"),
    ("\nb: x\x07y\nc: 2\nd: 3\n", "", "character '\\x07' is not allowed in YAML text", "p.yaml:2:5"),
    ("a\n\nb: x\x07y\n", "", "character '\\x07' is not allowed in YAML text", "p.yaml:3:5"),
    ("a: [1,\nb: 2\n", "", "YAML syntax error: expected ',' or ']', but got '<stream end>'", "p.yaml:3:1"),
    ("a:\n  b: !!python/name:os.system x\n", "a.b", "YAML cannot read this value (could not determine a constructor "
     "for the tag 'tag:yaml.org,2002:python/name:os.system'); quote it to make it a string", "p.yaml:2:6"),
    ("a: &x [*x]\n", "a.0.0...", f"nested more than {MAX_DEPTH} levels deep (a recursive YAML alias?)", "p.yaml:1:4"),
    ("a:\n  ? [1, 2]\n  : 3\n", "a", "a key must be a plain name, not a list or mapping", "p.yaml:2:5"),
    ("a:\n  b:\n    ? [1]\n    : 3\n", "a.b", "a key must be a plain name, not a list or mapping", "p.yaml:3:7"),
    ("a:\n  b: 1\n  b: 2\n", "a.b", "duplicate key", "p.yaml:3:3"),
], ids=["control character", "after a first empty line", "after two newlines", "syntax", "unknown tag",
        "recursive alias", "list as key", "list as a nested key", "duplicate"])
def test_each_unreadable_file_is_refused_at_its_place(text, key, message, where):
    assert refusal(text) == (key, message, where)


@pytest.mark.parametrize("text, key, where", [("a:\n  when: 2024-13-45\n", "a.when", "p.yaml:2:9"),
                                              ("a:\n  2024-13-45: 1\n", "a", "p.yaml:2:3")], ids=["value", "key"])
def test_a_date_that_does_not_exist_is_refused_with_pythons_reason(text, key, where):
    refused_key, message, refused_where = refusal(text)
    assert (refused_key, refused_where) == (key, where)
    assert message.startswith("YAML cannot read this value (") and "month" in message
    assert message.endswith("); quote it to make it a string")


def test_nesting_is_allowed_to_the_limit_and_no_deeper():
    at_limit = "[" * MAX_DEPTH + "1" + "]" * MAX_DEPTH  # the innermost item's path has MAX_DEPTH indices
    assert parse_yaml(at_limit, "p.yaml").positions[(0,) * MAX_DEPTH] == Position(1, MAX_DEPTH + 1)
    deeper = "[" + at_limit + "]"
    assert refusal(deeper)[0] == "0.0.0..."


def test_every_key_and_item_has_its_position_and_an_empty_file_is_an_empty_mapping():
    doc = parse_yaml("a:\n  b: [1, 2]\n", "p.yaml")
    assert doc.data == {"a": {"b": [1, 2]}}
    assert doc.positions == {(): Position(1, 1), ("a",): Position(1, 1), ("a", "b"): Position(2, 3),
                             ("a", "b", 0): Position(2, 7), ("a", "b", 1): Position(2, 10)}
    empty = parse_yaml("", "p.yaml")
    assert (empty.data, empty.positions) == ({}, {})


def test_where_is_the_deepest_known_prefix_or_the_option_that_set_it():
    doc = parse_yaml("a:\n  b: [1, 2]\n", "p.yaml")
    assert doc.where(("a", "b", 1)) == "p.yaml:2:10"
    assert doc.where(("a", "b", 1, "x", "y")) == "p.yaml:2:10"
    assert doc.where(("z",)) == "p.yaml:1:1"
    doc.origins[("a", "c")] = "--set a.c=1"
    assert doc.where(("a", "c", "d")) == "--set a.c=1"
    assert parse_yaml("", "q.yaml").where(("a",)) == "q.yaml"
