"""`uvs tune TUNE.yaml`: an Optuna search over pipeline options, each parameter set scored by a
bench suite's trials, the study kept in SQLite (docs/tune.md)."""
