"""The paper's Fig. 5 panels from a run directory: (a) image trajectories, (b) feature error,
(c) camera 3-D path, (d) pose error, (e) joint angles, (f) joint velocity commands.

The time panels are drawn against the rows' `t` (s), so that a pause shows; each re-probe (a row
with `estimator_init` after the first, docs/record-format.md) is marked: the pause before it
shaded, a labelled line where servoing resumes, and a cross on the image trajectories."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .recorder import read_steps

REPROBE_COLOR = "0.35"
PANELS = ("image_trajectories", "feature_error", "camera_path", "pose_error", "joint_angles", "joint_velocities")


def _column(rows: list[dict], *keys) -> np.ndarray:
    values = []
    for row in rows:
        value = row
        for key in keys:
            value = value.get(key) if isinstance(value, dict) else None
        values.append(np.nan if value is None else value)
    return np.array([np.asarray(v, dtype=float) for v in values])


def plot_run(run_dir: Path) -> list[Path]:
    """Write one PNG per panel and fig5.png with all of them; return the paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    rows = read_steps(run_dir)
    goal = json.loads((run_dir / "goal.json").read_text()) if (run_dir / "goal.json").exists() else {}
    drawers = panel_drawers(rows, goal)
    overview = plt.figure(figsize=(15, 9))
    written = []
    for index, (panel, draw) in enumerate(drawers.items()):
        projection = "3d" if panel == "camera_path" else None
        draw(overview.add_subplot(2, 3, index + 1, projection=projection))
        single = plt.figure(figsize=(6, 4.5))
        draw(single.add_subplot(1, 1, 1, projection=projection))
        single.tight_layout()
        path = run_dir / f"fig5_{'abcdef'[PANELS.index(panel)]}_{panel}.png"
        single.savefig(path, dpi=100)
        plt.close(single)
        written.append(path)
    overview.tight_layout()
    overview.savefig(run_dir / "fig5.png", dpi=90)
    plt.close(overview)
    return [run_dir / "fig5.png", *written]


def panel_drawers(rows: list[dict], goal: dict) -> dict:
    """Panel name -> function drawing it into an axes, in PANELS order; the camera path and pose
    error only where the run recorded ground truth."""
    axis = TimeAxis(rows)
    reprobes = reprobe_indices(rows)
    drawers = {
        "image_trajectories": lambda ax: _image_trajectories(ax, _column(rows, "f"),
                                                             np.asarray(goal.get("f_star", []), float), reprobes),
        "feature_error": lambda ax: _feature_error(ax, axis, _column(rows, "f_star") - _column(rows, "f")),
        "camera_path": lambda ax: _camera_path(ax, _column(rows, "truth", "cam2world"), goal),
        "pose_error": lambda ax: _pose_error(ax, axis, _column(rows, "truth", "translation_error_mm"),
                                             _column(rows, "truth", "rotation_error_deg")),
        "joint_angles": lambda ax: _per_joint(ax, axis, _column(rows, "q"), "joint angle (rad)", "(e) joint angles"),
        "joint_velocities": lambda ax: _per_joint(ax, axis, _column(rows, "u"), "command (rad/s)",
                                                  "(f) joint velocity commands"),
    }
    if "truth" not in rows[0]:
        del drawers["camera_path"], drawers["pose_error"]
    return drawers


class TimeAxis:
    """The x values of the time panels: the rows' `t`, s (control steps for a record without
    it), and the spans of the re-probe pauses on that axis."""

    def __init__(self, rows: list[dict]):
        t = _column(rows, "t")
        self.seconds = bool(len(t)) and not np.isnan(t).any()
        self.x = t if self.seconds else _column(rows, "step")
        self.label = "time (s)" if self.seconds else "control step"
        # a re-probe's pause: from the step before it to the step it resumes at
        self.pauses = [(self.x[i - 1], self.x[i]) for i in reprobe_indices(rows)]

    def mark(self, ax) -> None:
        """Shade each re-probe pause and label the line where servoing resumes."""
        for number, (begin, end) in enumerate(self.pauses):
            ax.axvspan(begin, end, color=REPROBE_COLOR, alpha=0.15, lw=0)
            ax.axvline(end, color=REPROBE_COLOR, ls="--", lw=0.9, label="re-probe" if number == 0 else None)
            pause = f" ({end - begin:.1f} s)" if self.seconds else ""
            ax.text(end, 0.5, f"re-probe {number + 1}{pause}", transform=ax.get_xaxis_transform(), rotation=90,
                    ha="right", va="center", fontsize=8, color=REPROBE_COLOR)  # inside the pause, by the line


