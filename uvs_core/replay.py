"""`uvs replay RUN_DIR --estimator TYPE [--set estimator.KEY=VALUE ...]`: feed the increments a
run recorded (steps.jsonl) through any estimator, offline, and score its J_hat against the
recorded true Jacobian step by step. Open loop: the same motion, another estimator; what the
estimate would have been, not where it would have driven the arm. Thousands of times faster
than re-rendering, so it is the tool for tuning an estimator's knobs. (The oracle replays the
recorded true Jacobian of the nearest recorded joint positions, not the exact one.)

Pairing: each row records the estimate the controller used by its seq (increments taken since
the estimator was initialised), and the probes of every (re)initialisation; the replay keeps
the estimate after each increment and scores the one with the row's seq. Replaying the recorded
estimator with its recorded options therefore reproduces the recorded J_hat exactly. After a
re-probe the seqs start again from 0, and so does the replay's count: every step is scored; the
output says how many were (a step whose seq the replay never reached is not, and is counted).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from .bench.report import J_ERROR_LABEL
from .config.load import apply_overrides, describe, read_text_file
from .config.yaml_positions import PositionedYaml, parse_yaml
from .context import RunContext, seeded_rng
from .errors import ConfigError, ExitCode, UvsError
from .host import PluginHost
from .jacobian import relative_error
from .records import GroundTruth, Increment
from .runtime.recorder import read_steps, to_jsonable
from .stages import JacobianEstimator, as_kind


def increment_from_row(row: dict) -> Increment:
    return Increment.between(row["q0"], row["f0"], row["t0"], row["q1"], row["f1"], row["t1"], row["after_gap"])


class RecordedTruth:
    """The run's recorded ground truth, for estimators that read it (the oracle): the true
    Jacobian of the recorded step nearest in joint space."""

    def __init__(self, rows: list[dict]):
        self.rows = [r for r in rows if r.get("truth")]
        self.q = np.array([r["q"] for r in self.rows], float) if self.rows else np.zeros((0, 0))
        self.current: dict | None = self.rows[0] if self.rows else None

    def ground_truth(self) -> GroundTruth:
        if self.current is None:
            raise UvsError("the record has no ground truth")  # replay() refuses such a run for a calibrated estimator
        truth = self.current["truth"]
        return GroundTruth(np.asarray(truth["cam2world"], float), np.asarray(truth["f"], float),
                           np.asarray(truth["J"], float))

    def true_jacobian(self, q: np.ndarray) -> np.ndarray:
        nearest = int(np.argmin(np.linalg.norm(self.q - np.asarray(q, float), axis=1)))
        return np.asarray(self.rows[nearest]["truth"]["J"], float)


@dataclass
class ReplayResult:
    steps: list[dict]  # per recorded control step: step, t, error_recorded, error_replayed, max_abs_diff
    increments: int
    update_wall_s: float  # in the estimator's initialize and update calls
    estimator: str
    total_wall_s: float  # the whole replay, reading the record included
    recorded_estimator: str = "?"  # the type the run itself used
    initialisations: int = 0  # the first one and one per re-probe

    @property
    def scored(self) -> int:
        """Steps whose replayed estimate was found (and compared with the recorded one)."""
        return sum(s["max_abs_diff"] is not None for s in self.steps)

    @property
    def ms_per_increment(self) -> float:
        return 1000.0 * self.update_wall_s / max(self.increments, 1)

    @property
    def ms_per_step(self) -> float:
        """The whole replay's wall time per recorded control step."""
        return 1000.0 * self.total_wall_s / max(len(self.steps), 1)

    def summary(self) -> dict:
        def stats(key):
            values = [s[key] for s in self.steps if s[key] is not None]
            return {"median": float(np.median(values)), "max": float(np.max(values))} if values else None
        diffs = [s["max_abs_diff"] for s in self.steps if s["max_abs_diff"] is not None]
        return {"estimator": self.estimator, "recorded_estimator": self.recorded_estimator,
                "steps": len(self.steps), "steps_scored": self.scored,
                "steps_scored_against_truth": sum(s["error_replayed"] is not None for s in self.steps),
                "initialisations": self.initialisations, "increments": self.increments,
                "ms_per_increment": self.ms_per_increment, "ms_per_step": self.ms_per_step,
                "J_hat_error_recorded": stats("error_recorded"),
                "J_hat_error_replayed": stats("error_replayed"),
                "max_abs_diff_to_recorded": float(max(diffs)) if diffs else None}


