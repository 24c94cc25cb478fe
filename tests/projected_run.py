"""A short recorded run of examples/four_dots_fast.yaml on the projection backend (no SAPIEN), for
tests of what reads a run directory (replay, export)."""

from __future__ import annotations

from pathlib import Path

from checkout import ROOT

from uvs_core.bench.suite import PROJECTED_WORLD


def record_projected_run(folder: Path, steps: int) -> Path:
    """The run directory of a `steps`-step run (not converged) recorded under `folder`."""
    from uvs_core.config import load_pipeline
    from uvs_core.host import PluginHost
    from uvs_core.runtime.runner import run_pipeline
    overrides = [f"record.dir={folder}", "record.name=run", "record.progress=false", "record.plots=false",
                 f"task.max_steps={steps}", *PROJECTED_WORLD]
    run_pipeline(load_pipeline(ROOT / "examples" / "four_dots_fast.yaml", PluginHost(), overrides))
    return folder / "run"
