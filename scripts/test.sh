#!/usr/bin/env bash
# The test suite under coverage (README, "Set-up"): every test, then the line coverage of uvs_core
# and uvs_plugins, printed whether or not the tests passed; exits with pytest's status. The tests
# run on all cores (pytest-xdist), then the realtime runs that render on their own.
#   bash scripts/test.sh [PYTEST ARGS...]      # e.g. bash scripts/test.sh -x tests/test_kalman.py
# Coverage starts before pytest (pytest loads uvs's fixture plugin, and with it uvs_core, before a
# pytest plugin such as pytest-cov could start measuring) and follows Python subprocesses
# ([tool.coverage.run] patch = subprocess in pyproject.toml).
set -uo pipefail
cd "$(dirname "$0")/.."
python=.venv/bin/python
"$python" -m coverage erase
pytest=("$python" -m coverage run -m pytest -q)
# -n auto: the tests spread over the cores; --dist loadgroup: the groups tests/conftest.py sets
# (the wall-clock tests, the tests of the installed wheel) each stay on one worker.
spread=(-n auto --dist loadgroup)
if [ $# -gt 0 ]; then
  "${pytest[@]}" "${spread[@]}" "$@"
  status=$?
else
  "${pytest[@]}" "${spread[@]}" -m "not alone"
  status=$?
  # then the realtime runs that render, with the machine to themselves (marker `alone`)
  "${pytest[@]}" -n 0 -m alone
  alone=$?
  [ "$status" -eq 0 ] && status=$alone
fi
"$python" -m coverage combine -q  # the data files of every process (patch = subprocess: parallel mode)
"$python" -m coverage report || true
exit $status
