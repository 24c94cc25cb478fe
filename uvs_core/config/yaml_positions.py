"""Parse YAML into plain Python data plus the source position of every key and value, so that
validation errors can say `a.b.c at file.yaml:12:5`."""

from __future__ import annotations

from dataclasses import dataclass

import yaml

from ..errors import ConfigError

Path = tuple  # of str keys and int indices
MAX_DEPTH = 50  # pipeline files nest 4 levels; deeper is a mistake or a recursive alias


@dataclass(frozen=True)
class Position:
    line: int  # 1-based
    column: int  # 1-based


class PositionedYaml:
    def __init__(self, data, positions: dict[Path, Position], filename: str):
        self.data = data
        self.positions = positions
        self.filename = filename
        self.origins: dict[Path, str] = {}  # paths set on the command line, by the option that set them

    def where(self, path: Path) -> str:
        """`file:line:col` of the deepest known prefix of path (or the --set option that set it)."""
        for end in range(len(path), -1, -1):
            prefix = tuple(path[:end])
            if prefix in self.origins:
                return self.origins[prefix]
            position = self.positions.get(prefix)
            if position is not None:
                return f"{self.filename}:{position.line}:{position.column}"
        return self.filename


def parse_yaml(text: str, filename: str) -> PositionedYaml:
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.reader.ReaderError as exc:  # a control character: it has a position, not a mark
        line = text.count("\n", 0, exc.position) + 1
        column = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        raise ConfigError.at("", f"character {chr(exc.character)!r} is not allowed in YAML text",
                             f"{filename}:{line}:{column}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{filename}:{mark.line + 1}:{mark.column + 1}" if mark else filename
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())  # one line
        raise ConfigError.at("", f"YAML syntax error: {problem}", where) from None
    positions: dict[Path, Position] = {}
    if node is None:
        return PositionedYaml({}, positions, filename)
    constructor = yaml.SafeLoader("")

    def construct(node, path: Path):
        try:
            return constructor.construct_object(node, deep=True)
        except (yaml.YAMLError, ValueError) as exc:  # a scalar YAML cannot make a value of: `=`, a bad date
            problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
            raise ConfigError.at(".".join(map(str, path)), f"YAML cannot read this value ({problem}); "
                                 "quote it to make it a string",
                                 f"{filename}:{node.start_mark.line + 1}:{node.start_mark.column + 1}") from None

    def build(node, path: Path):
        here = f"{filename}:{node.start_mark.line + 1}:{node.start_mark.column + 1}"
        if len(path) > MAX_DEPTH:  # also what a recursive alias (&a [*a]) looks like
            raise ConfigError.at(".".join(map(str, path[:3])) + "...", f"nested more than {MAX_DEPTH} levels deep "
                                 "(a recursive YAML alias?)", here)
        positions.setdefault(path, Position(node.start_mark.line + 1, node.start_mark.column + 1))
        if isinstance(node, yaml.MappingNode):
            result = {}
            for key_node, value_node in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    raise ConfigError.at(".".join(map(str, path)), "a key must be a plain name, not a list or mapping",
                                         f"{filename}:{key_node.start_mark.line + 1}:{key_node.start_mark.column + 1}")
                key = construct(key_node, path)
                if key in result:
                    raise ConfigError.at(".".join(map(str, path + (key,))), "duplicate key", f"{filename}:"
                                          f"{key_node.start_mark.line + 1}:{key_node.start_mark.column + 1}")
                # Errors about a key point at the key itself.
                positions[path + (key,)] = Position(key_node.start_mark.line + 1, key_node.start_mark.column + 1)
                result[key] = build(value_node, path + (key,))
            return result
        if isinstance(node, yaml.SequenceNode):
            return [build(item, path + (i,)) for i, item in enumerate(node.value)]
        return construct(node, path)

    return PositionedYaml(build(node, ()), positions, filename)
