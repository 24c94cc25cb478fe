"""`uvs tune TUNE.yaml`: run (or continue) the study, write the best parameters as a pipeline
file, and confirm them against the untuned pipeline on held-out seeds."""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

from ..bench.command import TERMINATED
from ..bench.command import _interrupt as interrupt_on_sigterm
from ..errors import ExitCode, UvsError
from ..host import PluginHost

DEFAULT_OUT = Path("tune-out")


def add_arguments(parser) -> None:
    parser.add_argument("tune", type=Path, metavar="TUNE.yaml", help="the tune file (docs/tune.md)")
    parser.add_argument("--trials", type=int, help="Optuna trials in all (default: the file's `trials`)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                        help="parallel suite trials (default: cores; 1: in this process)")
    parser.add_argument("--engine", choices=("local", "ray"), default="local",
                        help="local worker processes (default) or Ray tasks, as uvs bench")
    parser.add_argument("--address", help="--engine ray: address of an existing Ray cluster")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help="folder of the study's storage (<name>.db), best pipeline and confirmation "
                             "(default: tune-out/)")
    parser.add_argument("--no-confirm", action="store_true", help="skip the held-out confirmation")


def cmd_tune(args, host: PluginHost) -> int:
    from .spec import load_tune
    from .study import Study, import_optuna, trial_runner, write_json
    import_optuna()  # before any work: a missing extra is said at once
    if args.jobs < 1:
        raise UvsError(f"--jobs must be at least 1, got {args.jobs}")
    tune = load_tune(args.tune)
    total = args.trials or tune.spec.trials
    if total < 1:
        raise UvsError(f"--trials must be at least 1, got {total}")
    study = Study(tune, host, args.out)
    run = trial_runner(args.engine, args.jobs, args.address)
    # `kill` stops the study like Ctrl-C (as uvs bench): the engine stops its workers, which a
    # signal to this process alone would leave behind, and the finished trials stay in the storage.
    signal.signal(signal.SIGTERM, interrupt_on_sigterm)
    started = time.perf_counter()
    try:
        optuna_study = study.optimize(run, total)
    except KeyboardInterrupt as exc:
        print(f"uvs tune: interrupted; the finished trials are in {study.storage} (rerun to continue)",
              file=sys.stderr)
        return _stop_status(exc)
    best = optuna_study.best_trial
    name = tune.spec.name
    path = study.write_pipeline(best.params, args.out / f"{name}-best.yaml",
                                f"uvs tune {args.tune.name}: study {name!r}, trial {best.number} of "
                                f"{len(optuna_study.trials)}, objective {best.value:.3f}; tuned values:")
    print(f"uvs tune: best trial {best.number}: {best.value:.3f} {best.params} "
          f"({time.perf_counter() - started:.0f} s); pipeline {path}", file=sys.stderr)
    if tune.spec.confirm is not None and not args.no_confirm:
        try:
            confirmed = study.confirm(run, best.params)
        except KeyboardInterrupt as exc:
            print(f"uvs tune: interrupted in the held-out confirmation; the study and {path} are kept (rerun "
                  "to confirm again)", file=sys.stderr)
            return _stop_status(exc)
        confirmed["study"] = {"trials": len(optuna_study.trials), "best_trial": best.number,
                              "best_value": best.value, "best_attrs": best.user_attrs}
        write_json(args.out / f"{name}-confirm.json", confirmed)
        for which in ("default", "tuned"):
            row = confirmed[which]
            print(f"uvs tune: held-out {confirmed['world']} seeds {confirmed['seeds']}: {which}: success "
                  f"{row['success_rate']:.0%}, median time {row['median_time_s']:.2f} s, median J error "
                  f"{row['median_J_hat_error']}", file=sys.stderr)
    return ExitCode.OK


def _stop_status(interrupt: KeyboardInterrupt) -> int:
    """143 for a study stopped by SIGTERM (the handler raises KeyboardInterrupt(TERMINATED)), else 130."""
    return ExitCode.TERMINATED if str(interrupt) == TERMINATED else ExitCode.INTERRUPTED
