"""controller.keep_in_view on the real pipeline (the projection backend): from a start where the
mean Jacobian's curved image paths take a dot out of the image, the fast example converges with
it and loses the dot without it; where no dot comes near the border, it changes nothing."""

import json

import pytest

from uvs_core.bench.suite import PROJECTED_WORLD
from uvs_core.config import load_pipeline
from uvs_core.runtime.runner import run_pipeline

# A start of the wide distribution (benchmarks/suites/keep_in_view.yaml) from which the mean's
# curved paths take dot 1 down to the image's bottom edge (it starts 78 px above it).
NEAR_THE_BORDER = "task.start.joints=[-0.231351, -1.319104, 0.917665, -1.034978, -1.708045, 1.647922]"


def run(uvs_host, tmp_path, name, *overrides):
    sets = [f"record.dir={tmp_path}", f"record.name={name}", "record.progress=false", "record.plots=false",
            "task.max_steps=2500", *PROJECTED_WORLD, *overrides]
    result = run_pipeline(load_pipeline("examples/four_dots_fast.yaml", uvs_host, sets))
    rows = [json.loads(line) for line in (tmp_path / name / "steps.jsonl").read_text().splitlines()]
    return result, rows


@pytest.mark.slow
def test_a_start_near_the_border_converges_with_it_and_loses_a_dot_without_it(uvs_host, tmp_path):
    kept, _ = run(uvs_host, tmp_path, "kept", NEAR_THE_BORDER)
    assert kept.exit_code == 0 and kept.summary["converged"], kept.summary["end_reason"]
    assert kept.summary["final_true_error_px"] < 0.1
    lost, _ = run(uvs_host, tmp_path, "lost", NEAR_THE_BORDER, "controller.keep_in_view=null")
    assert not lost.summary["converged"]
    assert "touches the image border" in lost.summary["end_reason"]


def test_far_from_the_border_the_run_is_the_one_without_it(uvs_host, tmp_path):
    """The paper's start: no dot nears the border, so every command is the mean's, bit for bit."""
    (_, with_it), (_, without) = (run(uvs_host, tmp_path, name, "task.max_steps=300", *extra)
                                  for name, extra in (("with", ()), ("without", ("controller.keep_in_view=null",))))
    assert len(with_it) == len(without) == 300
    assert [row["u"] for row in with_it] == [row["u"] for row in without]
