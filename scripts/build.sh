#!/usr/bin/env bash
# Configures and builds the project in build/ (Release), after installing what is missing.
#   scripts/build.sh [TARGET...]    (no target: everything, the tests and benchmarks included)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/setup.sh"
cmake -S "$root" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build "$root/build" -j "$(nproc)" "${targets[@]}"