def load_estimator(run_dir: Path, host: PluginHost, estimator_type: str | None, overrides: list[str]):
    """The estimator to replay, built and validated like a pipeline's: the recorded block (or
    `estimator_type` with its defaults) with the overrides applied; and the run's seed."""
    doc = recorded_pipeline(run_dir)
    if estimator_type is not None:
        doc.data["estimator"] = {"type": estimator_type}
    not_estimator = [o for o in overrides if not o.startswith("estimator.")]
    if not_estimator:
        raise ConfigError.at(f"--set {not_estimator[0]!r}", "replay takes estimator options, e.g. "
                             "--set estimator.forgetting=0.9")
    apply_overrides(doc, overrides)
    block = doc.data.get("estimator")
    if not isinstance(block, dict) or "type" not in block:
        raise ConfigError.at("estimator", "the recorded pipeline has no estimator block with a type: "
                             "give --estimator TYPE", doc.filename)
    try:
        cls = host.registry.get("estimator", block["type"])
    except KeyError as exc:
        raise ConfigError.at("--estimator", exc.args[0]) from None
    try:
        config = cls.Config.model_validate({k: v for k, v in block.items() if k != "type"})
    except ValidationError as exc:
        raise ConfigError([describe(doc, ("estimator", *err["loc"]), err, cls.Config, skip=1, plugin=cls.name)
                           for err in exc.errors()]) from None
    return as_kind(cls(config), JacobianEstimator), int((doc.data.get("schedule") or {}).get("seed", 0))


def recorded_pipeline(run_dir: Path) -> PositionedYaml:
    """The run's pipeline.yaml, a mapping of sections, or a ConfigError naming the file."""
    path = run_dir / "pipeline.yaml"
    doc = parse_yaml(read_text_file(path, "pipeline file"), str(path))
    if not isinstance(doc.data, dict):
        raise ConfigError.at("", "a pipeline file must be a mapping of sections", f"{path}:1:1")
    return doc


def recorded_estimator_type(run_dir: Path) -> str:
    block = recorded_pipeline(run_dir).data.get("estimator")
    return str(block.get("type", "?")) if isinstance(block, dict) else "?"


def replay(run_dir: Path, host: PluginHost, estimator_type: str | None = None,
           overrides: Sequence[str] = ()) -> ReplayResult:
    run_dir, begun = Path(run_dir), time.perf_counter()
    if not (run_dir / "steps.jsonl").exists() or not (run_dir / "pipeline.yaml").exists():
        raise UvsError(f"{run_dir}: not a run directory (needs steps.jsonl and pipeline.yaml)")
    estimator, seed = load_estimator(run_dir, host, estimator_type, list(overrides))
    rows = read_steps(run_dir)
    if not rows or "increments" not in rows[0]:
        raise UvsError(f"{run_dir}: the record has no increments (record format 1, before uvs recorded them): "
                       "run the pipeline again to replay it")
    truth = RecordedTruth(rows)
    if estimator.calibrated and not truth.rows:
        raise UvsError(f"{run_dir}: estimator {estimator.name!r} replays the recorded ground truth, and this run "
                       "recorded none (not a simulation)")
    estimator.start_run(RunContext(seed, seeded_rng(seed, "estimator"), truth if estimator.calibrated else None))
    m, n = len(rows[0]["f_star"]), len(rows[0]["q"])
    history: dict[int, np.ndarray] = {}
    steps, count, spent, initialisations = [], 0, 0.0, 0
    for row in rows:
        truth.current = row if row.get("truth") else truth.current
        init = row.get("estimator_init")
        started = time.perf_counter()
        if init is not None:
            history = {0: estimator.initialize(m, n, [increment_from_row(p) for p in init["probes"]]).J}
            count, initialisations = 0, initialisations + 1  # seqs count from each initialisation
        for increment in row["increments"]:
            count += 1
            history[count] = estimator.update(increment_from_row(increment)).J
        spent += time.perf_counter() - started if row["increments"] else 0.0
        J_replayed, J_recorded = history.get(row["J_hat_seq"]), np.asarray(row["J_hat"], float)
        J_true = (row.get("truth") or {}).get("J")
        steps.append({"step": row["step"], "t": row["t"],
                      "error_recorded": relative_error(J_recorded, J_true) if J_true is not None else None,
                      "error_replayed": (relative_error(J_replayed, J_true)
                                         if J_true is not None and J_replayed is not None else None),
                      "max_abs_diff": (float(np.max(np.abs(J_replayed - J_recorded)))
                                       if J_replayed is not None else None)})
    increments = sum(len(r["increments"]) for r in rows)
    return ReplayResult(steps, increments, spent, estimator.name, time.perf_counter() - begun,
                        recorded_estimator_type(run_dir), initialisations)


