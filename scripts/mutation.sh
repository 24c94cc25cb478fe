#!/usr/bin/env bash
# Mutation testing of the safety-critical modules with mutmut (README, "Mutation testing").
#   bash scripts/mutation.sh                      # every module in [tool.mutmut] only_mutate
#   bash scripts/mutation.sh 'uvs_core.runtime.safety.*' 'uvs_plugins.proportional.*'   # some
#   MUTATION_WORKERS=2 bash scripts/mutation.sh   # two mutants at a time (a machine left to it)
# Runs at the lowest CPU priority with one worker by default, so it only takes idle CPU. Results are kept
# in mutants/ (a rerun retests only what changed); the summary is printed at the end and
# `.venv/bin/mutmut show NAME` prints one mutant's diff.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/mutmut ] || .venv/bin/pip install -q 'mutmut>=3.10,<3.11'

# mutmut names a mutant after its file's path, and the trampoline only switches a mutant on in
# the module of that name: plugins/ must be seen as uvs_plugins/, the package the tests import.
if [ ! -e uvs_plugins ]; then
  ln -s plugins uvs_plugins
  trap 'rm -f uvs_plugins' EXIT
fi

.venv/bin/python scripts/mutation_cache.py  # newly listed modules mutated; an only grown selection keeps the results
nice -n 19 .venv/bin/mutmut run --max-children "${MUTATION_WORKERS:-1}" "$@"
.venv/bin/python scripts/mutation_summary.py "$@"
