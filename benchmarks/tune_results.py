"""A tuning study of docs/tune.md as a results file: what `uvs tune TUNE.yaml` left in its output
folder (the Optuna storage and the held-out confirmation), so the README and the results pages can
quote it.

    uvs tune examples/tune/robust_kalman.yaml --out tune-out     # the study, then the confirmation
    python benchmarks/tune_results.py --out tune-out             # -> benchmarks/results/tune.json
    python benchmarks/tune_results.py --tune examples/tune/robust_kalman_wider.yaml --results tune_wider

Per Optuna trial: its objective, success rate and median time on the tuning seeds, wall time and
parameters; then the best set, and the untuned and tuned pipelines on the held-out seeds.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results_file import write_results  # noqa: E402

from uvs_core.tune.spec import load_tune  # noqa: E402
from uvs_core.tune.study import import_optuna  # noqa: E402


def study_trials(storage: Path, name: str) -> list[dict]:
    optuna = import_optuna()
    study = optuna.load_study(study_name=name, storage=f"sqlite:///{storage.resolve()}")
    complete = optuna.trial.TrialState.COMPLETE
    return [{"number": trial.number, "objective": trial.value, "success_rate": trial.user_attrs.get("success_rate"),
             "median_time_s": trial.user_attrs.get("median_time_s"), "wall_s": trial.user_attrs.get("wall_s"),
             "params": trial.params} for trial in study.trials if trial.state == complete]


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--tune", default="examples/tune/robust_kalman.yaml", help="the tune file of the study")
    parser.add_argument("--out", type=Path, default=Path("tune-out"), help="the folder `uvs tune --out` wrote")
    parser.add_argument("--results", default="tune", help="the results file's name (benchmarks/results/NAME.json)")
    parser.add_argument("--note", help="what a reader must know besides, e.g. which code the study ran on")
    args = parser.parse_args()
    name = load_tune(args.tune).spec.name  # the tune file as `uvs tune` reads it, checked
    confirm_path = args.out / f"{name}-confirm.json"
    if not confirm_path.exists():
        raise SystemExit(f"{confirm_path} not found: run `uvs tune {args.tune} --out {args.out}` to its end first")
    confirm = json.loads(confirm_path.read_text())
    trials = study_trials(args.out / f"{name}.db", name)
    results = {"tune_file": args.tune, "study": {"trials": len(trials),
                                                 "wall_s": sum(trial["wall_s"] or 0.0 for trial in trials),
                                                 **confirm.pop("study")},
               "held_out": confirm, "trials": trials}
    write_results(args.results, results, note=f"uvs tune {args.tune}: the study on its suite's tuning seeds, then the "
                  f"untuned and the tuned pipeline on the held-out {confirm['world']} seeds"
                  + (f"; {args.note}" if args.note else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
