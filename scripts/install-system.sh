#!/usr/bin/env bash
# System packages uvs needs on Debian bookworm (run as root).
# SAPIEN renders through Vulkan; without a GPU it needs Mesa's lavapipe >= 24.3, which bookworm
# only ships in bookworm-backports (bookworm's own 22.3 finds no rendering device).
# Installing uvs from source compiles its blob measurement (plugins/white_blobs/_centroid.c): a C
# compiler, and Python's headers where python3 has none (Debian's own python3 keeps them in
# python3-dev).
set -euo pipefail
if ! command -v apt-get >/dev/null; then
  echo "install-system.sh: apt-get not found; install a Vulkan driver (Mesa lavapipe >= 24.3 or a GPU driver)," \
    "a C compiler and Python's headers yourself" >&2
  exit 0
fi
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
if [ "$codename" = "bookworm" ] && ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
  echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee /etc/apt/sources.list.d/uvs-backports.list >/dev/null
fi
$SUDO apt-get update -qq
backports=()
[ "$codename" = "bookworm" ] && backports=(-t bookworm-backports)
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
  "${backports[@]}" mesa-vulkan-drivers libvulkan1 >/dev/null
headers=()
python3 -c 'import os, sysconfig, sys; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' \
  || headers=(python3-dev)
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
  libgl1 libglib2.0-0 libegl1 gcc libc6-dev "${headers[@]}" >/dev/null
echo "install-system.sh: Vulkan driver: $(dpkg-query -W -f='${Version}' mesa-vulkan-drivers); C compiler: $(gcc -dumpfullversion)"