def plot_replay(result: ReplayResult, target: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = [s["t"] for s in result.steps]
    figure, axis = plt.subplots(figsize=(8, 4.5))
    for key, label in (("error_recorded", f"recorded run: {result.recorded_estimator}"),
                       ("error_replayed", f"replayed: {result.estimator}")):
        axis.plot(t, [np.nan if s[key] is None else s[key] for s in result.steps], label=label)
    axis.set(xlabel="t, s", ylabel=J_ERROR_LABEL, yscale="log", title="J_hat against the recorded true Jacobian")
    axis.grid(alpha=0.3)
    axis.legend()
    figure.tight_layout()
    figure.savefig(target, dpi=110)
    plt.close(figure)
    return target


def add_arguments(parser) -> None:
    parser.add_argument("run_dir", type=Path, help="a run directory (steps.jsonl and pipeline.yaml)")
    parser.add_argument("--estimator", help="estimator type to replay (default: the one the run recorded)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="estimator.KEY=VALUE",
                        help="estimator option, e.g. --set estimator.forgetting=0.9 (repeatable)")
    parser.add_argument("--out", type=Path,
                        help="folder for replay.jsonl and replay.png (default: RUN_DIR/replay-TYPE)")


def cmd_replay(args, host: PluginHost) -> int:
    import json
    result = replay(args.run_dir, host, args.estimator, args.overrides)
    out = args.out or args.run_dir / f"replay-{result.estimator}"
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "replay.jsonl", "w") as lines:
        for step in result.steps:
            lines.write(json.dumps(to_jsonable(step)) + "\n")
    summary = result.summary()
    (out / "summary.json").write_text(json.dumps(to_jsonable(summary), indent=2) + "\n")
    plot = plot_replay(result, out / "replay.png")

    def err(stats):
        return "-" if stats is None else f"median {stats['median']:.4f}, max {stats['max']:.4f}"
    print(f"replayed {result.increments} increments of {len(result.steps)} steps through {result.estimator}: "
          f"{result.ms_per_increment:.4f} ms per increment in the estimator, {result.ms_per_step:.4f} ms per "
          "recorded step in all (reading the record included)")
    print(f"  ||J_hat - J||/||J||  recorded: {err(summary['J_hat_error_recorded'])}")
    print(f"                       replayed: {err(summary['J_hat_error_replayed'])}")
    print(f"  {result.scored} of {len(result.steps)} steps scored ({summary['steps_scored_against_truth']} against "
          f"the true Jacobian), {result.initialisations} initialisations (re-probes: "
          f"{max(result.initialisations - 1, 0)})")
    diff = summary["max_abs_diff_to_recorded"]
    print(f"  max |J_replayed - J_recorded| = {'-' if diff is None else f'{diff:.3g}'} px/rad")
    print(f"  {out / 'replay.jsonl'}, {plot}")
    return ExitCode.OK
