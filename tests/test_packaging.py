"""Packaging: every package folder is listed in pyproject.toml, and the schema is current."""

from pathlib import Path

import tomllib

from uvs_core.schema import schema_files

ROOT = Path(__file__).resolve().parent.parent


def test_every_package_folder_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = set()
    for top, name in (("uvs_core", "uvs_core"), ("plugins", "uvs_plugins")):
        for init in (ROOT / top).rglob("__init__.py"):
            relative = init.parent.relative_to(ROOT / top).parts
            found.add(".".join((name, *relative)))
    assert found == listed


def test_committed_schemas_match_the_builtin_plugins(uvs_host):
    for name, text in schema_files(uvs_host).items():
        committed = (ROOT / "schemas" / name).read_text()
        assert committed == text, f"run `uvs schema` and commit schemas/{name}"

