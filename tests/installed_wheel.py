"""A fresh virtual environment with uvs installed from a wheel of this checkout (not editable) and
README's example plugin installed with its dependencies resolved: what a user outside the checkout
gets. Dependencies come from the package index (pip's cache makes that quick after install.sh)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import venv
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from readme import readme_block

from uvs_core import DISTRIBUTION

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class InstalledVenv:
    python: Path
    uvs: Path
    has_sapien: bool


# What a wheel is not built from: pip builds in the source tree (build/, *.egg-info), so it builds
# from a copy, while other test workers read this checkout's package metadata.
NOT_SOURCE = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info", "uvs_plugins", "runs",
                                    "bench-out", "tune-out", "site", "mutants", "__pycache__", ".pytest_cache",
                                    ".coverage*", "*.so")


def build_wheel(dist_dir: Path) -> Path:
    source = Path(shutil.copytree(ROOT, dist_dir.parent / "source", ignore=NOT_SOURCE))
    # --no-build-isolation: the test venv's setuptools builds it, nothing is downloaded.
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                    "-w", str(dist_dir), str(source)], check=True, capture_output=True, text=True)
    (wheel,) = dist_dir.glob("uvs_servo-*.whl")
    return wheel


def write_example_plugin(source: Path) -> Path:
    source.mkdir(parents=True)
    (source / "uvs_broyden_example.py").write_text(readme_block("example-plugin-module"))
    (source / "pyproject.toml").write_text(readme_block("example-plugin-pyproject"))
    return source


def pip(python: Path, *args: str) -> None:
    result = subprocess.run([str(python), "-m", "pip", "install", "-q", *args], capture_output=True, text=True)
    if result.returncode != 0:
        raise AssertionError(f"pip install {' '.join(args)} failed:\n{result.stdout}\n{result.stderr}")


def sapien_version() -> str | None:
    try:
        return metadata.version("sapien")
    except metadata.PackageNotFoundError:
        return None


def create_installed_venv(work: Path) -> InstalledVenv:
    wheel = build_wheel(work / "dist")
    # The example plugin depends on `uvs-servo`: this constraint makes pip resolve that to the
    # wheel just built (and its own dependencies from the index), whatever the index holds.
    constraints = work / "constraints.txt"
    constraints.write_text(f"{DISTRIBUTION} @ {wheel.as_uri()}\n")
    env_dir = work / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    pip(python, "-c", str(constraints), str(write_example_plugin(work / "uvs-broyden-example")))
    version = sapien_version()
    if version is not None:  # as scripts/install.sh does: the sim extra, then SAPIEN without its deps
        pip(python, f"{DISTRIBUTION}[sim] @ {wheel.as_uri()}")  # (pip refuses an extra of a URL constraint)
        pip(python, "--no-deps", f"sapien=={version}")
    return InstalledVenv(python=python, uvs=env_dir / "bin" / "uvs", has_sapien=version is not None)