def reprobe_indices(rows: list[dict]) -> list[int]:
    """Indices of the rows a re-probe precedes: those with `estimator_init` after the first row."""
    return [i for i, row in enumerate(rows) if i > 0 and "estimator_init" in row]


def _image_trajectories(ax, f: np.ndarray, f_star: np.ndarray, reprobes: list[int]) -> None:
    points = f.reshape(len(f), -1, 2)
    for i in range(points.shape[1]):
        line, = ax.plot(points[:, i, 0], points[:, i, 1], lw=1.2, label=f"point {i + 1}")
        ax.plot(points[0, i, 0], points[0, i, 1], "o", color=line.get_color(), mfc="none")
        if f_star.size:
            ax.plot(f_star[2 * i], f_star[2 * i + 1], "*", color=line.get_color(), ms=10)
    if reprobes:
        at = points[reprobes].reshape(-1, 2)
        ax.plot(at[:, 0], at[:, 1], "x", color="k", ms=6, label="re-probe")
    ax.set(xlim=(0, 640), ylim=(480, 0), xlabel="u (px)", ylabel="v (px)", aspect="equal",
           title="(a) image trajectories (o start, * goal)")
    ax.legend(fontsize=7, loc="best")


def _feature_error(ax, axis: TimeAxis, error: np.ndarray) -> None:
    for j in range(error.shape[1]):
        ax.semilogy(axis.x, np.abs(error[:, j]) + 1e-6, lw=0.9, label=f"{'uv'[j % 2]}{j // 2 + 1}")
    axis.mark(ax)
    ax.set(xlabel=axis.label, ylabel="|f* - f| (px)", title="(b) feature error per coordinate")
    ax.legend(fontsize=6, ncol=4)


def _camera_path(ax, cam2world: np.ndarray, goal: dict) -> None:
    if cam2world.ndim == 3:
        xyz = cam2world[:, :3, 3]
        ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], lw=1.5)
        ax.scatter(*xyz[0], marker="o", label="start")
        goal_pose = (goal.get("truth") or {}).get("cam2world")
        if goal_pose is not None:
            ax.scatter(*np.asarray(goal_pose)[:3, 3], marker="*", s=80, label="goal")
        ax.legend(fontsize=7)
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title="(c) camera path (world)")
    ax.set_box_aspect(None, zoom=0.85)  # room for the z label, which the default cuts off


def _pose_error(ax, axis: TimeAxis, translation_mm, rotation_deg) -> None:
    ax.plot(axis.x, translation_mm, label="translation (mm)")
    axis.mark(ax)
    ax.set(xlabel=axis.label, ylabel="translation error (mm)", title="(d) camera pose error")
    twin = ax.twinx()
    twin.plot(axis.x, rotation_deg, color="tab:red", label="rotation (deg)")
    twin.set_ylabel("rotation error (deg)", color="tab:red")
    ax.legend(loc="upper right", fontsize=7)


def _per_joint(ax, axis: TimeAxis, values: np.ndarray, ylabel: str, title: str) -> None:
    for j in range(values.shape[1]):
        ax.plot(axis.x, values[:, j], lw=1.0, label=f"q{j + 1}")
    axis.mark(ax)
    ax.set(xlabel=axis.label, ylabel=ylabel, title=title)
    ax.legend(fontsize=7, ncol=3)
