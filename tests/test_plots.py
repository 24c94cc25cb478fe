"""The Fig. 5 panels from a run directory, with and without ground truth."""

import json

import numpy as np
import pytest

from uvs_core.runtime.plots import PANELS, TimeAxis, panel_drawers, plot_run

REPROBE_AT, PAUSE_S = 20, 6.0  # the row servoing resumes at after a re-probe, and the pause before it


def write_run(run_dir, with_truth: bool, steps: int = 30, with_time: bool = True):
    run_dir.mkdir()
    f_star = [300.0, 200.0, 300.0, 300.0, 400.0, 300.0, 400.0, 200.0]
    with open(run_dir / "steps.jsonl", "w") as out:
        for k in range(steps):
            decay = np.exp(-0.1 * k)
            row = {"step": k + 1, "f": [v + 40 * decay for v in f_star], "f_star": f_star,
                   "q": [0.1 * decay] * 6, "u": [-0.01 * decay] * 6}
            if with_time:
                row["t"] = 3.0 + 0.02 * k + (PAUSE_S if k >= REPROBE_AT else 0.0)
            if k in (0, REPROBE_AT):
                row["estimator_init"] = {"probes": []}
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


def drawn(rows, panel):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure = plt.figure()
    ax = figure.add_subplot(1, 1, 1)
    panel_drawers(rows, {})[panel](ax)
    figure.canvas.draw()
    return figure, ax


@pytest.mark.parametrize("panel", [p for p in PANELS if p not in ("image_trajectories", "camera_path")])
def test_time_panels_run_on_seconds_with_the_reprobe_pause_shaded_and_its_line_labelled(tmp_path, panel):
    import matplotlib.pyplot as plt

    from uvs_core.runtime.recorder import read_steps
    write_run(tmp_path / "run", with_truth=True)
    rows = read_steps(tmp_path / "run")
    figure, ax = drawn(rows, panel)
    assert ax.get_xlabel() == "time (s)"
    t = [row["t"] for row in rows]
    resumed, before = t[REPROBE_AT], t[REPROBE_AT - 1]
    lines = [line for line in ax.get_lines() if line.get_label() == "re-probe"]
    assert len(lines) == 1 and list(lines[0].get_xdata()) == [resumed, resumed]
    shaded = [patch for patch in ax.patches if patch.get_x() == pytest.approx(before)]
    assert len(shaded) == 1 and shaded[0].get_width() == pytest.approx(PAUSE_S + 0.02)
    assert [text.get_text() for text in ax.texts] == ["re-probe 1 (6.0 s)"]
    assert ax.get_xlim()[0] <= t[0] and ax.get_xlim()[1] >= t[-1]  # the axis spans the pause too
    assert "re-probe" in [text.get_text() for text in ax.get_legend().get_texts()]
    plt.close(figure)


def test_the_image_trajectories_mark_where_each_point_was_at_the_reprobe(tmp_path):
    import matplotlib.pyplot as plt

    from uvs_core.runtime.recorder import read_steps
    write_run(tmp_path / "run", with_truth=False)
    rows = read_steps(tmp_path / "run")
    figure, ax = drawn(rows, "image_trajectories")
    marks = next(line for line in ax.get_lines() if line.get_label() == "re-probe")
    f = np.asarray(rows[REPROBE_AT]["f"]).reshape(-1, 2)
    assert np.allclose(marks.get_xdata(), f[:, 0]) and np.allclose(marks.get_ydata(), f[:, 1])
    plt.close(figure)


def test_a_record_without_times_is_drawn_against_control_steps(tmp_path):
    from uvs_core.runtime.recorder import read_steps
    write_run(tmp_path / "run", with_truth=False, with_time=False)
    axis = TimeAxis(read_steps(tmp_path / "run"))
    assert axis.label == "control step" and axis.pauses == [(REPROBE_AT, REPROBE_AT + 1)]
    assert list(axis.x) == list(range(1, 31))


def test_labels_are_plain_text_without_tex_or_subscript_markup(tmp_path):
    import matplotlib.pyplot as plt

    from uvs_core.runtime.recorder import read_steps
    write_run(tmp_path / "run", with_truth=True)
    rows = read_steps(tmp_path / "run")
    for panel in (p for p in PANELS if p != "camera_path"):
        figure, ax = drawn(rows, panel)
        labels = [ax.get_xlabel(), ax.get_ylabel(), ax.get_title()]
        assert not any(mark in label for label in labels for mark in ("$", "_", "\\")), labels
        plt.close(figure)
