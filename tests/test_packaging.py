"""Packaging: every package folder is listed in pyproject.toml, the schema is current, and
install.sh explains the one dependency conflict it leaves on purpose."""

import subprocess
import sys
from pathlib import Path

import pytest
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



PIP_HEADING = ("ERROR: pip's dependency resolver does not currently take into account all the packages that are "
               "installed. This behaviour is the source of the following dependency conflicts.")


def explain_pip_conflicts(text: str) -> str:
    return subprocess.run(["bash", str(ROOT / "scripts" / "explain-pip-conflicts.sh")], input=text,
                          capture_output=True, text=True, check=True).stdout


def test_install_sh_explains_sapiens_missing_opencv_in_one_line_and_keeps_other_conflicts():
    sapien = "sapien 3.0.3 requires opencv-python, which is not installed.\n"
    only = explain_pip_conflicts(f"{PIP_HEADING}\n{sapien}").splitlines()
    assert len(only) == 1 and only[0].startswith("install.sh: pip reports that sapien requires opencv-python: "
                                                 "expected.") and "--no-deps" in only[0]
    other = "foo 1.0 requires bar>=2, but you have bar 1.0 which is incompatible.\n"
    mixed = explain_pip_conflicts(f"{PIP_HEADING}\n{sapien}{other}WARNING: a warning\n").splitlines()
    assert mixed[1:] == [PIP_HEADING, other.strip(), "WARNING: a warning"]
    assert "explain-pip-conflicts.sh" in (ROOT / "scripts" / "install.sh").read_text()


def test_the_filter_matches_what_pip_prints_for_this_environment():
    """pip's own words for sapien's conflict (`pip check` prints the same line as the check after
    an install), where SAPIEN was installed as install.sh does."""
    check = subprocess.run([sys.executable, "-m", "pip", "check"], capture_output=True, text=True).stdout
    line = next((line for line in check.splitlines() if line.startswith("sapien ")), None)
    if line is None:
        pytest.skip("sapien is not installed without its opencv-python here")
    assert explain_pip_conflicts(f"{PIP_HEADING}\n{line}\n").startswith("install.sh: pip reports that sapien")
