#!/usr/bin/env bash
# Installs the Debian packages the build needs, if any is missing (apt-get, nothing else).
#   scripts/setup.sh [EXTRA_PACKAGE...]    (scripts/sanitize.sh adds clang and its runtimes)
set -euo pipefail
packages=(cmake ninja-build g++ pkg-config libeigen3-dev liburdfdom-dev libtinyxml2-dev
          libyaml-cpp-dev catch2 librapidcheck-dev liborocos-kdl-dev libkdl-parser-dev
          libbenchmark-dev libmujoco-dev "$@")
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "retarget: installing ${missing[*]}" >&2
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
