"""The Fig. 5 panels from a run directory, with and without ground truth."""

import json

import numpy as np
import pytest

from uvs_core.runtime.plots import plot_run


def write_run(run_dir, with_truth: bool, steps: int = 30):
    run_dir.mkdir()
    f_star = [300.0, 200.0, 300.0, 300.0, 400.0, 300.0, 400.0, 200.0]
    with open(run_dir / "steps.jsonl", "w") as out:
        for k in range(steps):
            decay = np.exp(-0.1 * k)
            row = {"step": k + 1, "f": [v + 40 * decay for v in f_star], "f_star": f_star,
                   "q": [0.1 * decay] * 6, "u": [-0.01 * decay] * 6}
            if with_truth:
                pose = np.eye(4)
                pose[:3, 3] = [0.5 * decay, 0.0, 0.5]
                row["truth"] = {"translation_error_mm": 100 * decay, "rotation_error_deg": 10 * decay,
                                "cam2world": pose.tolist()}
            out.write(json.dumps(row) + "\n")
    (run_dir / "goal.json").write_text(json.dumps({"f_star": f_star}))


@pytest.mark.parametrize("with_truth, panels", [(True, "abcdef"), (False, "abef")])
def test_every_panel_is_written_once_and_the_overview_holds_them(tmp_path, with_truth, panels):
    run_dir = tmp_path / "run"
    write_run(run_dir, with_truth)
    written = plot_run(run_dir)
    assert written[0].name == "fig5.png"
    assert sorted(p.name[5] for p in written[1:]) == list(panels)
    assert all(p.stat().st_size > 5_000 for p in written)
