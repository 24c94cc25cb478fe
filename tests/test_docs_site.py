"""The docs site builds with `mkdocs build --strict`: every page in the nav, no broken link or
anchor, the API reference rendered from the docstrings (the `docs` extra, installed by
`scripts/install.sh --test`)."""

import os
import subprocess
import sys

import pytest
from checkout import ROOT


def test_mkdocs_build_strict(tmp_path):
    try:
        import mkdocs  # noqa: F401
        import mkdocstrings  # noqa: F401
    except ImportError:
        if os.environ.get("CI"):
            raise
        pytest.skip("MkDocs is not installed (the docs extra: pip install -e '.[docs]')")
    site = tmp_path / "site"
    result = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
                            cwd=ROOT, capture_output=True, text=True, timeout=600,
                            env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert result.returncode == 0, result.stdout + result.stderr
    api = (site / "reference" / "api" / "index.html").read_text()
    assert "correct" in api and "EstimatorConfig" in api  # mkdocstrings rendered the estimator kit
    assert (site / "results" / "suites" / "index.html").exists()
