"""Where the checkout under test is: tests in subfolders of tests/ find the examples and docs
from here, whatever their own depth; and how a test loads one of its scripts."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load_script(path: Path):
    """The module of a script that is not a package's (benchmarks/, scripts/), loaded from its file."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
