"""docs/reference/options.md, generated from the JSON Schemas in schemas/ (which `uvs schema` makes
from the plugins' Config models, and `uvs schema --check` keeps current): every pipeline block,
every installed plugin's options and every suite key, with type, default, bounds and the
description the model gives. Never edited by hand; tests/test_docs_pages.py fails when the
committed page differs from what this script writes.

    .venv/bin/python scripts/options_reference.py            # write the page
    .venv/bin/python scripts/options_reference.py --check    # exit 1 when the page is stale
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCHEMAS = ROOT / "schemas"
PAGE = ROOT / "docs" / "reference" / "options.md"
STAGES = ("camera", "features", "estimator", "controller", "arm")
BOUNDS = (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="), ("exclusiveMaximum", "<"),
          ("minItems", "items >="), ("maxItems", "items <="), ("minLength", "length >="))


def ref_name(ref: str) -> str:
    return ref.rsplit("/", 1)[-1]


def type_text(prop: dict) -> str:
    """A property's type as a reader writes it: `number`, `[number]`, `WorldConfig`, `a | b`, a const."""
    if "$ref" in prop:
        name = ref_name(prop["$ref"])
        stage, _, plugin = name.partition("_")
        if stage in STAGES and plugin:
            return f"[`{plugin}`](#{name})"
        return f"[{name}](#{name.lower()})"
    if "enum" in prop:
        return " \\| ".join(f"`{value}`" for value in prop["enum"])
    if "const" in prop:
        return f"`{prop['const']}`"
    if "anyOf" in prop:
        return " \\| ".join(type_text(option) for option in prop["anyOf"])
    if prop.get("type") == "array":
        items = prop.get("items", {})
        if "prefixItems" in prop:
            return "[" + ", ".join(type_text(item) for item in prop["prefixItems"]) + "]"
        return f"[{type_text(items)}]" if items else "list"
    if prop.get("type") == "object" and "additionalProperties" in prop:
        extra = prop["additionalProperties"]
        return f"map of {type_text(extra)}" if isinstance(extra, dict) else "object"
    return str(prop.get("type", "any"))


def bounds_text(prop: dict) -> str:
    options = prop.get("anyOf", [prop])
    found = [f"{sign} {option[key]}" for option in options for key, sign in BOUNDS if key in option]
    return ", ".join(found)


def cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def default_text(prop: dict, required: bool) -> str:
    if required:
        return "required"
    if "default" not in prop:
        return "-"
    return f"`{json.dumps(prop['default'])}`" if not isinstance(prop["default"], dict) else "see below"


def options_table(definition: dict) -> str:
    required = set(definition.get("required", []))
    rows = ["| option | type | default | bounds | meaning |", "|---|---|---|---|---|"]
    for key, prop in definition.get("properties", {}).items():
        rows.append(f"| `{key}` | {type_text(prop)} | {cell(default_text(prop, key in required))} | "
                    f"{cell(bounds_text(prop))} | {cell(prop.get('description', ''))} |")
    return "\n".join(rows) + "\n"


def section(level: int, title: str, definition: dict) -> str:
    description = cell(definition.get("description", "")).strip()
    return f"{'#' * level} {title}\n\n" + (f"{description}\n\n" if description else "") + options_table(definition)


def referenced(definition: dict) -> list[str]:
    """The $defs a definition's options point to, in order (nested blocks such as `world`)."""
    text = json.dumps(definition.get("properties", {}))
    names: list[str] = []
    for part in text.split('"$ref": "')[1:]:
        name = ref_name(part.split('"', 1)[0])
        if name not in names:
            names.append(name)
    return names


def schema_page(schema: dict, title: str, intro: str, level: int) -> list[str]:
    defs = schema.get("$defs", {})
    parts = [f"{'#' * level} {title}\n\n{intro}\n\n" + options_table(schema)]
    shown: set[str] = set()

    def add(name: str, depth: int) -> None:
        if name in shown or name not in defs:
            return
        shown.add(name)
        parts.append(section(depth, name, defs[name]))
        for nested in referenced(defs[name]):
            add(nested, depth)

    for key, prop in schema.get("properties", {}).items():
        options = [ref_name(option["$ref"]) for option in prop.get("anyOf", [prop]) if "$ref" in option]
        if key in STAGES:
            parts.append(f"{'#' * (level + 1)} `{key}`\n\nOne of the installed `{key}` plugins, chosen by `type`.\n")
            for name in options:
                plugin = name.split("_", 1)[1]
                if name not in shown:
                    shown.add(name)
                    parts.append(section(level + 2, f"{key}: `{plugin}`", defs[name]).replace(
                        f"{'#' * (level + 2)} {key}: `{plugin}`", f"{'#' * (level + 2)} {key}: `{plugin}` {{#{name}}}"))
                    for nested in referenced(defs[name]):
                        add(nested, level + 2)
        else:
            for name in options:
                add(name, level + 1)
    for name in defs:  # anything reachable only from deeper down
        add(name, level + 1)
    return parts


def render_page() -> str:
    pipeline = json.loads((SCHEMAS / "pipeline.schema.json").read_text())
    suite = json.loads((SCHEMAS / "suite.schema.json").read_text())
    header = ("<!-- generated by scripts/options_reference.py from schemas/*.schema.json: do not edit -->\n"
              "# Options reference\n\nEvery key a pipeline or suite file may hold, from the JSON Schemas in "
              "`schemas/` (`uvs schema` writes them from the installed plugins' `Config` models). A key not "
              "listed is refused with its `file:line:col`. Units are in each option's name (`_s`, `_rad`, `_px`, "
              "...). Any option can be set on the command line: `--set schedule.seed=3`; a new plugin for a "
              "stage with `--set estimator.type=rls`.\n\n")
    parts = schema_page(pipeline, "Pipeline files", "The top-level blocks of a pipeline YAML file.", 2)
    parts += schema_page(suite, "Suite files", "The keys of a `uvs bench` suite YAML file "
                         "(docs/benchmarking.md).", 2)
    return header + "\n".join(parts)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 when the page is stale")
    args = parser.parse_args()
    text = render_page()
    if args.check:
        if not PAGE.exists() or PAGE.read_text() != text:
            print("docs/reference/options.md differs from schemas/: run scripts/options_reference.py", file=sys.stderr)
            return 1
        return 0
    PAGE.parent.mkdir(parents=True, exist_ok=True)
    PAGE.write_text(text)
    print(f"wrote {PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
