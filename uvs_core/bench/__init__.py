"""`uvs bench`: benchmark suites of (variant, scenario, seed) trials on local worker processes or
a Ray cluster, resumable results, and the report. Modules: suite (the YAML format), trials (one
trial, as a worker runs it), engines (local processes, Ray), results (the JSON-lines file),
report (tables, CSV, plots)."""
