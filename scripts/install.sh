#!/usr/bin/env bash
# Install uvs from this checkout: system packages (Vulkan CPU driver for SAPIEN), then a virtual
# environment .venv with uvs and its built-in plugins; with --test also the test tools and the
# optional extras the tests exercise (Ray for `uvs bench --engine ray`, rerun for the live view,
# rosbags and mcap for `uvs export`, gymnasium for uvs_plugins.gym_env, Optuna for `uvs tune`, MkDocs for
# the docs site).
set -euo pipefail
cd "$(dirname "$0")/.."
extras="sim"
case "${1:-}" in
  --test) extras="sim,dev,ray,viewer,export,gym,tune,docs" ;;
  "") ;;
  *) echo "usage: scripts/install.sh [--test]" >&2; exit 2 ;;
esac
bash scripts/install-system.sh
[ -x .venv/bin/python ] || python3 -m venv .venv
# The distribution was called `uvs` before it became uvs-servo: a .venv installed before the rename
# would declare every built-in plugin twice.
if .venv/bin/python -m pip show -q uvs >/dev/null 2>&1; then .venv/bin/python -m pip uninstall -q -y uvs; fi
# pip's check after this install reports sapien's opencv-python as missing (left out on purpose,
# below): explain-pip-conflicts.sh turns that report into one line saying so.
pip_install() {
  local errors status=0
  errors=$(mktemp)
  .venv/bin/python -m pip install "$@" 2>"$errors" || status=$?
  bash scripts/explain-pip-conflicts.sh <"$errors" >&2
  rm -f "$errors"
  return $status
}
pip_install -q -e ".[$extras]"
# sapien's wheel requires opencv-python, which installs the same cv2 files as the
# opencv-python-headless uvs uses; installing it without deps keeps one cv2 (its other
# requirements are in the `sim` extra).
pip_install -q --no-deps "sapien==3.0.3"
.venv/bin/python -c "import cv2, sapien, uvs_core" && echo "install.sh: uvs installed in .venv"
